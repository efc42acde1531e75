"""The n-step window against a per-env reference written from its definition, and CDRL-DDPG with
n-step targets end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from cdrl.agents.nstep import NStepWindow
from cdrl.agents.training import VectorStep


def reference(keep: np.ndarray, reward: np.ndarray, obs: np.ndarray, n: int, gamma: float, j: int):
    """What step j completes, env by env: a transition from step j − n + 1 when steps
    j − n + 1 … j are all kept (one episode), with Σ γ^i r over them."""
    k, e = keep.shape[1:]
    complete = np.zeros((k, e), bool)
    returns = np.zeros((k, e))
    oldest = np.zeros(obs.shape[1:])
    if j >= n - 1:
        span = slice(j - n + 1, j + 1)
        complete = keep[span].all(axis=0)
        returns = sum(gamma**i * reward[j - n + 1 + i].astype(np.float64) for i in range(n))
        oldest = obs[j - n + 1]
    return complete, returns, oldest


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_the_window_is_the_definition(n: int) -> None:
    rng = np.random.default_rng(n)
    steps, k, e, gamma = 40, 2, 3, 0.9
    keep = rng.random((steps, k, e)) > 0.15  # reset steps at random, independently per env
    reward = rng.normal(size=(steps, k, e)).astype(np.float32) * 1e3
    obs = rng.normal(size=(steps, k, e, 4)).astype(np.float32)
    window = NStepWindow(n, gamma)
    emitted = 0
    for j in range(steps):
        complete, returns, oldest = window.push(
            torch.from_numpy(keep[j]), torch.from_numpy(reward[j]), obs=torch.from_numpy(obs[j])
        )
        want_complete, want_returns, want_oldest = reference(keep, reward, obs, n, gamma, j)
        np.testing.assert_array_equal(complete.numpy(), want_complete)
        c = want_complete
        emitted += int(c.sum())
        assert returns.dtype == torch.float32
        np.testing.assert_allclose(returns.numpy()[c], want_returns[c], rtol=1e-6)
        np.testing.assert_array_equal(oldest["obs"].numpy()[c], want_oldest[c])
    assert emitted > steps  # the check compared real transitions
    if n == 1:  # one step: the step itself, bit for bit
        window = NStepWindow(1, gamma)
        _, returns, oldest = window.push(torch.from_numpy(keep[0]), torch.from_numpy(reward[0]), obs=torch.from_numpy(obs[0]))
        np.testing.assert_array_equal(returns.numpy(), reward[0])


def test_a_window_never_spans_a_reset() -> None:
    window = NStepWindow(3, 0.5)
    ones = torch.ones(1, 1)
    got = []
    for keep in (True, True, False, True, True, True):
        complete, returns, _ = window.push(torch.tensor([[keep]]), ones, obs=ones)
        got.append((bool(complete), float(returns) if bool(complete) else None))
    assert got == [(False, None)] * 5 + [(True, 1 + 0.5 + 0.25)]


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_bad_horizons_are_refused(bad) -> None:
    with pytest.raises(ValueError, match="n_step"):
        NStepWindow(bad, 0.9)
    from cdrl.agents.ddpg import DDPGConfig

    with pytest.raises(ValueError, match="n_step"):
        DDPGConfig(n_step=bad).validate()


def assert_replay_holds_the_windows(replay, steps: list[dict], n: int, gamma: float, agents: int) -> None:
    """``replay`` (member 0) holds, in order, one row per step j and agent a whose steps
    j − n + 1 … j were all kept: that window's oldest ``obs`` and ``action``, its discounted
    ``reward`` and step j's ``next_obs`` (``steps``: the per-step records of a test)."""
    want: dict[str, list] = {name: [] for name in ("obs", "action", "reward", "next_obs")}
    for j in range(n - 1, len(steps)):
        first = steps[j - n + 1]
        for a in range(agents):
            if all(steps[i]["keep"][a] for i in range(j - n + 1, j + 1)):
                want["obs"].append(first["obs"][a])
                want["action"].append(first["action"][a])
                want["reward"].append(sum(gamma**i * float(steps[j - n + 1 + i]["reward"][a]) for i in range(n)))
                want["next_obs"].append(steps[j]["next_obs"][a])
    stored = int(replay.size[0])
    assert stored == len(want["obs"]) > 60
    for name, rows in want.items():
        got = replay.data[name][0, :stored].numpy()
        np.testing.assert_allclose(got, np.array(rows, dtype=np.float64), rtol=1e-6, atol=1e-6, err_msg=name)


