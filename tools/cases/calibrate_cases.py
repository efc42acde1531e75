"""Calibrates the paper's unstated case parameters on its published baseline numbers.

Run from the repository root (``pip install cma`` first; it is in the ``dev`` extra)::

    python -m tools.cases.calibrate_cases --case4 shared
    python -m tools.cases.calibrate_cases --case4 own --write

The paper fixes the spawn model, the asset, the weights, the interference regions, Case III's
targets 3 and 5 and its arc rates, and every Table 2 parameter; it does not give the draw of
its frozen test episodes, the tracking SNR0, or the radius and span of Case III's arc. This
script chooses those so that EA, DA and OA reproduce the paper's Table "Comparison of Achieved
Utility Function Values" (12 cells), **under every sentence the paper writes about its
episodes** (``narrative.SENTENCES``), and nothing else: **no learned agent is ever evaluated
here** — the agents are tested on these cases, and fitting the cases to them would be training
on the test.

The sentences are constraints, never a score: a candidate that breaks one is worse than every
candidate that keeps them all (its objective is :data:`INFEASIBLE` plus how far it falls short,
a slope back), so the Table is fitted only among episodes the paper's account allows.

``--case4 shared`` keeps Case IV on Case I's episode (the paper's "Case I's targets" reading);
``--case4 own`` gives Case IV a draw of its own, bound by its own sentences (targets 2 and 3
inside regions 1 and 2), as its own trajectory figure allows. docs/case-calibration.md records
both searches and why one was chosen.

1. **Case III first.** Its cells depend on SNR0 and the arc alone, so CMA-ES moves log SNR0,
   the arc's radius (2–15 km) and half-span (5–85°) on them; three cells pin SNR0, which a draw
   with 25 numbers could absorb at any value.
2. **Seed search.** Spawn-model episodes (``make_cases.draw``, numpy seeds ``0 … seeds − 1``)
   holding exactly five targets, labelled by the order the sentences imply (:func:`labelled`),
   ranked by how many sentences they break; the ``candidates`` least broken are each moved until
   every sentence holds (CMA-ES on the shortfall and the distance from the draw, no
   simulation) and scored with the baselines.
3. **Refinement.** CMA-ES moves the best candidate's targets inside the spawn model's ranges
   (appearance on the 100-slot grid, range 5–15 km, speed 0.5–2 m/s, any azimuth and heading),
   then everything together with SNR0 and the arc, then the draw again at SNR0 rounded to four
   digits. Loss: the mean over the 12 cells of log(ours / paper)², plus a hinge on each of the
   paper's orderings (OA best in every case; DA above EA except in Case IV, where the paper has
   DA slightly below EA).
4. **Writing** (``--write``): ``case_calibration.json`` (the record, with the calibration it
   replaces as "before"), the case files (``make_cases``) and ``docs/case-calibration.md``.

Case III's column is fitted with the slow arc target (ω = 0.005 rad/s): only the slow variant is
the paper's plain Case III; the fast file shares the arc and is reported beside it. The baselines
run inside the Rust core (``cdrl.rollouts.collect``), ``episodes`` noise episodes per evaluation
during the search and 10 for the record.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from tools.cases import DOCS, calibration_report, make_cases, narrative
from tools.cases.make_cases import Arc, Spawn
from tools.cases.paper_cells import (
    ARC_COST_MARGIN,
    FITTED,
    HALF_SPAN_RAD,
    INFEASIBLE,
    PAPER,
    RADIUS_M,
    REPORTED,
    RULES,
    Params,
    binding,
    cell_loss,
    json_of_cells,
    params_of,
    utilities,
)

ORDER_PENALTY = 10.0
#: The order of appearance the sentences imply, as the paper's numbers of a five-target draw's
#: targets sorted by appearance: target 2 alone first, targets 1 and 3 from about slot 2000
#: (either first), target 5 from about 6000, target 4 last (alone at the end).
SCHEDULES = ((2, 1, 3, 5, 4), (2, 3, 1, 5, 4))


def _reflect(x: float, lo: float, hi: float) -> float:
    """``x`` folded into ``[lo, hi]`` by reflection at the bounds (continuous, so CMA-ES can
    search an unbounded space): the spawn model's ranges are hard limits."""
    u = (x - lo) / (hi - lo) % 2.0
    return lo + (hi - lo) * (2.0 - u if u > 1.0 else u)


