"""Property tests over arbitrary input (hypothesis): whatever a user passes, the envs and the
scenario loader either do what the model document says or raise the library's own error, and
a rejected call changes nothing."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import cdrl
from cdrl import scenarios

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
T0 = 2.5

floats = st.floats(allow_nan=True, allow_infinity=True, width=64) | st.sampled_from([0.0, 1e-300, 1e300, 1e308, -0.0, -1.0])
dwell_arrays = hnp.arrays(np.float64, st.sampled_from([(2, 5), (2, 4), (5,), (1, 5), (2, 5, 1)]), elements=floats)
level_arrays = hnp.arrays(
    st.sampled_from([np.int64, np.int32, np.uint8, np.uint64, np.float64]),
    st.sampled_from([(2, 5), (2, 6)]),
    elements=st.integers(0, 20),
)


def _twins(observation: str = "ddpg", warm: int = 0) -> tuple[cdrl.RadarVectorEnv, cdrl.RadarVectorEnv]:
    """Two identical envs, stepped ``warm`` slots with OA (Case I has tracks after ~30)."""
    pair = []
    for _ in range(2):
        env = cdrl.RadarVectorEnv(2, "case1", seed=11, observation=observation, num_threads=1)
        for _ in range(warm):
            env.step(env.baseline_actions("oa"))
        pair.append(env)
    return pair[0], pair[1]


@SETTINGS
@given(actions=dwell_arrays)
def test_any_dwell_array_is_executed_by_the_rule_or_rejected(actions: np.ndarray) -> None:
    a, b = _twins(warm=150)
    try:
        obs, reward, _, _, info = a.step(actions)
    except cdrl.ActionError:
        # Rejected: nothing changed, so the twin steps in lockstep afterwards.
        pass
    else:
        obs_b, *_ = b.step(actions)
        np.testing.assert_array_equal(obs, obs_b)
        assert np.all((info["budget_fraction"] >= 0) & (info["budget_fraction"] <= 1 + 1e-12))
        assert np.isfinite(obs).all() and np.isfinite(reward).all()
        finite = np.asarray(actions, dtype=np.float64)
        assert np.isfinite(finite).all() and (finite >= 0).all()
    oa, *_ = a.step(a.baseline_actions("oa"))
    ob, *_ = b.step(b.baseline_actions("oa"))
    np.testing.assert_array_equal(oa, ob)


@SETTINGS
@given(actions=hnp.arrays(np.float64, (2, 5), elements=st.floats(0.0, 1e308)), factor=st.floats(1.0, 1e3))
def test_over_budget_requests_depend_only_on_their_shares(actions: np.ndarray, factor: float) -> None:
    a, b = _twins(warm=150)
    big = actions + 10 * T0  # every row over budget, whatever the active slots
    with np.errstate(over="ignore"):
        scaled = big * factor
    if not np.isfinite(scaled).all():
        return
    oa, *_ = a.step(big)
    ob, *_ = b.step(scaled)
    np.testing.assert_allclose(oa, ob, rtol=1e-9, atol=1e-9)


@SETTINGS
@given(levels=level_arrays)
def test_any_level_array_is_executed_or_rejected(levels: np.ndarray) -> None:
    a, b = _twins("per_target")
    try:
        obs, *_ = a.step(levels)
    except cdrl.ActionError:
        assert levels.shape != (2, 5) or levels.dtype.kind == "f" or (levels > 10).any()
    else:
        obs_b, *_ = b.step(levels)
        np.testing.assert_array_equal(obs, obs_b)
    zero = np.zeros((2, 5), dtype=np.int64)
    np.testing.assert_array_equal(a.step(zero)[0], b.step(zero)[0])


FIELDS = [
    "time.revisit_interval_s",
    "time.episode_slots",
    "spawn.probability",
    "spawn.initial_targets_max",
    "measurement.snr0",
    "scan.n_pulses",
    "scan.pfa",
    "scan.swerling",
    "initiation.m",
    "initiation.n",
    "initiation.max_buffers",
    "tracker.max_tracks",
    "reward.budget_limit",
    "dual.learning_rate",
    "action.dwell_levels",
    "time",
    "spawn",
    "no_such_section",
    "time.no_such_field",
]
values = (
    st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5)
    | st.booleans()
    | st.lists(st.integers(0, 3), max_size=3)
    | st.dictionaries(st.sampled_from(["a", "episode_slots"]), st.integers(0, 5), max_size=2)
)


@SETTINGS
@given(field=st.sampled_from(FIELDS), value=values)
def test_any_override_gives_a_valid_scenario_or_a_config_error(field: str, value: Any) -> None:
    try:
        scenario = scenarios.load("train", **{field: value})
    except cdrl.ConfigError as e:
        assert str(e)
        return
    # Accepted: the result is usable at once (an env builds and steps).
    env = cdrl.RadarEnv(scenario, seed=0)
    env.reset()
    env.step(np.zeros(scenario.max_tracks))


@SETTINGS
@given(data=st.binary(max_size=64))
def test_any_scenario_file_loads_or_raises_a_config_error(data: bytes, tmp_path_factory: pytest.TempPathFactory) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "scenario.toml"
    path.write_bytes(data)
    try:
        scenarios.load(path)
    except cdrl.ConfigError:
        pass


@SETTINGS
@given(seed=st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=3) | st.none())
def test_any_seed_is_used_or_refused(seed: Any) -> None:
    try:
        env = cdrl.RadarVectorEnv(1, "train", seed=seed)
    except ValueError as e:
        assert "seed" in str(e)
        return
    assert isinstance(seed, int) or seed is None
    env.reset()


_STATE_SOURCE = cdrl.RadarVectorEnv(2, "case1", seed=4, num_threads=1)
for _ in range(60):
    _STATE_SOURCE.step(_STATE_SOURCE.baseline_actions("oa"))
_STATE = _STATE_SOURCE.get_state()


@SETTINGS
@given(
    edits=st.lists(st.tuples(st.integers(0, len(_STATE) - 1), st.integers(0, 255)), min_size=1, max_size=8),
    cut=st.integers(1, len(_STATE)),
)
def test_a_damaged_state_is_refused_or_runs_without_a_panic(edits: list[tuple[int, int]], cut: int) -> None:
    data = bytearray(_STATE)
    for at, byte in edits:
        data[at] = byte
    env = cdrl.RadarVectorEnv(2, "case1", seed=0, num_threads=1)
    env.reset()
    before = env.get_state()
    try:
        env.set_state(bytes(data[:cut]))
    except ValueError:
        assert env.get_state() == before
        return
    # Accepted (an edited number still decodes): the numbers are the user's, but the env must
    # keep running or raise the library's own errors; a Rust panic is a BaseException and fails.
    for _ in range(20):
        try:
            env.step(env.baseline_actions("oa"))
        except ValueError:
            env.step(np.zeros((2, 5)))
