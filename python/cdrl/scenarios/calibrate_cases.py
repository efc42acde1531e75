"""Calibrates the paper's unstated case parameters on its published baseline numbers.

Run from the repository root (``pip install cma`` first; it is in the ``dev`` extra)::

    python python/cdrl/scenarios/calibrate_cases.py

The paper fixes the spawn model, the asset, the weights, the interference regions, Case III's
targets 3 and 5 and its arc rates, and every Table 2 parameter; it does not give the draw of
its frozen test episode (Cases I, II and IV), the tracking SNR0, or the radius and span of
Case III's arc. This script chooses those three so that EA, DA and OA reproduce the paper's
Table "Comparison of Achieved Utility Function Values" (12 cells), and nothing else: **no
learned agent is ever evaluated here** — the agents are tested on these cases, and fitting the
cases to them would be training on the test.

1. **Seed search.** Episodes of the spawn model (``make_cases.draw``, numpy seeds
   ``0 … seeds − 1``) holding 5 or 6 targets with targets 1 and 2 present from the start are
   scored by how many sentences of the paper's account (``narrative.checks``) they break; the
   ``candidates`` least-broken ones are evaluated with the baselines.
2. **Refinement.** CMA-ES (the ``cma`` package) moves the best candidate's targets inside the
   spawn model's ranges (appearance on the 100-slot grid, range 5–15 km, speed 0.5–2 m/s, any
   azimuth and heading) together with log SNR0 and the arc's radius (2–15 km) and half-span
   (5–85°). Loss: the mean over the 12 cells of log(ours / paper)², plus a hinge on each of the
   paper's orderings (OA best in every case; DA above EA except in Case IV, where the paper has
   DA slightly below EA) and one unit per broken sentence of the account.
   ``--band 10`` scores only each cell's misfit beyond 10 % (the issue's bar) instead. Tried
   once from the record (``--from-record --snr0 2.66 --with-arc --band 10 --arc-stage
   4:0.5:200 --final-stage 4:0.5:1500:28``, 2026-12-17): the search traded Case II (+26 to
   +36 %) for Case IV (−21 to −27 %) and a 5.6 km arc, and left 2 cells within 10 % against the
   record's 3 (mean squared log-ratio 0.0468 against 0.0473); not adopted.
3. **Writing.** ``case_calibration.json`` (the record), the case files (``make_cases``) and
   ``docs/case-calibration.md`` with the trajectory figure.

Case III's column is fitted with the slow arc target (ω = 0.005 rad/s): the Table reports both
agents there, and only the slow variant is the paper's plain Case III (the fast one is its
second test of the DDPG agent); the fast file shares the arc and is reported beside it.
The baselines run inside the Rust core (``cdrl.rollouts.collect``), ``episodes`` noise
episodes per evaluation during the search and 10 for the record.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from cdrl._core import Scenario
from cdrl.rollouts import collect
from cdrl.scenarios import make_cases, narrative
from cdrl.scenarios.make_cases import Arc, Spawn

RULES = ("ea", "da", "oa")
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
#: Weight of the account's shortfall (``narrative.shortfall``), against a loss of order 0.01.
NARRATIVE_PENALTY = 2.0
ORDER_PENALTY = 10.0
RADIUS_M = (2_000.0, 15_000.0)
HALF_SPAN_RAD = (math.radians(5.0), math.radians(85.0))
ROOT = Path(__file__).resolve().parents[3]
#: The cases before this calibration, the "before" column of the report and the search's start:
#: numpy seed 600's draw (the first with one target alone early on), the SNR0 fitted on Case I
#: alone, and a 10 km arc over azimuths 90°–180°.
BEFORE_SEED = 600
BEFORE_SNR0 = 2.66
BEFORE_ARC = Arc(10_000.0, math.pi / 4)
#: The arc the candidates are scored with (the 10 km guess is far off in Case III).
START_ARC = Arc(6_000.0, math.pi / 4)


def _reflect(x: float, lo: float, hi: float) -> float:
    """``x`` folded into ``[lo, hi]`` by reflection at the bounds (continuous, so CMA-ES can
    search an unbounded space): the spawn model's ranges are hard limits."""
    u = (x - lo) / (hi - lo) % 2.0
    return lo + (hi - lo) * (2.0 - u if u > 1.0 else u)


