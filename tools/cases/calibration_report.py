"""``docs/case-calibration.md`` and its figure, from the committed calibration record.

``calibrate_cases --write`` calls :func:`write`; so can anyone, without searching again, from the
repository root::

    python -m tools.cases.calibration_report
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from cdrl._core import Scenario
from cdrl.baselines import BASELINE_NAMES
from cdrl.rollouts import collect
from tools.cases import DOCS, make_cases, narrative, paper_cells

CASES = (("case1", "Case I"), ("case2", "Case II"), ("case3_slow", "Case III (slow)"), ("case4", "Case IV"))
RULES = BASELINE_NAMES
FIGURE = "figures/case-calibration-trajectories.png"


def outside_zones(xy: np.ndarray) -> np.ndarray:
    """Which positions (m, shape (k, 2)) have Case II's weight 1: beyond 10 km of the radar and the
    asset. Inside an interference region that is Case IV's noise Case II does not weigh (region
    2's corner at 10–11.2 km near (−5, 10) km, where a track pays the factor 10 at weight 1)."""
    r = np.hypot(xy[:, 0], xy[:, 1])
    d = np.hypot(xy[:, 0] - narrative.ASSET_M[0], xy[:, 1] - narrative.ASSET_M[1])
    return (r > narrative.ZONE_M) & (d > narrative.ZONE_M)


#: The dwells (s) a fixed-split method executes for one track: EA's δ T0 / k for k = 1 … 5 and,
#: for DA, anything in between (its share of δ T0 = 2.25 s by range).
FIXED_DWELLS_S = tuple(np.linspace(0.1, 2.25, 44))


def zone_excess_bound(snr0: float, grid: int = 61) -> dict[str, tuple[float, float, float, float]]:
    """The most a track-slot inside Case II's weighted zones can add to Case IV per m² it adds to
    Case II, for a method whose dwells are the same in the three cases (EA, DA): for each
    interference region of Case IV, the maximum over a ``grid × grid`` lattice of the region's
    points with a weight above 1 and over :data:`FIXED_DWELLS_S` of ``(c_f / c − 1) / (w − 1)``,
    with ``c`` OA's steady-state position cost (``cdrl._core.oa_track_cost``, the closed form a
    track's cost settles to at a fixed dwell) at the region's noise factor ``f`` and at 1, and
    ``w`` Case II's weight there (on the true position). Returns, per region (``"region 1"``,
    ``"region 2"``), that ratio and where it is reached: ``(ratio, x_m, y_m, dwell_s)``."""
    import tomllib

    from cdrl import _core, scenarios

    case4 = scenarios.load("case4", measurement={"snr0": snr0})
    regions = tomllib.loads(case4.to_toml())["interference"]
    out: dict[str, tuple[float, float, float, float]] = {}
    for k, box in enumerate(regions, start=1):
        xs = np.linspace(box["x_min_m"], box["x_max_m"], grid)
        ys = np.linspace(box["y_min_m"], box["y_max_m"], grid)
        xy = np.array([(x, y) for x in xs for y in ys if math.hypot(x, y) > 0])
        w = narrative.Trajectory(0, xy).weight()
        best = (0.0, math.nan, math.nan, math.nan)
        for (x, y), weight in zip(xy, w, strict=True):
            if weight <= 1.0:
                continue
            r = math.hypot(x, y)
            for tau in FIXED_DWELLS_S:
                plain = _core.oa_track_cost(tau, r, case4, 1.0)
                ratio = (_core.oa_track_cost(tau, r, case4, box["noise_factor"]) / plain - 1.0) / (weight - 1.0)
                if ratio > best[0]:
                    best = (float(ratio), float(x), float(y), float(tau))
        out[f"region {k}"] = best
    return out


def _scenario_texts(record: dict[str, Any]) -> dict[str, str]:
    """The case files' texts from a record, plus ``case4_plain``: Case IV's episode without its
    interference regions (Case I's file on Case IV's targets), the baseline its excess is over."""
    p = paper_cells.params_of(record)
    texts = make_cases.case_texts(p.targets, p.arc, case4_targets=p.case4)
    texts["case4_plain"] = make_cases.case_texts(p.targets if p.case4 is None else p.case4, p.arc)["case1"]
    return texts


