"""Evaluation of the shipped rows: one run per member against the members side by side.

    python benches/bench_evaluation.py [--episodes 10] [--slots 10000] [--cases case1,case2]
    python benches/bench_evaluation.py --cases case1 --infos   # every step output against the selection

For each case file, the five shipped seeds of each learned agent and EA, DA and OA, each for
``--episodes`` episodes of ``--slots`` slots, measured two ways in one process:

* **one run per member** — ``cdrl.evaluate`` once per seed and baseline, as ``cdrl reproduce``
  ran them before ``evaluate_members`` (18 runs a case, each its own vector env and loop);
* **side by side** — ``cdrl.evaluate_members`` once per learned agent and once for the three
  baselines (4 runs a case: one vector env of members × episodes radars and one batched decision
  per slot for all members).

Both record episode 0's series, as ``cdrl reproduce`` does, and give the same per-episode numbers
(to the rounding of a batched matmul: ``tests/test_evaluation.py``). Prints a markdown table of
seconds per case and the ratio.
"""

from __future__ import annotations

import argparse
import time

import cdrl
from cdrl import agents, pretrained, scenarios
from cdrl.baselines import all_baselines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--slots", type=int, default=10_000)
    p.add_argument("--cases", default="case1,case3_slow")
    p.add_argument(
        "--infos",
        action="store_true",
        help="instead: side by side with the env filling every step output against the infos the evaluation reads",
    )
    args = p.parse_args()
    if args.infos:
        compare_infos(args)
        return
    methods = [[agents.load(pretrained.path_of(name, s)) for s in pretrained.seeds_of(name)] for name in pretrained.AGENTS]
    methods.append(all_baselines())
    kw = {"episodes": args.episodes, "seed": 0, "progress": False}
    print(f"{args.episodes} episodes of {args.slots} slots per member; seconds per case")
    print("| case | one run per member | side by side | ratio |")
    print("|---|---|---|---|")
    for case in args.cases.split(","):
        scen = scenarios.load(case, time={"episode_slots": args.slots})
        start = time.perf_counter()
        for members in methods:
            for policy in members:
                cdrl.evaluate(policy, scen, **kw)
        alone = time.perf_counter() - start
        start = time.perf_counter()
        for members in methods:
            cdrl.evaluate_members(members, scen, **kw)
        together = time.perf_counter() - start
        print(f"| {case} | {alone:.1f} | {together:.1f} | {alone / together:.1f}× |")


def compare_infos(args: argparse.Namespace) -> None:
    """Side by side, twice each, interleaved: every step output filled, then only
    ``runner.EVALUATION_INFOS`` (what the evaluation does)."""
    from cdrl.evaluation import runner

    selected = runner.EVALUATION_INFOS
    methods = [[agents.load(pretrained.path_of(name, s)) for s in pretrained.seeds_of(name)] for name in pretrained.AGENTS]
    methods.append(all_baselines())
    print("| case | every output (s) | the evaluation's infos (s) |")
    print("|---|---|---|")
    for case in args.cases.split(","):
        scen = scenarios.load(case, time={"episode_slots": args.slots})
        times: dict[object, list[float]] = {None: [], selected: []}
        for _ in range(2):
            for infos in times:
                runner.EVALUATION_INFOS = infos  # type: ignore[assignment]
                start = time.perf_counter()
                for members in methods:
                    cdrl.evaluate_members(members, scen, episodes=args.episodes, seed=0, progress=False)
                times[infos].append(time.perf_counter() - start)
        runner.EVALUATION_INFOS = selected
        every, chosen = (", ".join(f"{t:.1f}" for t in v) for v in times.values())
        print(f"| {case} | {every} | {chosen} |")


if __name__ == "__main__":
    main()
