"""CDRL-DQL: one DQN shared by all per-target agents, with the env's dual variable λ in the
shared reward (paper, "Constrained Deep Reinforcement Learning Framework with Deep
Q-learning"), for a population of K independent DQNs at once (``agents.training`` runs the
loop; a single run is K = 1).

Per vector step: each active track slot's agent picks a dwell level ε-greedily from the shared
network's Q-values for its own observation row; one transition per active agent (its row, its
level, the shared reward, its next row) goes to the replay buffer. Per update: the DQN to the
(Double-DQN) TD target of the target network, which is copied from the DQN every
``target_update_every`` updates.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from cdrl import scenarios
from cdrl.agents.batched import Adam, BatchedLayerNormMLP, BatchedMLP, load_member_networks, member_networks
from cdrl.agents.compilation import CompileOption, check_compile, compiled
from cdrl.agents.device import DeviceOption, Transfer, check_device
from cdrl.agents.networks import QNetwork, dueling_q_gradient, has_layer_norm, layer_sizes, q_values, soft_update
from cdrl.agents.nstep import NStepOption, NStepWindow, check_horizon
from cdrl.agents.occupancy import LevelActions, check_track_fraction, track_fraction_option
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, PopulationReplay, build_members
from cdrl.agents.precision import PrecisionOption, check_precision, compute_dtype
from cdrl.agents.scaling import Scaling
from cdrl.agents.symmetry import relabel_slots
from cdrl.agents.training import TrainConfig, VectorStep, linear_schedule, population_trainer, transition_arrays
from cdrl.envs.spaces import observation_layout

if TYPE_CHECKING:
    from cdrl.envs.vector import RadarVectorEnv

#: Ranges enter the extended observation as r / RANGE_SCALE_M, the surveillance disc's radius
#: (docs/model.md §4), so that every range the radar tracks lies in about [0, 1].
RANGE_SCALE_M = 20_000.0


@dataclass
class DQNConfig(TrainConfig, NStepOption, PrecisionOption, DeviceOption, CompileOption):
    """CDRL-DQL hyperparameters; defaults are the paper's where it gives them."""

    scenario: str = "train_long"
    """Training scenario (name or .toml path); never a case file. The paper's spawn model over
    test-length episodes from an empty sky: trained on the 2000-slot ``train`` file's busy skies,
    the per-target agents under-spent the slot where few tracks are held (docs/training.md,
    "The training scenario")."""
    eval_scenario: str | None = "train"
    """The learning curves' held-out episodes: the ``train`` file's, as before the training
    scenario changed (500 slots of ``train_long`` from an empty sky rarely hold a confirmed
    track, so their curves were all zeros)."""
    updates_per_step: int = 4
    """Gradient updates per vector step."""
    batch_size: int = 32
    """Minibatch size per member (paper: 32)."""
    lr: float = 1e-4
    """Learning rate, Adam (paper: 0.0001)."""
    final_lr: float | None = option(
        None, "decay Adam's learning rate linearly from the recipe's to this over training (none: constant)", metavar="LR|none"
    )
    """The learning rate at the end of training: Adam's rate falls linearly from ``lr`` to this
    over the run's env steps (docs/training.md, "A decaying learning rate"). ``None``: the
    paper's constant rate."""
    epsilon: float = 0.1
    """Final exploration rate (paper: 0.1)."""
    epsilon_start: float = 1.0
    """Initial exploration rate, decayed linearly to ``epsilon``."""
    exploration_fraction: float = 0.1
    """Fraction of training over which ε decays."""
    target_update_every: int = 500
    """Gradient updates between copies of the DQN into the target network."""
    relabel_slots: bool = False
    """Train on minibatches whose track slots are randomly relabelled (``agents.symmetry``);
    a row's own entries stay first. Off: the shared network already learns from every slot's
    row (docs/training.md)."""
    double_q: bool = True
    """Double DQN target: the online network picks the next level, the target network values it."""
    dueling: bool = option(False, "a dueling Q head, V + A − mean A (beyond the paper's network)")
    """A dueling head (``networks.dueling_q``): the last layer gives a state value and L
    advantages, so every transition moves every level's Q-value through V, however small the
    gaps between neighbouring levels (docs/training.md, "A dueling head"). The paper's DQN has
    the plain head."""
    observe_range: bool = option(False, "also observe each track's estimated range, its own and every slot's (beyond the paper)")
    """Extend every per-target row by its own track's estimated range and every track slot's
    (``r / 20 km``, 0 for an empty slot; :func:`range_features`), which set each dwell's SNR
    and which the radar knows (docs/training.md, "The tracks' ranges"). Off: the paper's
    observation."""
    max_track_fraction: float | None = track_fraction_option(0.95)
    """The agents' cap on Σ τ / T0 per slot (``agents.occupancy``): the levels' dwells are
    scaled down to it when they sum to more, so that every slot keeps a scan. ``None``: the
    paper's agents, whose levels the env executes as they are (a sum above T0 scaled to T0)."""
    fill_track_fraction: bool = option(
        False,
        "scale the agents' dwells to exactly the cap whenever a track is held: the levels become shares (beyond the paper)",
    )
    """Fill the cap (``agents.occupancy``): whenever any agent's level is positive, the slot's
    dwells are scaled to exactly ``max_track_fraction · T0``, so the agents choose the split and
    the slot's budget is the baselines' (docs/training.md, "Longer training, more updates,
    filling the cap"). Off: the paper's agents choose their dwells, and so the budget,
    themselves."""

    average_rate: float | None = option(
        None,
        "evaluate and export (so the policy acts) with a running average of the DQN's weights, moved this "
        "far towards them per update (none: the DQN itself)",
        metavar="TAU|none",
    )
    """Weight averaging (beyond the paper): a copy of the DQN whose weights follow the trained
    ones after every update, ``θ̄ ← θ̄ + τₜ (θ − θ̄)`` with ``τₜ = max(τ, 1 / t)`` at the t-th
    update: the plain mean of the updates' weights until t = 1/τ, an exponential average of
    time constant 1/τ updates after, so the initial random weights carry no weight (a fixed τ
    from them would leave (1 − τ)ᵗ on them, 2 % at τ = 2e-5 over the recipe's ~199 000
    updates). The agent shipped is then the average of the last ~1/τ updates' networks rather
    than the last one's (docs/training.md, "Averaged weights"). Exploration and the TD targets
    use the DQN itself; the held-out evaluation and the policy file use the average. ``None``:
    the paper's agent."""

    def validate(self) -> None:
        super().validate()
        check_device(self.device)
        check_precision(self.precision, self.device)
        check_compile(self.compile)
        check_track_fraction(self.max_track_fraction, self.fill_track_fraction)
        check_horizon(self.n_step)
        if self.final_lr is not None and not 0.0 <= self.final_lr <= self.lr:
            raise ValueError(f"final_lr must lie in [0, lr = {self.lr}], got {self.final_lr}")
        if self.average_rate is not None and not 0.0 < self.average_rate <= 1.0:
            raise ValueError(f"average_rate must lie in (0, 1], got {self.average_rate}")


