"""The ``cdrl`` command line: train, evaluate, reproduce, sweep, compare, plot.

Commands:

    cdrl reproduce [--seeds K] [--train]            the paper's comparison, across seeds (results/)
    cdrl train --algo ddpg --seeds 0-4 --out DIR    K seeds as one population (--ray: Ray Tune trials; any cdrl trainer)
    cdrl tune --algo ddpg --space S.toml --out DIR  hyperparameter search on Ray Tune
    cdrl check-recipe dqn --seeds 5-9 --out DIR     fresh seeds of a shipped recipe against the shipped ones
    cdrl evaluate --policy ddpg --scenario case1    a policy (every seed of it), saved and summarised
    cdrl compare [--episodes 10 --out results]      EA, DA, OA on every scenario file: table + figures
    cdrl sweep --scenario case1                     EA, DA, OA for δ = 0.1 … 0.9
    cdrl plot RESULT_DIR                            figures of saved results or training runs
    cdrl rollouts --policy oa --episodes N --out D  a rollout dataset (Parquet or Minari)
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cdrl import files, names, pretrained, scenarios
from cdrl.arguments import add_arguments, arg, outputs
from cdrl.baselines import BASELINE_NAMES, BASELINES, DEFAULT_TRACK_FRACTION, all_baselines
from cdrl.datasets import FORMATS, write_dataset
from cdrl.evaluation import EvaluationResult, SweepResult, evaluate_members, sweep
from cdrl.plots import plot_comparison, plot_result, plot_sweep

CASES = (*scenarios.CASES, "train")
SUMMARY_ROWS = (
    ("utility", "utility per slot", ".4g"),
    ("tracking_cost", "Σ w·c per slot (m²)", ".4g"),
    ("n_miss", "N_miss per slot", ".3f"),
    ("budget_fraction", "budget fraction", ".4f"),
    ("t_init_s", "T_init (s)", ".3g"),
    ("never_confirmed", "never confirmed", ".2g"),
)


def writable_folder(path: Path, option: str) -> Path:
    """``path`` if a command can write its output folder there; otherwise a one-line
    :class:`ValueError` naming ``option``, the path and what is wrong: it, or a folder above it,
    is a file, or the nearest folder of it that exists is not writable. Every command that
    writes checks its folders with this before any work starts (``main``), so a bad path costs
    nothing and leaves nothing; it makes no folder itself."""
    existing = path
    while not existing.exists() and existing != existing.parent:  # "." and "/" exist
        existing = existing.parent
    if not existing.is_dir():
        what = "is a file, not a folder" if existing.is_file() else "is not a folder"
        raise ValueError(f"{option} {path}: {existing} {what}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path}: {existing} is not writable (permission denied)")
    return path


def summary_table(results: Sequence[EvaluationResult]) -> str:
    """A markdown table of each result's aggregates (rows: metrics, columns: results)."""
    head = "| metric | " + " | ".join(f"{r.policy} on {r.scenario}" for r in results) + " |"
    lines = [head, "|---" * (len(results) + 1) + "|"]
    for key, label, fmt in SUMMARY_ROWS:
        lines.append(f"| {label} | " + " | ".join(format(r.aggregate[key], fmt) for r in results) + " |")
    lines.append("| decision latency (µs/radar) | " + " | ".join(f"{r.decision_latency_us:.3g}" for r in results) + " |")
    return "\n".join(lines)


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    return {"time": {"episode_slots": args.slots}} if args.slots is not None else {}


