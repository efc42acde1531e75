"""The ``cdrl`` command line: evaluate policies, sweep δ, compare the baselines, plot results.

cdrl compare [--episodes 10 --out results]      EA, DA, OA on every scenario file: table + figures
cdrl evaluate --policy ea --scenario case1      one policy, one scenario, saved and summarised
cdrl sweep --scenario case1                     EA, DA, OA for δ = 0.1 … 0.9
cdrl plot RESULT_DIR                            figures of saved results
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from cdrl import scenarios
from cdrl.baselines import BASELINES, baseline
from cdrl.evaluation import EvaluationResult, SweepResult, evaluate, sweep
from cdrl.plots import plot_comparison, plot_result, plot_sweep
from cdrl.policies import Policy

CASES = ("case1", "case2", "case3_slow", "case3_fast", "case4", "train")
CASE_TITLES = {
    "case1": "Case I",
    "case2": "Case II",
    "case3_slow": "Case III (slow)",
    "case3_fast": "Case III (fast)",
    "case4": "Case IV",
    "train": "train",
}
SUMMARY_ROWS = (
    ("utility", "utility per slot", ".4g"),
    ("tracking_cost", "Σ w·c per slot (m²)", ".4g"),
    ("n_miss", "N_miss per slot", ".3f"),
    ("budget_fraction", "budget fraction", ".4f"),
    ("t_init_s", "T_init (s)", ".3g"),
    ("never_confirmed", "never confirmed", ".2g"),
)


def load_policy(spec: str, track_fraction: float) -> Policy:
    """A policy from its command-line name: a baseline (``ea``, ``da``, ``oa``), ``ddpg`` or
    ``dqn`` (the shipped agents), or a checkpoint path."""
    from cdrl import agents, pretrained

    if spec.lower() in BASELINES:
        return baseline(spec, track_fraction)
    if spec.lower() in pretrained.AGENTS:
        return agents.load(pretrained.path_of(spec.lower()))
    if Path(spec).exists():
        return agents.load(spec)
    raise SystemExit(f"error: unknown policy {spec!r}: expected one of {', '.join(BASELINES)}, ddpg, dqn or a checkpoint path")


def summary_table(results: Sequence[EvaluationResult]) -> str:
    """A markdown table of each result's aggregates (rows: metrics, columns: results)."""
    head = "| metric | " + " | ".join(f"{r.policy} on {r.scenario}" for r in results) + " |"
    lines = [head, "|---" * (len(results) + 1) + "|"]
    for key, label, fmt in SUMMARY_ROWS:
        lines.append(f"| {label} | " + " | ".join(format(r.aggregate[key], fmt) for r in results) + " |")
    lines.append("| decision latency (µs/radar) | " + " | ".join(f"{r.decision_latency_us:.3g}" for r in results) + " |")
    return "\n".join(lines)


def metric_cell(key: str, fmt: str) -> Callable[[EvaluationResult], str]:
    """A table cell showing aggregate ``key`` as mean ± 95 % half-width."""
    return lambda r: format(r.aggregate[key], fmt)


def comparison_table(results: dict[tuple[str, str], EvaluationResult], cell: Callable[[EvaluationResult], str]) -> str:
    """Methods × cases table, one ``cell(result)`` per method and case."""
    cases = [c for c in CASES if any(k[1] == c for k in results)]
    methods = sorted({k[0] for k in results}, key=lambda m: ["EA", "DA", "OA"].index(m) if m in ("EA", "DA", "OA") else 9)
    lines = ["| method | " + " | ".join(CASE_TITLES[c] for c in cases) + " |", "|---" * (len(cases) + 1) + "|"]
    for m in methods:
        cells = [cell(results[(m, c)]) if (m, c) in results else "–" for c in cases]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    return {"time": {"episode_slots": args.slots}} if args.slots else {}


def cmd_evaluate(args: argparse.Namespace) -> None:
    policy = load_policy(args.policy, args.track_fraction)
    result = evaluate(policy, args.scenario, episodes=args.episodes, seed=args.seed, num_envs=args.num_envs, **_overrides(args))
    out = result.save(args.out / f"{result.scenario}_{result.policy}")
    print(summary_table([result]))
    print(f"\nsaved to {out} (plot it with `cdrl plot {out}`)")


