"""``RadarEnv``: one radar as a ``gymnasium.Env``."""

from __future__ import annotations

import dataclasses
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from cdrl import scenarios
from cdrl._core import ReplayEnv, Scenario
from cdrl._core import VecEnv as _CoreVecEnv
from cdrl.envs.guard import guarded
from cdrl.envs.spaces import action_kind, canonical_observation, check_observation, dwell_times, observation_space
from cdrl.envs.spaces import action_space as _action_space
from cdrl.envs.vector import check_actions, fresh_seed, infos_of, rebuild, restore, seed_value
from cdrl.scenarios import DEFAULT_TRACK_FRACTION


class RadarEnv(gym.Env):
    """One radar of a scenario (``"train"``, ``"case1"``, ... or a path): the Rust core with
    one env on one thread. Observations, actions and info keys are those of
    :class:`cdrl.RadarVectorEnv` for a single radar.

    ``noise=(uniforms, normals)`` replays those draws instead of a seeded random stream (in
    the order documented in :mod:`cdrl.reference`), so that another implementation driven by
    the same sequence can be compared step by step. ``action_space`` as for
    :class:`cdrl.RadarVectorEnv`. ``scenario_toml`` is a whole scenario as TOML text, used
    instead of ``scenario`` (what :func:`env_spec` stores, so that a dataset's env spec,
    which holds JSON, rebuilds the scenario that made it).
    """

    # gymnasium declares metadata per instance, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        scenario: str | Scenario = "train",
        seed: int | None = None,
        observation: str = "centralized",
        noise: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
        action_space: str | None = None,
        scenario_toml: str | None = None,
        **overrides: Any,
    ) -> None:
        check_observation(observation)
        scenarios.check_keywords("RadarEnv", overrides)
        if scenario_toml is not None:
            scenario = Scenario.from_toml(scenario_toml)
        self.scenario = scenarios.load(scenario, **overrides)
        self.observation = canonical_observation(observation)
        self.action_kind = action_kind(observation, action_space)
        self.discrete = self.action_kind == "levels"
        self.observation_space = observation_space(self.scenario, observation)
        self.action_space = _action_space(self.scenario, observation, self.action_kind)
        self._symmetric = self.action_kind == "symmetric"
        self._replay = noise is not None
        if noise is not None:
            uniforms, normals = (np.ascontiguousarray(x, dtype=np.float64).ravel() for x in noise)
            self._core: _CoreVecEnv | ReplayEnv = ReplayEnv(self.scenario, uniforms, normals, observation)
        else:
            self._core = _CoreVecEnv(self.scenario, 1, fresh_seed() if seed is None else seed_value(seed), observation, 1)
        self._initial_seed = seed
        self._seeded = False
        self._init_args = {"scenario": self.scenario, "seed": seed, "observation": observation, "action_space": self.action_kind}
        self.closed = False

    @guarded
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            seed = seed_value(seed)
        super().reset(seed=seed)
        if self._replay:
            if seed is not None:
                raise ValueError("a replayed noise sequence takes no seed")
            obs = self._core.reset(None)
        else:
            if seed is None and not self._seeded:
                seed = self._initial_seed
            obs = self._core.reset(seed)
        self._seeded = True
        return obs[0], {"lagrange_multiplier": float(self._core.lagrange_multipliers()[0])}

    @guarded
    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = check_actions([action], 1, self.scenario.max_tracks, self.discrete)
        if self._symmetric:
            a = dwell_times(a, self.scenario)
        out = self._core.step_levels(a) if self.discrete else self._core.step(a)
        info = {k: v[0] for k, v in infos_of(out, self.scenario).items()}
        return out["observations"][0], float(out["rewards"][0]), bool(out["terminations"][0]), bool(out["truncations"][0]), info

    @guarded
    def baseline_action(self, baseline: str, track_fraction: float = DEFAULT_TRACK_FRACTION, price: float = 0.0) -> np.ndarray:
        """Dwell times (s) that ``"ea"``, ``"da"`` or ``"oa"`` picks for the next slot (``price``:
        as :meth:`cdrl.RadarVectorEnv.baseline_actions`)."""
        return self._core.baseline_actions(
            baseline, np.array([track_fraction], dtype=np.float64), np.array([price], dtype=np.float64)
        )[0]

    @guarded
    def tracks(self) -> dict[str, np.ndarray]:
        """Confirmed tracks, as :meth:`cdrl.RadarVectorEnv.tracks` without the env axis."""
        return {k: v[0] for k, v in self._core.tracks().items()}

    @guarded
    def targets(self) -> dict[str, np.ndarray]:
        """Truth targets: ``id``, ``state`` (K, 4; m, m/s), ``age``, ``first_slot``."""
        return self._core.targets()[0]

    @guarded
    def get_state(self) -> bytes:
        """The whole simulation state as bytes, as :meth:`cdrl.RadarVectorEnv.get_state` for one
        env (a one-env ``RadarVectorEnv`` of the same scenario takes it too). Not for a replay of a
        noise sequence, whose state is the sequence itself."""
        return self._snapshotable().get_state()

    @guarded
    def set_state(self, state: bytes) -> None:
        """Restores a :meth:`get_state` of an env of the same scenario (``ValueError`` otherwise, and
        the env is unchanged)."""
        restore(self._snapshotable(), state)
        self._seeded = True

    def _snapshotable(self) -> _CoreVecEnv:
        """The core env, which has snapshots unless it replays a noise sequence."""
        if isinstance(self._core, ReplayEnv):
            raise TypeError(
                "a RadarEnv replaying a noise sequence has no state snapshot and cannot be pickled; "
                "build a new one with the same noise"
            )
        return self._core

    def __reduce__(self) -> tuple[Any, ...]:
        # As RadarVectorEnv.__reduce__: constructor arguments plus the state.
        self._snapshotable()
        return (rebuild, (type(self), self._init_args, self.get_state() if self._seeded else None))

    def close(self) -> None:
        """Marks the env closed: later calls raise :class:`cdrl.envs.guard.ClosedEnvError`."""
        self.closed = True
        super().close()


def env_spec(
    scenario: Scenario, observation: str = "centralized", action_space: str | None = None
) -> gym.envs.registration.EnvSpec:
    """The registered ``cdrl/Radar-v0`` spec with JSON keyword arguments that rebuild
    ``scenario`` (its whole TOML), the observation and the action space, and
    ``max_episode_steps`` its episode length: what a dataset stores so that ``gym.make(spec)``
    (Minari's ``recover_environment``, d3rlpy) gives back the env that made it."""
    base = gym.spec("cdrl/Radar-v0")
    kwargs = {"scenario_toml": scenario.to_toml(), "observation": canonical_observation(observation)}
    if action_space is not None:
        kwargs["action_space"] = action_space
    return dataclasses.replace(base, kwargs=kwargs, max_episode_steps=int(scenario.episode_slots))