def cmd_evaluate(args: argparse.Namespace) -> None:
    from cdrl.reporting import MethodResults, report_sections

    members = names.load_members(args.policy, args.track_fraction)
    # Every seed on the same episodes, side by side in one env.
    policies = [policy for _, policy in members]
    results = evaluate_members(
        policies, args.scenario, episodes=args.episodes, seed=args.seed, num_envs=args.num_envs, **_overrides(args)
    )
    for (seed, _), result in zip(members, results, strict=True):
        suffix = "" if seed is None else f"_seed{seed}"
        out = result.save(args.out / f"{result.scenario}_{result.policy}{suffix}")
    if len(results) == 1:
        print(summary_table(results))
        print(f"\nsaved to {out} (plot it with `cdrl plot {out}`)")
        return
    seeds = [s for s, _ in members if s is not None]
    table = {(results[0].policy, results[0].scenario): MethodResults(results[0].policy, results[0].scenario, results, seeds)}
    print(f"{results[0].policy} on {results[0].scenario}: seeds {', '.join(map(str, seeds))} × {args.episodes} episodes\n")
    print("\n\n".join(report_sections(table, (results[0].scenario,))))
    print(f"\nsaved to {args.out}/{results[0].scenario}_{results[0].policy}_seed*/")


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
    from cdrl.reporting import MethodResults, grid, write_summary

    table: dict[tuple[str, str], MethodResults] = {}
    for case in args.cases:
        rules = all_baselines(args.track_fraction)
        for r in evaluate_members(rules, case, episodes=args.episodes, seed=args.seed, **_overrides(args)):
            r.save(args.out / "runs" / f"{case}_{r.policy}")
            table[(r.policy, case)] = MethodResults(r.policy, case, [r])
        per_case = [table[(p, case)].results[0] for p in BASELINE_NAMES]
        for r in per_case:
            plot_result(r, args.out / "figures")
        plot_comparison(per_case, args.out / "figures" / f"{case}_comparison.png")
    intro = (
        f"{args.episodes} episodes per cell (episode 0 is the frozen case episode), seed {args.seed}, "
        f"track fraction δ = {args.track_fraction}; mean ± 95 % confidence half-width over episodes."
    )
    sections = [f"# Baselines on the scenario files\n\n{intro}\n"]

    def aggregate(key: str, fmt: str) -> Callable[[MethodResults], str]:
        return lambda mr: format(mr.results[0].aggregate[key], fmt)

    for key, label, fmt in SUMMARY_ROWS:
        sections.append(f"## {label}\n\n{grid(table, aggregate(key, fmt), CASES)}\n")
    latency = grid(table, lambda mr: f"{mr.results[0].decision_latency_us:.3g}", CASES)
    heading = "## decision latency (µs per radar per slot, batched over episodes, the baselines side by side: an upper bound)"
    sections.append(f"{heading}\n\n{latency}\n")
    if args.sweep_episodes > 0:
        sw = sweep("case1", episodes=args.sweep_episodes, seed=args.seed, **_overrides(args))
        sw.save(args.out / "sweep_case1.json")
        plot_sweep(sw, args.out / "figures" / "case1_sweep.png")
        sections.append("The δ sweep on Case I is in `figures/case1_sweep.png` (`sweep_case1.json`).\n")
    text = "\n".join(sections)
    files.write_text(args.out / "comparison.md", text)
    # The same summary.json as `cdrl reproduce` (one reporting module for both).
    write_summary(args.out / "summary.json", table)
    print(text)
    print(f"written to {args.out}/comparison.md, {args.out}/summary.json and {args.out}/figures/")


_DEFAULT = object()  # an option left at the config's default


#: What a run folder holds once a trainer has written to it (``seed_<s>/`` folders besides).
RUN_FILES = ("checkpoint.pt", "log.csv", "model.zip", "normalize.json", "tensorboard")


def run_contents(folder: Path) -> list[Path]:
    """The files and ``seed_<s>/`` folders of a training run in ``folder`` (empty: no run there)."""
    if not folder.is_dir():
        return []
    found = [folder / name for name in RUN_FILES if (folder / name).exists()]
    return found + sorted(d for d in folder.glob("seed_*") if d.is_dir() and re.fullmatch(r"seed_\d+", d.name))


def refuse_test_scenario(scenario: str, allowed: bool) -> None:
    """A :class:`ValueError` for training on a test case unless ``allowed``
    (``--allow-test-scenario``): the case files are the episodes every result is reported on,
    so an agent trained on one would be tested on its training data."""
    if names.is_test_scenario(scenario) and not allowed:
        raise ValueError(
            f"--scenario {scenario} is a test case, not a training scenario "
            "(--allow-test-scenario trains on it anyway; its results are then not held out)"
        )


