"""Across-seed reports: the methods × cases tables and ``summary.json`` of ``cdrl reproduce`` and
``cdrl evaluate`` on a folder of seeds.

A :class:`MethodResults` holds one method's evaluations on one case, one
:class:`~cdrl.evaluation.EvaluationResult` per training seed (a baseline has one). Every number
in a report is an across-seed statistic from :mod:`cdrl.statistics`: the utility's IQM with its
stratified-bootstrap interval and the probability of improvement over each baseline, beside
the means of tracking cost, N_miss, T_init, never-confirmed targets and the budget.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import behaviour, files, statistics
from cdrl.baselines import BASELINE_NAMES
from cdrl.evaluation import EvaluationResult
from cdrl.scenarios import CASES

TITLES = {
    "case1": "Case I",
    "case2": "Case II",
    "case3_slow": "Case III (slow)",
    "case3_fast": "Case III (fast)",
    "case4": "Case IV",
    "case4_clear": "Case IV without its regions",
    "train": "train",
    "dense_10": "dense_10 (N = 10)",
    "dense_20": "dense_20 (N = 20)",
    "dense_20_threat": "dense_20_threat",
    "dense_30": "dense_30 (N = 30)",
}
SUMMARY_FORMAT_VERSION = 3
# Metrics reported as bootstrap means beside the utility's IQM (key in the per-episode results).
SIDE_METRICS = (
    "tracking_cost",
    "n_miss",
    "t_init_s",
    "never_confirmed",
    "budget_fraction",
    "over_budget_rate",
    "lost_tracks",
)
#: What a case that scores association adds to its side metrics (docs/model.md §11): GOSPA and
#: its missed and false parts per slot, the track swaps and JPDA's fallbacks per episode. A case
#: that does not score them (every paper case) reports none of them.
ASSOCIATION_METRICS = ("gospa_m", "gospa_missed_m2", "gospa_false_m2", "track_swaps", "association_fallbacks")


@dataclass
class MethodResults:
    """One method on one case: one evaluation per seed (``seeds[i]`` trained ``results[i]``;
    ``None`` for a baseline)."""

    method: str
    case: str
    results: list[EvaluationResult]
    seeds: list[int] | None = None
    # Bootstrapped estimates by (statistic, key, the results' identities): a report and
    # summary.json ask for the same ones several times, and each is 2000 bootstrap replicates.
    _estimates: dict[tuple[str, str, tuple[int, ...]], statistics.Estimate] = field(
        default_factory=dict, repr=False, compare=False
    )

    def scores(self, key: str = "utility") -> np.ndarray:
        """``(runs, episodes)`` per-episode values of ``key``."""
        return np.stack([r.per_episode[key] for r in self.results])

    @property
    def episodes(self) -> int:
        return self.results[0].episodes

    def utility_iqm(self) -> statistics.Estimate:
        return self._estimate("iqm", "utility")

    def side(self, key: str) -> statistics.Estimate:
        return self._estimate("mean", key)

    def scores_association(self) -> bool:
        """Whether the case scored GOSPA and track swaps (``Scenario.scores_gospa``; a result
        built by hand without the key did not)."""
        if any("gospa_m" not in r.per_episode for r in self.results):
            return False
        return bool(np.isfinite(self.scores("gospa_m")).any())

    def worst_episode_utility(self) -> float:
        """The lowest utility per slot of any seed's episode: a divergence a mean would hide."""
        return float(np.nanmin(self.scores("utility")))

    def max_track_cost(self) -> float:
        """The largest single track's cost (m², unweighted) in any slot of any seed's episode."""
        costs = self.scores("max_track_cost")
        return float(np.nanmax(costs)) if np.isfinite(costs).any() else math.nan

    def _estimate(self, statistic: str, key: str) -> statistics.Estimate:
        at = (statistic, key, tuple(id(r) for r in self.results))
        if at not in self._estimates:
            compute = statistics.iqm if statistic == "iqm" else statistics.mean
            self._estimates[at] = compute(self.scores(key))
        return self._estimates[at]


