"""CDRL-SET: the paper's constrained DDPG with networks that read a *set* of tracks, so that one
agent runs a radar with any number of track slots (issue "beyond five track slots"; not in the
paper, whose actor and critic are 2N+1 and N wide).

The observation is the paper's centralized one, read as N rows (one per track slot) and one
global row:

* a track slot's features: its scaled weighted cost ``log1p(w·c) / 12``, its last dwell
  ``τ / T0`` and whether it holds a track (``w·c > 0``);
* the global features: ``log1p(λ / 10⁴)`` and the last slot's tracking share ``Σ τ / T0`` over
  the occupied slots.

**Actor** (permutation-equivariant, DeepSets): every slot's features and the global ones go
through one shared embedding ``φ``; the occupied slots' embeddings are averaged into a context;
a shared head reads ``[φᵢ, context, global]`` and gives slot i's logit, a scan head (the scan
token) reads ``[context, global]`` and gives the scan's. Slot i's dwell fraction is Θmax times
its share of the softmax over the occupied slots' logits, so an empty slot gets exactly 0 and
the tracks take exactly Θmax T0 whenever one is held, as EA, DA and OA book them: the agent
learns the split. With ``learn_scan`` the scan's logit joins the softmax, the scan never gets
less than (1 − Θmax) T0 and the agent also learns how much more to scan; that was the recipe
until 2026-12-25, when it was dropped because each run settled the scan's share elsewhere and
two populations of five seeds disagreed (docs/training.md, "CDRL-SET's spread"). Nothing
depends on N or on the slots' order: permuting the slots permutes the dwells, and an agent
trained at N = 10 acts at N = 5 or 30.

The budget is kept by construction, not by the dual variable alone: in a first version whose
fractions were the plain softmax with the scan (the tracks could take all of T0), every seed's
actor let the scan's share collapse within 100 000 env steps (budget 0.994, the scan 0.6 % of
T0, λ climbing to 4e5 and more) before λ's price grew large enough to matter. A scheduler that
never books the tracks beyond Θmax is also what a radar engineer would build. λ stays in the
reward and the observation, where it decays to 0. docs/training.md compares the variants.

**Critic** (permutation-invariant): each slot's features with its executed fraction through a
shared embedding; the occupied slots' embeddings summed (÷ 10) and averaged, with the global
features and the scan fraction, into an MLP that gives Q. It is trained at the training
scenario's N only; the actor is what generalises.

Training is :mod:`cdrl.agents.ddpg`'s (the λ-priced reward, random splits for the first
``learning_starts`` env steps — uniform on the simplex of the occupied slots (and the scan,
with ``learn_scan``), mapped like the actor's shares — the target networks and Polyak updates),
for a population of K members driven by :mod:`cdrl.agents.training`; exploration is Gaussian
noise on the logits (it keeps the proposal on the simplex).
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from cdrl.agents.batched import Adam, BatchedMLP, load_member_networks, member_networks
from cdrl.agents.device import DeviceOption, Transfer, check_device
from cdrl.agents.networks import mlp, soft_update
from cdrl.agents.occupancy import simplex_splits
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, PopulationReplay, build_members
from cdrl.agents.precision import PrecisionOption, check_precision, compute_dtype
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import TrainConfig, VectorStep, population_trainer, transition_arrays
from cdrl.envs import mixture
from cdrl.envs.spaces import observation_layout

ALGO = "set-ddpg"
NAME = "CDRL-SET"
TRACK_FEATURES = 3
"""Per slot: scaled weighted cost, dwell / T0, occupied."""
GLOBAL_FEATURES = 2
"""Per radar: scaled λ, the tracks' share of the last slot."""
SUM_SCALE = 0.1
"""The critic's summed embeddings are multiplied by this: about one at ten tracks."""
#: The actor's parts (their checkpoint names) and the critic's.
ACTOR_PARTS = ("actor_embed", "actor_track", "actor_scan")
CRITIC_PARTS = ("critic_embed", "critic_head")


