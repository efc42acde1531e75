"""``docs/case-calibration.md`` and its figure, from the committed calibration record.

``calibrate_cases.py --write`` calls :func:`write`; so can anyone, without searching again::

    python -c "from pathlib import Path; from cdrl.scenarios import calibration_report; calibration_report.write(Path('docs'))"
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from cdrl.scenarios import calibrate_cases, make_cases, narrative

CASES = (("case1", "Case I"), ("case2", "Case II"), ("case3_slow", "Case III (slow)"), ("case4", "Case IV"))
RULES = ("EA", "DA", "OA")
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


def excess_by_target(record: dict[str, Any], rule: str = "ea", episodes: int = 4) -> dict[int, tuple[float, float, float]]:
    """Where Cases II and IV's excess over Case I comes from: for each target of the frozen episode
    (numbered by appearance, 0 for false tracks), its tracks' weighted cost (m², per slot, mean
    over ``episodes`` episodes of seed 0 under ``rule`` at δ = 0.9) in Case I, and what Cases II
    and IV add to it. The columns sum to the cases' mean tracking costs (the missed-target term,
    the same in the three cases, is not in them)."""
    from cdrl._core import Scenario, VecEnv

    targets = [make_cases.Spawn(**t) for t in record["targets"]]
    texts = make_cases.case_texts(targets, make_cases.Arc(**record["arc"]))
    per_case: dict[str, dict[int, float]] = {}
    for case in ("case1", "case2", "case4"):
        scenario = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(record["snr0"])))])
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
                sums[int(k)] = sums.get(int(k), 0.0) + float(wc[tr["target_id"] == k].sum())
            # A track deleted in this slot (its target gone) was costed before it went: the
            # slot's tracking cost holds it, ``tracks()`` no longer does.
            left = np.asarray(out["tracking_cost"]) - wc.sum(axis=1)
            for e in np.flatnonzero(np.abs(left) > 1e-9 * np.maximum(1.0, np.abs(out["tracking_cost"]))):
                assert before is not None, "a slot's cost not held by its tracks, and no track before it"
                gone = before["active"][e] & ~np.isin(before["target_id"][e], tr["target_id"][e][tr["active"][e]])
                assert gone.any(), "a slot's cost not held by its tracks, and no track deleted in it"
                shares = before["wc"][e][gone] / before["wc"][e][gone].sum()
                for k, share in zip(before["target_id"][e][gone], shares, strict=True):
                    sums[int(k)] = sums.get(int(k), 0.0) + float(left[e] * share)
            before = {"active": tr["active"], "target_id": tr["target_id"], "wc": wc}
        per_case[case] = {k: v / (episodes * scenario.episode_slots) for k, v in sums.items()}
    ids = sorted(set().union(*per_case.values()))
    one, two, four = (per_case[c] for c in ("case1", "case2", "case4"))
    return {max(k, 0): (one.get(k, 0.0), two.get(k, 0.0) - one.get(k, 0.0), four.get(k, 0.0) - one.get(k, 0.0)) for k in ids}


def _off(ours: float, paper: float) -> str:
    return f"{100 * (ours / paper - 1):+.1f} %"


def _figure(record: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    targets = [make_cases.Spawn(**t) for t in record["targets"]]
    arc = make_cases.Arc(**record["arc"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 5.2))
    for box, factor, colour in ((narrative.REGION_1, 7, "tab:red"), (narrative.REGION_2, 10, "gold")):
        ax.add_patch(
            Rectangle((box[0], box[2]), box[1] - box[0], box[3] - box[2], color=colour, alpha=0.18, label=f"Case IV ×{factor}")
        )
    for centre, label in (((0.0, 0.0), "radar zone (10 km)"), (narrative.ASSET_M, "asset zone (10 km)")):
        ax.add_patch(Circle(centre, narrative.ZONE_M, fill=False, ls="--", lw=0.8, color="grey"))
        ax.annotate(label, centre, textcoords="offset points", xytext=(4, -10), fontsize=7, color="grey")
    ax.plot(*narrative.ASSET_M, "ks", ms=5)
    ax.plot(0, 0, "k^", ms=7)
    for k, t in enumerate(targets, start=1):
        tr = narrative.trajectory(t.target())
        ax.plot(tr.xy[:, 0], tr.xy[:, 1], lw=1.6, label=f"target {k}: slots {tr.first}–{tr.first + len(tr.xy) - 1}")
        ax.plot(*tr.xy[0], "o", color=ax.lines[-1].get_color(), ms=4)
    ax.set_title("Cases I, II, IV: the frozen episode (dot: appearance)")
    ax.set_aspect("equal")
    ax.set_xlim(-20e3, 20e3)
    ax.set_ylim(-20e3, 20e3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper right")
    lo, hi = arc.centre_rad - arc.half_span_rad, arc.centre_rad + arc.half_span_rad
    th = [lo + (hi - lo) * i / 200 for i in range(201)]
    bx.plot([arc.radius_m * math.cos(a) for a in th], [arc.radius_m * math.sin(a) for a in th], lw=2, label="target 4 (arc)")
    for number, spec in ((3, ((8000.0, 5000.0), (1.0, -0.2), 2000)), (5, ((-6000.0, -4000.0), (0.8, 0.0), 7000))):
        p, v, first = spec
        tr = narrative.trajectory({"appear_slot": first, "position_m": p, "velocity_mps": v, "max_age_slots": 10_000})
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
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)


def markdown(record: dict[str, Any]) -> str:
    """The page's text."""
    paper, before, after = record["paper"], record["before"]["cells"], record["cells"]
    worst = max(abs(after[c][r] / paper[c][r] - 1) for c, _ in CASES for r in RULES)
    targets = [make_cases.Spawn(**t) for t in record["targets"]]
    drawn = [make_cases.Spawn(**t) for t in record["drawn_targets"]]
    arc = make_cases.Arc(**record["arc"])
    checks = narrative.checks([t.target() for t in targets])
    search = record["search"]
    lines = [
        "# Case calibration: the frozen episode, SNR0 and Case III's arc",
        "",
        "Written by `python python/cdrl/scenarios/calibrate_cases.py --write` from its record",
        "`python/cdrl/scenarios/case_calibration.json`; `python python/cdrl/scenarios/make_cases.py`",
        "rewrites the case files from that record without searching again.",
        "",
        "The paper fixes the spawn model, the asset and its weights, the interference regions, Case III's",
        "targets 3 and 5 and the arc rates, and every Table 2 parameter. It does not give three things:",
        "which draw of the spawn model its frozen test episode is (Cases I, II and IV share it), the",
        "tracking SNR0, and the radius and span of Case III's arc. These are chosen so that the",
        "**baselines** EA, DA and OA (δ = 0.9) reproduce the paper's Table \"Comparison of Achieved",
        'Utility Function Values". No learned agent is evaluated during the calibration: the agents',
        "are tested on these cases, and fitting the cases to them would be training on the test.",
        "",
        "## The Table, before and after (utility per slot, 10 episodes, seed 0)",
        "",
        f"Worst cell after calibration: {100 * worst:.1f} % from the paper's value. "
        f"Before: the numpy-seed-600 draw, SNR0 {record['before']['snr0']:g}, a 10 km arc.",
        "",
        "| case | method | paper | before | off | after | off |",
        "|---|---|---|---|---|---|---|",
    ]
    for case, label in CASES:
        for r in RULES:
            p, b, a = paper[case][r], before[case][r], after[case][r]
            lines.append(f"| {label} | {r} | {p:.3g} | {b:.4g} | {_off(b, p)} | {a:.4g} | {_off(a, p)} |")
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
        "## What the fixed parameters allow",
        "",
        "EA and DA allocate by track count and estimated range alone, so in Cases II and IV they",
        "execute the same dwells as in Case I, and each case's excess over Case I is what the weights",
        "and the noise factors do to the same tracks. The ratio of the two excesses is a property of",
        "where the targets go, which the draw controls:",
        "",
        "| method | paper: (II − I) / I | ours | paper: (IV − I) / I | ours | paper: (IV − I) / (II − I) | ours |",
        "|---|---|---|---|---|---|---|",
        *(_excess_row(r, paper, after) for r in RULES),
        "",
        *_zone_bound_paragraph(record, paper),
        "Where the record's excess comes from, by target (EA, "
        f"{EXCESS_EPISODES} episodes, weighted tracking cost per slot; the true path's slots inside each region",
        "and inside the unweighted corner):",
        "",
        "| target | Case I | II − I | IV − I | range (km) | mean weight | region 1 | region 2 | interfered at weight 1 |",
        "|---|---|---|---|---|---|---|---|---|",
        *_excess_table(record),
        "",
        "Within that bound, two things bind the fit. Target 5, which the account keeps",
        "within 10 km of the asset, is one of the costliest tracks when its path there lies far from the",
        "radar, and at a weight of 5–10 it carries most of Case II's excess; brought to the radar's side",
        "of the asset it would shed most of that excess, but Case I's cost and Case IV's excess with it.",
        "And the cost Case I needs comes most cheaply from far tracks outside the zones, which is where",
        "DA gains on EA, in every case alike, against the paper's DA slightly below EA in Case IV.",
        "Tried from the record with SNR0 held (2026-12-17, not adopted): target 6 moved onto a path",
        "through region 2's unweighted corner (tangent to the 10.3 km circle at 110°, 0.5 m/s) and the",
        "draw searched again (CMA-ES, 1200 evaluations, step 0.3, population 28): that target's Case IV",
        "excess rose to 7.4e3 per slot with none in Case II, but the search, keeping the orderings,",
        "ended at a 10-episode loss of 0.0532 against the record's 0.0473 (Case I 19–29 % cheap, Case II",
        "11–14 % and Case IV 25–31 % off). With target 1 moved as well, onto a 13.5–16 km pass outside",
        "both zones, Case I came within 7 % and the loss to 0.038 (4 episodes), but DA 2.8 % better than",
        "EA in Case IV (the paper's is 0.4 % worse); from there CMA-ES at steps 0.3 and 0.1 (1000 and",
        "700 evaluations) returned to the record's kind of draw (0.0531) or kept that ordering broken",
        "(0.0455). The search",
        f"reached {_excess_ratio(after, 'EA'):.2f} for EA's (IV − I) / (II − I) in the record",
        "(the draw's landscape is rugged: a restart at CMA step 1.0 found nothing better than stage 4's",
        "best in 476 evaluations).",
        "",
        "Case III's EA/OA ratio is capped: OA gives the two-target stretches' far target almost the whole δT0",
        "where EA gives it half, and its cost falls only as τ^−0.8 there, so EA pays at most",
        "2^0.8 ≈ 1.74× OA on those stretches and the same as OA while the arc target is alone",
        f"(slots 0–1999): ours is {after['case3_slow']['EA'] / after['case3_slow']['OA']:.2f}, "
        f"the paper's {paper['case3_slow']['EA'] / paper['case3_slow']['OA']:.2f}.",
        "",
        "## Which Case III the Table describes",
        "",
        "The Table has one Case III column; the paper tests two arc speeds, but only with CDRL-DDPG",
        '("We tested the proposed CDRL-DDPG framework in two scenarios"), while the Table also lists',
        "CDRL-DQL and the baselines. The slow target (ω = 0.005 rad/s) is the case's plain",
        "configuration and the fast one its second test of the DDPG agent, so the column is fitted",
        "with the slow file. The fast file shares the arc (radius, span, initiation gate) and differs",
        "only in ω; its numbers are reported, not fitted, and the search only requires that it stays",
        "a tracking problem (each baseline within 3× its slow cost, where a too-wide span lets the",
        "CV-EKF diverge: ~1e13 per slot at an 81° half-span and 5 km).",
        "",
        "## The calibrated values",
        "",
        f"- **SNR0 = {record['snr0']:g} ({10 * math.log10(record['snr0']):.2f} dB)**, the default of "
        "`measurement.snr0`" + _snr0_story(record) + ".",
        f"- **Case III's arc:** radius {arc.radius_m:.1f} m, azimuths "
        f"{math.degrees(arc.centre_rad - arc.half_span_rad):.2f}°–{math.degrees(arc.centre_rad + arc.half_span_rad):.2f}° "
        f"(centred on 135°, starting there), initiation gate {arc.gate_m():.0f} m in both files.",
        f"- **The frozen episode:** numpy seed {record['seed']} of the spawn model "
        f"({search['admissible_draws']} admissible draws among seeds 0–{search['seeds'] - 1}: 5 or 6 targets, "
        "targets 1 and 2 present from the start), refined by CMA-ES inside the spawn model's ranges:",
        "",
        "| target | drawn: slot, range, azimuth, speed, heading | calibrated |",
        "|---|---|---|",
    ]
    for k, (d, t) in enumerate(zip(drawn, targets, strict=False), start=1):
        lines.append(f"| {k} | {_spawn(d)} | {_spawn(t)} |")
    lines += [
        "",
        "## The paper's account of the episode, checked",
        "",
        "`cdrl.scenarios.narrative` turns the paper's description of its episode into checks on the",
        "true trajectories, and",
        "`tests/test_case_narrative.py` holds the case files to every one (the search adds twice",
        "the account's shortfall, `narrative.shortfall`, to its loss).",
        "",
        "| check | holds | measured |",
        "|---|---|---|",
        *(f"| `{c.name}` | {'yes' if c.holds else '**no**'} | {c.measured} |" for c in checks),
        "",
        f"![The calibrated cases' trajectories]({FIGURE})",
        "",
        "## The search",
        "",
        "1. **Case III first** (`--arc-stage` "
        + _stage(search["arc_stage"])
        + "): its cells depend on SNR0 and the arc alone, so CMA-ES moves log SNR0, the radius and the "
        "half-span on them; three cells and three numbers pin SNR0, which the draw, with its 25–30 "
        "numbers, could absorb at any value.",
        f"2. **The seed search:** {search['admissible_draws']} admissible draws among numpy seeds "
        f"0–{search['seeds'] - 1}; the {len(search['candidates'])} least broken, each moved until the "
        "account holds (CMA-ES on the account's shortfall alone, no simulation), scored on Cases I, II "
        "and IV at that SNR0: " + ", ".join(f"seed {s} ({b} broken) {f:.3f}" for f, s, b in search["candidates"]) + ".",
        "3. **The draw** (`--draw-stage` "
        + _stage(search["draw_stage"])
        + "): CMA-ES on the best candidate's targets, inside the spawn model's ranges, on Cases I, II and IV.",
        "4. **Everything together** (`--all-stage` "
        + _stage(search["all_stage"])
        + "), on all the cells. SNR0 is then rounded to four digits "
        + f"({search['snr0_after_all_stage']:.6g} → {float(format(search['snr0_after_all_stage'], '.4g')):g}), "
        "the precision the code's default holds."
        if "snr0_after_all_stage" in search
        else "), on all the cells.",
        "5. **The draw again** (`--final-stage` "
        + _stage(search["final_stage"])
        + "), around stage 4's best at the rounded SNR0, with a larger population; it keeps the start "
        f"unless it finds better (search loss {search['loss']:.5f}). CMA seeds {search['cma_seed']}–"
        f"{search['cma_seed'] + 3}.",
        *(_refinement(k, r) for k, r in enumerate(search.get("refinements", []), start=6)),
        "",
        "The loss is the mean over the cells of log(ours / paper)², plus a hinge on each broken "
        "ordering, twice the account's shortfall (`narrative.shortfall`) and a penalty when the fast "
        "Case III diverges.",
        "",
    ]
    return "\n".join(lines)