def _decode_targets(x: Sequence[float] | np.ndarray) -> tuple[Spawn, ...]:
    """Five targets from 25 numbers (slot / 100, km, rad, m/s, rad each), labelled 1 … 5."""
    out = []
    for k, label in enumerate(narrative.LABELS):
        slot, r, az, v, hd = (float(c) for c in x[5 * k : 5 * k + 5])
        out.append(
            Spawn(
                label=label,
                appear_slot=round(_reflect(slot, 0.0, 99.0)) * 100,
                range_m=_reflect(r, 5.0, 15.0) * 1e3,
                azimuth_rad=az % (2 * math.pi),
                speed_mps=_reflect(v, 0.5, 2.0),
                heading_rad=hd % (2 * math.pi),
            )
        )
    return tuple(out)


def _encode_targets(targets: Sequence[Spawn]) -> list[float]:
    by_label = {t.label: t for t in targets}
    x: list[float] = []
    for label in narrative.LABELS:
        t = by_label[label]
        x += [t.appear_slot / 100.0, t.range_m / 1e3, t.azimuth_rad, t.speed_mps, t.heading_rad]
    return x


def decode(x: Sequence[float] | np.ndarray, own4: bool) -> Params:
    """The parameters of a search vector: Case I's targets (25 numbers), Case IV's (25 more
    where ``own4``), then log SNR0, the arc's radius in km and half-span in rad."""
    x = [float(v) for v in x]
    n = 25 * (2 if own4 else 1)
    arc = Arc(
        radius_m=_reflect(x[n + 1], RADIUS_M[0] / 1e3, RADIUS_M[1] / 1e3) * 1e3,
        half_span_rad=_reflect(x[n + 2], *HALF_SPAN_RAD),
    )
    return Params(_decode_targets(x[:25]), math.exp(x[n]), arc, _decode_targets(x[25:50]) if own4 else None)


def encode(p: Params) -> np.ndarray:
    """The search vector of :func:`decode`."""
    x = _encode_targets(p.targets) + ([] if p.case4 is None else _encode_targets(p.case4))
    return np.array([*x, math.log(p.snr0), p.arc.radius_m / 1e3, p.arc.half_span_rad])


#: With a band, the plain loss's share of the search objective: it only breaks ties between
#: fits with the same cells outside the band, towards the paper's values.
BAND_TIE_BREAK = 0.1


def search_loss(cells: dict[tuple[str, str], float], band: float) -> float:
    """The cells' part of the search objective: the plain loss, or (``band`` > 0, a log-ratio)
    the loss beyond the band plus :data:`BAND_TIE_BREAK` of the plain one."""
    if band <= 0.0:
        return cell_loss(cells)
    return cell_loss(cells, band) + BAND_TIE_BREAK * cell_loss(cells)


#: The room (log-ratio) the search asks each ordering to hold with: a search scored on two
#: episodes must keep them on the record's ten (the paper's closest, Case IV's DA below EA, is
#: 0.36 %).
ORDER_MARGIN = 0.002


def _order_hinge(cells: dict[tuple[str, str], float]) -> float:
    """Sum of how far (in log-ratio) each ordering falls short of holding by :data:`ORDER_MARGIN`."""
    h = 0.0
    m = ORDER_MARGIN
    for case in (c for c in FITTED if (c, "ea") in cells):
        ea, da, oa = (math.log(-cells[case, r]) for r in RULES)  # log cost: lower is better
        h += max(0.0, oa - da + m) + max(0.0, oa - ea + m)
        h += max(0.0, ea - da + m) if case == "case4" else max(0.0, da - ea + m)
    if ("case3_fast", "ea") in cells and ("case3_slow", "ea") in cells:
        h += sum(max(0.0, ARC_COST_MARGIN + m - math.log(cells["case3_fast", r] / cells["case3_slow", r])) for r in RULES)
    return h


def fast_penalty(cells: dict[tuple[str, str], float]) -> float:
    """The fast variant shares the arc: it must stay a tracking problem (the CV-EKF losing the
    arc target, not diverging): every baseline within 3× its slow-case cost."""
    if ("case3_fast", "ea") not in cells:
        return 0.0
    ratio = max(cells["case3_fast", r] / cells["case3_slow", r] for r in RULES)
    return max(0.0, math.log(ratio / 3.0))