def decode(x: Sequence[float] | np.ndarray, n: int) -> tuple[list[Spawn], float, Arc]:
    """The targets, SNR0 and arc of a search vector (5 numbers per target, then log SNR0,
    radius in km and half-span in rad)."""
    x = [float(v) for v in x]
    targets = []
    for i in range(n):
        slot, r, az, v, hd = x[5 * i : 5 * i + 5]
        targets.append(
            Spawn(
                appear_slot=round(_reflect(slot, 0.0, 99.0)) * 100,
                range_m=_reflect(r, 5.0, 15.0) * 1e3,
                azimuth_rad=az % (2 * math.pi),
                speed_mps=_reflect(v, 0.5, 2.0),
                heading_rad=hd % (2 * math.pi),
            )
        )
    snr0 = math.exp(x[5 * n])
    arc = Arc(
        radius_m=_reflect(x[5 * n + 1], RADIUS_M[0] / 1e3, RADIUS_M[1] / 1e3) * 1e3,
        half_span_rad=_reflect(x[5 * n + 2], *HALF_SPAN_RAD),
    )
    return targets, snr0, arc


def encode(targets: Sequence[Spawn], snr0: float, arc: Arc) -> np.ndarray:
    """The search vector of :func:`decode`."""
    x: list[float] = []
    for t in targets:
        x += [t.appear_slot / 100.0, t.range_m / 1e3, t.azimuth_rad, t.speed_mps, t.heading_rad]
    return np.array([*x, math.log(snr0), arc.radius_m / 1e3, arc.half_span_rad])


def ordered(targets: Sequence[Spawn]) -> list[Spawn]:
    """Targets in order of appearance (the paper's numbering), ties in list order."""
    return sorted(targets, key=lambda t: t.appear_slot)


def utilities(
    targets: Sequence[Spawn], snr0: float, arc: Arc, episodes: int, cases: Sequence[str] = FITTED
) -> dict[tuple[str, str], float]:
    """Mean utility per slot of EA, DA and OA (δ = 0.9) over ``episodes`` episodes (seed 0, as
    ``cdrl reproduce`` runs them) on each case."""
    texts = make_cases.case_texts(ordered(targets), arc)
    out = {}
    for case in cases:
        scen = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(snr0)))])
        for rule in RULES:
            batch = collect(rule, scen, num_envs=episodes, slots=scen.episode_slots, seed=0, record=())
            out[case, rule] = float(np.mean(batch.episodes["utility"]))
    return out


def cell_loss(cells: dict[tuple[str, str], float], band: float = 0.0) -> float:
    """Mean squared log-ratio of ours to the paper's over the fitted cells present in ``cells``;
    with ``band`` > 0 only the part of each |log-ratio| beyond ``band`` counts (a cell inside
    the band costs nothing)."""
    return float(np.mean([max(0.0, abs(math.log(cells[k] / PAPER[k])) - band) ** 2 for k in PAPER if k in cells]))


#: With a band, the plain loss's share of the search objective: it only breaks ties between
#: fits with the same cells outside the band, towards the paper's values.
BAND_TIE_BREAK = 0.1


def search_loss(cells: dict[tuple[str, str], float], band: float) -> float:
    """The cells' part of the search objective: the plain loss, or (``band`` > 0, a log-ratio)
    the loss beyond the band plus :data:`BAND_TIE_BREAK` of the plain one. The issue's bar is a
    band (every cell within 10 %), which a mean of squares trades away for many cells near it."""
    if band <= 0.0:
        return cell_loss(cells)
    return cell_loss(cells, band) + BAND_TIE_BREAK * cell_loss(cells)


