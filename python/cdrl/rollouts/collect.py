"""Rollouts by the million: a policy and a batch of envs stepped for many slots, returned as a
structure of arrays shaped ``(slots, num_envs, ...)``.

Built-in policies (EA, DA and OA at any tracking fraction, :class:`Constant` and
:class:`Uniform` dwell times) run inside the Rust core for a whole chunk of slots per call, with
the GIL released and no Python between slots (``radar_core::rollout``). Any other
:class:`cdrl.policies.Policy` (a trained agent) goes through the ordinary vector loop, batched
over the envs. Both give the same arrays for the same policy and seed.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from cdrl._core import MAX_COLLECT_BYTES, STEP_OUTPUTS, RolloutPolicy, Scenario
from cdrl.baselines import BASELINES, DEFAULT_TRACK_FRACTION, _Baseline
from cdrl.envs.spaces import canonical_observation
from cdrl.envs.vector import INFO_KEYS, RadarVectorEnv, infos_of
from cdrl.policies import Policy, action_space_of
from cdrl.rollouts.loop import Stacked, run

#: What a batch can hold; ``record`` picks from these.
FIELDS = ("observations", "actions", "rewards", "terminations", "truncations", "resets", "infos")
#: Episode metrics kept per finished episode (means per slot, ``length`` in slots).
EPISODE_METRICS = ("utility", "tracking_cost", "n_miss", "budget_fraction", "reward")
#: The step outputs every chunk needs whatever it records: the episode accounts' inputs.
ACCOUNTED = ("rewards", "terminations", "truncations", "resets", *(m for m in EPISODE_METRICS if m != "reward"))


def core_outputs(record: Sequence[str]) -> tuple[str, ...]:
    """The step outputs the core fills for a batch that keeps ``record`` (:data:`FIELDS`): the
    episode accounts' inputs, the observations if recorded, every info if the infos are; in
    the table's order. An output not named is neither allocated nor filled."""
    names = set(ACCOUNTED) | ({"observations"} & set(record)) | (set(INFO_KEYS) if "infos" in record else set())
    return tuple(name for name, _ in STEP_OUTPUTS if name in names)


DEFAULT_MAX_BYTES = 256 << 20
#: The policies the core runs by name.
BUILT_IN = (*BASELINES, "random")


@dataclass(frozen=True)
class Constant:
    """The same dwell times (s, one per track slot) in every env and slot."""

    dwells_s: Sequence[float]
    name: str = "constant"


@dataclass(frozen=True)
class Uniform:
    """Dwell times uniform on ``[low_s, high_s)`` seconds, independently per env, track slot and
    slot; env ``m`` draws from its own stream of the rollout's seed, so the draws do not depend
    on the thread count. ``None`` bounds: ``[0, 2 Θmax T0 / N)``, whose expected request is the
    budget Θmax·T0."""

    low_s: float | None = None
    high_s: float | None = None
    name: str = "random"


PolicySpec = str | Policy | Constant | Uniform


