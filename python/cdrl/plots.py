"""Figures from saved results (matplotlib, PNG). Plots read results; they never run envs.

Every figure has a title, axis labels with units and a legend; time series are smoothed with a
trailing moving average whose window the axis label states, as in the paper's figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from cdrl import files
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


def plot_comparison(results: Sequence[EvaluationResult], path: str | Path, window: int = WINDOW) -> Path:
    """Utility and weighted tracking cost over time for several methods on one scenario."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for r in results:
        top.plot(moving_average(r.series["utility"], window), label=r.policy)
        bottom.plot(moving_average(r.series["tracking_cost"], window), label=r.policy)
    top.set_ylabel(f"utility U_t, {window}-slot average")
    bottom.set_ylabel(f"Σ w·c (m²), {window}-slot average")
    _slot_xlabel(bottom, results[0].revisit_interval_s)
    top.set_title(f"{results[0].scenario}: utility and tracking cost by method")
    _legend(top, fontsize=8)
    _legend(bottom, fontsize=8)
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
    ("utility", "utility per slot"),
    ("tracking_cost", "Σ w·c per slot (m²)"),
    ("n_miss", "N_miss per slot"),
    ("budget_fraction", "budget fraction Σ τ/T0"),
    ("lagrange_multiplier", "λ"),
)


def plot_learning_curves(
    logs: dict[str, list[float]] | Sequence[dict[str, list[float]]], path: str | Path, title: str, budget_limit: float = 0.9
) -> Path:
    """Training (mean since the previous log row) and held-out evaluation metrics against env
    steps, from one run's ``log.csv`` or several seeds' (one thin line per seed, the median
    across seeds bold)."""
    runs = [logs] if isinstance(logs, dict) else list(logs)
    fig, axes = plt.subplots(1, 5, figsize=(20, 3.8))
    for ax, (key, label) in zip(axes, _CURVES, strict=True):
        eval_key = "eval_lambda_mean" if key == "lagrange_multiplier" else f"eval_{key}"
        for column, style, name in ((f"train_{key}", "-", "training"), (eval_key, "--", "held-out evaluation")):
            curves = [(np.asarray(r["env_steps"]), np.asarray(r[column])) for r in runs if column in r]
            if not curves:
                continue
            if len(curves) == 1:
                ax.plot(*curves[0], style, marker="o" if style == "--" else None, label=name)
                continue
            length = min(len(c[1]) for c in curves)
            for steps, values in curves:
                ax.plot(steps[:length], values[:length], style, linewidth=0.6, alpha=0.4, color="C0" if style == "-" else "C1")
            median = np.median(np.stack([v[:length] for _, v in curves]), axis=0)
            ax.plot(
                curves[0][0][:length],
                median,
                style,
                linewidth=2,
                color="C0" if style == "-" else "C1",
                label=f"{name} (median of {len(curves)} seeds)",
            )
        if key == "budget_fraction":
            ax.axhline(budget_limit, color="gray", linestyle=":", label="Θmax")
        ax.set_xlabel("env steps (per seed)")
        ax.set_ylabel(label)
        _legend(ax, fontsize=8)
    fig.suptitle(title)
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
    ax.set_xlabel("utility per slot τ")
    ax.set_ylabel("fraction of runs with utility > τ")
    ax.set_title(title)
    _legend(ax, fontsize=8)
    return _save(fig, path)
