"""Training on a mixture of scenarios (``cdrl.envs.mixture``): each part's rows are exactly what
a plain env of that scenario gives on the same streams, padded with empty track slots where
the part has fewer; the padded columns of an action never reach the radar; λ, seeds and errors
behave as a plain env's; a trainer runs on a mixture end to end."""

from pathlib import Path

import numpy as np
import pytest

from cdrl import ConfigError, agents, names, scenarios
from cdrl.agents import set_ddpg
from cdrl.agents.recipes import trains_dense
from cdrl.envs import mixture
from cdrl.envs.spaces import observation_layout
from cdrl.envs.vector import RadarVectorEnv
from cdrl.pretrained import Recipe

SHORT = {"time": {"episode_slots": 60}}


def parts() -> list:
    return [scenarios.load("train", **SHORT), scenarios.load("train_mixed", **SHORT)]


def padded(obs: np.ndarray, n: int) -> np.ndarray:
    """A centralized observation of ``obs``'s slots written at ``n`` slots, the rest empty:
    built from the layouts by name, independently of the module's own padding."""
    small, wide = observation_layout("centralized", (obs.shape[1] - 1) // 2), observation_layout("centralized", n)
    out = np.zeros((obs.shape[0], wide.row_len))
    k = small.max_tracks
    out[:, wide.weighted_cost.start : wide.weighted_cost.start + k] = obs[:, small.weighted_cost]
    out[:, wide.dwell_s.start : wide.dwell_s.start + k] = obs[:, small.dwell_s]
    out[:, wide.multiplier] = obs[:, small.multiplier]
    return out


def test_each_part_steps_as_a_plain_env_of_its_scenario_on_its_streams() -> None:
    groups, per_member = 3, 4
    env = mixture.MixtureVectorEnv(groups * per_member, parts(), groups=groups)
    seeds = [11, 12, 13]
    obs, _ = env.reset(seed=seeds)
    # Member g's envs: the first half on `train` (part 0), the second on `train_mixed` (part 1).
    assert env.rows[0].tolist() == [0, 1, 4, 5, 8, 9] and env.rows[1].tolist() == [2, 3, 6, 7, 10, 11]
    plain = [RadarVectorEnv(groups * 2, p) for p in parts()]
    plain_obs = [plain[0].reset(seed=seeds)[0], plain[1].reset(seed=[mixture.part_seed(s, 1) for s in seeds])[0]]
    rng = np.random.default_rng(5)
    for t in range(150):  # past two episode ends: the resets continue each part's streams
        np.testing.assert_array_equal(obs[env.rows[0]], padded(plain_obs[0], 10))
        np.testing.assert_array_equal(obs[env.rows[1]], plain_obs[1])
        actions = rng.uniform(0.0, 0.25, (groups * per_member, 10))
        obs, rewards, _, truncs, infos = env.step(actions)
        outs = [plain[0].step(actions[env.rows[0], :5]), plain[1].step(actions[env.rows[1]])]
        plain_obs = [outs[0][0], outs[1][0]]
        for p, out in enumerate(outs):
            np.testing.assert_array_equal(rewards[env.rows[p]], out[1])
            np.testing.assert_array_equal(truncs[env.rows[p]], out[3])
            for key, value in out[4].items():
                mine = infos[key][env.rows[p]]
                np.testing.assert_array_equal(mine[:, : value.shape[1]] if value.ndim > 1 else mine, value)
        # The padded slots: nothing executed, no track, no confirmation.
        assert (infos["executed_dwells"][env.rows[0], 5:] == 0).all() and not infos["active"][env.rows[0], 5:].any()
        assert (infos["confirmed_target_id"][env.rows[0], 5:] == -1).all()
        assert truncs.all() == (t in (59, 120))  # 60-slot episodes, a reset step between


def test_a_mixture_of_one_scenario_is_the_plain_env() -> None:
    env = mixture.MixtureVectorEnv(8, [scenarios.load("train", **SHORT)], groups=2)
    plain = RadarVectorEnv(8, scenarios.load("train", **SHORT))
    np.testing.assert_array_equal(env.reset(seed=[3, 4])[0], plain.reset(seed=[3, 4])[0])
    actions = np.full((8, 5), 0.3)
    for _ in range(20):
        a, b = env.step(actions), plain.step(actions)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])


