"""Training on several scenarios at once: a mixture of skies stepped as one vector env.

A training scenario named ``"train+train_mixed"`` is a *mixture*: every member's envs are split
equally among the named scenarios (contiguous within the member, in the order named), each part
stepped by its own :class:`~cdrl.envs.vector.RadarVectorEnv`, and the whole presented at the
largest part's number of track slots N. A part with fewer slots is padded with empty ones: zero
weighted cost and zero dwell, which is exactly what its own core writes for a slot that holds
no track, and the padded columns of an action are dropped before the part steps. So an agent
that reads a slot's occupancy from its cost (CDRL-SET) sees a five-slot radar as a ten-slot one
with five slots empty, and one network learns on both skies.

Why: CDRL-SET trains at ten slots on ``train_mixed`` (docs/model.md §10), whose held-out
utility does not rank its seeds as the paper's five-slot cases do, while held-out ``train``
does (docs/training.md, "CDRL-SET, ten seeds against ten"); a mixture holds both skies.

Only the centralized observation pads this way (a per-target observation would need padded
rows as well, and the per-target agents are N-specific). The parts must share the revisit
interval T0, the budget limit Θmax and the dwell levels: they price one action the same way.
Part 0 runs member g's envs on its streams ``(seed_g, j)``, as a plain env would; part p > 0 on
``(seed_{g,p}, j)`` with ``seed_{g,p}`` derived from ``(seed_g, p)``, so no two parts share a
stream.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from cdrl import scenarios
from cdrl._core import Scenario
from cdrl.envs.spaces import canonical_observation, observation_layout
from cdrl.envs.vector import RadarVectorEnv, seed_value
from cdrl.scenarios import MIXTURE_SEPARATOR, parts_of

#: Per-slot infos whose padding is −1 ("no confirmation here"); every other one pads with 0.
PAD_MINUS_ONE = ("confirmed_target_id", "confirmed_initiation_slots")


def is_mixture(name: Any) -> bool:
    """Whether ``name`` names a mixture of scenarios (two or more parts)."""
    return isinstance(name, str) and MIXTURE_SEPARATOR in name


def part_seed(seed: int, part: int) -> int:
    """The seed of part ``part``'s streams for a member seeded ``seed``: the seed itself for
    part 0 (a mixture of one is the plain env), else one derived from both."""
    if part == 0:
        return seed
    return int(np.random.SeedSequence([seed, part]).generate_state(1, np.uint64)[0] >> np.uint64(1))


def widest(parts: Sequence[Scenario]) -> Scenario:
    """The part with the most track slots (the first of them): the mixture's shape."""
    return max(parts, key=lambda s: s.max_tracks)


def load_parts(name: str) -> list[Scenario]:
    """Every part of ``name`` (:func:`parts_of`), loaded; ``ValueError`` where two parts price an
    action differently (T0, Θmax or the dwell levels differ)."""
    loaded = [scenarios.load(p) for p in parts_of(name)]
    for field in ("revisit_interval_s", "budget_limit", "dwell_levels"):
        values = {getattr(s, field) for s in loaded}
        if len(values) > 1:
            raise ValueError(f"the parts of scenario mixture {name!r} differ in {field} ({sorted(values)}); they must share it")
    return loaded


def shape_of(name: str) -> Scenario:
    """The scenario whose shape (N, T0, Θmax) a training scenario gives its agent: the scenario
    itself, or a mixture's widest part."""
    return widest(load_parts(name)) if is_mixture(name) else scenarios.load(name)


