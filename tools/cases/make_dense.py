"""Writes the dense scenarios: more track slots and the targets to fill them (docs/model.md §10).

The paper's radar has five track slots and, in its spawn model, about one target at a time.
These scenarios keep the paper's radar and its spawn model (range 5–15 km, speed 0.5–2 m/s,
uniform azimuth and heading, the 3000-slot age limit, exit at 20 km) and change only what a
denser sky needs, as a radar engineer would size it:

- **N track slots and about 0.8 N targets.** The scene holds ``OCCUPANCY`` × N targets on
  average, so the time budget, not the slot count, is what binds, and now and then more
  targets than slots arrive. The spawn model tries every ``INTERVAL_SLOTS`` slots with the
  probability that holds that mean: ``p = 0.8 N · INTERVAL_SLOTS / L``, where L is the mean
  lifetime (slots) of a spawn-model target, the smaller of its age limit and the slots until it
  passes 20 km (computed here over ``LIFETIME_SAMPLES`` draws, without process noise).
- **As many initiation buffers as track slots** (docs/model.md's 10 is sized for five slots).
- **Frozen test episodes start in progress.** ``dense_<N>`` holds 0.8 N targets at slot 0,
  each with a remaining life drawn from U[1, 3000] slots, then the spawn model's arrivals:
  born together at slot 0, they would all reach their age limit at slot 3000 and empty the sky
  at once. Like Case I, each is one seeded draw written out as a target list, so every
  method sees the same episode: the first of the numpy seeds 1000 N, 1000 N + 1, … whose
  episode holds within 5 % of 0.8 N targets per slot on average (a draw of a dense sky varies
  by ±25 % in this), chosen by that property of the scene alone (:func:`frozen_seed`).
- ``dense_20_threat`` is ``dense_20``'s episode under Case II's asset weights and Case IV's two
  interference regions together.
- ``train_dense`` is the spawn model itself at N = 10 over 2000-slot episodes, starting with
  4–12 targets: a learner sees arrivals, departures and full slots, never a frozen episode.
- ``train_mixed`` spans the skies from the paper's to the dense ones at N = 10: episodes start
  with 1–12 targets (uniform) and the arrivals come at a third of ``train_dense``'s rate, so an
  episode's sky stays about as sparse or as dense as it started (a target lives ~2900 slots, an
  episode 2000). ``train_dense`` rarely holds fewer than four targets; the paper's cases hold
  one to three.

Run from the repository root to rewrite the files in ``python/cdrl/scenarios`` (they are
generated, never edited)::

    python -m tools.cases.make_dense
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdrl import files
from tools.cases import SCENARIOS

SLOTS = 10_000
T0_S = 2.5
INTERVAL_SLOTS = 10
OCCUPANCY = 0.8
MAX_AGE_SLOTS = 3000
EXIT_RANGE_M = 20_000.0
LIFETIME_SAMPLES = 200_000
#: The frozen episodes' track slots.
FROZEN_TRACKS = (10, 20, 30)
TRAIN_TRACKS = 10


@dataclass(frozen=True)
class Target:
    """A scripted target: appearance slot, position (m) and velocity (m/s) there, and its age
    limit in slots."""

    appear_slot: int
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    max_age_slots: int

    def toml(self) -> str:
        return (
            f"[[targets]]\nappear_slot = {self.appear_slot}\nposition_m = [{self.x_m:.3f}, {self.y_m:.3f}]\n"
            f"velocity_mps = [{self.vx_mps:.6f}, {self.vy_mps:.6f}]\nmax_age_slots = {self.max_age_slots}\n"
        )


def _spawn(rng: np.random.Generator, count: int) -> tuple[np.ndarray, ...]:
    """``count`` spawn-model states: x, y (m), vx, vy (m/s)."""
    r, az = rng.uniform(5000.0, 15000.0, count), rng.uniform(0.0, 2 * math.pi, count)
    v, heading = rng.uniform(0.5, 2.0, count), rng.uniform(0.0, 2 * math.pi, count)
    return r * np.cos(az), r * np.sin(az), v * np.cos(heading), v * np.sin(heading)


def mean_lifetime_slots(samples: int = LIFETIME_SAMPLES, seed: int = 0) -> float:
    """The mean lifetime (slots) of a spawn-model target: its age limit, or the slot at which
    its straight path passes the exit range if that comes first."""
    x, y, vx, vy = _spawn(np.random.default_rng(seed), samples)
    # |p + v t| = R: the positive root of (v·v) t² + 2 (p·v) t + (p·p − R²) = 0, t in seconds.
    a, b, c = vx * vx + vy * vy, 2 * (x * vx + y * vy), x * x + y * y - EXIT_RANGE_M**2
    t_exit = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return float(np.minimum(np.ceil(t_exit / T0_S), MAX_AGE_SLOTS).mean())


def spawn_probability(tracks: int, lifetime: float) -> float:
    """The spawn try's probability that holds ``OCCUPANCY × tracks`` targets on average."""
    return OCCUPANCY * tracks * INTERVAL_SLOTS / lifetime


def frozen_targets(tracks: int, seed: int, probability: float) -> list[Target]:
    """One in-progress episode of ``SLOTS`` slots: ``OCCUPANCY × tracks`` targets at slot 0 with
    remaining lives U[1, 3000] slots, then the spawn model's arrivals."""
    rng = np.random.default_rng(seed)
    present = round(OCCUPANCY * tracks)
    x, y, vx, vy = _spawn(rng, present)
    lives = rng.integers(1, MAX_AGE_SLOTS + 1, present)
    out = [Target(0, x[k], y[k], vx[k], vy[k], int(lives[k])) for k in range(present)]
    for slot in range(INTERVAL_SLOTS, SLOTS, INTERVAL_SLOTS):
        if rng.random() < probability:
            x, y, vx, vy = _spawn(rng, 1)
            out.append(Target(slot, x[0], y[0], vx[0], vy[0], MAX_AGE_SLOTS))
    return out


