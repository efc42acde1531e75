"""The one protocol every policy implements, baselines and learned agents alike."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

from cdrl.envs.spaces import action_kind

if TYPE_CHECKING:
    from cdrl.envs.vector import RadarVectorEnv


@runtime_checkable
class Policy(Protocol):
    """Maps a batch of observations to a batch of actions.

    ``act`` gets the observations of every env of ``env`` and ``env`` itself (baselines read
    its tracks; learned agents need only the observations) and returns one action per env and
    track slot, shape ``(num_envs, N)``: dwell times in seconds, or dwell levels for a policy
    whose ``action_space`` (an optional attribute; by default what its observation's agents
    use, :func:`cdrl.envs.spaces.action_kind`) is ``"levels"``.
    """

    @property
    def name(self) -> str:
        """Short name used in tables and file names (``"EA"``, ``"CDRL-DDPG"``, ...)."""
        ...

    @property
    def observation(self) -> str:
        """The observation the policy reads: ``"centralized"`` or ``"per_target"``."""
        ...

    def act(self, observations: np.ndarray, env: RadarVectorEnv) -> np.ndarray: ...


def action_space_of(policy: Policy) -> str:
    """The action space of the env ``policy`` acts in: its ``action_space`` attribute if it has
    one, else its observation's default (``"levels"`` for ``per_target``, ``"seconds"``)."""
    return action_kind(policy.observation, getattr(policy, "action_space", None))


def stack(policies: Sequence[Policy], envs_each: int) -> Policy | None:
    """One policy acting for every member of ``policies`` on a vector env of
    ``len(policies) · envs_each`` radars, member ``k`` on envs ``[k·E, (k + 1)·E)``, so that the
    members of a method (its seeds, or the baselines) run as one batch: one env step and one
    forward pass per slot for all of them. Each member's envs see exactly the actions that
    member would take alone (to the rounding of a batched matmul).

    A policy type opts in with a ``stacked(members, envs_each)`` classmethod (``None`` when
    those members cannot share one, e.g. different networks' shapes); members of different
    types, observations or action spaces do not stack, and ``None`` is returned.
    """
    if envs_each < 1:
        raise ValueError(f"envs_each must be at least 1, got {envs_each}")
    if len(policies) == 1:
        return policies[0]
    kinds = {(p.observation, action_space_of(p), getattr(p, "max_tracks", None)) for p in policies}
    makers = {getattr(getattr(type(p), "stacked", None), "__func__", None) for p in policies}
    if len(kinds) != 1 or len(makers) != 1 or None in makers:
        return None
    return type(policies[0]).stacked(list(policies), envs_each)  # type: ignore[attr-defined,no-any-return]