def cmd_train(args: argparse.Namespace) -> None:
    from cdrl.agents import options, sb3, train_configs, train_options, trainers
    from cdrl.agents.population import parse_seeds

    args.algo = names.choose("--algo", args.algo, tuple(train_configs()))
    out = args.resume or args.out
    if out is None:
        raise ValueError("train needs --out DIR (or --resume DIR to continue a run)")
    if args.resume and args.overwrite:
        raise ValueError("--resume continues the run in DIR and --overwrite replaces it: give one of them")
    if args.resume and not args.resume.is_dir():
        raise FileNotFoundError(f"--resume {args.resume}: no such folder")
    config = train_configs()[args.algo]()
    made = train_options()
    given = {name: getattr(args, name) for name in made if getattr(args, name) is not _DEFAULT}
    options.apply(config, args.algo, given, made)
    refuse_test_scenario(config.scenario, args.allow_test_scenario)
    previous = [] if args.resume else run_contents(out)
    if previous and not args.overwrite:
        # A new run would append to the old log.csv and mix its seed folders with the new ones.
        raise ValueError(
            f"--out {out} already holds a run ({', '.join(p.name for p in previous)}): "
            f"--resume {out} continues it, --overwrite replaces it"
        )
    if args.algo in sb3.ALGOS:
        if args.seeds or args.resume or args.ray:
            raise ValueError("--seeds, --resume and --ray are for the cdrl trainers, not SB3")
        _remove(previous)
        path = sb3.train(args.algo, config.scenario, config.total_steps, config.seed, out, config.num_envs, progress=True)
        print(f"checkpoint: {path}\nevaluate it with `cdrl evaluate --policy {path}`")
        return
    seeds = parse_seeds(args.seeds) if args.seeds else None
    if args.resume and seeds is None:
        from cdrl.agents import seed_folders

        seeds = [s for s, _ in seed_folders(args.resume)] or None  # a population run resumes every seed
    config.validate()  # before --overwrite removes anything
    warn_if_nothing_learned(config)
    _remove(previous)
    if args.ray:
        from cdrl.agents.sweeps import train_seeds_on_ray

        paths = train_seeds_on_ray(args.algo, config, seeds or [config.seed], out, resume=bool(args.resume), address=args.address)
    else:
        paths = trainers()[args.algo].train(config, out, seeds=seeds, resume=bool(args.resume))
    where = out if seeds else paths[0]
    print(f"checkpoints: {', '.join(str(p) for p in paths)}")
    print(f"evaluate with `{args.prog} evaluate --policy {where}`; learning curves: `{args.prog} plot {paths[0].parent}`")


def warn_if_nothing_learned(config: Any) -> None:
    """One line on stderr when a run will end before its first gradient update: ``--steps`` at
    or below ``--learning-starts`` (the off-policy trainers act at random until then), so the
    checkpoint would be the untrained network. The run goes on: a smoke test may want exactly that."""
    steps, starts = getattr(config, "total_steps", None), getattr(config, "learning_starts", 0)
    if steps is not None and steps <= starts:
        print(
            f"cdrl train: warning: --steps {steps} ends at or before learning starts (--learning-starts {starts}): "
            "no gradient update will run and the checkpoint is the untrained network",
            file=sys.stderr,
        )


def _remove(previous: Sequence[Path]) -> None:
    """Removes an old run's files and seed folders (``--overwrite``, once every check passed)."""
    for p in previous:
        if p.is_dir():
            shutil.rmtree(p)
        else:
            p.unlink()


def cmd_plot(args: argparse.Namespace) -> None:
    root: Path = args.result_dir
    if not root.exists():
        raise FileNotFoundError(f"{root}: no such file or folder")
    writable_folder(root if root.is_dir() else root.parent, "plot")
    if root.is_file():
        if root.suffix != ".json":
            raise ValueError(f"{root}: not a sweep (.json) nor a folder cdrl wrote")
        written = [plot_sweep(SweepResult.load(root), root.with_suffix(".png"))]
    else:
        written = plot_folder(root)
        if not written:
            raise ValueError(f"no cdrl result, sweep or training run under {root}")
    print("\n".join(str(p) for p in written))


def run_config(folder: Path) -> dict[str, Any] | None:
    """The config of the training run whose checkpoint is in ``folder`` (which scenario it
    trained and was evaluated on, for its learning curves' title); ``None`` without one."""
    from cdrl.agents import checkpoint

    try:
        return dict(checkpoint.load(folder / "checkpoint.pt")["config"])
    except (FileNotFoundError, checkpoint.CheckpointError, KeyError, TypeError):
        return None