#: What each block of the search moves and the cases it is scored on. Case III's cells depend
#: on SNR0 and the arc only; Case I's and II's on SNR0 and Case I's episode; Case IV's on SNR0
#: and its own episode where it has one (``draw`` scores it too where it shares Case I's).
BLOCKS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "arc": (("snr0", "arc"), ("case3_slow", "case3_fast")),
    "draw": (("targets",), ("case1", "case2", "case4")),
    "draw4": (("case4",), ("case4",)),
    "all": (("targets", "case4", "snr0", "arc"), REPORTED),
}


def block_cases(block: str, own4: bool) -> tuple[str, ...]:
    cases = BLOCKS[block][1]
    return tuple(c for c in cases if not (own4 and block == "draw" and c == "case4"))


def loss(
    p: Params, episodes: int, cases: Sequence[str] = REPORTED, band: float = 0.0
) -> tuple[float, dict[tuple[str, str], float]]:
    """The search's objective on ``cases`` and the cells behind it. The sentences of every
    episode these cases run on are constraints: one broken makes the candidate infeasible (no
    simulation is run then)."""
    touched = {"case1"} if {"case1", "case2"} & set(cases) or ("case4" in cases and p.case4 is None) else set()
    touched |= {"case4"} if "case4" in cases and p.case4 is not None else set()
    short = sum(p.shortfall(e, safety=0.0) for e in touched)
    if {"case3_slow", "case3_fast"} & set(cases):
        short += narrative.arc_shortfall(p.arc.half_span_rad, p.arc.centre_rad, safety=0.0)
    if short > 0.0:
        return INFEASIBLE + short, {}
    cells = utilities(p, episodes, cases)
    return search_loss(cells, band) + ORDER_PENALTY * _order_hinge(cells) + fast_penalty(cells), cells


def labelled(draw: Sequence[Spawn], episode: str) -> tuple[Spawn, ...]:
    """A five-target draw labelled by the sentences. Case I's episode: each of
    :data:`SCHEDULES` applied to the targets in order of appearance, the one breaking fewer
    sentences (then falling shorter) kept. Case IV's own episode: target 2 is the one longest
    inside region 1, target 3 the one longest inside region 2 of the rest, and the others 1, 4,
    5 in order of appearance."""
    order = sorted(draw, key=lambda t: t.appear_slot)
    if episode == "case1":
        options = [tuple(make_cases.relabel(order, s)) for s in SCHEDULES]
        sentences = narrative.sentences_for("case1")

        def rank(ts: tuple[Spawn, ...]) -> tuple[int, float]:
            targets = [t.target() for t in ts]
            return narrative.violation(targets, sentences), narrative.shortfall(targets, sentences)

        return min(options, key=rank)
    inside = [[narrative.trajectory(t.target()).slots_in(box) for t in order] for box in (narrative.REGION_1, narrative.REGION_2)]
    two = int(np.argmax(inside[0]))
    three = max((k for k in range(len(order)) if k != two), key=lambda k: inside[1][k])
    rest = iter((1, 4, 5))
    labels = [2 if k == two else 3 if k == three else next(rest) for k in range(len(order))]
    return tuple(make_cases.relabel(order, labels))


def seed_search(seeds: int, episode: str, own4: bool) -> list[tuple[int, int]]:
    """``(broken sentences, seed)`` of every five-target draw among ``seeds``, labelled by
    :func:`labelled`, best first."""
    sentences = binding(episode, own4)
    found = []
    for seed in range(seeds):
        d = make_cases.draw(seed)
        if len(d) == len(narrative.LABELS):
            found.append((narrative.violation([t.target() for t in labelled(d, episode)], sentences), seed))
    return sorted(found)


def _stds() -> np.ndarray:
    """Per-coordinate scales of one episode's search vector: slot grid (100 slots), km, rad,
    m/s, rad per target."""
    return np.array([3.0, 1.0, 0.15, 0.15, 0.15] * len(narrative.LABELS))


def repair(
    start: Sequence[Spawn], sentences: Sequence[narrative.Sentence], evals: int, seed: int
) -> tuple[tuple[Spawn, ...], float]:
    """The draw moved, as little as it takes, until every one of ``sentences`` holds (CMA-ES on
    the shortfall plus the squared scaled distance from the draw; no simulation). Returns the
    targets and their remaining shortfall (0 when the account holds)."""
    import cma

    x0 = np.array(_encode_targets(start))
    stds = _stds()

    def objective(x: np.ndarray) -> float:
        targets = [t.target() for t in _decode_targets(x)]
        return 10.0 * narrative.shortfall(targets, sentences) + 1e-3 * float(np.sum(((x - x0) / stds) ** 2))

    es = cma.CMAEvolutionStrategy(x0, 1.0, {"CMA_stds": stds, "seed": seed + 1, "maxfevals": evals, "verbose": -9})
    es.optimize(objective)
    targets = _decode_targets(es.result.xbest)
    return targets, narrative.shortfall([t.target() for t in targets], sentences, safety=0.0)


