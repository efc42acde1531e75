"""The behaviour-cloning warm start of the DDPG actor (``agents.warm_start``)."""

from __future__ import annotations

import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import ddpg
from cdrl.agents.batched import BatchedMLP
from cdrl.agents.networks import Actor
from cdrl.agents.population import MemberGenerators, member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.agents.warm_start import clone, demonstrations
from cdrl.baselines import baseline

TINY = {"total_steps": 1280, "num_envs": 8, "learning_starts": 320, "eval_every": 640, "eval_episodes": 1, "eval_slots": 30}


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
