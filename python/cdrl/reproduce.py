"""``cdrl reproduce``: the paper's comparison of CDRL-DDPG, CDRL-DQL, EA, DA and OA, with every
learned number an across-seed statistic, and CEM-OA (``agents.cem_oa``) as our extra row.

Every shipped seed of each learned agent (or the first ``seeds`` of them) and every baseline
runs on every case file for ``episodes`` seeded episodes (episode 0 is the frozen case
episode; episode k is the same episode for every method and seed). ``results/`` receives
``reproduction.md`` (utility IQMs with 95 % stratified-bootstrap intervals beside the paper's
values, probabilities of improvement over EA, DA and OA, T_init, N_miss, tracking cost, budget
and every seed's utility), ``summary.json`` (one record per method and case,
``docs/results-format.md``), the figures (performance profiles per case, learning curves of all
seeds, the dwell allocation of the first seed and of every baseline, each case's comparison of
the methods' utility IQMs, their differences to OA and their N_miss with 95 % intervals,
trajectories, Case II weights, the δ sweep) and the saved runs.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing
import os
import shutil
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from cdrl import agents, files, pretrained, statistics
from cdrl.agents import recipes
from cdrl.agents.logging import read_log
from cdrl.baselines import all_baselines
from cdrl.evaluation import EvaluationResult, evaluate_members, sweep
from cdrl.plots import (
    plot_comparison,
    plot_crossings,
    plot_learning_curves,
    plot_performance_profiles,
    plot_result,
    plot_sweep,
)
from cdrl.policies import Policy
from cdrl.reporting import (
    TITLES,
    MethodResults,
    behaviour_tables,
    grid,
    report_sections,
    write_summary,
)
from cdrl.scenarios import CASES, CROSSING_CASES, CROSSINGS, DENSE_CASES, REFERENCE_CASES

log = logging.getLogger(__name__)

#: The learned agents' display names, by shipped name (``pretrained.AGENTS``).
LEARNED = {name: recipe.title for name, recipe in pretrained.AGENTS.items()}
DEFAULT_TRAIN_SEEDS = 5
# The paper's Table "Comparison of Achieved Utility Function Values" (one Case III column) and
# Table "Case I: Comparison of Track Initiation Time" (seconds).
PAPER_UTILITY = {
    "CDRL-DDPG": {"case1": -1.90e4, "case2": -3.54e4, "case3": -8.14e3, "case4": -5.11e4},
    "CDRL-DQL": {"case1": -1.96e4, "case2": -3.59e4, "case3": -7.91e3, "case4": -5.06e4},
    "EA": {"case1": -2.42e4, "case2": -4.10e4, "case3": -13.7e3, "case4": -5.57e4},
    "DA": {"case1": -1.94e4, "case2": -3.90e4, "case3": -7.96e3, "case4": -5.59e4},
    "OA": {"case1": -1.82e4, "case2": -3.59e4, "case3": -6.72e3, "case4": -5.05e4},
}
PAPER_T_INIT_S = {"CDRL-DDPG": 6.0, "CDRL-DQL": 7.83, "EA": 10.50, "DA": 14.67, "OA": 20.33}


def learned_agents(train: bool, seeds: int | None, runs: Path) -> dict[str, list[tuple[int, Policy, Path]]]:
    """Each learned agent's ``(seed, policy, training log)``: the shipped seeds (the first
    ``seeds`` of them), or ``seeds`` (default 5) seeds trained now as one population each."""
    out: dict[str, list[tuple[int, Policy, Path]]] = {}
    for name in LEARNED:
        if train:
            count = seeds or DEFAULT_TRAIN_SEEDS
            paths = recipes.train(pretrained.AGENTS[name], runs / name, list(range(count)))
            out[name] = [(s, agents.load(p), p.parent / "log.csv") for s, p in enumerate(paths)]
        else:
            shipped = pretrained.seeds_of(name)
            if seeds is not None and seeds > len(shipped):
                raise ValueError(f"--seeds {seeds}: only {len(shipped)} seeds of {name} are shipped")
            chosen = shipped[: seeds or len(shipped)]
            out[name] = [(s, agents.load(pretrained.path_of(name, s)), pretrained.log_of(name, s)) for s in chosen]
    return out


def _evaluate_job(
    policies: list[Policy], case: str, episodes: int, seed: int, num_threads: int | None, overrides: dict[str, Any]
) -> list[EvaluationResult]:
    """One (case, method) evaluation, in this process or a worker's."""
    return evaluate_members(policies, case, episodes=episodes, seed=seed, progress=False, num_threads=num_threads, **overrides)