#: Episodes of :func:`excess_by_target` in the report.
EXCESS_EPISODES = 4


def _excess_table(record: dict[str, Any]) -> list[str]:
    rows = []
    trajectories = [narrative.trajectory(make_cases.Spawn(**t).target()) for t in record["targets"]]
    for k, (one, two, four) in excess_by_target(record, "ea", EXCESS_EPISODES).items():
        if k == 0:
            rows.append(f"| false tracks | {one:.0f} | {two:.0f} | {four:.0f} | | | | | |")
            continue
        tr = trajectories[k - 1]
        r = tr.range_m() / 1e3
        outside = outside_zones(tr.xy)
        unweighted = sum(int(np.count_nonzero(tr.inside(box) & outside)) for box in (narrative.REGION_1, narrative.REGION_2))
        rows.append(
            f"| {k} | {one:.0f} | {two:.0f} | {four:.0f} | {r.min():.1f}–{r.max():.1f} | {tr.weight().mean():.2f} | "
            f"{tr.slots_in(narrative.REGION_1)} | {tr.slots_in(narrative.REGION_2)} | {unweighted} |"
        )
    return rows


def _zone_bound_paragraph(record: dict[str, Any], paper: dict[str, dict[str, float]]) -> list[str]:
    bound = zone_excess_bound(float(record["snr0"]))
    (r1, *_), (r2, x2, y2, tau2) = bound["region 1"], bound["region 2"]
    w2 = float(narrative.Trajectory(0, np.array([[x2, y2]])).weight()[0])
    need = {rule: _excess_ratio(paper, rule) for rule in ("EA", "DA")}
    share = 1.0 - max(r1, r2) / need["EA"]
    ea_iv = paper["case4"]["EA"] - paper["case1"]["EA"]
    return [
        "Case II's weight is at least 5 anywhere within 10 km of the radar or the asset, and both",
        "interference regions lie almost wholly inside those zones, so almost every interfered",
        "track-slot is weighted too. For a method whose dwells are the same in the three cases (EA, DA),",
        f"a track-slot inside a zone adds to Case IV at most {r1:.2f}× (region 1, noise ×7) or {r2:.2f}×",
        "(region 2, noise ×10) what it adds to Case II (`calibration_report.zone_excess_bound`: OA's",
        "steady-state cost, which a tracked target's cost settles to, over a 61 × 61 lattice of each",
        f"region and dwells 0.1–2.25 s; region 2's largest is at {tau2:.2f} s and ({_km(x2)},",
        f"{_km(y2)}) km, weight {w2:.2f}, and a simulated stationary target there gives the same ratio,",
        "`tests/test_case_narrative.py`), and a zone's track-slot outside the regions adds to Case II",
        f"alone. The paper's Table needs {need['EA']:.2f} (EA) and {need['DA']:.2f} (DA), so at least",
        f"{100 * share:.0f} % of its EA's Case IV excess over Case I, about {share * abs(ea_iv) / 1e3:.1f}e3 m² per slot,",
        "comes from interfered track-slots outside both zones: region 2's corner beyond 10 km of the",
        "radar (ranges 10–11.2 km near (−5, 10) km) or region 1's sliver near (10, −2) km, where a",
        "track pays the noise factor at weight 1 and adds to Case IV alone, about 5× its Case I cost.",
        "The paper's account names no target there: the two it shows in the regions, targets 2 and 3,",
        "are inside the zones by its account of Case II. These are the fixed parameters that shape the",
        "fit: the weight formula and the regions' placement, with the paper's account of its episode.",
    ]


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


