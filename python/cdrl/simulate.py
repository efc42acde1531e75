"""Simulate one scenario under a baseline allocation rule; print its metrics, plot its dwells.

``python -m cdrl --scenario case1 --policy ea`` (the README's main command) runs the frozen
Case I episode under equal allocation, prints utility, tracking cost, missed targets, budget
fraction and track-initiation time, and saves the dwell-time allocation to
``results/case1_ea_dwell.png``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cdrl.envs.vector import RadarVectorEnv


@dataclass
class Episode:
    """Per-slot time series of one episode."""

    scenario: str
    policy: str
    revisit_interval_s: float
    dwell_s: np.ndarray  # (slots, N) executed dwell per track slot
    utility: np.ndarray  # (slots,)
    tracking_cost: np.ndarray  # (slots,) Σ w c, m²
    n_miss: np.ndarray  # (slots,)
    budget_fraction: np.ndarray  # (slots,)
    initiation_slots: np.ndarray  # T_init of each confirmed true target, slots

    def summary(self) -> dict[str, float]:
        """Means over the episode."""
        t_init = float(self.initiation_slots.mean()) if self.initiation_slots.size else float("nan")
        return {
            "utility": float(self.utility.mean()),
            "tracking_cost_m2": float(self.tracking_cost.mean()),
            "n_miss": float(self.n_miss.mean()),
            "budget_fraction": float(self.budget_fraction.mean()),
            "t_init_slots": t_init,
            "t_init_s": t_init * self.revisit_interval_s,
            "confirmed_targets": float(self.initiation_slots.size),
        }


def simulate(
    scenario: str = "case1", policy: str = "ea", track_fraction: float = 0.9, seed: int = 0, progress: bool = True
) -> Episode:
    """Runs one full episode of ``scenario`` with baseline ``policy`` (``ea``, ``da``, ``oa``)."""
    env = RadarVectorEnv(1, scenario, seed=seed, num_threads=1)
    n, slots = env.scenario.max_tracks, env.scenario.episode_slots
    env.reset(seed=seed)
    dwell = np.zeros((slots, n))
    series = {k: np.zeros(slots) for k in ("utility", "tracking_cost", "n_miss", "budget_fraction")}
    inits: list[int] = []
    for t in tqdm(range(slots), desc=f"{scenario} / {policy}", unit="slot", disable=not progress, leave=False):
        obs, _, _, _, info = env.step(env.baseline_actions(policy, track_fraction))
        dwell[t] = obs[0, n : 2 * n]
        for key, values in series.items():
            values[t] = info[key][0]
        ids, init = info["confirmed_target_id"][0], info["confirmed_initiation_slots"][0]
        inits.extend(int(s) for i, s in zip(ids, init, strict=False) if i >= 0 and s >= 0)
    return Episode(scenario, policy, env.scenario.revisit_interval_s, dwell, initiation_slots=np.array(inits), **series)


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average along axis 0 (shorter windows at the start)."""
    c = np.cumsum(np.concatenate([np.zeros((1, *x.shape[1:])), x]), axis=0)
    k = np.minimum(np.arange(1, len(x) + 1), window).reshape(-1, *([1] * (x.ndim - 1)))
    idx = np.arange(1, len(x) + 1)
    return (c[idx] - c[idx - k.ravel()]) / k


def plot_dwell(episode: Episode, path: Path, window: int = 100) -> Path:
    """Stacked area of the dwell per track slot plus the scan time, moving-averaged."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = episode.revisit_interval_s
    dwell = moving_average(episode.dwell_s, window)
    scan = t0 - dwell.sum(axis=1)
    fig, ax = plt.subplots(figsize=(9, 4.6))
    labels = [f"track slot {k + 1}" for k in range(dwell.shape[1])] + ["scan"]
    ax.stackplot(np.arange(len(scan)), *dwell.T, scan, labels=labels, alpha=0.85)
    ax.set_xlim(0, len(scan))
    ax.set_ylim(0, t0)
    ax.set_xlabel(f"slot index t (one slot = {t0:.1f} s)")
    ax.set_ylabel(f"time in slot (s), {window}-slot moving average")
    ax.set_title(f"{episode.scenario}: dwell-time allocation under {episode.policy.upper()}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=len(labels), frameon=False)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="cdrl", description="Simulate a scenario under a baseline allocation rule.")
    parser.add_argument("--scenario", default="case1", help="scenario name (train, case1, ...) or .toml path")
    parser.add_argument("--policy", default="ea", choices=["ea", "da", "oa"], help="baseline allocation rule")
    parser.add_argument("--track-fraction", type=float, default=0.9, help="tracking budget δ as a fraction of T0")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("results"), help="folder for the plot")
    args = parser.parse_args(argv)
    episode = simulate(args.scenario, args.policy, args.track_fraction, args.seed)
    s = episode.summary()
    print(f"{args.scenario} under {args.policy.upper()} (δ = {args.track_fraction}), {len(episode.utility)} slots:")
    print(f"  mean utility per slot        {s['utility']:.4g}")
    print(f"  mean weighted tracking cost  {s['tracking_cost_m2']:.4g} m²")
    print(f"  mean missed targets          {s['n_miss']:.4f}")
    print(f"  mean budget fraction         {s['budget_fraction']:.4f}")
    t_init = f"{s['t_init_slots']:.2f} slots = {s['t_init_s']:.2f} s"
    print(f"  mean T_init                  {t_init} over {int(s['confirmed_targets'])} confirmed targets")
    path = plot_dwell(episode, args.out / f"{Path(args.scenario).stem}_{args.policy}_dwell.png")
    print(f"  dwell-time plot              {path}")
