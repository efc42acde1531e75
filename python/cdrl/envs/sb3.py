"""A stable-baselines3 ``VecEnv`` over the Rust batch (SB3 rejects gymnasium vector envs).

SB3 resets an env in the step that ends its episode and passes the last observation in
``infos[i]["terminal_observation"]``; this adapter does exactly that, with
``"TimeLimit.truncated"`` set so that off-policy algorithms bootstrap through truncations.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvObs, VecEnvStepReturn

from cdrl._core import Scenario
from cdrl.envs.vector import RadarVectorEnv


class RadarSB3VecEnv(VecEnv):
    """``num_envs`` radars for stable-baselines3, e.g. ``DDPG("MlpPolicy", RadarSB3VecEnv(8))``.

    λ lives inside the env, so any SB3 algorithm trained on it optimises the Lagrangian reward.
    """

    def __init__(
        self,
        num_envs: int = 1,
        scenario: str | Scenario = "train",
        seed: int | None = None,
        observation: str = "centralized",
        num_threads: int | None = None,
        **overrides: Any,
    ) -> None:
        self.venv = RadarVectorEnv(num_envs, scenario, seed=seed, observation=observation, num_threads=num_threads, **overrides)
        self.render_mode = None
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self) -> VecEnvObs:
        seed = self._seeds[0]
        obs, info = self.venv.reset(seed=seed)
        self._reset_seeds()
        self.reset_infos = [{"lagrange_multiplier": float(v)} for v in info["lagrange_multiplier"]]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_async must be called before step_wait")
        obs, rewards, terminations, truncations, infos = self.venv.step(self._actions)
        self._actions = None
        dones = terminations | truncations
        # SB3 infos are one dict of scalars per env: the per-track-slot arrays stay out.
        keys = [k for k in infos if np.ndim(infos[k]) == 1]
        out = [{k: infos[k][i].item() for k in keys} for i in range(self.num_envs)]
        if dones.any():
            for i in np.flatnonzero(dones):
                out[i]["terminal_observation"] = obs[i].copy()
                out[i]["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            obs, _ = self.venv.reset(options={"reset_mask": dones})
        return obs, rewards, dones, out

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name) if hasattr(self.venv, attr_name) else getattr(self, attr_name)
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._indices(indices)]
