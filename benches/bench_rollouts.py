"""Rollout generation: ``cdrl.rollouts.collect`` against the Python loop it replaces, and the
dataset writers against collection.

    python benches/bench_rollouts.py          # after `cargo bench --bench radar vec_env_baseline`

On the train scenario at 1024 envs, for EA, DA and OA (δ = 0.9): env-steps/s of
``collect`` with the built-in policy (the whole loop in Rust, one call, every output), of the
same keeping the episode metrics only (``record=()``: the core fills the outputs those need),
of ``collect`` with the
same baseline as a Python ``Policy`` object (a Python loop of ``RadarVectorEnv.step`` that keeps
every output, as a rollout must), of that loop discarding its outputs (the floor of any Python
loop), and of the Rust ``VecEnv`` + baseline bench (criterion's
``vec_env_baseline_step_train``, read from ``target/`` if it has been run); medians of 3 runs of
1000 slots (OA: 200). Then Parquet and Minari writing of 256 OA episodes of the train scenario's 2000 slots,
as env-steps/s of collection plus writing against collection alone.
"""

from __future__ import annotations

import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

import cdrl
from cdrl import datasets, rollouts

CRITERION = Path(__file__).resolve().parents[1] / "target" / "criterion" / "vec_env_baseline_step_train"
M = 1024


def rust_rate(rule: str) -> float | None:
    path = CRITERION / rule / "new" / "estimates.json"
    if not path.exists():
        return None
    return M / (json.loads(path.read_text())["median"]["point_estimate"] * 1e-9)


def median_rate(run, slots: int, repeats: int = 3, num_envs: int = M) -> float:  # type: ignore[no-untyped-def]
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        run(slots)
        rates.append(slots * num_envs / (time.perf_counter() - start))
    return float(np.median(rates))


class InPython:
    """The baseline as a plain Policy object, which the rollout code runs in its Python loop."""

    observation = "ddpg"

    def __init__(self, rule: str) -> None:
        self.rule, self.name = rule, rule

    def act(self, observations: np.ndarray, env: cdrl.RadarVectorEnv) -> np.ndarray:
        return env.baseline_actions(self.rule, 0.9)


def bare_loop(rule: str, slots: int) -> None:
    env = cdrl.RadarVectorEnv(M, "train", seed=0)
    env.reset()
    for _ in range(slots):
        env.step(env.baseline_actions(rule, 0.9))


def main() -> None:
    head = ("policy", "collect", "episodes", "Python loop", "bare loop", "Rust bench", "vs loop", "vs Rust")
    print("{:>6} {:>11} {:>11} {:>11} {:>11} {:>11} {:>8} {:>8}".format(*head))
    for rule, slots in (("ea", 1000), ("da", 1000), ("oa", 200)):
        fast = median_rate(lambda s, rule=rule: rollouts.collect(rule, "train", M, s, seed=0), slots)
        # record=(): the episode metrics only; the core fills the eight outputs they need.
        lean = median_rate(lambda s, rule=rule: rollouts.collect(rule, "train", M, s, seed=0, record=()), slots)
        loop = median_rate(lambda s, rule=rule: rollouts.collect(InPython(rule), "train", M, s, seed=0), slots)
        bare = median_rate(lambda s, rule=rule: bare_loop(rule, s), slots)
        rust = rust_rate(rule)
        rates = [f"{r / 1e6:.2f} M" if r else "-" for r in (fast, lean, loop, bare, rust)]
        ratios = [f"{fast / loop:.2f}", f"{fast / rust:.2f}" if rust else "-"]
        print("{:>6} {:>11} {:>11} {:>11} {:>11} {:>11} {:>8} {:>8}".format(rule, *rates, *ratios))

    # Where the Python loop's per-slot overhead is not hidden behind a large batch.
    print("\nAt 16 envs (2000 slots):")
    for rule in ("ea", "oa"):
        fast = median_rate(lambda s, rule=rule: rollouts.collect(rule, "train", 16, s, seed=0), 2000, num_envs=16)
        loop = median_rate(lambda s, rule=rule: rollouts.collect(InPython(rule), "train", 16, s, seed=0), 2000, num_envs=16)
        print(f"{rule:>6} collect {fast / 1e3:.0f} k, Python loop {loop / 1e3:.0f} k env-steps/s: {fast / loop:.1f}x")

    # Writers at the train scenario's own episode length: Minari's cost is per episode.
    episodes, length = 256, cdrl.scenarios.load("train").episode_slots
    steps = episodes * length
    start = time.perf_counter()
    rollouts.collect("oa", "train", episodes, length, seed=0)
    collect_rate = steps / (time.perf_counter() - start)
    print(f"\nOA, {episodes} episodes of {length} slots: collection alone {collect_rate / 1e3:.0f} k env-steps/s")
    for fmt in ("parquet", "minari"):
        with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.perf_counter()
            datasets.write_dataset(Path(tmp) / "d", "oa", "train", episodes, episodes, seed=0, format=fmt, progress=False)
            rate = steps / (time.perf_counter() - start)
        print(f"  collection + {fmt:<8} {rate / 1e3:>6.0f} k env-steps/s ({rate / collect_rate:.0%} of collection)")


if __name__ == "__main__":
    main()
