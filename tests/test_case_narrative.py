"""The case files against the paper's sentences about its test episodes and against their record.

Cases I and II share one frozen episode, and Case IV shares it or has its own
(``tools.cases.calibrate_cases --case4``); the paper describes its episodes in words
(``tools.cases.narrative.SENTENCES``), and every sentence must hold of ours, with the
targets numbered as the sentences number them (each entry's ``id``). The files are generated
from ``case_calibration.json``, SNR0's default is the record's, and the checks' trajectory model
is the simulator's truth.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable

import numpy as np
import pytest

import cdrl
from cdrl._core import Scenario
from cdrl.rollouts import collect
from tools.cases import calibrate_cases, calibration_report, make_cases, narrative, paper_cells

FROZEN = ("case1", "case2", "case4")


def _targets(name: str) -> list[dict]:
    return tomllib.loads(cdrl.scenarios.path_of(name).read_text(encoding="utf-8"))["targets"]


def _episode_file(sentence: narrative.Sentence) -> str:
    """The case file whose episode a sentence binds (Case II's sentences: Case I's episode)."""
    return narrative.EPISODE_OF[sentence.case]


@pytest.mark.parametrize("sentence", narrative.SENTENCES, ids=[s.name for s in narrative.SENTENCES])
def test_every_sentence_of_the_paper_holds_of_the_shipped_episode_it_binds(sentence: narrative.Sentence) -> None:
    check = sentence.check(narrative.Scene.of(_targets(_episode_file(sentence))))
    assert check.holds, f"{sentence.quote!r}: {check.measured}"


def test_where_case_iv_shares_case_is_episode_every_sentence_binds_it() -> None:
    record = make_cases.read_record()[2]
    if record["case4_episode"] == "shared":
        assert _targets("case4") == _targets("case1")
    else:
        assert _targets("case4") != _targets("case1")
        assert narrative.violation(_targets("case4"), narrative.sentences_for("case4")) == 0


def _moved(targets: list[dict], label: int, **change: object) -> list[dict]:
    return [t | change if t["id"] == label else t for t in targets]


def _without(targets: list[dict], label: int) -> list[dict]:
    return [t for t in targets if t["id"] != label]


def _extra(targets: list[dict], slot: int, position_m: tuple[float, float]) -> list[dict]:
    return [*targets, {"id": 9, "appear_slot": slot, "position_m": list(position_m), "velocity_mps": [0.0, 0.0]}]


#: For each sentence, a change to the shipped episode that must break it: the checks can fail.
BREAKERS: dict[str, Callable[[list[dict]], list[dict]]] = {
    "farthest_1": lambda ts: _extra(ts, 2000, (19_000.0, 0.0)),
    "farthest_4": lambda ts: _extra(ts, 7000, (19_500.0, 0.0)),
    "alone_0_2000": lambda ts: _extra(ts, 500, (12_000.0, 0.0)),
    "alone_9000_9500": lambda ts: _without(ts, 4),
    "approach_1": lambda ts: _moved(ts, 1, velocity_mps=[0.0, 0.0]),
    "approach_2": lambda ts: _moved(ts, 2, velocity_mps=[0.0, 0.0]),
    "steady_3": lambda ts: _moved(ts, 3, position_m=[14_000.0, 0.0]),
    "asset_5": lambda ts: _moved(ts, 5, position_m=[-14_000.0, 0.0]),
    "weights_2": lambda ts: _moved(ts, 2, appear_slot=5000),
    "weights_3": lambda ts: _moved(ts, 3, appear_slot=6000),
    "weights_5": lambda ts: _without(ts, 5),
    "weighted_scan": lambda ts: [t | {"position_m": [0.0, 19_900.0], "velocity_mps": [0.0, 0.0]} for t in ts],
    "region1_2": lambda ts: _moved(ts, 2, position_m=[-9_000.0, 9_000.0], velocity_mps=[0.0, 0.0]),
    "region2_3": lambda ts: _moved(ts, 3, position_m=[9_000.0, -9_000.0], velocity_mps=[0.0, 0.0]),
}


@pytest.mark.parametrize("sentence", narrative.SENTENCES, ids=[s.name for s in narrative.SENTENCES])
def test_each_sentence_fails_when_the_episode_breaks_it(sentence: narrative.Sentence) -> None:
    broken = BREAKERS[sentence.name](_targets(_episode_file(sentence)))
    assert not sentence.check(narrative.Scene.of(broken)).holds


def test_the_checks_read_the_labels_not_the_order_of_appearance() -> None:
    targets = _targets("case1")
    assert narrative.violation(targets, narrative.sentences_for("case1")) == 0
    swapped = [t | {"id": {1: 4, 4: 1}.get(t["id"], t["id"])} for t in targets]
    assert narrative.violation(swapped, narrative.sentences_for("case1")) > 0
    assert narrative.violation(list(reversed(targets)), narrative.sentences_for("case1")) == 0
    with pytest.raises(ValueError, match="id"):
        narrative.Scene.of([{k: v for k, v in t.items() if k != "id"} for t in targets])


def test_the_episodes_hold_the_papers_five_targets_inside_the_spawn_model() -> None:
    assert _targets("case2") == _targets("case1")
    assert _targets("case4_clear") == _targets("case4")
    assert "interference" not in tomllib.loads(cdrl.scenarios.path_of("case4_clear").read_text(encoding="utf-8"))
    for case in ("case1", "case4"):
        targets = _targets(case)
        assert sorted(t["id"] for t in targets) == list(narrative.LABELS)
        for t in targets:  # inside the spawn model's ranges (docs/model.md §2)
            r, _, v, _ = narrative.spawn_coordinates(t)
            assert t["appear_slot"] % 100 == 0 and 5000.0 - 1e-3 <= r <= 15000.0 + 1e-3 and 0.5 - 1e-6 <= v <= 2.0 + 1e-6
    fifth = next(t for t in _targets("case1") if t["id"] == 5)
    assert math.dist(fifth["position_m"], narrative.ASSET_M) <= 10_000.0


def test_the_case_files_are_the_records_and_snr0_is_its_default() -> None:
    targets, arc, record = make_cases.read_record()
    texts = make_cases.case_texts(targets, arc, record["provenance"], make_cases.case4_of(record))
    for name, text in texts.items():
        assert cdrl.scenarios.path_of(name).read_text(encoding="utf-8") == text, f"{name}.toml is not generated from the record"
    snr0 = tomllib.loads(cdrl.scenarios.load("train").to_toml())["measurement"]["snr0"]
    assert snr0 == pytest.approx(record["snr0"], rel=1e-12)


@pytest.mark.parametrize("case", ["case1", "case4"])
def test_the_narrative_trajectories_are_the_simulators_truth(case: str) -> None:
    env = cdrl.RadarVectorEnv(1, case, seed=0)
    env.reset()
    expected = {int(t["id"]): narrative.trajectory(t) for t in _targets(case)}
    for slot in range(10_000):
        if slot % 500 == 0:
            truth = env.targets()[0]
            alive = {k: tr.xy[slot - tr.first] for k, tr in expected.items() if tr.first <= slot < tr.first + len(tr.xy)}
            got = dict(zip((int(i) for i in truth["id"]), truth["state"][:, :2], strict=True))
            assert sorted(got) == sorted(alive), f"slot {slot}"
            for k in alive:
                np.testing.assert_allclose(got[k], alive[k], atol=1e-6)
        env.step(env.baseline_actions("ea", 0.9))


def _arc(name: str) -> dict:
    return tomllib.loads(cdrl.scenarios.path_of(name).read_text(encoding="utf-8"))["arc_targets"][0]


def _half_span_and_centre(name: str) -> tuple[float, float]:
    arc = _arc(name)
    return (arc["azimuth_max_rad"] - arc["azimuth_min_rad"]) / 2, arc["azimuth_rad"]


@pytest.mark.parametrize("sentence", narrative.ARC_SENTENCES, ids=[s.name for s in narrative.ARC_SENTENCES])
def test_every_sentence_about_case_iiis_arc_holds_of_the_shipped_files(sentence: narrative.ArcSentence) -> None:
    assert _half_span_and_centre("case3_slow") == _half_span_and_centre("case3_fast")
    check = sentence.check(*_half_span_and_centre("case3_fast"))
    assert check.holds, f"{sentence.quote!r}: {check.measured}"


def test_an_arc_whose_ping_pong_aliases_the_fast_target_breaks_the_faster_sentence() -> None:
    # Half-span 0.3125 rad: the fast target's 1.25 rad per slot is exactly one back-and-forth
    # period, so between scans it seems not to move at all.
    assert not narrative.ARC_SENTENCES[0].check(0.3125, 3 * math.pi / 4).holds
    assert narrative.ARC_SENTENCES[0].check(0.2, 3 * math.pi / 4).holds


@pytest.mark.parametrize("case", ["case3_slow", "case3_fast"])
def test_the_arc_azimuths_are_the_simulators_truth(case: str) -> None:
    arc = _arc(case)
    expected = narrative.arc_azimuths(*_half_span_and_centre(case), arc["angular_rate_radps"], 2000)
    env = cdrl.RadarVectorEnv(1, case, seed=0)
    env.reset()
    for slot in range(2000):
        truth = env.targets()[0]
        x, y = truth["state"][list(truth["id"]).index(arc["id"]), :2]
        assert math.atan2(y, x) % (2 * math.pi) == pytest.approx(expected[slot] % (2 * math.pi), abs=1e-9)
        assert math.hypot(x, y) == pytest.approx(arc["radius_m"], rel=1e-12)
        env.step(env.baseline_actions("ea", 0.9))


def _record_cells() -> dict[tuple[str, str], float]:
    return paper_cells.cells_of_json(make_cases.read_record()[2]["cells"])


def test_the_records_cells_keep_the_papers_orderings() -> None:
    assert paper_cells.order_breaks(_record_cells()) == []


# Cells the calibration does not bring within 10 % of the paper's Table: (case, rule) → the
# measured gap (docs/case-calibration.md, "What the fixed parameters allow", says why).
NOT_WITHIN_TEN_PERCENT = {
    ("case1", "ea"): "EA −1.812e4 against the paper's −2.42e4 (−25.1 %): the sentences leave 46 % of the slots "
    "with one target or none, where EA executes OA's dwells",
    ("case1", "da"): "DA −1.739e4 against the paper's −1.94e4 (−10.3 %)",
    ("case3_slow", "ea"): "EA −1.204e4 against the paper's −1.37e4 (−12.1 %): Case III's EA/OA is capped near 1.74",
}


@pytest.mark.parametrize(
    "cell",
    [
        pytest.param(k, id=f"{k[0]}-{k[1]}", marks=[pytest.mark.xfail(strict=True, reason=NOT_WITHIN_TEN_PERCENT[k])])
        if k in NOT_WITHIN_TEN_PERCENT
        else pytest.param(k, id=f"{k[0]}-{k[1]}")
        for k in paper_cells.PAPER
    ],
)
def test_a_baseline_cell_is_within_ten_percent_of_the_papers(cell: tuple[str, str]) -> None:
    ours, paper = _record_cells()[cell], paper_cells.PAPER[cell]
    assert abs(ours / paper - 1) <= 0.10, f"{cell}: {ours:.4g} against {paper:.4g}"


def test_the_record_reproduces() -> None:
    """The record's cells are what the case files give now (two of its ten episodes)."""
    record = make_cases.read_record()[2]
    params = paper_cells.params_of(record)
    got = paper_cells.utilities(params, 2, ("case1", "case4"))
    ten = paper_cells.utilities(params, 10, ("case1",))
    for (case, rule), v in ten.items():
        assert v == pytest.approx(record["cells"][case][rule.upper()], rel=1e-9)
    for (case, rule), v in got.items():
        assert v == pytest.approx(record["cells"][case][rule.upper()], rel=0.15)