def prob_improvement(x: MethodResults, y: MethodResults) -> float:
    return statistics.probability_of_improvement(x.scores(), y.scores())


#: The paper's finding 1 against EA: the method scores above EA in at least this fraction of
#: seed-episode pairs (P(X > EA), :func:`prob_improvement`).
BEATS_EA_PROBABILITY = 0.9


#: Finding 1's two tests, by the baseline they compare with: the statistic each reads (as a
#: report names it) and the threshold it must pass (:func:`passes`).
VERDICT_TESTS = {"EA": ("P(X > EA)", f"≥ {BEATS_EA_PROBABILITY:g}"), "DA": ("IQM low − DA's IQM high", "> 0")}


def passes(rule: str, statistic: float) -> bool:
    """Whether a verdict's statistic (:func:`verdict_statistics`) passes its test in
    :data:`VERDICT_TESTS`: P(x > EA) ≥ :data:`BEATS_EA_PROBABILITY` (P is a mean of
    per-episode fractions: 18 of 20 seed-episodes comes out as 0.8999…, hence the 1e-9), or a
    DA margin above 0."""
    return statistic >= BEATS_EA_PROBABILITY - 1e-9 if rule == "EA" else statistic > 0


def beats_ea(x: MethodResults, ea: MethodResults) -> bool:
    """Finding 1 against EA: P(x > EA) ≥ :data:`BEATS_EA_PROBABILITY`."""
    return passes("EA", prob_improvement(x, ea))


def share_above_ea(x: MethodResults, ea: MethodResults) -> dict[int | None, float]:
    """Each seed of ``x``'s share of the episodes in which it scores above EA (ties count half),
    by seed: which seeds carry P(x > EA). Against one EA run, P(x > EA) is the mean of these
    shares (rliable's per-episode fraction of seeds above, averaged over episodes), so a
    population at 0.8 with one seed at 0.0 is four seeds above EA everywhere and one below."""
    xs, ys = x.scores(), ea.scores()
    if ys.shape[0] != 1:
        raise ValueError(f"EA is one run, got {ys.shape[0]}")
    if xs.shape[1] != ys.shape[1]:
        raise ValueError(f"both methods need the same episodes, got {xs.shape[1]} and {ys.shape[1]}")
    shares = ((xs > ys) + 0.5 * (xs == ys)).mean(axis=1)
    if x.seeds is None and len(shares) > 1:
        raise ValueError(f"{x.method}: {len(shares)} runs without seeds; a share is kept by seed")
    seeds: list[int | None] = list(x.seeds) if x.seeds is not None else [None]
    return {s: float(v) for s, v in zip(seeds, shares, strict=True)}


def da_margin(x: MethodResults, da: MethodResults) -> float:
    """How far x's utility IQM interval lies above DA's: its low end minus DA's high end
    (positive: wholly above)."""
    return x.utility_iqm().low - da.utility_iqm().high


def beats_da(x: MethodResults, da: MethodResults) -> bool:
    """Finding 1 against DA: x's utility IQM interval lies wholly above DA's."""
    return passes("DA", da_margin(x, da))


def verdict_statistics(x: MethodResults, ea: MethodResults, da: MethodResults) -> dict[str, float]:
    """The numbers :func:`verdicts` thresholds, so a verdict at its threshold shows as one:
    P(x > EA) and :func:`da_margin`."""
    return {"EA": prob_improvement(x, ea), "DA": da_margin(x, da)}


def verdicts_of(statistics: dict[str, float]) -> dict[str, bool]:
    """The verdicts that :func:`verdict_statistics`' numbers give."""
    return {rule: passes(rule, value) for rule, value in statistics.items()}


def verdicts(x: MethodResults, ea: MethodResults, da: MethodResults) -> dict[str, bool]:
    """Whether ``x`` beats EA and DA by finding 1's tests (the paper claims DA only in Cases
    II and IV; the verdict is reported in every case)."""
    return verdicts_of(verdict_statistics(x, ea, da))


