"""gymnasium's three autoreset modes on the native vector env, checked against the default
mode's own trajectory and against gymnasium's ``SyncVectorEnv`` key layout."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import cdrl

SLOTS = 4


def _env(mode: AutoresetMode | str, seed: int = 3) -> cdrl.RadarVectorEnv:
    return cdrl.RadarVectorEnv(2, "case1", seed=seed, autoreset_mode=mode, time={"episode_slots": SLOTS})


def test_the_mode_is_declared() -> None:
    for mode in AutoresetMode:
        env = _env(mode)
        assert env.autoreset_mode == mode and env.metadata["autoreset_mode"] == mode
    assert _env("same_step").autoreset_mode == AutoresetMode.SAME_STEP
    assert cdrl.RadarVectorEnv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    with pytest.raises(ValueError, match="autoreset_mode"):
        _env("sometimes")


def test_same_step_is_next_step_without_the_idle_step() -> None:
    nxt, same = _env(AutoresetMode.NEXT_STEP), _env(AutoresetMode.SAME_STEP)
    nxt.reset()
    same.reset()
    a = np.full((2, 5), 0.6)
    for _episode in range(3):
        for k in range(1, SLOTS + 1):
            on, rn, tn, un, info_n = nxt.step(a)
            os_, rs, ts, us, info = same.step(a)
            np.testing.assert_array_equal(rn, rs)
            assert (un == us).all() and (tn == ts).all()
            if k < SLOTS:
                np.testing.assert_array_equal(on, os_)
                assert "final_obs" not in info
        # The episode ended: SAME_STEP holds the last observation and the reset one at once.
        assert info["_final_obs"].all() and info["_final_info"].all()
        np.testing.assert_array_equal(np.stack(info["final_obs"]), on)
        np.testing.assert_array_equal(info["final_info"]["utility"], info_n["utility"])
        reset_obs, _, _, _, reset_info = nxt.step(a)  # NEXT_STEP's idle step
        assert reset_info["resets"].all()
        np.testing.assert_array_equal(os_, reset_obs)


def test_disabled_needs_a_masked_reset() -> None:
    nxt, off = _env(AutoresetMode.NEXT_STEP), _env(AutoresetMode.DISABLED)
    nxt.reset()
    off.reset()
    a = np.full((2, 5), 0.6)
    for _ in range(SLOTS):
        on, *_ = nxt.step(a)
        of, *_ = off.step(a)
    np.testing.assert_array_equal(on, of)
    with pytest.raises(RuntimeError, match="reset_mask"):
        off.step(a)
    with pytest.raises(ValueError, match="reset_mask"):
        off.reset(options={"reset_mask": np.array([1, 0])})
    first, _ = off.reset(options={"reset_mask": np.array([True, False])})
    with pytest.raises(RuntimeError, match=r"envs \[1\]"):
        off.step(a)
    off.reset(options={"reset_mask": np.array([False, True])})
    reset_obs, *_ = nxt.step(a)
    np.testing.assert_array_equal(first[0], reset_obs[0])
    for _ in range(SLOTS - 1):
        on, *_ = nxt.step(a)
        of, *_ = off.step(a)
        np.testing.assert_array_equal(on, of)


def test_same_step_keys_match_gymnasiums_sync_vector_env() -> None:
    scenario = cdrl.scenarios.load("case1", time={"episode_slots": SLOTS})
    sync = gym.vector.SyncVectorEnv(
        [lambda s=s: cdrl.RadarEnv(scenario, seed=s) for s in range(2)], autoreset_mode=AutoresetMode.SAME_STEP
    )
    ours = cdrl.RadarVectorEnv(2, scenario, seed=0, autoreset_mode=AutoresetMode.SAME_STEP)
    sync.reset(seed=0)
    ours.reset()
    a = np.full((2, 5), 0.6)
    for _ in range(SLOTS):
        *_, sync_info = sync.step(a)
        *_, our_info = ours.step(a)
    for key in ("final_obs", "_final_obs", "final_info", "_final_info"):
        assert key in sync_info and key in our_info, key
    assert our_info["final_obs"].dtype == sync_info["final_obs"].dtype == object
    assert set(sync_info["final_info"]) - {"lagrange_multiplier", "_lagrange_multiplier"} <= set(our_info["final_info"])


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
def test_torchrl_wraps_the_native_vector_env(mode: AutoresetMode) -> None:
    torchrl_envs = pytest.importorskip("torchrl.envs")
    from torchrl.envs.utils import check_env_specs

    env = torchrl_envs.GymWrapper(cdrl.RadarVectorEnv(8, "train", seed=0, autoreset_mode=mode, time={"episode_slots": 30}))
    check_env_specs(env)
    rollout = env.rollout(100, break_when_any_done=False)
    assert rollout.batch_size == (8, 100)
    assert rollout["next", "truncated"].sum() >= 8 * 3  # episodes of 30 slots ended and restarted
    if mode == AutoresetMode.SAME_STEP:  # torchrl reads the infos in this mode
        assert not rollout["next", "n_miss"].dtype.is_floating_point


def test_torchrl_opens_the_registered_env_by_name() -> None:
    # torchrl's GymEnv passes frameskip= and, on the TypeError any Python function would raise
    # for an unknown keyword, retries without it; the scenario's sections stay overrides.
    torchrl_envs = pytest.importorskip("torchrl.envs")
    from torchrl.envs.utils import check_env_specs

    env = torchrl_envs.GymEnv("cdrl/Radar-v0", time={"episode_slots": 20})
    check_env_specs(env)
    rollout = env.rollout(50, break_when_any_done=False)
    assert rollout.batch_size == (50,)
    assert rollout["next", "truncated"].sum() >= 2
