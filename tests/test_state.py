"""Env state snapshots: ``get_state``/``set_state``, pickle and deepcopy. A restored env must
continue bit-identically to the original, and a state that does not fit must be refused with
the env unchanged."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import cdrl

SHORT = {"time": {"episode_slots": 30}}


def _advance(env: cdrl.RadarVectorEnv, slots: int, rng: np.random.Generator) -> list[tuple[Any, ...]]:
    """Steps ``env`` under OA with random extra dwell; returns every step's outputs."""
    out = []
    for _ in range(slots):
        a = env.baseline_actions("oa") * rng.uniform(0.8, 1.3, size=(env.num_envs, env.scenario.max_tracks))
        obs, rew, term, trunc, info = env.step(a)
        out.append((obs, rew, term, trunc, {k: v for k, v in info.items() if isinstance(v, np.ndarray)}))
    return out


def _assert_same(a: list[tuple[Any, ...]], b: list[tuple[Any, ...]]) -> None:
    assert len(a) == len(b)
    for (oa, ra, ta, ua, ia), (ob, rb, tb, ub, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(ta, tb)
        np.testing.assert_array_equal(ua, ub)
        assert ia.keys() == ib.keys()
        for k in ia:
            np.testing.assert_array_equal(ia[k], ib[k], err_msg=k)


@pytest.mark.parametrize("copier", ["set_state", "pickle", "deepcopy"])
def test_a_restored_vector_env_continues_bit_identically(copier: str) -> None:
    env = cdrl.RadarVectorEnv(6, "train", seed=4, num_threads=2, **SHORT)
    env.reset()
    _advance(env, 47, np.random.default_rng(0))  # past one autoreset, mid-episode
    if copier == "set_state":
        # Another seed and thread count: the state carries the random streams.
        twin = cdrl.RadarVectorEnv(6, "train", seed=999, num_threads=1, **SHORT)
        twin.set_state(env.get_state())
        # An env with another observation kind takes the same state and sees the same tracks.
        per_target = cdrl.RadarVectorEnv(6, "train", seed=7, observation="per_target", **SHORT)
        per_target.set_state(env.get_state())
        for key, value in env.tracks().items():
            np.testing.assert_array_equal(per_target.tracks()[key], value)
    else:
        twin = pickle.loads(pickle.dumps(env)) if copier == "pickle" else copy.deepcopy(env)
        assert twin.num_threads == env.num_threads and twin.autoreset_mode == env.autoreset_mode
    ahead = _advance(env, 40, np.random.default_rng(1))
    _assert_same(_advance(twin, 40, np.random.default_rng(1)), ahead)
    assert any(step[4]["resets"].any() for step in ahead) and any(step[4]["tracks"].any() for step in ahead)


def test_branching_repeats_the_same_future() -> None:
    env = cdrl.RadarVectorEnv(3, "case3_fast", seed=2)
    env.reset()
    _advance(env, 20, np.random.default_rng(5))
    root = env.get_state()
    first = _advance(env, 25, np.random.default_rng(6))
    env.set_state(root)
    _assert_same(_advance(env, 25, np.random.default_rng(6)), first)


def test_a_never_reset_env_copies_as_one() -> None:
    env = cdrl.RadarVectorEnv(2, "case1", seed=8)
    twin = copy.deepcopy(env)
    np.testing.assert_array_equal(twin.reset()[0], env.reset()[0])
    _assert_same(_advance(twin, 10, np.random.default_rng(0)), _advance(env, 10, np.random.default_rng(0)))


def test_pending_resets_travel_with_the_state() -> None:
    env = cdrl.RadarVectorEnv(2, "case1", seed=1, autoreset_mode=AutoresetMode.DISABLED, time={"episode_slots": 3})
    env.reset()
    _advance(env, 3, np.random.default_rng(0))
    twin = pickle.loads(pickle.dumps(env))
    for e in (env, twin):
        with pytest.raises(RuntimeError, match="ended their episodes"):
            e.step(np.zeros((2, 5)))
    mask = np.array([True, True])
    np.testing.assert_array_equal(twin.reset(options={"reset_mask": mask})[0], env.reset(options={"reset_mask": mask})[0])


def test_the_registered_single_env_pickles() -> None:
    env = gym.make("cdrl/Radar-v0", scenario="case2", seed=3)
    env.reset()
    for _ in range(15):
        env.step(env.unwrapped.baseline_action("oa"))
    twin = pickle.loads(pickle.dumps(env))
    for _ in range(30):
        a = env.unwrapped.baseline_action("da")
        np.testing.assert_array_equal(twin.unwrapped.baseline_action("da"), a)
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = twin.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


def test_a_single_env_state_fits_a_one_env_vector_env() -> None:
    single = cdrl.RadarEnv("case1", seed=5)
    single.reset()
    for _ in range(12):
        single.step(single.baseline_action("oa"))
    vec = cdrl.RadarVectorEnv(1, "case1", seed=0, num_threads=1)
    vec.set_state(single.get_state())
    a = single.baseline_action("ea")
    o1, r1, *_ = single.step(a)
    o2, r2, *_ = vec.step(a[None])
    np.testing.assert_array_equal(o2[0], o1)
    assert r2[0] == r1


def test_async_vector_env_takes_a_scenario_object() -> None:
    scenario = cdrl.scenarios.load("case1", time={"episode_slots": 20})
    fns = [lambda s=s: cdrl.RadarEnv(scenario, seed=s) for s in (1, 2)]
    venv = gym.vector.AsyncVectorEnv(fns, context="spawn")
    try:
        obs, _ = venv.reset(seed=[1, 2])
        obs, rew, *_ = venv.step(np.full((2, 5), 0.2))
        assert obs.shape == (2, 11) and np.isfinite(rew).all()
    finally:
        venv.close()


def _refused(env: cdrl.RadarVectorEnv, state: Any, error: type[Exception], match: str) -> None:
    before = env.get_state()
    with pytest.raises(error, match=match):
        env.set_state(state)
    assert env.get_state() == before


def test_states_that_do_not_fit_are_refused_and_change_nothing() -> None:
    env = cdrl.RadarVectorEnv(4, "case1", seed=0)
    env.reset()
    _advance(env, 5, np.random.default_rng(0))
    state = env.get_state()
    target = cdrl.RadarVectorEnv(4, "case2", seed=0)
    target.reset()
    _refused(target, state, ValueError, "another scenario")
    _refused(cdrl.RadarVectorEnv(2, "case1", seed=0), state, ValueError, "holds 4 envs, this batch has 2")
    _refused(cdrl.RadarVectorEnv(4, "case1", seed=0, time={"episode_slots": 99}), state, ValueError, "another scenario")
    for garbage in (b"", b"\x00" * 64, state[: len(state) // 3], pickle.dumps(env)):
        _refused(target, garbage, ValueError, "not a state of this env")
    _refused(target, "a string", TypeError, "bytes")
    _refused(target, None, TypeError, "bytes")


def test_a_replayed_env_says_it_has_no_snapshot() -> None:
    env = cdrl.RadarEnv("case1", noise=(np.full(10_000, 0.5), np.zeros(10_000)))
    with pytest.raises(TypeError, match="noise sequence"):
        env.get_state()
    with pytest.raises(TypeError, match="noise sequence"):
        pickle.dumps(env)


def test_a_closed_env_has_no_state() -> None:
    env = cdrl.RadarVectorEnv(1, "case1", seed=0)
    env.close()
    with pytest.raises(cdrl.envs.guard.ClosedEnvError):
        env.get_state()
