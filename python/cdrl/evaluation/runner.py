"""Running a policy for whole episodes on the vectorized env (see :mod:`cdrl.evaluation`)."""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from cdrl import scenarios
from cdrl._core import Scenario
from cdrl.envs.spaces import observation_layout
from cdrl.envs.vector import RadarVectorEnv
from cdrl.evaluation.result import PER_EPISODE_KEYS, EvaluationResult
from cdrl.policies import Policy, action_space_of, stack
from cdrl.rollouts.loop import SLOT_METRICS, MetricSums, Step, reported, run

TRUTH_EVERY = 10  # slots between truth samples in the recorded series
#: What a scenario that scores association (``Scenario.scores_gospa``, docs/model.md §11) adds
#: per slot: GOSPA and its parts, track swaps, and JPDA's fallbacks to GNN.
ASSOCIATION_INFOS = ("gospa", "gospa_localisation", "gospa_missed", "gospa_false", "track_swaps", "association_fallbacks")
#: The step infos an evaluation reads (the metric sums, T_init, the recorded series); the core
#: fills no other output.
EVALUATION_INFOS = (
    *SLOT_METRICS,
    "confirmations",
    "confirmed_target_id",
    "confirmed_initiation_slots",
    "max_track_cost",
    "lost_tracks",
    *ASSOCIATION_INFOS,
)


def _centralized_part(obs: np.ndarray) -> np.ndarray:
    """The (num_envs, 2N+1) centralized vector of either observation kind (a per-target
    observation's rows all hold it: the first row's)."""
    if obs.ndim == 2:
        return obs
    return obs[:, 0, observation_layout("per_target", obs.shape[1]).centralized]


class _Recorder:
    """Collects the per-slot time series of some envs (each member's episode 0), one slice
    assignment per series and slot for all of them."""

    def __init__(self, slots: int, n: int, envs: list[int]) -> None:
        self.envs = np.asarray(envs)
        k = len(envs)
        self.arrays: dict[str, np.ndarray] = {
            "dwell_s": np.zeros((slots, k, n), np.float32),
            "track_cost": np.zeros((slots, k, n), np.float32),
            "track_weight": np.zeros((slots, k, n), np.float32),
            "track_range_m": np.zeros((slots, k, n), np.float32),
            "track_target_id": np.full((slots, k, n), -1, np.int32),
            "scan_time_s": np.zeros((slots, k), np.float32),
            "utility": np.zeros((slots, k), np.float64),
            "tracking_cost": np.zeros((slots, k), np.float64),
            "n_miss": np.zeros((slots, k), np.int16),
            "lagrange_multiplier": np.zeros((slots, k), np.float64),
            "budget_fraction": np.zeros((slots, k), np.float32),
        }
        self.truth: list[list[np.ndarray]] = [[] for _ in envs]

    def record(self, t: int, tracks: dict[str, np.ndarray], obs: np.ndarray, info: dict[str, np.ndarray], t0: float) -> None:
        a, e = self.arrays, self.envs
        n = a["dwell_s"].shape[2]
        a["dwell_s"][t] = _centralized_part(obs)[e, observation_layout("centralized", n).dwell_s]
        a["track_cost"][t] = tracks["cost"][e]
        a["track_weight"][t] = tracks["weight"][e]
        a["track_range_m"][t] = np.hypot(tracks["state"][e, :, 0], tracks["state"][e, :, 1]) * tracks["active"][e]
        a["track_target_id"][t] = tracks["target_id"][e]
        for key in SLOT_METRICS:
            a[key][t] = info[key][e]
        a["scan_time_s"][t] = t0 * (1.0 - info["budget_fraction"][e])

    def record_truth(self, t: int, truth: list[dict[str, np.ndarray]]) -> None:
        for rows, e in zip(self.truth, self.envs.tolist(), strict=True):
            mine = truth[e]
            if len(mine["id"]):
                rows.append(np.column_stack([np.full(len(mine["id"]), t), mine["id"], mine["state"][:, 0], mine["state"][:, 1]]))

    def result(self, i: int) -> dict[str, np.ndarray]:
        """The series of the ``i``-th recorded env."""
        truth = np.concatenate(self.truth[i]) if self.truth[i] else np.zeros((0, 4))
        return {
            **{k: np.ascontiguousarray(v[:, i]) for k, v in self.arrays.items()},
            "truth_slot_id_x_y": truth.astype(np.float64),
        }