class MixtureVectorEnv:
    """``num_envs`` radars, member-major in ``groups`` groups, each group split equally among
    ``parts`` (see the module docs). It steps, resets and holds λ as
    :class:`~cdrl.envs.vector.RadarVectorEnv` does, at the widest part's N: what the training
    loop and the centralized trainers use of an env."""

    def __init__(
        self,
        num_envs: int,
        parts: Sequence[Scenario],
        groups: int = 1,
        observation: str = "centralized",
        action_space: str | None = None,
    ) -> None:
        if canonical_observation(observation) != "centralized":
            raise ValueError("a scenario mixture pads the centralized observation only; per-target agents need one scenario")
        if not parts:
            raise ValueError("a scenario mixture needs at least one part")
        if groups < 1 or num_envs % groups or (num_envs // groups) % len(parts):
            raise ValueError(
                f"a mixture of {len(parts)} scenarios needs envs per member divisible by {len(parts)}; "
                f"got {num_envs} envs in {groups} groups"
            )
        self.parts = list(parts)
        self.scenario = widest(self.parts)
        self.num_envs, self.groups = int(num_envs), int(groups)
        self.observation = "centralized"
        self.envs = [
            RadarVectorEnv(self.num_envs // len(parts), s, observation=observation, action_space=action_space) for s in parts
        ]
        per_group, per_part = self.num_envs // groups, self.num_envs // groups // len(parts)
        # rows[p]: where part p's envs sit in the mixture (group-major, then part, then env).
        self.rows = [
            np.array([g * per_group + p * per_part + j for g in range(groups) for j in range(per_part)])
            for p in range(len(parts))
        ]
        self._layout = observation_layout("centralized", self.scenario.max_tracks)
        # Each part's observation segments and where they go in the mixture's row, once.
        self._copies = [
            [
                (slice(start, start + length), slice(self._layout[name].start, self._layout[name].start + length))
                for name, start, length in observation_layout("centralized", s.max_tracks).segments
            ]
            for s in parts
        ]

    def _pad(self, obs: Sequence[np.ndarray]) -> np.ndarray:
        out = np.zeros((self.num_envs, self._layout.row_len))
        for rows, part, copies in zip(self.rows, obs, self._copies, strict=True):
            for src, dst in copies:
                out[rows, dst] = part[:, src]
        return out

    def _merge(self, values: Sequence[np.ndarray], key: str = "") -> np.ndarray:
        first = np.asarray(values[0])
        if first.ndim == 1:
            out = np.empty(self.num_envs, dtype=first.dtype)
            for rows, v in zip(self.rows, values, strict=True):
                out[rows] = v
            return out
        fill = -1 if key in PAD_MINUS_ONE else 0
        out = np.full((self.num_envs, self.scenario.max_tracks, *first.shape[2:]), fill, dtype=first.dtype)
        for rows, v in zip(self.rows, values, strict=True):
            out[rows, : v.shape[1]] = v
        return out

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Resets every env; ``seed`` one int per group (or one int: every group seeded so), as
        ``RadarVectorEnv.reset(seed=[...])`` takes it. Options are not supported."""
        if options:
            raise ValueError("a scenario mixture resets every env; it takes no reset options")
        seeds = (
            None if seed is None else [seed_value(s) for s in (seed if isinstance(seed, (list, tuple)) else [seed] * self.groups)]
        )
        if seeds is not None and len(seeds) != self.groups:
            raise ValueError(f"a scenario mixture of {self.groups} groups needs {self.groups} seeds, got {len(seeds)}")
        obs = [env.reset(seed=None if seeds is None else [part_seed(s, p) for s in seeds])[0] for p, env in enumerate(self.envs)]
        return self._pad(obs), {"lagrange_multiplier": self.lagrange_multipliers()}

    def step(self, actions: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every part with its rows of ``actions`` ``(num_envs, N)``, cut to its own slots
        (a padded slot's action is dropped: it holds no track)."""
        a = np.asarray(actions)
        if a.shape[:2] != (self.num_envs, self.scenario.max_tracks):
            raise ValueError(f"actions must have shape ({self.num_envs}, {self.scenario.max_tracks}), got {a.shape}")
        outs = [env.step(a[rows, : s.max_tracks]) for env, rows, s in zip(self.envs, self.rows, self.parts, strict=True)]
        obs, rewards, terms, truncs, infos = zip(*outs, strict=True)
        merged = {key: self._merge([i[key] for i in infos], key) for key in infos[0]}
        return self._pad(obs), self._merge(rewards), self._merge(terms), self._merge(truncs), merged

    def lagrange_multipliers(self) -> np.ndarray:
        """Each env's current λ."""
        return self._merge([env.lagrange_multipliers() for env in self.envs])

    def set_lagrange_multipliers(self, values: npt.ArrayLike) -> None:
        """Sets each env's λ."""
        v = np.broadcast_to(np.asarray(values, dtype=np.float64), (self.num_envs,))
        for env, rows in zip(self.envs, self.rows, strict=True):
            env.set_lagrange_multipliers(v[rows])

    def close(self) -> None:
        for env in self.envs:
            env.close()
