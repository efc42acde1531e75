"""CDRL-DDPG: one centralized DDPG agent whose reward carries the env's dual variable λ
(paper, "Constrained Deep Reinforcement Learning Framework with DDPG"), for a population of K
independent agents at once (``agents.training`` runs the loop; a single run is K = 1).

Per vector step: act with the actor plus Gaussian exploration noise (random splits of T0
during the first ``learning_starts`` env steps), store the transitions with the *executed*
dwell fractions; per update: the critic to the TD target of the target networks, the actor up
the critic's gradient (with the budget and saturation terms below), then a Polyak update of
both target networks. λ is updated inside every env from the executed dwells (docs/model.md
§6), so the networks and λ learn together.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from cdrl.agents.batched import Adam, BatchedMLP, actor_critic_state, load_actor_critic_state
from cdrl.agents.compilation import CompileOption, check_compile, compiled
from cdrl.agents.device import DeviceOption, Transfer, check_device
from cdrl.agents.networks import Actor, Critic, layer_sizes, soft_update
from cdrl.agents.nstep import NStepOption, NStepWindow, check_horizon, n_step_option
from cdrl.agents.occupancy import capped, check_track_fraction, executed_fractions_t, simplex_splits, track_fraction_option
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, PopulationReplay, build_members
from cdrl.agents.precision import PrecisionOption, check_precision, compute_dtype
from cdrl.agents.scaling import Scaling
from cdrl.agents.symmetry import relabel_slots
from cdrl.agents.training import TrainConfig, VectorStep, population_trainer, transition_arrays
from cdrl.agents.warm_start import WARM_STARTS, clone, demonstrations
from cdrl.envs import mixture
from cdrl.envs.spaces import observation_layout


@dataclass
class DDPGConfig(TrainConfig, NStepOption, PrecisionOption, DeviceOption, CompileOption):
    """CDRL-DDPG hyperparameters; defaults are the paper's where it gives them. The first
    ``learning_starts`` env steps act at random, uniformly over the splits of T0 between the
    occupied slots and the scan."""

    updates_per_step: int = 1
    """Gradient updates per vector step: one update of 256 per 16 env steps learns from as many
    samples per env step as the paper-sized two of 128, for half the per-update overhead
    (docs/training.md compares the two across five seeds)."""
    batch_size: int = 256
    """Minibatch size per member (paper: 128; see ``updates_per_step``)."""
    actor_lr: float = 2e-4
    """Actor learning rate, Adam (paper: 0.0002)."""
    critic_lr: float = 2e-4
    """Critic learning rate, Adam (paper: 0.0002)."""
    tau: float = 0.01
    """Soft update rate of the target networks (paper: 0.01)."""
    learning_starts: int = 50_000
    """Env steps of random splits before learning starts: the critic first sees a broad spread of
    budgets and splits, not only those of an untrained actor."""
    exploration_noise: float = 0.2
    """Std of the Gaussian noise added to the actor's dwell fractions (fraction of T0), clipped to [0, 1]."""
    budget_penalty: float = 100.0
    """Weight of the actor-loss term ``(Σ fractions − 1)₊²``, which keeps the actor where the env
    executes what it asks (above 1 the env rescales, and the critic sees no difference)."""
    relabel_slots: bool = True
    """Train on minibatches whose track slots are randomly relabelled (``agents.symmetry``)."""
    huber_loss: bool = True
    """Huber (smooth L1) critic loss instead of MSE: transitions priced by a large λ are
    outliers an MSE would chase at the expense of the tracking costs."""
    saturation_penalty: float = 1.0
    """Weight of the actor-loss term ``(|z| − saturation_limit)₊²`` on the sigmoid's inputs z: a
    saturated sigmoid passes no gradient, and the actor would stop answering λ."""
    saturation_limit: float = 4.0
    """Pre-activation magnitude beyond which that penalty applies (sigmoid(4) ≈ 0.982)."""
    warm_start: str | None = option(
        None, "clone this baseline into the actor before learning and keep it as a prior", choices=WARM_STARTS
    )
    """A baseline (``"oa"``) cloned into the actor on training-scenario rollouts before learning
    (``agents.warm_start``), then kept as the actor's prior; ``None``: the paper's agent, from
    its random initialisation."""
    warm_start_steps: int = 128_000
    """Env steps of the baseline's rollouts per member for the warm start."""
    warm_start_epochs: int = 8
    """Passes over the demonstrations while cloning (minibatches of 512, Adam 1e-3)."""
    prior_weight: float = 100.0
    """Weight of the actor-loss term ``(a − a_prior)²`` that keeps a warm-started actor near
    its cloned start (unused without a warm start)."""
    critic_warmup: int = option(0, "env steps after the random/warm-start phase in which only the critic learns", metavar="STEPS")
    """Env steps after ``learning_starts`` in which only the critic learns: a warm-started
    actor would otherwise follow the gradient of an untrained critic away from its start
    (at 10, without it, every seed fell below EA in Case I within 150 000 steps)."""
    max_track_fraction: float | None = track_fraction_option(0.9)
    """The actor's cap on Σ τ / T0 per slot (``agents.occupancy``'s scan floor, as CDRL-DQL's):
    executed fractions summing to more are scaled down to it, in acting, in the replay and in the
    TD target, and the budget term holds the actor's proposal at the cap. ``None``: the paper's
    agent, whose fractions the env executes as they are (a sum above 1 scaled to 1). The default
    0.9 = Θmax (since 2026-12-22, with ``n_step = 3``: docs/training.md, "n-step targets with a
    scan floor")."""
    n_step: int = n_step_option(3)
    """The TD target's horizon (:class:`~cdrl.agents.nstep.NStepOption`); CDRL-DDPG's default is
    3 (the paper's is 1), adopted with the scan floor above: together they score higher on both
    training scenarios and leave fewer targets unconfirmed (docs/training.md)."""
    observe_confirming: bool = option(False, "also observe whether the radar is confirming a detection (beyond the paper)")
    """Beyond the paper: append to the observation whether the radar holds a tentative
    initiation buffer (a detection it is confirming, ``RadarVectorEnv.tentative_buffers``), the
    signal CEM-OA scans more on (docs/training.md, "An extended observation")."""

    def validate(self) -> None:
        super().validate()
        check_device(self.device)
        check_precision(self.precision, self.device)
        check_compile(self.compile)
        check_horizon(self.n_step)
        if self.warm_start is not None and self.warm_start not in WARM_STARTS:
            raise ValueError(f"warm_start must be None or one of {', '.join(WARM_STARTS)}, got {self.warm_start!r}")
        if self.warm_start is not None and self.observe_confirming:
            raise ValueError("warm_start clones from the paper's observation; it does not combine with observe_confirming")
        check_track_fraction(self.max_track_fraction)
        if self.warm_start_steps < 1 or self.warm_start_epochs < 1 or self.prior_weight < 0 or self.critic_warmup < 0:
            raise ValueError("warm_start_steps, warm_start_epochs must be positive; prior_weight, critic_warmup non-negative")


