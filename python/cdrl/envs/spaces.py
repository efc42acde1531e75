"""Observation and action spaces of the radar envs (docs/model.md §6)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from cdrl._core import Scenario, observation_segments, observation_shape
from cdrl._core import level_dwell_times as core_level_dwell_times

OBSERVATIONS = ("centralized", "per_target")
#: Earlier names, still accepted: ``"ddpg"`` named the centralized vector after a trainer.
ALIASES = {"ddpg": "centralized"}


def canonical_observation(observation: str) -> str:
    """The observation kind's name (an alias resolved); ``ValueError`` for an unknown one."""
    name = ALIASES.get(observation, observation) if isinstance(observation, str) else observation
    if name not in OBSERVATIONS:
        raise ValueError(f"unknown observation {observation!r}; expected 'centralized' or 'per_target'")
    return name


def check_observation(observation: str) -> None:
    """Raises ``ValueError`` for an unknown observation kind."""
    canonical_observation(observation)


ACTION_SPACES = ("seconds", "symmetric", "levels")


def action_kind(observation: str, kind: str | None = None) -> str:
    """The action space's name: ``kind``, or by default what the observation's agents use
    (dwell ``"levels"`` for ``per_target``, the DQN's; dwell ``"seconds"`` for ``centralized``).
    ``ValueError`` for an unknown observation or action space. The one place the envs decide
    whether they take levels."""
    check_observation(observation)
    if kind is None:
        return "levels" if canonical_observation(observation) == "per_target" else "seconds"
    if kind not in ACTION_SPACES:
        raise ValueError(f"unknown action_space {kind!r}; expected 'seconds', 'symmetric' or 'levels'")
    return kind


@dataclass(frozen=True)
class ObservationLayout:
    """Where each part of an observation row lies, as indices into its last axis: the core's
    one declaration (``cdrl._core.observation_segments``), read by the spaces, the scaling, the
    agents and the evaluation instead of positions of their own.

    ``centralized`` rows are ``weighted_cost`` (``w_n c_n``, m², one per track slot),
    ``dwell_s`` (the executed ``τ_n``, s) and ``multiplier`` (``λ_{t+1}``); a ``per_target``
    row is its track slot's ``own_weighted_cost`` followed by that vector (``centralized``)."""

    observation: str
    max_tracks: int
    segments: tuple[tuple[str, int, int], ...]

    def __getitem__(self, name: str) -> slice:
        for segment, start, length in self.segments:
            if segment == name:
                return slice(start, start + length)
        raise KeyError(f"a {self.observation} observation has no segment {name!r}; it has {[s[0] for s in self.segments]}")

    @property
    def weighted_cost(self) -> slice:
        return self["weighted_cost"]

    @property
    def dwell_s(self) -> slice:
        return self["dwell_s"]

    @property
    def multiplier(self) -> int:
        return self["multiplier"].start

    @property
    def own_weighted_cost(self) -> int:
        return self["own_weighted_cost"].start

    @property
    def centralized(self) -> slice:
        """The centralized vector inside the row (all of it for ``centralized`` rows)."""
        return slice(self.weighted_cost.start, self.multiplier + 1)

    @property
    def row_len(self) -> int:
        return sum(length for _, _, length in self.segments)


@functools.lru_cache(maxsize=32)
def observation_layout(observation: str, max_tracks: int) -> ObservationLayout:
    """The layout of ``observation`` rows (``"centralized"`` or ``"per_target"``) for
    ``max_tracks`` track slots."""
    kind = canonical_observation(observation)
    return ObservationLayout(kind, max_tracks, tuple(observation_segments(kind, max_tracks)))


# Costs (m²) and λ have no physical bound. float32's largest value (not float64's) so that the
# box converts to float32 (gymnasium's DtypeObservation, torchrl) without overflowing, and not
# inf, which gymnasium's env checker flags.
UNBOUNDED = float(np.finfo(np.float32).max)


def observation_space(scenario: Scenario, observation: str) -> spaces.Box:
    """``centralized``: ``[w_n c_n]_n, [τ_n]_n, λ`` (2N+1); ``per_target``: one row ``[w_n c_n, centralized]``
    per slot (N × (2N+2)). Costs in m², dwell times in s, all non-negative. The shape is the
    core's (``cdrl._core.observation_shape``); only the bounds are set here: dwell entries lie in
    [0, T0], costs and λ are unbounded above."""
    check_observation(observation)
    shape = tuple(observation_shape(scenario, observation))
    high = np.full(shape, UNBOUNDED)
    high[..., observation_layout(observation, scenario.max_tracks).dwell_s] = scenario.revisit_interval_s
    return spaces.Box(low=np.zeros_like(high), high=high, dtype=np.float64)


def action_space(scenario: Scenario, observation: str, kind: str | None = None) -> spaces.Space:
    """``"seconds"``: dwell times in [0, T0]^N (s); ``"symmetric"``: a ``Box(-1, 1)^N`` mapped
    linearly onto [0, T0] by :func:`dwell_times`; ``"levels"``: a dwell level in 0..L−1 per slot
    (level l is l·T0/(L−1) s). The default follows the observation (:func:`action_kind`)."""
    n = scenario.max_tracks
    kind = action_kind(observation, kind)
    if kind == "levels":
        return spaces.MultiDiscrete(np.full(n, scenario.dwell_levels, dtype=np.int64))
    # float32, as stable-baselines3 asks; the env converts any numeric action to float64.
    if kind == "symmetric":
        return spaces.Box(low=-1.0, high=1.0, shape=(n,), dtype=np.float32)
    return spaces.Box(low=0.0, high=scenario.revisit_interval_s, shape=(n,), dtype=np.float32)


def level_dwell_times(revisit_interval_s: float, levels: int) -> np.ndarray:
    """The dwell time (s) of each of ``levels`` dwell levels, l·T0/(L−1), from the core
    (``radar_core::config::level_dwell_s``, what an env stepping levels executes), for agents
    that pick levels and step a ``"seconds"`` env."""
    return np.asarray(core_level_dwell_times(float(revisit_interval_s), int(levels)), dtype=np.float64)


def dwell_times(actions: np.ndarray, scenario: Scenario) -> np.ndarray:
    """Symmetric actions a ∈ [−1, 1] as dwell times τ = (a + 1) T0 / 2 (s). Outside [−1, 1] the
    map continues linearly, so a < −1 is a negative dwell and rejected like one."""
    return (actions + 1.0) * (scenario.revisit_interval_s / 2.0)
