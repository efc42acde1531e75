"""Evaluation: run any policy for whole episodes on the vectorized env, with error bars.

``evaluate(policy, "case1", episodes=10, seed=0)`` runs ``episodes`` full episodes in one batch
(episode ``k`` is env ``k`` of a ``RadarVectorEnv`` seeded with ``seed``, i.e. random stream
``(seed, k)``; batches of more than ``num_envs`` episodes use ``seed + b`` for batch ``b``).
Episode 0 is the *recorded* episode: its per-slot time series are kept for plots. For the
case files (scripted targets) the episodes differ only in their detection and measurement
noise, so episode 0 is the frozen case episode and the others give confidence intervals.

Metrics per episode (docs/model.md §6, §8): mean utility per slot, mean weighted tracking cost
(m²), mean N_miss, mean executed budget fraction, its violation of Θmax and the fraction of
slots whose executed budget exceeds Θmax, λ mean/min/max, and the
track initiation time T_init (slots and seconds, averaged over confirmed true targets) with
the count of targets never confirmed. Aggregates carry 95 % Student-t confidence intervals.

Results save to a directory as ``result.json`` (metadata, per-episode metrics, aggregates)
and ``series.npz`` (time series); see ``docs/results-format.md``.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from cdrl import files, scenarios
from cdrl._core import Scenario
from cdrl.envs.vector import RadarVectorEnv
from cdrl.policies import Policy

FORMAT_VERSION = 1
TRUTH_EVERY = 10  # slots between truth samples in the recorded series

# Two-sided 95 % Student-t quantiles for 1..30 degrees of freedom; 1.96 beyond.
_T975: tuple[float, ...] = (12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160)
_T975 += (2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048)
_T975 += (2.045, 2.042)


@dataclass(frozen=True)
class Interval:
    """A mean with its 95 % confidence interval over episodes."""

    mean: float
    low: float
    high: float
    n: int

    def as_dict(self) -> dict[str, float | None]:
        """``{mean, low, high}`` for JSON (``None`` where not finite)."""
        return {"mean": _json_float(self.mean), "low": _json_float(self.low), "high": _json_float(self.high)}

    def overlaps(self, other: Interval) -> bool:
        """Whether the two intervals share any value."""
        return self.low <= other.high and other.low <= self.high

    def __format__(self, spec: str) -> str:
        spec = spec or ".4g"
        half = (self.high - self.low) / 2
        return f"{self.mean:{spec}} ± {half:{spec}}" if math.isfinite(half) else f"{self.mean:{spec}}"


def confidence_interval(values: np.ndarray) -> Interval:
    """Mean and 95 % Student-t interval of finite ``values`` (NaNs are skipped)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    n = len(v)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(v.mean())
    if n == 1:
        return Interval(mean, math.nan, math.nan, 1)
    t = _T975[n - 2] if n - 1 <= len(_T975) else 1.96
    half = t * float(v.std(ddof=1)) / math.sqrt(n)
    return Interval(mean, mean - half, mean + half, n)


PER_EPISODE_KEYS = (
    "utility",
    "tracking_cost",
    "n_miss",
    "budget_fraction",
    "budget_violation",
    "over_budget_rate",
    "lambda_mean",
    "lambda_min",
    "lambda_max",
    "t_init_slots",
    "t_init_s",
    "confirmed_targets",
    "never_confirmed",
)