def evaluate(
    policy: Policy,
    scenario: str | Scenario = "case1",
    episodes: int = 10,
    seed: int = 0,
    num_envs: int | None = None,
    record_series: bool = True,
    progress: bool = True,
    **overrides: Any,
) -> EvaluationResult:
    """Runs ``episodes`` full episodes of ``policy`` on ``scenario`` (see the module docs)."""
    return evaluate_members([policy], scenario, episodes, seed, num_envs, record_series, progress, **overrides)[0]


def evaluate_members(
    policies: Sequence[Policy],
    scenario: str | Scenario = "case1",
    episodes: int = 10,
    seed: int = 0,
    num_envs: int | None = None,
    record_series: bool = True,
    progress: bool = True,
    num_threads: int | None = None,
    **overrides: Any,
) -> list[EvaluationResult]:
    """:func:`evaluate` for each of ``policies`` (the seeds of a method, or several baselines),
    on the same episodes: member ``k``'s episode ``e`` is exactly the episode ``e`` it would
    get alone. Members that stack (:func:`cdrl.policies.stack`) run side by side in one vector
    env of ``members × num_envs`` radars with one batched decision per slot; any others run one
    after another. ``num_envs`` is the episodes per member and batch (default up to 64);
    ``num_threads`` the env's worker threads (default one per core; the numbers never depend
    on it)."""
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if not policies:
        raise ValueError("no policies to evaluate")
    if num_envs is not None and num_envs < 1:
        raise ValueError(f"num_envs must be at least 1, got {num_envs}")
    scen = scenarios.load(scenario, **overrides)
    for policy in policies:
        tracks = getattr(policy, "max_tracks", scen.max_tracks)
        if tracks != scen.max_tracks:
            where = scen.name or "the scenario"
            raise ValueError(f"{policy.name} was trained for {tracks} track slots; {where} has {scen.max_tracks}")
    batch = min(episodes, num_envs or 64)
    together = stack(policies, batch)
    groups = [list(policies)] if together is not None else [[p] for p in policies]
    names = " + ".join(dict.fromkeys(p.name for p in policies))
    bar = tqdm(
        total=episodes * scen.episode_slots * len(policies),
        desc=f"{scen.name or 'scenario'} / {names}",
        unit="slot",
        disable=not progress,
        leave=False,
    )
    out = []
    with _torch_threads(1):
        for group in groups:
            acting = group[0] if together is None else together
            label = scen.name or str(scenario)
            out += _evaluate_group(group, acting, scen, label, episodes, batch, seed, record_series, bar, num_threads)
    bar.close()
    return out


