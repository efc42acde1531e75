"""Agents trained where targets cross against the shipped ones, on the crossing cases
(docs/model.md §11).

    python benches/crossing_training.py RUN_FOLDER --agent dqn [--episodes 10]

``RUN_FOLDER`` is a population trained on ``train_crossing`` (``cdrl train --algo dqn
--scenario train_crossing --seeds 0-4 --out RUN_FOLDER``); ``--agent`` names the shipped agent
of the same recipe trained with reliable association (``train``). Both populations, and OA,
run every crossing case for ``--episodes`` episodes per seed; the table gives each one's
utility IQM, the probability that a crossing-trained seed beats a shipped one (and OA) on an
episode, and N_miss, GOSPA, tracks lost and budget, means over seeds × episodes.
"""

from __future__ import annotations

import argparse

from cdrl import agents, names, statistics
from cdrl.baselines import baseline
from cdrl.evaluation import evaluate_members
from cdrl.reporting import MethodResults
from cdrl.scenarios import CROSSING_CASES, DEFAULT_TRACK_FRACTION


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run", help="population run folder trained on train_crossing")
    parser.add_argument("--agent", default="dqn", help="the shipped agent of the same recipe")
    parser.add_argument("--episodes", type=int, default=10, help="episodes per seed and case")
    args = parser.parse_args()
    trained = names.load_members(args.run, DEFAULT_TRACK_FRACTION)
    shipped = agents.load_seeds(args.agent)
    oa = baseline("oa")
    print(f"crossing-trained {args.run} (seeds {[s for s, _ in trained]}) against shipped {args.agent}, {args.episodes} episodes")
    print(
        "| case | utility IQM: crossing-trained / shipped / OA | P(crossing > shipped) | P(crossing > OA) "
        "| N_miss | GOSPA (m) | lost tracks | budget |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for case in CROSSING_CASES:
        groups = (("crossing", trained), ("shipped", shipped), ("OA", [(None, oa)]))
        runs = {
            label: MethodResults(label, case, evaluate_members([p for _, p in g], case, episodes=args.episodes, progress=False))
            for label, g in groups
        }
        c, s, o = runs["crossing"], runs["shipped"], runs["OA"]

        def pair(key: str, fmt: str, c: MethodResults = c, s: MethodResults = s) -> str:
            return f"{format(c.side(key).mean, fmt)} / {format(s.side(key).mean, fmt)}"

        p_shipped = statistics.probability_of_improvement(c.scores(), s.scores())
        p_oa = statistics.probability_of_improvement(c.scores(), o.scores())
        iqm = f"{c.utility_iqm().mean:.4g} / {s.utility_iqm().mean:.4g} / {o.utility_iqm().mean:.4g}"
        print(
            f"| {case} | {iqm} | {p_shipped:.2f} | {p_oa:.2f} | {pair('n_miss', '.3f')} | {pair('gospa_m', '.0f')} | "
            f"{pair('lost_tracks', '.2f')} | {pair('budget_fraction', '.3f')} |"
        )


if __name__ == "__main__":
    main()
