"""Cost of env snapshots: ``get_state``, ``set_state`` and a pickle round trip of a
``RadarVectorEnv`` on the train scenario, mid-episode (500 slots under OA).

    python benches/bench_state.py

Prints, for num_envs = 1, 64 and 1024, the state's size and the median time of each call
over 20 repeats, beside the time of one ``step`` of the same batch for scale.
"""

from __future__ import annotations

import pickle
import time
from collections.abc import Callable

import numpy as np

import cdrl


def median_s(f: Callable[[], object], repeats: int = 20) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    print(f"{'num_envs':>8} {'bytes/env':>10} {'get_state':>11} {'set_state':>11} {'pickle rt':>11} {'one step':>11}")
    for num_envs in (1, 64, 1024):
        env = cdrl.RadarVectorEnv(num_envs, "train", seed=0)
        env.reset()
        for _ in range(500):
            env.step(env.baseline_actions("oa"))
        state = env.get_state()
        twin = cdrl.RadarVectorEnv(num_envs, "train", seed=1)
        a = env.baseline_actions("oa")
        row = [
            median_s(env.get_state),
            median_s(lambda twin=twin, state=state: twin.set_state(state)),
            median_s(lambda env=env: pickle.loads(pickle.dumps(env))),
            median_s(lambda twin=twin, a=a: twin.step(a)),
        ]
        print(f"{num_envs:>8} {len(state) / num_envs:>10.0f} " + " ".join(f"{t * 1e3:>9.3f}ms" for t in row))


if __name__ == "__main__":
    main()