def plot_folder(root: Path) -> list[Path]:
    """Draws everything cdrl wrote under ``root``, whichever command wrote it, and returns the
    figures: each training run's learning curves (a population's seeds in one figure, in the
    run folder), each evaluation's figures (in its folder when ``root`` is one, else in
    ``root/figures`` with a comparison per scenario of several results), and each sweep's figure
    (beside its ``sweep_*.json``)."""
    from cdrl.agents.logging import read_log
    from cdrl.plots import plot_learning_curves

    written: list[Path] = []
    logs = sorted(root.rglob("log.csv"))
    populations: dict[Path, list[Path]] = {}
    for log in logs:
        if re.fullmatch(r"seed_\d+", log.parent.name):
            populations.setdefault(log.parent.parent, []).append(log)
    for run, members in populations.items():
        title = f"{run.name}: learning curves of {len(members)} seeds"
        config = run_config(members[0].parent)
        written.append(plot_learning_curves([read_log(p) for p in members], run / "learning_curves.png", title, config=config))
    for log in logs:
        if not re.fullmatch(r"seed_\d+", log.parent.name):
            run = log.parent
            title = f"{run.name}: learning curves"
            written.append(plot_learning_curves(read_log(log), run / "learning_curves.png", title, config=run_config(run)))
    if (root / "result.json").exists():
        written += plot_result(EvaluationResult.load(root), root)
    else:
        by_case: dict[str, list[EvaluationResult]] = {}
        for d in sorted(p.parent for p in root.rglob("result.json")):
            r = EvaluationResult.load(d)
            written += plot_result(r, root / "figures")
            by_case.setdefault(r.scenario, []).append(r)
        for case, rs in by_case.items():
            if len(rs) > 1:
                written.append(plot_comparison(rs, root / "figures" / f"{case}_comparison.png"))
    for path in sorted(root.rglob("sweep_*.json")):
        written.append(plot_sweep(SweepResult.load(path), path.with_suffix(".png")))
    return written


def cmd_reproduce(args: argparse.Namespace) -> None:
    from cdrl.reproduce import reproduce

    if args.train:
        writable_folder(Path("runs"), "--train (it trains into runs/)")
    path = reproduce(
        args.out,
        episodes=args.episodes,
        seed=args.seed,
        seeds=args.seeds,
        train=args.train,
        sweep_episodes=args.sweep_episodes,
        slots=args.slots,
        workers=args.workers,
    )
    print(path.read_text())
    print(f"written to {path}, {args.out}/summary.json and {args.out}/figures/")


def cmd_check_recipe(args: argparse.Namespace) -> None:
    """Trains (unless ``--trained``) and checks fresh seeds of a shipped recipe
    (:mod:`cdrl.reproducibility`); exit status 1 when a case breaks the standard."""
    from cdrl import pretrained, reproducibility
    from cdrl.agents.population import parse_seeds

    agent = names.choose("agent", args.agent, list(pretrained.AGENTS))
    if args.episodes < 1:
        raise ValueError(f"--episodes {args.episodes}: must be at least 1")
    seeds = parse_seeds(args.seeds)
    fresh = args.trained
    if fresh is None:
        fresh = reproducibility.train_fresh(agent, seeds, args.out / "train")
    checks = reproducibility.check(agent, fresh, episodes=args.episodes, out=args.out, against=args.against)
    command = f"cdrl check-recipe {agent} --seeds {args.seeds} --episodes {args.episodes}"
    md, _ = reproducibility.write(args.out, agent, checks, command)
    print(md.read_text())
    if any(c.failures for c in checks):
        raise SystemExit(1)


def cmd_tune(args: argparse.Namespace) -> None:
    from cdrl.agents import options, train_options, trainers
    from cdrl.agents.sweeps import tune_hyperparameters

    known = trainers()
    args.algo = names.choose("--algo", args.algo, tuple(known))
    refuse_test_scenario(args.scenario, args.allow_test_scenario)
    config = known[args.algo].config()
    given = {"scenario": args.scenario} | ({} if args.steps is None else {"total_steps": args.steps})
    options.apply(config, args.algo, given, train_options())
    best = tune_hyperparameters(args.algo, config, args.space, args.out, address=args.address)
    print(f"best: {best['config']} (held-out utility IQM {best['utility_iqm']:.4g}); trial in {best['path']}")


