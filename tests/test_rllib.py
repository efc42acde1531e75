"""Ray RLlib on cdrl's env (``cdrl.envs.rllib``): PPO trains two iterations with two env runners,
each runner stepping one ``RadarVectorEnv`` (the Rust batch), when ``ray[rllib]`` is installed."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("ray.rllib")

import ray

from cdrl.envs import rllib
from cdrl.envs.vector import RadarVectorEnv


def test_the_creator_gives_the_single_env_or_the_rust_batch() -> None:
    single = rllib.make_env({"scenario": "case1"})
    batch = rllib.make_env({"scenario": "case1", "num_envs": 3, "time": {"episode_slots": 50}})
    assert isinstance(batch, RadarVectorEnv) and batch.num_envs == 3 and batch.scenario.episode_slots == 50
    assert single.observation_space.shape == batch.single_observation_space.shape
    with pytest.raises(TypeError, match="frameskip"):
        rllib.make_env({"frameskip": 4})


@pytest.mark.slow
@pytest.mark.ray
def test_ppo_trains_two_iterations_with_two_env_runners() -> None:
    ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False)
    try:
        config = rllib.ppo_config(num_env_runners=2, envs_per_runner=4, train_batch_size=512)
        config.training(minibatch_size=128, num_epochs=1)
        algo = config.build_algo()
        try:
            kinds = algo.env_runner_group.foreach_env_runner(lambda r: type(r.env.unwrapped).__name__, local_env_runner=False)
            assert kinds == ["RadarVectorEnv", "RadarVectorEnv"]
            sampled = [algo.train()["env_runners"]["num_env_steps_sampled"] for _ in range(2)]
            assert all(s >= 512 for s in sampled)
            weights = algo.get_module().state_dict()
            assert all(np.all(np.isfinite(np.asarray(w))) for w in weights.values())
        finally:
            algo.stop()
    finally:
        ray.shutdown()