def order_breaks(cells: dict[tuple[str, str], float]) -> list[str]:
    """The paper's orderings our cells break (utilities are negative: higher is better)."""
    broken = []
    for case in (c for c in FITTED if (c, "ea") in cells):
        ea, da, oa = (cells[case, r] for r in RULES)
        if not (oa > da and oa > ea):
            broken.append(f"{case}: OA not best")
        if case == "case4" and not da < ea:
            broken.append(f"{case}: DA not below EA")
        if case != "case4" and not da > ea:
            broken.append(f"{case}: DA not above EA")
    return broken


def _order_hinge(cells: dict[tuple[str, str], float]) -> float:
    """Sum of how far (in log-ratio) each ordering is broken."""
    h = 0.0
    for case in (c for c in FITTED if (c, "ea") in cells):
        ea, da, oa = (math.log(-cells[case, r]) for r in RULES)  # log cost: lower is better
        h += max(0.0, oa - da) + max(0.0, oa - ea)
        h += max(0.0, ea - da) if case == "case4" else max(0.0, da - ea)
    return h


def fast_penalty(cells: dict[tuple[str, str], float]) -> float:
    """The fast variant shares the arc: it must stay a tracking problem (the CV-EKF losing the
    arc target, not diverging): every baseline within 3× its slow-case cost."""
    if ("case3_fast", "ea") not in cells:
        return 0.0
    ratio = max(cells["case3_fast", r] / cells["case3_slow", r] for r in RULES)
    return max(0.0, math.log(ratio / 3.0))


#: What each block of the search moves (``decode``'s coordinates) and the cases it is scored on:
#: Case III's cells depend on SNR0 and the arc only, Cases I, II and IV's on SNR0 and the draw.
BLOCKS = {
    "arc": (("snr0", "arc"), ("case3_slow", "case3_fast")),
    "draw": (("targets",), ("case1", "case2", "case4")),
    "all": (("targets", "snr0", "arc"), REPORTED),
}


def loss(
    targets: Sequence[Spawn], snr0: float, arc: Arc, episodes: int, cases: Sequence[str] = REPORTED, band: float = 0.0
) -> tuple[float, dict[tuple[str, str], float]]:
    """The search's objective on ``cases`` and the cells behind it (the paper's account is
    scored only with the cases that share the draw; ``band`` as in :func:`search_loss`)."""
    frozen = any(c in cases for c in BLOCKS["draw"][1])
    short = narrative.shortfall([t.target() for t in ordered(targets)]) if frozen else 0.0
    cells = utilities(targets, snr0, arc, episodes, cases)
    value = search_loss(cells, band) + ORDER_PENALTY * _order_hinge(cells) + NARRATIVE_PENALTY * short + fast_penalty(cells)
    return value, cells


def seed_search(seeds: int) -> list[tuple[int, int]]:
    """``(broken sentences, seed)`` of every admissible draw among ``seeds``, best first."""
    found = []
    for seed in range(seeds):
        d = make_cases.draw(seed)
        if 5 <= len(d) <= 6 and d[1].appear_slot <= 500:
            found.append((narrative.violation([t.target() for t in d]), seed))
    return sorted(found)


def _stds(n: int) -> np.ndarray:
    """Per-coordinate scales of the search vector: slot grid (100 slots), km, rad, m/s, rad per
    target; then log SNR0, km, rad."""
    return np.array([3.0, 1.0, 0.15, 0.15, 0.15] * n + [0.15, 1.0, 0.15])


def repair(start: Sequence[Spawn], evals: int, seed: int) -> tuple[list[Spawn], float]:
    """The draw moved, as little as it takes, until the paper's account holds of it (CMA-ES on
    the account's shortfall plus the squared scaled distance from the draw; no simulation).
    Returns the targets and their remaining shortfall (0 when the account holds)."""
    import cma

    n = len(start)
    x0 = encode(start, BEFORE_SNR0, START_ARC)[: 5 * n]
    stds = _stds(n)[: 5 * n]

    def objective(x: np.ndarray) -> float:
        targets, _, _ = decode([*x, 0.0, 0.0, 0.0], n)
        return 10.0 * narrative.shortfall([t.target() for t in ordered(targets)]) + 1e-3 * float(np.sum(((x - x0) / stds) ** 2))

    es = cma.CMAEvolutionStrategy(x0, 1.0, {"CMA_stds": stds, "seed": seed + 1, "maxfevals": evals, "verbose": -9})
    es.optimize(objective)
    targets, _, _ = decode([*es.result.xbest, 0.0, 0.0, 0.0], n)
    targets = ordered(targets)
    return targets, narrative.shortfall([t.target() for t in targets], safety=0.0)


