"""The trainers' small shared parts: target-network updates (``agents.networks``), the observation
and reward scaling (``agents.scaling``) and slot relabelling (``agents.symmetry``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cdrl.agents.networks import Actor, soft_update
from cdrl.agents.scaling import Scaling

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 2, "eval_slots": 40}


def test_soft_and_hard_target_updates() -> None:
    a, b = Actor(11, 5), Actor(11, 5)
    before = [p.clone() for p in b.parameters()]
    soft_update(b, a, 0.25)
    for t, s, old in zip(b.parameters(), a.parameters(), before, strict=True):
        torch.testing.assert_close(t, 0.75 * old + 0.25 * s)
    soft_update(b, a, 1.0)
    for t, s in zip(b.parameters(), a.parameters(), strict=True):
        torch.testing.assert_close(t, s)


def test_scaling() -> None:
    s = Scaling(5, 2.5)
    obs = np.array([[np.e - 1, 0, 0, 0, 0, 2.5, 0, 0, 0, 1.25, 5000.0]])
    out = s.centralized(obs)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out[0, [0, 5, 9, 10]], [1 / 12, 1.0, 0.5, np.log1p(0.5)], rtol=1e-6)
    assert s.reward(np.array([-2e4]))[0] == pytest.approx(-2.0)


def test_slot_relabelling() -> None:
    from cdrl.agents.population import MemberGenerators, member_seeds
    from cdrl.agents.symmetry import permute_slot_blocks

    perm = MemberGenerators([member_seeds(0)]).permutations(20_000, 3)[0]
    assert sorted(map(tuple, torch.unique(perm, dim=0).tolist())) == sorted(
        [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    )
    np.testing.assert_allclose((perm == 0).float().mean(dim=0).numpy(), 1 / 3, atol=0.02)  # uniform over positions
    # DDPG row [costs | dwells | λ] with N = 3: both blocks move together, λ stays put.
    x = torch.tensor([[10.0, 20.0, 30.0, 1.0, 2.0, 3.0, 99.0]])
    out = permute_slot_blocks(x, torch.tensor([[2, 0, 1]]), (0, 3))
    assert out.tolist() == [[30.0, 10.0, 20.0, 3.0, 1.0, 2.0, 99.0]]
    assert x.tolist() == [[10.0, 20.0, 30.0, 1.0, 2.0, 3.0, 99.0]]  # input untouched
