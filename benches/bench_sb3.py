"""stable-baselines3 training throughput on cdrl's env: env-steps/s of SB3's TD3, SAC and DDPG on
``RadarSB3VecEnv`` as ``cdrl train --algo sb3-*`` sets them up (8 envs, ``VecNormalize``, one
gradient step per env step, SB3's default batch of 256), and the share of that time the env
takes, measured in the same run as the bare adapter's own rate.

    python benches/bench_sb3.py [--steps 4000] [--envs 8]

Timed after ``learning_starts`` (1000 steps), so every timed step updates; torch at one thread
(SB3's updates are small; threads add overhead here). The figures go to ``docs/benchmarks.md``
with the command.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecNormalize

from cdrl.envs.sb3 import RadarSB3VecEnv


def bench(name: str, steps: int, envs: int) -> dict[str, float]:
    base = RadarSB3VecEnv(envs, "train", seed=0)
    env = VecNormalize(base, gamma=0.9)
    n, high = base.venv.scenario.max_tracks, base.venv.scenario.revisit_interval_s
    kwargs: dict = {"gamma": 0.9, "seed": 0, "device": "cpu", "learning_starts": 1000, "verbose": 0}
    cls = {"TD3": TD3, "SAC": SAC, "DDPG": DDPG}[name]
    if name != "SAC":
        kwargs["action_noise"] = NormalActionNoise(np.zeros(n), np.full(n, 0.1 * high))
    model = cls("MlpPolicy", env, **kwargs)
    model.learn(total_timesteps=1000 + envs)  # past learning_starts, every later step updates
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - start)
    bare = RadarSB3VecEnv(envs, "train", seed=1)
    bare.reset()
    draws = np.random.default_rng(0).uniform(0, 0.5, (16, envs, n))
    start = time.perf_counter()
    vector_steps = steps // envs
    for i in range(vector_steps):
        bare.step(draws[i % 16])
    bare_rate = vector_steps * envs / (time.perf_counter() - start)
    return {"rate": rate, "bare": bare_rate, "env_share": rate / bare_rate}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=4000, help="timed env steps per algorithm")
    parser.add_argument("--envs", type=int, default=8)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print("| SB3 algorithm | envs | env-steps/s (training) | bare adapter (env-steps/s) | env share of the time |")
    print("|---|---|---|---|---|")
    for name in ("TD3", "SAC", "DDPG"):
        r = bench(name, args.steps, args.envs)
        print(f"| {name} | {args.envs} | {r['rate']:,.0f} | {r['bare']:,.0f} | {100 * r['env_share']:.2f} % |")


if __name__ == "__main__":
    main()