def display_name(warm_start: str | None, observe_confirming: bool = False) -> str:
    """The agent's name in tables: ``CDRL-DDPG``, ``CDRL-DDPG-OA`` when warm-started from OA,
    ``+C`` when it observes the confirmation signal."""
    name = "CDRL-DDPG" if warm_start is None else f"CDRL-DDPG-{warm_start.upper()}"
    return f"{name}+C" if observe_confirming else name


def features(obs: np.ndarray, env: Any, scaling: Scaling, confirming: bool) -> np.ndarray:
    """The actor's and critic's input for the centralized observations ``obs`` of ``env``: the
    scaled observation, plus a last column 1.0 where the radar is confirming a detection when
    ``confirming`` (float32, ``(num_envs, 2N+1[+1])``)."""
    scaled = scaling.centralized(np.asarray(obs))
    if not confirming:
        return scaled
    if env is None:
        raise ValueError("an agent that observes the confirmation signal needs the env it acts in")
    flag = (env.tentative_buffers() > 0).astype(np.float32)[:, None]
    return np.concatenate([scaled, flag], axis=1)


class DDPGPolicy:
    """The trained actor as a policy: dwell = actor(scaled observation) · T0."""

    observation = "centralized"

    def __init__(
        self, actor: Actor, scaling: Scaling, name: str = "CDRL-DDPG", confirming: bool = False, cap: float | None = None
    ) -> None:
        self.name = name
        self.actor = actor.eval()
        self.scaling = scaling
        self.max_tracks = scaling.n
        self.confirming = confirming
        self.cap = cap

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        s = torch.as_tensor(features(observations, env, self.scaling, self.confirming))
        # Capped in float64: in float32 a sum scaled to the cap lands up to 6e-8 above it.
        fractions = capped(self.actor(s).double(), observations, self.cap)
        return fractions.numpy() * self.scaling.revisit_interval_s

    @classmethod
    def stacked(cls, members: list[DDPGPolicy], envs_each: int) -> StackedDDPGPolicy | None:
        """The members' actors as one batched network (:func:`cdrl.policies.stack`); ``None``
        unless they share the scaling and the layer sizes."""
        sizes = {layer_sizes(m.actor.net) for m in members}
        if len({(m.scaling, m.confirming, m.cap) for m in members}) != 1 or len(sizes) != 1:
            return None
        actors = BatchedMLP(sizes.pop(), [m.actor.net for m in members]).eval()
        first = members[0]
        return StackedDDPGPolicy(actors, first.scaling, envs_each, first.confirming, first.cap, first.name)