def test_a_candidate_breaking_a_sentence_is_worse_than_any_that_keeps_them() -> None:
    params = paper_cells.params_of(make_cases.read_record()[2])
    feasible, _ = calibrate_cases.loss(params, 1, ("case1",))
    assert feasible < paper_cells.INFEASIBLE
    moved = [t if t.label != 4 else dataclasses.replace(t, appear_slot=1000) for t in params.targets]
    broken, cells = calibrate_cases.loss(dataclasses.replace(params, targets=tuple(moved)), 1, ("case1",))
    assert broken > paper_cells.INFEASIBLE and cells == {}


def test_the_excess_by_target_adds_up_to_each_cases_tracking_cost() -> None:
    """The report's attribution (a Python loop over ``VecEnv.tracks()``, by true target) runs the
    episodes the core's own rollout runs: it sums to the mean weighted tracking cost that rollout
    reports for each case. And a target whose true path keeps at least 1 km from both zones and
    both regions adds nothing to Cases II and IV: EA's dwells follow the track count alone."""
    record = make_cases.read_record()[2]
    by_case = calibration_report.excess_by_target(record, "ea", episodes=2)
    texts = calibration_report._scenario_texts(record)
    totals = {}
    for case in ("case1", "case2", "case4", "case4_plain"):
        scenario = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(record["snr0"])))])
        batch = collect("ea", scenario, num_envs=2, slots=scenario.episode_slots, seed=0, record=("infos",))
        totals[case] = float(np.mean(batch.infos["tracking_cost"]))
    for case, base in (("case2", "case1"), ("case4", "case4_plain")):
        zero = sum(v[0] for v in by_case[case].values())
        extra = sum(v[1] for v in by_case[case].values())
        assert zero == pytest.approx(totals[base], rel=1e-9)
        assert zero + extra == pytest.approx(totals[case], rel=1e-9)
        assert set(by_case[case]) <= {0, *narrative.LABELS}
    params = paper_cells.params_of(record)
    clear = []
    for case, episode in (("case2", params.targets), ("case4", params.episodes().get("case4", params.targets))):
        for t in episode:
            xy = narrative.trajectory(t.target()).xy
            r = np.hypot(xy[:, 0], xy[:, 1])
            d = np.hypot(xy[:, 0] - narrative.ASSET_M[0], xy[:, 1] - narrative.ASSET_M[1])
            boxes = [
                (xy[:, 0] >= b[0] - 1e3) & (xy[:, 0] <= b[1] + 1e3) & (xy[:, 1] >= b[2] - 1e3) & (xy[:, 1] <= b[3] + 1e3)
                for b in (narrative.REGION_1, narrative.REGION_2)
            ]
            clear_of_it = not any(b.any() for b in boxes) if case == "case4" else r.min() > 11e3 and d.min() > 11e3
            if clear_of_it and t.label in by_case[case]:
                clear.append((case, t.label))
    for case, label in clear:
        base, extra = by_case[case][label]
        assert extra == pytest.approx(0.0, abs=1e-6 * base)