def cmd_sweep(args: argparse.Namespace) -> None:
    fractions = tuple(round(0.1 * k, 1) for k in range(1, 10))
    result = sweep(args.scenario, fractions, episodes=args.episodes, seed=args.seed, **_overrides(args))
    path = result.save(args.out / f"sweep_{result.scenario}.json")
    print("| δ | " + " | ".join(f"{rule} utility" for rule in result.metrics) + " |")
    print("|---" * (len(result.metrics) + 1) + "|")
    for k, f in enumerate(result.fractions):
        print(f"| {f:.1f} | " + " | ".join(f"{m['utility'][k][0]:.4g}" for m in result.metrics.values()) + " |")
    print(f"\nsaved to {path}; figure: {plot_sweep(result, path.with_suffix('.png'))}")


def cmd_compare(args: argparse.Namespace) -> None:
    results: dict[tuple[str, str], EvaluationResult] = {}
    for case in args.cases:
        for rule in ("ea", "da", "oa"):
            r = evaluate(baseline(rule, args.track_fraction), case, episodes=args.episodes, seed=args.seed, **_overrides(args))
            r.save(args.out / "runs" / f"{case}_{r.policy}")
            results[(r.policy, case)] = r
        per_case = [results[(p, case)] for p in ("EA", "DA", "OA")]
        for r in per_case:
            plot_result(r, args.out / "figures")
        plot_comparison(per_case, args.out / "figures" / f"{case}_comparison.png")
    intro = (
        f"{args.episodes} episodes per cell (episode 0 is the frozen case episode), seed {args.seed}, "
        f"track fraction δ = {args.track_fraction}; mean ± 95 % confidence half-width over episodes."
    )
    sections = [f"# Baselines on the scenario files\n\n{intro}\n"]
    for key, label, fmt in SUMMARY_ROWS:
        table = comparison_table(results, metric_cell(key, fmt))
        sections.append(f"## {label}\n\n{table}\n")
    sections.append(
        "## decision latency (µs per radar per slot, batched over episodes)\n\n"
        + comparison_table(results, lambda r: f"{r.decision_latency_us:.3g}")
        + "\n"
    )
    if args.sweep_episodes > 0:
        sw = sweep("case1", episodes=args.sweep_episodes, seed=args.seed, **_overrides(args))
        sw.save(args.out / "sweep_case1.json")
        plot_sweep(sw, args.out / "figures" / "case1_sweep.png")
        sections.append("The δ sweep on Case I is in `figures/case1_sweep.png` (`sweep_case1.json`).\n")
    table = "\n".join(sections)
    (args.out / "comparison.md").write_text(table)
    summary = [
        {
            "method": m,
            "case": c,
            **{k: r.aggregate[k].as_dict() for k, _, _ in SUMMARY_ROWS},
            "decision_latency_us": r.decision_latency_us,
        }
        for (m, c), r in results.items()
    ]
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(table)
    print(f"written to {args.out}/comparison.md, {args.out}/summary.json and {args.out}/figures/")


def cmd_train(args: argparse.Namespace) -> None:
    from cdrl.agents import ddpg, dqn, sb3

    if args.algo in sb3.ALGOS:
        path = sb3.train(args.algo, args.scenario, args.steps or 100_000, args.seed, args.out, progress=True)
    else:
        module = {"ddpg": ddpg, "dqn": dqn}[args.algo]
        config = module.DDPGConfig() if args.algo == "ddpg" else module.DQNConfig()
        config.scenario, config.seed, config.tensorboard = args.scenario, args.seed, args.tensorboard
        if args.steps:
            config.total_steps = args.steps
        if args.num_envs:
            config.num_envs = args.num_envs
        path = module.train(config, args.out, resume=args.resume)
    print(f"checkpoint: {path}\nevaluate it with `cdrl evaluate --policy {path}`; learning curves: `cdrl plot {args.out}`")


