"""CDRL-SAC: the squashed Gaussian's density against torch.distributions, and a short run that
trains, resumes, loads as the mean's policy and refuses what it does not offer."""

from pathlib import Path

import numpy as np
import pytest
import torch
from torch.distributions import Normal, TransformedDistribution
from torch.distributions.transforms import SigmoidTransform

import cdrl
from cdrl import agents
from cdrl.agents import checkpoint
from cdrl.agents.networks import Actor
from cdrl.agents.population import member_seeds
from cdrl.agents.scaling import Scaling
from experiments.agents import sac

TINY = {"total_steps": 1280, "num_envs": 8, "learning_starts": 320, "eval_every": 640, "eval_episodes": 1, "eval_slots": 30}


def test_the_squashed_density_is_torchs_over_the_occupied_slots() -> None:
    torch.manual_seed(1)
    n = 5
    # In float64: the reference inverts the sigmoid, which loses float32's digits near 0 and 1
    # (the function under test never inverts it).
    out = torch.randn(3, 40, 2 * n, dtype=torch.float64) * torch.tensor([2.0] * n + [0.7] * n, dtype=torch.float64)
    noise = torch.randn(3, 40, n, dtype=torch.float64)
    occupied = torch.rand(3, 40, n) < 0.6
    fractions, log_prob = sac.squashed_sample(out, noise, occupied)
    mean, log_std = out[..., :n], out[..., n:].clamp(*sac.LOG_STD_RANGE)
    u = mean + log_std.exp() * noise
    reference = TransformedDistribution(Normal(mean, log_std.exp()), [SigmoidTransform()])
    expected = (reference.log_prob(torch.sigmoid(u)) * occupied).sum(-1)
    torch.testing.assert_close(log_prob, expected, rtol=1e-9, atol=1e-9)
    assert torch.equal(fractions, torch.sigmoid(u) * occupied)
    assert ((fractions >= 0) & (fractions <= 1)).all() and (fractions[~occupied] == 0).all()


def test_sac_trains_resumes_and_acts_as_its_mean(tmp_path: Path) -> None:
    config = sac.SACConfig(**TINY)
    [path] = sac.train(config, tmp_path / "run", progress=False)
    state = checkpoint.load(path)
    assert state["algo"] == "sac" and state["updates"] > 0 and np.isfinite(state["log_alpha"]["value"])
    assert "losses/actor" in (tmp_path / "run" / "log.csv").read_text().splitlines()[0]
    policy = agents.load(path)
    assert policy.name == "CDRL-SAC"
    # The policy is sigmoid(μ) of the trained actor, capped at the scan floor.
    scaling = Scaling(**state["scaling"])
    full = Actor(policy.actor.net[0].in_features, 2 * scaling.n)
    full.load_state_dict(state["networks"]["actor"])
    env = cdrl.RadarVectorEnv(3, "case1", seed=4, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=4)
    for _ in range(80):
        dwell = policy.act(obs, env)
        with torch.no_grad():
            mean = torch.sigmoid(full.net(torch.as_tensor(scaling.centralized(obs)))[..., : scaling.n]).double().numpy()
        occupied = obs[:, : scaling.n] > 0
        total = (mean * occupied).sum(-1, keepdims=True)
        expected = np.where(total > 0.9, mean * occupied * 0.9 / np.maximum(total, 1e-12), mean * occupied)
        np.testing.assert_allclose(dwell, expected * env.scenario.revisit_interval_s, rtol=1e-5, atol=1e-6)
        assert (dwell.sum(-1) <= 0.9 * env.scenario.revisit_interval_s + 1e-9).all()
        obs, *_ = env.step(dwell)
    # What a checkpoint holds loads back into a fresh member as it was (α's Adam moments too).
    fresh = sac.SAC(config, [member_seeds(7)])
    fresh.load_member_state(0, state)
    again = fresh.member_state(0)
    assert again["log_alpha"] == state["log_alpha"] and again["algorithm_updates"] == state["updates"]
    for name, net in state["networks"].items():
        assert all(torch.equal(again["networks"][name][key], value) for key, value in net.items()), name
    assert torch.equal(
        again["optimizers"]["critic2"]["exp_avg"]["0.weight"], state["optimizers"]["critic2"]["exp_avg"]["0.weight"]
    )
    config.total_steps = 1600
    sac.train(config, tmp_path / "run", resume=True, progress=False)
    resumed = checkpoint.load(path)
    assert resumed["env_steps"] == 1600 and resumed["updates"] > state["updates"]


def test_sac_refuses_what_it_does_not_offer(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="warm_start"):
        sac.SACConfig(warm_start="oa").validate()
    with pytest.raises(ValueError, match="initial_alpha"):
        sac.SACConfig(initial_alpha=0.0).validate()
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)  # so that the GPU check passes here
    with pytest.raises(ValueError, match="no GPU path: device must be cpu"):
        sac.SACConfig(device="cuda").validate()
