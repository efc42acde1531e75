"""Env-steps/s of the Python envs with random dwell actions (train scenario).

    python benches/bench_vec_env.py            # or: make bench

Prints, for num_envs = 1, 64, 1024 and 4096: ``RadarVectorEnv.step`` (binding and gymnasium
layer included), ``gymnasium.vector.SyncVectorEnv`` over ``RadarEnv`` (one Python call per
env), and the Rust figure of ``cargo bench`` (read from criterion's results in ``target/``,
if that bench has been run), so the binding overhead is visible; then the pure-numpy reference
(one env) and the native env's speed-up over it at 1 and 1024 envs. Medians of 5 repeats.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import cdrl

SIZES = (1, 64, 1024, 4096)
CRITERION = Path(__file__).resolve().parents[1] / "target" / "criterion" / "vec_env_step_train"


def steps_per_second(step, actions: list[np.ndarray], num_envs: int, min_time: float = 0.5) -> float:
    """Median env-steps/s over 5 repeats of at least ``min_time`` seconds each."""
    rates = []
    for _ in range(5):
        n, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < min_time:
            step(actions[n % len(actions)])
            n += 1
        rates.append(n * num_envs / elapsed)
    return float(np.median(rates))


def rust_rate(num_envs: int) -> float | None:
    path = CRITERION / f"M={num_envs}" / "new" / "estimates.json"
    if not path.exists():
        return None
    median_ns = json.loads(path.read_text())["median"]["point_estimate"]
    return num_envs / (median_ns * 1e-9)


def main() -> None:
    rng = np.random.default_rng(0)
    header = ["num_envs", "RadarVectorEnv", "SyncVectorEnv(RadarEnv)", "Rust VecEnv (cargo bench)", "Python / Rust"]
    print("env-steps/s, train scenario, random dwell actions")
    print("| " + " | ".join(header) + " |")
    print("|---|---|---|---|---|")
    native_rates: dict[int, float] = {}
    for m in SIZES:
        actions = [rng.uniform(0.0, 0.5, size=(m, 5)) for _ in range(16)]
        env = cdrl.RadarVectorEnv(m, "train", seed=1)
        env.reset(seed=1)
        native = steps_per_second(env.step, actions, m)
        native_rates[m] = native
        sync_envs = min(m, 64)  # a Python loop over 4096 envs is too slow to be worth timing
        sync = gym.vector.SyncVectorEnv([lambda: cdrl.RadarEnv("train") for _ in range(sync_envs)])
        sync.reset(seed=1)
        sync_rate = steps_per_second(sync.step, [a[:sync_envs].astype(np.float32) for a in actions], sync_envs, 0.3)
        rust = rust_rate(m)
        ratio = f"{native / rust:.2f}" if rust else "n/a"
        rust_text = f"{rust:,.0f}" if rust else "run `cargo bench` first"
        sync_note = "" if sync_envs == m else f" ({sync_envs} envs)"
        print(f"| {m} | {native:,.0f} | {sync_rate:,.0f}{sync_note} | {rust_text} | {ratio} |")
    reference_comparison(native_rates)


def reference_comparison(native: dict[int, float]) -> None:
    """The numpy reference (one env) against the native env at 1 and 1024 envs, same run."""
    from cdrl.reference import ReferenceRadarEnv

    rng = np.random.default_rng(0)
    ref = ReferenceRadarEnv("train", seed=1)
    ref.reset(seed=1)
    actions = [rng.uniform(0.0, 0.5, size=5) for _ in range(16)]

    def step(a: np.ndarray) -> None:
        if ref.step(a)[3]:
            ref.reset()

    rate = steps_per_second(step, actions, 1, 0.5)
    print(f"\nnumpy reference (cdrl.reference, one env): {rate:,.0f} env-steps/s")
    for m in (1, 1024):
        print(f"RadarVectorEnv at num_envs = {m}: {native[m] / rate:,.0f}× the reference")


if __name__ == "__main__":
    main()
