"""The stable-baselines3 adapter: same-step resets with terminal observations, a DDPG run, and
``cdrl train --algo sb3-*`` trained, saved and loaded as a policy."""

import tempfile
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import agents
from cdrl.envs.sb3 import RadarSB3VecEnv


def test_terminal_observation_and_same_step_reset() -> None:
    env = RadarSB3VecEnv(3, "case1", seed=1, time={"episode_slots": 4})
    env.seed(1)
    obs = env.reset()
    assert obs.shape == (3, 11)
    for k in range(1, 5):
        env.step_async(np.full((3, 5), 0.5))
        obs, _rewards, dones, infos = env.step_wait()
        assert dones.all() == (k == 4)
    assert all("terminal_observation" in i and i["TimeLimit.truncated"] for i in infos)
    assert (obs[:, -1] == 5000.0).all() and (obs[:, :10] == 0).all(), "the returned observation is the reset one"
    assert (env.venv.slots() == 0).all()
    env.step_async(np.full((3, 5), 0.5))
    _, _, dones, infos = env.step_wait()
    assert not dones.any() and not any(i["resets"] for i in infos)
    assert env.get_attr("render_mode") == [None, None, None]
    env.close()


def test_ddpg_learns_a_few_steps() -> None:
    from stable_baselines3 import DDPG

    env = RadarSB3VecEnv(2, "train", seed=0, time={"episode_slots": 40})
    model = DDPG("MlpPolicy", env, learning_starts=20, batch_size=16, train_freq=1, gradient_steps=1, seed=0, device="cpu")
    model.learn(total_timesteps=120)
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (2, 5) and (action >= 0).all() and (action <= 2.5).all()


@pytest.mark.parametrize("algo", ["sb3-td3", "sb3-sac", "sb3-ddpg"])
def test_sb3_smoke(algo: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from cdrl.agents import sb3

    # SB3's default logger makes an empty SB3-<date> folder in the temp directory at every
    # learn(); cdrl's training gives it one that writes nowhere.
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)  # SB3's own default, not the suite's
    path = sb3.train(algo, "train", 1200, 0, tmp_path / algo, num_envs=4, progress=False)
    assert not list(scratch.glob("SB3-*"))
    policy = agents.load(path)
    r = cdrl.evaluate(policy, "case1", episodes=1, progress=False, time={"episode_slots": 50})
    assert np.isfinite(r.per_episode["utility"]).all()