def _free(block: str, n: int, hold_snr0: bool = False) -> np.ndarray:
    """Indices of the search vector that ``block`` moves (SNR0's only if not held)."""
    parts, _ = BLOCKS[block]
    free = list(range(5 * n)) if "targets" in parts else []
    free += [5 * n] if "snr0" in parts and not hold_snr0 else []
    free += [5 * n + 1, 5 * n + 2] if "arc" in parts else []
    return np.array(free)


def refine(
    block: str,
    start: Sequence[Spawn],
    snr0: float,
    arc: Arc,
    stage: tuple[int, float, int, int],
    seed: int,
    log: Any,
    hold_snr0: bool = False,
    band: float = 0.0,
) -> tuple[list[Spawn], float, Arc, float]:
    """CMA-ES on ``block``'s coordinates from the start point, the others held; returns the
    best targets, SNR0, arc and loss seen."""
    import cma

    episodes, sigma, evals, popsize = stage
    n = len(start)
    full = encode(start, snr0, arc)
    free = _free(block, n, hold_snr0)
    cases = BLOCKS[block][1]

    def embed(z: Sequence[float]) -> np.ndarray:
        x = full.copy()
        x[free] = z
        return x

    options = {"CMA_stds": _stds(n)[free], "seed": seed + 1, "maxfevals": evals, "verbose": -9, "tolfun": 1e-6}
    es = cma.CMAEvolutionStrategy(full[free], sigma, options | ({"popsize": popsize} if popsize else {}))
    # The start point competes too: a restart that finds nothing better keeps it.
    best = (loss(*decode(full, n), episodes, cases, band)[0], full)
    t_start = time.time()
    while not es.stop():
        zs = es.ask()
        fs = []
        for z in zs:
            x = embed(z)
            f, _ = loss(*decode(x, n), episodes, cases, band)
            fs.append(f)
            if f < best[0]:
                best = (f, x)
        es.tell(zs, fs)
        log(f"{block} eval {es.countevals:5d}  best {best[0]:.5f}  gen median {np.median(fs):.4f}  {time.time() - t_start:.0f} s")
    targets, s, a = decode(best[1], n)
    return ordered(targets), s, a, best[0]


def cells_of_json(cells: dict[str, dict[str, float]]) -> dict[tuple[str, str], float]:
    """A record's ``{case: {RULE: utility}}`` cells keyed ``(case, rule)``, as the search keys them."""
    return {(c, r.lower()): v for c, row in cells.items() for r, v in row.items()}


def _cells_json(cells: dict[tuple[str, str], float]) -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for (case, rule), v in cells.items():
        out.setdefault(case, {})[rule.upper()] = v
    return out


#: The search's three stages, each EPISODES:SIGMA:EVALS of CMA-ES from the previous one's best.
#: ``final`` searches the draw again around the joint stage's best (at the rounded SNR0) with
#: twice CMA-ES's default population; a restart at step 1.0 found nothing better in 476
#: evaluations.
STAGES = {"arc": "2:1.0:300", "draw": "2:1.0:1500", "all": "4:0.3:300", "final": "2:0.3:600:28"}
STAGE_BLOCK = {"arc": "arc", "draw": "draw", "all": "all", "final": "draw"}


