"""Whether a shipped recipe reproduces: fresh seeds of it, trained as any user would (``cdrl
train`` with the recipe's options), against the shipped seeds on every case they are tested on.

The standard (docs/training.md, "Reproducing a recipe"): a recipe is one anyone can retrain when
fresh seeds ``K … K+4``, evaluated on the same episodes as the shipped seeds ``0 … 4``,

* have a utility IQM within :data:`IQM_TOLERANCE` (relative) of the shipped seeds' in every case,
* reach the same verdicts against EA and DA (:func:`cdrl.reporting.verdicts`: the paper's
  finding 1, P(X > EA) ≥ 0.9 and intervals apart from DA), and
* never hold a track costlier than :data:`TRACK_COST_BOUND_M2` in any slot of any episode.

``cdrl check-recipe AGENT --seeds 5-9`` trains the fresh seeds (or reads a population folder
already trained, ``--trained``), runs the check and writes ``check.md`` and ``check.json``.
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

from cdrl import agents, files, pretrained, statistics
from cdrl.agents import recipes
from cdrl.baselines import baseline
from cdrl.policies import Policy
from cdrl.reporting import (
    BEATS_EA_PROBABILITY,
    TITLES,
    VERDICT_TESTS,
    MethodResults,
    passes,
    share_above_ea,
    verdict_statistics,
    verdicts_of,
)
from cdrl.reproduce import evaluate_methods
from cdrl.scenarios import CASES

#: The relative gap allowed between the fresh and the shipped seeds' utility IQM in a case.
IQM_TOLERANCE = 0.03
#: The largest single track cost (m², unweighted) a reproducible recipe may hold in any slot.
#: EA, DA and OA never exceed 1.1e5 m² on the paper's cases and 4.9e5 m² on dense_20 (10
#: episodes each); under the lost-track rule (docs/model.md §5) an unmeasured track is deleted
#: before its cost reaches about 4e5 m² at 19 km. 1e6 m² (σ ≈ 700 m per axis) is beyond any of
#: these: a track that costly is one a policy kept without looking at it usefully.
TRACK_COST_BOUND_M2 = 1e6
#: The dense cases an any-N recipe is also checked on (those ``tests/test_shipped_agents.py``
#: checks its findings on).
DENSE_CHECKED = ("dense_20", "dense_30")


@dataclass
class CaseCheck:
    """One case of a recipe's check: the shipped and the fresh seeds beside EA and DA."""

    case: str
    shipped: MethodResults
    fresh: MethodResults
    ea: MethodResults
    da: MethodResults

    @property
    def iqm_gap(self) -> float:
        """(fresh − shipped) / |shipped| of the utility IQM (0 when both are 0: an episode
        too short to hold a target)."""
        return float(statistics.relative_change(self.fresh.utility_iqm().mean, self.shipped.utility_iqm().mean))

    @cached_property
    def gap_interval(self) -> statistics.Estimate:
        """:attr:`iqm_gap` with its 95 % interval (``statistics.relative_gap``: the two
        populations' seeds resampled independently within every episode). An interval that
        holds 0 is a gap five seeds cannot tell from seed noise; one wider than the tolerance
        says the tolerance is finer than the populations resolve."""
        return statistics.relative_gap(self.fresh.scores(), self.shipped.scores())

    @property
    def sides(self) -> dict[str, MethodResults]:
        """The two populations compared, by the name the report gives them."""
        return {"shipped": self.shipped, "fresh": self.fresh}

    @cached_property
    def verdict_stats(self) -> dict[str, dict[str, float]]:
        """Each side's verdict statistics (:func:`cdrl.reporting.verdict_statistics`), computed
        once for the failures, the record and the report."""
        return {side: verdict_statistics(which, self.ea, self.da) for side, which in self.sides.items()}

    @cached_property
    def shares(self) -> dict[str, dict[int | None, float]]:
        """Each side's seeds' shares of the episodes above EA (:func:`cdrl.reporting.share_above_ea`)."""
        return {side: share_above_ea(which, self.ea) for side, which in self.sides.items()}

    def verdicts(self, which: MethodResults) -> dict[str, bool]:
        return verdicts_of(verdict_statistics(which, self.ea, self.da))

    @cached_property
    def failures(self) -> list[str]:
        """What this case breaks of the standard (empty: it holds); computed once (a report,
        its record and the command's exit status all read it)."""
        out = []
        if abs(self.iqm_gap) > IQM_TOLERANCE:
            out.append(f"IQM {self.iqm_gap:+.1%} from the shipped seeds' (tolerance ±{IQM_TOLERANCE:.0%})")
        s_stat, f_stat = self.verdict_stats["shipped"], self.verdict_stats["fresh"]
        shipped, fresh = verdicts_of(s_stat), verdicts_of(f_stat)
        for rule in shipped:
            if shipped[rule] != fresh[rule]:
                out.append(
                    f"beats {rule}: shipped {shipped[rule]}, fresh {fresh[rule]} "
                    f"({VERDICT_TESTS[rule][0]} {_statistic(rule, s_stat[rule])} / {_statistic(rule, f_stat[rule])}, "
                    f"needs {VERDICT_TESTS[rule][1]}{self._laggards() if rule == 'EA' else ''})"
                )
        if (cost := self.fresh.max_track_cost()) > TRACK_COST_BOUND_M2:
            out.append(f"a track cost {cost:.3g} m² (bound {TRACK_COST_BOUND_M2:.0e})")
        return out

    def _laggards(self) -> str:
        """The seeds that hold an EA verdict down, on each side: those above EA in fewer than
        :data:`BEATS_EA_PROBABILITY` of the episodes, by the verdict's own test, with their shares
        (``; seeds above EA in under 0.9 of the episodes: shipped 4 (0.000) / fresh none``), so
        one failing seed reads apart from a population that is near EA throughout."""
        sides = []
        for side, shares in self.shares.items():
            low = [f"{seed} ({_statistic('EA', share)})" for seed, share in shares.items() if not passes("EA", share)]
            sides.append(f"{side} {', '.join(low) if low else 'none'}")
        return f"; seeds above EA in under {BEATS_EA_PROBABILITY:g} of the episodes: " + " / ".join(sides)

    def record(self) -> dict[str, Any]:
        s_stat, f_stat = self.verdict_stats["shipped"], self.verdict_stats["fresh"]
        return {
            "case": self.case,
            "iqm_shipped": self.shipped.utility_iqm().as_dict(),
            "iqm_fresh": self.fresh.utility_iqm().as_dict(),
            "iqm_gap": self.iqm_gap,
            "iqm_gap_interval": self.gap_interval.as_dict(),
            "verdicts_shipped": verdicts_of(s_stat),
            "verdicts_fresh": verdicts_of(f_stat),
            "verdict_statistics_shipped": s_stat,
            "verdict_statistics_fresh": f_stat,
            "share_above_ea_by_seed": {
                side: {str(seed): share for seed, share in shares.items()} for side, shares in self.shares.items()
            },
            "worst_episode_utility": {
                "shipped": self.shipped.worst_episode_utility(),
                "fresh": self.fresh.worst_episode_utility(),
            },
            "max_track_cost": {"shipped": self.shipped.max_track_cost(), "fresh": self.fresh.max_track_cost()},
            "failures": self.failures,
        }