@contextlib.contextmanager
def _torch_threads(count: int) -> Iterator[None]:
    """torch's intra-op threads held at ``count`` (if torch is loaded; restored after). A
    policy's forward pass here is a few small matmuls per slot, for which a second thread
    only adds synchronisation: 1 thread ran the shipped DDPG seeds 3.7× faster than 2 on a
    2-core host with another job running."""
    torch = sys.modules.get("torch")
    if torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _evaluate_group(
    members: list[Policy],
    acting: Policy,
    scen: Scenario,
    label: str,
    episodes: int,
    batch: int,
    seed: int,
    record_series: bool,
    bar: tqdm,
    num_threads: int | None = None,
) -> list[EvaluationResult]:
    """``episodes`` episodes of each of ``members``, ``acting`` deciding for all of them."""
    k = len(members)
    per_episode: list[dict[str, list[float]]] = [{key: [] for key in PER_EPISODE_KEYS} for _ in members]
    series: list[dict[str, np.ndarray]] = [{} for _ in members]
    features: list[dict[str, Any]] = [{} for _ in members]
    latency: list[np.ndarray] = []
    done = 0
    for b in range(math.ceil(episodes / batch)):
        m = min(batch, episodes - done)
        if m != batch and k > 1:
            acting = stack(members, m) or acting
        # µs per radar and slot: each member's own share where the stacked policy times its
        # members apart (the baselines, whose rules cost very differently), else the batch's.
        split: Callable[[], list[float]] | None = getattr(acting, "member_seconds", None)
        before = np.asarray(split()) if split else 0.0
        stats, recorded, seconds, drawn = _run_batch(acting, scen, k, m, seed + b, record_series and b == 0, bar, num_threads)
        per_member = np.asarray(split()) - before if split else np.full(k, seconds / k)
        latency.append(per_member / (scen.episode_slots * m) * 1e6)
        for i in range(k):
            for key in PER_EPISODE_KEYS:
                per_episode[i][key].extend(stats[key][i * m : (i + 1) * m])
            if recorded is not None:
                series[i], features[i] = recorded[i], drawn[i]
        done += m
    return [
        EvaluationResult(
            policy=policy.name,
            scenario=label,
            seed=seed,
            slots=scen.episode_slots,
            revisit_interval_s=scen.revisit_interval_s,
            budget_limit=scen.budget_limit,
            track_fraction=getattr(policy, "track_fraction", None),
            decision_latency_us=float(np.mean([row[i] for row in latency])),
            per_episode={key: np.asarray(v, dtype=np.float64) for key, v in per_episode[i].items()},
            series=series[i],
            scenario_toml=scen.to_toml(),
            episode_features=features[i],
        )
        for i, policy in enumerate(members)
    ]


class _EpisodeStats:
    """What an evaluation keeps from every slot beyond the metric sums: slots over the budget,
    the multiplier's range, the largest track cost, the tracks lost, each target's initiation
    time at its first confirmation."""

    def __init__(self, envs: int, budget_limit: float) -> None:
        self.budget_limit = budget_limit
        self.over_budget = np.zeros(envs)
        self.max_track_cost = np.zeros(envs)
        self.lost_tracks = np.zeros(envs)
        self.association = {key: np.zeros(envs) for key in ASSOCIATION_INFOS}
        self.lam_min, self.lam_max = np.full(envs, np.inf), np.full(envs, -np.inf)
        self.init_slots: list[list[int]] = [[] for _ in range(envs)]
        self.confirmed: list[set[int]] = [set() for _ in range(envs)]

    def __call__(self, step: Step, env: RadarVectorEnv) -> None:
        info = step.infos
        self.over_budget += info["budget_fraction"] > self.budget_limit + 1e-9
        self.lam_min = np.minimum(self.lam_min, info["lagrange_multiplier"])
        self.lam_max = np.maximum(self.lam_max, info["lagrange_multiplier"])
        self.max_track_cost = np.maximum(self.max_track_cost, info["max_track_cost"])
        self.lost_tracks += info["lost_tracks"]
        for key, total in self.association.items():
            total += info[key]
        if info["confirmations"].any():
            for e in np.flatnonzero(info["confirmations"]).tolist():
                for target, init in zip(info["confirmed_target_id"][e], info["confirmed_initiation_slots"][e], strict=True):
                    if target >= 0 and init >= 0 and int(target) not in self.confirmed[e]:
                        self.confirmed[e].add(int(target))
                        self.init_slots[e].append(int(init))


