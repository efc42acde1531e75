"""``RadarVectorEnv``: a native gymnasium ``VectorEnv`` over the Rust batch."""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cdrl import scenarios
from cdrl._core import MAX_ENVS, MAX_THREADS, STEP_OUTPUTS, ActionError, RolloutPolicy, Scenario
from cdrl._core import VecEnv as _CoreVecEnv
from cdrl.envs.guard import guarded
from cdrl.envs.spaces import action_kind, canonical_observation, dwell_times, observation_space
from cdrl.envs.spaces import action_space as _action_space
from cdrl.scenarios import DEFAULT_TRACK_FRACTION

#: Step outputs that are not the observation, reward or episode flags: every one is an info.
#: Derived from the core's table (``radar_core::outputs``), so a new output needs no edit here.
INFO_KEYS = tuple(name for name, _ in STEP_OUTPUTS if name not in ("observations", "rewards", "terminations", "truncations"))


def check_actions(actions: Any, num_envs: int, max_tracks: int, discrete: bool) -> np.ndarray:
    """Actions as a C-contiguous (num_envs, max_tracks) array: float64 dwell times (s), or
    int64 dwell levels when ``discrete``; raises :class:`cdrl.ActionError` otherwise."""
    expected = (num_envs, max_tracks)
    try:
        a = np.asarray(actions)
    except (ValueError, TypeError) as e:
        raise ActionError(f"actions must be an array of shape {expected} (num_envs, max_tracks): {e}") from e
    if a.shape != expected:
        raise ActionError(f"actions must have shape {expected} (num_envs, max_tracks), got {a.shape}")
    if discrete:
        if a.dtype.kind not in "iu":
            raise ActionError(f"dwell levels must be integers, got dtype {a.dtype}")
        if a.dtype.kind == "u" and a.size and a.max() > np.iinfo(np.int64).max:
            # Cast to int64 it would wrap round and be reported as a negative level.
            raise ActionError(f"dwell levels must be small non-negative integers, got {int(a.max())}")
        return np.ascontiguousarray(a, dtype=np.int64)
    if a.dtype.kind not in "fiu":
        raise ActionError(f"actions must be numeric dwell times in seconds, got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.float64)


#: The step outputs every ``RadarVectorEnv.step`` returns outside its infos.
STEP_RETURNS = ("observations", "rewards", "terminations", "truncations")


def infos_of(out: Mapping[str, Any], scenario: Scenario) -> dict[str, Any]:
    """The ``infos`` dict of a core step: the info keys it holds, plus ``cost`` = Σ τ/T0 − Θmax
    where it holds the budget fraction."""
    infos = {key: out[key] for key in INFO_KEYS if key in out}
    if "budget_fraction" in out:
        infos["cost"] = out["budget_fraction"] - scenario.budget_limit
    return infos


def core_outputs_of(infos: Sequence[str] | None) -> list[str] | None:
    """The core outputs for a ``RadarVectorEnv`` that returns ``infos`` (info keys; ``None``:
    all of them, and ``None`` is returned). ``ValueError`` names an unknown key."""
    if infos is None:
        return None
    if isinstance(infos, str):
        raise ValueError(f"infos must be a sequence of info keys, got the string {infos!r}")
    unknown = [k for k in infos if k not in (*INFO_KEYS, "cost")]
    if unknown:
        raise ValueError(f"unknown info key {unknown[0]!r}; expected any of {', '.join((*INFO_KEYS, 'cost'))}")
    wanted = {*STEP_RETURNS, *infos, *(["budget_fraction"] if "cost" in infos else [])} - {"cost"}
    return [name for name, _ in STEP_OUTPUTS if name in wanted]


def seed_value(seed: Any) -> int:
    """A seed as the core's unsigned 64-bit integer; a clear error for anything else."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"a seed must be an integer in [0, 2**64), got {seed!r}")
    return int(seed)


def _autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """An autoreset mode from the enum, its name or its value (``"next_step"``/``"NextStep"``,
    ``"same_step"``, ``"disabled"``), case-insensitively."""
    if isinstance(mode, AutoresetMode):
        return mode
    known = {k: m for m in AutoresetMode for k in (m.name.lower(), m.value.lower())}
    if isinstance(mode, str) and mode.lower() in known:
        return known[mode.lower()]
    raise ValueError(f"unknown autoreset_mode {mode!r}; expected one of 'next_step', 'same_step', 'disabled'")


def fresh_seed() -> int:
    return int(np.random.default_rng().integers(0, 2**63 - 1))


class RadarVectorEnv(VectorEnv):
    """``num_envs`` radars of one scenario, stepped in parallel in Rust.

    ``autoreset_mode`` is one of gymnasium's three (declared in ``metadata["autoreset_mode"]``
    and as the attribute). ``NEXT_STEP`` (default): the step after an episode ends ignores that
    env's action and returns its reset observation with reward 0 (``infos["resets"]`` marks it).
    ``SAME_STEP``: the step that ends an episode returns the reset observation, with the last one
    in ``infos["final_obs"]`` and its infos in ``infos["final_info"]`` (masks ``_final_obs``,
    ``_final_info``). ``DISABLED``: an ended env must be restarted with
    ``reset(options={"reset_mask": mask})`` before the next step. Episodes never terminate; they
    are truncated after ``episode_slots`` slots.

    ``infos`` is a dict of arrays: ``utility`` (U_t), ``tracking_cost`` (Σ w c, m²), ``n_miss``,
    ``budget_fraction`` (executed Σ τ/T0), ``requested_fraction``, ``lagrange_multiplier``
    (λ_t that priced the reward), ``cost`` (budget_fraction − Θmax, for constrained-RL
    libraries), ``targets_present``, ``tracks``, ``confirmations``, ``rejected_measurements``
    (measurements the filter found numerically unusable, normally 0), ``max_track_cost`` (the
    largest unweighted c_n, m²), ``lost_tracks`` (tracks the deletion rule ended, docs/model.md
    §5), ``scan_time_s`` (τ_s, s)
    and, shaped ``(num_envs, N)``: ``confirmed_target_id`` and ``confirmed_initiation_slots``
    (T_init), one entry per track confirmed this step **in the order of confirmation, not by
    track slot** (−1 past the step's confirmations, and for a false track's target or an
    unknown T_init), then per track slot ``executed_dwells`` (s, after masking and scaling) and
    ``active`` (the slot holds a track for the next action). ``infos=`` names
    the keys a step returns (default: all); the core neither allocates nor fills the others, so
    a caller that needs three pays for three.

    ``action_space="seconds"`` (the default for ``centralized``) takes dwell times in seconds;
    ``"symmetric"`` takes actions in ``[−1, 1]^N`` mapped linearly onto ``[0, T0]``
    (τ = (a + 1) T0 / 2), as stable-baselines3's checker recommends; ``"levels"`` (the default
    for ``per_target``) takes dwell levels 0..L−1 (level l is l·T0/(L−1) s). Any observation
    takes any of the three.
    """

    # gymnasium declares metadata per instance, so it cannot be a ClassVar here.
    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int,
        scenario: str | Scenario = "train",
        seed: int | None = None,
        observation: str = "centralized",
        num_threads: int | None = None,
        action_space: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        infos: Sequence[str] | None = None,
        **overrides: Any,
    ) -> None:
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        # The core's limits, checked before the spaces are batched, so that an absurd count is a
        # ValueError rather than a MemoryError.
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or not 1 <= num_envs <= MAX_ENVS:
            raise ValueError(f"num_envs must be an integer in [1, {MAX_ENVS}], got {num_envs!r}")
        if num_threads is not None and (
            not isinstance(num_threads, (int, np.integer)) or isinstance(num_threads, bool) or not 1 <= num_threads <= MAX_THREADS
        ):
            raise ValueError(f"num_threads must be None or an integer in [1, {MAX_THREADS}], got {num_threads!r}")
        scenarios.check_keywords("RadarVectorEnv", overrides)
        self.scenario = scenarios.load(scenario, **overrides)
        self.observation = canonical_observation(observation)
        self.action_kind = action_kind(observation, action_space)
        self.discrete = self.action_kind == "levels"
        self.single_observation_space = observation_space(self.scenario, observation)
        self.single_action_space = _action_space(self.scenario, observation, self.action_kind)
        self._symmetric = self.action_kind == "symmetric"
        self.num_envs = int(num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._initial_seed = fresh_seed() if seed is None else seed_value(seed)
        self._core = _CoreVecEnv(
            self.scenario, self.num_envs, self._initial_seed, observation, num_threads, core_outputs_of(infos)
        )
        # The keys asked for: "cost" makes the core fill the budget fraction it is computed from.
        self._info_keys = None if infos is None else tuple(infos)
        self._seeded = False
        self._init_args = {
            "num_envs": self.num_envs,
            "scenario": self.scenario,
            "seed": self._initial_seed,
            "observation": observation,
            "num_threads": num_threads,
            "action_space": self.action_kind,
            "autoreset_mode": self.autoreset_mode,
            "infos": None if infos is None else tuple(infos),
        }
        self.closed = False
        self.render_mode = None

    @property
    def num_threads(self) -> int:
        """Worker threads of the Rust batch."""
        return self._core.num_threads

    @guarded
    def reset(
        self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env. ``seed`` an int: env ``m`` restarts stream ``(seed, m)``. ``seed`` a
        list of ``G`` ints (``G`` dividing ``num_envs``): the envs split into ``G`` consecutive
        groups, and env ``j`` of group ``g`` restarts stream ``(seed[g], j)``, exactly as env ``j``
        of a ``RadarVectorEnv(num_envs // G, seed=seed[g])`` would (with ``G = num_envs`` this is
        gymnasium's one seed per env). ``None`` continues the streams (the first reset uses the
        constructor's seed).

        ``options={"reset_mask": mask}`` (a boolean array, one entry per env) resets only the
        envs where ``mask`` is true, on their continuing streams, and returns every env's
        observation: how ``autoreset_mode=DISABLED`` restarts ended episodes."""
        mask = None if options is None else options.get("reset_mask")
        if mask is not None and self._seeded:
            if seed is not None:
                raise ValueError("reset takes a seed or a reset_mask, not both")
            m = np.asarray(mask)
            if m.shape != (self.num_envs,) or m.dtype != np.bool_:
                raise ValueError(f"reset_mask must be a boolean array of shape ({self.num_envs},), got {m.dtype} {m.shape}")
            obs = self._core.reset_some(np.ascontiguousarray(m))
            return obs, {"lagrange_multiplier": self._core.lagrange_multipliers()}
        if isinstance(seed, (list, tuple)):
            groups = [seed_value(s) for s in seed]
            if not groups or self.num_envs % len(groups):
                raise ValueError(f"a list of seeds needs a length dividing num_envs = {self.num_envs}, got {len(groups)}")
            self._seeded = True
            obs = self._core.reset_groups(groups)
        else:
            if seed is None and not self._seeded:
                seed = self._initial_seed
            self._seeded = True
            obs = self._core.reset(None if seed is None else seed_value(seed))
        lam = self._core.lagrange_multipliers()
        return obs, {"lagrange_multiplier": lam}

    def _actions(self, actions: Any) -> np.ndarray:
        a = check_actions(actions, self.num_envs, self.scenario.max_tracks, discrete=self.discrete)
        return dwell_times(a, self.scenario) if self._symmetric else a

    @guarded
    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env with dwell times (s), symmetric actions or dwell levels (``action_space``)."""
        a = self._actions(actions)
        if not self._seeded:
            # A rejected action must change nothing, not even start the implicit first reset.
            if self.discrete:
                self._core.check_levels(a)
            else:
                self._core.check_actions(a)
            self.reset()
        # The core marks the envs whose episode ended as waiting for a reset; under DISABLED
        # only reset(options={"reset_mask": ...}) may restart them.
        if self.autoreset_mode == AutoresetMode.DISABLED and (ended := self._core.pending_resets()).any():
            raise RuntimeError(
                f"envs {np.flatnonzero(ended).tolist()} ended their episodes; with autoreset_mode=DISABLED "
                "call reset(options={'reset_mask': mask}) before the next step"
            )
        out = self._core.step_levels(a) if self.discrete else self._core.step(a)
        obs = out["observations"]
        infos: dict[str, Any] = infos_of(out, self.scenario)
        if self._info_keys is not None and len(infos) != len(self._info_keys):
            infos = {key: infos[key] for key in self._info_keys}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:  # the core's own mode: nothing to add
            return obs, out["rewards"], out["terminations"], out["truncations"], infos
        done = out["terminations"] | out["truncations"]
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            # SAME_STEP, with gymnasium's keys: the ended envs' last observation and infos, each
            # with a mask; the returned observation of an ended env is its reset observation.
            final_obs = np.empty(self.num_envs, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
            final_info: dict[str, Any] = {}
            for key, value in infos.items():
                final_info[key], final_info[f"_{key}"] = value, done
            infos["final_obs"], infos["_final_obs"] = final_obs, done
            infos["final_info"], infos["_final_info"] = final_info, done
            obs = self._core.reset_some(done)
        return obs, out["rewards"], out["terminations"], out["truncations"], infos

    @guarded
    def baseline_actions(
        self, baseline: str, track_fraction: float | npt.ArrayLike = DEFAULT_TRACK_FRACTION, price: float | npt.ArrayLike = 0.0
    ) -> np.ndarray:
        """Dwell times (s), shape ``(num_envs, N)``, that ``"ea"``, ``"da"`` or ``"oa"`` picks for
        every env's next slot. ``track_fraction`` (δ ∈ [0, 1]) is one value for all envs or one
        per env. ``price`` (m² of weighted tracking cost per second of dwell, ≥ 0; OA only, one
        value or one per env) floors OA's multiplier: where the tracks' best dwells at that price
        fit in δ T0 together, a slot takes those and spends less than δ T0 (no second of the rest
        would buy ``price`` of cost), otherwise it is OA's allocation; 0 is OA."""
        fractions, prices = (
            np.ascontiguousarray(np.atleast_1d(np.asarray(v, dtype=np.float64))) for v in (track_fraction, price)
        )
        for name, v in (("track_fraction", fractions), ("price", prices)):
            if v.ndim != 1 or v.shape[0] not in (1, self.num_envs):
                raise ValueError(f"{name} must be a number or one value per env ({self.num_envs}), got shape {v.shape}")
        return self._core.baseline_actions(baseline, fractions, prices)

    def lagrange_multipliers(self) -> np.ndarray:
        """Each env's current λ (the multiplier that prices its next action): a fresh array, as
        :meth:`slots` and :meth:`tentative_buffers` are."""
        return self._core.lagrange_multipliers()

    @guarded
    def set_lagrange_multipliers(self, values: npt.ArrayLike) -> None:
        """Sets each env's λ, e.g. to resume training where a checkpoint stopped."""
        v = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.num_envs,))
        self._core.set_lagrange_multipliers(np.ascontiguousarray(v))

    @guarded
    def tracks(self) -> dict[str, np.ndarray]:
        """Confirmed tracks: ``active`` (num_envs, N), ``state`` (num_envs, N, 4; m, m/s),
        ``covariance`` (num_envs, N, 4, 4), ``target_id`` (num_envs, N; −1 for a false track
        or an empty slot), ``cost`` (m²) and ``weight``."""
        return self._core.tracks()

    @guarded
    def targets(self) -> list[dict[str, np.ndarray]]:
        """Truth per env: ``id``, ``state`` (K, 4; m, m/s), ``age`` and ``first_slot`` (slots)."""
        return self._core.targets()

    @guarded
    def episode_features(self) -> list[dict[str, Any]]:
        """Each env's current ``weights`` rule (a dict) and ``interference`` regions (a list of
        dicts, coordinates in m), in the scenario file's form: the scenario's, unless its
        ``[randomize]`` section drew them for this episode (docs/model.md §9)."""
        return [tomllib.loads(text) for text in self._core.episode_features()]

    @guarded
    def tentative_buffers(self) -> np.ndarray:
        """Each env's number of tentative initiation buffers (docs/model.md §5): detections the
        radar is still confirming. A false alarm opens one too; the radar cannot tell them
        apart. A confirmed buffer waiting for a free track slot does not count."""
        return self._core.tentative_buffers()

    @guarded
    def slots(self) -> np.ndarray:
        """Each env's current slot index."""
        return self._core.slots()

    def rollout_bytes_per_slot(self, outputs: Sequence[str] | None = None) -> int:
        """Bytes one slot of :meth:`rollout` returns for the whole batch: the step outputs named
        in ``outputs`` (default: all) and the actions."""
        return self._core.bytes_per_slot(None if outputs is None else list(outputs))

    @guarded
    def rollout(
        self, policy: RolloutPolicy, slots: int, outputs: Sequence[str] | None = None
    ) -> tuple[np.ndarray, Mapping[str, Any]]:
        """``slots`` steps under a built-in policy in one call into the core, with no Python
        between slots (what :mod:`cdrl.rollouts` runs): the actions ``(slots, num_envs, N)`` and
        the core's step outputs named in ``outputs`` (default: every one of ``STEP_OUTPUTS``;
        the others are neither allocated nor filled), each with a leading slot axis.
        ``NEXT_STEP`` autoreset only."""
        if self.autoreset_mode != AutoresetMode.NEXT_STEP:
            raise ValueError(f"rollout runs the core's NEXT_STEP autoreset, not {self.autoreset_mode.name}")
        if not self._seeded:
            self.reset()
        return self._core.collect(policy, slots, None if outputs is None else list(outputs))

    @guarded
    def observe(self) -> np.ndarray:
        """Every env's current observation: what its last step or reset returned."""
        return self._core.observations()

    @guarded
    def get_state(self) -> bytes:
        """The whole simulation state of every env as bytes: random stream positions, truth,
        tracks, initiation buffers, λ, slots and pending autoresets. :meth:`set_state` on an env
        of the same scenario and ``num_envs`` continues bit-identically from here, whatever its
        seed, thread count or observation kind: for branching a simulation (rollout and
        tree-search planners), pickling, and moving an env to another process. The bytes are
        CBOR data (no code), checked against the scenario when restored."""
        return self._core.get_state()

    @guarded
    def set_state(self, state: bytes) -> None:
        """Restores a :meth:`get_state`; a ``ValueError`` names why a state does not fit (another
        scenario or batch size, damaged bytes) and then the env is unchanged."""
        restore(self._core, state)
        self._seeded = True

    def __reduce__(self) -> tuple[Any, ...]:
        # Rebuilt from the constructor's arguments (the scenario pickles as its TOML) and the
        # state, so that pickle, deepcopy and process pools see the same env; a never-reset env
        # is rebuilt as one, to keep its implicit first reset.
        return (rebuild, (type(self), self._init_args, self.get_state() if self._seeded else None))

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: the Rust batch is freed with the object."""


def restore(core: _CoreVecEnv, state: Any) -> None:
    """Sets ``core`` to ``state`` (the bytes of a ``get_state``); ``TypeError`` for anything else."""
    if not isinstance(state, (bytes, bytearray, memoryview)):
        raise TypeError(f"state must be the bytes get_state() returned, got {type(state).__name__}")
    core.set_state(bytes(state))


def rebuild(cls: type[Any], init_args: dict[str, Any], state: bytes | None) -> Any:
    """An env of class ``cls`` built with ``init_args`` and, where given, set to ``state``."""
    env = cls(**init_args)
    if state is not None:
        env.set_state(state)
    return env


# Pickles of an env written before the rebuild function became public name it so.
_rebuild = rebuild
