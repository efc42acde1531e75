"""The case files against the paper's account of its test episode and against their record.

Cases I, II and IV share one frozen episode chosen by ``calibrate_cases.py``; the paper
describes its own episode in words (``cdrl.scenarios.narrative``), and every sentence must hold
of ours. The files are generated from ``case_calibration.json``, SNR0's default is the record's,
and the checks' trajectory model is the simulator's truth.
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

import cdrl
from cdrl._core import Scenario
from cdrl.rollouts import collect
from cdrl.scenarios import calibrate_cases, make_cases, narrative

FROZEN = ("case1", "case2", "case4")


def _targets(name: str) -> list[dict]:
    return tomllib.loads(cdrl.scenarios.path_of(name).read_text(encoding="utf-8"))["targets"]


@pytest.mark.parametrize("check", [c.name for c in narrative.checks(_targets("case1"))])
def test_every_sentence_of_the_papers_account_holds_of_the_frozen_episode(check: str) -> None:
    result = {c.name: c for c in narrative.checks(_targets("case1"))}[check]
    assert result.holds, result.measured


def test_cases_one_two_and_four_share_the_episode_and_target_five_starts_near_the_asset() -> None:
    first = _targets("case1")
    assert all(_targets(c) == first for c in FROZEN) and 5 <= len(first) <= 6
    fifth = sorted(first, key=lambda t: t["appear_slot"])[4]
    assert math.dist(fifth["position_m"], narrative.ASSET_M) <= 10_000.0
    for t in first:  # inside the spawn model's ranges (docs/model.md §2)
        r, _, v, _ = narrative.spawn_coordinates(t)
        assert t["appear_slot"] % 100 == 0 and 5000.0 - 1e-3 <= r <= 15000.0 + 1e-3 and 0.5 - 1e-6 <= v <= 2.0 + 1e-6


def test_the_case_files_are_the_records_and_snr0_is_its_default() -> None:
    targets, arc, record = make_cases.read_record()
    for name, text in make_cases.case_texts(targets, arc, record["provenance"]).items():
        assert cdrl.scenarios.path_of(name).read_text(encoding="utf-8") == text, f"{name}.toml is not generated from the record"
    snr0 = tomllib.loads(cdrl.scenarios.load("train").to_toml())["measurement"]["snr0"]
    assert snr0 == pytest.approx(record["snr0"], rel=1e-12)


def test_the_narrative_trajectories_are_the_simulators_truth() -> None:
    env = cdrl.RadarVectorEnv(1, "case1", seed=0)
    env.reset()
    expected = {k: narrative.trajectory(t) for k, t in enumerate(_targets("case1"))}
    for slot in range(6000):
        truth = env.targets()[0]
        if slot % 500 == 0:
            alive = sorted(
                (tr.xy[slot - tr.first] for tr in expected.values() if tr.first <= slot < tr.first + len(tr.xy)), key=tuple
            )
            got = sorted(truth["state"][:, :2], key=tuple)
            assert len(got) == len(alive), f"slot {slot}"
            np.testing.assert_allclose(np.array(got).reshape(-1, 2), np.array(alive).reshape(-1, 2), atol=1e-6)
        env.step(env.baseline_actions("ea", 0.9))


def _record_cells() -> dict[tuple[str, str], float]:
    return calibrate_cases.cells_of_json(make_cases.read_record()[2]["cells"])


def test_the_records_cells_keep_the_papers_orderings() -> None:
    assert calibrate_cases.order_breaks(_record_cells()) == []


# Cells the calibration does not bring within 10 % of the paper's Table: (case, rule) → the
# measured gap (docs/case-calibration.md, "What the fixed parameters allow", says why).
NOT_WITHIN_TEN_PERCENT = {
    ("case1", "da"): "DA −2.200e4 against the paper's −1.94e4 (+13.4 %)",
    ("case1", "oa"): "OA −2.143e4 against the paper's −1.82e4 (+17.7 %)",
    ("case2", "ea"): "EA −4.645e4 against the paper's −4.10e4 (+13.3 %): Case II's weights cost more than the paper's",
    ("case2", "da"): "DA −4.641e4 against the paper's −3.90e4 (+19.0 %)",
    ("case2", "oa"): "OA −4.402e4 against the paper's −3.59e4 (+22.6 %)",
    ("case3_slow", "ea"): "EA −1.142e4 against the paper's −1.37e4 (−16.7 %): Case III's EA/OA is capped near 1.7",
    ("case4", "ea"): "EA −3.795e4 against the paper's −5.57e4 (−31.9 %): the interference costs less than the paper's",
    ("case4", "da"): "DA −3.803e4 against the paper's −5.59e4 (−32.0 %)",
    ("case4", "oa"): "OA −3.651e4 against the paper's −5.05e4 (−27.7 %)",
}


@pytest.mark.parametrize(
    "cell",
    [
        pytest.param(k, id=f"{k[0]}-{k[1]}", marks=[pytest.mark.xfail(strict=True, reason=NOT_WITHIN_TEN_PERCENT[k])])
        if k in NOT_WITHIN_TEN_PERCENT
        else pytest.param(k, id=f"{k[0]}-{k[1]}")
        for k in calibrate_cases.PAPER
    ],
)
def test_a_baseline_cell_is_within_ten_percent_of_the_papers(cell: tuple[str, str]) -> None:
    ours, paper = _record_cells()[cell], calibrate_cases.PAPER[cell]
    assert abs(ours / paper - 1) <= 0.10, f"{cell}: {ours:.4g} against {paper:.4g}"


def test_the_record_reproduces() -> None:
    """The record's cells are what the case files give now (two of its ten episodes)."""
    targets, arc, record = make_cases.read_record()
    got = calibrate_cases.utilities(targets, record["snr0"], arc, 2, ("case1", "case4"))
    ten = calibrate_cases.utilities(targets, record["snr0"], arc, 10, ("case1",))
    for (case, rule), v in ten.items():
        assert v == pytest.approx(record["cells"][case][rule.upper()], rel=1e-9)
    for (case, rule), v in got.items():
        assert v == pytest.approx(record["cells"][case][rule.upper()], rel=0.15)