def _association_metrics(stats: _EpisodeStats, slots: int, scored: bool) -> dict[str, list[float]]:
    """Per episode: GOSPA (m) and its parts (m²) averaged over slots, and the track swaps and
    JPDA fallbacks summed; NaN where the scenario does not score them (its step outputs hold 0)."""
    a = stats.association
    values = {
        "gospa_m": a["gospa"] / slots,
        "gospa_localisation_m2": a["gospa_localisation"] / slots,
        "gospa_missed_m2": a["gospa_missed"] / slots,
        "gospa_false_m2": a["gospa_false"] / slots,
        "track_swaps": a["track_swaps"],
        "association_fallbacks": a["association_fallbacks"],
    }
    return {key: list(v) if scored else [math.nan] * len(v) for key, v in values.items()}


class _Timed:
    """A policy's ``act`` that adds up the seconds spent in it."""

    def __init__(self, policy: Policy) -> None:
        self.policy, self.seconds = policy, 0.0

    def __call__(self, obs: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        start = time.perf_counter()
        actions = self.policy.act(obs, env)
        self.seconds += time.perf_counter() - start
        return actions


def _run_batch(
    policy: Policy, scen: Scenario, k: int, m: int, seed: int, record: bool, bar: tqdm, num_threads: int | None = None
) -> tuple[dict[str, list[float]], list[dict[str, np.ndarray]] | None, float, list[dict[str, Any]]]:
    """One batch of ``m`` episodes for each of ``k`` members (member ``i`` on envs
    ``[i·m, (i + 1)·m)``, each group on the streams of ``seed``); returns per-env metrics, each
    member's episode-0 series, the seconds spent in the policy, and each member's episode-0
    drawn features (empty unless the scenario randomises)."""
    env = RadarVectorEnv(
        k * m,
        scen,
        seed=seed,
        observation=policy.observation,
        action_space=action_space_of(policy),
        num_threads=num_threads,
        infos=EVALUATION_INFOS,
    )
    obs, _ = env.reset(seed=[seed] * k)
    firsts = [i * m for i in range(k)]
    features = env.episode_features() if record and scen.randomizes else None
    drawn = [features[e] if features else {} for e in firsts]
    slots, n, t0 = scen.episode_slots, scen.max_tracks, scen.revisit_interval_s
    envs = k * m
    sums, stats = MetricSums(envs), _EpisodeStats(envs, scen.budget_limit)
    seen: list[set[int]] = [set() for _ in range(envs)]
    recorder = _Recorder(slots, n, firsts) if record else None

    def truth(t: int, env: RadarVectorEnv) -> None:
        if t % TRUTH_EVERY == 0 or t == slots - 1:
            targets = env.targets()
            for e, tr in enumerate(targets):
                seen[e].update(int(i) for i in tr["id"])
            if recorder is not None:
                recorder.record_truth(t, targets)

    def series(step: Step, env: RadarVectorEnv) -> None:
        if recorder is not None:
            recorder.record(step.t, env.tracks(), step.observations, step.infos, t0)
        bar.update(envs)

    timed = _Timed(policy)
    run(timed, env, obs, slots, observers=(sums, stats, series), before=truth)
    means = sums.means()
    t_init = np.array([np.mean(s) if s else np.nan for s in stats.init_slots])
    out = {reported(key): list(v) for key, v in means.items()}
    out |= {
        "budget_violation": list(np.maximum(0.0, means["budget_fraction"] - scen.budget_limit)),
        "over_budget_rate": list(stats.over_budget / slots),
        "lambda_min": list(stats.lam_min),
        "lambda_max": list(stats.lam_max),
        "max_track_cost": list(stats.max_track_cost),
        "lost_tracks": list(stats.lost_tracks),
        "t_init_slots": list(t_init),
        "t_init_s": list(t_init * t0),
        "confirmed_targets": [float(len(c)) for c in stats.confirmed],
        "never_confirmed": [float(len(s - c)) for s, c in zip(seen, stats.confirmed, strict=True)],
    }
    out |= _association_metrics(stats, slots, scen.scores_gospa)
    return out, (None if recorder is None else [recorder.result(i) for i in range(k)]), timed.seconds, drawn
