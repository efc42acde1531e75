"""CDRL-DDPG with the confirmation signal in its observation (``observe_confirming``): the extra
column is the radar's tentative-buffer flag, the trained checkpoint acts with it alone and side
by side, and it needs the env it acts in."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import agents, policies
from cdrl.agents import ddpg
from cdrl.agents.scaling import Scaling


def test_the_extra_column_is_the_tentative_buffer_flag() -> None:
    env = cdrl.RadarVectorEnv(8, "train", seed=2)
    obs, _ = env.reset(seed=2)
    seen = []
    for _ in range(40):
        f = ddpg.features(obs, env, Scaling(5, 2.5), confirming=True)
        np.testing.assert_array_equal(f[:, :-1], Scaling(5, 2.5).centralized(obs))
        np.testing.assert_array_equal(f[:, -1], env.tentative_buffers() > 0)
        seen.append(f[:, -1])
        obs, *_ = env.step(env.baseline_actions("oa"))
    assert 0 < np.mean(seen) < 1  # both values occur
    with pytest.raises(ValueError, match="needs the env"):
        ddpg.features(obs, None, Scaling(5, 2.5), confirming=True)
    with pytest.raises(ValueError, match="does not combine"):
        ddpg.DDPGConfig(warm_start="oa", observe_confirming=True).validate()


def test_a_trained_agent_acts_alone_and_side_by_side(tmp_path: Path) -> None:
    config = ddpg.DDPGConfig(
        total_steps=1200, num_envs=4, learning_starts=400, eval_every=600, eval_slots=50, eval_episodes=2, observe_confirming=True
    )
    paths = ddpg.train(config, tmp_path, seeds=[0, 1], progress=False)
    loaded = [agents.load(p) for p in paths]
    assert all(p.name == "CDRL-DDPG+C" and p.confirming for p in loaded)

    def run(policy: policies.Policy, envs: int, groups: int) -> np.ndarray:
        env = cdrl.RadarVectorEnv(envs, "case1", seed=3)
        obs, _ = env.reset(seed=[3] * groups)
        out = []
        for _ in range(200):
            a = policy.act(obs, env)
            obs, *_ = env.step(a)
            out.append(a)
        return np.array(out)

    alone = np.concatenate([run(p, 2, 1) for p in loaded], axis=1)
    together = run(policies.stack(loaded, 2), 4, 2)
    np.testing.assert_allclose(together, alone, rtol=1e-5, atol=1e-6)
