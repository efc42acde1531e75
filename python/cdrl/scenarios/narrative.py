"""The paper's account of its frozen test episode, as checks on a target list.

The paper draws Cases I, II and IV from one episode of the spawn model and describes it in
words (Section "Numerical Results", Cases II and IV); the case-calibration search
(``calibrate_cases.py``) keeps only draws that match that account, and
``tests/test_case_narrative.py`` holds the shipped case files to it. Targets are numbered
1, 2, … in order of appearance, as the paper's figures number them. Each check reads the
**true** constant-velocity trajectory (docs/model.md §1–2: removed once its age exceeds 3000
slots or its range exceeds 20 km), not a track: the account is of where the targets went.

The checks (slot indices, metres):

- ``approach_1``, ``approach_2``: targets 1 and 2 approach the radar (their range falls by at
  least :data:`APPROACH_M` over their life).
- ``steady_3``: target 3 stays inside the 10 km zone around the radar for its whole life at a
  roughly constant range (max − min at most :data:`STEADY_SPAN_M`).
- ``asset_5``: target 5 appears within 10 km of the asset and approaches it (its distance to
  the asset falls by at least :data:`APPROACH_M`).
- ``weights_2``, ``weights_3``, ``weights_5``: Case II's weight w = min(10, 4 + 10⁴/d) rises for
  target 2 over slots [0, 2000], for target 3 over [2000, 4000] and for target 5 over
  [6000, 9000]: the target lives through most of the window (:data:`WINDOW_COVER`), is inside a
  zone (w > 1) for most of it, and its weight ends the window higher than it entered it (for
  target 3, whose range is steady, "rises" is its weight appearing and being held: in the zone
  for most of the window suffices).
- ``region1_2``, ``region2_3``: in Case IV target 2 passes through interference region 1 and
  target 3 through region 2 "for a while": at least :data:`REGION_SLOTS` slots inside.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

T0_S = 2.5
MAX_AGE_SLOTS = 3000
EXIT_RANGE_M = 20_000.0
ZONE_M = 10_000.0
ASSET_M = (2500.0, -10_000.0)
#: Interference regions of Case IV: (x_min, x_max, y_min, y_max) in metres.
REGION_1 = (0.0, 10_000.0, -10_000.0, 0.0)
REGION_2 = (-5_000.0, 0.0, 0.0, 10_000.0)
APPROACH_M = 1_000.0
STEADY_SPAN_M = 3_000.0
WINDOW_COVER = 0.75
REGION_SLOTS = 200
#: Case II's weight windows (slots) by target number.
WEIGHT_WINDOWS = {2: (0, 2000), 3: (2000, 4000), 5: (6000, 9000)}


@dataclass(frozen=True)
class Trajectory:
    """A target's true positions ``xy`` (m, shape (life, 2)) for slots ``first … first + life − 1``."""

    first: int
    xy: np.ndarray

    @property
    def slots(self) -> np.ndarray:
        return self.first + np.arange(len(self.xy))

    def range_m(self) -> np.ndarray:
        return np.hypot(self.xy[:, 0], self.xy[:, 1])

    def asset_m(self) -> np.ndarray:
        return np.hypot(self.xy[:, 0] - ASSET_M[0], self.xy[:, 1] - ASSET_M[1])

    def weight(self) -> np.ndarray:
        """Case II's weight on the true position (docs/model.md §7)."""
        d = np.minimum(self.range_m(), self.asset_m())
        return np.where(d <= ZONE_M, np.minimum(10.0, 4.0 + ZONE_M / np.maximum(d, 1e-9)), 1.0)

    def within(self, start: int, stop: int) -> np.ndarray:
        """Which of this trajectory's samples fall in slots ``[start, stop)``."""
        s = self.slots
        return (s >= start) & (s < stop)

    def inside(self, box: tuple[float, float, float, float]) -> np.ndarray:
        """Which samples lie in ``box`` (x_min, x_max, y_min, y_max; m, edges included)."""
        x, y = self.xy[:, 0], self.xy[:, 1]
        return (x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3])

    def slots_in(self, box: tuple[float, float, float, float]) -> int:
        return int(np.count_nonzero(self.inside(box)))


def trajectory(target: Mapping[str, Any], episode_slots: int = 10_000) -> Trajectory:
    """The true trajectory of one ``[[targets]]`` entry (``appear_slot``, ``position_m``,
    ``velocity_mps``, optional ``max_age_slots``) until it is removed or the episode ends."""
    first = int(target["appear_slot"])
    p = np.asarray(target["position_m"], dtype=np.float64)
    v = np.asarray(target["velocity_mps"], dtype=np.float64)
    max_age = int(target.get("max_age_slots", MAX_AGE_SLOTS))
    ages = np.arange(max(0, min(max_age, episode_slots - 1 - first)) + 1)
    xy = p + np.outer(ages * T0_S, v)
    outside = np.flatnonzero(np.hypot(xy[:, 0], xy[:, 1]) > EXIT_RANGE_M)
    if outside.size:
        xy = xy[: outside[0]]
    return Trajectory(first, xy)


@dataclass(frozen=True)
class Check:
    """One sentence of the paper's account, and what the target list does. ``margin`` is by how
    much it holds (≥ 0) or fails (< 0), in units of its own threshold: a search follows it."""

    name: str
    margin: float
    measured: str

    @property
    def holds(self) -> bool:
        return self.margin >= 0.0