def test_the_excess_by_target_adds_up_to_each_cases_tracking_cost() -> None:
    """The report's attribution (a Python loop over ``VecEnv.tracks()``, by true target) runs the
    episodes the core's own rollout runs: it sums to the mean weighted tracking cost that rollout
    reports for each case. And a target whose true path keeps at least 1 km from both zones and
    both regions adds nothing to Cases II and IV: EA's dwells follow the track count alone."""
    from cdrl.scenarios import calibration_report

    targets, arc, record = make_cases.read_record()
    by_target = calibration_report.excess_by_target(record, "ea", episodes=2)
    texts = make_cases.case_texts(targets, arc)
    totals = []
    for case in ("case1", "case2", "case4"):
        scenario = Scenario.from_toml(texts[case], [("measurement.snr0", repr(float(record["snr0"])))])
        batch = collect("ea", scenario, num_envs=2, slots=scenario.episode_slots, seed=0, record=("infos",))
        totals.append(float(np.mean(batch.infos["tracking_cost"])))
    one, two, four = (sum(v[i] for v in by_target.values()) for i in range(3))
    assert one == pytest.approx(totals[0], rel=1e-9)
    assert one + two == pytest.approx(totals[1], rel=1e-9)
    assert one + four == pytest.approx(totals[2], rel=1e-9)
    assert set(by_target) <= set(range(len(targets) + 1))
    clear = []
    for k, t in enumerate(targets, start=1):
        xy = narrative.trajectory(t.target()).xy
        r = np.hypot(xy[:, 0], xy[:, 1])
        d = np.hypot(xy[:, 0] - narrative.ASSET_M[0], xy[:, 1] - narrative.ASSET_M[1])
        boxes = [
            (xy[:, 0] >= b[0] - 1e3) & (xy[:, 0] <= b[1] + 1e3) & (xy[:, 1] >= b[2] - 1e3) & (xy[:, 1] <= b[3] + 1e3)
            for b in (narrative.REGION_1, narrative.REGION_2)
        ]
        if r.min() > 11e3 and d.min() > 11e3 and not any(b.any() for b in boxes):
            clear.append(k)
    assert clear, "the record has no target clear of the zones and regions to check"
    for k in clear:
        assert by_target[k][1] == pytest.approx(0.0, abs=1e-6 * by_target[k][0])
        assert by_target[k][2] == pytest.approx(0.0, abs=1e-6 * by_target[k][0])


def _paper_excess_ratio(rule: str) -> float:
    i, ii, iv = (calibrate_cases.PAPER[(case, rule)] for case in FROZEN)
    return (iv - i) / (ii - i)


def test_inside_the_weighted_zones_case_iv_adds_less_than_the_paper_needs_and_a_simulated_track_agrees() -> None:
    # docs/case-calibration.md's bound: a fixed-dwell track inside Case II's zones adds to Case IV
    # at most R times what it adds to Case II, R below the paper's (IV − I) / (II − I) for EA
    # and DA, so the rest of the paper's Case IV excess must come from the unweighted corners.
    from cdrl.scenarios import calibration_report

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