def _paper_excess_ratio(rule: str) -> float:
    i, ii, iv = (paper_cells.PAPER[(case, rule)] for case in FROZEN)
    return (iv - i) / (ii - i)


def test_inside_the_weighted_zones_case_iv_adds_less_than_the_paper_needs_and_a_simulated_track_agrees() -> None:
    # docs/case-calibration.md's bound: a fixed-dwell track inside Case II's zones adds to Case IV
    # at most R times what it adds to Case II, R below the paper's (IV − I) / (II − I) for EA
    # and DA, so the rest of the paper's Case IV excess must come from the unweighted corners.
    bound = calibration_report.zone_excess_bound(make_cases.read_record()[2]["snr0"])
    need = min(_paper_excess_ratio("ea"), _paper_excess_ratio("da"))
    assert need > 1.8
    assert all(ratio < need for ratio, *_ in bound.values()), bound
    # Independently: the simulator's own EKF cost of a stationary target at the bound's point,
    # tracked with the bound's dwell in Cases I, II and IV (its steady state, slots 300-799).
    for ratio, x, y, tau in bound.values():
        costs = []
        for case in FROZEN:
            text = cdrl.scenarios.load(case).to_toml()
            still = f"[[targets]]\nappear_slot = 0\nposition_m = [{x}, {y}]\nvelocity_mps = [0.0, 0.0]\n"
            text = text[: text.find("[[targets]]")] + still
            env = cdrl.RadarVectorEnv(4, Scenario.from_toml(text, [("time.episode_slots", "800")]), seed=1)
            env.reset(seed=1)
            total = 0.0
            for t in range(800):
                tr = env.tracks()
                mine = tr["active"] & (tr["target_id"] >= 0)
                if t >= 300:
                    total += float(np.where(mine, tr["cost"] * tr["weight"], 0.0).sum())
                env.step(np.where(mine, tau, 0.0))
            costs.append(total)
        one, two, four = costs
        assert (four - one) / (two - one) == pytest.approx(ratio, rel=0.02)


def test_the_lost_track_rule_leaves_every_baseline_cell_as_it_was() -> None:
    """EA, DA and OA dwell on every track in every slot, so the default lost-track rule
    (docs/model.md §5) never fires for them: each cell is the paper's rule's to the last digit
    (docs/case-calibration.md, "The lost-track rule")."""
    cells = calibration_report.deletion_rule_cells(make_cases.read_record()[2], episodes=2)
    assert len(cells) == 15
    assert all(truth == lost for truth, lost in cells.values()), cells