@dataclass
class RolloutBatch:
    """``slots`` consecutive slots of ``num_envs`` envs, slot axis first.

    ``observations[t]`` is what step ``t`` returned (the observation after its action);
    ``initial_observations`` is what the envs showed before step 0, so the observation the
    policy saw at step ``t`` is ``observations[t - 1]`` (``initial_observations`` for ``t = 0``).
    ``actions`` are dwell times (s) or, for a policy whose ``action_space`` is ``"levels"``, dwell levels. Autoreset is
    gymnasium's ``NEXT_STEP``: a step with ``resets`` true ignored its action and returned the
    next episode's first observation with reward 0. ``infos`` holds the env's info arrays
    (``utility``, ``tracking_cost``, ``n_miss``, ``budget_fraction``, ``cost``, ...).
    ``episodes`` lists the episodes that ended within this batch: ``env``, ``episode`` (that
    env's episode counter), ``length`` (slots) and the per-slot means of
    :data:`EPISODE_METRICS`. ``first_slot`` is the index of this batch's first step in the run.
    """

    first_slot: int
    initial_observations: np.ndarray
    observations: np.ndarray | None = None
    actions: np.ndarray | None = None
    rewards: np.ndarray | None = None
    terminations: np.ndarray | None = None
    truncations: np.ndarray | None = None
    resets: np.ndarray | None = None
    infos: dict[str, np.ndarray] = field(default_factory=dict)
    episodes: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def slots(self) -> int:
        """Slots in this batch."""
        return 0 if self.rewards is None else int(self.rewards.shape[0])

    @staticmethod
    def concatenate(batches: Sequence[RolloutBatch]) -> RolloutBatch:
        """One batch of consecutive batches (the first one's initial observations)."""
        if not batches:
            raise ValueError("no batches to concatenate")

        def cat(values: list[Any]) -> Any:
            return None if values[0] is None else np.concatenate(values)

        first = batches[0]
        return RolloutBatch(
            first_slot=first.first_slot,
            initial_observations=first.initial_observations,
            **{f: cat([getattr(b, f) for b in batches]) for f in FIELDS if f != "infos"},
            infos={k: np.concatenate([b.infos[k] for b in batches]) for k in first.infos},
            episodes={k: np.concatenate([b.episodes[k] for b in batches]) for k in first.episodes},
        )


class _EpisodeAccounts:
    """Running sums of every env's current episode, carried across chunks.

    Vectorised over slots (no Python loop per slot): with cumulative sums ``C`` over a chunk,
    an episode that ends at slot ``t`` of env ``m`` sums ``C[t] − C[t_prev]`` (plus what it
    carried in from earlier chunks when it began before this one). The means therefore agree
    across chunkings to float rounding, not bit for bit (the arrays themselves do)."""

    def __init__(self, num_envs: int) -> None:
        self.index = np.zeros(num_envs, dtype=np.int64)
        self.length = np.zeros(num_envs, dtype=np.int64)
        self.sums = {k: np.zeros(num_envs) for k in EPISODE_METRICS}

    def update(self, rewards: np.ndarray, resets: np.ndarray, done: np.ndarray, infos: Mapping[str, np.ndarray]) -> dict:
        live = ~resets
        values = {k: (rewards if k == "reward" else infos[k]) for k in EPISODE_METRICS}
        length = np.cumsum(live, axis=0)
        sums = {k: np.cumsum(np.where(live, v, 0.0), axis=0) for k, v in values.items()}
        t, m = np.nonzero(done)
        by_env = np.lexsort((t, m))
        t, m = t[by_env], m[by_env]
        first = np.r_[True, m[1:] != m[:-1]] if m.size else np.zeros(0, dtype=bool)
        prev = np.where(first, 0, np.r_[0, t[:-1]])

        def segment(c: np.ndarray, carry: np.ndarray) -> np.ndarray:
            return c[t, m] - np.where(first, 0, c[prev, m]) + np.where(first, carry[m], 0)

        n = segment(length, self.length)
        rows: dict[str, np.ndarray] = {"env": m, "length": n}
        rank = np.arange(m.size) - np.flatnonzero(first).repeat(np.diff(np.r_[np.flatnonzero(first), m.size]))
        rows["episode"] = self.index[m] + rank
        for k in EPISODE_METRICS:
            rows[k] = segment(sums[k], self.sums[k]) / n
        # Carry what follows each env's last end (or the whole chunk) into the next chunk.
        last_t = np.full(done.shape[1], -1)
        last_t[m] = t
        ended = last_t >= 0
        tail = lambda c: c[-1] - np.where(ended, c[np.maximum(last_t, 0), np.arange(c.shape[1])], 0)  # noqa: E731
        self.length = np.where(ended, 0, self.length) + tail(length)
        for k in EPISODE_METRICS:
            self.sums[k] = np.where(ended, 0.0, self.sums[k]) + tail(sums[k])
        np.add.at(self.index, m, 1)
        # Report in the order the episodes ended (slot, then env).
        order = np.lexsort((m, t))
        return {k: v[order] for k, v in rows.items()}


