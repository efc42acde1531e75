"""``cdrl reproduce``: the paper's comparison of CDRL-DDPG, CDRL-DQL, EA, DA and OA.

Every method runs on every case file for ``episodes`` seeded episodes (episode 0 is the
frozen case episode); the outputs go to ``results/``: ``reproduction.md`` (the utility table in
the paper's layout with its values beside ours, the T_init table, budget fractions and
decision latencies), ``summary.json`` (one record per method and case), the figures (dwell
allocation of every method in every case, utility over time, trajectories, Case II weights,
the δ sweep with the learned methods as references, the learning curves) and the saved runs.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from cdrl import agents, pretrained
from cdrl.agents.logging import read_log
from cdrl.baselines import baseline
from cdrl.evaluation import EvaluationResult, Interval, evaluate, sweep
from cdrl.plots import plot_comparison, plot_learning_curves, plot_result, plot_sweep
from cdrl.policies import Policy

CASES = ("case1", "case2", "case3_slow", "case3_fast", "case4")
TITLES = {
    "case1": "Case I",
    "case2": "Case II",
    "case3_slow": "Case III (slow)",
    "case3_fast": "Case III (fast)",
    "case4": "Case IV",
}
METHODS = ("CDRL-DDPG", "CDRL-DQL", "EA", "DA", "OA")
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


def _agent(name: str, train: bool, runs: Path) -> tuple[Policy, Path]:
    """A learned policy and its training log: shipped, or trained now into ``runs/``."""
    if not train:
        return agents.load(pretrained.path_of(name)), pretrained.log_of(name)
    from cdrl.agents import ddpg, dqn

    if name == "ddpg":
        path = ddpg.train(ddpg.DDPGConfig(), runs / "ddpg")
    else:
        path = dqn.train(dqn.DQNConfig(), runs / "dqn")
    return agents.load(path), path.parent / "log.csv"


def _cell(i: Interval, paper: float | None = None) -> str:
    ours = format(i, ".3g")
    return ours if paper is None else f"{ours} ({paper:.3g})"


def utility_table(results: dict[tuple[str, str], EvaluationResult]) -> str:
    lines = ["| method | " + " | ".join(TITLES[c] for c in CASES) + " |", "|---" * (len(CASES) + 1) + "|"]
    for m in METHODS:
        cells = [_cell(results[(m, c)].aggregate["utility"], PAPER_UTILITY[m].get(c.split("_")[0])) for c in CASES]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def metric_table(results: dict[tuple[str, str], EvaluationResult], key: str, fmt: str) -> str:
    lines = ["| method | " + " | ".join(TITLES[c] for c in CASES) + " |", "|---" * (len(CASES) + 1) + "|"]
    for m in METHODS:
        lines.append(f"| {m} | " + " | ".join(format(results[(m, c)].aggregate[key], fmt) for c in CASES) + " |")
    return "\n".join(lines)


def reproduce(
    out: str | Path = "results",
    episodes: int = 10,
    seed: int = 0,
    train: bool = False,
    sweep_episodes: int = 3,
    slots: int | None = None,
) -> Path:
    """Runs the comparison and writes ``out``; returns ``out/reproduction.md``."""
    out = Path(out)
    figures = out / "figures"
    overrides: dict[str, Any] = {"time": {"episode_slots": slots}} if slots else {}
    learned: dict[str, Policy] = {}
    for name in ("ddpg", "dqn"):
        policy, log = _agent(name, train, Path("runs"))
        learned[policy.name] = policy
        if log.exists():
            plot_learning_curves(read_log(log), figures / f"learning_curves_{name}.png", f"{policy.name}: learning curves")
    methods: dict[str, Policy] = {**learned, "EA": baseline("ea"), "DA": baseline("da"), "OA": baseline("oa")}
    results: dict[tuple[str, str], EvaluationResult] = {}
    for case in CASES:
        for name, policy in methods.items():
            r = evaluate(policy, case, episodes=episodes, seed=seed, **overrides)
            r.save(out / "runs" / f"{case}_{name}")
            results[(name, case)] = r
            plot_result(r, figures)
        plot_comparison([results[(m, case)] for m in methods], figures / f"{case}_comparison.png")
    sw = sweep("case1", episodes=sweep_episodes, seed=seed, **overrides)
    sw.save(out / "sweep_case1.json")
    plot_sweep(sw, figures / "case1_sweep.png", references={m: results[(m, "case1")] for m in learned})

    t_init = ["| method | T_init, ours (s) | never confirmed | T_init, paper (s) |", "|---|---|---|---|"]
    for m in METHODS:
        agg = results[(m, "case1")].aggregate
        t_init.append(f"| {m} | {agg['t_init_s']:.3g} | {agg['never_confirmed']:.2g} | {PAPER_T_INIT_S[m]:.2f} |")
    latency = ["| method | µs per decision per radar (batched over episodes) | paper |", "|---|---|---|"]
    for m in METHODS:
        paper = {"CDRL-DDPG": "1.9 ms", "CDRL-DQL": "1.9 ms", "OA": "5.4 ms"}.get(m, "–")
        latency.append(f"| {m} | {results[(m, 'case1')].decision_latency_us:.3g} | {paper} |")
    text = "\n".join(
        [
            "# Reproduction: CDRL-DDPG, CDRL-DQL, EA, DA and OA",
            "",
            f"{episodes} episodes per cell (episode 0 is the frozen case episode), seed {seed}; mean ± 95 % half-width;",
            "the paper's value in parentheses (its Case III column is shown beside both arc speeds).",
            "",
            "## Utility per slot",
            "",
            utility_table(results),
            "",
            "## Case I: track initiation time",
            "",
            "\n".join(t_init),
            "",
            "## Mean budget fraction Σ τ / T0 (Θmax = 0.9)",
            "",
            metric_table(results, "budget_fraction", ".4f"),
            "",
            "## Weighted tracking cost per slot (m²)",
            "",
            metric_table(results, "tracking_cost", ".3g"),
            "",
            "## Missed targets per slot",
            "",
            metric_table(results, "n_miss", ".3f"),
            "",
            "## Decision latency (Case I)",
            "",
            "\n".join(latency),
            "",
        ]
    )
    (out / "reproduction.md").write_text(text)
    summary = [
        {
            "method": m,
            "case": c,
            **{k: r.aggregate[k].as_dict() for k in ("utility", "tracking_cost", "n_miss", "t_init_s", "budget_fraction")},
            "decision_latency_us": r.decision_latency_us,
        }
        for (m, c), r in results.items()
    ]
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    print(text)
    return out / "reproduction.md"


def ship(runs: Path = Path("runs")) -> Path:
    """Copies ``runs/{ddpg,dqn}`` checkpoints and logs into the package's ``pretrained/`` and
    writes ``TRAINING.md`` there: command, seed, wall time, machine."""
    import datetime
    import os
    import platform

    from cdrl.agents import checkpoint

    target = Path(pretrained.__file__).parent
    lines = [
        "# The shipped agents",
        "",
        "Each was trained with the default command below, from a clean checkout, on the machine named.",
        "",
    ]
    for name, title in (("ddpg", "CDRL-DDPG"), ("dqn", "CDRL-DQL")):
        shutil.copy(runs / name / "checkpoint.pt", target / f"{name}.pt")
        shutil.copy(runs / name / "log.csv", target / f"{name}_log.csv")
        state = checkpoint.load(target / f"{name}.pt")
        cfg = state["config"]
        lines += [
            f"## {title} (`{name}.pt`)",
            "",
            f"- command: `cdrl train --algo {name} --scenario {cfg['scenario']} --seed {cfg['seed']} --out runs/{name}`",
            f"- env steps {state['env_steps']:,} over {cfg['num_envs']} envs, {state['updates']:,} gradient updates",
            f"- wall time {state['wall_s'] / 60:.1f} min, while the other agent trained on the other core",
            f"- machine: {platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, torch {__import__('torch').__version__}",
            f"- date: {datetime.date.today().isoformat()}",
            f"- training log: `{name}_log.csv` (learning curves: `cdrl plot` on a folder holding it as `log.csv`)",
            "",
        ]
    path = target / "TRAINING.md"
    path.write_text("\n".join(lines))
    return path