def cases_of(agent: str) -> tuple[str, ...]:
    """The cases a shipped agent is checked on: the paper's, and two dense ones for an any-N recipe."""
    return CASES + (DENSE_CHECKED if recipes.trains_dense(pretrained.AGENTS[agent]) else ())


def train_fresh(agent: str, seeds: Sequence[int], out: Path) -> Path:
    """Trains ``seeds`` of ``agent``'s shipped recipe as one population into ``out``."""
    recipes.train(pretrained.AGENTS[agent], out, list(seeds))
    return out


def check(
    agent: str,
    fresh: Path,
    episodes: int = 10,
    seed: int = 0,
    out: Path | None = None,
    against: Path | None = None,
    **overrides: Any,
) -> list[CaseCheck]:
    """The check of ``agent``'s recipe: its shipped seeds (or the population folder
    ``against``, seeds about to be shipped) against the population folder ``fresh`` (every
    ``seed_*/`` in it) on every case of :func:`cases_of`, ``episodes`` episodes each
    (evaluation seed ``seed``: the same episodes for every method). Saves the runs under
    ``out/runs`` when given. ``overrides`` change every case's scenario (e.g. shorter
    episodes, ``time={"episode_slots": 300}``, for a smoke run)."""
    if agent not in pretrained.AGENTS:
        raise ValueError(f"unknown shipped agent {agent!r}; shipped: {', '.join(pretrained.AGENTS)}")
    shipped: list[tuple[int | None, Policy]] = list(agents.load_seeds(agent if against is None else Path(against)))
    trained: list[tuple[int | None, Policy]] = list(agents.load_seeds(Path(fresh)))
    if not trained:
        raise ValueError(f"{fresh}: no trained seed (seed_*/) in it")
    if overlap := sorted({s for s, _ in shipped if s is not None} & {s for s, _ in trained if s is not None}):
        raise ValueError(f"{fresh}: seeds {overlap} are shipped seeds; fresh seeds must be new ones")
    methods: dict[str, list[tuple[int | None, Policy]]] = {
        "shipped": shipped,
        "fresh": trained,
        "EA": [(None, baseline("ea"))],
        "DA": [(None, baseline("da"))],
    }
    if out is None:
        with tempfile.TemporaryDirectory() as scratch:
            table = evaluate_methods(methods, cases_of(agent), episodes, seed, Path(scratch), **overrides)
    else:
        table = evaluate_methods(methods, cases_of(agent), episodes, seed, out, **overrides)
    return [CaseCheck(c, table["shipped", c], table["fresh", c], table["EA", c], table["DA", c]) for c in cases_of(agent)]