def _core_policy(policy: PolicySpec, env: RadarVectorEnv, seed: int, track_fraction: float | npt.ArrayLike) -> Any:
    """The core's version of a built-in policy, or ``None`` for one that needs Python."""
    s = env.scenario
    if isinstance(policy, str):
        name = policy.lower()
        if name in BASELINES:
            fractions = np.ascontiguousarray(np.atleast_1d(np.asarray(track_fraction, dtype=np.float64)))
            return RolloutPolicy.baseline(name, fractions)
        if name == "random":
            return _core_policy(Uniform(), env, seed, track_fraction)
        raise ValueError(f"unknown policy {policy!r}; expected one of {', '.join(BUILT_IN)}, or a Policy object")
    if isinstance(policy, _Baseline):
        return RolloutPolicy.baseline(policy.rule, np.array([policy.track_fraction]))
    if isinstance(policy, Constant):
        dwells = np.ascontiguousarray(policy.dwells_s, dtype=np.float64)
        if dwells.shape != (s.max_tracks,):
            raise ValueError(f"Constant needs {s.max_tracks} dwell times (one per track slot), got shape {dwells.shape}")
        return RolloutPolicy.constant(dwells)
    if isinstance(policy, Uniform):
        high = 2 * s.budget_limit * s.revisit_interval_s / s.max_tracks if policy.high_s is None else policy.high_s
        low = 0.0 if policy.low_s is None else policy.low_s
        return RolloutPolicy.uniform(float(low), float(high), seed, env.num_envs)
    if isinstance(policy, Policy):
        return None
    raise TypeError(f"policy must be a name, Constant, Uniform or a cdrl.policies.Policy, got {type(policy).__name__}")


def policy_name(policy: PolicySpec) -> str:
    """A short name for headers and dataset ids."""
    return policy.lower() if isinstance(policy, str) else str(policy.name).lower()