def cmd_ship(args: argparse.Namespace) -> None:
    from cdrl.reproduce import ship

    print(f"shipped; provenance in {ship(args.runs)}")


def cmd_rollouts(args: argparse.Namespace) -> None:
    if args.num_envs < 1 or args.chunk_slots < 1 or (args.episodes is not None and args.episodes < 1):
        raise ValueError("--num-envs, --chunk-slots and --episodes must be positive")
    folder = write_dataset(
        args.out,
        args.policy,
        args.scenario,
        num_envs=args.num_envs,
        episodes=args.episodes,
        seed=args.seed,
        format=args.format,
        dataset_id=args.dataset_id,
        shards=args.shards,
        track_fraction=args.track_fraction,
        chunk=args.chunk_slots,
        ray=args.ray,
        address=args.address,
    )
    print(f"dataset written to {folder}")


# Each subcommand's options, declared once as a dataclass (``cdrl.arguments``): the parser is
# made from the fields, ``main`` checks the output folders they mark, the command reads them.
SCENARIO_HELP = f"one of {', '.join(scenarios.NAMES)} or a .toml path"


@dataclass(kw_only=True)
class _Episodes:
    episodes: int = arg(10, help="episodes per evaluation (default 10)")
    seed: int = arg(0, help="base seed: episode k uses random stream (seed, k)")
    out: Path = arg(Path("results"), help="output folder (default results/)", output=True)
    slots: int | None = arg(None, help="episode length override (default: the scenario's)")


@dataclass(kw_only=True)
class _Baselines:
    track_fraction: float = arg(
        DEFAULT_TRACK_FRACTION,
        help=f"the baselines' tracking budget δ (fraction of T0; default {DEFAULT_TRACK_FRACTION})",
    )


@dataclass(kw_only=True)
class _Ray:
    ray: bool = arg(
        False, help="run on Ray: train's seeds as Ray Tune trials, rollouts' shards as Ray tasks (pip install 'cdrl[ray]')"
    )
    address: str | None = arg(None, help="with --ray: an existing Ray cluster (default: a local instance)")


@dataclass(kw_only=True)
class EvaluateOptions(_Baselines, _Episodes):
    policy: str = arg(
        help=f"{', '.join(BASELINES)}, {', '.join(pretrained.AGENTS)} (every shipped seed), one shipped seed (ddpg:0), "
        "a run folder (every seed_*/ in it) or a checkpoint path"
    )
    scenario: str = arg("case1", help=SCENARIO_HELP)
    num_envs: int | None = arg(None, help="episodes run in parallel (default: all, up to 64)")


@dataclass(kw_only=True)
class SweepOptions(_Episodes):
    episodes: int = arg(5, help="episodes per track fraction (default 5)")
    scenario: str = arg("case1", help=SCENARIO_HELP)


@dataclass(kw_only=True)
class CompareOptions(_Baselines, _Episodes):
    cases: list[str] = arg(list(CASES), metavar="CASE", help=f"scenarios among {', '.join(CASES)} (default: all six)")
    sweep_episodes: int = arg(3, help="episodes per δ of the Case I sweep (0: skip it)")


@dataclass(kw_only=True)
class TrainOptions(_Ray):
    seeds: str | None = arg(
        None,
        help="several seeds, e.g. 0-9 or 0,3,5-7: trained as one population "
        "(or as Ray Tune trials with --ray), seed s written to OUT/seed_s/",
    )
    out: Path | None = arg(None, help="run folder, e.g. runs/ddpg", output=True)
    resume: Path | None = arg(None, metavar="DIR", help="continue the run in DIR (its checkpoints)", output=True)
    overwrite: bool = arg(
        False, help="replace the run already in --out (its checkpoints, logs and seed_*/ folders are deleted first)"
    )
    allow_test_scenario: bool = arg(
        False, help="train on a test case (case*, dense_*) all the same: its results are then not held out"
    )


@dataclass(kw_only=True)
class ReproduceOptions(_Episodes):
    train: bool = arg(False, help="retrain every shipped agent first (runs/<agent>), --seeds seeds each")
    seeds: int | None = arg(None, help="how many seeds of each agent (default: every shipped seed; 5 with --train)")
    sweep_episodes: int = arg(3, help="episodes per δ of the Case I sweep (0: skip it)")
    workers: int | None = arg(
        None, help="processes for the evaluation (default: one per core, at most 2; the numbers do not depend on it)"
    )


