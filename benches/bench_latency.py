"""Decision latency per radar: the baselines and each shipped agent's seed 0 for one radar and
batched over 1024 radars, and each shipped agent's five seeds side by side on 20 radars (five
seeds × four episodes, one batched decision for all: what ``cdrl reproduce`` and
``tests/test_shipped_agents.py`` run each slot).

    python benches/bench_latency.py

The radars run the train scenario for 200 slots of EA first, so that tracks exist (1–5 targets);
torch on one thread, as the evaluation runs it. Medians of 5 repeats, the Python call included;
the paper reports 1.9 ms per CDRL decision and 5.4 ms per OA decision.
"""

from __future__ import annotations

import time

import numpy as np
import torch

import cdrl
from cdrl import agents, pretrained
from cdrl.baselines import BASELINES, baseline
from cdrl.policies import Policy, action_space_of, stack


def per_decision_us(num_envs: int, policy: Policy, repeats: int = 5) -> float:
    """µs per decision and radar of ``policy`` on ``num_envs`` radars."""
    env = cdrl.RadarVectorEnv(num_envs, "train", seed=3, observation=policy.observation, action_space=action_space_of(policy))
    obs, _ = env.reset(seed=3)
    for _ in range(200):
        obs, *_ = env.step(env.baseline_actions("ea"))
    calls = max(20, 20_000 // num_envs)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            policy.act(obs, env)
        times.append((time.perf_counter() - start) / calls / num_envs * 1e6)
    return float(np.median(times))


def main() -> None:
    torch.set_num_threads(1)
    print(
        "| policy | one radar (µs/decision) | 1024 radars batched (µs/decision per radar) "
        "| 5 seeds × 4 radars side by side (µs/decision) |"
    )
    print("|---|---|---|---|")
    for rule in BASELINES:
        p = baseline(rule)
        print(f"| {rule.upper()} | {per_decision_us(1, p):.2f} | {per_decision_us(1024, p):.3f} | |")
    for name, recipe in pretrained.AGENTS.items():
        seeds = [agents.load(pretrained.path_of(name, s)) for s in pretrained.seeds_of(name)]
        together = stack(seeds, 4)
        side = f"{per_decision_us(4 * len(seeds), together) * 4 * len(seeds):.1f}" if together is not None else "(no stacking)"
        print(f"| {recipe.title} | {per_decision_us(1, seeds[0]):.2f} | {per_decision_us(1024, seeds[0]):.3f} | {side} |")


if __name__ == "__main__":
    main()
