"""An evaluation's saved form: per-episode metrics, aggregates and the recorded episode's time
series, as ``DIR/result.json`` and ``DIR/series.npz`` (``docs/results-format.md``)."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from cdrl.evaluation.intervals import Interval, _json_float, confidence_interval

FORMAT_VERSION = 1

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
    "max_track_cost",
    "lost_tracks",
    "gospa_m",
    "gospa_localisation_m2",
    "gospa_missed_m2",
    "gospa_false_m2",
    "track_swaps",
    "association_fallbacks",
)


def _per_episode(saved: dict[str, list[float | None]]) -> dict[str, np.ndarray]:
    """A saved result's per-episode metrics (``null`` → NaN); a metric a result of an earlier
    cdrl did not keep (``max_track_cost``, ``lost_tracks`` and the association metrics came on
    2026-12-24) is NaN in
    every episode, so reports show it as not measured instead of failing."""
    out = {k: np.array([math.nan if x is None else x for x in v], dtype=np.float64) for k, v in saved.items()}
    episodes = len(out["utility"])
    return out | {k: np.full(episodes, math.nan) for k in PER_EPISODE_KEYS if k not in out}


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
    episode_features: dict[str, Any] = field(default_factory=dict)
    """The recorded episode's ``weights`` and ``interference`` when the scenario drew them
    (``[randomize]``, docs/model.md §9); empty when they are the scenario's."""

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

    @property
    def recorded_features(self) -> dict[str, Any]:
        """The ``weights`` rule and ``interference`` regions the recorded episode ran with: the
        drawn ones of a randomised scenario, else the scenario's."""
        if self.episode_features:
            return self.episode_features
        cfg = self.scenario_config
        return {"weights": cfg.get("weights", {}), "interference": cfg.get("interference", [])}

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
            "episode_features": self.episode_features,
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
            per_episode=_per_episode(meta["per_episode"]),
            series=series,
            scenario_toml=meta.get("scenario_toml", ""),
            episode_features=meta.get("episode_features", {}),
        )
