"""The single gymnasium Env: gymnasium's and SB3's checkers, and its step semantics."""

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cdrl


def test_gymnasium_check_env_passes_without_warnings() -> None:
    env = cdrl.RadarEnv("train", seed=0, observation="per_target", time={"episode_slots": 30})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_gymnasium_check_env_on_dwell_seconds_warns_only_about_the_box_range() -> None:
    # The DDPG action is a dwell time in seconds, [0, T0]; gymnasium's checker advises [-1, 1]
    # or [0, 1] boxes, and that advice is its only remark.
    env = cdrl.RadarEnv("train", seed=0, observation="ddpg", time={"episode_slots": 30})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    messages = [str(w.message) for w in caught]
    assert len(messages) == 1 and "symmetric and normalized" in messages[0], messages


def test_stable_baselines3_check_env() -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = cdrl.RadarEnv("train", seed=0, time={"episode_slots": 30})
    # SB3 recommends a [-1, 1] action box; ours is dwell time in seconds, [0, T0].
    with pytest.warns(UserWarning, match="symmetric and normalized"):
        sb3_check_env(env, warn=True)


def test_step_returns_scalars_and_follows_the_vector_env() -> None:
    env = cdrl.RadarEnv("case1", seed=4)
    vec = cdrl.RadarVectorEnv(1, "case1", seed=4, num_threads=1)
    obs, info = env.reset(seed=4)
    vobs, _ = vec.reset(seed=4)
    np.testing.assert_array_equal(obs, vobs[0])
    for _ in range(200):
        a = env.baseline_action("oa")
        obs, reward, terminated, truncated, info = env.step(a)
        vobs, vrew, *_ = vec.step(a[None])
        assert isinstance(reward, float) and isinstance(truncated, bool) and terminated is False
        assert reward == vrew[0]
        np.testing.assert_array_equal(obs, vobs[0])
    assert env.tracks()["active"][0]
    assert set(info) >= {"utility", "tracking_cost", "n_miss", "budget_fraction", "lagrange_multiplier", "cost"}
    with pytest.raises(cdrl.ActionError):
        env.step(np.array([np.nan, 0, 0, 0, 0]))