@dataclass
class SetDDPGConfig(TrainConfig, PrecisionOption, DeviceOption):
    """CDRL-SET hyperparameters: :class:`~cdrl.agents.ddpg.DDPGConfig`'s where they mean the
    same (learning rates, τ, batch, random warm-up, Huber loss); trained on a mixture
    (:mod:`cdrl.envs.mixture`) of ``train``, the paper's sparse five-slot sky, and
    ``train_mixed`` (docs/model.md §10), ten slots and skies from one target to twelve, half
    of every seed's envs on each, so the track count varies from 0 to 10 within and between
    episodes (``train_dense``, four targets and more, generalised as well to 20 and 30 slots
    but not to the paper's sparse skies; ``train_mixed`` alone, the recipe until 2026-12-25,
    let the seeds spread on the sparse sky that ranks them as the paper's cases do:
    docs/training.md, "A mixture of the sparse and the mixed sky")."""

    scenario: str = "train+train_mixed"
    total_steps: int = 400_000
    """Env steps per member (the shipped seeds' recipe: about 10 minutes for five seeds on 2 cores)."""
    updates_per_step: int = 1
    """Gradient updates per vector step (as CDRL-DDPG's)."""
    batch_size: int = 128
    """Minibatch size per member (each sample is N slots through the shared networks: 128
    radars of 10 slots cost an update what 1280 rows of an MLP would)."""
    actor_lr: float = 2e-4
    """Actor learning rate, Adam (the paper's DDPG value)."""
    critic_lr: float = 2e-4
    """Critic learning rate, Adam."""
    tau: float = 0.01
    """Soft update rate of the target networks (paper: 0.01)."""
    learning_starts: int = 50_000
    """Env steps of random splits (uniform on the simplex of the occupied slots, and the scan with
    ``learn_scan``) before learning."""
    exploration_noise: float = 0.3
    """Std of the Gaussian noise added to the logits while collecting (nats)."""
    huber_loss: bool = True
    """Huber critic loss (transitions priced by a large λ are outliers)."""
    width: int = option(32, "width of the set networks' hidden layers")
    """Width of the embeddings and of the heads' hidden layers."""
    logit_penalty: float = 0.01
    """Weight of the actor-loss term ``(|logit| − logit_limit)₊²``: a softmax whose logits run
    apart passes no gradient to the small shares."""
    logit_limit: float = 8.0
    """Logit magnitude beyond which that penalty applies."""
    learn_scan: bool = option(False, "the scan token in the softmax: learn how much beyond 1 - Θmax to scan")
    """Put the scan token's logit in the softmax: the agent chooses how much more than
    (1 − Θmax) T0 to scan. Off (the default since 2026-12-25): the tracks take exactly Θmax T0
    whenever one is held, as EA, DA and OA book them. With the token each run settles its scan
    share elsewhere (the tracks' share in a full sky 0.74–0.90 by seed) and two populations of
    five differed by 11–41 % on the cases; without it they agree within 3 % on the training
    scenarios (docs/training.md, "CDRL-SET's spread")."""

    def validate(self) -> None:
        super().validate()
        check_device(self.device)
        check_precision(self.precision, self.device)
        if self.width < 1 or self.batch_size < 1:
            raise ValueError(f"width and batch_size must be positive, got {self.width}, {self.batch_size}")
        if self.exploration_noise < 0 or self.logit_penalty < 0:
            raise ValueError("exploration_noise and logit_penalty must be non-negative")


# -- what the networks read ---------------------------------------------------------------------


def set_features(obs: np.ndarray, scaling: Scaling) -> np.ndarray:
    """The scaled centralized observations ``(..., 2N+1)`` of any N (read from the width), as
    float32: the same transforms as every other agent (:class:`Scaling`)."""
    obs = np.asarray(obs)
    n = (obs.shape[-1] - 1) // 2
    if obs.shape[-1] != 2 * n + 1 or n < 1:
        raise ValueError(f"a centralized observation is 2N+1 wide, got {obs.shape[-1]}")
    return replace(scaling, n=n).centralized(obs)


def set_inputs(obs: np.ndarray, scaling: Scaling) -> torch.Tensor:
    """:func:`set_features` as a tensor (on the CPU)."""
    return torch.from_numpy(set_features(obs, scaling))


