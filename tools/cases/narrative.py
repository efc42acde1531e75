"""The paper's sentences about its test episodes, each as a check on the truth paths.

The paper describes its frozen test episodes only in words, in the Case I insights, Case II's
weights paragraph and DDPG observations, and Case IV's shaded regions. :data:`SENTENCES` lists
each of those sentences once, quoted, beside the function that checks it and the tolerance
chosen for it; ``calibrate_cases.py`` searches only among episodes where every one holds, and
``tests/test_case_narrative.py`` holds the shipped case files to them.

**Labels come from the sentences, not from the order of appearance.** Each ``[[targets]]`` entry
of a case file carries the paper's number as its ``id``; a sentence about "Target 1" reads the
entry with ``id = 1``. (Read together, the sentences put target 2 first, alone and approaching
the radar; targets 1 and 3 from about slot 2000; target 5 from about 6000, inside the asset's
zone; target 4, the farthest, last.)

Each check reads the **true** constant-velocity path (docs/model.md §1–2: a target is removed
once its age exceeds 3000 slots or its range exceeds 20 km), not a track: the sentences say
where the targets went. A sentence binds the episode of the case whose paragraph it is in: Case
I's and Case II's bind Case I's episode (Case II: "the trajectories of the targets remain the
same as in Case I"), Case IV's bind Case IV's, which may be its own (docs/case-calibration.md).

Tolerances, and why (slot indices; the paper's figures span 10 000 slots):

- "only one target is present" in an interval: on all but :data:`ALONE_SLACK_SLOTS` of its slots
  (one step of the spawn model's 100-slot appearance grid).
- "during the interval [a, b]" (farthest, weights rising): on at least :data:`WINDOW_COVER` of
  its slots (an interval end read off a 10 000-slot axis is good to a few hundred slots).
- "approach": a fall of at least :data:`APPROACH_M` (a tenth of a zone's radius, so the weight
  visibly rises), to a nearest point inside the zone the sentence names.
- "distance ... remains relatively constant": a range span of at most :data:`STEADY_SPAN_M` over
  the life (the weight 4 + 10⁴/d then moves by less than 1.2 anywhere in 5–10 km).
- "within high-interference regions" for a shaded period: at least :data:`REGION_SLOTS` slots
  inside (2 % of the axis, a band one can see).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

T0_S = 2.5
MAX_AGE_SLOTS = 3000
EXIT_RANGE_M = 20_000.0
EPISODE_SLOTS = 10_000
ZONE_M = 10_000.0
ASSET_M = (2500.0, -10_000.0)
#: Interference regions of Case IV: (x_min, x_max, y_min, y_max) in metres.
REGION_1 = (0.0, 10_000.0, -10_000.0, 0.0)
REGION_2 = (-5_000.0, 0.0, 0.0, 10_000.0)
ALONE_SLACK_SLOTS = 100
WINDOW_COVER = 0.9
APPROACH_M = 1_000.0
STEADY_SPAN_M = 3_000.0
REGION_SLOTS = 200
#: The paper's target numbers: the episode holds these five targets and no other.
LABELS = (1, 2, 3, 4, 5)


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

    def present(self, start: int, stop: int) -> np.ndarray:
        """Whether the target is present in each slot of ``[start, stop)`` (bool, stop − start)."""
        s = np.arange(start, stop)
        return (s >= self.first) & (s < self.first + len(self.xy))

    def on(self, start: int, stop: int, values: np.ndarray, fill: float) -> np.ndarray:
        """Per-sample ``values`` laid on the slots ``[start, stop)``, ``fill`` where absent."""
        out = np.full(stop - start, fill, dtype=np.float64)
        keep = self.within(start, stop)
        out[self.slots[keep] - start] = values[keep]
        return out

    def inside(self, box: tuple[float, float, float, float]) -> np.ndarray:
        """Which samples lie in ``box`` (x_min, x_max, y_min, y_max; m, edges included)."""
        x, y = self.xy[:, 0], self.xy[:, 1]
        return (x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3])

    def slots_in(self, box: tuple[float, float, float, float]) -> int:
        return int(np.count_nonzero(self.inside(box)))


def trajectory(target: Mapping[str, Any], episode_slots: int = EPISODE_SLOTS) -> Trajectory:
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
class Scene:
    """An episode's true paths, by the paper's target number (the entries' ``id``)."""

    paths: dict[int, Trajectory]

    @classmethod
    def of(cls, targets: Sequence[Mapping[str, Any]], episode_slots: int = EPISODE_SLOTS) -> Scene:
        paths: dict[int, Trajectory] = {}
        for t in targets:
            if "id" not in t:
                raise ValueError("every target of a case episode needs the paper's number as its id")
            label = int(t["id"])
            if label in paths:
                raise ValueError(f"target id {label} appears twice")
            paths[label] = trajectory(t, episode_slots)
        return cls(paths)

    def count(self, start: int, stop: int) -> np.ndarray:
        """How many targets are present in each slot of ``[start, stop)``."""
        return sum((p.present(start, stop).astype(np.int64) for p in self.paths.values()), np.zeros(stop - start, np.int64))

    def farthest(self, start: int, stop: int) -> np.ndarray:
        """The label of the farthest present target in each slot of ``[start, stop)`` (0: none)."""
        labels = sorted(self.paths)
        ranges = np.stack([self.paths[k].on(start, stop, self.paths[k].range_m(), -1.0) for k in labels])
        out = np.asarray(labels)[np.argmax(ranges, axis=0)]
        return np.where(ranges.max(axis=0) >= 0.0, out, 0)


@dataclass(frozen=True)
class Check:
    """A sentence checked on a scene. ``margin`` is by how much it holds (≥ 0) or fails (< 0),
    in units of its own tolerance: a search follows it."""

    name: str
    margin: float
    measured: str

    @property
    def holds(self) -> bool:
        return self.margin >= 0.0


@dataclass(frozen=True)
class Sentence:
    """One sentence of the paper, quoted, the case whose paragraph it is in, and its check."""

    name: str
    case: str
    quote: str
    tolerance: str
    test: Callable[[Scene], tuple[float, str]]

    def check(self, scene: Scene) -> Check:
        return Check(self.name, *self.test(scene))


# --- the checks, one per kind of claim -----------------------------------------------------------


def _alone(start: int, stop: int) -> Callable[[Scene], tuple[float, str]]:
    def test(scene: Scene) -> tuple[float, str]:
        off = int(np.count_nonzero(scene.count(start, stop) != 1))
        return (ALONE_SLACK_SLOTS - off) / ALONE_SLACK_SLOTS, f"{off} of {stop - start} slots without exactly one target"

    return test


def _gap(path: Trajectory | None, start: int, stop: int) -> float:
    """How far a path's life lies from the window ``[start, stop)``, in window lengths (0 where
    they overlap): a slope for a search where a target is absent from its window."""
    if path is None or not len(path.xy):
        return 10.0
    last = path.first + len(path.xy)
    return max(0, path.first - stop, start - last) / (stop - start)


def _farthest(label: int, start: int, stop: int) -> Callable[[Scene], tuple[float, str]]:
    def test(scene: Scene) -> tuple[float, str]:
        share = float(np.mean(scene.farthest(start, stop) == label))
        margin = (share - WINDOW_COVER) / (1.0 - WINDOW_COVER) - _gap(scene.paths.get(label), start, stop)
        return margin, f"target {label} farthest on {share:.0%} of [{start}, {stop}]"

    return test


Measure = Callable[[Trajectory], tuple[float, str]]


def _of_target(label: int, measure: Measure) -> Callable[[Scene], tuple[float, str]]:
    """A check of target ``label``'s path by ``measure`` (margin, text), failing by a wide
    margin where the episode has no such target."""

    def test(scene: Scene) -> tuple[float, str]:
        path = scene.paths.get(label)
        if path is None or not len(path.xy):
            return -10.0, f"no target {label}"
        margin, text = measure(path)
        return margin, f"target {label}: {text}"

    return test


def _approach_radar(path: Trajectory) -> tuple[float, str]:
    r = path.range_m()
    fall = float(r[0] - r.min())
    margin = min((fall - APPROACH_M) / APPROACH_M, (ZONE_M - float(r.min())) / APPROACH_M)
    return margin, f"range {r[0] / 1e3:.1f} km → nearest {r.min() / 1e3:.1f} km"


def _steady(path: Trajectory) -> tuple[float, str]:
    r = path.range_m()
    span = float(r.max() - r.min())
    margin = min((ZONE_M - float(r.max())) / STEADY_SPAN_M, (STEADY_SPAN_M - span) / STEADY_SPAN_M)
    return margin, f"range {r.min() / 1e3:.1f}–{r.max() / 1e3:.1f} km"


def _asset(path: Trajectory) -> tuple[float, str]:
    d = path.asset_m()
    fall = float(d[0] - d.min())
    # "continues to approach it over time": the nearest point comes in the last third of its life.
    late = float(np.argmin(d)) / max(1, len(d) - 1)
    margin = min((ZONE_M - float(d[0])) / APPROACH_M, (fall - APPROACH_M) / APPROACH_M, (late - 2 / 3) * 3)
    return margin, f"to the asset {d[0] / 1e3:.1f} km → {d.min() / 1e3:.1f} km"


def _weight_rises(start: int, stop: int, *, held: bool = False) -> Measure:
    """Present on the window, inside a zone on most of it, and its weight ends the window above
    where it entered (``held``: a weight that appears with the target and stays, for target 3,
    whose weight "does not change significantly")."""

    def measure(path: Trajectory) -> tuple[float, str]:
        cover = float(np.mean(path.present(start, stop)))
        w = path.on(start, stop, path.weight(), 0.0)
        zone = float(np.mean(w > 1.0))
        margins = [(cover - WINDOW_COVER) / (1.0 - WINDOW_COVER) - _gap(path, start, stop)]
        seen = w[w > 0.0]
        rise = float(seen[-1] - seen[0]) if seen.size else -1.0
        if held:
            margins.append((zone - WINDOW_COVER) / (1.0 - WINDOW_COVER))
        else:
            margins += [(zone - 0.5) / 0.5, rise]
        return min(margins), f"present {cover:.0%} of [{start}, {stop}], in a zone {zone:.0%}, weight {rise:+.2f}"

    return measure


def _in_region(box: tuple[float, float, float, float]) -> Measure:
    def measure(path: Trajectory) -> tuple[float, str]:
        slots = path.slots_in(box)
        if slots:
            return (slots - REGION_SLOTS) / REGION_SLOTS, f"{slots} slots in the region"
        # Outside the whole time: how far its closest approach is from the box, in km.
        dx = np.maximum(np.maximum(box[0] - path.xy[:, 0], path.xy[:, 0] - box[1]), 0.0)
        dy = np.maximum(np.maximum(box[2] - path.xy[:, 1], path.xy[:, 1] - box[3]), 0.0)
        return -1.0 - float(np.hypot(dx, dy).min()) / 1e3, "never in the region"

    return measure


def _weighted_during(*windows: tuple[int, int]) -> Callable[[Scene], tuple[float, str]]:
    def test(scene: Scene) -> tuple[float, str]:
        shares = []
        for start, stop in windows:
            w = np.max([p.on(start, stop, p.weight(), 0.0) for p in scene.paths.values()], axis=0)
            shares.append(float(np.mean(w > 1.0)))
        text = ", ".join(f"[{a}, {b}] {s:.0%}" for (a, b), s in zip(windows, shares, strict=True))
        return (min(shares) - 0.5) / 0.5, f"a target in a zone on {text}"

    return test


_ALONE = '"only one target present" on all but one spawn-grid step (100 slots) of the interval'
_WINDOW = "on at least 90 % of the interval's slots (its ends read off a 10 000-slot axis)"
_APPROACH = "range falls by at least 1 km to a nearest point inside the radar's 10 km zone"

#: Every sentence the paper writes about its test episodes, once, in the paper's order.
SENTENCES: tuple[Sentence, ...] = (
    Sentence(
        "farthest_1",
        "case1",
        "Target 1 is the farthest from the radar during the time interval [2000, 5000]",
        _WINDOW,
        _farthest(1, 2000, 5000),
    ),
    Sentence("farthest_4", "case1", "Target 4 is the farthest during [7000, 9000]", _WINDOW, _farthest(4, 7000, 9000)),
    Sentence(
        "alone_0_2000",
        "case1",
        "This is evident during time intervals [0, 2000] and [9000, 9500], in which only one target is present "
        "in the environment.",
        _ALONE,
        _alone(0, 2000),
    ),
    Sentence(
        "alone_9000_9500",
        "case1",
        "This is evident during time intervals [0, 2000] and [9000, 9500], in which only one target is present "
        "in the environment.",
        _ALONE,
        _alone(9000, 9500),
    ),
    Sentence(
        "approach_1",
        "case2",
        "We observe that the weights assigned to Target 1 and Target 2 increase since they approach the radar system.",
        _APPROACH,
        _of_target(1, _approach_radar),
    ),
    Sentence(
        "approach_2",
        "case2",
        "We observe that the weights assigned to Target 1 and Target 2 increase since they approach the radar system.",
        _APPROACH,
        _of_target(2, _approach_radar),
    ),
    Sentence(
        "steady_3",
        "case2",
        "The weight assigned to Target 3 does not change significantly since its distance to the radar remains "
        "relatively constant, but it still maintains a certain weight because it moves within the high-risk zone near the radar.",
        "range span at most 3 km over its life, and every slot within 10 km of the radar",
        _of_target(3, _steady),
    ),
    Sentence(
        "asset_5",
        "case2",
        "The weight assigned to Target 5 increases because it spawns within the high-risk zone around the asset and "
        "continues to approach it over time.",
        "appears within 10 km of the asset, closes on it by at least 1 km, nearest in the last third of its life",
        _of_target(5, _asset),
    ),
    Sentence(
        "weights_2",
        "case2",
        "The radar system allocates more time to tracking Target 2 during the interval [0, 2000], ... "
        "because the weights assigned to these targets increase during the corresponding intervals.",
        "present " + _WINDOW + ", in a zone on more than half of it, weight higher at its end than at its start",
        _of_target(2, _weight_rises(0, 2000)),
    ),
    Sentence(
        "weights_3",
        "case2",
        "... to tracking Target 3 during the interval [2000, 4000], ... because the weights assigned to these "
        "targets increase during the corresponding intervals.",
        "present and in a zone " + _WINDOW + " (its weight appears with it and is held: 'does not change significantly')",
        _of_target(3, _weight_rises(2000, 4000, held=True)),
    ),
    Sentence(
        "weights_5",
        "case2",
        "... and to tracking Target 5 during the interval [6000, 9000] because the weights assigned to these targets "
        "increase during the corresponding intervals.",
        "present " + _WINDOW + ", in a zone on more than half of it, weight higher at its end than at its start",
        _of_target(5, _weight_rises(6000, 9000)),
    ),
    Sentence(
        "weighted_scan",
        "case2",
        "The increase in weights leads to more time being allocated to tracking the targets, thereby reducing the time "
        "available for the scanning task, which is evident during the interval [0, 2000] and [6000, 7000].",
        "a target inside a zone (weight above 1) on more than half of each interval's slots",
        _weighted_during((0, 2000), (6000, 7000)),
    ),
    Sentence(
        "region1_2",
        "case4",
        "The red and yellow shaded regions highlight time periods when Target 2 and Target 3 are within "
        "high-interference regions 1 and 2, respectively.",
        "at least 200 slots inside region 1 (a band one can see on a 10 000-slot axis)",
        _of_target(2, _in_region(REGION_1)),
    ),
    Sentence(
        "region2_3",
        "case4",
        "The red and yellow shaded regions highlight time periods when Target 2 and Target 3 are within "
        "high-interference regions 1 and 2, respectively.",
        "at least 200 slots inside region 2 (a band one can see on a 10 000-slot axis)",
        _of_target(3, _in_region(REGION_2)),
    ),
)

# --- Case III: the arc target's sentences -------------------------------------------------------
#: Case III's arc rates (rad/s), slow and fast (the paper's).
ARC_RATES = {"case3_slow": 0.005, "case3_fast": 0.5}
#: The fast target must move, as the radar samples it, at least this many times as far per slot
#: as the slow one (the rates differ 100×; the ping-pong limits can alias the fast target's motion
#: between scans down to the slow one's, which would make "the higher angular velocity" invisible).
ARC_FASTER = 10.0
# The paper's other Case III sentence about the arc ("The oscillating pattern in dwell time
# allocation for Target 4 in Fig. [slow] reflects the periodic variations in tracking difficulty as
# the target moves along its circular trajectory") holds of any span: at 0.005 rad/s even a
# half-span of π gives the slow target ten back-and-forth periods in 10 000 slots. It is no check.


def arc_azimuths(half_span_rad: float, centre_rad: float, rate_radps: float, slots: int = EPISODE_SLOTS) -> np.ndarray:
    """The arc target's true azimuth (rad) at each slot from its appearance: a triangle wave
    between ``centre ± half_span`` from the centre at ``rate`` (the core's ``arc_state``)."""
    lo, width = centre_rad - half_span_rad, 2.0 * half_span_rad
    unfolded = np.mod(centre_rad - lo + rate_radps * T0_S * np.arange(slots), 2.0 * width)
    return lo + np.where(unfolded <= width, unfolded, 2.0 * width - unfolded)


@dataclass(frozen=True)
class ArcSentence:
    """A sentence of Case III's paragraph, checked on the arc's half-span and centre (rad)."""

    name: str
    quote: str
    tolerance: str
    test: Callable[[float, float], tuple[float, str]]

    def check(self, half_span_rad: float, centre_rad: float) -> Check:
        return Check(self.name, *self.test(half_span_rad, centre_rad))


def _arc_faster(half_span_rad: float, centre_rad: float) -> tuple[float, str]:
    steps = {
        case: float(np.mean(np.abs(np.diff(arc_azimuths(half_span_rad, centre_rad, rate))))) for case, rate in ARC_RATES.items()
    }
    ratio = steps["case3_fast"] / steps["case3_slow"]
    return (
        ratio - ARC_FASTER
    ) / ARC_FASTER, f"sampled azimuth step {steps['case3_fast']:.4f} rad against {steps['case3_slow']:.4f} ({ratio:.1f}×)"


ARC_SENTENCES: tuple[ArcSentence, ...] = (
    ArcSentence(
        "arc_faster",
        "Compared to the strategy with the slower Target 4 ..., the proposed framework learns to allocate more time "
        "for tracking Target 4 with the higher angular velocity.",
        f"the fast target moves at least {ARC_FASTER:g}× as far between scans as the slow one (the ping-pong must not "
        "alias its motion away); its baselines' cost above the slow case's is an ordering of the search",
        _arc_faster,
    ),
)


def arc_checks(half_span_rad: float, centre_rad: float) -> list[Check]:
    return [s.check(half_span_rad, centre_rad) for s in ARC_SENTENCES]


def arc_shortfall(half_span_rad: float, centre_rad: float, safety: float = 0.05) -> float:
    return sum(max(0.0, safety - c.margin) for c in arc_checks(half_span_rad, centre_rad))


#: Which episode each case's sentences bind: Case II's are about Case I's episode.
EPISODE_OF = {"case1": "case1", "case2": "case1", "case4": "case4"}


def sentences_for(episode: str) -> tuple[Sentence, ...]:
    """The sentences that bind the episode of case file ``episode`` (``case1`` or ``case4``)."""
    return tuple(s for s in SENTENCES if EPISODE_OF[s.case] == episode)


def checks(targets: Sequence[Mapping[str, Any]], sentences: Sequence[Sentence] = SENTENCES) -> list[Check]:
    """Every sentence of ``sentences`` checked on ``targets`` (a case file's ``[[targets]]`` list,
    each with the paper's number as its ``id``)."""
    scene = Scene.of(targets)
    return [s.check(scene) for s in sentences]


def violation(targets: Sequence[Mapping[str, Any]], sentences: Sequence[Sentence] = SENTENCES) -> int:
    """How many sentences fail (0 when the paper's account holds)."""
    return sum(not c.holds for c in checks(targets, sentences))


def shortfall(targets: Sequence[Mapping[str, Any]], sentences: Sequence[Sentence] = SENTENCES, safety: float = 0.05) -> float:
    """Sum over the sentences of how far each falls short of holding with margin ``safety``: 0
    when every one holds with room to spare, and a slope for a search to follow otherwise."""
    return sum(max(0.0, safety - c.margin) for c in checks(targets, sentences))


def spawn_coordinates(target: Mapping[str, Any]) -> tuple[float, float, float, float]:
    """``(range m, azimuth rad, speed m/s, heading rad)`` of a target's appearance, the spawn
    model's own coordinates (docs/model.md §2)."""
    x, y = (float(c) for c in target["position_m"])
    vx, vy = (float(c) for c in target["velocity_mps"])
    return math.hypot(x, y), math.atan2(y, x) % (2 * math.pi), math.hypot(vx, vy), math.atan2(vy, vx) % (2 * math.pi)