def test_ddpg_stores_n_step_transitions_of_its_own_steps() -> None:
    """The replay of a CDRL-DDPG with n = 3 holds, in order, each kept window's oldest scaled
    observation and executed fractions, its discounted scaled rewards and the observation n
    steps on — across the NEXT_STEP resets of 12-slot episodes."""
    from cdrl import scenarios
    from cdrl.agents.ddpg import DDPG, DDPGConfig
    from cdrl.agents.occupancy import executed_fractions_t
    from cdrl.agents.population import member_seeds
    from cdrl.envs import RadarVectorEnv

    n, gamma, e = 3, 0.9, 4
    cfg = DDPGConfig(num_envs=e, total_steps=10_000, n_step=n, gamma=gamma)
    algo = DDPG(cfg, [member_seeds(0)])
    env = RadarVectorEnv(e, scenarios.load("train", time={"episode_slots": 12}), observation=algo.observation)
    obs, _ = env.reset(seed=[7])
    steps = []
    for t in range(40):
        actions = algo.act(obs, t * e, env)
        s, occupied, fraction = algo._acted
        next_obs, rewards, _, _, infos = env.step(actions)
        algo.store(VectorStep(obs, actions, rewards, next_obs, infos, env))
        steps.append(
            dict(
                keep=~infos["resets"],
                obs=s[0].numpy().copy(),
                action=executed_fractions_t(fraction, occupied, cfg.max_track_fraction).float()[0].numpy(),
                reward=algo.scaling.reward(rewards).astype(np.float32),
                next_obs=algo._scaled(next_obs, env)[0].numpy().copy(),
            )
        )
        obs = next_obs
    assert sum((~st["keep"]).sum() for st in steps) >= 8  # resets happened
    assert_replay_holds_the_windows(algo.replay, steps, n, gamma, agents=e)


def test_ddpg_trains_with_n_step_targets(tmp_path: Path) -> None:
    from cdrl.agents import checkpoint, ddpg

    cfg = ddpg.DDPGConfig(
        total_steps=640, num_envs=4, learning_starts=160, batch_size=16, eval_every=640, eval_episodes=1, eval_slots=20, n_step=3
    )
    (path,) = ddpg.train(cfg, tmp_path / "run", progress=False)
    saved = checkpoint.load(path)
    assert saved["config"]["n_step"] == 3 and saved["updates"] > 0
    # Resumed, the replay (not checkpointed) starts empty and the window stores its first row
    # two steps later: the first updates wait for it instead of sampling nothing.
    cfg.total_steps = 960
    ddpg.train(cfg, tmp_path / "run", resume=True, progress=False)
    resumed = checkpoint.load(path)
    assert resumed["env_steps"] == 960 and saved["updates"] < resumed["updates"] <= saved["updates"] + 80 - 2


@pytest.mark.parametrize("algo_name", ["ddpg", "dqn"])
def test_the_n_step_target_discounts_its_bootstrap_by_gamma_to_the_n(algo_name: str) -> None:
    from cdrl.agents.ddpg import DDPG, DDPGConfig
    from cdrl.agents.dqn import DQN, DQNConfig
    from cdrl.agents.population import member_seeds

    algo: DDPG | DQN
    if algo_name == "ddpg":
        algo = DDPG(DDPGConfig(n_step=3, gamma=0.9), [member_seeds(0)])
        width = algo.d
    else:
        algo = DQN(DQNConfig(n_step=3, gamma=0.9), [member_seeds(0)])
        width = algo.row
    gen = torch.Generator().manual_seed(0)
    next_obs = torch.rand((1, 8, width), generator=gen)
    reward = torch.rand((1, 8), generator=gen)
    three = algo.td_target(reward, next_obs) - reward
    algo.config.n_step = 1
    one = algo.td_target(reward, next_obs) - reward
    assert float(one.abs().min()) > 0
    torch.testing.assert_close(three, 0.9**2 * one)


def test_dqn_stores_each_track_slots_n_step_transitions() -> None:
    """The per-target agents' windows: a slot's window runs while the slot holds a track and
    the episode goes on; its transitions carry the shared reward's discounted sum."""
    from cdrl import scenarios
    from cdrl.agents.dqn import DQN, DQNConfig
    from cdrl.agents.population import member_seeds
    from cdrl.envs import RadarVectorEnv

    n, gamma, e = 3, 0.9, 4
    cfg = DQNConfig(num_envs=e, total_steps=10_000, n_step=n, gamma=gamma)
    algo = DQN(cfg, [member_seeds(0)])
    scen = scenarios.load("train", time={"episode_slots": 15})
    env = RadarVectorEnv(e, scen, observation=algo.observation, action_space=algo.action_space)
    obs, _ = env.reset(seed=[3])
    steps = []
    for t in range(60):
        actions = algo.act(obs, t * e, env)
        s, active, level = algo._acted
        next_obs, rewards, _, _, infos = env.step(actions)
        algo.store(VectorStep(obs, actions, rewards, next_obs, infos, env))
        keep = active[0].numpy() & np.repeat(~infos["resets"], algo.n)
        steps.append(
            dict(
                keep=keep,
                obs=s[0].numpy().copy(),
                action=level[0].numpy().copy(),
                reward=np.repeat(algo.scaling.reward(rewards).astype(np.float32), algo.n),
                next_obs=algo._scaled(next_obs, env)[0].numpy().copy(),
            )
        )
        obs = next_obs
    assert_replay_holds_the_windows(algo.replay, steps, n, gamma, agents=e * algo.n)
