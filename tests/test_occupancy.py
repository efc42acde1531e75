"""The agents' cap on a slot's tracking share and the warm-up's random splits (``agents.occupancy``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import ddpg, dqn, occupancy
from cdrl.agents.occupancy import LevelActions, cap_track_time, fill_track_time
from cdrl.agents.population import member_seeds
from cdrl.agents.training import VectorStep
from cdrl.policies import action_space_of

TINY = {"total_steps": 1280, "num_envs": 8, "learning_starts": 320, "eval_every": 640, "eval_episodes": 1, "eval_slots": 30}


def test_cap_scales_only_rows_above_it_and_keeps_their_proportions() -> None:
    rng = np.random.default_rng(0)
    d = rng.uniform(0.0, 1.2, size=(1000, 5))
    capped = cap_track_time(d, 2.375)
    total = d.sum(1)
    over = total > 2.375
    np.testing.assert_array_equal(capped[~over], d[~over])
    np.testing.assert_allclose(capped[over].sum(1), 2.375, rtol=1e-12)
    np.testing.assert_allclose(capped[over] / capped[over].sum(1, keepdims=True), d[over] / total[over, None], rtol=1e-12)
    assert over.any() and (~over).any()


def test_level_actions_are_levels_without_a_cap_and_capped_seconds_with_one() -> None:
    plain = LevelActions(2.5, 11, None)
    levels = np.array([[10, 10, 0, 3, 0], [1, 2, 0, 0, 0]])
    assert plain.action_space == "levels" and plain(levels) is levels
    capped = LevelActions(2.5, 11, 0.95)
    assert capped.action_space == "seconds"
    np.testing.assert_allclose(capped(levels)[1], [0.25, 0.5, 0, 0, 0])  # within the cap: the levels' times
    np.testing.assert_allclose(capped(levels)[0].sum(), 0.95 * 2.5)  # 23 levels' worth, scaled to the cap
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="max_track_fraction"):
            LevelActions(2.5, 11, bad)


def test_capped_dqn_trains_and_acts_within_the_cap(tmp_path) -> None:
    config = dqn.DQNConfig(**TINY, max_track_fraction=0.8)
    path = dqn.train(config, tmp_path / "dqn", progress=False)[0]
    policy = agents.load(path)
    assert action_space_of(policy) == "seconds"
    env = cdrl.RadarVectorEnv(4, "case1", seed=1, observation=policy.observation, action_space=action_space_of(policy))
    obs, _ = env.reset(seed=1)
    for _ in range(200):
        dwells = policy.act(obs, env)
        assert (dwells.sum(1) <= 0.8 * env.scenario.revisit_interval_s + 1e-9).all()
        obs, _, _, _, info = env.step(dwells)
        assert (info["scan_time_s"] >= 0.2 * env.scenario.revisit_interval_s - 1e-9).all()
    with pytest.raises(ValueError, match="max_track_fraction"):
        dqn.train(dqn.DQNConfig(**TINY, max_track_fraction=2.0), tmp_path / "bad", progress=False)


def test_filling_scales_every_row_with_a_dwell_to_the_cap_and_keeps_its_proportions() -> None:
    rng = np.random.default_rng(1)
    d = rng.uniform(0.0, 1.2, size=(1000, 5)) * (rng.uniform(size=(1000, 1)) > 0.1)
    filled = fill_track_time(d, 2.25)
    some = d.sum(1) > 0
    np.testing.assert_allclose(filled[some].sum(1), 2.25, rtol=1e-12)  # up and down alike
    np.testing.assert_allclose(filled[some] / 2.25, d[some] / d[some].sum(1, keepdims=True), rtol=1e-12)
    np.testing.assert_array_equal(filled[~some], 0.0)
    assert (~some).any() and (d[some].sum(1) < 2.25).any() and (d[some].sum(1) > 2.25).any()
    fill = LevelActions(2.5, 11, 0.9, fill=True)
    np.testing.assert_allclose(fill(np.array([[1, 2, 0, 0, 0], [0, 0, 0, 0, 0]])), [[0.75, 1.5, 0, 0, 0], [0, 0, 0, 0, 0]])
    with pytest.raises(ValueError, match="needs a cap"):
        LevelActions(2.5, 11, None, fill=True)


def test_a_filling_dqn_spends_exactly_the_cap_whenever_it_tracks(tmp_path) -> None:
    config = dqn.DQNConfig(**TINY, max_track_fraction=0.9, fill_track_fraction=True)
    policy = agents.load(dqn.train(config, tmp_path / "dqn", progress=False)[0])
    env = cdrl.RadarVectorEnv(4, "case1", seed=1, observation=policy.observation, action_space=action_space_of(policy))
    obs, _ = env.reset(seed=1)
    t0, tracked = env.scenario.revisit_interval_s, 0
    for _ in range(200):
        dwells = policy.act(obs, env)
        some = dwells.sum(1) > 0
        np.testing.assert_allclose(dwells[some].sum(1), 0.9 * t0, rtol=1e-12)
        tracked += int(some.sum())
        obs, _, _, _, _ = env.step(dwells)
    assert tracked > 0
    with pytest.raises(ValueError, match="needs a cap"):
        dqn.train(dqn.DQNConfig(**TINY, max_track_fraction=None, fill_track_fraction=True), tmp_path / "bad", progress=False)


def test_capped_ddpg_trains_stores_and_acts_within_the_cap(tmp_path) -> None:
    """CDRL-DDPG with the scan floor: the executed fractions of the replay, the TD target's and
    the policies' (single and stacked) never sum above the cap, and keep their proportions."""
    f = torch.tensor([[0.6, 0.5, 0.3], [0.2, 0.1, 0.1]])
    occupied = torch.tensor([[True, True, False], [True, True, True]])
    executed = occupancy.executed_fractions_t(f, occupied, 0.9)
    torch.testing.assert_close(executed[0], torch.tensor([0.6, 0.5, 0.0]) * (0.9 / 1.1))
    assert torch.equal(executed[1], f[1])  # within the cap: as proposed
    assert torch.equal(occupancy.executed_fractions_t(f, occupied), occupancy.executed_fractions_t(f, occupied, 1.0))
    config = ddpg.DDPGConfig(**TINY, max_track_fraction=0.8)
    [path] = ddpg.train(config, tmp_path / "ddpg", progress=False)
    state = agents.checkpoint.load(path)
    assert state["config"]["max_track_fraction"] == 0.8
    policy = agents.load(path)
    stacked = type(policy).stacked([policy, agents.load(path)], 2)
    env = cdrl.RadarVectorEnv(4, "case1", seed=1, observation="centralized")
    obs, _ = env.reset(seed=1)
    t0 = env.scenario.revisit_interval_s
    for _ in range(100):
        dwells = policy.act(obs, env)
        # Exactly within it, as the evaluation's over-budget count (tolerance 1e-9) sees it.
        assert (dwells.sum(1) <= 0.8 * t0 * (1 + 1e-12)).all()
        np.testing.assert_allclose(stacked.act(obs, env), dwells, rtol=1e-5, atol=1e-6)
        assert (stacked.act(obs, env).sum(1) <= 0.8 * t0 * (1 + 1e-12)).all()
        obs, _, _, _, info = env.step(dwells)
        assert (info["budget_fraction"] <= 0.8 + 1e-12).all()
        assert (info["scan_time_s"] >= 0.2 * t0 - 1e-6).all()
    agent = ddpg.DDPG(config, [member_seeds(0)])
    agent.replay.size.fill_(0)
    train_env = cdrl.RadarVectorEnv(8, "train", seed=0, observation="centralized")
    obs, _ = train_env.reset(seed=0)
    for step in range(60):
        a = agent.act(obs, 10**9 if step % 2 else 0, train_env)  # the noisy actor and the random warm-up
        assert (a.sum(1) <= 0.8 * t0 + 1e-6).all()
        nxt, r, _, _, info = train_env.step(a)
        agent.store(VectorStep(obs, a, r, nxt, info, train_env))
        obs = nxt
    stored = agent.replay.data["action"][0, : int(agent.replay.size[0])]
    assert (stored.sum(-1) <= 0.8 + 1e-6).all() and (stored.sum(-1) > 0.79).any()
    with pytest.raises(ValueError, match="max_track_fraction"):
        ddpg.DDPGConfig(**TINY, max_track_fraction=0.0).validate()


