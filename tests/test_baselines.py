"""The baselines through Python: exact EA/DA splits on hand-built tracks, OA against a grid."""

from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import scenarios
from cdrl._core import oa_track_cost
from cdrl.baselines import DistanceAllocation, EqualAllocation, OptimizationAllocation, baseline, oa_dwell_times

TRACKS = """
name = "hand_built"
[time]
episode_slots = 500
[spawn]
enabled = false
[scan]
false_alarm_probability = 0.0
{targets}
"""


def scripted(tmp_path: Path, positions: list[tuple[float, float]]) -> cdrl.Scenario:
    blocks = "\n".join(
        f"[[targets]]\nappear_slot = 0\nposition_m = [{x}, {y}]\nvelocity_mps = [0.0, 0.0]\n" for x, y in positions
    )
    path = tmp_path / "s.toml"
    path.write_text(TRACKS.format(targets=blocks))
    return scenarios.load(path)


def confirmed_env(scenario: cdrl.Scenario, count: int) -> cdrl.RadarVectorEnv:
    env = cdrl.RadarVectorEnv(1, scenario, seed=2)
    env.reset(seed=2)
    for _ in range(100):
        if env.tracks()["active"][0].sum() == count:
            return env
        env.step(np.zeros((1, 5)))
    raise AssertionError("tracks were not confirmed")


def test_zero_tracks_give_everything_to_the_scan(tmp_path: Path) -> None:
    env = cdrl.RadarVectorEnv(1, scripted(tmp_path, [(5000.0, 0.0)]), seed=0)
    env.reset(seed=0)
    for policy in (EqualAllocation(), DistanceAllocation(), OptimizationAllocation()):
        np.testing.assert_array_equal(policy.act(None, env), np.zeros((1, 5)))


def test_one_track_gets_the_whole_budget(tmp_path: Path) -> None:
    env = confirmed_env(scripted(tmp_path, [(7000.0, 1000.0)]), 1)
    for policy in (EqualAllocation(0.6), DistanceAllocation(0.6), OptimizationAllocation(0.6)):
        a = policy.act(None, env)
        assert a[0, 0] == pytest.approx(1.5) and (a[0, 1:] == 0).all()


def test_equal_and_distance_splits_are_exact(tmp_path: Path) -> None:
    env = confirmed_env(scripted(tmp_path, [(6000.0, 0.0), (0.0, 9000.0), (-13000.0, 0.0)]), 3)
    active = env.tracks()["active"][0]
    ea = EqualAllocation(0.9).act(None, env)[0]
    np.testing.assert_allclose(ea[active], 2.25 / 3, rtol=1e-12)
    assert (ea[~active] == 0).all()
    state = env.tracks()["state"][0]
    predicted = np.hypot(state[:, 0] + 2.5 * state[:, 2], state[:, 1] + 2.5 * state[:, 3]) * active
    da = DistanceAllocation(0.9).act(None, env)[0]
    np.testing.assert_allclose(da, 2.25 * predicted / predicted.sum(), rtol=1e-12)
    oa = OptimizationAllocation(0.9).act(None, env)[0]
    assert oa.sum() == pytest.approx(2.25) and (oa[~active] == 0).all()
    assert np.argsort(oa[active]).tolist() == np.argsort(predicted[active]).tolist(), "farther tracks get more"


def test_oa_check_values_and_grid_search() -> None:
    # The check allocation is for SNR0 = 1 (0 dB), as in the Rust test.
    at_0_db = scenarios.load("train", measurement={"snr0": 1.0})
    dwell = oa_dwell_times([6000.0, 9000.0, 13000.0], [1, 1, 1], 2.25, at_0_db)
    np.testing.assert_allclose(dwell, [0.213, 0.578, 1.459], atol=1.5e-3)
    s = scenarios.load("train")
    for ranges, weights in (
        ([6000.0, 15000.0], [1.0, 1.0]),
        ([7000.0, 12000.0], [8.0, 1.0]),
        ([6000.0, 9000.0, 13000.0], [1.0, 2.0, 1.0]),
    ):
        oa = oa_dwell_times(ranges, weights, 2.25)

        def cost(taus: np.ndarray, ranges: list[float] = ranges, weights: list[float] = weights) -> float:
            return sum(w * oa_track_cost(float(t), r, s) for r, w, t in zip(ranges, weights, taus, strict=True))

        grid = np.linspace(0.01, 2.24, 120)
        if len(ranges) == 2:
            best = min(cost(np.array([a, 2.25 - a])) for a in grid)
        else:
            best = min(cost(np.array([a, b, 2.25 - a - b])) for a in grid for b in grid if a + b < 2.25)
        assert cost(oa) <= best * 1.01


def test_oa_knows_the_interference_factor() -> None:
    plain = oa_dwell_times([9000.0, 9000.0], [1.0, 1.0], 2.0)
    noisy = oa_dwell_times([9000.0, 9000.0], [1.0, 1.0], 2.0, noise_multipliers=[1.0, 7.0])
    assert plain[0] == pytest.approx(plain[1]) and noisy[1] > noisy[0]


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="track_fraction"):
        EqualAllocation(1.5)
    with pytest.raises(ValueError, match="unknown baseline"):
        baseline("xa")
    with pytest.raises(ValueError, match="same length"):
        oa_dwell_times([1000.0, 2000.0], [1.0], 1.0)
    with pytest.raises(ValueError, match="positive"):
        oa_dwell_times([-1000.0], [1.0], 1.0)
    with pytest.raises(ValueError, match="budget_s"):
        oa_dwell_times([1000.0], [1.0], float("nan"))
