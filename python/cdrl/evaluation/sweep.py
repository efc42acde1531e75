"""The baselines over a grid of track fractions δ (paper, Fig. "performance comparison as δ
varies")."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files, scenarios
from cdrl._core import Scenario
from cdrl.baselines import BASELINES, baseline
from cdrl.evaluation.result import FORMAT_VERSION
from cdrl.evaluation.runner import evaluate_members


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
    rules: tuple[str, ...] = tuple(BASELINES),
    episodes: int = 5,
    seed: int = 0,
    progress: bool = True,
    **overrides: Any,
) -> SweepResult:
    """EA, DA and OA (``rules``) for every track fraction in ``fractions``."""
    scen = scenarios.load(scenario, **overrides)
    metrics: dict[str, dict[str, list[list[float]]]] = {}
    jobs = [(rule, f) for rule in rules for f in fractions]
    # Every (rule, δ) side by side in one vector env: one env step per slot for all of them.
    policies = [baseline(rule, f) for rule, f in jobs]
    results = evaluate_members(policies, scen, episodes=episodes, seed=seed, record_series=False, progress=progress)
    for (rule, _), result in zip(jobs, results, strict=True):
        agg = result.aggregate
        for key in SWEEP_METRICS:
            i = agg[key]
            metrics.setdefault(rule.upper(), {}).setdefault(key, []).append([i.mean, i.low, i.high])
    return SweepResult(scen.name or str(scenario), np.asarray(fractions, dtype=np.float64), episodes, seed, metrics)