@dataclass(kw_only=True)
class CheckRecipeOptions:
    agent: str = arg(help=f"a shipped agent: {', '.join(pretrained.AGENTS)}", positional=True)
    seeds: str = arg("5-9", help="the fresh seeds, e.g. 5-9 (none of them shipped; default 5-9)")
    trained: Path | None = arg(
        None, help="a population folder of the fresh seeds already trained with the recipe (skips the training)"
    )
    against: Path | None = arg(
        None, help="a population folder to check against instead of the shipped seeds (seeds about to be shipped)"
    )
    episodes: int = arg(10, help="evaluation episodes per seed and case (default 10)")
    out: Path = arg(help="folder for check.md, check.json, the runs and (unless --trained) the training", output=True)


@dataclass(kw_only=True)
class TuneOptions:
    algo: str = arg(help="a cdrl trainer (as `cdrl train --algo`)")
    space: Path = arg(help="search-space TOML ([search] and [space.FIELD] tables)")
    scenario: str = arg("train", help="training scenario (never a case file)")
    steps: int | None = arg(None, help="env steps per seed and trial")
    out: Path = arg(help="experiment folder (Tune's state in OUT/tune/)", output=True)
    address: str | None = arg(None, help="an existing Ray cluster (default: a local instance)")
    allow_test_scenario: bool = arg(False, help="search on a test case all the same")


@dataclass(kw_only=True)
class ShipOptions:
    runs: Path = arg(Path("runs"), help="folder with one <agent>/ population run per shipped agent")


@dataclass(kw_only=True)
class RolloutsOptions(_Baselines, _Ray):
    policy: str = arg(
        help="ea, da, oa (at --track-fraction), random, or a shipped agent's seed such as dqn:0 "
        "(its own observation and actions: per-target rows for the DQN agents), or dqn:0:levels "
        "(a DQN seed's greedy dwell levels as the actions, without its scan-floor cap)"
    )
    scenario: str = arg("train", help=SCENARIO_HELP)
    num_envs: int = arg(1024, help="envs stepped together (default 1024)")
    # Not --slots: that is an episode's length in evaluate, sweep, compare and reproduce.
    chunk_slots: int = arg(2000, help="slots per call into the core (memory per call; default 2000)")
    episodes: int | None = arg(None, help="whole episodes stored (default: one per env)")
    seed: int = arg(0, help="base seed (each shard's from numpy's SeedSequence)")
    out: Path = arg(help="Parquet folder, or Minari's datasets root", output=True)
    format: str = arg(
        FORMATS[0],
        choices=FORMATS,
        help="parquet: Parquet files, one row per transition, in --out; minari: a Minari dataset with --out its datasets "
        "root (default parquet)",
    )
    dataset_id: str | None = arg(None, help="Minari id (default cdrl/<scenario>/<policy>-v0)")
    shards: int = arg(1, help="independently seeded parts (one Ray task each with --ray)")


@dataclass(kw_only=True)
class PlotOptions:
    # Checks its own folder: an input that it writes into.
    result_dir: Path = arg(
        help="a folder cdrl wrote (train, evaluate, sweep, compare, reproduce; figures beside what it holds) or a sweep's .json",
        positional=True,
    )


#: Every subcommand: its options, what runs it and its line in ``cdrl --help``.
COMMANDS: dict[str, tuple[type, Callable[[argparse.Namespace], None], str]] = {
    "evaluate": (EvaluateOptions, cmd_evaluate, "evaluate one policy on one scenario and save the result"),
    "sweep": (SweepOptions, cmd_sweep, "EA, DA and OA for track fractions 0.1 … 0.9"),
    "compare": (CompareOptions, cmd_compare, "EA, DA and OA on every scenario file: tables and figures"),
    "train": (TrainOptions, cmd_train, "train one of the --algo trainers (one seed or several), cdrl's or SB3's"),
    "reproduce": (
        ReproduceOptions,
        cmd_reproduce,
        "the paper's comparison: every shipped agent, EA, DA and OA on Cases I-IV (and the dense cases)",
    ),
    "check-recipe": (
        CheckRecipeOptions,
        cmd_check_recipe,
        "train fresh seeds of a shipped agent's recipe and check them against the shipped seeds on every case",
    ),
    "tune": (TuneOptions, cmd_tune, "hyperparameter search on Ray Tune (objective: held-out utility IQM across seeds)"),
    "ship": (ShipOptions, cmd_ship, "maintainers: export runs/<agent>/seed_*/ as the shipped agents (source tree)"),
    "rollouts": (
        RolloutsOptions,
        cmd_rollouts,
        "a dataset of rollouts of a built-in policy or a shipped agent (Parquet or Minari)",
    ),
    "plot": (PlotOptions, cmd_plot, "draw the figures of a saved result, sweep, results folder or training run"),
}


