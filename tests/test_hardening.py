"""Inputs a careless or hostile user gives the envs: each one a clear error (naming the
argument or field and what it accepts) or the rule's correct result, never a silent wrong
number, an abort, or a change to the env."""

from __future__ import annotations

import threading
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers.vector import DtypeObservation

import cdrl
from cdrl import scenarios
from cdrl.envs.guard import CONCURRENT_USE, ClosedEnvError
from cdrl.envs.spaces import level_dwell_times


def _with_tracks(scenario: str = "case1", num_envs: int = 2, slots: int = 300) -> cdrl.RadarVectorEnv:
    env = cdrl.RadarVectorEnv(num_envs, scenario, seed=3)
    for _ in range(slots):
        env.step(env.baseline_actions("oa"))
    assert env.tracks()["active"].any(axis=1).all()
    return env


def test_huge_finite_dwells_execute_the_whole_slot() -> None:
    # Their sum overflows; before the fix the scale factor T0 / inf zeroed every dwell.
    env = _with_tracks()
    *_, info = env.step(np.full((2, 5), 1e308))
    np.testing.assert_allclose(info["budget_fraction"], 1.0, rtol=1e-12)


def test_over_budget_scaling_ignores_the_scale_of_the_request() -> None:
    a, b = _with_tracks(), _with_tracks()
    request = np.array([[3.0, 1.0, 2.0, 5.0, 4.0]] * 2)
    oa, *_ = a.step(request)
    ob, *_ = b.step(request * 1e306)
    np.testing.assert_allclose(oa, ob, rtol=1e-12)


@pytest.mark.parametrize("observation", ["ddpg", "per_target"])
def test_a_rejected_first_step_changes_nothing(observation: str) -> None:
    a = cdrl.RadarVectorEnv(2, "train", seed=5, observation=observation)
    b = cdrl.RadarVectorEnv(2, "train", seed=5, observation=observation)
    bad: np.ndarray = np.zeros((2, 5), dtype=np.int64 if observation == "per_target" else np.float64)
    bad[1, 2] = 99 if observation == "per_target" else np.nan
    with pytest.raises(cdrl.ActionError):
        a.step(bad)
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])


def test_fortran_ordered_actions_mean_what_they_say() -> None:
    c, f = cdrl.RadarVectorEnv(3, "case1", seed=1), cdrl.RadarVectorEnv(3, "case1", seed=1)
    for t in range(200):
        x = c.baseline_actions("oa") * np.array([[0.3], [1.0], [0.7]])
        oc = c._core.step(np.ascontiguousarray(x))
        of = f._core.step(np.asfortranarray(x))
        np.testing.assert_array_equal(oc["observations"], of["observations"], err_msg=f"slot {t}")


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ({"action": {"dwell_levels": 2**32 - 1}}, "action.dwell_levels"),
        ({"initiation": {"max_buffers": 2**32 - 1}}, "initiation.max_buffers"),
        ({"scan": {"n_pulses": 10**6}}, "scan.n_pulses"),
        ({"time": {"revisit_interval_s": 1e308}}, "time.revisit_interval_s"),
        ({"time": [1, 2]}, "`time`"),
        ({"spawn": 3}, "`spawn`"),
    ],
)
def test_bad_config_values_name_the_field(override: dict, field: str) -> None:
    with pytest.raises(cdrl.ConfigError, match=field.replace(".", r"\.")):
        scenarios.load("train", **override)


def test_non_utf8_scenario_files(tmp_path: Path) -> None:
    for name, data in [("binary.toml", b"\xff\xfe\x00\x01"), ("latin1.toml", 'name = "Radar é"'.encode("latin-1"))]:
        path = tmp_path / name
        path.write_bytes(data)
        with pytest.raises(cdrl.ConfigError, match="not UTF-8"):
            scenarios.load(path)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"num_envs": 2**64}, "num_envs"),
        ({"num_envs": 2, "num_threads": 1000}, "num_threads"),
        ({"num_envs": 2, "num_threads": -1}, "num_threads"),
        ({"num_envs": 2, "seed": -1}, "seed"),
        ({"num_envs": 2, "seed": 2**64}, "seed"),
        ({"num_envs": 2, "seed": 1.5}, "seed"),
    ],
)
def test_bad_construction_arguments_are_value_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        cdrl.RadarVectorEnv(**kwargs)