def target_costs(record: dict[str, Any], case: str, rule: str = "ea", episodes: int = 4) -> dict[int, float]:
    """Each true target's tracks' weighted cost (m² per slot, mean over ``episodes`` episodes of
    seed 0 under ``rule`` at δ = 0.9) in ``case`` (a case name, or ``case4_plain``), by the
    paper's number (0: false tracks). They sum to the case's mean tracking cost (the missed-target
    term is not in them)."""
    from cdrl._core import Scenario, VecEnv

    text = _scenario_texts(record)[case]
    scenario = Scenario.from_toml(text, [("measurement.snr0", repr(float(record["snr0"])))])
    env = VecEnv(scenario, episodes, seed=0, observation="centralized", num_threads=1)
    env.reset(0)
    fractions = np.full(episodes, 0.9)
    sums: dict[int, float] = {}
    before: dict[str, np.ndarray] | None = None
    for _ in range(scenario.episode_slots):
        out = env.step(env.baseline_actions(rule, fractions, np.zeros(1)))
        tr = env.tracks()
        wc = np.where(tr["active"], tr["cost"] * tr["weight"], 0.0)
        for k in np.unique(tr["target_id"][tr["active"]]):
            sums[max(int(k), 0)] = sums.get(max(int(k), 0), 0.0) + float(wc[tr["target_id"] == k].sum())
        # A track deleted in this slot (its target gone) was costed before it went: the slot's
        # tracking cost holds it, ``tracks()`` no longer does.
        left = np.asarray(out["tracking_cost"]) - wc.sum(axis=1)
        for e in np.flatnonzero(np.abs(left) > 1e-9 * np.maximum(1.0, np.abs(out["tracking_cost"]))):
            assert before is not None, "a slot's cost not held by its tracks, and no track before it"
            gone = before["active"][e] & ~np.isin(before["target_id"][e], tr["target_id"][e][tr["active"][e]])
            assert gone.any(), "a slot's cost not held by its tracks, and no track deleted in it"
            shares = before["wc"][e][gone] / before["wc"][e][gone].sum()
            for k, share in zip(before["target_id"][e][gone], shares, strict=True):
                sums[max(int(k), 0)] = sums.get(max(int(k), 0), 0.0) + float(left[e] * share)
        before = {"active": tr["active"], "target_id": tr["target_id"], "wc": wc}
    return {k: v / (episodes * scenario.episode_slots) for k, v in sorted(sums.items())}


def excess_by_target(record: dict[str, Any], rule: str = "ea", episodes: int = 4) -> dict[str, dict[int, tuple[float, float]]]:
    """Where Cases II and IV's excess comes from: per target (the paper's number, 0 for false
    tracks), ``{"case2": {k: (Case I, II − I)}, "case4": {k: (plain, IV − plain)}}`` with
    "plain" Case IV's episode without its regions (Case I itself where the episode is shared)."""
    out: dict[str, dict[int, tuple[float, float]]] = {}
    for case, base in (("case2", "case1"), ("case4", "case4_plain")):
        zero, one = target_costs(record, base, rule, episodes), target_costs(record, case, rule, episodes)
        out[case] = {k: (zero.get(k, 0.0), one.get(k, 0.0) - zero.get(k, 0.0)) for k in sorted(set(zero) | set(one))}
    return out


def by_targets_present(record: dict[str, Any], case: str = "case1", episodes: int = 4) -> dict[int, dict[str, float]]:
    """Each baseline's utility per slot over the slots with k targets present, and those slots'
    share of the episode, by k (``{"share": …, "EA": …, "DA": …, "OA": …}``; 10 000-slot
    episodes of seed 0 at δ = 0.9): where EA and OA can differ at all (with one target, or
    none, they execute the same dwells)."""
    texts = _scenario_texts(record)
    scenario = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(record["snr0"])))])
    out: dict[int, dict[str, float]] = {}
    for rule in RULES:
        batch = collect(rule.lower(), scenario, num_envs=episodes, slots=scenario.episode_slots, seed=0, record=("infos",))
        count = np.asarray(batch.infos["targets_present"]).ravel()
        utility = np.asarray(batch.infos["utility"]).ravel()
        for k in np.unique(count):
            row = out.setdefault(int(k), {"share": float(np.mean(count == k))})
            row[rule] = float(utility[count == k].mean())
    return dict(sorted(out.items()))


def _off(ours: float, paper: float) -> str:
    return f"{100 * (ours / paper - 1):+.1f} %"