def summary_records(table: dict[tuple[str, str], MethodResults]) -> list[dict[str, Any]]:
    """One ``summary.json`` record per method and case (``docs/results-format.md``)."""
    records = []
    for (method, case), mr in table.items():
        rec: dict[str, Any] = {
            "method": method,
            "case": case,
            "seeds": mr.seeds,
            "episodes": mr.episodes,
            "utility_iqm": mr.utility_iqm().as_dict(),
            "utility_mean": mr.side("utility").as_dict(),
            "prob_improvement": {
                b: round(prob_improvement(mr, table[(b, case)]), 4) for b in BASELINE_NAMES if (b, case) in table
            },
        }
        rec |= {key: mr.side(key).as_dict() for key in SIDE_METRICS}
        if mr.scores_association():
            rec |= {key: mr.side(key).as_dict() for key in ASSOCIATION_METRICS}
        rec["worst_episode_utility"] = mr.worst_episode_utility()
        rec["max_track_cost"] = mr.max_track_cost()
        rec["decision_latency_us"] = float(np.mean([r.decision_latency_us for r in mr.results]))
        records.append(rec)
    return records


def write_summary(path: str | Path, table: dict[tuple[str, str], MethodResults]) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    files.write_text(p, json.dumps({"format_version": SUMMARY_FORMAT_VERSION, "records": summary_records(table)}, indent=1))
    return p


def methods_of(table: dict[tuple[str, str], MethodResults]) -> list[str]:
    """The methods in report order: learned ones first (as found), then EA, DA, OA."""
    found = list(dict.fromkeys(m for m, _ in table))
    return [m for m in found if m not in BASELINE_NAMES] + [m for m in BASELINE_NAMES if m in found]


def grid(table: dict[tuple[str, str], MethodResults], cell: Callable[[MethodResults], str], cases: Sequence[str] = CASES) -> str:
    """A markdown methods × cases table of ``cell(results)``."""
    cases = [c for c in cases if any(k[1] == c for k in table)]
    lines = ["| method | " + " | ".join(TITLES.get(c, c) for c in cases) + " |", "|---" * (len(cases) + 1) + "|"]
    for m in methods_of(table):
        lines.append(f"| {m} | " + " | ".join(cell(table[(m, c)]) if (m, c) in table else "–" for c in cases) + " |")
    return "\n".join(lines)


