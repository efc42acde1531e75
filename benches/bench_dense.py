"""Beyond five track slots: EA, DA and OA on the dense scenarios, and what a slot costs against N.

    python benches/bench_dense.py [--episodes 10] [--envs 1024]

1. **The baselines on the dense test episodes** (``dense_10``, ``dense_20``, ``dense_20_threat``,
   ``dense_30``; docs/model.md §10): utility, tracking cost, N_miss per slot, T_init, budget and
   never-confirmed targets, mean over ``--episodes`` episodes at δ = 0.9, with the paper's Case I
   (N = 5) for reference.
2. **Cost against N**: env-steps/s of ``rollouts.collect`` (EA decided in the core, the episode
   metrics kept) at ``--envs`` envs on each scenario's own targets, and OA's decision per radar
   (``baseline_actions("oa")`` on 256 envs, after 300 slots so that the slots hold tracks).

Prints markdown tables for ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import time

import cdrl
from cdrl import rollouts, scenarios
from cdrl.baselines import baseline

CASES = ("case1", "dense_10", "dense_20", "dense_20_threat", "dense_30")
KEYS = (
    ("utility", ".4g"),
    ("tracking_cost", ".4g"),
    ("n_miss", ".3f"),
    ("t_init_s", ".3g"),
    ("budget_fraction", ".3f"),
    ("never_confirmed", ".2g"),
)


def baselines_table(episodes: int) -> None:
    print(f"| scenario (N) | rule | {' | '.join(k for k, _ in KEYS)} |")
    print("|---" * (len(KEYS) + 2) + "|")
    for case in CASES:
        n = scenarios.load(case).max_tracks
        rules = [baseline(b) for b in ("ea", "da", "oa")]
        for r in cdrl.evaluate_members(rules, case, episodes=episodes, seed=0, record_series=False, progress=False):
            cells = " | ".join(format(r.aggregate[k], fmt) for k, fmt in KEYS)
            print(f"| {case} ({n}) | {r.policy} | {cells} |", flush=True)


def cost_table(envs: int) -> None:
    print("| scenario | N | collect, EA (env-steps/s) | OA decision (µs per radar) | tracks held (mean) |")
    print("|---|---|---|---|---|")
    for case in CASES:
        scen = scenarios.load(case)
        start = time.perf_counter()
        rollouts.collect("ea", scen, envs, 500, seed=0, record=())
        rate = envs * 500 / (time.perf_counter() - start)
        env = cdrl.RadarVectorEnv(256, scen, seed=0)
        env.reset()
        for _ in range(300):
            env.step(env.baseline_actions("ea", 0.9))
        held = float(env.tracks()["active"].sum(axis=1).mean())
        start = time.perf_counter()
        for _ in range(20):
            env.baseline_actions("oa", 0.9)
        oa = (time.perf_counter() - start) / (20 * 256) * 1e6
        print(f"| {case} | {scen.max_tracks} | {rate / 1e6:.2f} M | {oa:.1f} | {held:.1f} |", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--envs", type=int, default=1024)
    args = p.parse_args()
    baselines_table(args.episodes)
    print()
    cost_table(args.envs)


if __name__ == "__main__":
    main()
