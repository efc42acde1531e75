"""Running a policy for whole episodes on the vectorized env (see :mod:`cdrl.evaluation`)."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from tqdm import tqdm

from cdrl import scenarios
from cdrl._core import Scenario
from cdrl.envs.vector import RadarVectorEnv
from cdrl.evaluation.result import PER_EPISODE_KEYS, EvaluationResult
from cdrl.policies import Policy, action_space_of

TRUTH_EVERY = 10  # slots between truth samples in the recorded series


def _ddpg_part(obs: np.ndarray) -> np.ndarray:
    """The (num_envs, 2N+1) DDPG vector of either observation kind."""
    return obs[:, 0, 1:] if obs.ndim == 3 else obs


class _Recorder:
    """Collects the per-slot time series of env 0."""

    def __init__(self, slots: int, n: int) -> None:
        self.arrays: dict[str, np.ndarray] = {
            "dwell_s": np.zeros((slots, n), np.float32),
            "track_cost": np.zeros((slots, n), np.float32),
            "track_weight": np.zeros((slots, n), np.float32),
            "track_range_m": np.zeros((slots, n), np.float32),
            "track_target_id": np.full((slots, n), -1, np.int32),
            "scan_time_s": np.zeros(slots, np.float32),
            "utility": np.zeros(slots, np.float64),
            "tracking_cost": np.zeros(slots, np.float64),
            "n_miss": np.zeros(slots, np.int16),
            "lagrange_multiplier": np.zeros(slots, np.float64),
            "budget_fraction": np.zeros(slots, np.float32),
        }
        self.truth: list[np.ndarray] = []

    def record(self, t: int, env: RadarVectorEnv, obs: np.ndarray, info: dict[str, np.ndarray], t0: float) -> None:
        a = self.arrays
        n = a["dwell_s"].shape[1]
        a["dwell_s"][t] = _ddpg_part(obs)[0, n : 2 * n]
        tracks = env.tracks()
        a["track_cost"][t] = tracks["cost"][0]
        a["track_weight"][t] = tracks["weight"][0]
        a["track_range_m"][t] = np.hypot(tracks["state"][0, :, 0], tracks["state"][0, :, 1]) * tracks["active"][0]
        a["track_target_id"][t] = tracks["target_id"][0]
        for key in ("utility", "tracking_cost", "n_miss", "lagrange_multiplier", "budget_fraction"):
            a[key][t] = info[key][0]
        a["scan_time_s"][t] = t0 * (1.0 - info["budget_fraction"][0])

    def record_truth(self, t: int, truth: dict[str, np.ndarray]) -> None:
        if len(truth["id"]):
            rows = np.column_stack([np.full(len(truth["id"]), t), truth["id"], truth["state"][:, 0], truth["state"][:, 1]])
            self.truth.append(rows)

    def result(self) -> dict[str, np.ndarray]:
        truth = np.concatenate(self.truth) if self.truth else np.zeros((0, 4))
        return {**self.arrays, "truth_slot_id_x_y": truth.astype(np.float64)}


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
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    scen = scenarios.load(scenario, **overrides)
    tracks = getattr(policy, "max_tracks", scen.max_tracks)
    if tracks != scen.max_tracks:
        where = scen.name or "the scenario"
        raise ValueError(f"{policy.name} was trained for {tracks} track slots; {where} has {scen.max_tracks}")
    if num_envs is not None and num_envs < 1:
        raise ValueError(f"num_envs must be at least 1, got {num_envs}")
    batch = min(episodes, num_envs or 64)
    per_episode: dict[str, list[float]] = {k: [] for k in PER_EPISODE_KEYS}
    series: dict[str, np.ndarray] = {}
    features: dict[str, Any] = {}
    latency: list[float] = []
    done = 0
    bar = tqdm(
        total=episodes * scen.episode_slots,
        desc=f"{scen.name or 'scenario'} / {policy.name}",
        unit="slot",
        disable=not progress,
        leave=False,
    )
    for b in range(math.ceil(episodes / batch)):
        m = min(batch, episodes - done)
        stats, recorded, seconds, drawn = _run_batch(policy, scen, m, seed + b, record_series and b == 0, bar)
        latency.append(seconds / (scen.episode_slots * m) * 1e6)
        for k in PER_EPISODE_KEYS:
            per_episode[k].extend(stats[k])
        if recorded is not None:
            series, features = recorded, drawn
        done += m
    bar.close()
    return EvaluationResult(
        policy=policy.name,
        scenario=scen.name or str(scenario),
        seed=seed,
        slots=scen.episode_slots,
        revisit_interval_s=scen.revisit_interval_s,
        budget_limit=scen.budget_limit,
        track_fraction=getattr(policy, "track_fraction", None),
        decision_latency_us=float(np.mean(latency)),
        per_episode={k: np.asarray(v, dtype=np.float64) for k, v in per_episode.items()},
        series=series,
        scenario_toml=scen.to_toml(),
        episode_features=features,
    )


def _run_batch(
    policy: Policy, scen: Scenario, m: int, seed: int, record: bool, bar: tqdm
) -> tuple[dict[str, list[float]], dict[str, np.ndarray] | None, float, dict[str, Any]]:
    """One batch of ``m`` episodes; returns per-episode metrics, env 0's series, the seconds
    spent in the policy, and env 0's drawn features (empty unless the scenario randomises)."""
    env = RadarVectorEnv(m, scen, seed=seed, observation=policy.observation, action_space=action_space_of(policy))
    obs, _ = env.reset(seed=seed)
    drawn = env.episode_features()[0] if record and scen.randomizes else {}
    slots, n, t0 = scen.episode_slots, scen.max_tracks, scen.revisit_interval_s
    sums = {k: np.zeros(m) for k in ("utility", "tracking_cost", "n_miss", "budget_fraction", "lagrange_multiplier")}
    lam_min, lam_max = np.full(m, np.inf), np.full(m, -np.inf)
    over_budget = np.zeros(m)
    init_slots: list[list[int]] = [[] for _ in range(m)]
    confirmed: list[set[int]] = [set() for _ in range(m)]
    seen: list[set[int]] = [set() for _ in range(m)]
    recorder = _Recorder(slots, n) if record else None
    policy_seconds = 0.0
    for t in range(slots):
        if t % TRUTH_EVERY == 0 or t == slots - 1:
            truth = env.targets()
            for e, tr in enumerate(truth):
                seen[e].update(int(i) for i in tr["id"])
            if recorder is not None:
                recorder.record_truth(t, truth[0])
        start = time.perf_counter()
        actions = policy.act(obs, env)
        policy_seconds += time.perf_counter() - start
        obs, _, _, _, info = env.step(actions)
        for k, total in sums.items():
            total += info[k]
        over_budget += info["budget_fraction"] > scen.budget_limit + 1e-9
        lam_min = np.minimum(lam_min, info["lagrange_multiplier"])
        lam_max = np.maximum(lam_max, info["lagrange_multiplier"])
        if info["confirmations"].any():
            for e in np.flatnonzero(info["confirmations"]).tolist():
                for target, init in zip(info["confirmed_target_id"][e], info["confirmed_initiation_slots"][e], strict=True):
                    if target >= 0 and init >= 0 and int(target) not in confirmed[e]:
                        confirmed[e].add(int(target))
                        init_slots[e].append(int(init))
        if recorder is not None:
            recorder.record(t, env, obs, info, t0)
        bar.update(m)
    means = {k: v / slots for k, v in sums.items()}
    t_init = np.array([np.mean(s) if s else np.nan for s in init_slots])
    stats = {
        "utility": list(means["utility"]),
        "tracking_cost": list(means["tracking_cost"]),
        "n_miss": list(means["n_miss"]),
        "budget_fraction": list(means["budget_fraction"]),
        "budget_violation": list(np.maximum(0.0, means["budget_fraction"] - scen.budget_limit)),
        "over_budget_rate": list(over_budget / slots),
        "lambda_mean": list(means["lagrange_multiplier"]),
        "lambda_min": list(lam_min),
        "lambda_max": list(lam_max),
        "t_init_slots": list(t_init),
        "t_init_s": list(t_init * t0),
        "confirmed_targets": [float(len(c)) for c in confirmed],
        "never_confirmed": [float(len(s - c)) for s, c in zip(seen, confirmed, strict=True)],
    }
    return stats, (recorder.result() if recorder else None), policy_seconds, drawn