def test_bad_seeds_for_the_single_env() -> None:
    for seed in (-1, 2**64, 1.5):
        with pytest.raises(ValueError, match="seed"):
            cdrl.RadarEnv(seed=seed)  # type: ignore[arg-type]
        with pytest.raises(ValueError, match="seed"):
            cdrl.RadarEnv(seed=0).reset(seed=seed)  # type: ignore[arg-type]


def test_unclear_actions_become_action_errors() -> None:
    env = cdrl.RadarVectorEnv(2, "train", seed=0)
    with pytest.raises(cdrl.ActionError, match=r"shape \(2, 5\)"):
        env.step([[1.0, 2.0], [3.0]])
    levels = cdrl.RadarVectorEnv(2, "train", seed=0, observation="per_target")
    with pytest.raises(cdrl.ActionError, match="18446744073709551615"):
        levels.step(np.full((2, 5), 2**64 - 1, dtype=np.uint64))
    single = cdrl.RadarEnv(seed=0)
    single.reset(seed=0)
    with pytest.raises(cdrl.ActionError, match=r"shape \(1, 5\)"):
        single.step([[1, 2], 3, 0, 0, 0])  # ragged: numpy's own error would be a ValueError
    single.step(np.zeros(5))  # and nothing was lost


@pytest.mark.parametrize("make", [cdrl.RadarEnv, lambda **kw: cdrl.RadarVectorEnv(2, **kw)])
def test_keywords_that_name_no_scenario_section_are_type_errors(make) -> None:  # type: ignore[no-untyped-def]
    # As for any Python function; torchrl's GymEnv passes frameskip and retries without it on
    # exactly this message. Sections (and dotted section.field keys) stay overrides.
    with pytest.raises(TypeError, match="unexpected keyword argument 'frameskip'"):
        make(frameskip=1)
    with pytest.raises(TypeError, match="unexpected keyword argument 'episode_slots'"):
        make(episode_slots=30)
    assert make(time={"episode_slots": 30}).scenario.episode_slots == 30
    assert make(**{"time.episode_slots": 31}).scenario.episode_slots == 31
    with pytest.raises(cdrl.ConfigError, match="episode_slotz"):
        make(time={"episode_slotz": 30})
    with pytest.raises(TypeError, match="frameskip"):
        gym.make("cdrl/Radar-v0", frameskip=1)


@pytest.mark.parametrize("make", [lambda: cdrl.RadarVectorEnv(2, "train", seed=0), lambda: cdrl.RadarEnv(seed=0)])
def test_closed_envs_refuse_to_step(make) -> None:  # type: ignore[no-untyped-def]
    env = make()
    env.reset()
    env.close()
    with pytest.raises(ClosedEnvError, match="after close"):
        env.step(env.action_space.sample() * 0)
    with pytest.raises(ClosedEnvError):
        env.reset()


def test_one_env_from_several_threads_says_what_happened() -> None:
    env = cdrl.RadarVectorEnv(4096, "train", seed=0)
    errors: list[BaseException] = []

    def run() -> None:
        try:
            for _ in range(40):
                env.step(np.zeros((4096, 5)))
        except RuntimeError as e:
            errors.append(e)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    # Contention is likely, not certain; every error that occurs must be the clear one, and
    # the env must still work.
    assert {str(e) for e in errors} <= {CONCURRENT_USE}
    env.step(np.zeros((4096, 5)))


@pytest.mark.filterwarnings("ignore:.*precision lowered by casting")
def test_observation_bounds_convert_to_float32() -> None:
    for observation in ("ddpg", "per_target"):
        env = cdrl.RadarVectorEnv(2, "train", seed=0, observation=observation)
        assert env.single_observation_space.high.max() == np.finfo(np.float32).max
        wrapped = DtypeObservation(env, np.float32)
        obs, _ = wrapped.reset()
        assert obs.dtype == np.float32
        assert wrapped.observation_space.contains(obs)


