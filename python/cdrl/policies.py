"""The one protocol every policy implements, baselines and learned agents alike."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from cdrl.envs.vector import RadarVectorEnv


@runtime_checkable
class Policy(Protocol):
    """Maps a batch of observations to a batch of actions.

    ``act`` gets the observations of every env of ``env`` and ``env`` itself (baselines read
    its tracks; learned agents need only the observations) and returns dwell times in seconds,
    shape ``(num_envs, N)``, or dwell levels for ``observation = "per_target"`` policies.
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
