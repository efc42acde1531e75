"""``RadarVectorEnv``: a native gymnasium ``VectorEnv`` over the Rust batch."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cdrl import scenarios
from cdrl._core import ActionError, Scenario
from cdrl._core import VecEnv as _CoreVecEnv
from cdrl.envs.spaces import action_space, observation_space

INFO_KEYS = (
    "utility",
    "tracking_cost",
    "n_miss",
    "budget_fraction",
    "requested_fraction",
    "lagrange_multiplier",
    "targets_present",
    "tracks",
    "confirmations",
    "confirmed_target_id",
    "confirmed_initiation_slots",
    "resets",
)


def check_actions(actions: Any, num_envs: int, max_tracks: int, discrete: bool) -> np.ndarray:
    """Actions as a C-contiguous (num_envs, max_tracks) array: float64 dwell times (s), or
    int64 dwell levels when ``discrete``; raises :class:`cdrl.ActionError` otherwise."""
    a = np.asarray(actions)
    expected = (num_envs, max_tracks)
    if a.shape != expected:
        raise ActionError(f"actions must have shape {expected} (num_envs, max_tracks), got {a.shape}")
    if discrete:
        if a.dtype.kind not in "iu":
            raise ActionError(f"per_target actions are dwell levels and must be integers, got dtype {a.dtype}")
        return np.ascontiguousarray(a, dtype=np.int64)
    if a.dtype.kind not in "fiu":
        raise ActionError(f"actions must be numeric dwell times in seconds, got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.float64)


def infos_of(out: dict[str, np.ndarray], scenario: Scenario) -> dict[str, np.ndarray]:
    """The ``infos`` dict of a core step: the info keys plus ``cost`` = Σ τ/T0 − Θmax."""
    infos = {key: out[key] for key in INFO_KEYS}
    infos["cost"] = out["budget_fraction"] - scenario.budget_limit
    return infos


def _seed_value(seed: Any) -> int:
    """A seed as the core's unsigned 64-bit integer; a clear error for anything else."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"a seed must be an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def fresh_seed() -> int:
    return int(np.random.default_rng().integers(0, 2**63 - 1))


class RadarVectorEnv(VectorEnv):
    """``num_envs`` radars of one scenario, stepped in parallel in Rust.

    Autoreset follows gymnasium's ``NEXT_STEP`` mode: the step after an episode ends ignores
    that env's action and returns its reset observation with reward 0 (``infos["resets"]``
    marks it). Episodes never terminate; they are truncated after ``episode_slots`` slots.

    ``infos`` is a dict of arrays: ``utility`` (U_t), ``tracking_cost`` (Σ w c, m²), ``n_miss``,
    ``budget_fraction`` (executed Σ τ/T0), ``requested_fraction``, ``lagrange_multiplier``
    (λ_t that priced the reward), ``cost`` (budget_fraction − Θmax, for constrained-RL
    libraries), ``targets_present``, ``tracks``, ``confirmations`` and, per slot,
    ``confirmed_target_id`` and ``confirmed_initiation_slots`` (T_init, −1 for none).
    """

    # gymnasium declares metadata per instance, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int,
        scenario: str | Scenario = "train",
        seed: int | None = None,
        observation: str = "ddpg",
        num_threads: int | None = None,
        **overrides: Any,
    ) -> None:
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self.scenario = scenarios.load(scenario, **overrides)
        self.observation = observation
        self.single_observation_space = observation_space(self.scenario, observation)
        self.single_action_space = action_space(self.scenario, observation)
        self.num_envs = int(num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._initial_seed = fresh_seed() if seed is None else int(seed)
        self._core = _CoreVecEnv(self.scenario, self.num_envs, self._initial_seed, observation, num_threads)
        self._seeded = False
        self.closed = False
        self.render_mode = None

    @property
    def num_threads(self) -> int:
        """Worker threads of the Rust batch."""
        return self._core.num_threads

    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env. ``seed`` an int: env ``m`` restarts stream ``(seed, m)``. ``seed`` a
        list of ``G`` ints (``G`` dividing ``num_envs``): the envs split into ``G`` consecutive
        groups, and env ``j`` of group ``g`` restarts stream ``(seed[g], j)``, exactly as env ``j``
        of a ``RadarVectorEnv(num_envs // G, seed=seed[g])`` would (with ``G = num_envs`` this is
        gymnasium's one seed per env). ``None`` continues the streams (the first reset uses the
        constructor's seed)."""
        if isinstance(seed, (list, tuple)):
            groups = [_seed_value(s) for s in seed]
            if not groups or self.num_envs % len(groups):
                raise ValueError(f"a list of seeds needs a length dividing num_envs = {self.num_envs}, got {len(groups)}")
            self._seeded = True
            obs = self._core.reset_groups(groups)
        else:
            if seed is None and not self._seeded:
                seed = self._initial_seed
            self._seeded = True
            obs = self._core.reset(None if seed is None else _seed_value(seed))
        lam = self._core.lagrange_multipliers()
        return obs, {"lagrange_multiplier": lam}

    def _actions(self, actions: Any) -> np.ndarray:
        return check_actions(actions, self.num_envs, self.scenario.max_tracks, discrete=self.observation == "per_target")

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with dwell times (s) or, for ``per_target``, dwell levels."""
        a = self._actions(actions)
        if not self._seeded:
            self.reset()
        out = self._core.step_levels(a) if a.dtype == np.int64 else self._core.step(a)
        return out["observations"], out["rewards"], out["terminations"], out["truncations"], infos_of(out, self.scenario)

    def baseline_actions(self, baseline: str, track_fraction: float = 0.9) -> np.ndarray:
        """Dwell times (s) that ``"ea"``, ``"da"`` or ``"oa"`` picks for every env's next slot."""
        return self._core.baseline_actions(baseline, track_fraction)

    @property
    def lagrange_multipliers(self) -> np.ndarray:
        """Each env's current λ (the multiplier that prices its next action)."""
        return self._core.lagrange_multipliers()

    def set_lagrange_multipliers(self, values: npt.ArrayLike) -> None:
        """Sets each env's λ, e.g. to resume training where a checkpoint stopped."""
        v = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.num_envs,))
        self._core.set_lagrange_multipliers(np.ascontiguousarray(v))

    def tracks(self) -> dict[str, np.ndarray]:
        """Confirmed tracks: ``active`` (num_envs, N), ``state`` (num_envs, N, 4; m, m/s),
        ``covariance`` (num_envs, N, 4, 4), ``target_id`` (num_envs, N; −1 for a false track
        or an empty slot), ``cost`` (m²) and ``weight``."""
        return self._core.tracks()

    def targets(self) -> list[dict[str, np.ndarray]]:
        """Truth per env: ``id``, ``state`` (K, 4; m, m/s), ``age`` and ``first_slot`` (slots)."""
        return self._core.targets()

    def slots(self) -> np.ndarray:
        """Each env's current slot index."""
        return self._core.slots()

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: the Rust batch is freed with the object."""