def build_parser(train_options: bool = True, prog: str = "cdrl") -> argparse.ArgumentParser:
    """The ``cdrl`` parser, one subparser per :data:`COMMANDS` entry; without
    ``train_options``, ``cdrl train`` has none of its trainer options (``main`` builds them only
    for that command). ``prog`` is the command's name in its messages (``python -m
    experiments`` runs this parser with the experiments registered)."""
    from cdrl import __version__

    parser = argparse.ArgumentParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(prog=prog)
    parser.add_argument("--version", action="version", version=f"cdrl {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (options, func, help_line) in COMMANDS.items():
        p = sub.add_parser(name, help=help_line)
        if name == "train" and train_options:
            _add_trainer_options(p)
        add_arguments(p, options)
        p.set_defaults(func=func, outputs=outputs(options))
    return parser


def _add_trainer_options(p: argparse.ArgumentParser) -> None:
    """``cdrl train``'s --algo and every trainer's config fields (``agents.options``)."""
    # Building them imports the trainers, and with them torch, which the other commands need not.
    from cdrl.agents import train_configs
    from cdrl.agents import train_options as made

    algos = tuple(train_configs())
    # Checked in cmd_train (names.choose) rather than by argparse's choices: a one-line error
    # with the closest name, in any case.
    p.add_argument("--algo", required=True, metavar="ALGO", help=f"the trainer: {', '.join(algos)}")
    recipe = p.add_argument_group("the recipes' options")
    other = p.add_argument_group(
        "every other config field", "the trainers' remaining hyperparameters (docs: each trainer's config class)"
    )
    for opt in made().values():
        opt.add_to(recipe if opt.spec.declared else other, _DEFAULT, algos)


def preflight(args: argparse.Namespace) -> None:
    """What every command checks before it starts any work: the scenario and case names typed
    (any case, with the closest name in the error) read as the loaders want them, and every
    output folder the command declares (``outputs``: argument names) writable."""
    if isinstance(getattr(args, "scenario", None), str):  # (cdrl train's, when not given, is no text)
        args.scenario = names.scenario_name(args.scenario)
    if getattr(args, "cases", None):
        args.cases = [names.choose("case", case, CASES) for case in args.cases]
    for dest in getattr(args, "outputs", ()):
        if getattr(args, dest) is not None:
            writable_folder(getattr(args, dest), "--" + dest.replace("_", "-"))


def main(argv: Sequence[str] | None = None, prog: str = "cdrl") -> None:
    """Runs the command line (named ``prog`` in its messages); a user error is one line on
    stderr and exit status 2."""
    from cdrl.agents.training import TrainingInterrupted

    words = sys.argv[1:] if argv is None else list(argv)
    command = next((w for w in words if not w.startswith("-")), None)
    args = build_parser(train_options=command == "train", prog=prog).parse_args(words)
    # The path errors besides FileNotFoundError are caught too: preflight refuses the output
    # paths it can foresee, and a folder that turns read-only or a file in the way of a result's
    # subfolder mid-run is still the user's to fix, not a traceback.
    try:
        preflight(args)
        args.func(args)
    except (ValueError, FileNotFoundError, NotADirectoryError, PermissionError, FileExistsError, TrainingInterrupted) as e:
        message = " ".join(str(e).split())  # one line, whatever the message's own line breaks
        print(f"{prog} {args.command}: error: {message}", file=sys.stderr)
        raise SystemExit(2) from None
    except KeyboardInterrupt:
        print(f"{prog} {args.command}: interrupted", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
