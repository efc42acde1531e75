"""What both trainers share: the config base, the training loop of a population, its counters,
evaluation schedule, logs, progress bar, checkpoints and resume.

A trainer is an :class:`Algorithm` (``ddpg.py``, ``dqn.py``): how to act, what to store and how
to make one gradient update — for K members at once. :class:`TrainingRun` drives it:

1. one :class:`~cdrl.envs.vector.RadarVectorEnv` of ``K × num_envs`` radars, member k's group
   of envs seeded from member k's seed (``RadarVectorEnv.reset(seed=[...])``);
2. every vector step: act, step every env (λ moves inside each env), store;
3. from ``learning_starts`` on: ``updates_per_step`` batched updates per vector step; the losses
   stay on the tensor side (summed, no per-update ``.item()``) until the next log row;
4. every ``eval_every`` env steps (of one member) and at the end: one log row per member
   (losses, λ, budget fraction, utility since the last row, and a short held-out evaluation of
   every member's greedy policy, all members in one batch), and one checkpoint per member.

Member k writes ``dirs[k]/checkpoint.pt`` and ``dirs[k]/log.csv``; each checkpoint is a complete
single-agent checkpoint (a population of one writes the same file a single run would).
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch
from tqdm import tqdm

from cdrl import scenarios
from cdrl._core import Scenario
from cdrl.agents import checkpoint
from cdrl.agents.logging import RunLogger
from cdrl.agents.options import RunConfig, option
from cdrl.agents.population import MemberSeeds, member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.envs import mixture
from cdrl.envs.spaces import observation_layout
from cdrl.envs.vector import RadarVectorEnv
from cdrl.rollouts.loop import SLOT_METRICS, MetricSums, reported, run


def check_positive_integers(config: Any, names: Sequence[str]) -> None:
    """Raises ``ValueError`` naming the first field of ``config`` in ``names`` that is not a
    positive integer (a bool is not one)."""
    for name in names:
        value = getattr(config, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")


#: The values of :attr:`TrainConfig.dual_scope`.
DUAL_SCOPES = ("env", "member")


@dataclass
class TrainConfig(RunConfig):
    """What the gradient trainers share (beyond :class:`~cdrl.agents.options.RunConfig`'s
    scenario, seed and ``num_envs``: envs per member, each vector step giving that many env
    steps per member): collection, replay and evaluation."""

    total_steps: int = option(800_000, "env steps per seed", flag="steps")
    """Env steps (slots of one radar) to collect per member, over its envs."""
    updates_per_step: int = option(2, "gradient updates per vector step (the update-to-data ratio is this / --num-envs)")
    """Gradient updates per vector step (update-to-data ratio = this / num_envs)."""
    learning_starts: int = option(
        5_000, "env steps per seed before learning starts (the off-policy trainers act at random until then)"
    )
    """Env steps (per member) before learning starts."""
    gamma: float = option(0.9, "discount factor of the returns the agents learn (the paper's: 0.9)")
    """Discount factor (paper: 0.9)."""
    buffer_size: int = 1_000_000
    """Replay capacity per member (paper: 1e6), capped at what training can fill."""
    eval_every: int = option(50_000, "env steps between log rows and checkpoints")
    """Env steps between log rows, held-out evaluations and checkpoints."""
    eval_episodes: int = 4
    """Episodes of each held-out evaluation."""
    eval_slots: int = 500
    """Slots per held-out evaluation episode."""
    eval_scenario: str | None = None
    """Scenario of the held-out evaluations (name or .toml path, the training scenario's number
    of track slots); ``None``: the training scenario (of a mixture, its part with the most track
    slots: ``cdrl.envs.mixture``)."""
    eval_seed: int = 10_000
    """Base seed of the held-out evaluation (the same episodes for every member and every
    evaluation, so rows compare; training streams are ``SeedSequence``-derived, never this)."""
    tensorboard: bool = option(False, "also write TensorBoard scalars")
    """Also write TensorBoard scalars."""
    dual_scope: str = option(
        "env",
        "env: every env updates its own λ each slot (the paper's); member: one λ per seed, the mean of its envs' updates",
        choices=DUAL_SCOPES,
    )
    """Whose budget moves λ while training. ``env``: every env updates its own λ from its own
    slot (the paper's, and the only rule in evaluation). ``member``: after each vector step the
    member's envs share one λ, the mean of their updated values (with the gradient rule and no
    env at λ = 0, the paper's update of the batch-mean budget). An agent's own overspend then
    barely moves the λ it pays next (1/``num_envs`` of it), so λ need not climb to where a
    slot's price survives being paid back (docs/training.md, "The constrained part")."""
    torch_threads: int = 0
    """Threads of torch's CPU kernels; 0: one for populations of fewer than 4 members (their
    updates are bound by per-op overhead, which threads only add to), every core otherwise."""

    def validate(self) -> None:
        """Raises ``ValueError`` naming the first field out of range."""
        check_positive_integers(self, ("total_steps", "num_envs", "eval_every", "eval_episodes", "eval_slots", "buffer_size"))
        if self.updates_per_step < 0 or self.learning_starts < 0:
            raise ValueError("updates_per_step and learning_starts must be non-negative")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"gamma must lie in [0, 1), got {self.gamma}")
        if self.dual_scope not in DUAL_SCOPES:
            raise ValueError(f"dual_scope must be one of {', '.join(DUAL_SCOPES)}, got {self.dual_scope!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class VectorStep:
    """One step of a population's vector env, as an algorithm stores it (:meth:`Algorithm.store`)."""

    obs: np.ndarray
    """The observations the actions answered (every member's envs, member-major)."""
    actions: np.ndarray
    """The actions sent to the env."""
    rewards: np.ndarray
    """The λ-priced rewards, one per env."""
    next_obs: np.ndarray
    """The observations after the step (a reset's first one where ``infos["resets"]``)."""
    infos: dict[str, Any]
    """Every step output (``infos["resets"]`` marks NEXT_STEP reset steps, whose action the env
    ignored; e.g. the utility, for a trainer that does not learn from the λ-priced reward)."""
    env: Any = None
    """The env, at ``next_obs``'s state: what the radar knows there beyond the observation."""


class Algorithm(Protocol):
    """One learning algorithm for a population of K members (see the module docs)."""

    algo: str
    """Short name stored in checkpoints (``"ddpg"``, ``"dqn"``)."""
    name: str
    """Display name (``"CDRL-DDPG"``)."""
    observation: str
    """The env observation it reads."""
    action_space: str
    """The env action space its ``act`` and ``greedy`` return (``"seconds"`` or ``"levels"``)."""
    loss_names: tuple[str, ...]
    """The keys :meth:`update` returns (logged as columns from the first row on)."""

    def act(self, obs: np.ndarray, env_steps: int, env: Any) -> np.ndarray:
        """Actions for all ``K × num_envs`` envs of ``env`` (member-major), exploring. ``env``
        (:func:`training_env`'s) is there for what the radar knows beyond the observation (its
        buffers, a baseline's dwells); the paper's agents read only ``obs``."""
        ...

    def store(self, step: VectorStep) -> None:
        """Stores the vector step's transitions (:class:`VectorStep`)."""
        ...

    def update(self) -> dict[str, torch.Tensor]:
        """One gradient update of every member; its losses, each ``(K,)`` (none, and no update
        counted, while there is nothing to learn from yet)."""
        ...

    def log_extras(self, env_steps: int) -> dict[str, float]:
        """Schedule values to log (ε, ...)."""
        ...

    def member_state(self, k: int) -> dict[str, Any]:
        """Member ``k``'s networks, optimizer moments and generator, as plain data."""
        ...

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        """Restores what :meth:`member_state` returned."""
        ...

    def greedy(self, obs: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        """Every member's greedy actions (no exploration) for the ``K × E`` envs of ``env``,
        member-major."""
        ...


def held_out_evaluation(
    algorithm: Algorithm, members: int, scenario: Scenario, episodes: int, slots: int, seed: int
) -> dict[str, np.ndarray]:
    """Every member's greedy policy for ``episodes`` episodes of ``slots`` slots on streams
    ``(seed, j)`` that training never uses — the same episodes for every member, all members
    in one batch of ``members × episodes`` envs. Returns each metric's per-member mean."""
    scen = scenarios.load(scenario, time={"episode_slots": slots})
    env = RadarVectorEnv(
        members * episodes, scen, observation=algorithm.observation, action_space=algorithm.action_space, infos=SLOT_METRICS
    )
    obs, _ = env.reset(seed=[seed] * members)
    sums = MetricSums(members * episodes, reduce=lambda v: v.reshape(members, episodes).mean(axis=1))
    run(algorithm.greedy, env, obs, slots, observers=(sums,))
    return {f"eval_{reported(m)}": v for m, v in sums.means().items()}


def training_env(
    scenario: str, num_envs: int, groups: int, observation: str, action_space: str
) -> RadarVectorEnv | mixture.MixtureVectorEnv:
    """The env a population of ``groups`` members trains on, ``num_envs`` envs member-major: a
    :class:`~cdrl.envs.vector.RadarVectorEnv` of ``scenario``, or for a mixture (names joined
    by ``+``) a :class:`~cdrl.envs.mixture.MixtureVectorEnv` of its parts (the loop needs
    reset, step and λ of it, nothing more)."""
    if mixture.is_mixture(scenario):
        parts = mixture.load_parts(scenario)
        return mixture.MixtureVectorEnv(num_envs, parts, groups=groups, observation=observation, action_space=action_space)
    return RadarVectorEnv(num_envs, scenarios.load(scenario), observation=observation, action_space=action_space)


def linear_schedule(start: float, end: float, fraction: float, progress: float) -> float:
    """``start`` → ``end`` linearly over the first ``fraction`` of training, then ``end``."""
    if fraction <= 0:
        return end
    return start + (end - start) * min(1.0, progress / fraction)


class TrainingInterrupted(RuntimeError):
    """Training stopped by Ctrl-C; ``checkpoints`` lists the last checkpoint of each member."""

    def __init__(self, checkpoints: Sequence[Path], env_steps: int) -> None:
        self.checkpoints = list(checkpoints)
        where = ", ".join(str(p) for p in self.checkpoints) or "none written yet"
        super().__init__(f"training interrupted; last checkpoints (at {env_steps:,} env steps): {where}")


def member_dirs(out: str | Path, seeds: Sequence[int] | None) -> list[Path]:
    """Where each member writes: ``out`` itself for a single run (``seeds`` None), else
    ``out/seed_<s>`` for every seed."""
    return [Path(out)] if seeds is None else [Path(out) / f"seed_{s}" for s in seeds]


def run_members(
    make: Callable[[list[MemberSeeds]], Algorithm],
    config: TrainConfig,
    out: str | Path,
    seeds: Sequence[int] | None,
    resume: bool,
    progress: bool,
) -> list[Path]:
    """Builds the algorithm for ``seeds`` (``None``: the single run ``[config.seed]``) and trains
    it (:class:`TrainingRun`); returns the members' checkpoints."""
    config.validate()
    members = [member_seeds(s) for s in ([config.seed] if seeds is None else seeds)]
    torch.set_num_threads(config.torch_threads or (1 if len(members) < 4 else os.cpu_count() or 1))
    if len({m.base for m in members}) != len(members):
        raise ValueError(f"seeds must be distinct, got {list(seeds or [])}")
    return TrainingRun(config, make(members), members, member_dirs(out, seeds), resume, progress).run()


def population_trainer(make: Callable[[Any, list[MemberSeeds]], Algorithm], title: str) -> Callable[..., list[Path]]:
    """The ``train`` function of a gradient trainer whose algorithm ``make(config, members)``
    builds (titled ``title`` in its docs): ``train(config, out, seeds=None, resume=False,
    progress=True)`` trains ``seeds`` (default ``[config.seed]``, written to ``out/``; several
    seeds train as one population, seed s written to ``out/seed_s/``) and returns the
    checkpoints (:func:`run_members`)."""

    def train(
        config: Any, out: str | Path, seeds: Sequence[int] | None = None, resume: bool = False, progress: bool = True
    ) -> list[Path]:
        return run_members(lambda members: make(config, members), config, out, seeds, resume, progress)

    train.__doc__ = f"Trains {title} for ``seeds`` (:func:`cdrl.agents.training.population_trainer`)."
    return train


def transition_arrays(infos: dict[str, Any], rewards: np.ndarray, scaling: Scaling) -> tuple[np.ndarray, np.ndarray]:
    """Which envs' steps make a transition (a NEXT_STEP reset step, whose action the env
    ignored, does not) and their scaled rewards, one per env ``(K·E,)``, on the host (for a
    trainer to move to its device with the step's other arrays: ``agents.device``)."""
    return ~infos["resets"], scaling.reward(rewards)


def env_transitions(
    infos: dict[str, Any], rewards: np.ndarray, scaling: Scaling, members: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Which envs' steps ``(K, E)`` make a transition (a NEXT_STEP reset step, whose action the
    env ignored, does not) and their scaled rewards ``(K, E)``, for a centralized agent."""
    keep, reward = transition_arrays(infos, rewards, scaling)
    return torch.from_numpy(keep).view(members, -1), torch.from_numpy(reward).view(members, -1)


def effort(state: dict[str, Any]) -> tuple[str, str]:
    """What a :class:`TrainingRun` checkpoint's training took: the work per member and the wall
    time (the members trained together), as ``TRAINING.md`` states them."""
    work = f"{state['env_steps']:,} env steps over {state['config']['num_envs']} envs, {state['updates']:,} gradient updates"
    return work, f"{state['wall_s'] / 60:.1f} min for the whole population"


def finished(state: dict[str, Any], config: TrainConfig) -> bool:
    """Whether a :class:`TrainingRun` checkpoint is at ``config.total_steps`` already."""
    return int(state["env_steps"]) >= config.total_steps


def with_multipliers(obs: np.ndarray, lam: np.ndarray, observation: str, n: int) -> np.ndarray:
    """A copy of the observations ``obs`` (either kind, N = ``n``) holding the multipliers
    ``lam`` (one per env) where the env writes λ (every per-target row holds it)."""
    out = obs.copy()
    out[..., observation_layout(observation, n).multiplier] = lam.reshape(-1, *([1] * (obs.ndim - 2)))
    return out


class TrainingRun:
    """Trains ``algorithm`` for ``members``, member k writing into ``dirs[k]``. With
    ``resume``, every member continues from ``dirs[k]/checkpoint.pt``."""

    def __init__(
        self,
        config: TrainConfig,
        algorithm: Algorithm,
        members: Sequence[MemberSeeds],
        dirs: Sequence[str | Path],
        resume: bool = False,
        progress: bool = True,
    ) -> None:
        if len(members) != len(dirs) or not members:
            raise ValueError(f"need one output folder per member, got {len(members)} members and {len(dirs)} folders")
        self.config, self.algorithm = config, algorithm
        self.members = list(members)
        self.dirs = [Path(d) for d in dirs]
        k, e = len(self.members), config.num_envs
        self.env = training_env(config.scenario, k * e, k, algorithm.observation, algorithm.action_space)
        self.scenario = self.env.scenario
        self.eval_scenario = self.scenario if config.eval_scenario is None else scenarios.load(config.eval_scenario)
        if self.eval_scenario.max_tracks != self.scenario.max_tracks:
            raise ValueError(
                f"eval_scenario {config.eval_scenario!r} has {self.eval_scenario.max_tracks} track slots; "
                f"the training scenario {config.scenario!r} has {self.scenario.max_tracks}"
            )
        self.obs, _ = self.env.reset(seed=[m.env for m in self.members])
        self.env_steps, self.updates, self.wall_s = 0, 0, 0.0
        if resume:
            self._resume()
        self.progress = progress
        self._written: list[Path] = []

    @property
    def checkpoint_paths(self) -> list[Path]:
        return [d / "checkpoint.pt" for d in self.dirs]

    def _resume(self) -> None:
        states = [checkpoint.load(p) for p in self.checkpoint_paths]
        steps = {s["env_steps"] for s in states}
        if len(steps) != 1:
            raise ValueError(f"cannot resume a population whose members stopped at different steps: {sorted(steps)}")
        for k, (state, member) in enumerate(zip(states, self.members, strict=True)):
            if state.get("policy_only"):
                raise ValueError(
                    f"{self.checkpoint_paths[k]} holds a policy only (no optimizer state); it cannot resume training"
                )
            if state["algo"] != self.algorithm.algo:
                raise ValueError(f"{self.checkpoint_paths[k]} is a {state['algo']} checkpoint, not {self.algorithm.algo}")
            if state["seed"] != member.base:
                raise ValueError(f"{self.checkpoint_paths[k]} was trained with seed {state['seed']}, not {member.base}")
            self.algorithm.load_member_state(k, state)
        if finished(states[0], self.config):
            raise ValueError(
                f"{self.checkpoint_paths[0].parent} is already at {states[0]['env_steps']} env steps; "
                f"--steps {self.config.total_steps} would train nothing (ask for more steps to continue)"
            )
        self.env_steps, self.updates, self.wall_s = states[0]["env_steps"], states[0]["updates"], states[0]["wall_s"]
        lam = np.concatenate([np.resize(np.asarray(s["lagrange_multipliers"], np.float64), self.config.num_envs) for s in states])
        self.env.set_lagrange_multipliers(lam)
        self.obs = with_multipliers(self.obs, lam, self.algorithm.observation, self.env.scenario.max_tracks)

    def run(self) -> list[Path]:
        """Trains to ``total_steps``; returns the members' checkpoint paths."""
        cfg, algo = self.config, self.algorithm
        k, e = len(self.members), cfg.num_envs
        loggers = [RunLogger(d, cfg.tensorboard) for d in self.dirs]
        started = time.perf_counter() - self.wall_s
        next_log = (self.env_steps // cfg.eval_every + 1) * cfg.eval_every
        sums = {m: np.zeros(k) for m in SLOT_METRICS}
        loss_sums: dict[str, torch.Tensor] = {}
        steps_since, updates_since = 0, 0
        title = algo.name if k == 1 else f"{algo.name} ×{k}"
        bar = tqdm(total=cfg.total_steps, initial=self.env_steps, unit="step", desc=title, disable=not self.progress)
        try:
            while self.env_steps < cfg.total_steps:
                # Act, step every env, store the transitions.
                actions = algo.act(self.obs, self.env_steps, self.env)
                next_obs, rewards, _terminations, _truncations, infos = self.env.step(actions)
                if cfg.dual_scope == "member":
                    next_obs = self._share_multipliers(next_obs)
                algo.store(VectorStep(self.obs, actions, rewards, next_obs, infos, self.env))
                self.obs = next_obs
                self.env_steps += e
                steps_since += 1
                for m in SLOT_METRICS:
                    sums[m] += infos[m].reshape(k, e).mean(axis=1)
                bar.update(e)
                # Learn.
                if self.env_steps >= cfg.learning_starts:
                    for _ in range(cfg.updates_per_step):
                        losses_now = algo.update()
                        if not losses_now:
                            continue
                        for name, value in losses_now.items():
                            loss_sums[name] = loss_sums[name] + value if name in loss_sums else value
                        self.updates += 1
                        updates_since += 1
                # Log, evaluate, checkpoint.
                if self.env_steps >= next_log or self.env_steps >= cfg.total_steps:
                    next_log += cfg.eval_every
                    self.wall_s = time.perf_counter() - started
                    train = {f"train_{m}": v / steps_since for m, v in sums.items()}
                    losses = {n: [math.nan] * k for n in algo.loss_names}  # before the first update
                    losses |= {n: (v / max(updates_since, 1)).tolist() for n, v in loss_sums.items()}
                    extras = algo.log_extras(self.env_steps)
                    held_out = held_out_evaluation(algo, k, self.eval_scenario, cfg.eval_episodes, cfg.eval_slots, cfg.eval_seed)
                    for j in range(k):
                        row: dict[str, float] = {"env_steps": self.env_steps, "updates": self.updates, "wall_s": self.wall_s}
                        row |= extras | {n: float(v[j]) for n, v in train.items()} | {n: v[j] for n, v in losses.items()}
                        row |= {n: float(v[j]) for n, v in held_out.items()}
                        loggers[j].log(row)
                    bar.set_postfix(
                        utility=f"{np.mean(train['train_utility']):.3g}",
                        lam=f"{np.mean(train['train_lagrange_multiplier']):.3g}",
                        budget=f"{np.mean(train['train_budget_fraction']):.3f}",
                    )
                    self._save_all()
                    sums = {m: np.zeros(k) for m in SLOT_METRICS}
                    loss_sums, steps_since, updates_since = {}, 0, 0
        except KeyboardInterrupt:
            raise TrainingInterrupted(self._written, self.env_steps) from None
        finally:
            bar.close()
            for lg in loggers:
                lg.close()
        return self.checkpoint_paths

    def _share_multipliers(self, obs: np.ndarray) -> np.ndarray:
        """Gives every member's envs the mean of their updated λ (``dual_scope = "member"``), in
        the env and in ``obs``; returns ``obs`` with it."""
        e = self.config.num_envs
        lam = self.env.lagrange_multipliers().reshape(len(self.members), e).mean(axis=1).repeat(e)
        self.env.set_lagrange_multipliers(lam)
        return with_multipliers(obs, lam, self.algorithm.observation, self.env.scenario.max_tracks)

    def _save_all(self) -> None:
        lam = self.env.lagrange_multipliers().reshape(len(self.members), self.config.num_envs)
        for j, (member, path) in enumerate(zip(self.members, self.checkpoint_paths, strict=True)):
            checkpoint.save_run(
                path,
                algo=self.algorithm.algo,
                config=self.config.to_dict(),
                seed=member.base,
                env_steps=self.env_steps,
                updates=self.updates,
                wall_s=self.wall_s,
                lagrange_multipliers=lam[j].tolist(),
                **self.algorithm.member_state(j),
            )
        self._written = self.checkpoint_paths