def _stage(text: str) -> tuple[int, float, int, int]:
    """``EPISODES:SIGMA:EVALS[:POPSIZE]`` as a stage (popsize 0: CMA-ES's default)."""
    try:
        parts = text.split(":")
        if len(parts) not in (3, 4):
            raise ValueError
        stage = int(parts[0]), float(parts[1]), int(parts[2]), int(parts[3]) if len(parts) == 4 else 0
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected EPISODES:SIGMA:EVALS[:POPSIZE], got {text!r}") from None
    if stage[0] < 1 or stage[1] <= 0 or stage[2] < 0 or stage[3] < 0:
        raise argparse.ArgumentTypeError(f"episodes must be positive, sigma above 0, evaluations not negative: {text!r}")
    return stage


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=300_000, help="spawn-model seeds to search (default 300000)")
    p.add_argument("--candidates", type=int, default=16, help="least-broken draws evaluated (default 16)")
    for block, default in STAGES.items():
        p.add_argument(
            f"--{block}-stage",
            type=_stage,
            default=_stage(default),
            help=f"CMA-ES on {', '.join(BLOCKS[STAGE_BLOCK[block]][0])} as EPISODES:SIGMA:EVALS[:POPSIZE] "
            f"(default {default}; 0 evaluations skip it)",
        )
    p.add_argument("--cma-seed", type=int, default=0)
    p.add_argument("--snr0", type=float, default=None, help="hold SNR0 at this value (linear) instead of fitting it")
    p.add_argument(
        "--band",
        type=float,
        default=0.0,
        help="percent: score only each cell's misfit beyond this band (the issue's bar is 10); "
        "default 0, the mean squared log-ratio",
    )
    p.add_argument("--with-arc", action="store_true", help="with --from-record: refit the arc (the arc stage) before the draw")
    p.add_argument(
        "--from-record",
        action="store_true",
        help="search the draw again from the committed record (the final stage's options) and add it to the record's refinements",
    )
    p.add_argument("--write", action="store_true", help="write the record, the case files and the docs page")
    args = p.parse_args(argv)
    if not 0.0 <= args.band < 100.0:
        p.error(f"--band is a percentage in [0, 100), got {args.band}")
    band = math.log1p(args.band / 100.0)

    def log(msg: str) -> None:
        print(msg, flush=True)

    def stage(name: str, targets: list[Spawn], snr0: float, arc: Arc, k: int) -> tuple[list[Spawn], float, Arc, float]:
        spec = getattr(args, f"{name}_stage")
        if spec[2] == 0:
            return targets, snr0, arc, math.nan
        log(f"stage {name}: {spec[2]} evaluations of {spec[0]} episodes, step {spec[1]:g}")
        return refine(STAGE_BLOCK[name], targets, snr0, arc, spec, args.cma_seed + k, log, args.snr0 is not None, band)

    before = utilities(make_cases.draw(BEFORE_SEED), BEFORE_SNR0, BEFORE_ARC, 10, REPORTED)
    log(f"before: loss {cell_loss(before):.4f}")
    if args.from_record:
        # A further search of the draw from the committed record, listed in its refinements.
        targets, arc, record = make_cases.read_record()
        done = record["search"].setdefault("refinements", [])
        seed = args.cma_seed + 4 + 2 * len(done)
        entry: dict[str, Any] = {"final_stage": args.final_stage, "cma_seed": seed}
        entry |= {"band_percent": args.band} if args.band else {}
        snr0 = record["snr0"]
        if args.with_arc and (args.snr0 is None or args.snr0 == snr0):
            entry |= {"arc_stage": args.arc_stage}
            targets, snr0, arc, _ = stage("arc", targets, snr0, arc, seed + 1 - args.cma_seed)
        elif args.snr0 is not None and args.snr0 != snr0:
            # SNR0 held at another value: the arc first (Case III's cells move with SNR0), then the draw.
            from_loss = cell_loss(cells_of_json(record["cells"]))
            entry |= {"snr0": args.snr0, "from_snr0": snr0, "from_loss": from_loss, "arc_stage": args.arc_stage}
            targets, snr0, arc, _ = stage("arc", targets, args.snr0, arc, seed + 1 - args.cma_seed)
        targets, snr0, arc, f = stage("final", targets, snr0, arc, seed - args.cma_seed)
        done.append(entry | {"loss": f})
        _finish(targets, snr0, arc, record, before, args.write, log)
        return
    # Case III depends on SNR0 and the arc alone, and pins SNR0 (the draw can absorb any scale).
    start_snr0 = BEFORE_SNR0 if args.snr0 is None else args.snr0
    _, snr0, arc, _ = stage("arc", make_cases.draw(BEFORE_SEED), start_snr0, START_ARC, 0)
    log(f"SNR0 {snr0:.4f}, {arc}")
    ranked = seed_search(args.seeds)
    log(f"{len(ranked)} admissible draws; least broken: {ranked[: args.candidates]}")
    scored = []
    episodes, cases = args.draw_stage[0], BLOCKS["draw"][1]
    for broken, seed in ranked[: args.candidates]:
        repaired, short = repair(make_cases.draw(seed), 3000, args.cma_seed)
        if short > 0:
            log(f"seed {seed}: {broken} broken, the account still falls {short:.3f} short after repair")
            continue
        f = loss(repaired, snr0, arc, episodes, cases)[0]
        scored.append((f, seed, broken, [asdict(t) for t in repaired]))
        log(f"seed {seed}: {broken} broken, repaired; loss {f:.4f}")
    if not scored:
        raise SystemExit("no candidate draw could be repaired to hold the paper's account; search more --seeds")
    f0, seed, _, start = min(scored, key=lambda c: c[0])
    targets = [Spawn(**t) for t in start]
    targets, snr0, arc, f = stage("draw", targets, snr0, arc, 1)
    targets, snr0, arc, f_all = stage("all", targets, snr0, arc, 2)
    f = f if math.isnan(f_all) else f_all
    # Four digits: the value the code's default holds (measurement.snr0); the last stage, which
    # moves the draw only, is searched at it.
    unrounded, snr0 = snr0, (float(f"{snr0:.4g}") if args.snr0 is None else snr0)
    targets, snr0, arc, f_final = stage("final", targets, snr0, arc, 3)
    f = f if math.isnan(f_final) else f_final
    log(f"seed {seed}: loss {f0:.4f} → {f:.4f}")
    record = {
        "provenance": f"spawn-model draw of numpy seed {seed}, refined by CMA-ES",
        "seed": seed,
        "drawn_targets": [asdict(t) for t in make_cases.draw(seed)],
        "search": vars(args)
        | {
            "admissible_draws": len(ranked),
            "candidates": [c[:3] for c in scored],
            "start": start,
            "loss": f,
            "snr0_after_all_stage": unrounded,
        },
    }
    _finish(targets, snr0, arc, record, before, args.write, log)