def split(s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Scaled observations ``(..., 2N+1)`` → slot features ``(..., N, 3)``, global features
    ``(..., 2)`` and the occupied mask ``(..., N)`` (float)."""
    n = (s.shape[-1] - 1) // 2
    at = observation_layout("centralized", n)
    cost, dwell, lam = s[..., at.weighted_cost], s[..., at.dwell_s], s[..., at.multiplier]
    occupied = (cost > 0).to(s.dtype)
    tracks = torch.stack([cost, dwell, occupied], dim=-1)
    # An empty slot's dwell entry can hold what its deleted track got last: masked out here.
    return tracks, torch.stack([lam, (dwell * occupied).sum(-1)], dim=-1), occupied


Net = Callable[[torch.Tensor], torch.Tensor]
"""A part of the actor: a :class:`BatchedMLP` or its frozen forward pass, ``(K, B, in) → (K, B, out)``."""


def _per_slot(net: Net, x: torch.Tensor) -> torch.Tensor:
    """A shared per-slot network on ``(K, B, N, in)`` → ``(K, B, N, out)`` (one batched matmul
    over all K·B·N rows)."""
    k, b, n, d = x.shape
    return net(x.reshape(k, b * n, d)).reshape(k, b, n, -1)


def _with_global(tracks: torch.Tensor, glob: torch.Tensor) -> torch.Tensor:
    return torch.cat([tracks, glob.unsqueeze(-2).expand(*tracks.shape[:-1], glob.shape[-1])], dim=-1)


def _mean(h: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
    """The occupied slots' mean of ``h`` ``(K, B, N, W)`` (zeros where none is occupied)."""
    return (h * occupied.unsqueeze(-1)).sum(-2) / occupied.sum(-1, keepdim=True).clamp(min=1.0)


def _logits(embed: Net, track: Net, scan: Net, s: torch.Tensor, learn_scan: bool) -> torch.Tensor:
    """:meth:`SetActor.logits` with its three parts passed in: the modules, or their frozen
    forward passes (:meth:`BatchedMLP.frozen`) for inference."""
    tracks, glob, occupied = split(s)
    h = torch.relu(_per_slot(embed, _with_global(tracks, glob)))
    pooled = torch.cat([_mean(h, occupied), glob], -1)
    slot = _per_slot(track, _with_global(h, pooled)).squeeze(-1)
    if learn_scan:
        scan_logit = scan(pooled)
    else:
        # Out of the softmax, but 0 where no slot is held (the softmax of −∞ alone is NaN).
        scan_logit = torch.where(occupied.sum(-1, keepdim=True) > 0, -torch.inf, 0.0)
        if torch.is_grad_enabled():
            # The optimiser differentiates every parameter, so the unused head still enters,
            # as 0 · its output (a zero gradient); acting and the targets skip it.
            scan_logit = scan_logit + 0.0 * scan(pooled)
    return torch.cat([slot.masked_fill(occupied == 0, -torch.inf), scan_logit], dim=-1)


class SetActor(nn.Module):
    """The actor's three parts for K members: ``logits(s)`` ``(K, B, N + 1)`` (the scan's last,
    −∞ unless ``learn_scan``; empty slots −∞) and ``fractions(s, cap)`` ``(K, B, N)`` (see the
    module docs)."""

    def __init__(self, embed: BatchedMLP, track: BatchedMLP, scan: BatchedMLP, learn_scan: bool = False) -> None:
        super().__init__()
        self.embed, self.track, self.scan = embed, track, scan
        self.learn_scan = learn_scan

    @property
    def parts(self) -> dict[str, BatchedMLP]:
        return dict(zip(ACTOR_PARTS, (self.embed, self.track, self.scan), strict=True))

    def logits(self, s: torch.Tensor) -> torch.Tensor:
        return _logits(self.embed, self.track, self.scan, s, self.learn_scan)

    def fractions(self, s: torch.Tensor, cap: float, noise: torch.Tensor | None = None) -> torch.Tensor:
        """The slots' dwell fractions (:meth:`shares` of the logits, plus ``noise`` if given)."""
        z = self.logits(s)
        return self.shares(z if noise is None else z + noise, cap)

    @staticmethod
    def shares(z: torch.Tensor, cap: float) -> torch.Tensor:
        """Logits ``(..., N + 1)`` → the slots' dwell fractions: ``cap`` (Θmax) times their
        softmax shares. They sum to at most ``cap`` ≤ 1 and are 0 on empty slots, so they are
        what the env executes."""
        return cap * torch.softmax(z, dim=-1)[..., :-1]


class SetCritic(nn.Module):
    """Q(s, a) ``(K, B)`` for K members from scaled observations and executed fractions."""

    def __init__(self, embed: BatchedMLP, head: BatchedMLP) -> None:
        super().__init__()
        self.embed, self.head = embed, head

    @property
    def parts(self) -> dict[str, BatchedMLP]:
        return dict(zip(CRITIC_PARTS, (self.embed, self.head), strict=True))

    def forward(self, s: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        tracks, glob, occupied = split(s)
        x = _with_global(torch.cat([tracks, action.unsqueeze(-1)], -1), glob)
        h = torch.relu(_per_slot(self.embed, x)) * occupied.unsqueeze(-1)
        pooled = torch.cat([SUM_SCALE * h.sum(-2), _mean(h, occupied), glob, 1.0 - action.sum(-1, keepdim=True)], -1)
        return self.head(pooled).squeeze(-1)


def actor_sizes(width: int) -> dict[str, tuple[int, ...]]:
    """The layer sizes of the actor's parts."""
    w, g = width, GLOBAL_FEATURES
    return {"actor_embed": (TRACK_FEATURES + g, w, w), "actor_track": (2 * w + g, w, 1), "actor_scan": (w + g, w, 1)}


def critic_sizes(width: int) -> dict[str, tuple[int, ...]]:
    """The layer sizes of the critic's parts (the head's hidden layers are the paper's critic's)."""
    w, g = width, GLOBAL_FEATURES
    return {"critic_embed": (TRACK_FEATURES + 1 + g, w, w), "critic_head": (2 * w + g + 1, 100, 100, 1)}


def _actor(parts: dict[str, BatchedMLP], learn_scan: bool) -> SetActor:
    return SetActor(parts["actor_embed"], parts["actor_track"], parts["actor_scan"], learn_scan)


def _plain(sizes: dict[str, tuple[int, ...]]) -> dict[str, nn.Sequential]:
    return {name: mlp(list(s)) for name, s in sizes.items()}


def _batched(
    sizes: dict[str, tuple[int, ...]],
    plain: Sequence[dict[str, nn.Sequential]],
    dtype: torch.dtype | None = None,
    device: torch.device | str = "cpu",
) -> dict[str, BatchedMLP]:
    """The members' plain networks as batched ones on ``device``, multiplying in ``dtype``
    (``None``: fp32)."""
    return {name: BatchedMLP(s, [p[name] for p in plain]).compute_in(dtype).to(device) for name, s in sizes.items()}


# -- the policy ----------------------------------------------------------------------------------


class SetPolicy:
    """K trained actors acting for a vector env of K·E radars (member k on envs ``[k·E, (k+1)·E)``;
    a single agent is K = 1 on all envs), at any number of track slots: it has no
    ``max_tracks``."""

    observation = "centralized"

    def __init__(self, actor: SetActor, scaling: Scaling, budget_limit: float, name: str = NAME) -> None:
        # eval() as the other policies set it; the parameters keep requires_grad (act runs in
        # inference mode), so a trainer's own actor handed here still trains afterwards.
        self.actor = actor.eval()
        # The parts' frozen forward passes: the same arithmetic, bit for bit, without a module
        # call per part and step (docs/benchmarks.md, "Decision latency").
        self._parts: tuple[Net, Net, Net] = (actor.embed.frozen(), actor.track.frozen(), actor.scan.frozen())
        self.members = actor.embed.members  # each member's envs: an equal share of the batch
        self.scaling, self.name = scaling, name
        self.budget_limit = float(budget_limit)
        """Θmax of the training scenario: the tracks' cap where the env does not say its own."""

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        s = set_inputs(observations, self.scaling)
        # The env's own Θmax where it has one (a scenario with another budget), else training's.
        scenario = getattr(env, "scenario", None)
        cap = self.budget_limit if scenario is None else float(scenario.budget_limit)
        z = _logits(*self._parts, s.view(self.members, -1, s.shape[-1]), self.actor.learn_scan)
        f = SetActor.shares(z, cap)
        out = f.reshape(s.shape[0], -1).numpy().astype(np.float64)
        # float32 shares of Θmax sum to Θmax within a few float32 ulps, above it in about a
        # fifth of the slots: scaled back in float64, the tracks never book past Θmax T0 (and
        # the over-budget count does not read rounding as spending).
        total = out.sum(axis=1, keepdims=True)
        out *= cap / np.maximum(total, cap)
        return out * self.scaling.revisit_interval_s

    @classmethod
    def stacked(cls, members: list[SetPolicy], envs_each: int) -> SetPolicy | None:
        """The members (single agents sharing the scaling and layer sizes) as one batched actor."""
        parts = [m.actor.parts for m in members]
        sizes = {tuple(p[n].sizes for n in ACTOR_PARTS) for p in parts}
        same = len({(m.scaling, m.budget_limit, m.actor.learn_scan) for m in members}) == 1
        if len(sizes) != 1 or not same or any(m.members != 1 for m in members):
            return None
        nets = []
        for name, s in zip(ACTOR_PARTS, sizes.pop(), strict=True):
            net = BatchedMLP(s, len(members))
            for k, p in enumerate(parts):
                net.load_member(k, p[name].member_state_dict(0))
            nets.append(net)
        first = members[0]
        actor = _actor(dict(zip(ACTOR_PARTS, nets, strict=True)), first.actor.learn_scan)
        return cls(actor, first.scaling, first.budget_limit, f"{first.name} (stacked)")


def policy_from_checkpoint(state: dict[str, Any]) -> SetPolicy:
    scaling = Scaling(**state["scaling"])
    nets = {name: BatchedMLP(s, 1) for name, s in actor_sizes(int(state["config"]["width"])).items()}
    load_member_networks(nets, 0, {name: state["networks"][name] for name in ACTOR_PARTS})
    return SetPolicy(_actor(nets, bool(state["config"]["learn_scan"])), scaling, float(state["budget_limit"]))


# -- training ------------------------------------------------------------------------------------


class SetDDPG:
    """CDRL-SET for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives)."""

    algo, name, observation, action_space = ALGO, NAME, "centralized", "seconds"
    loss_names: tuple[str, ...] = ("losses/critic", "losses/actor")

    def __init__(self, config: SetDDPGConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = mixture.shape_of(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.t0 = scenario.max_tracks, scenario.revisit_interval_s
        self.scaling = Scaling(self.n, self.t0)
        self.cap = scenario.budget_limit
        a_sizes, c_sizes = actor_sizes(config.width), critic_sizes(config.width)
        plain = build_members(members, lambda: _plain(a_sizes) | _plain(c_sizes))  # actor first, then critic
        dtype, self.transfer = compute_dtype(config.precision), Transfer(config.device)
        at = self.transfer.device
        self.actor = _actor(_batched(a_sizes, plain, dtype, at), config.learn_scan)
        c = _batched(c_sizes, plain, dtype, at)
        self.critic = SetCritic(c["critic_embed"], c["critic_head"])
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.actor_opt = Adam(list(self.actor.parts.values()), config.actor_lr)
        self.critic_opt = Adam(list(self.critic.parts.values()), config.critic_lr)
        self.generators = MemberGenerators(members, at)
        d, f32 = 2 * self.n + 1, torch.float32
        capacity = min(config.buffer_size, config.total_steps)
        self.replay = PopulationReplay(
            self.k,
            capacity,
            {"obs": ((d,), f32), "action": ((self.n,), f32), "reward": ((), f32), "next_obs": ((d,), f32)},
            at,
        )
        self.td_loss = F.smooth_l1_loss if config.huber_loss else F.mse_loss
        self.updates = 0
        self._acted: tuple[torch.Tensor, torch.Tensor] | None = None
        self._next: tuple[np.ndarray, torch.Tensor] | None = None
        """The next observations :meth:`store` moved to the device, and their scaled rows
        there: what :meth:`act` reads next without a copy of its own."""

    def _scaled(self, obs: np.ndarray) -> torch.Tensor:
        """The scaled observations ``(K, E, 2N+1)`` of ``obs`` on the device: in one copy, or in
        none where ``obs`` is the next observation :meth:`store` moved with its step (the
        env's output, never written in place)."""
        if self._next is not None and self._next[0] is obs:
            return self._next[1]
        (s,) = self.transfer.to_device(set_features(obs, self.scaling))
        return s.view(self.k, -1, 2 * self.n + 1)

    def act(self, obs: np.ndarray, env_steps: int, env: object = None) -> np.ndarray:
        s = self._scaled(obs)
        self._next = None
        e = s.shape[1]
        if env_steps < self.config.learning_starts:
            occupied = split(s)[2]
            draws = self.generators.exponential(e, self.n + 1)
            if not self.config.learn_scan:  # the scan's share out of the split, as the actor's
                draws[..., -1] = (occupied.sum(-1) == 0).to(draws.dtype)
            fraction = self.cap * simplex_splits(draws, occupied)
        else:
            noise = self.config.exploration_noise * self.generators.normal(e, self.n + 1)
            with torch.no_grad():
                fraction = self.actor.fractions(s, self.cap, noise)
        self._acted = (s, fraction)
        return self.transfer.to_host(fraction.reshape(-1, self.n).double()) * self.t0

    def store(self, step: VectorStep) -> None:
        assert self._acted is not None, "store() follows act()"
        s, fraction = self._acted  # the fractions are what the env executed (SetActor.shares)
        # One copy to the device: which steps are transitions, their rewards and the next
        # observation, which act() reads next.
        keep, reward, next_s = self.transfer.to_device(
            *transition_arrays(step.infos, step.rewards, self.scaling), set_features(step.next_obs, self.scaling)
        )
        next_s = next_s.view(self.k, -1, 2 * self.n + 1)
        self._next = (step.next_obs, next_s)
        self.replay.add(keep.view(self.k, -1), obs=s, action=fraction, reward=reward.view(self.k, -1), next_obs=next_s)

    def update(self) -> dict[str, torch.Tensor]:
        cfg = self.config
        b = self.replay.sample(self.generators.uniform(cfg.batch_size, dtype=torch.float64))
        obs, action, reward, next_obs = b["obs"], b["action"], b["reward"], b["next_obs"]
        with torch.no_grad():
            target = reward + cfg.gamma * self.critic_target(next_obs, self.actor_target.fractions(next_obs, self.cap))
        q = self.critic(obs, action)
        critic_loss = self.td_loss(q, target, reduction="none").mean(dim=1)  # per member, summed below
        self.critic_opt.step(critic_loss.sum())
        soft_update(self.critic_target, self.critic, cfg.tau)
        z = self.actor.logits(obs)
        proposed = SetActor.shares(z, self.cap)
        finite = torch.where(torch.isfinite(z), z, torch.zeros_like(z))
        spread = torch.relu(finite.abs() - cfg.logit_limit)
        actor_loss = -self.critic(obs, proposed).mean(dim=1) + cfg.logit_penalty * (spread**2).mean(dim=(1, 2))
        self.actor_opt.step(actor_loss.sum())
        soft_update(self.actor_target, self.actor, cfg.tau)
        self.updates += 1
        return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss.detach()}

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {}

    @property
    def networks(self) -> dict[str, BatchedMLP]:
        """Every network by its checkpoint name."""
        targets = {f"{name}_target": net for name, net in (self.actor_target.parts | self.critic_target.parts).items()}
        return self.actor.parts | self.critic.parts | targets

    def member_state(self, k: int) -> dict[str, Any]:
        return {
            "scaling": self.scaling.to_dict(),
            "budget_limit": self.cap,
            "networks": member_networks(self.networks, k),
            "optimizers": {
                "actor": {n: self.actor_opt.member_state(net, k) for n, net in self.actor.parts.items()},
                "critic": {n: self.critic_opt.member_state(net, k) for n, net in self.critic.parts.items()},
            },
            "generator": self.generators.get_state(k),
            "algorithm_updates": self.updates,
        }

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        load_member_networks(self.networks, k, state["networks"])
        for n, net in self.actor.parts.items():
            self.actor_opt.load_member_state(net, k, state["optimizers"]["actor"][n])
        for n, net in self.critic.parts.items():
            self.critic_opt.load_member_state(net, k, state["optimizers"]["critic"][n])
        self.generators.set_state(k, state["generator"])
        self.updates = int(state.get("algorithm_updates", 0))

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: object = None) -> np.ndarray:
        return self.transfer.to_host(self.actor.fractions(self._scaled(obs), self.cap).reshape(-1, self.n).double()) * self.t0


#: Trains CDRL-SET (:func:`~cdrl.agents.training.population_trainer`).
train = population_trainer(SetDDPG, "CDRL-SET")