def test_a_checkpoint_without_a_cap_acts_with_levels(tmp_path) -> None:
    """Agents trained before the cap existed (no ``max_track_fraction`` in their config) keep
    acting as they were trained."""
    path = dqn.train(dqn.DQNConfig(**TINY, max_track_fraction=None), tmp_path / "dqn", progress=False)[0]
    policy = agents.load(path)
    assert action_space_of(policy) == "levels"
    env = cdrl.RadarVectorEnv(2, "case1", seed=1, observation="per_target")
    obs, _ = env.reset(seed=1)
    assert policy.act(obs, env).dtype == np.int64


def test_warmup_splits_and_executed_fractions() -> None:
    occupied = torch.tensor([[True, False, True, False, False], [False] * 5, [True] * 5]).repeat_interleave(200, dim=0)
    f = occupancy.simplex_splits(torch.empty(600, 6).exponential_(generator=torch.Generator().manual_seed(0)), occupied)
    assert (f[200:400] == 0).all() and (f[:200, [1, 3, 4]] == 0).all()
    assert (f >= 0).all() and (f.sum(dim=1) <= 1 + 1e-6).all()
    # uniform on the simplex of (2 slots, scan): each share has mean 1/3
    np.testing.assert_allclose(f[:200, [0, 2]].mean(dim=0).numpy(), 1 / 3, atol=0.05)
    raw = np.array([[0.9, 0.7, 0.6, 0.0, 0.0], [0.2, 0.3, 0.0, 0.0, 0.0]], np.float32)
    executed = occupancy.executed_fractions(raw, np.array([[True, False, True, False, False], [True, True, False, False, False]]))
    np.testing.assert_allclose(executed, [[0.6, 0, 0.4, 0, 0], [0.2, 0.3, 0, 0, 0]], rtol=1e-6)