def test_multipliers_round_trip_in_member_order() -> None:
    env = mixture.MixtureVectorEnv(8, parts(), groups=2)
    env.reset(seed=[1, 2])
    lam = np.arange(8.0) * 10.0
    env.set_lagrange_multipliers(lam)
    np.testing.assert_array_equal(env.lagrange_multipliers(), lam)
    np.testing.assert_array_equal(env.envs[1].lagrange_multipliers(), lam[[2, 3, 6, 7]])


def test_no_two_parts_share_a_stream() -> None:
    seeds = {mixture.part_seed(s, p) for s in range(50) for p in range(3)}
    assert len(seeds) == 150 and mixture.part_seed(7, 0) == 7


def test_what_a_mixture_refuses(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="centralized observation only"):
        mixture.MixtureVectorEnv(8, parts(), groups=2, observation="per_target")
    with pytest.raises(ValueError, match="divisible by 2"):
        mixture.MixtureVectorEnv(6, parts(), groups=2)
    slow = tmp_path / "slow.toml"
    slow.write_text(scenarios.load("train").to_toml().replace("revisit_interval_s = 2.5", "revisit_interval_s = 3.0"))
    with pytest.raises(ValueError, match="differ in revisit_interval_s"):
        mixture.load_parts(f"train+{slow}")
    for bad in ("train+", "train+train"):
        with pytest.raises(ValueError, match=r"empty part|twice"):
            mixture.parts_of(bad)
    env = mixture.MixtureVectorEnv(8, parts(), groups=2)
    env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros((8, 5)))
    with pytest.raises(ValueError, match="needs 2 seeds"):
        env.reset(seed=[1, 2, 3])
    # One seed, a Python or a NumPy integer, seeds every group alike.
    np.testing.assert_array_equal(env.reset(seed=np.int64(7))[0], env.reset(seed=[7, 7])[0])
    # Everything but training names one scenario, and says why a mixture is refused there.
    with pytest.raises(ConfigError, match="mixture of scenarios"):
        scenarios.load("train+train_mixed")


def test_names_read_a_mixture_part_by_part() -> None:
    assert names.scenario_name("Train+TRAIN_mixed") == "train+train_mixed"
    assert names.is_test_scenario("train+case1") and not names.is_test_scenario("train+train_mixed")
    with pytest.raises(ValueError, match="did you mean 'train_mixed'"):
        names.scenario_name("train+train_mixd")
    assert trains_dense(Recipe("CDRL-SET", "set-ddpg", {"scenario": "train+train_mixed"}))
    assert not trains_dense(Recipe("CDRL-DDPG", "ddpg", {"scenario": "train+train_long"}))


def test_cdrl_set_trains_on_a_mixture_and_acts_on_each_part(tmp_path: Path) -> None:
    config = set_ddpg.SetDDPGConfig(
        scenario="train+train_mixed",
        total_steps=960,
        num_envs=8,
        learning_starts=320,
        eval_every=480,
        eval_episodes=2,
        eval_slots=40,
    )
    (path,) = set_ddpg.train(config, tmp_path)
    rows = (tmp_path / "log.csv").read_text().splitlines()
    assert len(rows) == 3  # the header and two rows, held out on train_mixed (the widest part)
    policy = agents.load(path)
    for name in ("train", "train_mixed"):
        env = RadarVectorEnv(4, name)
        obs, _ = env.reset(seed=0)
        dwell = policy.act(obs)
        assert dwell.shape == (4, env.scenario.max_tracks) and np.isfinite(dwell).all()


def test_the_cli_refuses_a_mixture_where_it_cannot_run_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cdrl.cli import main

    refusals = {
        ("train", "--algo", "set-ddpg", "--scenario", "train+case1"): "is a test case",
        ("train", "--algo", "dqn", "--scenario", "train+train_mixed"): "mixture of scenarios",
        ("evaluate", "--policy", "ea", "--scenario", "train+train_mixed", "--episodes", "1"): "mixture of scenarios",
        ("train", "--algo", "set-ddpg", "--scenario", "train+train_mixd"): "did you mean 'train_mixed'",
    }
    for argv, message in refusals.items():
        capsys.readouterr()
        with pytest.raises(SystemExit) as exit_info:
            main([*argv, "--out", str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and "Traceback" not in err and err.count("\n") == 1, err
        assert message in err, err
