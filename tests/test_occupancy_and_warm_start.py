"""The agents' cap on a slot's tracking share (``agents.occupancy``) and the behaviour-cloning
warm start of the DDPG actor (``agents.warm_start``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import ddpg, dqn, occupancy
from cdrl.agents.batched import BatchedMLP
from cdrl.agents.networks import Actor
from cdrl.agents.occupancy import LevelActions, cap_track_time, fill_track_time
from cdrl.agents.population import MemberGenerators, member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.agents.warm_start import clone, demonstrations
from cdrl.baselines import baseline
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
        agent.store(obs, a, r, nxt, info, train_env)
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


def test_cloning_fits_the_baseline_and_members_stay_independent() -> None:
    scaling = Scaling(5, 2.5)
    members = [member_seeds(s) for s in (0, 1)]
    x, y = demonstrations("oa", "train", members, 8000, 8, scaling)
    assert x.shape[:2] == y.shape[:2] and x.shape[0] == 2 and y.shape[2] == 5
    assert float(y.sum(-1).max()) <= 0.9 + 1e-6  # OA at δ = Θmax never books more than 0.9 of T0

    def fitted(seeds: list[int]) -> tuple[BatchedMLP, torch.Tensor]:
        ms = [member_seeds(s) for s in seeds]
        torch.manual_seed(0)
        plain = [Actor(11, 5).net for _ in ms]
        actor = BatchedMLP((11, *Actor.HIDDEN, 5), plain)
        before = ((torch.sigmoid(actor(x[: len(ms)])) - y[: len(ms)]) ** 2).mean(dim=(1, 2))
        xs, ys = demonstrations("oa", "train", ms, 8000, 8, scaling)
        after = clone(actor, xs, ys, MemberGenerators(ms), epochs=3, batch_size=256, lr=1e-3)
        assert (after < before / 10).all(), (before, after)
        return actor, after

    a, _ = fitted([0, 1])
    b, _ = fitted([0, 7])  # member 1's seed changed: member 0 is fitted exactly as before
    for name, value in a.member_state_dict(0).items():
        torch.testing.assert_close(value, b.member_state_dict(0)[name], rtol=0, atol=0)


def test_a_warm_started_actor_starts_near_oa_and_keeps_its_prior(tmp_path) -> None:
    tiny = {**TINY, "total_steps": 640, "eval_every": 640}
    config = ddpg.DDPGConfig(**tiny, warm_start="oa", warm_start_steps=32_000, warm_start_epochs=6)
    algo = ddpg.DDPG(config, [member_seeds(0)])
    assert algo.name == "CDRL-DDPG-OA" and "actor_prior" in algo.networks
    cloned = ddpg.DDPGPolicy(Actor(11, 5), algo.scaling)
    cloned.actor.load_state_dict({f"net.{k}": v for k, v in algo.actor.member_state_dict(0).items()})
    run = {
        p.name: cdrl.evaluate(p, "case1", episodes=2, seed=3, progress=False, record_series=False)
        for p in (cloned, baseline("oa"), baseline("ea"))
    }
    utility = {name: r.per_episode["utility"].mean() for name, r in run.items()}
    # Fitted on the train scenario only, it lands nearer OA than EA is, on a case it never saw.
    assert abs(utility["CDRL-DDPG"] - utility["OA"]) < abs(utility["EA"] - utility["OA"]), utility
    path = ddpg.train(config, tmp_path / "oa", progress=False)[0]
    assert agents.load(path).name == "CDRL-DDPG-OA"
    with pytest.raises(ValueError, match="warm_start"):
        ddpg.train(ddpg.DDPGConfig(**tiny, warm_start="pso"), tmp_path / "bad", progress=False)