def chunk_slots(env: RadarVectorEnv, max_bytes: int, outputs: Sequence[str] | None = None) -> int:
    """The most slots per chunk whose arrays fit in ``max_bytes`` (at least 1), at the size the
    core allocates per slot for ``outputs`` (default: every step output)."""
    return max(1, min(max_bytes, MAX_COLLECT_BYTES) // env.rollout_bytes_per_slot(outputs))


def iter_collect(
    policy: PolicySpec,
    scenario: str | Scenario = "train",
    num_envs: int = 1024,
    slots: int = 2000,
    seed: int = 0,
    *,
    record: Sequence[str] = FIELDS,
    track_fraction: float | npt.ArrayLike = DEFAULT_TRACK_FRACTION,
    chunk: int | None = None,
    max_bytes: int = DEFAULT_MAX_BYTES,
    observation: str | None = None,
    num_threads: int | None = None,
    **overrides: Any,
) -> Iterator[RolloutBatch]:
    """:func:`collect` as consecutive batches of at most ``chunk`` slots (default: as many as
    fit in ``max_bytes``), for runs that do not fit in memory. Concatenated, they equal what
    :func:`collect` returns."""
    unknown = set(record) - set(FIELDS)
    if unknown:
        raise ValueError(f"unknown record fields {sorted(unknown)}; choose from {', '.join(FIELDS)}")
    if not isinstance(slots, (int, np.integer)) or slots < 1:
        raise ValueError(f"slots must be a positive integer, got {slots!r}")
    if observation is None:
        observation = policy.observation if isinstance(policy, Policy) and not isinstance(policy, str) else "centralized"
    kind = action_space_of(policy) if isinstance(policy, Policy) and not isinstance(policy, (str, _Baseline)) else None
    # The same selection for a policy stepped from Python: its env fills the infos the batch needs.
    needed = core_outputs(record)
    infos = None if "infos" in record else tuple(k for k in needed if k in INFO_KEYS)
    env = RadarVectorEnv(
        num_envs,
        scenario,
        seed=seed,
        observation=observation,
        action_space=kind,
        num_threads=num_threads,
        infos=infos,
        **overrides,
    )
    core = _core_policy(policy, env, seed, track_fraction)
    observation = canonical_observation(observation)
    if (
        isinstance(policy, Policy)
        and not isinstance(policy, _Baseline)
        and canonical_observation(policy.observation) != observation
    ):
        raise ValueError(f"policy {policy.name} reads {policy.observation!r} observations, not {observation!r}")
    s = env.scenario
    obs, _ = env.reset()
    size = chunk or chunk_slots(env, max_bytes, needed if core is not None else None)
    if size < 1:
        raise ValueError(f"chunk must be a positive number of slots, got {chunk!r}")
    accounts = _EpisodeAccounts(num_envs)
    done_so_far = 0
    while done_so_far < slots:
        t = min(size, slots - done_so_far)
        first = obs
        if core is not None:
            actions, out = env.rollout(core, t, needed)
            obs = out["observations"][-1] if "observations" in out else env.observe()
        else:
            actions, out = _python_loop(policy, env, obs, t)  # type: ignore[arg-type]
            obs = out["observations"][-1]
        done = out["terminations"] | out["truncations"]
        episodes = accounts.update(out["rewards"], out["resets"], done, out)
        batch = RolloutBatch(first_slot=done_so_far, initial_observations=first, episodes=episodes)
        for f in record:
            if f == "infos":
                batch.infos = infos_of(out, s)
            else:
                setattr(batch, f, actions if f == "actions" else out[f])
        done_so_far += t
        yield batch


def _python_loop(policy: Policy, env: RadarVectorEnv, obs: np.ndarray, slots: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``slots`` steps of ``policy`` through the vector env, stacked like the core's output."""
    stacked = Stacked()
    run(policy.act, env, obs, slots, observers=(stacked,))
    return stacked.arrays([k for k in INFO_KEYS if k in stacked.steps[0].infos])


def collect(
    policy: PolicySpec,
    scenario: str | Scenario = "train",
    num_envs: int = 1024,
    slots: int = 2000,
    seed: int = 0,
    *,
    record: Sequence[str] = FIELDS,
    track_fraction: float | npt.ArrayLike = DEFAULT_TRACK_FRACTION,
    chunk: int | None = None,
    max_bytes: int | None = None,
    observation: str | None = None,
    num_threads: int | None = None,
    **overrides: Any,
) -> RolloutBatch:
    """``slots`` slots of ``num_envs`` envs of ``scenario`` under ``policy``, env ``m`` on random
    stream ``(seed, m)`` as in :class:`cdrl.RadarVectorEnv`.

    ``policy``: ``"ea"``, ``"da"``, ``"oa"`` (at ``track_fraction`` δ, one value or one per env),
    ``"random"`` (:class:`Uniform` with its defaults), a :class:`Constant` or :class:`Uniform`,
    or any :class:`cdrl.policies.Policy` (its own observation kind). ``record`` picks which of
    :data:`FIELDS` the batch keeps. The whole run is held in memory, so by default it is one
    call into the core (chunks only where it exceeds the core's per-call limit); ``chunk`` slots
    per call otherwise. The chunking never changes the result. Use :func:`iter_collect`, which
    holds at most ``max_bytes`` at a time, when the run does not fit in memory.
    """
    batches = list(
        iter_collect(
            policy,
            scenario,
            num_envs,
            slots,
            seed,
            record=record,
            track_fraction=track_fraction,
            chunk=chunk,
            max_bytes=MAX_COLLECT_BYTES if max_bytes is None else max_bytes,
            observation=observation,
            num_threads=num_threads,
            **overrides,
        )
    )
    # One batch needs no copy; several (a run past the per-call limit, or an explicit chunk)
    # are joined.
    return batches[0] if len(batches) == 1 else RolloutBatch.concatenate(batches)