def _snr0_story(record: dict[str, Any]) -> str:
    held = [r for r in record["search"].get("refinements", []) if "snr0" in r]
    if not held:
        return f" (before: {record['before']['snr0']:g})"
    r = held[-1]
    return (
        f": the joint fit (stages 1–5 below) moved it to {r['from_snr0']:g}. Held at {r['snr0']:g} instead "
        f"(stage {6 + record['search']['refinements'].index(r)}: the arc refitted, the draw searched again), "
        f"the 12 cells' loss is {_loss(record['cells']):.4f} against {r['from_loss']:.4f} at "
        f"{r['from_snr0']:g} (10 episodes): Case III's EA moves away from the paper's value and its OA "
        "towards it, and the misfit between Cases II and IV, which no SNR0 can change since it scales "
        "every case alike, dominates both. SNR0 keeps the value the shipped agents were trained at; "
        f"{r['from_snr0']:g} with the agents retrained is the next step (about an hour of training on "
        "a 2-core host without AVX-512)"
    )


def _refinement(k: int, r: dict[str, Any]) -> str:
    held = f"SNR0 held at {r['snr0']:g} (the arc refitted first, `--arc-stage` {_stage(r['arc_stage'])}), " if "snr0" in r else ""
    return (
        f"{k}. **Again from the record** (`--from-record`{' --snr0 ' + format(r['snr0'], 'g') if 'snr0' in r else ''}): "
        f"{held}the draw searched with `--final-stage` {_stage(r['final_stage'])}, CMA seed {r['cma_seed']}; "
        f"search loss {r['loss']:.5f}."
    )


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
    return calibrate_cases.cell_loss(calibrate_cases.cells_of_json(cells))


def _breaks(cells: dict[str, dict[str, float]]) -> list[str]:
    return calibrate_cases.order_breaks(calibrate_cases.cells_of_json(cells))


def write(docs: Path) -> Path:
    """Writes ``docs/case-calibration.md`` and its figure from the committed record."""
    _, _, record = make_cases.read_record()
    _figure(record, docs / FIGURE)
    path = docs / "case-calibration.md"
    files.write_text(path, markdown(record))
    return path