def report(agent: str, checks: Sequence[CaseCheck], command: str) -> str:
    """The check as markdown: one row per case."""
    recipe = pretrained.AGENTS[agent]
    first = checks[0]
    lines = [
        f"# Reproducing {recipe.title}: fresh seeds {first.fresh.seeds} against the shipped {first.shipped.seeds}",
        "",
        f"`{command}`; {first.fresh.episodes} episodes per seed and case, the same episodes for every method.",
        f"Standard: utility IQM within ±{IQM_TOLERANCE:.0%}, the same verdicts against EA and DA, "
        f"no track cost above {TRACK_COST_BOUND_M2:.0e} m². The gap's interval resamples each "
        "population's seeds within every episode: one that holds 0 is a gap the seeds cannot tell from noise.",
        "",
        "| case | IQM shipped | IQM fresh | gap [95 %] "
        + "".join(f"| beats {rule}: {name} {threshold} (shipped / fresh) " for rule, (name, threshold) in VERDICT_TESTS.items())
        + "| worst episode (fresh) | max track cost (fresh, m²) | holds |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in checks:
        s_stat, f_stat = c.verdict_stats["shipped"], c.verdict_stats["fresh"]
        cells = {
            rule: f"{_yes(passes(rule, s_stat[rule]))} {_statistic(rule, s_stat[rule])} / "
            f"{_yes(passes(rule, f_stat[rule]))} {_statistic(rule, f_stat[rule])}"
            for rule in VERDICT_TESTS
        }
        fails = c.failures
        lines.append(
            f"| {TITLES.get(c.case, c.case)} | {c.shipped.utility_iqm():.4g} | {c.fresh.utility_iqm():.4g} | {_gap(c)} "
            f"| {cells['EA']} | {cells['DA']} | {c.fresh.worst_episode_utility():.4g} "
            f"| {c.fresh.max_track_cost():.3g} | {'yes' if not fails else 'no: ' + '; '.join(fails)} |"
        )
    held = sum(not c.failures for c in checks)
    lines += ["", f"**{held} of {len(checks)} cases hold.**", "", *seed_table(checks), ""]
    return "\n".join(lines)


def seed_table(checks: Sequence[CaseCheck]) -> list[str]:
    """Every seed's mean utility per case beside EA's and DA's, with its share of the episodes
    above EA in brackets (:func:`cdrl.reporting.share_above_ea`), as markdown lines: where a
    verdict turns on one seed, the seed shows."""
    columns = [(side, seed) for side, shares in checks[0].shares.items() for seed in shares]
    lines = [
        "Each seed's mean utility per case [its share of the episodes above EA]:",
        "",
        "| case | EA | DA | " + " | ".join(f"{side} {seed}" for side, seed in columns) + " |",
        "|---|---|---|" + "---|" * len(columns),
    ]
    for c in checks:
        cells = []
        for side, which in c.sides.items():
            for share, mean in zip(c.shares[side].values(), which.scores().mean(axis=1), strict=True):
                cells.append(f"{mean:.4g} [{_statistic('EA', share)}]")
        ea, da = (float(m.scores().mean()) for m in (c.ea, c.da))
        lines.append(f"| {TITLES.get(c.case, c.case)} | {ea:.4g} | {da:.4g} | " + " | ".join(cells) + " |")
    return lines


def _gap(c: CaseCheck) -> str:
    iv = c.gap_interval
    interval = f" [{iv.low:+.1%}, {iv.high:+.1%}]" if math.isfinite(iv.low) and math.isfinite(iv.high) else ""
    return f"{c.iqm_gap:+.1%}{interval}"


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


def _statistic(rule: str, value: float) -> str:
    """A verdict's statistic as the report prints it: P to three decimals (two could print 0.895,
    a "no", as 0.90), the DA margin in utility units."""
    return f"{value:.3f}" if rule == "EA" else f"{value:+.4g}"


def write(out: Path, agent: str, checks: Sequence[CaseCheck], command: str) -> tuple[Path, Path]:
    """Writes ``out/check.md`` and ``out/check.json`` (atomically)."""
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / "check.md", out / "check.json"
    files.write_text(md, report(agent, checks, command))
    record = {"agent": agent, "command": command, "iqm_tolerance": IQM_TOLERANCE, "track_cost_bound_m2": TRACK_COST_BOUND_M2}
    record["cases"] = [c.record() for c in checks]
    files.write_text(js, json.dumps(record, indent=1))
    return md, js
