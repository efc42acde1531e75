"""Calibrates the tracking SNR0 on the paper's Case I table and writes ``docs/snr0-calibration.md``.

Run from the repository root::

    python python/cdrl/scenarios/calibrate_snr0.py

The paper does not give SNR0 (docs/model.md §3). Every tracking cost scales with 1/SNR0, while
the miss penalty β does not, so SNR0 sets how a tracked target's cost compares with β. This
script evaluates EA, DA and OA on Case I for a grid of SNR0 values and scores each by the
squared log-ratio of DA's and OA's utility to the paper's (−1.94e4 and −1.82e4). EA is reported
but not fitted: at the fit it is 11 % above the paper's −2.42e4, and no SNR0 brings all three
together, since their ratios hardly move with SNR0. The default, 2.66 (4.25 dB), is the best of
the grid: DA within 0.1 % and OA within 1 % of the paper.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cdrl import evaluate, scenarios
from cdrl.baselines import baseline

PAPER = {"EA": -2.42e4, "DA": -1.94e4, "OA": -1.82e4}
FITTED = ("DA", "OA")
GRID = (1.0, 1.5, 2.0, 2.33, 2.66, 3.0, 3.5, 4.0)
EPISODES = 2


def utilities(snr0: float) -> dict[str, float]:
    scen = scenarios.load("case1", measurement={"snr0": snr0})
    out = {}
    for rule in ("ea", "da", "oa"):
        r = evaluate(baseline(rule), scen, episodes=EPISODES, seed=0, record_series=False, progress=False)
        out[rule.upper()] = float(np.mean(r.per_episode["utility"]))
    return out


def main() -> Path:
    rows = []
    for snr0 in GRID:
        u = utilities(snr0)
        loss = sum(math.log(u[m] / PAPER[m]) ** 2 for m in FITTED)
        rows.append((snr0, u, loss))
    best = min(rows, key=lambda r: r[2])
    lines = [
        "# SNR0 calibration on the paper's Case I table",
        "",
        "Written by `python python/cdrl/scenarios/calibrate_snr0.py` (EA, DA and OA on Case I, "
        f"{EPISODES} episodes each, seed 0; utility per slot). Loss: Σ over DA and OA of "
        "log(ours / paper)². The default `measurement.snr0` is the grid's best value; "
        "`measurement.snr0 = 1` (0 dB) stays available as an override.",
        "",
        "| SNR0 (linear) | SNR0 (dB) | EA | DA | OA | loss |",
        "|---|---|---|---|---|---|",
    ]
    for snr0, u, loss in rows:
        mark = " **(best)**" if snr0 == best[0] else ""
        lines.append(
            f"| {snr0:g}{mark} | {10 * math.log10(snr0):.2f} | {u['EA']:.4g} | {u['DA']:.4g} | {u['OA']:.4g} | {loss:.4f} |"
        )
    lines += ["| paper | – | " + " | ".join(f"{PAPER[m]:.4g}" for m in ("EA", "DA", "OA")) + " | – |", ""]
    path = Path(__file__).resolve().parents[3] / "docs" / "snr0-calibration.md"
    path.write_text("\n".join(lines))
    return path


if __name__ == "__main__":
    print(main())
