"""The behaviour findings' measures (cdrl.behaviour): closed forms on synthetic runs, what a
feature-blind and the optimal allocation score, and the confound they remove."""

from __future__ import annotations

import math

import numpy as np
import pytest

import cdrl
from cdrl import behaviour
from cdrl.baselines import baseline


def equal_split(ids: np.ndarray, total_s: float = 2.25) -> np.ndarray:
    tracked = ids >= 0
    return np.where(tracked, total_s / np.maximum(tracked.sum(axis=1, keepdims=True), 1), 0.0)


def synthetic(rng: np.random.Generator, slots: int = 200, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Track ids (2–5 tracked targets per slot, in shuffled slots) and weights in [1, 10]."""
    ids = np.full((slots, n), -1)
    for t in range(slots):
        k = rng.integers(2, n + 1)
        ids[t, rng.permutation(n)[:k]] = rng.permutation(20)[:k]
    return ids, np.where(ids >= 0, rng.uniform(1, 10, (slots, n)), 0.0)


def test_a_share_proportional_to_the_centred_feature_has_correlation_one_and_its_slope() -> None:
    rng = np.random.default_rng(0)
    ids, w = synthetic(rng)
    ref = equal_split(ids)
    k = 0.01  # share gained per unit of weight above the slot's mean
    tracked = ids >= 0
    mean_w = (w * tracked).sum(axis=1, keepdims=True) / tracked.sum(axis=1, keepdims=True)
    share = ref / ref.sum(axis=1, keepdims=True) + k * (w - mean_w) * tracked
    r = behaviour.share_response(ids, ref, ids, share * 2.0, w)  # any total: shares are what count
    assert r.correlation == pytest.approx(1.0, abs=1e-12)
    assert r.slope == pytest.approx(k, rel=1e-9)
    assert r.slots == len(ids)
    # The same change against a feature unrelated to it: no response beyond sampling noise.
    unrelated = behaviour.share_response(ids, ref, ids, share, np.where(tracked, rng.uniform(1, 10, w.shape), 0.0))
    assert abs(unrelated.correlation) < 0.15


def test_the_tracks_are_matched_by_target_not_by_slot_and_unmatched_slots_are_skipped() -> None:
    ids = np.array([[1, 2, -1], [1, 2, -1], [1, 2, 3]])
    ref_dwell = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    moved = np.array([[2, 1, -1], [1, 2, -1], [1, 2, -1]])  # slot 0 reordered, slot 2 lost target 3
    dwell = np.array([[1.0, 3.0, 0.0], [3.0, 1.0, 0.0], [1.0, 3.0, 0.0]])
    weight = np.array([[1.0, 5.0, 0.0], [5.0, 1.0, 0.0], [1.0, 5.0, 0.0]])  # target 1 weighs 5 in slots 0–1
    r = behaviour.share_response(ids, ref_dwell, moved, dwell, weight)
    assert r.slots == 2 and r.correlation == pytest.approx(1.0)
    # Slot 1 with the feature unknown: only slot 0 is compared.
    weight[1, 0] = np.nan
    assert behaviour.share_response(ids, ref_dwell, moved, dwell, weight).slots == 1


def test_bad_input_is_refused_by_name() -> None:
    ids = np.zeros((3, 2), int)
    with pytest.raises(ValueError, match="shapes differ"):
        behaviour.share_response(ids, np.zeros((3, 2)), ids, np.zeros((3, 2)), np.zeros((4, 2)))
    r = cdrl.evaluate(baseline("ea"), "case1", episodes=1, record_series=False, progress=False, time={"episode_slots": 50})
    with pytest.raises(ValueError, match="no recorded series"):
        behaviour.weight_response(r, r)
    with pytest.raises(ValueError, match="never tracks target 4"):
        behaviour.dwell_on(cdrl.evaluate(baseline("ea"), "case1", episodes=1, progress=False, time={"episode_slots": 50}), 4)


@pytest.fixture(scope="module")
def runs() -> dict[tuple[str, str], cdrl.EvaluationResult]:
    return {
        (m, c): cdrl.evaluate(baseline(m), c, episodes=1, progress=False)
        for m in ("ea", "oa")
        for c in ("case1", "case2", "case4", "case4_clear")
    }


def pooled_correlation(r: cdrl.EvaluationResult) -> float:
    """The plain correlation of weight and dwell over every tracked (slot, track)."""
    ids, w, d = r.series["track_target_id"], r.series["track_weight"], r.series["dwell_s"]
    return float(np.corrcoef(w[ids >= 0], d[ids >= 0])[0, 1])


def test_a_feature_blind_allocation_scores_zero_and_the_optimal_one_responds(runs: dict) -> None:
    # EA ignores weights and interference: within a slot its shares are equal in both runs.
    assert behaviour.weight_response(runs[("ea", "case1")], runs[("ea", "case2")]).correlation == 0.0
    assert behaviour.interference_response(runs[("ea", "case4_clear")], runs[("ea", "case4")]).correlation == 0.0
    # OA minimises Σ w c: a heavier or noisier target is worth more dwell.
    w, i = (
        behaviour.weight_response(runs[("oa", "case1")], runs[("oa", "case2")]),
        behaviour.interference_response(runs[("oa", "case4_clear")], runs[("oa", "case4")]),
    )
    assert w.correlation > 0.5 and w.slope > 0 and w.slots > 1000
    assert i.correlation > 0.5 and i.slope > 0 and i.slots > 100


def test_the_pooled_correlation_ranks_equal_allocation_above_the_optimum() -> None:
    """Why the measure is paired and within the slot: over all slots, the correlation of weight
    and dwell can rank EA above OA, because it measures how many tracks share a slot. Shown on
    the episode that made the case (numpy seed 600's draw, the Case II of docs/findings.md's
    table, before the case calibration), whose lone early target carries a high weight."""
    from cdrl._core import Scenario
    from tools.cases import make_cases

    text = make_cases.case_texts(make_cases.draw(600), make_cases.Arc(10_000.0, math.pi / 4))["case2"]
    scen = Scenario.from_toml(text, [])
    ea, oa = (cdrl.evaluate(baseline(m), scen, episodes=1, progress=False) for m in ("ea", "oa"))
    assert pooled_correlation(ea) > pooled_correlation(oa) + 0.05


def test_the_report_lists_each_finding_whose_cases_it_holds(runs: dict) -> None:
    from cdrl.reporting import MethodResults, behaviour_tables

    table = {("EA", c): MethodResults("EA", c, [runs[("ea", c)]]) for c in ("case1", "case2")}
    # A two-seed "method" whose seed 0 is OA and seed 1 is EA: one seed responds, one does not.
    for c in ("case1", "case2"):
        table[("X", c)] = MethodResults("X", c, [runs[("oa", c)], runs[("ea", c)]], [0, 1])
    text = behaviour_tables(table)
    assert "Case II" in text and "Case IV" not in text and "Case III" not in text
    assert "1 of 2 seeds above EA" in text
    oa = behaviour.weight_response(runs[("oa", "case1")], runs[("oa", "case2")]).correlation
    assert f"| X | 0 | {oa:.3g} |" in text and "| X | 1 | 0 |" in text
    assert behaviour_tables({k: v for k, v in table.items() if k[1] == "case1"}) == ""
