"""The native gymnasium VectorEnv: spaces, NEXT_STEP autoreset, seeding, threads, errors."""

import tomllib

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import cdrl


def rollout(env: cdrl.RadarVectorEnv, steps: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, rew, _, _, info = env.step(rng.uniform(0.0, 1.0, size=(env.num_envs, 5)))
        out += [obs, rew, info["utility"], info["n_miss"]]
    return out


def test_spaces_dtypes_and_shapes(short_train: cdrl.Scenario) -> None:
    env = cdrl.RadarVectorEnv(3, short_train, seed=0)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert env.single_observation_space.shape == (11,) and env.observation_space.shape == (3, 11)
    assert env.single_action_space.shape == (5,) and env.action_space.shape == (3, 5)
    assert env.single_action_space.high.max() == 2.5
    obs, info = env.reset(seed=1)
    assert obs.dtype == np.float64 and obs.shape == (3, 11)
    assert obs in env.observation_space
    assert (obs[:, -1] == 5000.0).all()
    obs, rew, term, trunc, info = env.step(env.action_space.sample())
    assert obs in env.observation_space
    assert rew.dtype == np.float64 and rew.shape == (3,)
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    for key in ("utility", "tracking_cost", "n_miss", "budget_fraction", "lagrange_multiplier", "cost"):
        assert info[key].shape == (3,), key
    np.testing.assert_allclose(info["cost"], info["budget_fraction"] - 0.9)
    np.testing.assert_allclose(rew, info["utility"] - info["lagrange_multiplier"] * info["cost"])


def test_per_target_observation_and_levels(short_train: cdrl.Scenario) -> None:
    env = cdrl.RadarVectorEnv(2, short_train, seed=0, observation="per_target")
    assert env.single_observation_space.shape == (5, 12)
    assert isinstance(env.single_action_space, gym.spaces.MultiDiscrete)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
    assert obs.shape == (2, 5, 12) and obs in env.observation_space
    np.testing.assert_array_equal(obs[:, :, 1:], np.repeat(obs[:, :1, 1:], 5, axis=1))
    with pytest.raises(cdrl.ActionError, match="integers"):
        env.step(np.full((2, 5), 0.5))
    with pytest.raises(cdrl.ActionError, match="levels run from 0 to 10"):
        env.step(np.full((2, 5), 11))


def test_next_step_autoreset_step_by_step() -> None:
    env = cdrl.RadarVectorEnv(2, "case1", seed=3, time={"episode_slots": 3})
    first, _ = env.reset(seed=3)
    a = np.full((2, 5), 0.5)
    for k in range(1, 4):
        obs, rew, term, trunc, info = env.step(a)
        assert (trunc == (k == 3)).all() and not term.any() and not info["resets"].any()
    assert (env.slots() == 3).all()
    obs, rew, term, trunc, info = env.step(np.full((2, 5), 100.0))  # ignored
    assert info["resets"].all() and (rew == 0).all() and not trunc.any()
    np.testing.assert_array_equal(obs, first)
    assert (env.slots() == 0).all()
    obs, rew, term, trunc, info = env.step(a)
    assert not info["resets"].any() and (env.slots() == 1).all()


def test_reset_seed_reproducibility_and_threads(short_train: cdrl.Scenario) -> None:
    one = cdrl.RadarVectorEnv(40, short_train, seed=5, num_threads=1)
    two = cdrl.RadarVectorEnv(40, short_train, seed=5, num_threads=2)
    assert two.num_threads == 2
    a = rollout(one, 120, seed=9)
    b = rollout(two, 120, seed=9)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    again = rollout(one, 120, seed=9)
    for x, y in zip(a, again, strict=True):
        np.testing.assert_array_equal(x, y)
    other = rollout(one, 120, seed=10)
    assert not all(np.array_equal(x, y) for x, y in zip(a, other, strict=True))


def test_bad_actions_raise_and_leave_the_env_usable(short_train: cdrl.Scenario) -> None:
    env = cdrl.RadarVectorEnv(3, short_train, seed=0)
    env.reset(seed=0)
    good = np.full((3, 5), 0.3)
    with pytest.raises(cdrl.ActionError, match=r"shape \(3, 5\)"):
        env.step(np.zeros((3, 4)))
    with pytest.raises(cdrl.ActionError, match="numeric"):
        env.step(np.full((3, 5), "a"))
    bad = good.copy()
    bad[1, 2] = np.nan
    with pytest.raises(cdrl.ActionError, match="env 1, track slot 2 is not finite"):
        env.step(bad)
    bad[1, 2] = -0.5
    with pytest.raises(cdrl.ActionError, match="negative"):
        env.step(bad)
    bad[1, 2] = np.inf
    with pytest.raises(ValueError):
        env.step(bad)
    assert (env.slots() == 0).all(), "no env moved"
    env.step(good)
    assert (env.slots() == 1).all()
    env.step(good.astype(np.float32))
    env.close()
    assert env.closed


def test_bad_construction() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        cdrl.RadarVectorEnv(0)
    with pytest.raises(ValueError, match="observation"):
        cdrl.RadarVectorEnv(1, observation="pixels")
    with pytest.raises(cdrl.ConfigError):
        cdrl.RadarVectorEnv(1, "nope")


def test_inspection(short_train: cdrl.Scenario) -> None:
    env = cdrl.RadarVectorEnv(2, "case1", seed=0)
    env.reset(seed=0)
    for _ in range(150):
        env.step(env.baseline_actions("ea"))
    tracks = env.tracks()
    assert tracks["active"].shape == (2, 5) and tracks["state"].shape == (2, 5, 4)
    assert tracks["covariance"].shape == (2, 5, 4, 4)
    # The episode's first target, which carries the paper's number (target 2: alone first).
    listed = tomllib.loads(cdrl.scenarios.path_of("case1").read_text())["targets"]
    lead = min(listed, key=lambda t: t["appear_slot"])
    assert tracks["active"][:, 0].all() and (tracks["target_id"][:, 0] == lead["id"]).all()
    assert (tracks["target_id"][~tracks["active"]] == -1).all()
    cov = tracks["covariance"][0, 0]
    np.testing.assert_array_equal(cov, cov.T)
    assert np.linalg.eigvalsh(cov).min() > 0
    truth = env.targets()[0]
    assert list(truth["id"]) == [lead["id"]] and truth["state"].shape == (1, 4) and truth["age"][0] == 150 - lead["appear_slot"]
    assert np.linalg.norm(truth["state"][0, :2] - tracks["state"][0, 0, :2]) < 200.0


def test_registration_returns_the_native_envs() -> None:
    single = gym.make("cdrl/Radar-v0", scenario="case1")
    assert isinstance(single.unwrapped, cdrl.RadarEnv)
    single.close()
    vec = gym.make_vec("cdrl/Radar-v0", num_envs=8, vectorization_mode="vector_entry_point", scenario="case2")
    assert isinstance(vec, cdrl.RadarVectorEnv) and vec.num_envs == 8
    assert vec.scenario.name == "case2"
    vec.close()


def test_the_stub_types_every_step_output_of_the_core() -> None:
    # stubtest cannot see a TypedDict's keys; the table in radar_core::outputs is the truth.
    import ast
    from pathlib import Path

    from cdrl._core import STEP_OUTPUTS

    stub = ast.parse((Path(cdrl.__file__).parent / "_core.pyi").read_text())
    typed = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "_StepOutputs")
    keys = [s.target.id for s in typed.body if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)]
    assert keys == [name for name, _ in STEP_OUTPUTS]
    out = cdrl.RadarVectorEnv(2, "case1", seed=0)._core.step(np.zeros((2, 5)))
    assert list(out) == keys
    widths = dict(STEP_OUTPUTS)
    for name, value in out.items():
        assert value.shape[:1] == (2,) and (value.ndim == 2) == (widths[name] != "env"), name


