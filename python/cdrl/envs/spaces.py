"""Observation and action spaces of the radar envs (docs/model.md §6)."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from cdrl._core import Scenario

OBSERVATIONS = ("ddpg", "per_target")


def check_observation(observation: str) -> None:
    """Raises ``ValueError`` for an unknown observation kind."""
    if observation not in OBSERVATIONS:
        raise ValueError(f"unknown observation {observation!r}; expected 'ddpg' or 'per_target'")


# Costs (m²) and λ have no physical bound; the largest float keeps the box finite.
UNBOUNDED = float(np.finfo(np.float64).max)


def _ddpg_high(scenario: Scenario) -> np.ndarray:
    n, t0 = scenario.max_tracks, scenario.revisit_interval_s
    return np.concatenate([np.full(n, UNBOUNDED), np.full(n, t0), [UNBOUNDED]])


def observation_space(scenario: Scenario, observation: str) -> spaces.Box:
    """``ddpg``: ``[w_n c_n]_n, [τ_n]_n, λ`` (2N+1); ``per_target``: one row ``[w_n c_n, ddpg]``
    per slot (N × (2N+2)). Costs in m², dwell times in s, all non-negative."""
    check_observation(observation)
    high = _ddpg_high(scenario)
    if observation == "per_target":
        row = np.concatenate([[UNBOUNDED], high])
        high = np.tile(row, (scenario.max_tracks, 1))
    return spaces.Box(low=np.zeros_like(high), high=high, dtype=np.float64)


def action_space(scenario: Scenario, observation: str) -> spaces.Space:
    """``ddpg``: dwell times in [0, T0]^N (s); ``per_target``: a dwell level in 0..L−1 per slot."""
    check_observation(observation)
    n = scenario.max_tracks
    if observation == "per_target":
        return spaces.MultiDiscrete(np.full(n, scenario.dwell_levels, dtype=np.int64))
    # float32, as stable-baselines3 asks; the env converts any numeric action to float64.
    return spaces.Box(low=0.0, high=scenario.revisit_interval_s, shape=(n,), dtype=np.float32)
