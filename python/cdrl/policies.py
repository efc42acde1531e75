"""The one protocol every policy implements, baselines and learned agents alike."""

from __future__ import annotations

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