def track_ranges(env: RadarVectorEnv) -> np.ndarray:
    """Each track slot's estimated range (m, from the track's state; 0 for an empty slot),
    ``(num_envs, N)``."""
    tracks = env.tracks()
    state = tracks["state"]
    return np.where(tracks["active"], np.hypot(state[..., 0], state[..., 1]), 0.0)


def range_features(scaled: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """Scaled per-target rows ``(M, N, 2N+2)`` extended by the ranges ``(M, N)`` (m): each row's
    own track's, then every slot's, each over :data:`RANGE_SCALE_M` (float32, ``(M, N, 3N+3)``)."""
    r = (ranges / RANGE_SCALE_M).astype(np.float32)
    m, n = r.shape
    return np.concatenate([scaled, r[:, :, None], np.broadcast_to(r[:, None, :], (m, n, n))], axis=-1)


def features(obs: np.ndarray, env: RadarVectorEnv | None, scaling: Scaling, ranges: bool) -> np.ndarray:
    """The DQN's input for the per-target observations ``obs`` of ``env``: the scaled rows, with
    the tracks' ranges when ``ranges`` (:func:`range_features`)."""
    scaled = scaling.per_target(np.asarray(obs))
    if not ranges:
        return scaled
    if env is None:
        raise ValueError("an agent that observes the tracks' ranges needs the env it acts in")
    return range_features(scaled, track_ranges(env))


def row_length(n: int, ranges: bool) -> int:
    """Entries of the DQN's input row for ``n`` track slots (:func:`features`)."""
    return observation_layout("per_target", n).row_len + (n + 1 if ranges else 0)


def active_rows(obs: np.ndarray) -> np.ndarray:
    """Which per-target rows ``(..., N, 2N+2)`` belong to a confirmed track: their own cost entry
    is positive."""
    return obs[..., observation_layout("per_target", obs.shape[-2]).own_weighted_cost] > 0


def display_name(ranges: bool) -> str:
    """The table name of a CDRL-DQL agent: ``CDRL-DQL``, or ``CDRL-DQL+R`` with the ranges."""
    return "CDRL-DQL+R" if ranges else "CDRL-DQL"


def epsilon_greedy(values: torch.Tensor, active: torch.Tensor, generators: MemberGenerators, epsilon: float) -> torch.Tensor:
    """Each agent's level ``(K, R)`` from its Q-values ``(K, R, L)``: with probability
    ``epsilon`` a uniform level, else the greedy one, and 0 for the rows not ``active`` (two
    draws per row from each member's generator, whatever the row's activity)."""
    rows, levels = values.shape[1], values.shape[-1]
    explore = generators.uniform(rows) < epsilon
    random_level = (generators.uniform(rows, dtype=torch.float64) * levels).long()
    return torch.where(active, torch.where(explore, random_level, values.argmax(-1)), 0)


def agent_transitions(
    active: torch.Tensor, resets: np.ndarray, rewards: np.ndarray, scaling: Scaling
) -> tuple[torch.Tensor, torch.Tensor]:
    """Which agent rows ``(K, E·N)`` of a vector step make a transition, and their reward: one
    per active agent, none across a reset step (``resets``, ``(K·E,)``), each with its env's
    shared reward (``rewards``, ``(K·E,)``) scaled."""
    return per_agent(active, torch.from_numpy(~resets), torch.from_numpy(scaling.reward(rewards)))


def per_agent(active: torch.Tensor, kept: torch.Tensor, rewards: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`agent_transitions` from tensors (on the agents' device): ``kept`` ``(K·E,)``, the
    env steps that make transitions, and ``rewards`` ``(K·E,)``, scaled."""
    k, rows = active.shape
    n = rows * k // len(kept)
    return active & kept.repeat_interleave(n).view(k, -1), rewards.repeat_interleave(n).view(k, -1)


class DQNPolicy:
    """The trained DQN as a policy: each active slot's greedy dwell level (0 for empty slots),
    as the levels or, with the agents' cap, as capped dwell times (``agents.occupancy``)."""

    observation = "per_target"

    def __init__(
        self, q: QNetwork, scaling: Scaling, to_actions: LevelActions, ranges: bool = False, name: str | None = None
    ) -> None:
        self.q = q.eval()
        self.scaling = scaling
        self.max_tracks = scaling.n
        self.to_actions = to_actions
        self.action_space = to_actions.action_space
        self.ranges = ranges
        self.name = display_name(ranges) if name is None else name

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        obs = np.asarray(observations)
        levels = self.q(torch.as_tensor(features(obs, env, self.scaling, self.ranges))).argmax(-1).numpy()
        return self.to_actions(np.where(active_rows(obs), levels, 0).astype(np.int64))

    @classmethod
    def stacked(cls, members: list[DQNPolicy], envs_each: int) -> StackedDQNPolicy | None:
        """The members' Q-networks as one batched network (:func:`cdrl.policies.stack`);
        ``None`` unless they share the scaling, the level actions, the layer sizes and whether
        the networks have LayerNorms (the CDRL-PQN experiment's)."""
        sizes = {(layer_sizes(m.q.net), has_layer_norm(m.q.net), m.q.dueling, m.ranges) for m in members}
        if len({m.scaling for m in members}) != 1 or len({m.to_actions for m in members}) != 1 or len(sizes) != 1:
            return None
        first = members[0]
        batched = BatchedLayerNormMLP if has_layer_norm(first.q.net) else BatchedMLP
        q = batched(layer_sizes(first.q.net), [m.q.net for m in members]).eval()
        return StackedDQNPolicy(q, first.scaling, first.to_actions, envs_each, first.q.dueling, first.ranges, first.name)


class StackedDQNPolicy:
    """K Q-networks on one env of K·E radars (member k on envs ``[k·E, (k + 1)·E)``), one
    batched forward pass per slot for every member's per-target agents."""

    observation = "per_target"

    def __init__(
        self,
        q: BatchedMLP | BatchedLayerNormMLP,
        scaling: Scaling,
        to_actions: LevelActions,
        envs_each: int,
        dueling: bool = False,
        ranges: bool = False,
        name: str | None = None,
    ) -> None:
        self.members, self.scaling, self.to_actions, self.envs_each = q.members, scaling, to_actions, envs_each
        self._q = q.frozen()
        self.dueling, self.ranges = dueling, ranges
        self.name = f"{display_name(ranges) if name is None else name} (stacked)"
        self.max_tracks = scaling.n
        self.action_space = to_actions.action_space

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        obs = np.asarray(observations)
        x = features(obs, env, self.scaling, self.ranges)
        s = torch.from_numpy(x).view(self.members, -1, x.shape[-1])
        levels = q_values(self._q(s), self.dueling).argmax(-1).reshape(obs.shape[:2]).numpy()
        return self.to_actions(np.where(active_rows(obs), levels, 0).astype(np.int64))


class DQN:
    """CDRL-DQL for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives)."""

    algo, name, observation = "dqn", "CDRL-DQL", "per_target"
    loss_names: tuple[str, ...] = ("losses/q",)

    def __init__(self, config: DQNConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = scenarios.load(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.levels = scenario.max_tracks, scenario.dwell_levels
        self.layout = observation_layout("per_target", self.n)
        self.ranges = config.observe_range
        self.row = row_length(self.n, self.ranges)
        self.name = display_name(self.ranges)
        self.scaling = Scaling(self.n, scenario.revisit_interval_s)
        self.to_actions = LevelActions(
            scenario.revisit_interval_s, self.levels, config.max_track_fraction, config.fill_track_fraction
        )
        self.action_space = self.to_actions.action_space
        self.dueling = config.dueling
        self.transfer = Transfer(config.device)
        at = self.transfer.device
        plain = build_members(members, lambda: QNetwork(self.row, self.levels, self.dueling))
        q = BatchedMLP(layer_sizes(plain[0].net), [p.net for p in plain]).compute_in(compute_dtype(config.precision))
        self.q = q.to(at)
        self.q_target = copy.deepcopy(self.q)
        # The averaged DQN (config.average_rate), starting from the initial weights.
        self.q_average = None if config.average_rate is None else copy.deepcopy(self.q)
        self.optimizer = Adam([self.q], config.lr)
        self.generators = MemberGenerators(members, at)
        capacity = min(config.buffer_size, config.total_steps * self.n)
        f32 = torch.float32
        fields = {"obs": ((self.row,), f32), "action": ((), torch.long), "reward": ((), f32), "next_obs": ((self.row,), f32)}
        self.replay = PopulationReplay(self.k, capacity, fields, at)
        # n = 1 stores each step as it comes, as the paper's agents do.
        self.window = NStepWindow(config.n_step, config.gamma) if config.n_step > 1 else None
        self.updates = 0
        self._all_ready = False
        self._scale = torch.full((self.k, 1), 1.0, device=at) / config.batch_size
        self._step = compiled(self._gradients, config.compile)
        self._acted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        self._next: tuple[np.ndarray, torch.Tensor, torch.Tensor] | None = None
        """The next observations :meth:`store` moved to the device, and their rows and active
        agents there: what :meth:`act` reads next without a copy of its own."""

    def _values(self, out: torch.Tensor) -> torch.Tensor:
        """The Q-values ``(..., L)`` of a network's outputs (a dueling head's combined)."""
        return q_values(out, self.dueling)

    def _scaled(self, obs: np.ndarray, env: RadarVectorEnv | None = None) -> torch.Tensor:
        """``(K·E, N, 2N+2)`` observations of ``env`` → ``(K, E·N, row)`` network inputs (one row
        per agent; :func:`features`), on the device."""
        (s,) = self.transfer.to_device(features(obs, env, self.scaling, self.ranges))
        return s.view(self.k, -1, self.row)

    def _observed(self, obs: np.ndarray, env: RadarVectorEnv | None) -> tuple[torch.Tensor, torch.Tensor]:
        """The network inputs ``(K, E·N, row)`` of ``obs`` and which agents are active ``(K, E·N)``,
        on the device: in one copy, or in none where ``obs`` is the next observation
        :meth:`store` moved with its step (the env's output, never written in place)."""
        if self._next is not None and self._next[0] is obs:
            return self._next[1], self._next[2]
        s, active = self.transfer.to_device(features(obs, env, self.scaling, self.ranges), active_rows(obs))
        return s.view(self.k, -1, self.row), active.view(self.k, -1)

    def epsilon(self, env_steps: int) -> float:
        cfg = self.config
        return linear_schedule(cfg.epsilon_start, cfg.epsilon, cfg.exploration_fraction, env_steps / cfg.total_steps)

    def act(self, obs: np.ndarray, env_steps: int, env: RadarVectorEnv | None = None) -> np.ndarray:
        s, active = self._observed(obs, env)
        self._next = None
        with torch.no_grad():
            values = self._values(self.q(s))
        level = epsilon_greedy(values, active, self.generators, self.epsilon(env_steps))
        cfg = self.config
        if cfg.final_lr is not None:
            # The updates after this step run at the rate of the training's progress so far.
            self.optimizer.lr = linear_schedule(cfg.lr, cfg.final_lr, 1.0, env_steps / cfg.total_steps)
        self._acted = (s, active, level)
        return self.to_actions(self.transfer.to_host(level.view(-1, self.n)))

    def store(self, step: VectorStep) -> None:
        assert self._acted is not None, "store() follows act()"
        s, active, level = self._acted
        # One copy to the device: which env steps are transitions, their rewards, and the next
        # observation's rows and active agents, which act() reads next.
        kept, rewards, next_s, next_active = self.transfer.to_device(
            *transition_arrays(step.infos, step.rewards, self.scaling),
            features(step.next_obs, step.env, self.scaling, self.ranges),
            active_rows(step.next_obs),
        )
        next_s, next_active = next_s.view(self.k, -1, self.row), next_active.view(self.k, -1)
        self._next = (step.next_obs, next_s, next_active)
        keep, reward = per_agent(active, kept, rewards)
        if self.window is not None:
            # Each slot's agent's window: it breaks where the slot holds no track, so it spans
            # one track's life (a track confirmed into a slot in the very slot its previous
            # track was deleted continues the window, as a 1-step transition continues it).
            keep, reward, first = self.window.push(keep, reward, obs=s, level=level)
            s, level = first["obs"], first["level"]
        self.replay.add(keep, obs=s, action=level, reward=reward, next_obs=next_s)

    def update(self) -> dict[str, torch.Tensor]:
        cfg, gens = self.config, self.generators
        # A member learns once it holds a batch's worth of its own transitions (its agents store
        # one per confirmed track, so from an empty sky that takes a while); until then its loss
        # is masked to 0, a no-op for Adam before any real step (zero moments, zero update). The
        # step itself, its draws and Adam's count go on for every member alike, so what a member
        # learns depends on its own data only, never on when the others start. Once every member
        # is ready (buffers only grow) the mask would multiply by 1, so it is left out.
        if not self._all_ready:
            ready = self.replay.size >= cfg.batch_size
            self._all_ready = bool(ready.all())
        b = self.replay.sample(gens.uniform(cfg.batch_size, dtype=torch.float64), empty_ok=True)
        obs, action, reward, next_obs = b["obs"], b["action"], b["reward"], b["next_obs"]
        if cfg.relabel_slots:
            perm = gens.permutations(cfg.batch_size, self.n)
            # The centralized part's per-track-slot blocks move; each row's own cost stays its own.
            blocks: tuple[int, ...] = (self.layout.weighted_cost.start, self.layout.dwell_s.start)
            if self.ranges:  # every slot's range, after the row's own
                blocks += (self.layout.row_len + 1,)
            obs, next_obs = relabel_slots(perm, (obs, blocks), (next_obs, blocks))
        if self._all_ready:
            loss, grads = self._step(obs, action, reward, next_obs, self._scale)
        else:  # the members without a batch yet step by 0, and report a loss of 0
            loss, grads = self._step(obs, action, reward, next_obs, ready.to(torch.float32).unsqueeze(-1) / cfg.batch_size)
            loss = loss * ready
        self.optimizer.apply(grads)
        self.updates += 1
        if self.q_average is not None and cfg.average_rate is not None:  # (the second test is mypy's)
            soft_update(self.q_average, self.q, max(cfg.average_rate, 1.0 / self.updates))
        if self.updates % cfg.target_update_every == 0:
            soft_update(self.q_target, self.q, 1.0)
        return {"losses/q": loss.detach()}

    def _gradients(
        self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, next_obs: torch.Tensor, scale: torch.Tensor
    ) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """The members' Huber losses ``(K,)`` on a minibatch against the TD target, and the
        Q-network's gradients of their sum, each member's scaled by ``scale`` ``(K, 1)`` (1/B, or
        0 for a member that holds no batch yet)."""
        target = self.td_target(reward, next_obs)
        out, tape = self.q.forward_keeping(obs)
        values = self._values(out)
        taken = action.unsqueeze(-1)
        error = values.gather(-1, taken).squeeze(-1) - target
        # The members' Huber losses (δ = 1), each the mean over its batch, and their sum's
        # gradient by hand (each member's is its own loss's): with the error clipped to [-1, 1],
        # c, the loss is c·(e − c/2) (e²/2 inside, |e| − 1/2 outside: torch's smooth_l1_loss,
        # to the bit) and its derivative in the Q-value taken is c/B, in no other Q-value. The
        # scale is the factor autograd's chain multiplies (1/B, or `ready`/B while some member
        # is not ready), so the gradients are autograd's bit for bit (tests/test_population.py).
        clipped = error.clamp(-1.0, 1.0)
        loss = (clipped * (error - 0.5 * clipped)).mean(dim=1)
        grad = torch.zeros_like(values).scatter_(-1, taken, (clipped * scale).unsqueeze(-1))
        if self.dueling:
            grad = dueling_q_gradient(grad)
        return loss, self.q.gradients(tape, grad)

    @torch.no_grad()
    def td_target(self, reward: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """The Q-learning target for transitions ``(K, B)`` whose (n-step) reward is ``reward``
        and whose row n steps on is ``next_obs``: the target network's value of the level the
        online network picks there (Double DQN; the target network's own best without it),
        discounted by γ^n (transitions never end: the task has no terminal state)."""
        cfg = self.config
        target_values = self._values(self.q_target(next_obs))
        if cfg.double_q:
            next_q = target_values.gather(-1, self._values(self.q(next_obs)).argmax(-1, keepdim=True)).squeeze(-1)
        else:
            next_q = target_values.max(-1).values
        return reward + cfg.gamma**cfg.n_step * next_q

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {"epsilon": self.epsilon(env_steps)}

    @property
    def acting(self) -> BatchedMLP:
        """The network the policy acts with: the average under weight averaging, else the DQN."""
        return self.q if self.q_average is None else self.q_average

    def _networks(self) -> dict[str, BatchedMLP]:
        """The networks a checkpoint holds, by name: ``q`` is always :attr:`acting` (with the
        DQN itself as ``q_online`` under weight averaging), so that a policy file, an export
        and ``policy_from_checkpoint`` read every checkpoint alike."""
        if self.q_average is None:
            return {"q": self.q, "q_target": self.q_target}
        return {"q": self.q_average, "q_online": self.q, "q_target": self.q_target}

    def member_state(self, k: int) -> dict[str, Any]:
        return {
            "scaling": self.scaling.to_dict(),
            "levels": self.levels,
            "networks": member_networks(self._networks(), k),
            "optimizers": {"q": self.optimizer.member_state(self.q, k)},
            "generator": self.generators.get_state(k),
            "algorithm_updates": self.updates,
        }

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        # A resumed run's config comes from its command line: without this check an averaged
        # run resumed without --average-rate would load the average into the DQN it trains.
        averaged, saved = self.q_average is not None, "q_online" in state["networks"]
        if averaged != saved:
            mend = "with the --average-rate it was trained with" if saved else "without --average-rate"
            raise ValueError(
                f"this checkpoint was trained {'with' if saved else 'without'} weight averaging: resume the run {mend}"
            )
        load_member_networks(self._networks(), k, state["networks"])
        self.optimizer.load_member_state(self.q, k, state["optimizers"]["q"])
        self.generators.set_state(k, state["generator"])
        self.updates = int(state["algorithm_updates"])

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        s, active = self._observed(obs, env)
        greedy = self._values(self.acting(s)).argmax(-1)
        return self.to_actions(self.transfer.to_host(torch.where(active, greedy, 0).view(-1, self.n)))


#: Trains CDRL-DQL (:func:`~cdrl.agents.training.population_trainer`).
train = population_trainer(DQN, "CDRL-DQL")


def policy_from_checkpoint(state: dict) -> DQNPolicy:
    scaling = Scaling(**state["scaling"])
    config = state.get("config", {})
    # Checkpoints from before the dueling head existed have the plain one.
    # Checkpoints from before the extended observations existed see the paper's.
    ranges = bool(config.get("observe_range", False))
    q = QNetwork(row_length(scaling.n, ranges), state["levels"], bool(config.get("dueling", False)))
    q.load_state_dict(state["networks"]["q"])
    # Checkpoints from before the cap existed hold none: their agents act as they were trained.
    cap = config.get("max_track_fraction")
    # Checkpoints from before the fill option existed do not fill.
    fill = bool(config.get("fill_track_fraction", False))
    return DQNPolicy(q, scaling, LevelActions(scaling.revisit_interval_s, state["levels"], cap, fill), ranges)