def _episode_panel(ax: Any, targets: Sequence[make_cases.Spawn], title: str) -> None:
    from matplotlib.patches import Circle, Rectangle

    for box, factor, colour in ((narrative.REGION_1, 7, "tab:red"), (narrative.REGION_2, 10, "gold")):
        ax.add_patch(
            Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2], color=colour, alpha=0.18, label=f"Case IV ×{factor}")
        )
    for centre, label in (((0.0, 0.0), "radar zone (10 km)"), (narrative.ASSET_M, "asset zone (10 km)")):
        ax.add_patch(Circle(centre, narrative.ZONE_M, fill=False, ls="--", lw=0.8, color="grey"))
        ax.annotate(label, centre, textcoords="offset points", xytext=(4, -10), fontsize=7, color="grey")
    ax.plot(*narrative.ASSET_M, "ks", ms=5)
    ax.plot(0, 0, "k^", ms=7)
    for t in sorted(targets, key=lambda t: t.label):
        tr = narrative.trajectory(t.target())
        ax.plot(tr.xy[:, 0], tr.xy[:, 1], lw=1.6, label=f"target {t.label}: slots {tr.first}–{tr.first + len(tr.xy) - 1}")
        ax.plot(*tr.xy[0], "o", color=ax.lines[-1].get_color(), ms=4)
        ax.annotate(str(t.label), tr.xy[0], textcoords="offset points", xytext=(4, 4), fontsize=8, color=ax.lines[-1].get_color())
    ax.set_title(title)
    ax.set_aspect("equal")
    ax.set_xlim(-20e3, 20e3)
    ax.set_ylim(-20e3, 20e3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper right")


def _figure(record: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = paper_cells.params_of(record)
    panels = 2 if p.case4 is None else 3
    fig, axes = plt.subplots(1, panels, figsize=(5.6 * panels, 5.4))
    shared = "Cases I, II and IV" if p.case4 is None else "Cases I and II"
    _episode_panel(axes[0], p.targets, f"{shared}: the frozen episode (dot: appearance)")
    if p.case4 is not None:
        _episode_panel(axes[1], p.case4, "Case IV: its own episode")
    bx = axes[-1]
    arc = p.arc
    lo, hi = arc.centre_rad - arc.half_span_rad, arc.centre_rad + arc.half_span_rad
    th = [lo + (hi - lo) * i / 200 for i in range(201)]
    bx.plot([arc.radius_m * math.cos(a) for a in th], [arc.radius_m * math.sin(a) for a in th], lw=2, label="target 4 (arc)")
    for number, spec in ((3, ((8000.0, 5000.0), (1.0, -0.2), 2000)), (5, ((-6000.0, -4000.0), (0.8, 0.0), 7000))):
        pos, v, first = spec
        tr = narrative.trajectory({"appear_slot": first, "position_m": pos, "velocity_mps": v, "max_age_slots": 10_000})
        bx.plot(tr.xy[:, 0], tr.xy[:, 1], lw=1.6, label=f"target {number}")
    bx.plot(0, 0, "k^", ms=7)
    bx.set_title(f"Case III: arc at {arc.radius_m / 1e3:.2f} km, {math.degrees(lo):.0f}°–{math.degrees(hi):.0f}°")
    bx.set_aspect("equal")
    bx.set_xlim(-20e3, 20e3)
    bx.set_ylim(-20e3, 20e3)
    bx.set_xlabel("x (m)")
    bx.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)


CASE_NAMES = dict(CASES) | {"case3_fast": "Case III (fast)"}


def markdown(record: dict[str, Any]) -> str:
    """The page's text."""
    paper, before, after = record["paper"], record["before"]["cells"], record["cells"]
    p = paper_cells.params_of(record)
    worst = max(abs(after[c][r] / paper[c][r] - 1) for c, _ in CASES for r in RULES)
    within = _within(after, paper)
    own = p.case4 is not None
    search = record["search"]
    lines = [
        "# Case calibration: the frozen episodes, SNR0 and Case III's arc",
        "",
        "Written by `python -m tools.cases.calibrate_cases --adopt RECORD` from a search's record",
        "(`--out`), now `python/cdrl/scenarios/case_calibration.json`; `python -m tools.cases.make_cases`",
        "rewrites the case files from that record without searching again.",
        "",
        "The paper fixes the spawn model, the asset and its weights, the interference regions, Case III's",
        "targets 3 and 5 and the arc rates, and every Table 2 parameter. It does not give three things:",
        "which draw of the spawn model its frozen test episode is, the tracking SNR0, and the radius and",
        "span of Case III's arc. These are chosen so that the **baselines** EA, DA and OA (δ = 0.9)",
        'reproduce the paper\'s Table "Comparison of Achieved Utility Function Values", **among the',
        "episodes of which every sentence the paper writes about its test episodes holds** (the",
        "sentences are constraints of the search, never a term of its score). No learned agent is",
        "evaluated during the calibration: the agents are tested on these cases, and fitting the cases",
        "to them would be training on the test.",
        "",
        "## The Table, before and after (utility per slot, 10 episodes, seed 0)",
        "",
        f"{within} of 12 cells within 10 % of the paper's value; worst {100 * worst:.1f} %. Before: "
        f"{record['before']['provenance']}, SNR0 {record['before']['snr0']:g}, a "
        f"{record['before']['arc']['radius_m'] / 1e3:.2f} km arc (the previous calibration, which broke "
        "the paper's sentences: targets numbered by appearance, three targets in [0, 2000]).",
        "",
        "| case | method | paper | before | off | after | off |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, label in CASES:
        for r in RULES:
            pv, b, a = paper[case][r], before[case][r], after[case][r]
            lines.append(f"| {label} | {r} | {pv:.3g} | {b:.4g} | {_off(b, pv)} | {a:.4g} | {_off(a, pv)} |")
    fast_b, fast_a = before["case3_fast"], after["case3_fast"]
    lines += [
        "",
        "Case III with the fast arc target (ω = 0.5 rad/s, the same arc), reported beside the fitted slow "
        "case: before "
        + ", ".join(f"{r} {fast_b[r]:.4g}" for r in RULES)
        + "; after "
        + ", ".join(f"{r} {fast_a[r]:.4g}" for r in RULES)
        + ".",
        "",
        "Orderings (the paper's: OA best in every case; DA above EA in Cases I–III and slightly below",
        "it in Case IV): "
        + (
            "all hold after calibration."
            if not _breaks(after)
            else "broken after calibration: " + "; ".join(_breaks(after)) + "."
        ),
        "",
        *_case4_choice(record),
        *_deletion_rule_section(record),
        "## What the fixed parameters allow",
        "",
        "EA and DA allocate by track count and estimated range alone, so on one episode they execute",
        "the same dwells with and without Case II's weights or Case IV's regions, and each case's excess",
        "is what the weights and the noise factors do to the same tracks"
        + (
            " (with Case IV on its own episode, its ratios to Case I compare two episodes, and the last column is"
            " no longer a property of one set of tracks):"
            if own
            else ":"
        ),
        "",
        "| method | paper: (II − I) / I | ours | paper: (IV − I) / I | ours | paper: (IV − I) / (II − I) | ours |",
        "|---|---|---|---|---|---|---|",
        *(_excess_row(r, paper, after) for r in RULES),
        "",
        *_zone_bound_paragraph(record, paper),
        f"Where the excess comes from, by target (EA, {EXCESS_EPISODES} episodes, weighted tracking cost per slot,",
        "the paper's numbers; the true path's slots inside each region):",
        "",
        *_excess_table(record),
        "",
        *_count_table(record),
        "Case III's EA/OA ratio is capped: OA gives the two-target stretches' far target almost the whole δT0",
        "where EA gives it half, and its cost falls only as τ^−0.8 there, so EA pays at most",
        "2^0.8 ≈ 1.74× OA on those stretches and the same as OA while the arc target is alone",
        f"(slots 0–1999): ours is {after['case3_slow']['EA'] / after['case3_slow']['OA']:.2f}, "
        f"the paper's {paper['case3_slow']['EA'] / paper['case3_slow']['OA']:.2f}. With OA at the paper's value the cap "
        f"puts EA at best {100 * (1 - 1.74 * paper['case3_slow']['OA'] / paper['case3_slow']['EA']):.0f} % cheaper than "
        "the paper's: no arc brings both within 10 %, and the search splits the misfit between them.",
        "",
        *_outside(record),
        "## Which Case III the Table describes",
        "",
        "The Table has one Case III column; the paper tests two arc speeds, but only with CDRL-DDPG",
        '("We tested the proposed CDRL-DDPG framework in two scenarios"), while the Table also lists',
        "CDRL-DQL and the baselines. The slow target (ω = 0.005 rad/s) is the case's plain",
        "configuration and the fast one its second test of the DDPG agent, so the column is fitted",
        "with the slow file. The fast file shares the arc (radius, span, initiation gate) and differs",
        "only in ω; its numbers are reported, not fitted, and the search only requires that it stays",
        "a tracking problem (each baseline within 3× its slow cost).",
        "",
        "## The calibrated values",
        "",
        f"- **SNR0 = {p.snr0:g} ({10 * math.log10(p.snr0):.2f} dB)**, the default of `measurement.snr0` "
        f"(before: {record['before']['snr0']:g}, {10 * math.log10(record['before']['snr0']):.2f} dB).",
        f"- **Case III's arc:** radius {p.arc.radius_m:.1f} m, azimuths "
        f"{math.degrees(p.arc.centre_rad - p.arc.half_span_rad):.2f}°–"
        f"{math.degrees(p.arc.centre_rad + p.arc.half_span_rad):.2f}° "
        f"(centred on 135°, starting there), initiation gate {p.arc.gate_m():.0f} m in both files"
        + (" (the radius sits at the search's lower bound, 2 km)." if p.arc.radius_m < paper_cells.RADIUS_M[0] * 1.01 else "."),
        *_episode_rows(
            "Cases I and II's episode" if own else "The frozen episode (Cases I, II and IV)",
            record["seed"],
            record["drawn_targets"],
            p.targets,
            search["case1"],
        ),
    ]
    if p.case4 is not None:
        lines += _episode_rows("Case IV's episode", record["case4_seed"], record["case4_drawn_targets"], p.case4, search["case4"])
    lines += [
        "## The paper's sentences, checked",
        "",
        "`tools.cases.narrative.SENTENCES` lists every sentence the paper writes about its test",
        "episodes, quoted, with the tolerance chosen for it (the module's docstring says why);",
        "`tests/test_case_narrative.py` holds the case files to every one, and checks that each fails",
        "when the episode is changed to break it. Targets carry the paper's numbers (`id` in the case",
        "files), assigned by the sentences, not by order of appearance.",
        "",
        "| sentence | case | the paper | tolerance | episode | holds | measured |",
        "|---|---|---|---|---|---|---|",
    ]
    for sentence in narrative.SENTENCES:
        episode = "case1" if not own else narrative.EPISODE_OF[sentence.case]
        c = sentence.check(narrative.Scene.of([t.target() for t in p.episodes()[episode]]))
        lines.append(
            f"| `{sentence.name}` | {CASE_NAMES[sentence.case]} | “{sentence.quote}” | {sentence.tolerance} | "
            f"{CASE_NAMES[episode]} | {'yes' if c.holds else '**no**'} | {c.measured} |"
        )
    for arc_sentence in narrative.ARC_SENTENCES:
        c = arc_sentence.check(p.arc.half_span_rad, p.arc.centre_rad)
        lines.append(
            f"| `{arc_sentence.name}` | Case III | “{arc_sentence.quote}” | {arc_sentence.tolerance} | the arc | "
            f"{'yes' if c.holds else '**no**'} | {c.measured} |"
        )
    fast, slow = record["cells"]["case3_fast"], record["cells"]["case3_slow"]
    lines += [
        "",
        "The fast arc target costs each baseline more than the slow one: "
        + ", ".join(f"{r} {100 * (fast[r] / slow[r] - 1):+.1f} %" for r in RULES)
        + " (an ordering of the search, with the paper's; at EA's fixed dwell the difference is the beam loss"
        " of a lagging prediction alone).",
    ]
    lines += [
        "",
        f"![The calibrated cases' trajectories, with the paper's target numbers]({FIGURE})",
        "",
        "## The search",
        "",
        "1. **Case III first** (`--arc-stage` " + _stage(search["arc_stage"]) + "): its cells depend on SNR0 and the arc",
        "   alone, so CMA-ES moves log SNR0, the radius and the half-span on them; three cells pin SNR0,",
        "   which a draw with 25 numbers could absorb at any value.",
        "2. **The seed search:** five-target draws of the spawn model among numpy seeds "
        f"0–{search['seeds'] - 1}, labelled by the order the sentences imply",
        "   (`calibrate_cases.labelled`), the least broken each moved until every sentence holds (CMA-ES on",
        "   the shortfall and the distance from the draw, no simulation) and scored at that SNR0.",
        "3. **The draw** (`--draw-stage` "
        + _stage(search["draw_stage"])
        + ")"
        + (", then **Case IV's draw** (`--draw4-stage` " + _stage(search["draw4_stage"]) + ")" if own else "")
        + ": CMA-ES on the targets, inside the spawn model's ranges.",
        "4. **Everything together** (`--all-stage` " + _stage(search["all_stage"]) + "), on all the cells; SNR0 then rounded",
        f"   to four digits ({search['snr0_unrounded']:.6g} → {p.snr0:g}).",
        "5. **The draw again** (`--final-stage` " + _stage(search["final_stage"]) + ") at the rounded SNR0.",
        *(
            f"{k}. **Refined** (`--start`): everything together (`--all-stage` {_stage(r['stages']['all'])}), SNR0 rounded, "
            f"then the draws again (`--final-stage` {_stage(r['stages']['final'])}), CMA seeds "
            f"{', '.join(str(c) for c in r['cma_seeds'])}; stage losses "
            + ", ".join(f"{n} {v:.5f}" for n, v in r["losses"].items())
            + (f"; scored beyond a {r['band_percent']:g} % band" if r.get("band_percent") else "")
            + "."
            for k, r in enumerate(search.get("refinements", []), start=6)
        ),
        "",
        *_tried(record),
        "The loss is the mean over the cells of log(ours / paper)², plus a hinge on each broken ordering",
        "and a penalty when the fast Case III diverges; a candidate breaking a sentence scores",
        f"{paper_cells.INFEASIBLE:g} plus its shortfall, worse than any that keeps them all. Stage losses: "
        + ", ".join(f"{k} {v:.5f}" for k, v in search["losses"].items())
        + f". CMA seeds {search['cma_seed']}–{search['cma_seed'] + 5}.",
        "",
    ]
    return "\n".join(lines)


def deletion_rule_cells(record: dict[str, Any], episodes: int = 10) -> dict[tuple[str, str], tuple[float, float]]:
    """Each cell (the Table's cases and the fast Case III, EA, DA, OA) under the paper's deletion
    rule (``truth``) and the default lost-track rule (``lost``, docs/model.md §5)."""
    p = paper_cells.params_of(record)
    truth = paper_cells.utilities(p, episodes, paper_cells.REPORTED, deletion="truth")
    lost = paper_cells.utilities(p, episodes, paper_cells.REPORTED, deletion="lost")
    return {cell: (truth[cell], lost[cell]) for cell in truth}


def _deletion_rule_section(record: dict[str, Any]) -> list[str]:
    cells = deletion_rule_cells(record)
    rows = [
        f"| {case} | {rule} | {t:.6g} | {lost:.6g} | {(lost / t - 1) * 100:+.4f} % |" for (case, rule), (t, lost) in cells.items()
    ]
    unchanged = sum(t == lost for t, lost in cells.values())
    return [
        "## The lost-track rule",
        "",
        "Since 2026-12-24 a track the radar can no longer point its beam at is lost (docs/model.md §5;",
        "the paper deletes a track only when its target leaves). The baselines dwell on every track in",
        "every slot, so the rule never fires for them: each cell under the paper's rule (`truth`) and",
        f"under the default (`lost`), 10 episodes of seed 0 — {unchanged} of {len(cells)} identical to the last digit:",
        "",
        "| case | rule | `truth` | `lost` | change |",
        "|---|---|---|---|---|",
        *rows,
        "",
    ]


def _within(cells: dict[str, dict[str, float]], paper: dict[str, dict[str, float]]) -> int:
    return sum(abs(cells[c][r] / paper[c][r] - 1) <= 0.10 for c, _ in CASES for r in RULES)


def _tried(record: dict[str, Any]) -> list[str]:
    """The refinements from the adopted search's end that were tried and not adopted."""
    tried = record.get("tried") or []
    if not tried:
        return []
    lines = [
        "",
        "Refined further from stage 5's end (`--start`) and not adopted, since neither fits the 12 cells better on 10 episodes:",
    ]
    for k, t in enumerate(tried, start=1):
        r = t["refinement"]
        band = f", scored beyond a {r['band_percent']:g} % band" if r.get("band_percent") else ""
        lines.append(
            f"- refinement {k} (`--all-stage` {_stage(r['stages']['all'])}, "
            f"`--final-stage` {_stage(r['stages']['final'])}{band}): "
            f"SNR0 {t['snr0']:g}, {_within(t['cells'], record['paper'])} of 12 cells within 10 %, loss {_loss(t['cells']):.4f} "
            f"(adopted: {_within(record['cells'], record['paper'])} of 12, {_loss(record['cells']):.4f})."
        )
    return [*lines, ""]


def _outside(record: dict[str, Any]) -> list[str]:
    """Each cell outside 10 % of the paper's, with what binds it and by how much."""
    paper, ours = record["paper"], record["cells"]
    cells = [(c, r) for c, _ in CASES for r in RULES if abs(ours[c][r] / paper[c][r] - 1) > 0.10]
    if not cells:
        return ["Every cell is within 10 % of the paper's.", ""]
    lines = ["**The cells outside 10 %, and what binds them:**", ""]
    rows = by_targets_present(record, "case1", EXCESS_EPISODES)
    alone = sum(row["share"] for k, row in rows.items() if k <= 1)
    multi = 1.0 - alone
    need = (paper["case1"]["EA"] - paper["case1"]["OA"]) / multi
    have = sum(row["share"] * (row["EA"] - row["OA"]) for k, row in rows.items() if k >= 2) / multi
    for c, r in cells:
        off = f"{CASE_NAMES[c]} {r} {ours[c][r]:.4g} against {paper[c][r]:.3g} ({_off(ours[c][r], paper[c][r])})"
        if c == "case1" and r == "EA":
            why = (
                f"the sentences `alone_0_2000` and `alone_9000_9500`, with the 3000-slot life that ends targets 2 and 1, "
                f"leave {alone:.0%} of the slots with one target or none, where every baseline executes the same dwells; "
                f"the paper's EA − OA gap ({paper['case1']['EA'] - paper['case1']['OA']:.3g} per slot) would need "
                f"{need:.3g} per slot on the other {multi:.0%}, where ours is {have:.3g} (the table above: on our "
                "two-target stretches the two targets are at like ranges, so equal dwells are nearly OA's)"
            )
        elif c == "case1":
            why = f"the same slots: {r} executes OA's dwells wherever one target is present, and differs from it little elsewhere"
        elif c == "case3_slow":
            why = "the Case III cap above (its targets 3 and 5 and the arc target alone in slots 0–1999 are the paper's)"
        else:
            why = "the fit's trade with the other cells of its case"
        lines.append(f"- {off}: {why}.")
    return [*lines, ""]


def _count_table(record: dict[str, Any]) -> list[str]:
    rows = by_targets_present(record, "case1", EXCESS_EPISODES)
    paper = record["paper"]["case1"]
    ours = record["cells"]["case1"]
    lines = [
        f"**Case I's EA/OA.** The paper's is {paper['EA'] / paper['OA']:.2f}, ours {ours['EA'] / ours['OA']:.2f}. "
        "With one target",
        "present, or none, EA and OA execute the same dwells, and the sentences make one target the",
        "rule for long stretches ([0, 2000], [9000, 9500]); only the slots with two or more targets",
        f"can separate them (EA, DA and OA over {EXCESS_EPISODES} episodes, utility per slot by the number of",
        "targets present):",
        "",
        "| targets present | share of slots | EA | DA | OA | EA / OA |",
        "|---|---|---|---|---|---|",
    ]
    for k, row in rows.items():
        ratio = row["EA"] / row["OA"] if row["OA"] else math.nan
        lines.append(f"| {k} | {row['share']:.1%} | {row['EA']:.4g} | {row['DA']:.4g} | {row['OA']:.4g} | {ratio:.2f} |")
    return [*lines, ""]


def _case4_choice(record: dict[str, Any]) -> list[str]:
    """The paragraph on Case IV's episode: shared or its own, with both searches' cells."""
    alt = record.get("alternative")
    chosen = record["case4_episode"]
    lines = [
        "## Case IV: Case I's episode or its own",
        "",
        'Of Case II the paper says "the trajectories of the targets remain the same as in Case I"; of',
        'Case IV it says nothing of the kind and gives it a trajectory figure of its own ("Case IV:',
        'Trajectories of the targets"), with sentences of its own (targets 2 and 3 inside regions 1 and 2).',
        "Both readings were searched with the same stages and seeds (`--case4 shared`, `--case4 own`);",
        "the shared episode is preferred where it meets the Table and the sentences.",
        "",
    ]
    if alt is None:
        return [*lines, f"Chosen: **{chosen}** (the other search is not in the record).", ""]
    runs = {chosen: record["cells"], alt["case4_episode"]: alt["cells"]}
    lines += ["| cell | paper | shared | off | own | off |", "|---|---|---|---|---|---|"]
    for case, label in CASES:
        for r in RULES:
            pv = record["paper"][case][r]
            sh, ow = runs["shared"][case][r], runs["own"][case][r]
            lines.append(f"| {label} {r} | {pv:.3g} | {sh:.4g} | {_off(sh, pv)} | {ow:.4g} | {_off(ow, pv)} |")
    counts = {k: _within(v, record["paper"]) for k, v in runs.items()}
    losses = {k: _loss(v) for k, v in runs.items()}
    ratio = {k: _excess_ratio(v, "EA") for k, v in runs.items()}
    lines += [
        "",
        f"Within 10 %: shared {counts['shared']} of 12, own {counts['own']} of 12; mean squared log-ratio "
        f"{losses['shared']:.4f} and {losses['own']:.4f}; EA's (IV − I) / (II − I) {ratio['shared']:.2f} and "
        f"{ratio['own']:.2f} (the paper's {_excess_ratio(record['paper'], 'EA'):.2f}). Chosen: **{chosen}**.",
        "",
    ]
    return lines


def _episode_rows(
    title: str, seed: int, drawn: list[dict[str, Any]], targets: Sequence[make_cases.Spawn], info: dict[str, Any]
) -> list[str]:
    by_label = {d["label"]: make_cases.Spawn(**d) for d in drawn}
    rows = [
        f"- **{title}:** numpy seed {seed} of the spawn model ({info['five_target_draws']} five-target draws searched; "
        "candidates, as (loss, seed, sentences broken before repair): "
        + ", ".join(f"({f:.3f}, {s}, {b})" for f, s, b in info["candidates"])
        + "), labelled by the sentences and refined by CMA-ES inside the spawn model's ranges:",
        "",
        "| target | drawn: slot, range, azimuth, speed, heading | calibrated |",
        "|---|---|---|",
    ]
    for t in sorted(targets, key=lambda t: t.label):
        rows.append(f"| {t.label} | {_spawn(by_label[t.label])} | {_spawn(t)} |")
    return [*rows, ""]


#: Episodes of :func:`excess_by_target` in the report.
EXCESS_EPISODES = 4


def _excess_table(record: dict[str, Any]) -> list[str]:
    p = paper_cells.params_of(record)
    excess = excess_by_target(record, "ea", EXCESS_EPISODES)
    rows = []
    for case, episode, label in (
        ("case2", p.targets, "Case II over Case I"),
        ("case4", p.episodes().get("case4", p.targets), "Case IV over its episode without regions"),
    ):
        rows += [
            f"| {label}: target | without | excess | range (km) | mean Case II weight | region 1 | region 2 |",
            "|---|---|---|---|---|---|---|",
        ]
        paths = {t.label: narrative.trajectory(t.target()) for t in episode}
        for k, (base, extra) in excess[case].items():
            if k == 0:
                rows.append(f"| false tracks | {base:.0f} | {extra:.0f} | | | | |")
                continue
            tr = paths[k]
            r = tr.range_m() / 1e3
            rows.append(
                f"| {k} | {base:.0f} | {extra:.0f} | {r.min():.1f}–{r.max():.1f} | {tr.weight().mean():.2f} | "
                f"{tr.slots_in(narrative.REGION_1)} | {tr.slots_in(narrative.REGION_2)} |"
            )
        rows.append("")
    return rows


def _zone_bound_paragraph(record: dict[str, Any], paper: dict[str, dict[str, float]]) -> list[str]:
    bound = zone_excess_bound(float(record["snr0"]))
    (r1, *_), (r2, x2, y2, tau2) = bound["region 1"], bound["region 2"]
    w2 = float(narrative.Trajectory(0, np.array([[x2, y2]])).weight()[0])
    need = {rule: _excess_ratio(paper, rule) for rule in ("EA", "DA")}
    return [
        "**Why Case I's episode cannot carry Case IV's cells.** On one shared episode, for a method whose",
        "dwells are the same in the three cases (EA, DA; assumption A1), a track-slot whose cost has",
        "settled to the steady state (A2, `calibration_report.zone_excess_bound`: OA's closed-form",
        "steady-state cost over a 61 × 61 lattice of each region and dwells 0.1–2.25 s) inside Case II's",
        f"weighted zones adds to Case IV at most {r1:.2f}× (region 1, noise ×7) or {r2:.2f}× (region 2,",
        f"noise ×10; largest at {tau2:.2f} s and ({_km(x2)}, {_km(y2)}) km, weight {w2:.2f}, and a simulated",
        "stationary target there gives the same ratio, `tests/test_case_narrative.py`) what it adds to",
        "Case II, and a zone's track-slot outside the regions adds to Case II alone; the missed-target",
        "term is the same in the three cases (A3). The paper's Table needs (IV − I) / (II − I) of",
        f"{need['EA']:.2f} (EA) and {need['DA']:.2f} (DA), so on a shared episode part of Case IV's excess must",
        "come from interfered track-slots outside both zones (A4: only region 2's corner beyond 10 km",
        "of the radar near (−5, 10) km, and region 1's sliver near (10, −2) km, lie there). The paper's",
        "sentences leave little to put there: targets 2 and 3, the two it shows in the regions, are",
        "inside the zones by its Case II sentences (target 3 within 10 km of the radar all its life,",
        "target 2 approaching the radar) and target 5 starts inside the asset's zone and closes on it;",
        "only targets 1 and 4, the two farthest, can cross the regions' unweighted corners, and the",
        f"shared search, free to use them so, {_shared_case4(record)} (the table above). Case IV's own episode is bound",
        "by its own sentences only, and none of A1–A4 ties its cells to Case II's.",
        "",
    ]


def _shared_case4(record: dict[str, Any]) -> str:
    """How far Case IV's cells ended from the paper's in the shared-episode search."""
    runs = {record["case4_episode"]: record["cells"]} | (
        {} if "alternative" not in record else {"shared": record["alternative"]["cells"]}
    )
    if "shared" not in runs:
        return "was not searched"
    offs = [100 * (1 - runs["shared"]["case4"][r] / record["paper"]["case4"][r]) for r in RULES]
    return f"still left Case IV's cells {min(offs):.0f}–{max(offs):.0f} % cheaper than the paper's"


def _km(v_m: float) -> str:
    return f"{v_m / 1e3:.2f}".replace("-", "−")


def _excess_ratio(cells: dict[str, dict[str, float]], rule: str) -> float:
    i, ii, iv = (cells[k][rule] for k in ("case1", "case2", "case4"))
    return (iv - i) / (ii - i)


def _excess_row(rule: str, paper: dict[str, dict[str, float]], ours: dict[str, dict[str, float]]) -> str:
    def ratios(c: dict[str, dict[str, float]]) -> tuple[float, float, float]:
        i, ii, iv = (c[k][rule] for k in ("case1", "case2", "case4"))
        return (ii - i) / i, (iv - i) / i, (iv - i) / (ii - i)

    p, o = ratios(paper), ratios(ours)
    return f"| {rule} | {p[0]:.2f} | {o[0]:.2f} | {p[1]:.2f} | {o[1]:.2f} | {p[2]:.2f} | {o[2]:.2f} |"


def _stage(spec: list[float]) -> str:
    episodes, sigma, evals, *popsize = spec
    population = f", population {int(popsize[0])}" if popsize and popsize[0] else ""
    return f"{int(evals)} evaluations of {int(episodes)} episodes, initial step {sigma:g}{population}"


def _spawn(t: make_cases.Spawn) -> str:
    return (
        f"{t.appear_slot}, {t.range_m / 1e3:.2f} km, {math.degrees(t.azimuth_rad):.1f}°, "
        f"{t.speed_mps:.2f} m/s, {math.degrees(t.heading_rad):.1f}°"
    )


def _loss(cells: dict[str, dict[str, float]]) -> float:
    return paper_cells.cell_loss(paper_cells.cells_of_json(cells))


def _breaks(cells: dict[str, dict[str, float]]) -> list[str]:
    return paper_cells.order_breaks(paper_cells.cells_of_json(cells))


def write(docs: Path) -> Path:
    """Writes ``docs/case-calibration.md`` and its figure from the committed record."""
    _, _, record = make_cases.read_record()
    _figure(record, docs / FIGURE)
    path = docs / "case-calibration.md"
    files.write_text(path, markdown(record))
    return path


def main(argv: Sequence[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--docs", type=Path, default=DOCS, help="the docs folder to write into (default: the repository's docs/)")
    print(write(p.parse_args(argv).docs))


if __name__ == "__main__":
    main()