def _free(block: str, own4: bool, hold_snr0: bool = False) -> np.ndarray:
    """Indices of the search vector that ``block`` moves (SNR0's only if not held)."""
    parts, _ = BLOCKS[block]
    n = 50 if own4 else 25
    free = list(range(25)) if "targets" in parts else []
    free += list(range(25, 50)) if "case4" in parts and own4 else []
    free += [n] if "snr0" in parts and not hold_snr0 else []
    free += [n + 1, n + 2] if "arc" in parts else []
    return np.array(free)


def _scales(own4: bool) -> np.ndarray:
    return np.concatenate([_stds(), _stds() if own4 else [], [0.15, 1.0, 0.15]])


def refine(
    block: str,
    start: Params,
    stage: tuple[int, float, int, int],
    seed: int,
    log: Callable[[str], None],
    hold_snr0: bool = False,
    band: float = 0.0,
) -> tuple[Params, float]:
    """CMA-ES on ``block``'s coordinates from the start point, the others held; returns the
    best parameters and loss seen (the start competes too: a run that finds nothing better
    keeps it)."""
    import cma

    episodes, sigma, evals, popsize = stage
    own4 = start.case4 is not None
    full = encode(start)
    free = _free(block, own4, hold_snr0)
    cases = block_cases(block, own4)

    def embed(z: Sequence[float]) -> np.ndarray:
        x = full.copy()
        x[free] = z
        return x

    options = {"CMA_stds": _scales(own4)[free], "seed": seed + 1, "maxfevals": evals, "verbose": -9, "tolfun": 1e-6}
    es = cma.CMAEvolutionStrategy(full[free], sigma, options | ({"popsize": popsize} if popsize else {}))
    best = (loss(decode(full, own4), episodes, cases, band)[0], full)
    t_start = time.time()
    while not es.stop():
        zs = es.ask()
        fs = []
        for z in zs:
            x = embed(z)
            f, _ = loss(decode(x, own4), episodes, cases, band)
            fs.append(f)
            if f < best[0]:
                best = (f, x)
        es.tell(zs, fs)
        feasible = sum(f < INFEASIBLE for f in fs)
        log(
            f"{block} eval {es.countevals:5d}  best {best[0]:.5f}  gen median {np.median(fs):.4f}  "
            f"feasible {feasible}/{len(fs)}  {time.time() - t_start:.0f} s"
        )
    return decode(best[1], own4), best[0]


#: The search's stages, each EPISODES:SIGMA:EVALS[:POPSIZE] of CMA-ES from the previous one's best.
STAGES = {"arc": "2:1.0:300", "draw": "2:1.0:1500", "draw4": "2:1.0:1000", "all": "2:0.3:400", "final": "2:0.3:600:28"}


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


def _rounded(p: Params) -> Params:
    """``p`` with SNR0 at four digits, the precision the code's default holds (the last stage
    searches the draws at it)."""
    return replace(p, snr0=float(f"{p.snr0:.4g}"))


