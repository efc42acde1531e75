"""CDRL-DDPG (``agents.ddpg``): its policy's action box and the env's λ it trains against."""

from __future__ import annotations

import numpy as np

import cdrl
from cdrl.agents import ddpg
from cdrl.agents.networks import Actor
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
