"""Behaviour cloning of a baseline into a population's actors, before reinforcement learning.

An actor trained from scratch has to discover what OA computes in closed form; the paper's
CDRL-DDPG ends 3–5 % below OA (docs/training.md). A warm start fits each member's actor to OA's
dwell fractions on rollouts of the **training** scenario (never a case file), so reinforcement
learning starts at OA's level and improves from there; the cloned actor is kept as a frozen
prior, and the actor loss pays ``prior_weight · (a − a_prior)²`` for moving away from it, so
that an immature critic does not undo the start (the form of TD3+BC, used online).

Each member's demonstrations come from its own streams (``SeedSequence((env seed, 1))``, which
no training env uses) and its minibatches from its own generator, so members stay independent.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from cdrl import rollouts
from cdrl.agents.batched import Adam, BatchedMLP
from cdrl.agents.population import MemberGenerators, MemberSeeds
from cdrl.agents.scaling import Scaling
from cdrl.baselines import BASELINES

#: Baselines an actor can be warm-started from (their rule, at δ = Θmax): every baseline.
WARM_STARTS = tuple(BASELINES)


def demonstration_seed(member: MemberSeeds) -> int:
    """The base seed of member ``member``'s demonstration envs."""
    return int(np.random.SeedSequence([member.env, 1]).generate_state(1, np.uint64)[0])


def demonstrations(
    baseline: str, scenario: str, members: Sequence[MemberSeeds], steps: int, num_envs: int, scaling: Scaling
) -> tuple[torch.Tensor, torch.Tensor]:
    """``steps`` env steps of ``baseline`` (one of :data:`WARM_STARTS`) per member on ``scenario``: the scaled observations
    it acted on ``(K, S, 2N+1)`` and its dwell fractions of T0 ``(K, S, N)`` (float32), reset
    steps (whose action the env ignores) left out and every member cut to the same count S."""
    slots = max(1, steps // num_envs)
    xs, ys = [], []
    for m in members:
        b = rollouts.collect(baseline, scenario, num_envs=num_envs, slots=slots, seed=demonstration_seed(m))
        assert b.observations is not None and b.actions is not None and b.resets is not None  # recorded by default
        seen = np.concatenate([b.initial_observations[None], b.observations[:-1]])  # what each action answered
        keep = ~b.resets.reshape(-1)
        xs.append(scaling.centralized(seen.reshape(-1, seen.shape[-1]))[keep])
        ys.append((b.actions.reshape(-1, b.actions.shape[-1]) / scaling.revisit_interval_s).astype(np.float32)[keep])
    count = min(len(x) for x in xs)
    return torch.from_numpy(np.stack([x[:count] for x in xs])), torch.from_numpy(np.stack([y[:count] for y in ys]))


def clone(
    actor: BatchedMLP, x: torch.Tensor, y: torch.Tensor, generators: MemberGenerators, epochs: int, batch_size: int, lr: float
) -> torch.Tensor:
    """Fits every member's ``sigmoid(actor)`` to its fractions ``y`` by mean squared error
    (Adam, ``epochs`` passes of minibatches drawn with replacement); returns each member's
    loss on its whole set after fitting."""
    opt = Adam([actor], lr)
    count = x.shape[1]
    rows = torch.arange(x.shape[0], device=x.device)[:, None]
    for _ in range(max(1, epochs * count // batch_size)):
        idx = (generators.uniform(batch_size, dtype=torch.float64) * count).long().clamp_(max=count - 1)
        loss = ((torch.sigmoid(actor(x[rows, idx])) - y[rows, idx]) ** 2).mean(dim=(1, 2))
        opt.step(loss.sum())  # each member's gradient is its own loss's
    with torch.no_grad():
        return ((torch.sigmoid(actor(x)) - y) ** 2).mean(dim=(1, 2))
