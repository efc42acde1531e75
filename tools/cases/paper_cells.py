"""The paper's cells and the loss against them, in one place.

The paper's Table "Comparison of Achieved Utility Function Values" (:data:`PAPER`, 12 cells:
EA, DA and OA in Cases I–IV), the parameters a calibration chooses (:class:`Params`, and
:func:`params_of` a record's), our cells under them (:func:`utilities`, run inside the Rust core
by ``cdrl.rollouts.collect``), and what compares the two: the loss (:func:`cell_loss`) and the
paper's orderings (:func:`order_breaks`). ``calibrate_cases`` searches on these;
``calibration_report`` reports a record with them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from cdrl._core import Scenario
from cdrl.baselines import BASELINES
from cdrl.rollouts import collect
from tools.cases import make_cases, narrative
from tools.cases.make_cases import Arc, Spawn

RULES = tuple(BASELINES)
#: The paper's Table "Comparison of Achieved Utility Function Values" (utility per slot).
PAPER: dict[tuple[str, str], float] = {
    ("case1", "ea"): -2.42e4,
    ("case1", "da"): -1.94e4,
    ("case1", "oa"): -1.82e4,
    ("case2", "ea"): -4.10e4,
    ("case2", "da"): -3.90e4,
    ("case2", "oa"): -3.59e4,
    ("case3_slow", "ea"): -1.37e4,
    ("case3_slow", "da"): -7.96e3,
    ("case3_slow", "oa"): -6.72e3,
    ("case4", "ea"): -5.57e4,
    ("case4", "da"): -5.59e4,
    ("case4", "oa"): -5.05e4,
}
FITTED = ("case1", "case2", "case3_slow", "case4")
REPORTED = (*FITTED, "case3_fast")
#: A candidate breaking a sentence scores this plus its shortfall: above any feasible loss.
INFEASIBLE = 100.0
#: The ranges the search holds Case III's arc to: radius (m) and half-span (rad).
RADIUS_M = (2_000.0, 15_000.0)
HALF_SPAN_RAD = (math.radians(5.0), math.radians(85.0))


def binding(episode: str, own4: bool) -> tuple[narrative.Sentence, ...]:
    """The sentences that bind ``episode`` (``case1`` or ``case4``): every one where Case IV
    shares Case I's episode, else the episode's own."""
    return narrative.sentences_for(episode) if own4 else narrative.SENTENCES


@dataclass(frozen=True)
class Params:
    """What the calibration chooses: Case I's episode (``targets``, labelled), SNR0 (linear),
    Case III's arc, and Case IV's own episode (None: Case IV shares Case I's)."""

    targets: tuple[Spawn, ...]
    snr0: float
    arc: Arc
    case4: tuple[Spawn, ...] | None = None

    def episodes(self) -> dict[str, tuple[Spawn, ...]]:
        """Each frozen episode and the sentences' episode name it answers to."""
        return {"case1": self.targets} | ({} if self.case4 is None else {"case4": self.case4})

    def sentences(self, episode: str) -> tuple[narrative.Sentence, ...]:
        """The sentences binding ``episode``: all of them where Case IV shares Case I's."""
        return binding(episode, self.case4 is not None)

    def checks(self, episode: str) -> list[narrative.Check]:
        return narrative.checks([t.target() for t in self.episodes()[episode]], self.sentences(episode))

    def shortfall(self, episode: str, safety: float = 0.05) -> float:
        targets = [t.target() for t in self.episodes()[episode]]
        return narrative.shortfall(targets, self.sentences(episode), safety)


def utilities(
    p: Params, episodes: int, cases: Sequence[str] = FITTED, deletion: str | None = None
) -> dict[tuple[str, str], float]:
    """Mean utility per slot of EA, DA and OA (δ = 0.9) over ``episodes`` episodes (seed 0, as
    ``cdrl reproduce`` runs them) on each case; ``deletion`` overrides the track deletion rule
    (default: the scenario's, docs/model.md §5)."""
    texts = make_cases.case_texts(p.targets, p.arc, case4_targets=p.case4)
    out = {}
    rule_override = [] if deletion is None else [("tracker.deletion", repr(deletion))]
    for case in cases:
        scen = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(p.snr0))), *rule_override])
        for rule in RULES:
            batch = collect(rule, scen, num_envs=episodes, slots=scen.episode_slots, seed=0, record=())
            out[case, rule] = float(np.mean(batch.episodes["utility"]))
    return out


def cell_loss(cells: dict[tuple[str, str], float], band: float = 0.0) -> float:
    """Mean squared log-ratio of ours to the paper's over the fitted cells present in ``cells``;
    with ``band`` > 0 only the part of each |log-ratio| beyond ``band`` counts (a cell inside
    the band costs nothing)."""
    return float(np.mean([max(0.0, abs(math.log(cells[k] / PAPER[k])) - band) ** 2 for k in PAPER if k in cells]))


#: How much costlier (log-ratio) each baseline must find the fast arc target's Case III than the
#: slow one's: the paper's agent "allocate[s] more time for tracking Target 4 with the higher
#: angular velocity", which needs it to be harder to track. Asked with the orderings' own room:
#: at EA's fixed dwell the fast target costs more only through the beam loss of a lagging
#: prediction (cos² of the azimuth error), which a 5 % bar could not meet with the Table
#: (docs/case-calibration.md).
ARC_COST_MARGIN = 0.0


def order_breaks(cells: dict[tuple[str, str], float]) -> list[str]:
    """The paper's orderings our cells break (utilities are negative: higher is better), and the
    fast Case III's cost above the slow one's (:data:`ARC_COST_MARGIN`)."""
    broken = []
    if ("case3_fast", "ea") in cells and ("case3_slow", "ea") in cells:
        for r in RULES:
            if math.log(cells["case3_fast", r] / cells["case3_slow", r]) <= ARC_COST_MARGIN:
                broken.append(f"case3_fast: {r.upper()} not costlier than in case3_slow")
    for case in (c for c in FITTED if (c, "ea") in cells):
        ea, da, oa = (cells[case, r] for r in RULES)
        if not (oa > da and oa > ea):
            broken.append(f"{case}: OA not best")
        if case == "case4" and not da < ea:
            broken.append(f"{case}: DA not below EA")
        if case != "case4" and not da > ea:
            broken.append(f"{case}: DA not above EA")
    return broken


def cells_of_json(cells: dict[str, dict[str, float]]) -> dict[tuple[str, str], float]:
    """A record's ``{case: {RULE: utility}}`` cells keyed ``(case, rule)``, as the search keys them."""
    return {(c, r.lower()): v for c, row in cells.items() for r, v in row.items()}


def json_of_cells(cells: dict[tuple[str, str], float]) -> dict[str, dict[str, float]]:
    """Cells keyed ``(case, rule)`` as a record holds them, ``{case: {RULE: utility}}``."""
    out: dict[str, dict[str, float]] = {}
    for (case, rule), v in cells.items():
        out.setdefault(case, {})[rule.upper()] = v
    return out


def params_of(record: dict[str, Any]) -> Params:
    """The parameters a record holds."""
    case4 = record.get("case4_targets")
    return Params(
        tuple(Spawn(**t) for t in record["targets"]),
        float(record["snr0"]),
        Arc(**record["arc"]),
        None if case4 is None else tuple(Spawn(**t) for t in case4),
    )
