"""CDRL-DDPG (``agents.ddpg``): its policy's action box and the env's λ it trains against."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch

import cdrl
from cdrl.agents import ddpg
from cdrl.agents.networks import Actor, soft_update
from cdrl.agents.population import member_seeds
from cdrl.agents.scaling import Scaling

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 2, "eval_slots": 40}


def test_ddpg_actions_lie_in_the_box() -> None:
    policy = ddpg.DDPGPolicy(Actor(11, 5), Scaling(5, 2.5))
    obs = np.abs(np.random.default_rng(0).normal(0, 1e5, (256, 11)))
    a = policy.act(obs)
    assert a.shape == (256, 5) and (a >= 0).all() and (a <= 2.5).all()


def test_lambda_rises_over_budget_and_falls_under() -> None:
    env = cdrl.RadarVectorEnv(4, "case3_slow", seed=0)
    env.reset(seed=0)
    while not env.tracks()["active"].any(axis=1).all():
        env.step(np.zeros((4, 5)))
    lam = env.lagrange_multipliers().copy()
    env.step(np.full((4, 5), 2.5))
    assert (env.lagrange_multipliers() > lam).all()
    lam = env.lagrange_multipliers().copy()
    env.step(np.zeros((4, 5)))
    assert (env.lagrange_multipliers() < lam).all()


def _autograd_ddpg_update(agent: ddpg.DDPG) -> tuple[torch.Tensor, torch.Tensor]:
    """CDRL-DDPG's update written the plain way (torch's losses and autograd through the
    networks), as it was before the update took its gradients by hand: the reference the update
    must equal. Returns the critic's and the actor's losses."""
    cfg, cost = agent.config, agent.layout.weighted_cost
    obs, action, reward, next_obs = agent._minibatch()
    target = agent.td_target(reward, next_obs)
    q = agent.critic(torch.cat([obs, action], -1)).squeeze(-1)
    critic_loss = agent.td_loss(q, target, reduction="none").mean(dim=1)
    agent.critic_opt.step(critic_loss.sum())
    soft_update(agent.critic_target, agent.critic, cfg.tau)
    z = agent.actor(obs)
    proposed = torch.sigmoid(z) * (obs[..., cost] > 0)
    overshoot = torch.relu(proposed.sum(-1) - (1.0 if cfg.max_track_fraction is None else cfg.max_track_fraction))
    saturation = torch.relu(z.abs() - cfg.saturation_limit)
    actor_loss = (
        -agent.critic(torch.cat([obs, proposed], -1)).squeeze(-1).mean(dim=1)
        + cfg.budget_penalty * (overshoot**2).mean(dim=1)
        + cfg.saturation_penalty * (saturation**2).mean(dim=(1, 2))
    )
    if agent.actor_prior is not None:
        with torch.no_grad():
            prior = torch.sigmoid(agent.actor_prior(obs)) * (obs[..., cost] > 0)
        actor_loss = actor_loss + cfg.prior_weight * ((proposed - prior) ** 2).mean(dim=(1, 2))
    agent.actor_opt.step(actor_loss.sum())
    soft_update(agent.actor_target, agent.actor, cfg.tau)
    return critic_loss.detach(), actor_loss.detach()


def _filled(config: ddpg.DDPGConfig) -> ddpg.DDPG:
    """Two members whose replays hold the same random transitions, with every kind of row the
    losses meet: empty slots, sums of fractions over the cap, pre-activations past the limit."""
    agent = ddpg.DDPG(config, [member_seeds(0), member_seeds(1)])
    rng = torch.Generator().manual_seed(5)
    shape, n = (2, 64), agent.n
    obs = torch.rand(*shape, agent.d, generator=rng) * (torch.rand(*shape, agent.d, generator=rng) < 0.7)
    agent.replay.add(
        torch.ones(shape, dtype=torch.bool),
        obs=obs,
        action=torch.rand(*shape, n, generator=rng) / 2,
        reward=torch.randn(shape, generator=rng) * 3,
        next_obs=torch.roll(obs, 1, dims=1),
    )
    with torch.no_grad():  # large last-layer weights: some sigmoids saturate, some sums overshoot
        agent.actor.weights[-1].mul_(40.0)
        agent.actor_target.weights[-1].mul_(40.0)
    return agent


@pytest.mark.parametrize(
    "changes",
    [{}, {"huber_loss": False, "max_track_fraction": None, "relabel_slots": False}],
    ids=["recipe", "mse-uncapped"],
)
def test_the_ddpg_update_is_the_autograd_update_bit_for_bit(changes: dict) -> None:
    """The hand-written gradients (``BatchedMLP.gradients`` and ``input_gradient``, the losses'
    derivatives) change no bit of what CDRL-DDPG learns, against autograd on the same losses."""
    config = ddpg.DDPGConfig(**TINY, batch_size=32, **changes)
    mine, theirs = _filled(config), _filled(config)
    for step in range(6):
        got = mine.update()
        critic, actor = _autograd_ddpg_update(theirs)
        assert torch.equal(got["losses/critic"], critic) and torch.equal(got["losses/actor"], actor), step
        for name, net in mine.networks.items():
            assert all(torch.equal(a, b) for a, b in zip(net.parameters(), theirs.networks[name].parameters(), strict=True)), (
                step,
                name,
            )
    # Where the losses meet their kinks (the ReLUs of the budget and saturation terms, the empty slots).
    z = mine.actor(mine._minibatch()[0]).detach()
    assert (z.abs() > config.saturation_limit).any() and (z.abs() < config.saturation_limit).any()


def test_the_warm_started_update_is_the_autograd_update_to_rounding() -> None:
    """With a warm start's prior the gradient to the proposal has three terms, which autograd may
    add in another order: equal to float32 rounding."""
    config = ddpg.DDPGConfig(**TINY, batch_size=32)
    mine, theirs = _filled(config), _filled(config)
    for agent in (mine, theirs):
        agent.actor_prior = copy.deepcopy(agent.actor).requires_grad_(False)
        with torch.no_grad():
            agent.actor_prior.weights[0].mul_(0.5)
    for _ in range(4):
        got = mine.update()
        critic, actor = _autograd_ddpg_update(theirs)
        torch.testing.assert_close(got["losses/critic"], critic, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(got["losses/actor"], actor, rtol=1e-5, atol=1e-6)
    for name, net in mine.networks.items():
        for a, b in zip(net.parameters(), theirs.networks[name].parameters(), strict=True):
            torch.testing.assert_close(a, b, rtol=1e-4, atol=1e-6)