def test_observation_bounds_follow_the_layout() -> None:
    # Closed form of the layout: [w c]_n unbounded, [τ]_n in [0, T0], λ unbounded; a per-target
    # row prefixes its own cost. The shape itself comes from the core.
    from cdrl.envs.spaces import UNBOUNDED, observation_space

    for max_tracks in (1, 3, 5):
        s = cdrl.scenarios.load("train", tracker={"max_tracks": max_tracks})
        n, t0 = s.max_tracks, s.revisit_interval_s
        high = np.concatenate([np.full(n, UNBOUNDED), np.full(n, t0), [UNBOUNDED]])
        np.testing.assert_array_equal(observation_space(s, "ddpg").high, high)
        np.testing.assert_array_equal(observation_space(s, "per_target").high, np.tile(np.r_[UNBOUNDED, high], (n, 1)))
        assert cdrl._core.observation_shape(s, "per_target") == [n, 2 * n + 2]


def test_the_earlier_observation_name_is_an_alias() -> None:
    a = cdrl.RadarVectorEnv(2, "case1", seed=4, observation="ddpg")
    b = cdrl.RadarVectorEnv(2, "case1", seed=4, observation="centralized")
    assert a.observation == b.observation == "centralized" and a.observation_space == b.observation_space
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])
    assert cdrl.RadarEnv("case1", observation="ddpg").observation == "centralized"
    with pytest.raises(ValueError, match="centralized"):
        cdrl.RadarVectorEnv(2, "case1", observation="central")


