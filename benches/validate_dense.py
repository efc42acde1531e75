"""Validation of agents for any number of track slots at slot counts they were not trained at.

    python benches/validate_dense.py RUN [RUN ...] [--on 20 30 train] [--episodes 8]

Each RUN is a population folder (``seed_*/checkpoint.pt``, e.g. ``runs/set`` from ``cdrl train
--algo set-ddpg --seeds 0-4``) or a shipped agent's name (``set``). Every seed and EA, DA, OA run
the same fresh episodes of each ``--on`` scenario — a number N is ``scenarios.dense_training(N)``,
the dense training scenario's spawn model at N track slots; a name is a training scenario (the
paper's sparse ``train``) — never a frozen test episode, on the evaluation streams of seed
20 000, which training never uses. Prints, per N, the utility IQM over seeds × episodes with its
95 % interval, every seed's mean and the probability of improvement over DA and OA
(docs/training.md, "CDRL-SET").
"""

from __future__ import annotations

import argparse

import numpy as np

from cdrl import agents, scenarios
from cdrl.baselines import BASELINE_NAMES, all_baselines
from cdrl.evaluation import evaluate_members
from cdrl.reporting import MethodResults, prob_improvement

SEED = 20_000


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="population folders or shipped agent names")
    p.add_argument("--on", nargs="+", default=["20", "30"], help="track-slot counts N, or training scenario names")
    p.add_argument("--episodes", type=int, default=8)
    args = p.parse_args()
    if tests := [on for on in args.on if not on.isdigit() and not on.startswith("train")]:
        p.error(f"validation runs on training scenarios, never on the test cases: {', '.join(tests)}")
    for on in args.on:
        scen = scenarios.dense_training(int(on)) if on.isdigit() else scenarios.load(on)
        n = f"{scen.max_tracks} ({on})"
        names = BASELINE_NAMES
        rules = evaluate_members(all_baselines(), scen, episodes=args.episodes, seed=SEED, record_series=False, progress=False)
        base = {name: MethodResults(name, f"N={n}", [r], None) for name, r in zip(names, rules, strict=True)}
        print(f"N = {n}: " + ", ".join(f"{k} {m.utility_iqm().mean:.4g}" for k, m in base.items()))
        for run in args.runs:
            seeds = agents.load_seeds(run)
            runs = evaluate_members(
                [q for _, q in seeds], scen, episodes=args.episodes, seed=SEED, record_series=False, progress=False
            )
            ours = MethodResults(run, f"N={n}", runs, [s for s, _ in seeds])
            per_seed = np.round([r.per_episode["utility"].mean() for r in runs], -2)
            print(
                f"  {run}: IQM {ours.utility_iqm()}, seeds {per_seed.tolist()}, "
                f"P(> DA) {prob_improvement(ours, base['DA']):.2f}, P(> OA) {prob_improvement(ours, base['OA']):.2f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