def _candidate(
    episode: str, seeds: int, candidates: int, own4: bool, score: Callable[[tuple[Spawn, ...]], float], log: Callable[[str], None]
) -> tuple[tuple[Spawn, ...], dict[str, Any]]:
    """The best repaired draw for ``episode`` and what the seed search saw."""
    sentences = binding(episode, own4)
    ranked = seed_search(seeds, episode, own4)
    log(f"{episode}: {len(ranked)} five-target draws; least broken: {ranked[:candidates]}")
    scored = []
    for broken, seed in ranked[:candidates]:
        repaired, short = repair(labelled(make_cases.draw(seed), episode), sentences, 3000, seed)
        if short > 0:
            log(f"  seed {seed}: {broken} broken, {short:.3f} short after repair")
            continue
        f = score(repaired)
        scored.append((f, seed, broken, [asdict(t) for t in repaired]))
        log(f"  seed {seed}: {broken} broken, repaired; loss {f:.4f}")
    if not scored:
        raise SystemExit(f"no candidate draw for {episode} could be repaired to hold the sentences; search more --seeds")
    f, seed, _, start = min(scored, key=lambda c: c[0])
    info = {
        "seed": seed,
        "drawn_targets": [asdict(t) for t in labelled(make_cases.draw(seed), episode)],
        "five_target_draws": len(ranked),
        "candidates": [c[:3] for c in scored],
        "start": start,
    }
    return tuple(Spawn(**t) for t in start), info


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--case4", choices=("shared", "own"), help="Case IV on Case I's episode, or on its own draw (to search)")
    p.add_argument("--seeds", type=int, default=200_000, help="spawn-model seeds to search (default 200000)")
    p.add_argument("--candidates", type=int, default=12, help="least-broken draws repaired and scored (default 12)")
    for block, default in STAGES.items():
        p.add_argument(
            f"--{block}-stage", type=_stage, default=_stage(default), help=f"EPISODES:SIGMA:EVALS[:POPSIZE] (default {default})"
        )
    p.add_argument("--cma-seed", type=int, default=0)
    p.add_argument("--snr0", type=float, default=None, help="hold SNR0 at this value (linear) instead of fitting it")
    p.add_argument("--band", type=float, default=0.0, help="percent: score only each cell's misfit beyond this band")
    p.add_argument("--out", type=Path, default=None, help="also write the record here (a JSON file), whatever --write says")
    p.add_argument("--write", action="store_true", help="write the record, the case files and the docs page")
    p.add_argument(
        "--start",
        type=Path,
        default=None,
        help="refine a search's record (an --out file): no arc stage and no seed search, then the all and final stages",
    )
    p.add_argument("--adopt", type=Path, default=None, help="no search: commit this record (an --out file) as with --write")
    p.add_argument("--alternative", type=Path, default=None, help="with --adopt: the other --case4 search's record")
    p.add_argument("--tried", type=Path, nargs="*", default=[], help="with --adopt: refinements (--start) tried and not adopted")
    args = p.parse_args(argv)
    if args.adopt is not None:
        adopt(args.adopt, args.alternative, args.tried)
        return
    if args.case4 is None:
        p.error("--case4 shared or --case4 own is needed to search")
    if not 0.0 <= args.band < 100.0:
        p.error(f"--band is a percentage in [0, 100), got {args.band}")
    band = math.log1p(args.band / 100.0)
    own4 = args.case4 == "own"
    hold = args.snr0 is not None

    def log(msg: str) -> None:
        print(msg, flush=True)

    def stage(name: str, block: str, params: Params, k: int) -> Params:
        spec = getattr(args, f"{name}_stage")
        if spec[2] == 0:
            return params
        log(f"stage {name} ({block}): {spec[2]} evaluations of {spec[0]} episodes, step {spec[1]:g}")
        out, f = refine(block, params, spec, args.cma_seed + k, log, hold, band)
        losses[f"{name} ({block})"] = f
        return out

    losses: dict[str, float] = {}
    if args.start is not None:
        started: dict[str, Any] = json.loads(args.start.read_text(encoding="utf-8"))
        params = params_of(started)
        if (params.case4 is not None) != own4:
            p.error(f"{args.start} is a --case4 {started['case4_episode']} record")
        refinements = started["search"].setdefault("refinements", [])
        k = 6 + 3 * len(refinements)
        params = stage("all", "all", params, k)
        params = params if hold else _rounded(params)
        params = stage("final", "draw", params, k + 1)
        if own4:
            params = stage("final", "draw4", params, k + 2)
        stages = {name: getattr(args, f"{name}_stage") for name in ("all", "final")}
        refinements.append(
            {"stages": stages, "cma_seeds": [args.cma_seed + k + i for i in range(3)], "losses": losses}
            | ({"band_percent": args.band} if args.band else {})
        )
        _finish(params, started, json.loads(json.dumps(started["before"])), args.write, args.out, log)
        return
    # The calibration this one replaces: the "before" of the record, and the search's start.
    before = json.loads(make_cases.RECORD.read_text(encoding="utf-8"))
    old_arc = Arc(**before["arc"])
    start_snr0 = before["snr0"] if args.snr0 is None else args.snr0
    # Case III first: it pins SNR0 (the placeholder episode is not scored in this block).
    params = Params(_decode_targets(np.zeros(25)), start_snr0, old_arc)
    params = stage("arc", "arc", params, 0)
    log(f"SNR0 {params.snr0:.4f}, {params.arc}")
    cases1 = ("case1", "case2") if own4 else ("case1", "case2", "case4")
    targets, info1 = _candidate(
        "case1",
        args.seeds,
        args.candidates,
        own4,
        # Where Case IV has its own episode, Case I's answers to its own sentences only (the
        # candidate stands in for Case IV's, which these cases do not run).
        lambda ts: loss(replace(params, targets=ts, case4=ts if own4 else None), args.draw_stage[0], cases1)[0],
        log,
    )
    case4 = None
    info4: dict[str, Any] | None = None
    if own4:
        case4, info4 = _candidate(
            "case4",
            args.seeds,
            args.candidates,
            own4,
            lambda ts: loss(replace(params, targets=targets, case4=ts), args.draw4_stage[0], ("case4",))[0],
            log,
        )
    params = replace(params, targets=targets, case4=case4)
    params = stage("draw", "draw", params, 1)
    if own4:
        params = stage("draw4", "draw4", params, 2)
    params = stage("all", "all", params, 3)
    unrounded = params.snr0
    params = params if hold else _rounded(params)
    params = stage("final", "draw", params, 4)
    if own4:
        params = stage("final", "draw4", params, 5)
    record: dict[str, Any] = {
        "provenance": f"spawn-model draw of numpy seed {info1['seed']}, refined by CMA-ES under the paper's sentences",
        "case4_episode": args.case4,
        "seed": info1["seed"],
        "drawn_targets": info1["drawn_targets"],
        "search": {k: v for k, v in vars(args).items() if k not in ("out", "write")}
        | {
            "case1": {k: v for k, v in info1.items() if k not in ("seed", "drawn_targets")},
            "losses": losses,
            "snr0_unrounded": unrounded,
        },
    }
    if info4 is not None:
        record |= {"case4_seed": info4["seed"], "case4_drawn_targets": info4["drawn_targets"]}
        record["search"]["case4"] = {k: v for k, v in info4.items() if k not in ("seed", "drawn_targets")}
    _finish(params, record, before, args.write, args.out, log)


