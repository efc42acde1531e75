"""stable-baselines3 algorithms on the same env through :class:`cdrl.envs.sb3.RadarSB3VecEnv`.

λ lives inside the env, so the reward any SB3 algorithm maximises is already the Lagrangian
one. Observations and rewards are normalised by SB3's ``VecNormalize``; its statistics are
saved beside the model and applied by the policy at evaluation.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cdrl import files
from cdrl.agents.options import RunConfig, option

ALGOS = ("sb3-td3", "sb3-sac", "sb3-ddpg")


class SB3Policy:
    """A saved SB3 model as a cdrl policy (DDPG observation, dwell times in seconds)."""

    observation = "centralized"

    def __init__(self, model: object, mean: np.ndarray, var: np.ndarray, name: str, clip: float = 10.0) -> None:
        self.model, self.mean, self.var, self.name, self.clip = model, mean, var, name, clip

    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        obs = np.clip((np.asarray(observations) - self.mean) / np.sqrt(self.var + 1e-8), -self.clip, self.clip)
        action, _ = self.model.predict(obs.astype(np.float32), deterministic=True)  # type: ignore[attr-defined]
        return np.asarray(action, dtype=np.float64)


@dataclass
class SB3Config(RunConfig):
    """What ``cdrl train --algo sb3-*`` sets of an SB3 run (everything else is SB3's default;
    ``seed`` seeds SB3 and the env)."""

    num_envs: int = 8
    """Envs of the ``RadarSB3VecEnv``."""
    total_steps: int = option(100_000, "env steps per seed", flag="steps")
    """Env steps to learn from."""


def train(
    algo: str, scenario: str, total_steps: int, seed: int, out: str | Path, num_envs: int = 8, progress: bool = True
) -> Path:
    """Trains ``algo`` (one of ``ALGOS``) and saves ``out/model.zip`` and ``out/normalize.json``."""
    from stable_baselines3 import DDPG, SAC, TD3
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.vec_env import VecNormalize

    from cdrl.envs.sb3 import RadarSB3VecEnv

    if algo not in ALGOS:
        raise ValueError(f"unknown algorithm {algo!r}; expected one of {', '.join(ALGOS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    base = RadarSB3VecEnv(num_envs, scenario, seed=seed)
    env = VecNormalize(base, gamma=0.9)
    n, high = base.venv.scenario.max_tracks, base.venv.scenario.revisit_interval_s
    kwargs = {"gamma": 0.9, "seed": seed, "device": "cpu", "learning_starts": 1000, "verbose": 0}
    cls = {"sb3-td3": TD3, "sb3-sac": SAC, "sb3-ddpg": DDPG}[algo]
    if algo != "sb3-sac":
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), np.full(n, 0.1 * high))
    model = cls("MlpPolicy", env, **kwargs)
    # A logger of our own with no outputs: SB3's default one makes an empty folder in the temp
    # directory at every learn() (verbose 0 writes nothing to it), one per run left behind.
    model.set_logger(Logger(folder=None, output_formats=[]))
    start = time.perf_counter()
    try:
        import rich  # noqa: F401  (SB3's progress bar needs it)
    except ImportError:
        progress = False
    model.learn(total_timesteps=total_steps, progress_bar=progress)
    model.save(out / "model.zip")
    rms: Any = env.obs_rms
    stats = {
        "algo": algo,
        "mean": rms.mean.tolist(),
        "var": rms.var.tolist(),
        "wall_s": time.perf_counter() - start,
    }
    files.write_text(out / "normalize.json", json.dumps(stats))
    return out / "model.zip"


def load_policy(path: str | Path) -> SB3Policy:
    """The policy of ``path`` (``model.zip`` with ``normalize.json`` beside it)."""
    from stable_baselines3 import DDPG, SAC, TD3

    p = Path(path)
    stats = json.loads((p.parent / "normalize.json").read_text())
    cls: Any = {"sb3-td3": TD3, "sb3-sac": SAC, "sb3-ddpg": DDPG}[stats["algo"]]
    model = cls.load(p, device="cpu")
    return SB3Policy(model, np.array(stats["mean"]), np.array(stats["var"]), stats["algo"].upper())