def test_the_observation_layout_is_the_cores_declaration_and_matches_the_rows() -> None:
    # Named segments from the core (cdrl._core.observation_segments) locate every part of a
    # row; checked here against what the env writes: each track slot's w·c and executed dwell,
    # λ_{t+1}, and a per-target row's own cost first.
    from cdrl.envs.spaces import observation_layout

    central, rows = observation_layout("centralized", 5), observation_layout("per_target", 5)
    assert (central.weighted_cost, central.dwell_s, central.multiplier, central.row_len) == (slice(0, 5), slice(5, 10), 10, 11)
    assert (rows.own_weighted_cost, rows.centralized, rows.row_len) == (0, slice(1, 12), 12)
    assert observation_layout("ddpg", 5) is observation_layout("ddpg", 5) and observation_layout("ddpg", 5) == central
    with pytest.raises(KeyError, match="no segment 'own_weighted_cost'"):
        _ = central.own_weighted_cost
    with pytest.raises(ValueError, match="unknown observation"):
        observation_layout("pixels", 5)
    env = cdrl.RadarVectorEnv(2, "case1", seed=0)
    twin = cdrl.RadarVectorEnv(2, "case1", seed=0, observation="per_target", action_space="seconds")
    obs, _ = env.reset(seed=0)
    twin.reset(seed=0)
    for _ in range(120):
        actions = env.baseline_actions("oa", 0.9)
        obs, _, _, _, info = env.step(actions)
        per, _, _, _, _ = twin.step(actions)
    tracks = env.tracks()
    weighted = np.where(tracks["active"], tracks["cost"] * tracks["weight"], 0.0)
    np.testing.assert_array_equal(obs[:, central.weighted_cost], weighted)
    np.testing.assert_array_equal(obs[:, central.dwell_s], info["executed_dwells"])
    assert info["rejected_measurements"].dtype == np.int64 and (info["rejected_measurements"] == 0).all()
    np.testing.assert_array_equal(obs[:, central.multiplier], env.lagrange_multipliers())
    np.testing.assert_array_equal(per[:, :, rows.own_weighted_cost], obs[:, central.weighted_cost])
    np.testing.assert_array_equal(per[:, :, rows.centralized], np.broadcast_to(obs[:, None, :], (2, 5, 11)))


def test_a_selection_of_infos_returns_exactly_those_with_the_same_values(short_train: cdrl.Scenario) -> None:
    import pickle

    full = cdrl.RadarVectorEnv(6, short_train, seed=3)
    lean = cdrl.RadarVectorEnv(6, short_train, seed=3, infos=("n_miss", "cost", "confirmed_target_id"))
    full.reset()
    lean.reset()
    for t in range(130):  # past an autoreset
        a = full.baseline_actions("da", 0.8)
        np.testing.assert_array_equal(lean.baseline_actions("da", 0.8), a)
        obs, r, term, trunc, infos = full.step(a)
        obs2, r2, term2, trunc2, infos2 = lean.step(a)
        for x, y in ((obs, obs2), (r, r2), (term, term2), (trunc, trunc2)):
            np.testing.assert_array_equal(x, y)
        assert sorted(infos2) == ["confirmed_target_id", "cost", "n_miss"], t
        for key, value in infos2.items():
            np.testing.assert_array_equal(value, infos[key], err_msg=key)
        if t == 70:
            again = pickle.loads(pickle.dumps(lean))  # the selection travels with the env
            assert sorted(again.step(a)[4]) == sorted(infos2)
    with pytest.raises(ValueError, match="unknown info key 'utilty'"):
        cdrl.RadarVectorEnv(2, short_train, infos=("utilty",))
    with pytest.raises(ValueError, match="sequence of info keys"):
        cdrl.RadarVectorEnv(2, short_train, infos="utility")