def evaluate_methods(
    methods: dict[str, list[tuple[int | None, Policy]]],
    cases: tuple[str, ...],
    episodes: int,
    seed: int,
    out: Path,
    workers: int = 1,
    **overrides: Any,
) -> dict[tuple[str, str], MethodResults]:
    """Every method (every seed of it) on every case; saves each run under ``out/runs``.

    The seeds of a learned method run side by side on one vector env per case, and so do the
    baselines (:func:`cdrl.evaluation.evaluate_members`): the same episodes as one run each.
    With ``workers`` > 1 the (case, method) evaluations run in that many worker processes, each
    env on ``cores // workers`` threads: every number is the same (each evaluation is seeded by
    itself), and results are saved and tabled in the same order; only the decision latencies,
    timed while the workers share the cores, are slower."""
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    table: dict[tuple[str, str], MethodResults] = {}
    learned = {name: members for name, members in methods.items() if members[0][0] is not None}
    single = [(name, members[0][1]) for name, members in methods.items() if members[0][0] is None]
    jobs: list[tuple[list[str], list[int | None], list[Policy]]] = [
        ([name] * len(members), [s for s, _ in members], [p for _, p in members]) for name, members in learned.items()
    ]
    if single:
        jobs.append(([name for name, _ in single], [None] * len(single), [p for _, p in single]))
    tasks = [(case, job) for case in cases for job in jobs]
    threads = None if workers == 1 else max(1, (os.cpu_count() or 1) // workers)

    def keep(case: str, job: tuple[list[str], list[int | None], list[Policy]], runs: list[EvaluationResult]) -> None:
        for name, s, r in zip(job[0], job[1], runs, strict=True):
            r.save(out / "runs" / (f"{case}_{name}" if s is None else f"{case}_{name}_seed{s}"))
            mr = table.setdefault((name, case), MethodResults(name, case, [], None if s is None else []))
            mr.results.append(r)
            if s is not None and mr.seeds is not None:
                mr.seeds.append(s)

    with tqdm(total=sum(len(job[2]) for _, job in tasks), desc="reproduce", unit="run") as bar:
        if workers == 1:
            for case, job in tasks:
                keep(case, job, _evaluate_job(job[2], case, episodes, seed, None, overrides))
                bar.update(len(job[2]))
        else:
            # spawn, not fork: the parent holds torch's and the core's thread pools.
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(workers, mp_context=context) as pool:
                futures = [pool.submit(_evaluate_job, job[2], case, episodes, seed, threads, overrides) for case, job in tasks]
                for (case, job), future in zip(tasks, futures, strict=True):
                    keep(case, job, future.result())
                    bar.update(len(job[2]))
    return table


def reproduce(
    out: str | Path = "results",
    episodes: int = 10,
    seed: int = 0,
    seeds: int | None = None,
    train: bool = False,
    sweep_episodes: int = 3,
    slots: int | None = None,
    workers: int | None = None,
) -> Path:
    """Runs the comparison and writes ``out``; returns ``out/reproduction.md``. ``workers``:
    processes for the evaluation (default: one per core, at most 2; see :func:`evaluate_methods`)."""
    out = Path(out)
    figures = out / "figures"
    overrides: dict[str, Any] = {"time": {"episode_slots": slots}} if slots is not None else {}
    learned = learned_agents(train, seeds, Path("runs"))
    for name, members in learned.items():
        logs = [read_log(lg) for _, _, lg in members if lg.exists()]
        if logs:
            title = f"{LEARNED[name]}: learning curves, seeds {', '.join(str(s) for s, _, _ in members)}"
            config = dataclasses.asdict(recipes.config(pretrained.AGENTS[name]))
            plot_learning_curves(logs, figures / f"learning_curves_{name}.png", title, config=config)
    methods: dict[str, list[tuple[int | None, Policy]]] = {
        LEARNED[name]: [(s, p) for s, p, _ in members] for name, members in learned.items()
    }
    methods |= {b.name: [(None, b)] for b in all_baselines()}
    workers = min(2, os.cpu_count() or 1) if workers is None else workers
    table = evaluate_methods(methods, CASES, episodes, seed, out, workers, **overrides)
    # The behaviour findings' reference episodes: each finding reads episode 0 alone, which is the
    # same episode however many are run.
    references = evaluate_methods(methods, REFERENCE_CASES, 1, seed, out, workers, **overrides)
    # Beyond the paper: the agents trained for any number of track slots, and the baselines, on
    # the dense cases.
    dense_agents = [LEARNED[n] for n in learned if recipes.trains_dense(pretrained.AGENTS[n])]
    any_n = {m: members for m, members in methods.items() if m in dense_agents or members[0][0] is None}
    dense = evaluate_methods(any_n, DENSE_CASES, episodes, seed, out, workers, **overrides) if dense_agents else {}
    for case in DENSE_CASES if dense else ():
        plot_profiles(dense, case, figures / f"{case}_profiles.png")
    # Beyond the paper: targets a dwell cannot tell apart, under GNN and under JPDA.
    crossing = evaluate_methods(methods, CROSSING_CASES, episodes, seed, out, workers, **overrides)
    first_baseline = next(m for m in methods if methods[m][0][0] is None)
    plot_crossings([crossing[(first_baseline, f"{c}_gnn")].results[0] for c in CROSSINGS], figures / "crossing_cases.png")
    for case in CASES:
        firsts = [table[(m, case)].results[0] for m in methods]
        for r in firsts:
            plot_result(r, figures)
        plot_comparison([r for m in methods for r in table[(m, case)].results], figures / f"{case}_comparison.png")
        plot_profiles(table, case, figures / f"{case}_profiles.png")
    sw = sweep("case1", episodes=sweep_episodes, seed=seed, **overrides)
    sw.save(out / "sweep_case1.json")
    plot_sweep(sw, figures / "case1_sweep.png", references={m: table[(m, "case1")].results[0] for m in LEARNED.values()})
    text = report(table, episodes, seed, dense, references, crossing)
    files.write_text(out / "reproduction.md", text)
    write_summary(out / "summary.json", table | dense | crossing)
    log.info("wrote %s, %s and %s", out / "reproduction.md", out / "summary.json", figures)
    return out / "reproduction.md"


def plot_profiles(table: dict[tuple[str, str], MethodResults], case: str, path: Path) -> Path:
    scores = {m: mr.scores() for (m, c), mr in table.items() if c == case}
    every = np.concatenate([s.ravel() for s in scores.values()])
    thresholds = np.linspace(np.quantile(every, 0.01), np.quantile(every, 0.99), 60)
    profiles = statistics.performance_profile(scores, thresholds)
    return plot_performance_profiles(profiles, thresholds, path, f"{TITLES[case]}: performance profiles (utility)")


def report(
    table: dict[tuple[str, str], MethodResults],
    episodes: int,
    seed: int,
    dense: dict[tuple[str, str], MethodResults] | None = None,
    references: dict[tuple[str, str], MethodResults] | None = None,
    crossing: dict[tuple[str, str], MethodResults] | None = None,
) -> str:
    """``reproduction.md``: the paper's tables with across-seed statistics, then (``dense``)
    the methods that act at any number of track slots on the dense cases, and (``crossing``)
    every method on the crossing cases under GNN and JPDA. ``references``: the behaviour
    findings' reference episodes (:data:`cdrl.scenarios.REFERENCE_CASES`)."""
    seeds_line = "; ".join(
        f"{m}: seeds {', '.join(str(s) for s in mr.seeds)}" for (m, c), mr in table.items() if c == "case1" and mr.seeds
    )

    def utility_cell(mr: MethodResults) -> str:
        paper = PAPER_UTILITY.get(mr.method, {}).get(mr.case.split("_")[0])
        ours = format(mr.utility_iqm(), ".3g")
        return ours if paper is None else f"{ours} ({paper:.3g})"

    case1 = {k: v for k, v in table.items() if k[1] == "case1"}

    def t_init_cell(mr: MethodResults) -> str:
        paper = PAPER_T_INIT_S.get(mr.method)
        ours = format(mr.side("t_init_s"), ".3g")
        return ours if paper is None else f"{ours} (paper {paper:.3g})"

    t_init = grid(case1, t_init_cell, ("case1",))
    latency = grid(case1, lambda mr: f"{np.mean([r.decision_latency_us for r in mr.results]):.3g}", ("case1",))
    sections = [
        f"# Reproduction: {', '.join(LEARNED.values())}, EA, DA and OA",
        f"{episodes} episodes per seed and case (episode 0 is the frozen case episode), evaluation seed {seed}. "
        f"Learned agents: {seeds_line}. Baselines are deterministic: their intervals are over episodes. "
        "Statistics: rliable's IQM and stratified bootstrap (`cdrl.statistics`).",
        "## Utility per slot: IQM [95 % interval] (the paper's value)\n\nThe paper's Case III column is shown "
        "beside both arc speeds.\n\n" + grid(table, utility_cell),
        *report_sections(table)[1:],
        "## Behaviour: how the dwell answers each case's feature\n\nFrom each seed's recorded episode 0, paired with "
        "the same policy's episode 0 of the reference case (`cdrl.behaviour`: a policy blind to the feature scores 0, "
        "EA exactly). Positive shows the paper's behaviour.\n\n" + behaviour_tables(table | (references or {})),
        "## Case I: track initiation time T_init (s), mean [95 % interval]\n\n" + t_init,
        "## Decision latency, Case I (µs per radar per slot, batched over seeds and episodes; the paper: 1.9 ms "
        "for the learned agents, 5.4 ms for OA)\n\nThe baselines run side by side and each rule's call returns the "
        "other baselines' rows too, so theirs is an upper bound; `benches/bench_latency.py` times each alone.\n\n" + latency,
    ]
    if dense:
        parts = report_sections(dense, DENSE_CASES)
        sections += [
            "# Beyond the paper: more track slots (docs/model.md §10)\n\nThe agents trained for any number of "
            f"track slots and the baselines, on the dense cases, {episodes} episodes per seed (episode 0 the frozen "
            "one). CDRL-SET was trained at N = 5 and 10 (`train+train_mixed`) and never saw 20 or 30 track slots.",
            *(part.replace("## ", "### ", 1) for part in parts),
        ]
    if crossing:
        parts = report_sections(crossing, CROSSING_CASES)
        sections += [
            "# Beyond the paper: targets a dwell cannot tell apart (docs/model.md §11)\n\nEvery method on the "
            "crossing cases, each under GNN and under JPDA association (the same episode; `_gnn`, `_jpda`), "
            f"{episodes} episodes per seed. A dwell sees every target in its track's gate and clutter; the agents "
            "were trained with the paper's reliable association (`train`) and never saw a crossing. Tracking cost is "
            "the trace of the covariance, which JPDA inflates by the spread of its hypotheses; GOSPA scores the "
            "estimates against the truth; a swap is a track whose GOSPA assignment moves to another target "
            "(figures/crossing_cases.png shows where the targets meet).",
            *(part.replace("## ", "### ", 1) for part in parts),
        ]
    return "\n\n".join(sections) + "\n"


def _effort(state: dict[str, Any], seeds: list[int]) -> list[str]:
    """TRAINING.md's lines on what training took, in the trainer's own units."""
    work, wall = agents.trainer_of(state, "the run").effort(state)
    return [f"- seeds {', '.join(map(str, seeds))}; per seed {work}", f"- wall time {wall}, on a machine shared with other work"]


def ship(runs: Path = Path("runs"), target: Path = pretrained.HERE) -> Path:
    """Maintainer command (``cdrl ship``): exports the policies of ``runs/<agent>/seed_*/`` for
    every agent of ``pretrained.AGENTS`` that has a run there into ``target`` (the source
    tree's ``python/cdrl/pretrained/`` in an editable install) with their logs, replacing what
    was shipped of that agent, and rewrites ``TRAINING.md`` there (an agent without a run keeps
    its files and its section)."""
    import datetime
    import os
    import platform

    import torch

    from cdrl.agents import checkpoint

    previous = (target / "TRAINING.md").read_text(encoding="utf-8") if (target / "TRAINING.md").exists() else ""
    kept = {name: part for part in previous.split("\n## ")[1:] for name in pretrained.AGENTS if f"(`{name}/seed_<s>.pt`)" in part}
    lines = [
        "# The shipped agents",
        "",
        "Each agent was trained with the command below (all its seeds as one population in one",
        "process; every checkpoint's config is the trainer's default with the options the command",
        "names), on the machine named. The files hold the policies only (`cdrl ship`, which wrote",
        "this page).",
        "",
    ]
    # Every check before anything is replaced: a refused ship changes nothing.
    plan: dict[str, tuple[list[tuple[int, Path]], list[int], dict[str, Any], str] | None] = {}
    for name, recipe in pretrained.AGENTS.items():
        folders = agents.seed_folders(runs / name)
        if not folders:
            if name not in kept:
                raise FileNotFoundError(f"no seed_*/checkpoint.pt under {runs / name}, and no {name} shipped before")
            plan[name] = None
            continue
        state = checkpoint.load(folders[0][1] / "checkpoint.pt")
        # A shipped agent is its recipe's: anyone who trains the next seeds of the recipe gets
        # comparable ones (a change of recipe is made in pretrained.AGENTS first).
        if off := recipes.departures(recipe, state["config"]):
            raise ValueError(
                f"{name}'s run was not trained with its recipe: {', '.join(off)} differ from it "
                f"({recipes.command(recipe, name, '0-4', recipes.config(recipe).to_dict())})"
            )
        seeds = [s for s, _ in folders]
        listed = f"{seeds[0]}-{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else ",".join(map(str, seeds))
        plan[name] = (folders, seeds, state, recipes.command(recipe, name, listed, state["config"]))
    if all(p is None for p in plan.values()):
        raise FileNotFoundError(f"no agent's run under {runs} (expected {', '.join(f'{runs}/{n}' for n in pretrained.AGENTS)})")
    for name, step in plan.items():
        if step is None:
            lines += ["## " + kept[name].rstrip("\n"), ""]
            continue
        folders, seeds, state, command = step
        shutil.rmtree(target / name, ignore_errors=True)
        (target / name).mkdir(parents=True)
        for s, folder in folders:
            agents.export_policy(folder / "checkpoint.pt", target / name / f"seed_{s}.pt")
            shutil.copy(folder / "log.csv", target / name / f"seed_{s}_log.csv")
        lines += [
            f"## {pretrained.AGENTS[name].title} (`{name}/seed_<s>.pt`)",
            "",
            f"- command: `{command}`",
            *_effort(state, seeds),
            # A run repeats bit for bit on one CPU capability only (torch's matmul kernels round
            # differently on AVX2 and AVX-512), so the page names it.
            f"- machine: {platform.machine()}, {os.cpu_count()} cores (torch's CPU capability "
            f"{torch.backends.cpu.get_cpu_capability()}), {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, torch {torch.__version__}",
            f"- date: {datetime.date.today().isoformat()}",
            f"- training logs: `{name}/seed_<s>_log.csv`",
            "",
        ]
    path = target / "TRAINING.md"
    files.write_text(path, "\n".join(lines))
    return path
