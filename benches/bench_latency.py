"""Decision latency of each policy per radar: one radar, and batched over 1024 radars.

    python benches/bench_latency.py

The radars run the train scenario for 200 slots first, so that tracks exist (1–5 targets).
Medians of 5 repeats; the paper reports 1.9 ms per CDRL decision and 5.4 ms per OA decision.
"""

from __future__ import annotations

import time

import numpy as np

import cdrl
from cdrl.baselines import BASELINES, baseline


def per_decision_us(num_envs: int, rule: str, repeats: int = 5) -> float:
    env = cdrl.RadarVectorEnv(num_envs, "train", seed=3)
    env.reset(seed=3)
    for _ in range(200):
        env.step(env.baseline_actions("ea"))
    policy = baseline(rule)
    obs = np.zeros((num_envs, 11))
    calls = max(20, 20_000 // num_envs)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            policy.act(obs, env)
        times.append((time.perf_counter() - start) / calls / num_envs * 1e6)
    return float(np.median(times))


def main() -> None:
    print("| policy | one radar (µs/decision) | 1024 radars batched (µs/decision per radar) |")
    print("|---|---|---|")
    for rule in BASELINES:
        print(f"| {rule.upper()} | {per_decision_us(1, rule):.2f} | {per_decision_us(1024, rule):.3f} |")


if __name__ == "__main__":
    main()
