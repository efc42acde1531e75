"""How an agent's request occupies a slot: a per-target agent's dwell levels as the radar's
dwell times, a centralized agent's dwell fractions as the env executes them, both with the cap
on the share of a slot that tracking may take, and the warm-up's random splits of a slot.

The env executes any request whose dwells sum to at most T0 as asked and scales a larger one
to T0 (docs/model.md §6), so a request of T0 or more leaves no time to search. M-of-N
initiation needs detections in consecutive scans, so a policy that books the whole slot every
other slot leaves a new target waiting for hundreds of slots: the shortcut the miss penalty
β allows (docs/training.md, "The scan floor"). The cap is the agent's own rule, as a radar
scheduler reserves a search floor: it scales the dwells down proportionally whenever their sum
exceeds ``max_track_fraction · T0``, so every slot keeps at least ``1 − max_track_fraction`` of
T0 for the scan.

**Filling the cap** (an option, beyond the paper): the levels become each track's share of the
cap, and a row with any positive level is scaled to exactly ``max_track_fraction · T0``, up or
down, as EA, DA and OA spend Θmax of every slot that holds a track. The agents then choose only
the split; the budget and the scan are the baselines' (docs/training.md, "Longer training, more
updates, filling the cap").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from cdrl.agents.options import option
from cdrl.envs.spaces import level_dwell_times, observation_layout


def cap_track_time(dwells: np.ndarray, cap_s: float) -> np.ndarray:
    """``dwells`` (s, ``(..., N)``) with every row whose sum exceeds ``cap_s`` (s) scaled down
    proportionally to sum to ``cap_s``; rows within the cap are returned unchanged."""
    return _scale_rows_above(dwells, cap_s, cap_s)


def fill_track_time(dwells: np.ndarray, fill_s: float) -> np.ndarray:
    """``dwells`` (s, ``(..., N)``) with every row whose sum is positive scaled to sum to
    exactly ``fill_s`` (s); an all-zero row (nothing tracked, or every agent at level 0) stays 0."""
    return _scale_rows_above(dwells, 0.0, fill_s)


def _scale_rows_above(dwells: np.ndarray, above_s: float, to_s: float) -> np.ndarray:
    """``dwells`` with every row whose sum exceeds ``above_s`` scaled proportionally to sum to
    ``to_s`` (s); the other rows unchanged."""
    total = dwells.sum(axis=-1, keepdims=True)
    scaled = total > above_s
    return np.where(scaled, dwells * (to_s / np.where(scaled, total, 1.0)), dwells)


def track_fraction_option(default: float | None) -> Any:
    """The ``max_track_fraction`` field of a trainer's config (the agents' cap on Σ τ / T0 per
    slot, or ``None`` for the paper's agents), the ``cdrl train`` option declared once for every
    trainer that has one, with the trainer's ``default``."""
    return option(
        default, "the agents' cap on Σ τ / T0 per slot, so every slot keeps a scan (none: the paper's)", metavar="F|none"
    )


def check_track_fraction(cap: float | None, fill: bool = False) -> None:
    """``ValueError`` unless ``cap`` is ``None`` or lies in (0, 1], and is not ``None`` when
    ``fill`` asks to fill it."""
    if cap is not None and not 0.0 < cap <= 1.0:
        raise ValueError(f"max_track_fraction must lie in (0, 1] or be None, got {cap!r}")
    if fill and cap is None:
        raise ValueError("fill_track_fraction needs a cap: set max_track_fraction")


@dataclass(frozen=True)
class LevelActions:
    """Maps dwell levels ``(..., N)`` to the env's actions: the levels themselves without a
    cap (an env with ``action_space="levels"``), dwell times in seconds, capped, with one."""

    revisit_interval_s: float
    """T0 (s)."""
    levels: int
    """Number of dwell levels L (level l is l·T0/(L−1) s)."""
    max_track_fraction: float | None
    """The cap on Σ τ / T0, in (0, 1]; ``None`` for none (the env's own rule)."""
    fill: bool = False
    """Scale every row with a positive level to exactly the cap, up as well as down (the module
    docs); needs a cap."""
    _level_s: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_track_fraction(self.max_track_fraction, self.fill)
        # Frozen: the table of level times is set once here, not per call.
        object.__setattr__(self, "_level_s", level_dwell_times(self.revisit_interval_s, self.levels))

    @property
    def action_space(self) -> str:
        """The env action space these actions are for."""
        return "levels" if self.max_track_fraction is None else "seconds"

    def __call__(self, levels: np.ndarray) -> np.ndarray:
        if self.max_track_fraction is None:
            return levels
        dwells = self._level_s[levels]
        if self.fill:
            return fill_track_time(dwells, self.max_track_fraction * self.revisit_interval_s)
        return cap_track_time(dwells, self.max_track_fraction * self.revisit_interval_s)


def simplex_splits(exponentials: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
    """Dwell fractions uniform on the simplex of (occupied slots, scan), from i.i.d. standard
    exponential draws ``(..., N + 1)`` (normalised exponentials are Dirichlet(1, …, 1)): empty
    slots get 0 and every radar spends at most T0, so the warm-up does not drive λ up for nothing."""
    e = torch.cat([exponentials[..., :-1] * occupied, exponentials[..., -1:]], dim=-1)
    return e[..., :-1] / e.sum(dim=-1, keepdim=True)


def executed_fractions_t(fraction: torch.Tensor, occupied: torch.Tensor, cap: float | torch.Tensor | None = None) -> torch.Tensor:
    """What the env executes (docs/model.md §6): empty slots 0, scaled down to sum 1 when above;
    with a ``cap`` (the agent's scan floor, in (0, 1]; or one per env, shaped to broadcast over
    the slots), scaled down to sum ``cap`` when above."""
    f = fraction * occupied
    total = f.sum(-1, keepdim=True)
    return f / torch.clamp(total if cap is None else total / cap, min=1.0)


def capped(fractions: torch.Tensor, observations: np.ndarray, cap: float | torch.Tensor | None) -> torch.Tensor:
    """A policy's dwell fractions ``(E, N)`` for the centralized ``observations`` with the scan
    floor ``cap`` (one for all, or ``(E, 1)``, one per env) applied (:func:`executed_fractions_t`);
    unchanged without one (the env then scales a sum above 1 itself)."""
    if cap is None:
        return fractions
    n = fractions.shape[-1]
    occupied = torch.from_numpy(np.asarray(observations)[:, observation_layout("centralized", n).weighted_cost] > 0)
    return executed_fractions_t(fractions, occupied, cap)


def executed_fractions(fraction: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """:func:`executed_fractions_t` on numpy arrays, as float32."""
    f = executed_fractions_t(torch.from_numpy(np.asarray(fraction)), torch.from_numpy(np.asarray(occupied)))
    return f.numpy().astype(np.float32)
