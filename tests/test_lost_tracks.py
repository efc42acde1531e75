"""The lost-track rule (docs/model.md §5), checked from outside the core: a starved track is
deleted in the first slot it has gone three slots unmeasured with its prediction's azimuth σ
above one beam width (computed here from the track's state and covariance with numpy), not
before; its target then counts in
N_miss until the scan re-detects and re-confirms it; and under the paper's ``truth`` rule the
same starved track is kept, its cost growing without bound."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import scenarios

ONE_TARGET = """
name = "one_target"
[time]
episode_slots = 400
[spawn]
probability = 0.0
[scan]
false_alarm_probability = 0.0
[[targets]]
appear_slot = 0
position_m = [{x}, 0.0]
velocity_mps = [0.0, 1.0]
"""
BEAM_RAD = math.radians(2.0)  # scan.beam_spacing_deg, tracker.lost_beamwidths = 1
LOST_UNMEASURED_SLOTS = 3  # tracker.lost_unmeasured_slots
T0 = 2.5
SIGMA_W2 = 16.0


def predicted_azimuth_std(state: np.ndarray, cov: np.ndarray) -> float:
    """The one-slot prediction's azimuth σ (rad): F P Fᵀ + Q through the azimuth's gradient."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = T0
    g = np.array([[T0**2 / 2, 0], [0, T0**2 / 2], [T0, 0], [0, T0]])
    ahead, p = f @ state, f @ cov @ f.T + SIGMA_W2 * g @ g.T
    r2 = ahead[0] ** 2 + ahead[1] ** 2
    grad = np.array([-ahead[1] / r2, ahead[0] / r2])
    return float(np.sqrt(grad @ p[:2, :2] @ grad))


def env_at(tmp_path: Path, x: float, **overrides: object) -> cdrl.RadarEnv:
    path = tmp_path / "one_target.toml"
    path.write_text(ONE_TARGET.format(x=x))
    env = cdrl.RadarEnv(scenarios.load(path, **overrides))
    env.reset(seed=3)
    return env


def track_it(env: cdrl.RadarEnv, slots: int = 20) -> None:
    """Dwells 1 s on slot 0 until the target is tracked and measured for ``slots`` slots."""
    held = 0
    for _ in range(200):
        env.step(np.array([1.0, 0, 0, 0, 0]))
        held = held + 1 if env.tracks()["active"][0] else 0
        if held >= slots:
            return
    raise AssertionError("the target was never tracked")


@pytest.mark.parametrize("x", [1_000.0, 5_000.0, 14_000.0])
def test_a_starved_track_is_lost_when_its_beam_would_point_blind_and_not_before(tmp_path: Path, x: float) -> None:
    env = env_at(tmp_path, x)
    track_it(env)
    starved = 0
    while True:
        t = env.tracks()
        assert t["active"][0]
        *_, info = env.step(np.zeros(5))
        starved += 1
        # Blind: the prediction from the end of this unmeasured slot (the prior of the state
        # held before it), against one beam width.
        blind = predicted_azimuth_std(*_prior(t)) > BEAM_RAD
        # Lost if and only if unmeasured for three slots in a row and blind.
        assert env.tracks()["active"][0] == (starved < LOST_UNMEASURED_SLOTS or not blind), (starved, blind)
        if not env.tracks()["active"][0]:
            break
        assert int(info["n_miss"]) == 0
        assert starved < 100
    # 3 slots at 1 km (the three misses in a row bind), 4 at 5 km, 6 at
    # 14 km (docs/model.md §5, the filter's σ²_w = 16 m²/s⁴): the cost never ran away.
    assert starved == {1_000.0: 3, 5_000.0: 4, 14_000.0: 6}[x], starved
    assert env.tracks()["cost"].max() == 0.0
    # The target is now missed, and the scan (which looks for untracked targets) re-confirms it.
    *_, info = env.step(np.zeros(5))
    assert int(info["n_miss"]) == 1 and int(info["targets_present"]) == 1
    waited = 0
    while not env.tracks()["active"].any():
        *_, info = env.step(np.array([1.0, 0, 0, 0, 0]))
        waited += 1
        assert waited < 40, "the lost target was never re-confirmed"
    # M-of-N: at least two more scans before the third detection confirms it.
    assert waited >= 2 and int(info["n_miss"]) == 0


def _prior(before: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Track slot 0's state and covariance at the end of an unmeasured slot: the prediction of
    those held before it."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = T0
    g = np.array([[T0**2 / 2, 0], [0, T0**2 / 2], [T0, 0], [0, T0]])
    return f @ before["state"][0], f @ before["covariance"][0] @ f.T + SIGMA_W2 * g @ g.T


def test_under_the_papers_rule_the_starved_track_is_kept(tmp_path: Path) -> None:
    env = env_at(tmp_path, 14_000.0, tracker={"deletion": "truth"})
    track_it(env)
    for _ in range(300):
        env.step(np.zeros(5))
    t = env.tracks()
    assert t["active"][0] and t["cost"][0] > 1e9


def test_the_rule_and_its_threshold_are_configurable_and_checked(tmp_path: Path) -> None:
    wide = env_at(tmp_path, 14_000.0, tracker={"lost_beamwidths": 3.0})
    narrow = env_at(tmp_path, 14_000.0)
    for env in (wide, narrow):
        track_it(env)
    lasted = []
    for env in (wide, narrow):
        for k in range(200):
            env.step(np.zeros(5))
            if not env.tracks()["active"][0]:
                lasted.append(k)
                break
    # σ grows between t (the velocity's own variance) and t^1.5 (the process noise) without
    # measurements: three beam widths take between 3^(2/3) ≈ 2.1 and 3 times as long.
    assert 2.0 <= (lasted[0] + 1) / (lasted[1] + 1) <= 3.0, lasted
    with pytest.raises(ValueError, match="lost_beamwidths"):
        scenarios.load("train", tracker={"lost_beamwidths": 0.0})
    with pytest.raises(ValueError, match="lost_unmeasured_slots"):
        scenarios.load("train", tracker={"lost_unmeasured_slots": 0})
    with pytest.raises(ValueError, match="deletion"):
        scenarios.load("train", tracker={"deletion": "sometimes"})