def adopt(path: Path, alternative: Path | None = None, tried: Sequence[Path] = ()) -> None:
    """Commits the record of a search (``--out``): the record (with the other search's cells
    and loss as ``alternative``, and the refinements ``tried`` and not adopted), the case files
    and the report."""
    record = json.loads(path.read_text(encoding="utf-8"))
    if alternative is not None:
        other = json.loads(alternative.read_text(encoding="utf-8"))
        record["alternative"] = {k: other[k] for k in ("case4_episode", "snr0", "arc", "cells", "search")}
    record["tried"] = []
    for t in tried:
        other = json.loads(t.read_text(encoding="utf-8"))
        record["tried"].append({"refinement": other["search"]["refinements"][-1], "snr0": other["snr0"], "cells": other["cells"]})
    p = params_of(record)
    for episode in p.episodes():
        broken = [c.name for c in p.checks(episode) if not c.holds]
        if broken:
            raise SystemExit(f"{path}: {episode}'s episode breaks {', '.join(broken)}; not adopted")
    _commit(record, p)


def _commit(record: dict[str, Any], p: Params) -> None:
    """Writes the record, the case files from it and the report."""
    files.write_text(make_cases.RECORD, json.dumps(record, indent=2) + "\n")
    make_cases.write_cases(p.targets, p.arc, record["provenance"], case4_targets=p.case4)
    calibration_report.write(DOCS)


def _finish(
    p: Params, record: dict[str, Any], before: dict[str, Any], write: bool, out: Path | None, log: Callable[[str], None]
) -> None:
    """Evaluates the result on 10 episodes, completes the record and writes it (``write``: the
    record, the case files and the report; ``out``: the record alone)."""
    after = utilities(p, 10, REPORTED)
    log(f"10 episodes: loss {cell_loss(after):.4f}; SNR0 {p.snr0:.4f}; {p.arc}")
    for episode in p.episodes():
        for c in p.checks(episode):
            log(f"  {episode} {'ok ' if c.holds else 'NO '} {c.name}: {c.measured}")
    record |= {
        "snr0": p.snr0,
        "arc": asdict(p.arc),
        "targets": [asdict(t) for t in p.targets],
        "case4_targets": None if p.case4 is None else [asdict(t) for t in p.case4],
        "before": {k: before[k] for k in ("provenance", "snr0", "arc", "cells")} | {"targets": before["targets"]},
        "cells": json_of_cells(after),
        "paper": json_of_cells(PAPER),
    }
    text = json.dumps(record, indent=2)
    log(text)
    if out is not None:
        files.write_text(out, text + "\n")
    if write:
        _commit(record, p)


if __name__ == "__main__":
    main()