@dataclass
class EvaluationResult:
    """Per-episode metrics, their aggregates, and the recorded episode's time series."""

    policy: str
    scenario: str
    seed: int
    slots: int
    revisit_interval_s: float
    budget_limit: float
    track_fraction: float | None
    decision_latency_us: float
    per_episode: dict[str, np.ndarray]
    series: dict[str, np.ndarray] = field(default_factory=dict)
    scenario_toml: str = ""

    @property
    def episodes(self) -> int:
        """Number of episodes evaluated."""
        return len(self.per_episode["utility"])

    @property
    def aggregate(self) -> dict[str, Interval]:
        """Mean and 95 % interval of every per-episode metric."""
        return {k: confidence_interval(v) for k, v in self.per_episode.items()}

    @property
    def scenario_config(self) -> dict[str, Any]:
        """The evaluated scenario as a dict (every field, defaults included)."""
        return tomllib.loads(self.scenario_toml) if self.scenario_toml else {}

    def save(self, directory: str | Path) -> Path:
        """Writes ``result.json`` and ``series.npz`` into ``directory``."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        meta = {
            "format_version": FORMAT_VERSION,
            "policy": self.policy,
            "scenario": self.scenario,
            "seed": self.seed,
            "episodes": self.episodes,
            "slots": self.slots,
            "revisit_interval_s": self.revisit_interval_s,
            "budget_limit": self.budget_limit,
            "track_fraction": self.track_fraction,
            "decision_latency_us": self.decision_latency_us,
            "per_episode": {k: [_json_float(x) for x in v] for k, v in self.per_episode.items()},
            "aggregate": {k: i.as_dict() for k, i in self.aggregate.items()},
            "scenario_toml": self.scenario_toml,
        }
        files.write_npz(out / "series.npz", self.series)
        files.write_text(out / "result.json", json.dumps(meta, indent=1))
        return out

    @classmethod
    def load(cls, directory: str | Path) -> EvaluationResult:
        """Reads a result written by :meth:`save`."""
        path = Path(directory)
        meta = json.loads((path / "result.json").read_text())
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: result format {meta.get('format_version')!r}, this cdrl reads {FORMAT_VERSION}")
        series_path = path / "series.npz"
        series = dict(np.load(series_path)) if series_path.exists() else {}
        return cls(
            policy=meta["policy"],
            scenario=meta["scenario"],
            seed=meta["seed"],
            slots=meta["slots"],
            revisit_interval_s=meta["revisit_interval_s"],
            budget_limit=meta["budget_limit"],
            track_fraction=meta["track_fraction"],
            decision_latency_us=meta["decision_latency_us"],
            per_episode={
                k: np.array([math.nan if x is None else x for x in v], dtype=np.float64) for k, v in meta["per_episode"].items()
            },
            series=series,
            scenario_toml=meta.get("scenario_toml", ""),
        )


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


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
        stats, recorded, seconds = _run_batch(policy, scen, m, seed + b, record_series and b == 0, bar)
        latency.append(seconds / (scen.episode_slots * m) * 1e6)
        for k in PER_EPISODE_KEYS:
            per_episode[k].extend(stats[k])
        if recorded is not None:
            series = recorded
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
    )


def _run_batch(
    policy: Policy, scen: Scenario, m: int, seed: int, record: bool, bar: tqdm
) -> tuple[dict[str, list[float]], dict[str, np.ndarray] | None, float]:
    """One batch of ``m`` episodes; returns per-episode metrics, env 0's series, and the
    seconds spent in the policy."""
    env = RadarVectorEnv(m, scen, seed=seed, observation=policy.observation)
    obs, _ = env.reset(seed=seed)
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
    return stats, (recorder.result() if recorder else None), policy_seconds


@dataclass
class SweepResult:
    """Baselines evaluated over a grid of track fractions δ (paper, Fig. "performance
    comparison as δ varies")."""

    scenario: str
    fractions: np.ndarray
    episodes: int
    seed: int
    metrics: dict[str, dict[str, list[list[float]]]]  # baseline → metric → [fraction] → [mean, low, high]

    def save(self, path: str | Path) -> Path:
        p = Path(path)
        files.write_text(
            p,
            json.dumps(
                {
                    "format_version": FORMAT_VERSION,
                    "kind": "sweep",
                    "scenario": self.scenario,
                    "fractions": self.fractions.tolist(),
                    "episodes": self.episodes,
                    "seed": self.seed,
                    "metrics": self.metrics,
                },
                indent=1,
            ),
        )
        return p

    @classmethod
    def load(cls, path: str | Path) -> SweepResult:
        meta = json.loads(Path(path).read_text())
        if meta.get("format_version") != FORMAT_VERSION or meta.get("kind") != "sweep":
            raise ValueError(f"{path} is not a cdrl sweep result of format {FORMAT_VERSION}")
        return cls(meta["scenario"], np.array(meta["fractions"]), meta["episodes"], meta["seed"], meta["metrics"])


SWEEP_METRICS = ("utility", "tracking_cost", "t_init_s")


def sweep(
    scenario: str | Scenario = "case1",
    fractions: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9),
    rules: tuple[str, ...] = ("ea", "da", "oa"),
    episodes: int = 5,
    seed: int = 0,
    progress: bool = True,
    **overrides: Any,
) -> SweepResult:
    """EA, DA and OA (``rules``) for every track fraction in ``fractions``."""
    from cdrl.baselines import baseline

    scen = scenarios.load(scenario, **overrides)
    metrics: dict[str, dict[str, list[list[float]]]] = {}
    jobs = [(rule, f) for rule in rules for f in fractions]
    for rule, f in tqdm(jobs, desc="δ sweep", disable=not progress):
        result = evaluate(baseline(rule, f), scen, episodes=episodes, seed=seed, record_series=False, progress=False)
        agg = result.aggregate
        for key in SWEEP_METRICS:
            i = agg[key]
            metrics.setdefault(rule.upper(), {}).setdefault(key, []).append([i.mean, i.low, i.high])
    return SweepResult(scen.name or str(scenario), np.asarray(fractions, dtype=np.float64), episodes, seed, metrics)