def test_per_env_track_fractions_equal_one_fraction_per_call() -> None:
    env = _with_tracks(num_envs=4)
    fractions = np.array([0.2, 0.5, 0.9, 1.0])
    batched = env.baseline_actions("oa", fractions)
    for m, f in enumerate(fractions):
        np.testing.assert_array_equal(batched[m], env.baseline_actions("oa", f)[m])
    with pytest.raises(ValueError, match="one value per env"):
        env.baseline_actions("oa", [0.5, 0.5])
    with pytest.raises(ValueError, match="track_fraction"):
        env.baseline_actions("oa", [0.5, 0.5, 1.5, 0.5])


def test_count_infos_are_int64() -> None:
    env = cdrl.RadarVectorEnv(2, "train", seed=0)
    *_, info = env.step(np.zeros((2, 5)))
    for key in ("n_miss", "targets_present", "tracks", "confirmations"):
        assert info[key].dtype == np.int64, key
    single = cdrl.RadarEnv(seed=0)
    single.reset()
    *_, one = single.step(np.zeros(5))
    assert isinstance(one["n_miss"], np.int64)


def test_scenarios_pickle_and_deepcopy() -> None:
    import copy
    import pickle

    scenario = scenarios.load("case4", time={"episode_slots": 77})
    for clone in (pickle.loads(pickle.dumps(scenario)), copy.deepcopy(scenario)):
        assert clone.to_toml() == scenario.to_toml()
        assert clone.episode_slots == 77


def test_symmetric_action_space_maps_onto_seconds() -> None:
    sym = cdrl.RadarVectorEnv(3, "case1", seed=2, action_space="symmetric")
    sec = cdrl.RadarVectorEnv(3, "case1", seed=2)
    assert sym.single_action_space.low.min() == -1.0 and sym.single_action_space.high.max() == 1.0
    rng = np.random.default_rng(0)
    for _ in range(100):
        a = rng.uniform(-1, 1, (3, 5))
        o1, *_ = sym.step(a)
        o2, *_ = sec.step((a + 1) * 1.25)
        np.testing.assert_array_equal(o1, o2)
    with pytest.raises(cdrl.ActionError):
        sym.step(np.full((3, 5), -1.5))  # below −1 is a negative dwell
    single = cdrl.RadarEnv("case1", seed=2, action_space="symmetric")
    single.reset()
    single.step(np.zeros(5))
    with pytest.raises(ValueError, match="action_space"):
        cdrl.RadarVectorEnv(2, action_space="unit")


def test_any_observation_takes_any_action_space() -> None:
    """Dwell levels and the dwell times they name step a radar identically, whichever
    observation it reports; each observation defaults to its agents' action space."""
    assert cdrl.RadarVectorEnv(2, observation="per_target").action_kind == "levels"
    assert cdrl.RadarVectorEnv(2).action_kind == "seconds"
    levels = np.random.default_rng(0).integers(0, 11, size=(30, 3, 5))
    for observation in ("centralized", "per_target"):
        by_level = cdrl.RadarVectorEnv(3, "case1", seed=4, observation=observation, action_space="levels")
        by_time = cdrl.RadarVectorEnv(3, "case1", seed=4, observation=observation, action_space="seconds")
        assert isinstance(by_level.single_action_space, gym.spaces.MultiDiscrete)
        times = level_dwell_times(by_level.scenario.revisit_interval_s, by_level.scenario.dwell_levels)
        np.testing.assert_array_equal(times, by_level._core.dwell_levels)  # the core's formula
        by_level.reset(seed=4)
        by_time.reset(seed=4)
        for lv in levels:
            o1, r1, *_ = by_level.step(lv)
            o2, r2, *_ = by_time.step(times[lv])
            np.testing.assert_array_equal(o1, o2)
            np.testing.assert_array_equal(r1, r2)