def cmd_plot(args: argparse.Namespace) -> None:
    root: Path = args.result_dir
    written: list[Path] = []
    if (root / "log.csv").exists():
        from cdrl.agents.logging import read_log
        from cdrl.plots import plot_learning_curves

        written.append(
            plot_learning_curves(read_log(root / "log.csv"), root / "learning_curves.png", f"{root.name}: learning curves")
        )
    elif (root / "result.json").exists():
        written += plot_result(EvaluationResult.load(root), root)
    elif root.suffix == ".json" and root.exists():
        written.append(plot_sweep(SweepResult.load(root), root.with_suffix(".png")))
    else:
        found = sorted(p.parent for p in root.rglob("result.json"))
        if not found:
            raise SystemExit(f"error: no cdrl result under {root}")
        by_case: dict[str, list[EvaluationResult]] = {}
        for d in found:
            r = EvaluationResult.load(d)
            written += plot_result(r, root / "figures")
            by_case.setdefault(r.scenario, []).append(r)
        for case, rs in by_case.items():
            if len(rs) > 1:
                written.append(plot_comparison(rs, root / "figures" / f"{case}_comparison.png"))
    print("\n".join(str(p) for p in written))


def cmd_reproduce(args: argparse.Namespace) -> None:
    from cdrl.reproduce import reproduce

    reproduce(
        args.out, episodes=args.episodes, seed=args.seed, train=args.train, sweep_episodes=args.sweep_episodes, slots=args.slots
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cdrl", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    def common(p: argparse.ArgumentParser, episodes: int) -> None:
        p.add_argument("--episodes", type=int, default=episodes, help=f"episodes per evaluation (default {episodes})")
        p.add_argument("--seed", type=int, default=0, help="base seed: episode k uses random stream (seed, k)")
        p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results/)")
        p.add_argument("--slots", type=int, default=None, help="episode length override (default: the scenario's)")

    p = sub.add_parser("evaluate", help="evaluate one policy on one scenario and save the result")
    p.add_argument("--policy", required=True, help="ea, da or oa")
    p.add_argument("--scenario", default="case1", help=f"one of {', '.join(scenarios.NAMES)} or a .toml path")
    p.add_argument("--track-fraction", type=float, default=0.9, help="baselines' tracking budget δ (fraction of T0)")
    p.add_argument("--num-envs", type=int, default=None, help="episodes run in parallel (default: all, up to 64)")
    common(p, 10)
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("sweep", help="EA, DA and OA for track fractions 0.1 … 0.9")
    p.add_argument("--scenario", default="case1")
    common(p, 5)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("compare", help="EA, DA and OA on every scenario file: tables and figures")
    p.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES, metavar="CASE", help="scenarios (default: all six)")
    p.add_argument("--track-fraction", type=float, default=0.9)
    p.add_argument("--sweep-episodes", type=int, default=3, help="episodes per δ of the Case I sweep (0: skip it)")
    common(p, 10)
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("train", help="train CDRL-DDPG, CDRL-DQL or an SB3 algorithm")
    p.add_argument("--algo", required=True, choices=["ddpg", "dqn", "sb3-td3", "sb3-sac", "sb3-ddpg"])
    p.add_argument("--scenario", default="train")
    p.add_argument("--steps", type=int, default=None, help="env steps (default: the algorithm's config)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--num-envs", type=int, default=None)
    p.add_argument("--out", type=Path, required=True, help="run folder, e.g. runs/ddpg")
    p.add_argument("--resume", type=Path, default=None, help="checkpoint to continue from")
    p.add_argument("--tensorboard", action="store_true", help="also write TensorBoard scalars")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("reproduce", help="the paper's comparison: CDRL-DDPG, CDRL-DQL, EA, DA, OA on Cases I-IV")
    p.add_argument("--train", action="store_true", help="retrain both agents first (runs/ddpg, runs/dqn)")
    p.add_argument("--sweep-episodes", type=int, default=3)
    common(p, 10)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("plot", help="draw the figures of a saved result, sweep, results folder or training run")
    p.add_argument("result_dir", type=Path)
    p.set_defaults(func=cmd_plot)
    return parser


def main(argv: Sequence[str] | None = None) -> None:
    args = build_parser().parse_args(argv)
    args.func(args)


if __name__ == "__main__":
    main()
