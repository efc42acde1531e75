"""Does ``torch.compile`` speed up CDRL-DDPG's update on the CPU? One seed's update timed eager,
then with the batched networks' forward pass (``agents.batched._layers_forward``: every
layer's matmul, bias and ReLU, which autograd then differentiates) compiled by inductor,
in one run:

    python benches/bench_compile.py [--updates 300]

Medians of 3 timings of ``--updates`` updates from a replay of 300 vector steps, torch on one
thread. The figures go to ``docs/benchmarks.md`` with the command.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from cdrl.agents import batched, ddpg
from cdrl.agents.population import member_seeds
from cdrl.agents.training import VectorStep
from cdrl.envs.vector import RadarVectorEnv


def ready_agent() -> ddpg.DDPG:
    """A one-seed CDRL-DDPG with 300 vector steps in its replay."""
    config = ddpg.DDPGConfig()
    seeds = [member_seeds(0)]
    agent = ddpg.DDPG(config, seeds)
    env = RadarVectorEnv(16, config.scenario, observation=agent.observation, action_space=agent.action_space)
    obs, _ = env.reset(seed=[m.env for m in seeds])
    for _ in range(300):
        a = agent.act(obs, 0, env)
        nxt, r, _, _, info = env.step(a)
        agent.store(VectorStep(obs, a, r, nxt, info, env))
        obs = nxt
    return agent


def update_ms(agent: ddpg.DDPG, updates: int) -> float:
    """Median milliseconds per update (after 20 warm-up updates, which also compile)."""
    for _ in range(20):
        agent.update()
    times = []
    for _ in range(3):
        start = time.perf_counter()
        for _ in range(updates):
            agent.update()
        times.append((time.perf_counter() - start) / updates * 1e3)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--updates", type=int, default=300)
    args = p.parse_args()
    torch.set_num_threads(1)
    eager = update_ms(ready_agent(), args.updates)
    batched._layers_forward = torch.compile(batched._layers_forward, dynamic=False)
    compiled = update_ms(ready_agent(), args.updates)
    print("| update | ms | against eager |")
    print("|---|---|---|")
    print(f"| eager | {eager:.3f} | 1.00× |")
    print(f"| forward compiled (inductor) | {compiled:.3f} | {eager / compiled:.2f}× |")


if __name__ == "__main__":
    main()
