"""Beyond five track slots: EA, DA and OA on the dense scenarios, and what a slot costs against N.

    python benches/bench_dense.py [--episodes 10] [--envs 1024] [--train-steps 48000]

1. **The baselines on the dense test episodes** (``dense_10``, ``dense_20``, ``dense_20_threat``,
   ``dense_30``; docs/model.md §10): utility, tracking cost, N_miss per slot, T_init, budget and
   never-confirmed targets, mean over ``--episodes`` episodes at δ = 0.9, with the paper's Case I
   (N = 5) for reference.
2. **Cost against N**: env-steps/s of ``rollouts.collect`` (EA decided in the core, the episode
   metrics kept) at ``--envs`` envs on each scenario's own targets, and OA's decision per radar
   (``baseline_actions("oa")`` on 256 envs, after 300 slots so that the slots hold tracks).
3. **CDRL-SET against N**: the shipped seed 0's decision per radar on 256 envs of
   ``train_dense`` at N slots after 300 slots of EA (one forward pass for all of them; the best
   of five blocks of 20), and the training throughput of ``cdrl train --algo set-ddpg``
   (one seed, 16 envs, after its random warm-up: ``--train-steps`` env steps with updates) on
   ``train_dense`` with N track slots and initiation buffers (the spawn model's ~10 targets: the
   networks cost N rows per radar whatever the slots hold).

Prints markdown tables for ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import torch

import cdrl
from cdrl import agents, pretrained, rollouts, scenarios
from cdrl.agents import set_ddpg
from cdrl.baselines import all_baselines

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
        rules = all_baselines()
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


def set_agent_table(train_steps: int) -> None:
    # One torch thread, as cdrl's evaluation runs a policy (and training a single seed): at two,
    # N = 20's decision took 15-19 µs against N = 30's 7-9, the threads' handoff, not the work.
    torch.set_num_threads(1)
    policy = agents.load(pretrained.path_of("set", 0))
    print("| N | CDRL-SET decision (µs per radar) | training (env-steps/s, 1 seed, 16 envs, with updates) |")
    print("|---|---|---|")
    for n in (5, 10, 20, 30):
        wider = {"tracker": {"max_tracks": n}, "initiation": {"max_buffers": n}}
        env = cdrl.RadarVectorEnv(256, scenarios.load("train_dense", **wider), seed=0)
        obs, _ = env.reset()
        for _ in range(300):
            obs, *_ = env.step(env.baseline_actions("ea", 0.9))
        policy.act(obs, env)
        blocks = []  # the best of five blocks of 20 calls: a neighbour's burst is not the policy's cost
        for _ in range(5):
            start = time.perf_counter()
            for _ in range(20):
                policy.act(obs, env)
            blocks.append((time.perf_counter() - start) / (20 * 256) * 1e6)
        decision = min(blocks)
        with tempfile.TemporaryDirectory() as out:
            path = f"{out}/train_dense_{n}.toml"
            with open(path, "w", encoding="utf-8") as f:
                f.write(scenarios.load("train_dense", **wider).to_toml())
            warm = set_ddpg.SetDDPGConfig(scenario=path, learning_starts=16, eval_every=10**9)
            warm.total_steps = 16 + train_steps
            start = time.perf_counter()
            set_ddpg.train(warm, out + "/run", progress=False)
            rate = warm.total_steps / (time.perf_counter() - start)
        print(f"| {n} | {decision:.1f} | {rate:.0f} |", flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--envs", type=int, default=1024)
    p.add_argument("--train-steps", type=int, default=48_000)
    args = p.parse_args()
    baselines_table(args.episodes)
    print()
    cost_table(args.envs)
    print()
    set_agent_table(args.train_steps)


if __name__ == "__main__":
    main()
