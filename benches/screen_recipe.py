"""Screen a candidate recipe against another on held-out episodes of the training scenarios.

A recipe change is chosen on the training scenarios only (the cases are the test): this
evaluates populations (run folders of ``cdrl train --seeds``) on held-out episodes of
``train`` and ``train_long`` (seed 20 000, which no training env uses) and prints, per
scenario, each population's utility IQM with its 95 % interval, the side metrics, every seed's
mean utility and the worst one, and P(candidate > reference) — the numbers
docs/training.md's screens are read from. Run from the repository root, e.g.::

    python benches/screen_recipe.py --reference runs/dqn-0-4 runs/dqn-5-9 \\
        --candidate runs/new-0-4 runs/new-5-9 --episodes 192

Several folders on one side are pooled into one population (seeds 0-4 and 5-9 as ten seeds).
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from cdrl import agents, scenarios
from cdrl.evaluation import evaluate_members
from cdrl.names import is_test_scenario
from cdrl.reporting import MethodResults, prob_improvement

SEED = 20_000
SIDE = ("budget_fraction", "n_miss", "never_confirmed", "t_init_s")


def population(folders: list[str]) -> list[tuple[int, object]]:
    """Every seed of the run folders (or shipped agents, by name: ``set``), pooled; a seed found
    twice is an error."""
    members = [m for f in folders for m in agents.load_seeds(f)]
    seeds = [s for s, _ in members]
    if len(set(seeds)) != len(seeds):
        raise SystemExit(f"a seed appears twice among {', '.join(map(str, folders))}: {sorted(seeds)}")
    return members


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--reference", nargs="+", required=True, help="run folders or a shipped agent (its name)")
    p.add_argument("--candidate", nargs="+", required=True, help="run folders or a shipped agent (its name)")
    p.add_argument("--on", nargs="+", default=["train", "train_long"], help="training scenarios (never a case)")
    p.add_argument("--episodes", type=int, default=192, help="held-out episodes per seed and scenario")
    args = p.parse_args()
    if tests := [s for s in args.on if is_test_scenario(s)]:
        p.error(f"a screen runs on training scenarios, never on the test cases: {', '.join(tests)}")
    sides = {"reference": population(args.reference), "candidate": population(args.candidate)}
    for name in args.on:
        scen = scenarios.load(name)
        table: dict[str, MethodResults] = {}
        for side, members in sides.items():
            policies = [q for _, q in members]
            runs = evaluate_members(policies, scen, episodes=args.episodes, seed=SEED, record_series=False, progress=False)
            table[side] = MethodResults(side, name, runs, [s for s, _ in members])
        print(f"\n{name}: {args.episodes} held-out episodes per seed (seed {SEED})")
        print("| population | utility IQM [95 %] | " + " | ".join(SIDE) + " | seeds' mean utility | worst seed |")
        print("|---|---|" + "---|" * len(SIDE) + "---|---|")
        for side, r in table.items():
            iqm = r.utility_iqm()
            per_seed = r.scores().mean(axis=1)
            sides_shown = " | ".join(f"{r.side(k).mean:.4g}" for k in SIDE)
            seeds = ", ".join(f"{s}: {u:.0f}" for s, u in zip(r.seeds or [], per_seed, strict=True))
            print(f"| {side} | {iqm.mean:.4g} [{iqm.low:.4g}, {iqm.high:.4g}] | {sides_shown} | {seeds} | {per_seed.min():.0f} |")
        print(f"P(candidate > reference) = {prob_improvement(table['candidate'], table['reference']):.3f}")
        sys.stdout.flush()


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
