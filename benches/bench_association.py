"""What dwells with origin uncertainty cost (docs/model.md §11): env-steps/s of
``RadarVectorEnv.step`` with ``association.rule`` = truth, gnn and jpda on the crossing
episodes and on Case I, under DA's dwell times (every track dwelled on every slot, so every
slot associates), all in one run.

    python benches/bench_association.py [--envs 1024] [--threads N]
    python benches/bench_association.py --paper-env    # one number: Case I as shipped

The truth rows of the crossing episodes keep GOSPA scored (``association.score``), so the
three rules differ by the association alone; Case I's truth row is the paper's env as it runs
today (nothing scored). Medians of 5 repeats of at least 0.5 s; the rules alternate within each
repeat so that a host's drift falls on all of them alike.

``--paper-env`` prints one figure, the env-steps/s of Case I under DA with only ``utility``
recorded (990 slots in, then 3000 steps timed), the same under any build of cdrl that has
``RadarVectorEnv(infos=...)``: run it with one build's package first on ``PYTHONPATH`` and then
the other's, in turn, to compare two builds on the paper's env.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cdrl
from cdrl import baselines, scenarios

RULES = ("truth", "gnn", "jpda")


def _env(case: str, rule: str, envs: int, threads: int | None) -> tuple[cdrl.RadarVectorEnv, np.ndarray]:
    """An env of ``case`` under ``rule`` stepped into its episode (slot 1000: the crossing
    targets meet there), and the DA action it holds from then on."""
    name = f"{case}_gnn" if case in scenarios.CROSSINGS else case
    overrides: dict[str, object] = {"association.rule": rule}
    if case != "case1":
        overrides["association.score"] = True
    da = baselines.all_baselines()[1]
    env = cdrl.RadarVectorEnv(envs, scenarios.load(name, **overrides), seed=3, num_threads=threads)
    obs, _ = env.reset(seed=3)
    for _ in range(990):
        obs, *_ = env.step(da.act(obs, env))
    return env, da.act(obs, env)


def paper_env(envs: int) -> float:
    """Case I's env-steps/s under DA as shipped, only ``utility`` recorded."""
    da = baselines.all_baselines()[1]
    env = cdrl.RadarVectorEnv(envs, scenarios.load("case1"), seed=3, infos=("utility",))
    obs, _ = env.reset(seed=3)
    for _ in range(990):
        obs, *_ = env.step(da.act(obs, env))
    action = da.act(obs, env)
    start = time.perf_counter()
    for _ in range(3000):
        env.step(action)
    return 3000 * envs / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", type=int, default=1024, help="envs per vector step")
    parser.add_argument("--threads", type=int, default=None, help="core threads (default: all cores)")
    parser.add_argument("--paper-env", action="store_true", help="print Case I's env-steps/s as shipped and stop")
    args = parser.parse_args()
    if args.paper_env:
        print(f"{paper_env(args.envs):.0f}")
        return
    cases = ("case1", *scenarios.CROSSINGS)
    print(f"env-steps/s, {args.envs} envs, DA dwell times held from slot 990 (medians of 5)")
    print("| case | " + " | ".join(RULES) + " | gnn / truth | jpda / truth |")
    print("|---" * (len(RULES) + 3) + "|")
    for case in cases:
        envs = {rule: _env(case, rule, args.envs, args.threads) for rule in RULES}
        rates: dict[str, list[float]] = {rule: [] for rule in RULES}
        for _ in range(5):
            for rule, (env, action) in envs.items():
                n, start = 0, time.perf_counter()
                while (elapsed := time.perf_counter() - start) < 0.5:
                    env.step(action)
                    n += 1
                rates[rule].append(n * args.envs / elapsed)
        med = {rule: float(np.median(r)) for rule, r in rates.items()}
        cells = " | ".join(f"{med[r]:,.0f}" for r in RULES)
        print(f"| {case} | {cells} | {med['gnn'] / med['truth']:.2f} | {med['jpda'] / med['truth']:.2f} |")


if __name__ == "__main__":
    main()