def _approach(distance: np.ndarray) -> tuple[float, str]:
    fall = float(distance[0] - distance.min())
    # A target that only recedes has fall 0 everywhere; how far it recedes gives the slope.
    change = fall if fall > 0.0 else float(distance[0] - distance[-1])
    return (change - APPROACH_M) / APPROACH_M, f"falls {fall / 1e3:.1f} km (from {distance[0] / 1e3:.1f} km)"


def _weights_rise(number: int, t: Trajectory) -> tuple[float, str]:
    start, stop = WEIGHT_WINDOWS[number]
    inside = t.within(start, stop)
    cover = np.count_nonzero(inside) / (stop - start)
    if not inside.any():
        # How far the target's life is from the window, in window lengths.
        gap = min(abs(t.first - stop), abs(t.first + len(t.xy) - start)) / (stop - start)
        return -1.0 - gap, "absent from the window"
    w = t.weight()[inside]
    zone = float(np.mean(w > 1.0)) * cover
    margins: list[float] = [float(cover - WINDOW_COVER)]
    if number == 3:
        margins.append(zone - WINDOW_COVER)
    else:
        # The weight ends the window higher than it entered it; below the zone, how far outside.
        d = np.minimum(t.range_m(), t.asset_m())[inside]
        margins += [zone - 0.5, float(w[-1] - w[0]) / 5.0 if w[-1] > 1.0 else (ZONE_M - float(d[-1])) / ZONE_M]
    return min(margins), f"lives {cover:.0%} of [{start}, {stop}], in a zone {zone:.0%}, w {w[0]:.2f} → {w[-1]:.2f}"


def checks(targets: Sequence[Mapping[str, Any]], episode_slots: int = 10_000) -> list[Check]:
    """Every check of the module docs on ``targets`` (a case file's ``[[targets]]`` list)."""
    order = sorted(range(len(targets)), key=lambda i: int(targets[i]["appear_slot"]))
    tr = {k + 1: trajectory(targets[i], episode_slots) for k, i in enumerate(order)}
    out: list[Check] = []

    def add(name: str, number: int, test: Callable[[Trajectory], tuple[float, str]]) -> None:
        if number not in tr or len(tr[number].xy) == 0:
            out.append(Check(name, -10.0, f"no target {number}"))
        else:
            margin, text = test(tr[number])
            out.append(Check(name, float(margin), f"target {number}: {text}"))

    add("approach_1", 1, lambda t: _approach(t.range_m()))
    add("approach_2", 2, lambda t: _approach(t.range_m()))

    def steady(t: Trajectory) -> tuple[float, str]:
        r = t.range_m()
        span = float(r.max() - r.min())
        margin = min((ZONE_M - float(r.max())) / STEADY_SPAN_M, (STEADY_SPAN_M - span) / STEADY_SPAN_M)
        return margin, f"range {r.min() / 1e3:.1f}–{r.max() / 1e3:.1f} km"

    add("steady_3", 3, steady)

    def asset(t: Trajectory) -> tuple[float, str]:
        d = t.asset_m()
        margin, text = _approach(d)
        return min(margin, (ZONE_M - float(d[0])) / APPROACH_M), f"to the asset {text}"

    add("asset_5", 5, asset)
    for number in WEIGHT_WINDOWS:
        add(f"weights_{number}", number, functools.partial(_weights_rise, number))
    for name, number, box in (("region1_2", 2, REGION_1), ("region2_3", 3, REGION_2)):
        add(name, number, functools.partial(_region, box=box))
    return out


def _region(t: Trajectory, box: tuple[float, float, float, float]) -> tuple[float, str]:
    slots = t.slots_in(box)
    if slots:
        return (slots - REGION_SLOTS) / REGION_SLOTS, f"{slots} slots in the region"
    # Outside the whole time: how far its closest approach is from the box, in km.
    dx = np.maximum(np.maximum(box[0] - t.xy[:, 0], t.xy[:, 0] - box[1]), 0.0)
    dy = np.maximum(np.maximum(box[2] - t.xy[:, 1], t.xy[:, 1] - box[3]), 0.0)
    return -1.0 - float(np.hypot(dx, dy).min()) / 1e3, "never in the region"


def violation(targets: Sequence[Mapping[str, Any]], episode_slots: int = 10_000) -> int:
    """How many checks fail (0 when the account holds)."""
    return sum(not c.holds for c in checks(targets, episode_slots))


def shortfall(targets: Sequence[Mapping[str, Any]], episode_slots: int = 10_000, safety: float = 0.05) -> float:
    """Sum over the checks of how far each falls short of holding with margin ``safety``: 0 when
    every one holds with room to spare, and a slope for a search to follow otherwise."""
    return sum(max(0.0, safety - c.margin) for c in checks(targets, episode_slots))


def spawn_coordinates(target: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """``(range m, azimuth rad, speed m/s, heading rad)`` of a target's appearance, the spawn
    model's own coordinates (docs/model.md §2)."""
    x, y = (float(c) for c in target["position_m"])
    vx, vy = (float(c) for c in target["velocity_mps"])
    return math.hypot(x, y), math.atan2(y, x) % (2 * math.pi), math.hypot(vx, vy), math.atan2(vy, vx) % (2 * math.pi)