def mean_present(targets: list[Target]) -> float:
    """Targets alive per slot over the episode, by their straight paths (what the file holds
    before process noise)."""
    alive = np.zeros(SLOTS)
    for t in targets:
        steps = np.arange(SLOTS - t.appear_slot)
        inside = np.hypot(t.x_m + t.vx_mps * steps * T0_S, t.y_m + t.vy_mps * steps * T0_S) <= EXIT_RANGE_M
        # Gone at the first slot past the age limit or the exit range (it does not come back).
        last = min(t.max_age_slots, int(np.argmin(inside)) if not inside.all() else len(steps))
        alive[t.appear_slot : t.appear_slot + last] += 1
    return float(alive.mean())


def frozen_seed(tracks: int, probability: float) -> int:
    """The first seed ``1000 tracks + k`` whose episode holds within 5 % of ``OCCUPANCY ×
    tracks`` targets per slot on average."""
    goal = OCCUPANCY * tracks
    for k in range(1000):
        seed = 1000 * tracks + k
        if abs(mean_present(frozen_targets(tracks, seed, probability)) - goal) <= 0.05 * goal:
            return seed
    raise RuntimeError(f"no draw of 1000 holds {goal} targets on average")  # never met: 1 in 3 does


THREAT = (
    '\n[weights]\nkind = "asset"\nasset_position_m = [2500.0, -10000.0]\n'
    "\n[[interference]]\nx_min_m = 0.0\nx_max_m = 10000.0\ny_min_m = -10000.0\ny_max_m = 0.0\nnoise_factor = 7.0\n"
    "\n[[interference]]\nx_min_m = -5000.0\nx_max_m = 0.0\ny_min_m = 0.0\ny_max_m = 10000.0\nnoise_factor = 10.0\n"
)


def _radar(tracks: int) -> str:
    return f"\n[tracker]\nmax_tracks = {tracks}\n\n[initiation]\nmax_buffers = {tracks}\n"


def texts() -> dict[str, str]:
    """Every dense scenario file's text, by name."""
    lifetime = mean_lifetime_slots()
    out: dict[str, str] = {}
    p_train = spawn_probability(TRAIN_TRACKS, lifetime)
    out["train_dense"] = (
        f"# Dense training (docs/model.md §10): the spawn model at {TRAIN_TRACKS} track slots, a try every "
        f"{INTERVAL_SLOTS} slots with probability\n# {p_train:.6f} (about {OCCUPANCY * TRAIN_TRACKS:.0f} targets "
        f"at a time; mean lifetime {lifetime:.0f} slots); 2000-slot episodes from 4-12 targets.\n"
        "# Generated by tools/cases/make_dense.py; do not edit by hand.\n"
        'name = "train_dense"\n\n[time]\nepisode_slots = 2000\n\n'
        f"[spawn]\nenabled = true\ninterval_slots = {INTERVAL_SLOTS}\nprobability = {p_train:.6f}\n"
        "initial_targets_min = 4\ninitial_targets_max = 12\n" + _radar(TRAIN_TRACKS)
    )
    p_mixed = p_train / 3
    out["train_mixed"] = (
        f"# Mixed-density training (docs/model.md §10): {TRAIN_TRACKS} track slots, episodes from 1-12 targets "
        f"(uniform), a try every\n# {INTERVAL_SLOTS} slots with probability {p_mixed:.6f} (a third of train_dense's), "
        "so each episode's sky stays about as sparse\n# or as dense as it started; 2000-slot episodes. "
        "Generated by tools/cases/make_dense.py; do not edit by hand.\n"
        'name = "train_mixed"\n\n[time]\nepisode_slots = 2000\n\n'
        f"[spawn]\nenabled = true\ninterval_slots = {INTERVAL_SLOTS}\nprobability = {p_mixed:.6f}\n"
        "initial_targets_min = 1\ninitial_targets_max = 12\n" + _radar(TRAIN_TRACKS)
    )
    for tracks in FROZEN_TRACKS:
        probability = spawn_probability(tracks, lifetime)
        seed = frozen_seed(tracks, probability)
        targets = frozen_targets(tracks, seed, probability)
        head = (
            "# {title}\n# One draw (numpy seed {seed}) of the spawn model at {tracks} track slots, started in progress: "
            "{n} targets,\n# {mean:.1f} alive per slot on average. Generated by tools/cases/make_dense.py; "
            'do not edit by hand.\nname = "{name}"\n\n[time]\nepisode_slots = {slots}\n\n[spawn]\nenabled = false\n'
        )
        fields = {"seed": seed, "tracks": tracks, "n": len(targets), "mean": mean_present(targets), "slots": SLOTS}
        body = _radar(tracks) + "\n" + "\n".join(t.toml() for t in targets)
        out[f"dense_{tracks}"] = (
            head.format(title=f"Dense, {tracks} track slots: equal weights.", name=f"dense_{tracks}", **fields) + body
        )
        if tracks == 20:
            title = "Dense, 20 track slots, under Case II's asset weights and Case IV's interference."
            out["dense_20_threat"] = head.format(title=title, name="dense_20_threat", **fields) + THREAT + body
    return out


def write(folder: Path = SCENARIOS) -> list[Path]:
    """Writes every dense scenario file into ``folder``; returns the paths."""
    return [files.write_text(folder / f"{name}.toml", text) for name, text in texts().items()]


if __name__ == "__main__":
    for path in write():
        print(path)
