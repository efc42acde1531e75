"""Figures from saved results (matplotlib, PNG). Plots read results; they never run envs.

Every figure has a title, axis labels with units and a legend; time series are smoothed with a
trailing moving average whose window the axis label states, as in the paper's figures.
"""

from __future__ import annotations

import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle
from matplotlib.ticker import EngFormatter, MaxNLocator, SymmetricalLogLocator

from cdrl import files, statistics
from cdrl.evaluation import EvaluationResult, SweepResult

WINDOW = 100


def moving_average(x: np.ndarray, window: int = WINDOW) -> np.ndarray:
    """Trailing moving average along axis 0 (shorter windows at the start)."""
    x = np.asarray(x, dtype=np.float64)
    c = np.cumsum(np.concatenate([np.zeros((1, *x.shape[1:])), x]), axis=0)
    idx = np.arange(1, len(x) + 1)
    k = np.minimum(idx, window)
    return (c[idx] - c[idx - k]) / k.reshape(-1, *([1] * (x.ndim - 1)))


def _legend(ax: plt.Axes, **kwargs: object) -> None:
    """A legend, if anything on ``ax`` is labelled (a short episode may hold no target)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)  # type: ignore[arg-type]


def _save(fig: plt.Figure, path: str | Path) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    files.write_with(p, lambda tmp: fig.savefig(tmp, dpi=110, format=p.suffix.lstrip(".") or "png"))
    plt.close(fig)
    return p


def _slot_xlabel(ax: plt.Axes, revisit_interval_s: float) -> None:
    ax.set_xlabel(f"slot index t (one slot = {revisit_interval_s:g} s)")


def _truth_by_target(result: EvaluationResult) -> dict[int, np.ndarray]:
    rows = result.series.get("truth_slot_id_x_y", np.zeros((0, 4)))
    return {int(i): rows[rows[:, 1] == i] for i in np.unique(rows[:, 1])}


def plot_trajectories(result: EvaluationResult, path: str | Path) -> Path:
    """Target trajectories around the radar, with the asset (Case II) and the interference
    regions (Case IV) when the scenario has them."""
    cfg = result.recorded_features
    fig, ax = plt.subplots(figsize=(6, 6))
    for region, color in zip(cfg["interference"], ("tab:red", "gold", "tab:purple", "tab:brown"), strict=False):
        w, h = region["x_max_m"] - region["x_min_m"], region["y_max_m"] - region["y_min_m"]
        ax.add_patch(
            Rectangle(
                (region["x_min_m"] / 1e3, region["y_min_m"] / 1e3),
                w / 1e3,
                h / 1e3,
                alpha=0.25,
                color=color,
                label=f"interference ×{region['noise_factor']:g}",
            )
        )
    for target, rows in _truth_by_target(result).items():
        (line,) = ax.plot(rows[:, 2] / 1e3, rows[:, 3] / 1e3, label=f"target {target}")
        ax.plot(rows[0, 2] / 1e3, rows[0, 3] / 1e3, "o", color=line.get_color())
    ax.plot(0, 0, "k^", markersize=10, label="radar")
    if cfg["weights"].get("kind") == "asset":
        asset = cfg["weights"]["asset_position_m"]
        ax.plot(asset[0] / 1e3, asset[1] / 1e3, "ks", markersize=9, label="asset")
    ax.add_patch(plt.Circle((0, 0), 20.0, fill=False, linestyle=":", color="gray"))
    ax.set_xlim(-21, 21)
    ax.set_ylim(-21, 21)
    ax.set_aspect("equal")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.set_title(f"{result.scenario}: target trajectories (dots: first position)")
    _legend(ax, fontsize=8, loc="upper right")
    return _save(fig, path)


def plot_crossings(results: Sequence[EvaluationResult], path: str | Path, near_m: float = 500.0) -> Path:
    """The meeting targets of each crossing case (each result's recorded episode 0), zoomed on
    where they meet: the targets that come within ``near_m`` of another, their paths in km with
    a dot every 200 slots and a star at their closest approach (docs/model.md §11)."""
    cols = 2
    rows_n = max(1, -(-len(results) // cols))
    fig, axes = plt.subplots(rows_n, cols, figsize=(5.2 * cols, 4.6 * rows_n), squeeze=False)
    for ax, result in zip(axes.ravel(), results, strict=False):
        paths = _truth_by_target(result)
        ids = sorted(paths)
        near: set[int] = set()
        closest: tuple[float, np.ndarray] = (np.inf, np.zeros(2))
        for a in ids:
            for b in ids:
                if a < b:
                    pa, pb = paths[a], paths[b]
                    common, ia, ib = np.intersect1d(pa[:, 0], pb[:, 0], return_indices=True)
                    if len(common) == 0:
                        continue
                    d = np.hypot(pa[ia, 2] - pb[ib, 2], pa[ia, 3] - pb[ib, 3])
                    if d.min() < near_m:
                        near |= {a, b}
                        k = int(np.argmin(d))
                        if d[k] < closest[0]:
                            closest = (float(d[k]), (pa[ia[k], 2:4] + pb[ib[k], 2:4]) / 2.0)
        for target in sorted(near):
            rows = paths[target]
            (line,) = ax.plot(rows[:, 2] / 1e3, rows[:, 3] / 1e3, label=f"target {target}")
            marks = rows[(rows[:, 0] % 200) == 0]
            ax.plot(marks[:, 2] / 1e3, marks[:, 3] / 1e3, ".", color=line.get_color())
        if near:
            ax.plot(closest[1][0] / 1e3, closest[1][1] / 1e3, "k*", markersize=12, label=f"closest {closest[0]:.0f} m")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x (km)")
        ax.set_ylabel("y (km)")
        ax.set_title(result.scenario, fontsize=10)
        _legend(ax, fontsize=7, loc="best")
    for ax in axes.ravel()[len(results) :]:
        ax.set_visible(False)
    fig.suptitle("Crossing cases: the targets that meet (dots every 200 slots)")
    return _save(fig, path)


def plot_distances(result: EvaluationResult, path: str | Path) -> Path:
    """True distance of each target to the radar over the episode."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for target, rows in _truth_by_target(result).items():
        ax.plot(rows[:, 0], np.hypot(rows[:, 2], rows[:, 3]) / 1e3, label=f"target {target}")
    ax.set_xlim(0, result.slots)
    _slot_xlabel(ax, result.revisit_interval_s)
    ax.set_ylabel("distance to the radar (km)")
    ax.set_title(f"{result.scenario}: targets' distances to the radar")
    _legend(ax, fontsize=8)
    return _save(fig, path)


def plot_dwell(result: EvaluationResult, path: str | Path, window: int = WINDOW) -> Path:
    """Dwell time per track slot plus the scan time, stacked, moving-averaged."""
    t0 = result.revisit_interval_s
    dwell = moving_average(result.series["dwell_s"], window)
    scan = np.clip(t0 - dwell.sum(axis=1), 0.0, t0)
    fig, ax = plt.subplots(figsize=(9, 4.6))
    labels = [f"track slot {k + 1}" for k in range(dwell.shape[1])] + ["scan"]
    ax.stackplot(np.arange(len(scan)), *dwell.T, scan, labels=labels, alpha=0.85)
    ax.set_xlim(0, len(scan))
    ax.set_ylim(0, t0)
    _slot_xlabel(ax, t0)
    ax.set_ylabel(f"time in slot (s), {window}-slot moving average")
    ax.set_title(f"{result.scenario}: dwell-time allocation of {result.policy}")
    _legend(ax, loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=len(labels), frameon=False)
    return _save(fig, path)


#: The method the comparison figure measures the others against, episode by episode.
REFERENCE_METHOD = "OA"


def _method_scores(results: Sequence[EvaluationResult], key: str) -> dict[str, np.ndarray]:
    """Each method's ``(runs, episodes)`` per-episode ``key``: the results of one policy name are
    its seeds' runs (in the order first met); every row is cut to the episodes all results hold."""
    episodes = min(r.episodes for r in results)
    rows: dict[str, list[np.ndarray]] = {}
    for r in results:
        rows.setdefault(r.policy, []).append(np.asarray(r.per_episode[key][:episodes], dtype=np.float64))
    return {method: np.stack(runs) for method, runs in rows.items()}


def _short(value: float) -> str:
    """A point's label: whole numbers from 100 on (utilities of 1e4 m²), three digits beyond."""
    text = f"{value:.0f}" if 100 <= abs(value) < 1e7 else f"{value:.3g}"
    return text.replace("e+", "e").replace("-", "\N{MINUS SIGN}")


def _off_scale(points: dict[str, float]) -> set[str]:
    """The methods whose point lies so far from the others' (a diverged seed's utility of −1e13
    beside −1e4) that drawing it would flatten every other row: outside the points' quartiles
    widened by five interquartile spans."""
    values = np.array([v for v in points.values() if np.isfinite(v)])
    if len(values) < 4:
        return set()
    q1, q3 = np.percentile(values, [25, 75])
    span = max(q3 - q1, 1e-6 * float(np.abs(values).max()))
    return {m for m, v in points.items() if np.isfinite(v) and not q1 - 5 * span <= v <= q3 + 5 * span}


def _interval_panel(ax: plt.Axes, estimates: dict[str, statistics.Estimate], rows: list[str], xlabel: str) -> None:
    """One point with its 95 % interval per method, at its row of ``rows`` (colour ``C<row>``),
    each point's value printed above it; a point far off the others' scale (:func:`_off_scale`)
    is an arrowhead at the axis' edge with its value."""
    far = _off_scale({m: e.mean for m, e in estimates.items()})
    for name, e in estimates.items():
        if name in far:
            continue
        k = rows.index(name)
        xerr = np.nan_to_num([[e.mean - e.low], [e.high - e.mean]])  # a single value: no bar
        ax.errorbar(e.mean, k, xerr=xerr, fmt="o", color=f"C{k}", capsize=4, markersize=6, label=name)
        ax.annotate(_short(e.mean), (e.mean, k), xytext=(0, 7), textcoords="offset points", ha="center", fontsize=8)
    ax.margins(x=0.12, y=0.12)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    low, high = ax.get_xlim()
    for name in far:
        k, value = rows.index(name), estimates[name].mean
        edge, marker, align = (low, "<", "left") if value < low else (high, ">", "right")
        ax.errorbar(edge, k, fmt=marker, color=f"C{k}", markersize=9, label=name, clip_on=False)
        text = f"{_short(value)}: off the scale"
        ax.annotate(text, (edge, k), xytext=(0, 8), textcoords="offset points", ha=align, fontsize=8, color=f"C{k}")
    ax.set_xlim(low, high)
    ax.set_xlabel(xlabel)
    ax.grid(axis="x", alpha=0.3)


def _comparison_panels(results: Sequence[EvaluationResult]) -> list[tuple[dict[str, statistics.Estimate], str]]:
    """The comparison's panels, each the methods' estimates and the x-axis label: the utility's
    IQM; the IQM of its difference to OA's on the same episode (when OA and another method are
    among ``results`` and every result ran the same evaluation seed, so that episode k is the
    same episode for all); the missed targets' mean."""
    utility, n_miss = _method_scores(results, "utility"), _method_scores(results, "n_miss")
    ref = REFERENCE_METHOD
    panels = [({m: statistics.iqm(s) for m, s in utility.items()}, "utility per slot U (m²)\nIQM; higher is better")]
    if ref in utility and len(utility) > 1 and len({r.seed for r in results}) == 1:
        paired = utility[ref].mean(axis=0)
        differences = {m: statistics.iqm(s - paired) for m, s in utility.items() if m != ref}
        panels.append((differences, f"U − {ref}'s U on the same episode (m²)\nIQM; right of the dashed line beats {ref}"))
    panels.append(({m: statistics.mean(s) for m, s in n_miss.items()}, "missed targets N_miss per slot\nmean; lower is better"))
    return panels


def plot_comparison(results: Sequence[EvaluationResult], path: str | Path) -> Path:
    """The methods on one scenario side by side, one row per method (the results of one policy
    name are its seeds, pooled): the utility per slot's IQM, its difference to OA's on the same
    episode and the missed targets' mean (:func:`_comparison_panels`), each with its 95 %
    stratified-bootstrap interval (:mod:`cdrl.statistics`: seeds resampled within episodes; a
    single run's episodes resampled)."""
    runs = {m: len(s) for m, s in _method_scores(results, "utility").items()}
    rows = list(runs)
    panels = _comparison_panels(results)
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 1.5 + 0.5 * len(rows)), sharey=True)
    for ax, (estimates, label) in zip(axes, panels, strict=True):
        _interval_panel(ax, estimates, rows, label)
        if REFERENCE_METHOD in rows and REFERENCE_METHOD not in estimates:  # the difference panel
            k = rows.index(REFERENCE_METHOD)
            ax.axvline(0.0, color=f"C{k}", linestyle="--", linewidth=1)
            ax.annotate(f"{REFERENCE_METHOD} (0)", (0.0, k), xytext=(4, 0), textcoords="offset points", va="center", fontsize=8)
    axes[0].set_yticks(range(len(rows)), [m if runs[m] == 1 else f"{m} ({runs[m]} seeds)" for m in rows])
    axes[0].invert_yaxis()
    episodes = min(r.episodes for r in results)
    fig.suptitle(
        f"{results[0].scenario}: the methods over {episodes} episodes\n"
        "points: IQM or mean; bars: 95 % bootstrap intervals (seeds resampled within episodes; a single run's episodes)",
        fontsize=10,
    )
    return _save(fig, path)


