"""From slot-major rollout batches to transitions and whole episodes, the units datasets store.

A transition is one step that ran (autoreset steps, which ignore their action, are dropped):
``observation`` (what the policy saw), ``action``, ``reward``, ``next_observation``,
``terminated``, ``truncated`` and the step's infos, labelled with ``env``, ``episode`` (that
env's episode counter, from 0) and ``step`` (within the episode, from 0). Which episodes are
kept: ``episodes=None`` keeps every step; ``episodes=N`` keeps the first ``N`` episodes in the
order they end, which for the fixed-length episodes of every scenario is round by round, env
by env: env ``m`` keeps ``N // M`` episodes, plus one if ``m < N % M``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from cdrl.envs.vector import INFO_KEYS
from cdrl.rollouts.collect import RolloutBatch

#: Info arrays stored per transition: every info of the env (``resets`` excepted: datasets hold
#: only steps that ran), per-track-slot ones as rows of ``N``.
INFO_COLUMNS = (*(k for k in INFO_KEYS if k != "resets"), "cost")


def episodes_per_env(episodes: int, num_envs: int) -> np.ndarray:
    """How many episodes each env contributes to a dataset of ``episodes`` episodes."""
    return episodes // num_envs + (np.arange(num_envs) < episodes % num_envs)


def slots_for(episodes: int, num_envs: int, episode_slots: int) -> int:
    """Slots to collect so that the first ``episodes`` episodes end (each after the first
    starts with one autoreset step)."""
    rounds = -(-episodes // num_envs)
    return rounds * (episode_slots + 1) - 1


class Transitions:
    """Turns consecutive batches into transition columns, carrying episode counters across
    batches. ``keep`` (per env) limits the episodes kept; ``None`` keeps everything."""

    def __init__(self, num_envs: int, keep: np.ndarray | None = None) -> None:
        self.episode = np.zeros(num_envs, dtype=np.int64)
        self.step = np.zeros(num_envs, dtype=np.int64)
        self.keep = keep

    def columns(self, batch: RolloutBatch) -> dict[str, np.ndarray]:
        """The kept transitions of ``batch``, slot-major (slot, then env)."""
        for name in ("observations", "actions", "rewards", "terminations", "truncations", "resets"):
            if getattr(batch, name) is None:
                raise ValueError(f"datasets need batches that record {name}")
        if not batch.infos:
            raise ValueError("datasets need batches that record infos")
        obs, resets = batch.observations, batch.resets
        assert obs is not None and resets is not None and batch.terminations is not None and batch.truncations is not None
        before = np.concatenate([batch.initial_observations[None], obs[:-1]])
        done = batch.terminations | batch.truncations
        slots, m = resets.shape
        episode = np.empty((slots, m), dtype=np.int64)
        step = np.empty((slots, m), dtype=np.int64)
        for t in range(slots):
            episode[t], step[t] = self.episode, self.step
            live = ~resets[t]
            self.step += live
            self.episode += done[t]
            self.step[done[t]] = 0
        kept = ~resets if self.keep is None else ~resets & (episode < self.keep[None, :])
        env = np.broadcast_to(np.arange(m), (slots, m))
        out = {
            "env": env[kept],
            "episode": episode[kept],
            "step": step[kept],
            "observation": before[kept],
            "action": batch.actions[kept],  # type: ignore[index]
            "reward": batch.rewards[kept],  # type: ignore[index]
            "next_observation": obs[kept],
            "terminated": batch.terminations[kept],
            "truncated": batch.truncations[kept],
        }
        for k in INFO_COLUMNS:
            out[k] = batch.infos[k][kept]
        return out


@dataclass
class Episode:
    """One whole episode of one env: ``observations`` has one more row than ``actions``."""

    env: int
    index: int
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray]


def episodes(batches: Iterable[RolloutBatch], num_envs: int, count: int, active: int | None = None) -> Iterator[Episode]:
    """The first ``count`` episodes of a dataset of ``num_envs`` envs, in the order they end
    (ties by env), from consecutive batches of its first ``active`` envs (default all; the
    others contribute nothing when ``count < num_envs``)."""
    active = num_envs if active is None else active
    transitions = Transitions(active, episodes_per_env(count, num_envs)[:active])
    num_envs = active
    pending: list[list[dict[str, np.ndarray]]] = [[] for _ in range(num_envs)]
    emitted = 0
    for batch in batches:
        cols = transitions.columns(batch)
        # Group the slot-major rows by env (a stable sort keeps each env's rows in slot order),
        # cut each env's rows at its episode ends, then emit in the order the episodes ended.
        order = np.argsort(cols["env"], kind="stable")
        bounds = np.searchsorted(cols["env"][order], np.arange(num_envs + 1))
        ended = cols["terminated"] | cols["truncated"]
        finished: list[tuple[int, Episode]] = []
        for m in range(num_envs):
            rows = order[bounds[m] : bounds[m + 1]]
            start = 0
            for e in map(int, np.flatnonzero(ended[rows])):
                pending[m].append({k: v[rows[start : e + 1]] for k, v in cols.items()})
                finished.append((int(rows[e]), _episode(m, pending[m])))
                pending[m] = []
                start = e + 1
            if start < rows.size:
                pending[m].append({k: v[rows[start:]] for k, v in cols.items()})
        for _, episode in sorted(finished, key=lambda f: f[0]):
            yield episode
            emitted += 1
            if emitted == count:
                return


def _episode(env: int, parts: list[dict[str, np.ndarray]]) -> Episode:
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return Episode(
        env=env,
        index=int(cols["episode"][0]),
        observations=np.concatenate([cols["observation"], cols["next_observation"][-1:]]),
        actions=cols["action"],
        rewards=cols["reward"],
        terminations=cols["terminated"],
        truncations=cols["truncated"],
        infos={k: cols[k] for k in INFO_COLUMNS},
    )
