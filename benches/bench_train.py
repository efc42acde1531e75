"""Training throughput: env-steps/s of each trainer, single seed and population, with the
time of one vector step broken down into acting, the env step, storing and the updates,
measured in one run beside the bare env's rate at the same batch size.

    python benches/bench_train.py [--members 1 10] [--steps 300] [--algos ddpg dqn] [--precisions fp32 bf16]

Each configuration runs its trainer's default config (``num_envs`` envs per member,
``updates_per_step`` updates per vector step, the default batch) sampling from a full replay
buffer of the default capacity, with torch's thread count as the trainer picks it. Medians of
``--repeats`` timings. The figures go to ``docs/benchmarks.md`` with the command.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from cdrl.agents import ddpg, dqn
from cdrl.agents.population import member_seeds
from cdrl.agents.precision import PRECISIONS
from cdrl.agents.training import VectorStep
from cdrl.envs.vector import RadarVectorEnv


def bench(algo: str, members: int, steps: int, repeats: int, precision: str = "fp32") -> dict[str, float]:
    module = {"ddpg": ddpg, "dqn": dqn}[algo]
    config = module.DDPGConfig(precision=precision) if algo == "ddpg" else module.DQNConfig(precision=precision)
    seeds = [member_seeds(s) for s in range(members)]
    torch.set_num_threads(1 if members < 4 else 2)
    agent = ddpg.DDPG(config, seeds) if algo == "ddpg" else dqn.DQN(config, seeds)
    env = RadarVectorEnv(
        members * config.num_envs, config.scenario, observation=agent.observation, action_space=agent.action_space
    )
    obs, _ = env.reset(seed=[m.env for m in seeds])
    for _ in range(400):  # fill the replay buffers past a batch
        a = agent.act(obs, 0, env)
        nxt, r, _, _, info = env.step(a)
        agent.store(VectorStep(obs, a, r, nxt, info, env))
        obs = nxt
    # Sample from a full buffer, as late in training: random rows of a buffer of hundreds of MB
    # miss the caches, which a nearly empty one would hide. Writing materialises every page.
    for t in agent.replay.data.values():
        t.fill_(0)
    agent.replay.size.fill_(agent.replay.capacity)
    parts: dict[str, list[float]] = {"act": [], "env step": [], "store": [], "updates": []}
    for _ in range(repeats):
        t = dict.fromkeys(parts, 0.0)
        for _ in range(steps):
            t0 = time.perf_counter()
            a = agent.act(obs, 10**12, env)
            t1 = time.perf_counter()
            nxt, r, _, _, info = env.step(a)
            t2 = time.perf_counter()
            agent.store(VectorStep(obs, a, r, nxt, info, env))
            t3 = time.perf_counter()
            for _ in range(config.updates_per_step):
                agent.update()
            t4 = time.perf_counter()
            obs = nxt
            t["act"] += t1 - t0
            t["env step"] += t2 - t1
            t["store"] += t3 - t2
            t["updates"] += t4 - t3
        for k, v in t.items():
            parts[k].append(v / steps)
    per_step = {k: statistics.median(v) for k, v in parts.items()}
    total = sum(per_step.values())
    bare = RadarVectorEnv(
        members * config.num_envs, config.scenario, observation=agent.observation, action_space=agent.action_space
    )
    bare.reset(seed=0)
    rng = np.random.default_rng(0)
    shape = bare.action_space.shape
    # Random dwells as in benches/bench_vec_env.py: uniform on [0, 0.5] s, or levels 0-2.
    draws = [rng.integers(0, 3, shape) if agent.observation == "per_target" else rng.uniform(0, 0.5, shape) for _ in range(16)]
    start = time.perf_counter()
    for i in range(steps):
        bare.step(draws[i % 16])
    bare_rate = members * config.num_envs * steps / (time.perf_counter() - start)
    return {
        "envs": members * config.num_envs,
        "env_steps_per_s": members * config.num_envs / total,
        "per_member_env_steps_per_s": config.num_envs / total,
        "update_ms": per_step["updates"] / config.updates_per_step * 1e3,
        **{f"{k} %": 100 * v / total for k, v in per_step.items()},
        "bare_env_steps_per_s": bare_rate,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--members", type=int, nargs="+", default=[1, 10])
    parser.add_argument("--steps", type=int, default=300, help="vector steps per timing")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--algos", nargs="+", choices=("ddpg", "dqn"), default=["ddpg", "dqn"])
    parser.add_argument(
        "--precisions", nargs="+", choices=PRECISIONS, default=["fp32"], help="bf16: where the CPU has native bf16"
    )
    args = parser.parse_args()
    print(
        "| trainer | precision | members K | envs | env-steps/s (all members) | per member | one update (ms) "
        "| act | env step | store | updates | bare env, same batch (env-steps/s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for algo in args.algos:
        for k in args.members:
            for precision in args.precisions:
                r = bench(algo, k, args.steps, args.repeats, precision)
                print(
                    f"| {algo} | {precision} | {k} | {r['envs']:.0f} | {r['env_steps_per_s']:,.0f} | "
                    f"{r['per_member_env_steps_per_s']:,.0f} | "
                    f"{r['update_ms']:.2f} | {r['act %']:.1f} % | {r['env step %']:.1f} % | {r['store %']:.1f} % | "
                    f"{r['updates %']:.1f} % | {r['bare_env_steps_per_s']:,.0f} |"
                )


if __name__ == "__main__":
    main()
