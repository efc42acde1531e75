"""The paper's baselines (docs/model.md §8) as policies: thin wrappers over the Rust functions,
batched over envs.

* :class:`EqualAllocation` (EA): ``track_fraction · T0`` split equally among the tracks.
* :class:`DistanceAllocation` (DA): the same budget in proportion to the predicted ranges.
* :class:`OptimizationAllocation` (OA): Schöpe et al.'s Lagrangian-relaxation optimum of the
  steady-state tracking costs, with the weights and interference factors known.

With no track, every rule leaves the whole slot to the scan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np
import numpy.typing as npt

from cdrl import scenarios
from cdrl._core import Scenario
from cdrl._core import oa_dwell_times as _oa_dwell_times
from cdrl.scenarios import DEFAULT_TRACK_FRACTION

if TYPE_CHECKING:
    from cdrl.envs.vector import RadarVectorEnv

__all__ = [
    "BASELINES",
    "BASELINE_NAMES",
    "DEFAULT_TRACK_FRACTION",
    "DistanceAllocation",
    "EqualAllocation",
    "OptimizationAllocation",
    "all_baselines",
    "baseline",
    "oa_dwell_times",
]


@dataclass(frozen=True)
class _Baseline:
    track_fraction: float = DEFAULT_TRACK_FRACTION
    """Tracking budget δ as a fraction of the revisit interval T0, in [0, 1]."""

    name: ClassVar[str]
    rule: ClassVar[str]
    observation: ClassVar[str] = "centralized"

    def __post_init__(self) -> None:
        if not (isinstance(self.track_fraction, (int, float)) and 0.0 <= self.track_fraction <= 1.0):
            raise ValueError(f"track_fraction must lie in [0, 1], got {self.track_fraction!r}")

    def act(self, observations: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        """Dwell times (s), shape ``(num_envs, N)``, for every env's next slot."""
        return env.baseline_actions(self.rule, self.track_fraction)

    @classmethod
    def stacked(cls, members: list[_Baseline], envs_each: int) -> _StackedBaselines:
        """Any baselines at any δ on one env (:func:`cdrl.policies.stack`)."""
        return _StackedBaselines(
            tuple(m.rule for m in members), np.repeat([m.track_fraction for m in members], envs_each), envs_each
        )


@dataclass
class _StackedBaselines:
    """Baselines side by side on one env: member ``k`` (rule ``rules[k]``) on envs
    ``[k·E, (k + 1)·E)``; ``fractions`` is every env's δ. Each rule runs once per slot for
    the envs of its members (the core returns every env's row; the others' rows are dropped)."""

    rules: tuple[str, ...]
    fractions: np.ndarray
    envs_each: int
    seconds: dict[str, float] = field(default_factory=dict)
    """Seconds spent in each rule so far (the evaluation's decision latency per member)."""
    name: ClassVar[str] = "baselines"
    observation: ClassVar[str] = "centralized"

    def __post_init__(self) -> None:
        # Per rule, once: its envs and every env's δ for its call, 0 on the others' rows
        # (OA's search is skipped for the rows that are dropped: 3× faster).
        rows = np.repeat(np.array(self.rules), self.envs_each)
        self._calls = [(rule, rows == rule, np.where(rows == rule, self.fractions, 0.0)) for rule in dict.fromkeys(self.rules)]

    def act(self, observations: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        out = np.empty((env.num_envs, env.scenario.max_tracks))
        for rule, mine, fractions in self._calls:
            start = time.perf_counter()
            out[mine] = env.baseline_actions(rule, fractions)[mine]
            self.seconds[rule] = self.seconds.get(rule, 0.0) + time.perf_counter() - start
        return out

    def member_seconds(self) -> list[float]:
        """Each member's share of the time spent deciding: its rule's time over the members
        that use that rule."""
        return [self.seconds.get(r, 0.0) / self.rules.count(r) for r in self.rules]


@dataclass(frozen=True)
class EqualAllocation(_Baseline):
    """EA: the tracking budget split equally among the confirmed tracks."""

    name: ClassVar[str] = "EA"
    rule: ClassVar[str] = "ea"


@dataclass(frozen=True)
class DistanceAllocation(_Baseline):
    """DA: the tracking budget split in proportion to the tracks' predicted ranges."""

    name: ClassVar[str] = "DA"
    rule: ClassVar[str] = "da"


@dataclass(frozen=True)
class OptimizationAllocation(_Baseline):
    """OA: the budget that minimises the weighted steady-state tracking cost."""

    name: ClassVar[str] = "OA"
    rule: ClassVar[str] = "oa"


#: The paper's baselines by rule name, in the order every table lists them: the one list of them.
BASELINES: dict[str, type[_Baseline]] = {cls.rule: cls for cls in (EqualAllocation, DistanceAllocation, OptimizationAllocation)}
#: Their names in tables and results (``EA``, ``DA``, ``OA``), in the same order.
BASELINE_NAMES: tuple[str, ...] = tuple(cls.name for cls in BASELINES.values())


def baseline(rule: str, track_fraction: float = DEFAULT_TRACK_FRACTION) -> _Baseline:
    """The baseline named ``"ea"``, ``"da"`` or ``"oa"``."""
    if rule.lower() not in BASELINES:
        raise ValueError(f"unknown baseline {rule!r}; expected one of {', '.join(BASELINES)}")
    return BASELINES[rule.lower()](track_fraction)


def all_baselines(track_fraction: float = DEFAULT_TRACK_FRACTION) -> list[_Baseline]:
    """Every baseline at tracking budget ``track_fraction`` δ (a fraction of T0), in
    :data:`BASELINES`' order."""
    return [cls(track_fraction) for cls in BASELINES.values()]


def oa_dwell_times(
    predicted_ranges_m: npt.ArrayLike,
    weights: npt.ArrayLike,
    budget_s: float,
    scenario: str | Scenario = "train",
    noise_multipliers: npt.ArrayLike | None = None,
) -> np.ndarray:
    """OA's dwell times (s) for one radar: tracks at ``predicted_ranges_m`` (m) with priorities
    ``weights`` share ``budget_s`` seconds; ``noise_multipliers`` are the interference factors
    on the measurement-noise variances (1 by default). The noise model is the scenario's."""
    scen = scenarios.load(scenario)
    ranges = np.ascontiguousarray(predicted_ranges_m, dtype=np.float64).ravel()
    w = np.ascontiguousarray(weights, dtype=np.float64).ravel()
    factors = None if noise_multipliers is None else np.ascontiguousarray(noise_multipliers, dtype=np.float64).ravel()
    return _oa_dwell_times(ranges, w, float(budget_s), scen, factors)
