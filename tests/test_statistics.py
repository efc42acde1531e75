"""Across-seed statistics against hand-computed values and rliable's own functions."""

import math

import numpy as np
import pytest
from rliable import metrics
from scipy import stats

from cdrl import statistics
from cdrl.evaluation import EvaluationResult
from cdrl.reporting import MethodResults, summary_records


def test_iqm_is_the_mean_of_the_middle_half() -> None:
    scores = np.array([[1.0, 8.0, 3.0, 100.0], [-50.0, 4.0, 5.0, 6.0]])  # 2 seeds × 4 episodes
    # Sorted: -50 1 3 4 5 6 8 100; the middle half is 3 4 5 6.
    est = statistics.iqm(scores)
    assert est.mean == pytest.approx(4.5)
    assert est.mean == pytest.approx(metrics.aggregate_iqm(scores))
    assert est.mean == pytest.approx(stats.trim_mean(scores.ravel(), 0.25))
    assert est.low <= est.mean <= est.high
    assert statistics.iqm(scores) == est  # seeded bootstrap: the same interval every time
    np.random.seed(1)  # noqa: NPY002  (and the caller's global generator is left as it was)
    before = np.random.random()  # noqa: NPY002
    np.random.seed(1)  # noqa: NPY002
    statistics.iqm(scores)
    assert np.random.random() == before  # noqa: NPY002


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (5, 4), (5, 10), (10, 1), (3, 7)])
def test_the_interquartile_mean_is_rliables(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    for _ in range(50):
        scores = rng.standard_t(2, size=shape) * 1e4  # heavy tails: the trimming matters
        assert statistics.interquartile_mean(scores) == pytest.approx(metrics.aggregate_iqm(scores), rel=1e-12, abs=1e-9)


def _rliable_interval(m: np.ndarray, statistic) -> np.ndarray:
    """rliable's own stratified percentile bootstrap, replicate by replicate, under the seed
    ``statistics`` uses."""
    from rliable.library import StratifiedBootstrap

    np.random.seed(statistics.BOOTSTRAP_SEED)  # noqa: NPY002
    bootstrap = StratifiedBootstrap(m)
    return np.asarray(bootstrap.conf_int(statistic, reps=statistics.BOOTSTRAP_REPS, size=0.95, method="percentile"))


@pytest.mark.parametrize("shape", [(5, 10), (2, 3), (10, 1)])
def test_the_vectorised_bootstrap_is_rliables(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(7)
    m = rng.standard_t(3, size=shape) * 1e3
    ours = statistics.iqm(m)
    low, high = _rliable_interval(statistics.as_matrix(m), lambda x: np.array([metrics.aggregate_iqm(x)]))[:, 0]
    assert (ours.low, ours.high) == pytest.approx((low, high), rel=1e-12)
    # The mean, with NaN scores (T_init of an episode that confirmed nothing) ignored.
    m[0, 0] = np.nan
    ours = statistics.mean(m)
    low, high = _rliable_interval(statistics.as_matrix(m), lambda x: np.array([np.nanmean(x)]))[:, 0]
    assert (ours.low, ours.high) == pytest.approx((low, high), rel=1e-12)
    # The performance profile's band.
    taus = np.linspace(-2e3, 2e3, 9)
    _, band = statistics.performance_profile({"x": m[:, 1:] if shape[1] > 1 else m}, taus)["x"]
    x = statistics.as_matrix(m[:, 1:] if shape[1] > 1 else m)
    if x.shape[0] > 1 and np.isfinite(x).all():
        expected = _rliable_interval(x, lambda y: (y.reshape(-1, 1) > taus).mean(axis=0))
        np.testing.assert_allclose(band, expected, rtol=1e-12)


def test_the_relative_gap_and_its_interval_are_rliables() -> None:
    from rliable.library import StratifiedIndependentBootstrap

    rng = np.random.default_rng(3)
    x, y = rng.normal(-97.0, 6.0, (5, 10)), rng.normal(-100.0, 6.0, (6, 10))

    def gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([(metrics.aggregate_iqm(a) - metrics.aggregate_iqm(b)) / abs(metrics.aggregate_iqm(b))])

    ours = statistics.relative_gap(x, y)
    assert ours.mean == pytest.approx(gap(x, y)[0], rel=1e-12)
    # rliable draws its replicates in another order, so the two intervals agree to Monte Carlo
    # error (2000 replicates: a few per cent of the width), not digit for digit.
    np.random.seed(11)  # noqa: NPY002
    low, high = np.asarray(StratifiedIndependentBootstrap(x, y).conf_int(gap, reps=2000, size=0.95, method="percentile"))[:, 0]
    width = high - low
    assert ours.low == pytest.approx(low, abs=0.1 * width) and ours.high == pytest.approx(high, abs=0.1 * width)
    assert ours.low < ours.mean < ours.high
    # One run on a side: nothing to resample across seeds.
    assert math.isnan(statistics.relative_gap(x, y[:1]).low)
    with pytest.raises(ValueError, match="same episodes"):
        statistics.relative_gap(x, y[:, :3])


def test_probability_of_improvement_by_hand() -> None:
    x = np.array([[1.0, 5.0], [3.0, 7.0]])  # 2 runs × 2 episodes
    y = np.array([[2.0, 7.0]])  # a baseline: one run
    # Episode 0: x ∈ {1, 3} vs 2 → (0 + 1)/2 = 0.5; episode 1: {5, 7} vs 7 → (0 + 0.5)/2 = 0.25.
    assert statistics.probability_of_improvement(x, y) == pytest.approx((0.5 + 0.25) / 2)
    assert statistics.probability_of_improvement(x, x) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="same episodes"):
        statistics.probability_of_improvement(x, np.zeros((1, 3)))


def test_a_single_run_bootstraps_over_its_episodes() -> None:
    rng = np.random.default_rng(0)
    one = rng.normal(10.0, 1.0, (1, 400))
    est = statistics.mean(one)
    assert est.mean == pytest.approx(one.mean())
    # The bootstrap interval of a mean of 400 N(10, 1) draws: about ±1.96/20.
    assert est.high - est.low == pytest.approx(2 * 1.96 / 20, rel=0.2)
    nan_t_init = np.array([[1.0, np.nan, 3.0]])
    assert statistics.mean(nan_t_init).mean == pytest.approx(2.0)
    assert math.isnan(statistics.mean(np.full((2, 2), np.nan)).mean)


def _result(policy: str, utilities: list[float]) -> EvaluationResult:
    keys = ("tracking_cost", "n_miss", "t_init_s", "never_confirmed", "lost_tracks", "max_track_cost")
    per_episode = {k: np.zeros(len(utilities)) for k in keys}
    per_episode |= {"utility": np.array(utilities), "budget_fraction": np.full(len(utilities), 0.9)}
    per_episode["over_budget_rate"] = np.zeros(len(utilities))
    return EvaluationResult(policy, "case1", 0, 10, 2.5, 0.9, None, 1.0, per_episode)


def test_summary_records_carry_the_across_seed_statistics() -> None:
    table = {
        ("CDRL-DDPG", "case1"): MethodResults(
            "CDRL-DDPG", "case1", [_result("CDRL-DDPG", [3.0, 4.0]), _result("CDRL-DDPG", [5.0, 6.0])], [0, 1]
        ),
        ("EA", "case1"): MethodResults("EA", "case1", [_result("EA", [1.0, 2.0])]),
        ("DA", "case1"): MethodResults("DA", "case1", [_result("DA", [4.5, 4.5])]),
        ("OA", "case1"): MethodResults("OA", "case1", [_result("OA", [9.0, 9.0])]),
    }
    [learned, *_] = summary_records(table)
    assert learned["seeds"] == [0, 1] and learned["episodes"] == 2
    assert learned["utility_iqm"]["mean"] == pytest.approx(stats.trim_mean([3, 4, 5, 6], 0.25))
    assert learned["prob_improvement"] == {"EA": 1.0, "DA": 0.5, "OA": 0.0}
    assert learned["budget_fraction"]["mean"] == pytest.approx(0.9)