def improvement_table(table: dict[tuple[str, str], MethodResults], cases: Sequence[str] = CASES) -> str:
    """P(method > EA / DA / OA) for every learned method and case."""
    learned = [m for m in methods_of(table) if m not in BASELINE_NAMES]
    cases = [c for c in cases if any(k[1] == c for k in table)]
    lines = ["| method | vs | " + " | ".join(TITLES.get(c, c) for c in cases) + " |", "|---" * (len(cases) + 2) + "|"]
    for m in learned:
        for b in BASELINE_NAMES:
            cells = [f"{prob_improvement(table[(m, c)], table[(b, c)]):.2f}" if (b, c) in table else "–" for c in cases]
            lines.append(f"| {m} | {b} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def seed_spread_table(table: dict[tuple[str, str], MethodResults], cases: Sequence[str] = CASES) -> str:
    """Every seed's mean utility per case, one row per (learned method, seed)."""
    cases = [c for c in cases if any(k[1] == c for k in table)]
    lines = ["| method | seed | " + " | ".join(TITLES.get(c, c) for c in cases) + " |", "|---" * (len(cases) + 2) + "|"]
    for m in methods_of(table):
        first = table[(m, cases[0])]
        if first.seeds is None:
            continue
        for i, s in enumerate(first.seeds):
            cells = [f"{float(np.mean(table[(m, c)].results[i].per_episode['utility'])):.4g}" for c in cases]
            lines.append(f"| {m} | {s} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def behaviour_tables(table: dict[tuple[str, str], MethodResults]) -> str:
    """The behaviour findings (:mod:`cdrl.behaviour`) of every method from each seed's recorded
    episodes: their IQM with its interval and the seeds above EA's value, then every seed's."""
    methods = methods_of(table)
    findings = [f for f in behaviour.FINDINGS if all((m, c) in table for m in methods for c in (f.case, f.reference))]
    if not findings:
        return ""
    values = {
        (m, f.case): f.per_seed(table[(m, f.reference)].results, table[(m, f.case)].results) for f in findings for m in methods
    }
    header = "| method | " + " | ".join(f.title for f in findings) + " |\n" + "|---" * (len(findings) + 1) + "|"
    summary, seeds = [header], [header.replace("| method |", "| method | seed |", 1) + "---|"]
    for m in methods:
        cells = []
        for f in findings:
            v = values[(m, f.case)]
            if m in BASELINE_NAMES:
                cells.append(f"{v[0]:.3g}")
                continue
            ea = values[("EA", f.case)][0] if ("EA", f.case) in values else float("nan")
            cells.append(f"{statistics.iqm(np.array([v]).T):.3g}; {sum(x > ea for x in v)} of {len(v)} seeds above EA")
        summary.append(f"| {m} | " + " | ".join(cells) + " |")
        if m not in BASELINE_NAMES:
            for i, s in enumerate(table[(m, findings[0].case)].seeds or []):
                seeds.append(f"| {m} | {s} | " + " | ".join(f"{values[(m, f.case)][i]:.3g}" for f in findings) + " |")
    return "\n".join(summary) + "\n\nEvery seed:\n\n" + "\n".join(seeds)


def report_sections(table: dict[tuple[str, str], MethodResults], cases: Sequence[str] = CASES) -> list[str]:
    """The markdown sections every across-seed report has (utility, improvement over the
    baselines when the table holds them, side metrics)."""
    sections = ["## Utility per slot: IQM [95 % interval]\n\n" + grid(table, lambda r: format(r.utility_iqm(), ".4g"), cases)]
    if any(m in BASELINE_NAMES for m, _ in table):
        sections.append(
            "## Probability of improvement in utility\n\nP(X > Y): per episode, the chance that a seed of X scores above "
            "a seed of Y, averaged over episodes (0.5 = tie).\n\n" + improvement_table(table, cases)
        )
    labels = {
        "tracking_cost": ("Weighted tracking cost Σ w·c per slot (m²), mean", ".4g"),
        "n_miss": ("Missed targets N_miss per slot, mean", ".4f"),
        "never_confirmed": ("Targets never confirmed per episode, mean", ".3g"),
        "t_init_s": ("Track initiation time T_init (s), mean", ".3g"),
        "budget_fraction": ("Executed budget fraction Σ τ / T0 (Θmax = 0.9), mean", ".4f"),
        "over_budget_rate": ("Fraction of slots over Θmax, mean", ".3f"),
        "lost_tracks": ("Tracks lost per episode (docs/model.md §5), mean", ".3g"),
    }
    if any(mr.scores_association() for mr in table.values()):
        labels |= {
            "gospa_m": ("GOSPA per slot (m; p = 2, α = 2, the case's cut-off), mean", ".4g"),
            "gospa_missed_m2": ("GOSPA's missed-target part per slot (m²), mean", ".4g"),
            "gospa_false_m2": ("GOSPA's false-track part per slot (m²), mean", ".4g"),
            "track_swaps": ("Track swaps per episode, mean", ".3g"),
            "association_fallbacks": ("JPDA dwells past the joint-event limit per episode, mean", ".3g"),
        }
    for key, (label, fmt) in labels.items():

        def cell(r: MethodResults, key: str = key, fmt: str = fmt) -> str:
            return format(r.side(key), fmt)

        sections.append(f"## {label}\n\n" + grid(table, cell, cases))
    sections.append(
        "## The worst episode: its utility per slot, and the largest track cost (m²) in any slot\n\n"
        "Over every seed and episode: a track left to diverge shows here before it moves a mean.\n\n"
        + grid(table, lambda r: f"{r.worst_episode_utility():.4g} / {r.max_track_cost():.3g}", cases)
    )
    spread = seed_spread_table(table, cases)
    if spread.count("\n") > 1:
        sections.append("## Every seed's mean utility per slot\n\n" + spread)
    return sections
