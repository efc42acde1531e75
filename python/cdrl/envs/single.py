"""``RadarEnv``: one radar as a ``gymnasium.Env``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from cdrl._core import Scenario
from cdrl.envs.vector import RadarVectorEnv


class RadarEnv(gym.Env):
    """One radar of a scenario (``"train"``, ``"case1"``, ... or a path), the same Rust code
    as :class:`RadarVectorEnv` with one env on one thread. Observations, actions and info
    keys are those of the vector env for a single radar."""

    # gymnasium declares metadata per instance, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self, scenario: str | Scenario = "train", seed: int | None = None, observation: str = "ddpg", **overrides: Any
    ) -> None:
        self._vec = RadarVectorEnv(1, scenario, seed=seed, observation=observation, num_threads=1, **overrides)
        self.scenario = self._vec.scenario
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs, info = self._vec.reset(seed=seed)
        return obs[0], {k: v[0] for k, v in info.items()}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, infos = self._vec.step(np.asarray(action)[None])
        info = {k: v[0] for k, v in infos.items()}
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def baseline_action(self, baseline: str, track_fraction: float = 0.9) -> np.ndarray:
        """Dwell times (s) that ``"ea"``, ``"da"`` or ``"oa"`` picks for the next slot."""
        return self._vec.baseline_actions(baseline, track_fraction)[0]

    def tracks(self) -> dict[str, np.ndarray]:
        """Confirmed tracks, as :meth:`RadarVectorEnv.tracks` without the env axis."""
        return {k: v[0] for k, v in self._vec.tracks().items()}

    def targets(self) -> dict[str, np.ndarray]:
        """Truth targets: ``id``, ``state``, ``age``, ``first_slot``."""
        return self._vec.targets()[0]