class StackedDDPGPolicy:
    """K actors on one env of K·E radars (member k on envs ``[k·E, (k + 1)·E)``), one batched
    forward pass per slot."""

    observation = "centralized"

    def __init__(
        self,
        actors: BatchedMLP,
        scaling: Scaling,
        envs_each: int,
        confirming: bool = False,
        cap: float | None = None,
        name: str = "CDRL-DDPG",
    ) -> None:
        self.name = f"{name} (stacked)"
        self.members, self.scaling, self.envs_each = actors.members, scaling, envs_each
        self.max_tracks = scaling.n
        self.confirming = confirming
        self.cap = cap
        self._forward = actors.frozen()

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        s = torch.from_numpy(features(observations, env, self.scaling, self.confirming))
        k = self.members
        fractions = torch.sigmoid(self._forward(s.view(k, self.envs_each, -1))).reshape(k * self.envs_each, -1)
        return capped(fractions.double(), observations, self.cap).numpy() * self.scaling.revisit_interval_s


class DDPG:
    """CDRL-DDPG for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives)."""

    algo, name, observation, action_space = "ddpg", "CDRL-DDPG", "centralized", "seconds"
    loss_names: tuple[str, ...] = ("losses/critic", "losses/actor")

    def __init__(self, config: DDPGConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = mixture.shape_of(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.t0 = scenario.max_tracks, scenario.revisit_interval_s
        self.scaling = Scaling(self.n, self.t0)
        self.layout = observation_layout("centralized", self.n)
        d, n = self.layout.row_len + int(config.observe_confirming), self.n
        self.d = d
        self.transfer = Transfer(config.device)
        self.generators = MemberGenerators(members, self.transfer.device)
        self.name = display_name(config.warm_start, config.observe_confirming)
        self.actor_prior: BatchedMLP | None = None
        self._build_networks(members)
        capacity = min(config.buffer_size, config.total_steps)
        f32 = torch.float32
        self.replay = PopulationReplay(
            self.k,
            capacity,
            {"obs": ((d,), f32), "action": ((n,), f32), "reward": ((), f32), "next_obs": ((d,), f32)},
            self.transfer.device,
        )
        # n = 1 stores each step as it comes, as the paper's agent does.
        self.window = NStepWindow(config.n_step, config.gamma) if config.n_step > 1 else None
        self.td_loss = F.smooth_l1_loss if config.huber_loss else F.mse_loss
        self._td_loss_backward = _huber_backward if config.huber_loss else _mse_backward
        self._critic_step = compiled(self._critic_gradients, config.compile)
        self._actor_step = compiled(self._actor_gradients, config.compile)
        self.updates = 0
        # Updates before the actor's first: critic_warmup env steps' worth of vector steps.
        self.actor_starts = config.critic_warmup // config.num_envs * config.updates_per_step
        self._acted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        self._next: tuple[np.ndarray, torch.Tensor, torch.Tensor] | None = None
        """The next observations :meth:`store` moved to the device, and their scaled rows and
        occupied slots there: what :meth:`act` reads next without a copy of its own."""

    def _build_networks(self, members: Sequence[MemberSeeds]) -> None:
        """The actor and critic (the actor cloned first with a warm start), their targets and
        optimizers (a subclass may build its own in their place)."""
        config, d, n = self.config, self.d, self.n
        plain = build_members(members, lambda: _PlainPair(d, n))
        dtype, at = compute_dtype(config.precision), self.transfer.device
        self.actor = BatchedMLP((d, *Actor.HIDDEN, n), [p.actor.net for p in plain]).compute_in(dtype).to(at)
        self.critic = BatchedMLP((d + n, *Critic.HIDDEN, 1), [p.critic.net for p in plain]).compute_in(dtype).to(at)
        if (baseline := config.warm_start) is not None:
            steps, envs = config.warm_start_steps, config.num_envs
            x, y = demonstrations(baseline, config.scenario, members, steps, envs, self.scaling)
            self.clone_loss = clone(self.actor, x.to(at), y.to(at), self.generators, config.warm_start_epochs, 512, 1e-3)
            self.actor_prior = copy.deepcopy(self.actor).requires_grad_(False)
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.actor_opt, self.critic_opt = Adam([self.actor], config.actor_lr), Adam([self.critic], config.critic_lr)

    def _features(self, obs: np.ndarray, env: Any) -> np.ndarray:
        """The networks' input rows for ``obs`` (:func:`features`), on the host."""
        return features(obs, env, self.scaling, self.config.observe_confirming)

    def _occupied(self, obs: np.ndarray) -> np.ndarray:
        """Which track slots of ``obs`` hold a track, on the host."""
        return obs[:, self.layout.weighted_cost] > 0

    def _scaled(self, obs: np.ndarray, env: Any) -> torch.Tensor:
        """The scaled observations ``(K, E, d)`` on the device."""
        (s,) = self.transfer.to_device(self._features(obs, env))
        return s.view(self.k, -1, self.d)

    def _observed(self, obs: np.ndarray, env: Any) -> tuple[torch.Tensor, torch.Tensor]:
        """The scaled observations ``(K, E, d)`` and occupied slots ``(K, E, N)`` of ``obs`` on
        the device: in one copy, or in none where ``obs`` is the next observation :meth:`store`
        moved with its step (the env's output, never written in place)."""
        if self._next is not None and self._next[0] is obs:
            return self._next[1], self._next[2]
        s, occupied = self.transfer.to_device(self._features(obs, env), self._occupied(obs))
        return s.view(self.k, -1, self.d), occupied.view(self.k, -1, self.n)

    def _explore(self, s: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
        """The exploring fractions ``(K, E, N)`` for scaled observations ``s`` once the random
        phase is over: the actor's plus clipped Gaussian noise."""
        with torch.no_grad():
            fraction = torch.sigmoid(self.actor(s))
        noise = self.config.exploration_noise * self.generators.normal(s.shape[1], self.n)
        return torch.clamp(fraction + noise, 0.0, 1.0)

    def _minibatch(self) -> tuple[torch.Tensor, ...] | None:
        """Each member's minibatch ``(obs, action, reward, next_obs)``, slots relabelled if the
        config says so; ``None`` while some member's replay is empty."""
        cfg, n, cost = self.config, self.n, self.layout.weighted_cost
        if self.replay.any_empty():
            # A resumed run's replay starts empty (it is not checkpointed), and an n-step window
            # stores its first row n − 1 steps later: nothing to learn from yet.
            return None
        b = self.replay.sample(self.generators.uniform(cfg.batch_size, dtype=torch.float64))
        obs, action, reward, next_obs = b["obs"], b["action"], b["reward"], b["next_obs"]
        if cfg.relabel_slots:
            perm = self.generators.permutations(cfg.batch_size, n)
            blocks = (cost.start, self.layout.dwell_s.start)
            obs, action, next_obs = relabel_slots(perm, (obs, blocks), (action, (0,)), (next_obs, blocks))
        return obs, action, reward, next_obs

    def act(self, obs: np.ndarray, env_steps: int, env: object = None) -> np.ndarray:
        s, occupied = self._observed(obs, env)
        self._next = None
        e = s.shape[1]
        if env_steps < self.config.learning_starts and self.actor_prior is None:
            fraction = simplex_splits(self.generators.exponential(e, self.n + 1), occupied)
        else:
            fraction = self._explore(s, occupied)
        self._acted = (s, occupied, fraction)
        if self.config.max_track_fraction is not None:  # the env executes the capped request
            fraction = executed_fractions_t(fraction, occupied, self.config.max_track_fraction)
        return self.transfer.to_host(fraction.reshape(-1, self.n).double()) * self.t0

    def store(self, step: VectorStep) -> None:
        # Only after act(): the scaled observation, occupancy and fractions are the ones it used.
        assert self._acted is not None, "store() follows act()"
        s, occupied, fraction = self._acted
        # One copy to the device: whether each step is a transition (a NEXT_STEP reset step,
        # its action ignored, is not), its reward, and the next observation (the env is at the
        # next state: its confirmation signal is the next observation's), which act() reads next.
        keep, reward, next_s, next_occupied = self.transfer.to_device(
            *transition_arrays(step.infos, step.rewards, self.scaling),
            self._features(step.next_obs, step.env),
            self._occupied(step.next_obs),
        )
        keep, reward = keep.view(self.k, -1), reward.view(self.k, -1)
        next_s, next_occupied = next_s.view(self.k, -1, self.d), next_occupied.view(self.k, -1, self.n)
        self._next = (step.next_obs, next_s, next_occupied)
        executed = executed_fractions_t(fraction, occupied, self.config.max_track_fraction).float()
        if self.window is not None:  # store the transition that this step completes, n steps back
            keep, reward, first = self.window.push(keep, reward, obs=s, action=executed)
            s, executed = first["obs"], first["action"]
        self.replay.add(keep, obs=s, action=executed, reward=reward, next_obs=next_s)

    def update(self) -> dict[str, torch.Tensor]:
        cfg = self.config
        if (batch := self._minibatch()) is None:
            return {}
        obs, action, reward, next_obs = batch
        critic_loss, grads = self._critic_step(obs, action, reward, next_obs)  # to the TD target of the target networks
        self.critic_opt.apply(grads)
        soft_update(self.critic_target, self.critic, cfg.tau)  # the actor's step reads the critic, not its target
        self.updates += 1
        if self.updates <= self.actor_starts:
            return {"losses/critic": critic_loss}
        actor_loss, grads = self._actor_step(obs)
        self.actor_opt.apply(grads)  # the actor's parameters only: the critic stays as it is
        soft_update(self.actor_target, self.actor, cfg.tau)
        return {"losses/critic": critic_loss, "losses/actor": actor_loss}

    # The two steps take their gradients by hand (BatchedMLP.gradients and the losses' own
    # derivatives), in the ops and the order autograd's chain would run them, so in fp32 they
    # equal torch.autograd.grad's bit for bit (tests/test_ddpg.py) without the graph's
    # bookkeeping; in bf16 the hidden layers' backward stays in bf16 (BatchedMLP.compute_in).
    # Each member's loss is its batch mean and the population's the members' sum, so each
    # member's gradient is its own loss's.

    def _critic_gradients(
        self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, next_obs: torch.Tensor
    ) -> tuple[torch.Tensor, list]:
        """The members' TD losses ``(K,)`` of the critic against the target networks' TD target
        for the transitions of a minibatch and the critic's gradients of their sum."""
        target = self.td_target(reward, next_obs)
        q, tape = self.critic.forward_keeping(torch.cat([obs, action], -1))
        q = q.squeeze(-1)
        loss = self.td_loss(q, target, reduction="none").mean(dim=1)
        upstream = self._td_loss_backward(self._mean_grad(q, 1.0), q, target)
        return loss, self.critic.gradients(tape, upstream.unsqueeze(-1))

    def _actor_gradients(self, obs: torch.Tensor) -> tuple[torch.Tensor, list]:
        """The members' actor losses ``(K,)`` (up the critic, out of the rescaled region, off the
        sigmoid's flat tails, near the prior of a warm start) and the actor's gradients of their
        sum: through the critic to its input, then through the actor."""
        cfg, cost, d = self.config, self.layout.weighted_cost, self.d
        z, actor_tape = self.actor.forward_keeping(obs)
        occupied = obs[..., cost] > 0
        fraction = torch.sigmoid(z)
        proposed = fraction * occupied
        q, critic_tape = self.critic.forward_keeping(torch.cat([obs, proposed], -1))
        overshoot = torch.relu(proposed.sum(-1) - (1.0 if cfg.max_track_fraction is None else cfg.max_track_fraction))
        saturation = torch.relu(z.abs() - cfg.saturation_limit)
        loss = (
            -q.squeeze(-1).mean(dim=1)
            + cfg.budget_penalty * (overshoot**2).mean(dim=1)
            + cfg.saturation_penalty * (saturation**2).mean(dim=(1, 2))
        )
        # d loss / d proposed: through the critic's input (its action columns), and the budget term.
        through_critic = self.critic.input_gradient(critic_tape, self._mean_grad(q, -1.0))
        budget = self._square_backward(self._mean_grad(overshoot, cfg.budget_penalty), overshoot)
        budget = torch.ops.aten.threshold_backward(budget, overshoot, 0.0)  # the ReLU's
        to_proposed = through_critic[..., d:] + budget.unsqueeze(-1).expand_as(proposed)
        if self.actor_prior is not None:
            with torch.no_grad():
                prior = torch.sigmoid(self.actor_prior(obs)) * occupied
            gap = proposed - prior
            loss = loss + cfg.prior_weight * (gap**2).mean(dim=(1, 2))
            to_proposed = to_proposed + self._square_backward(self._mean_grad(gap, cfg.prior_weight, 2), gap)
        # d loss / d z: the sigmoid of the occupied slots, and the saturation term through |z|.
        to_z = torch.ops.aten.sigmoid_backward(to_proposed * occupied, fraction)
        tails = self._square_backward(self._mean_grad(z, cfg.saturation_penalty, 2), saturation)
        to_z = to_z + torch.ops.aten.threshold_backward(tails, saturation, 0.0) * z.sgn()
        return loss, self.actor.gradients(actor_tape, to_z)

    @staticmethod
    def _mean_grad(x: torch.Tensor, weight: float, dims: int = 1) -> torch.Tensor:
        """The gradient that ``weight · x.mean(dim=1)`` (``dims = 2``: ``dim=(1, 2)``), summed
        over members, passes to each element of ``x``: ``weight / (the count averaged)``,
        computed as autograd's mean backward computes it."""
        count = int(x.shape[1 : 1 + dims].numel())
        return torch.full((), float(weight), device=x.device).expand(x.shape) / count

    @staticmethod
    def _square_backward(upstream: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """The gradient to ``y`` of a term whose gradient to ``y²`` is ``upstream``:
        ``upstream · 2y``, as autograd's pow backward computes it."""
        return upstream * (y * 2.0)

    @torch.no_grad()
    def td_target(self, reward: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """The critic's target for transitions ``(K, B)`` whose (n-step) reward is ``reward`` and
        whose observation n steps on is ``next_obs``: the target actor's executed proposal valued
        by the target critic, discounted by γ^n (transitions never end)."""
        cfg = self.config
        next_action = executed_fractions_t(
            torch.sigmoid(self.actor_target(next_obs)), next_obs[..., self.layout.weighted_cost] > 0, cfg.max_track_fraction
        )
        return reward + cfg.gamma**cfg.n_step * self.critic_target(torch.cat([next_obs, next_action], -1)).squeeze(-1)

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {}

    @property
    def networks(self) -> dict[str, BatchedMLP]:
        """Every network by its checkpoint name."""
        nets = {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
        }
        return nets if self.actor_prior is None else nets | {"actor_prior": self.actor_prior}

    def member_state(self, k: int) -> dict[str, Any]:
        return {"scaling": self.scaling.to_dict(), **actor_critic_state(self, k)}

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        load_actor_critic_state(self, k, state)

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: object = None) -> np.ndarray:
        s, occupied = self._observed(obs, env)
        return self._greedy_dwells(self.actor(s), occupied)

    def _greedy_dwells(self, preactivations: torch.Tensor, occupied: torch.Tensor) -> np.ndarray:
        """The dwells (s) of the actor's outputs ``preactivations`` ``(K, E, N)`` for
        observations whose ``occupied`` slots ``(K, E, N)`` hold a track: their sigmoid, capped
        (:func:`~cdrl.agents.occupancy.capped`'s rule)."""
        fractions = torch.sigmoid(preactivations).reshape(-1, self.n)
        if (cap := self.config.max_track_fraction) is not None:
            fractions = executed_fractions_t(fractions, occupied.reshape(-1, self.n), cap)
        return self.transfer.to_host(fractions.double()) * self.t0


def _huber_backward(upstream: torch.Tensor, q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The gradient to ``q`` of ``smooth_l1_loss(q, target, reduction="none")`` (δ = 1) whose
    gradient to each element is ``upstream``: torch's own backward kernel."""
    return torch.ops.aten.smooth_l1_loss_backward(upstream, q, target, 0, 1.0)


def _mse_backward(upstream: torch.Tensor, q: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The same for ``mse_loss``."""
    return torch.ops.aten.mse_loss_backward(upstream, q, target, 0)


class _PlainPair(torch.nn.Module):
    """One member's freshly initialised actor and critic (initialised in this order)."""

    def __init__(self, d: int, n: int) -> None:
        super().__init__()
        self.actor, self.critic = Actor(d, n), Critic(d, n)


#: Trains CDRL-DDPG (:func:`~cdrl.agents.training.population_trainer`).
train = population_trainer(DDPG, "CDRL-DDPG")


def policy_from_checkpoint(state: dict) -> DDPGPolicy:
    scaling = Scaling(**state["scaling"])
    config = state.get("config", {})
    confirming = bool(config.get("observe_confirming", False))
    actor = Actor(observation_layout("centralized", scaling.n).row_len + int(confirming), scaling.n)
    actor.load_state_dict(state["networks"]["actor"])
    cap = config.get("max_track_fraction")
    return DDPGPolicy(actor, scaling, display_name(config.get("warm_start"), confirming), confirming, cap)