def _finish(targets: list[Spawn], snr0: float, arc: Arc, record: dict[str, Any], before: dict, write: bool, log: Any) -> None:
    """Evaluates the result on 10 episodes, completes the record and (``write``) writes it, the
    case files and the report."""
    after = utilities(targets, snr0, arc, 10, REPORTED)
    log(f"10 episodes: loss {cell_loss(after):.4f}; SNR0 {snr0:.4f}; {arc}")
    for c in narrative.checks([t.target() for t in targets]):
        log(f"  {'ok ' if c.holds else 'NO '} {c.name}: {c.measured}")
    record |= {
        "snr0": snr0,
        "arc": asdict(arc),
        "targets": [asdict(t) for t in targets],
        "before": {"seed": BEFORE_SEED, "snr0": BEFORE_SNR0, "arc": asdict(BEFORE_ARC), "cells": _cells_json(before)},
        "cells": _cells_json(after),
        "paper": _cells_json(PAPER),
    }
    text = json.dumps(record, indent=2)
    log(text)
    if write:
        files.write_text(make_cases.RECORD, text + "\n")
        make_cases.write_cases(targets, arc, record["provenance"])
        from cdrl.scenarios import calibration_report

        calibration_report.write(ROOT / "docs")


if __name__ == "__main__":
    main()