def plot_weights(result: EvaluationResult, path: str | Path) -> Path:
    """Track weights over time, labelled by the target each slot follows (Case II)."""
    ids, weights = result.series["track_target_id"], result.series["track_weight"]
    fig, ax = plt.subplots(figsize=(9, 4))
    for target in sorted(set(np.unique(ids).tolist()) - {-1}):
        mask = ids == target  # a target is followed by at most one slot
        w = np.where(mask, weights, 0.0).sum(axis=1).astype(np.float64)
        w[~mask.any(axis=1)] = np.nan
        ax.plot(w, label=f"target {target}")
    ax.set_xlim(0, result.slots)
    _slot_xlabel(ax, result.revisit_interval_s)
    ax.set_ylabel("tracking weight w (gaps: untracked)")
    ax.set_title(f"{result.scenario}: weights assigned to tracked targets")
    _legend(ax, fontsize=8)
    return _save(fig, path)


_SWEEP_LABELS = {"utility": "utility per slot", "tracking_cost": "Σ w·c per slot (m²)", "t_init_s": "T_init (s)"}


def plot_sweep(sweep: SweepResult, path: str | Path, references: dict[str, EvaluationResult] | None = None) -> Path:
    """The δ sweep: utility, tracking cost and T_init of each baseline against δ, with
    learned methods (``references``) as horizontal lines."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, key in zip(axes, ("utility", "tracking_cost", "t_init_s"), strict=True):
        for rule, metrics in sweep.metrics.items():
            values = np.array(metrics[key], dtype=np.float64)
            ax.plot(sweep.fractions, values[:, 0], "o-", label=rule)
            ax.fill_between(sweep.fractions, values[:, 1], values[:, 2], alpha=0.2)
        for name, ref in (references or {}).items():
            ax.axhline(ref.aggregate[key].mean, linestyle="--", label=name)
        ax.set_xlabel("track fraction δ")
        ax.set_ylabel(_SWEEP_LABELS[key])
        _legend(ax, fontsize=8)
    fig.suptitle(f"{sweep.scenario}: baselines as δ varies ({sweep.episodes} episodes each, 95 % bands)")
    return _save(fig, path)


def plot_result(result: EvaluationResult, directory: str | Path) -> list[Path]:
    """Every single-result figure of ``result`` into ``directory``."""
    d = Path(directory)
    stem = f"{result.scenario}_{result.policy}"
    paths = [plot_dwell(result, d / f"{stem}_dwell.png")]
    if "truth_slot_id_x_y" in result.series:
        paths += [plot_trajectories(result, d / f"{result.scenario}_trajectories.png")]
        paths += [plot_distances(result, d / f"{result.scenario}_distances.png")]
    if result.recorded_features["weights"].get("kind") == "asset":
        paths.append(plot_weights(result, d / f"{stem}_weights.png"))
    return paths


_CURVES = (
    ("utility", "utility per slot U (m²)"),
    ("tracking_cost", "weighted tracking cost Σ w·c per slot (m²)"),
    ("n_miss", "missed targets N_miss per slot"),
    ("budget_fraction", "budget used Σ τ / T0 (fraction of T0)"),
    ("lagrange_multiplier", "λ, the budget's dual variable\n(mean over slots, log scale)"),
)
_CURVE_NOTE = (
    "Training: means over the slots since the previous log row, on the exploring training envs. "
    "Held-out evaluation: the greedy policy on episodes training never sees (the same ones at every row).",
    "λ prices the budget in the reward, r = U − λ (Σ τ / T0 − Θmax). It restarts at λ0 every episode and "
    "falls towards 0 while the policy spends under Θmax: a flat, small held-out λ means the policy keeps "
    "under budget from an episode's first slots.",
)


def _run_scenarios(config: Mapping[str, Any] | None) -> str:
    """What a run trained and was evaluated on, from its config (a checkpoint's, as a dict)."""
    if not config or "scenario" not in config:
        return "training scenario not recorded"
    held_out = config.get("eval_scenario") or config["scenario"]
    size = [f"{config['eval_episodes']} episodes"] if "eval_episodes" in config else []
    size += [f"{config['eval_slots']} slots each"] if "eval_slots" in config else []
    return f"trained on {config['scenario']}; held-out evaluation on {held_out}" + (f" ({', '.join(size)})" if size else "")


def _curves(ax: plt.Axes, runs: Sequence[Mapping[str, list[float]]], column: str, style: str, color: str, name: str) -> None:
    """``column`` of every run against its env steps: one line for one run; for several, a thin
    line per seed and their median bold."""
    curves = [(np.asarray(r["env_steps"]), np.asarray(r[column])) for r in runs if column in r]
    if len(curves) == 1:
        ax.plot(*curves[0], style, color=color, marker="o" if style == "--" else None, markersize=3, label=name)
    elif curves:
        length = min(len(c[1]) for c in curves)
        for steps, values in curves:
            ax.plot(steps[:length], values[:length], style, linewidth=0.6, alpha=0.4, color=color)
        median = np.median(np.stack([v[:length] for _, v in curves]), axis=0)
        label = f"{name}: median of {len(curves)} seeds (thin: each seed)"
        ax.plot(curves[0][0][:length], median, style, linewidth=2, color=color, label=label)


def _log_axis(ax: plt.Axes) -> None:
    """λ's axis: symlog (λ's means span 0 to 1e5 across runs, and a λ of 0 stays drawn), ticks at
    1, 2 and 5 per decade, at every digit where the data span less than a decade and a half."""
    ax.set_yscale("symlog", linthresh=1.0)
    low, high = ax.get_ylim()
    narrow = high <= 1.0 or high / max(low, 1.0) < 30.0
    subs = tuple(float(d) for d in range(1, 10)) if narrow else (1.0, 2.0, 5.0)
    ax.yaxis.set_major_locator(SymmetricalLogLocator(base=10, linthresh=1.0, subs=subs))
    ax.yaxis.set_major_formatter(EngFormatter(sep=""))


def plot_learning_curves(
    logs: Mapping[str, list[float]] | Sequence[Mapping[str, list[float]]],
    path: str | Path,
    title: str,
    budget_limit: float = 0.9,
    config: Mapping[str, Any] | None = None,
) -> Path:
    """Training (mean since the previous log row) and held-out evaluation metrics against env
    steps, from one run's ``log.csv`` or several seeds' (one thin line per seed, the median
    across seeds bold), in a 2 × 3 grid whose last cell holds the legend and what the curves
    are. ``config`` (the run's, as a dict: a checkpoint's ``"config"``) names the training and
    held-out scenarios under ``title``."""
    runs = [logs] if isinstance(logs, Mapping) else list(logs)
    fig, grid = plt.subplots(2, 3, figsize=(12.5, 7.4))
    axes, note = grid.ravel()[:5], grid.ravel()[5]
    for ax, (key, label) in zip(axes, _CURVES, strict=True):
        eval_key = "eval_lambda_mean" if key == "lagrange_multiplier" else f"eval_{key}"
        _curves(ax, runs, f"train_{key}", "-", "C0", "training")
        _curves(ax, runs, eval_key, "--", "C1", "held-out evaluation")
        if key == "budget_fraction":
            ax.axhline(budget_limit, color="gray", linestyle=":", label=f"Θmax = {budget_limit:g}")
        if key == "lagrange_multiplier":
            _log_axis(ax)
        elif key in ("utility", "tracking_cost"):
            ax.yaxis.set_major_formatter(EngFormatter(sep=""))  # m² to 1e6: 200k, not an offset
        ax.xaxis.set_major_formatter(EngFormatter(sep=""))
        ax.set_xlabel("env steps per seed")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    handles: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    note.axis("off")
    if handles:
        note.legend(list(handles.values()), list(handles), loc="upper left", fontsize=8, frameon=False)
    text = "\n\n".join(textwrap.fill(paragraph, 62) for paragraph in _CURVE_NOTE)
    note.text(0.0, 0.0, text, transform=note.transAxes, fontsize=8, va="bottom")
    fig.suptitle(f"{title}\n{_run_scenarios(config)}")
    return _save(fig, path)


def plot_performance_profiles(
    profiles: dict[str, tuple[np.ndarray, np.ndarray]], thresholds: np.ndarray, path: str | Path, title: str
) -> Path:
    """Score-distribution performance profiles (rliable): the fraction of a method's seed ×
    episode utilities above each threshold, with 95 % bootstrap bands; higher and further right
    is better."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for k, (name, (points, band)) in enumerate(profiles.items()):
        ax.plot(thresholds, points, color=f"C{k}", label=name)
        ax.fill_between(thresholds, band[0], band[1], color=f"C{k}", alpha=0.2)
    ax.set_xlabel("utility threshold u (utility per slot, m²)")
    ax.set_ylabel("fraction of runs (seed × episode) with utility > u")
    ax.set_title(title)
    _legend(ax, fontsize=8)
    return _save(fig, path)
