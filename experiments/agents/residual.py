"""RES-DDPG: a DDPG agent that learns a bounded correction to CEM-OA (residual policy learning,
Silver et al. 2018; docs/training.md, "RES-DDPG"). Measured on the cases it is no better than its
base anywhere, so it is not shipped; the trainer stays for other bases and scenarios.

The base controller is a CEM-OA rule (``agents.cem_oa``): OA's split between the tracks at a
per-slot tracking fraction δ from a budget bank and the tentative-buffer count. The actor sees
what the radar knows — each slot's weighted cost and last dwell, the base's split and δ, the
bank and whether a detection is being confirmed — and outputs ``a ∈ [-1, 1]^(N+1)``:

* the split: track n's share becomes ``softmax(log share_n + split_bound · a_n)`` over the
  occupied slots (``a = 0`` keeps OA's split);
* the slot's fraction: ``δ = clip(δ_base + fraction_bound · a_N, 0, min(max_fraction, Θmax + bank))``
  (``fraction_bound = 0``, the default, keeps the base's δ).

The last bound keeps the bank non-negative, so the episode's mean budget stays at or below Θmax
**by construction** (the bank's identity, ``agents.cem_oa``), whatever the actor learns. The
agent therefore learns from the utility (or its tracking part, ``reward``), not from the env's
λ-priced reward: a λ that rises with every slot above Θmax would forbid spending the bank,
which is the base's whole gain (docs/training.md, "The constrained part: λ").

The actor's last layer starts at zero, so training starts exactly at the base's policy; the
first ``critic_warmup`` env steps update only the critic (on the base's actions plus
exploration noise), and the actor pays ``correction_penalty · a²`` for leaving the base
where the critic is unsure.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from cdrl import scenarios
from cdrl.agents.batched import Adam, BatchedMLP, actor_critic_state, load_actor_critic_state, load_member_networks
from cdrl.agents.cem_oa import ALGO as CEM_OA
from cdrl.agents.cem_oa import BankRule, CemOaPolicy
from cdrl.agents.networks import mlp, soft_update
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, PopulationReplay, build_members
from cdrl.agents.scaling import Scaling
from cdrl.agents.symmetry import relabel_slots
from cdrl.agents.training import TrainConfig, VectorStep, run_members
from cdrl.envs.spaces import observation_layout

if TYPE_CHECKING:
    from cdrl.envs.vector import RadarVectorEnv

ALGO = "res-ddpg"
NAME = "RES-DDPG"
ACTOR_HIDDEN = (256, 128)
CRITIC_HIDDEN = (256, 256)
#: What the critic may learn from, by config value: the step output and its sign.
REWARDS = {"utility": ("utility", 1.0), "tracking": ("tracking_cost", -1.0)}
#: The bank enters the features as ``log1p(bank) / BANK_LOG_SCALE`` (a bank of 1e4 slots' Θmax ≈ 1).
BANK_LOG_SCALE = 9.0


def feature_size(n: int) -> int:
    """Features per env: cost, last dwell and base share per slot, then δ_base, bank, confirming."""
    return 3 * n + 3


@dataclass(frozen=True)
class Bounds:
    """How far the actor may move the base (see the module docs)."""

    split: float = 0.5
    """Most change of a track's log-share (0.5: a share may grow or shrink by a factor e^0.5 ≈ 1.65)."""
    fraction: float = 0.0
    """Most change of the slot's tracking fraction δ (fraction of T0); 0: δ is the base's."""
    max_fraction: float = 0.99
    """Most δ in any slot: the scan keeps at least 1 % of T0."""

    def __post_init__(self) -> None:
        if not (self.split >= 0 and 0 <= self.fraction <= 1 and 0 < self.max_fraction <= 1):
            raise ValueError(f"bounds out of range: {self}")

    def to_dict(self) -> dict[str, float]:
        return {"split": self.split, "fraction": self.fraction, "max_fraction": self.max_fraction}


@dataclass
class BaseSlot:
    """What the base controller says about every env's next slot."""

    features: np.ndarray
    """The actor's input, ``(num_envs, 3N + 3)`` float32."""
    share: np.ndarray
    """OA's share of δT0 per slot at the base's δ (0 on empty slots), ``(num_envs, N)``."""
    fraction: np.ndarray
    """The base's δ, ``(num_envs,)``."""
    most: np.ndarray
    """The most δ the slot may take: ``min(max_fraction, Θmax + bank)``, ``(num_envs,)``."""


def observe(obs: np.ndarray, env: RadarVectorEnv, base: CemOaPolicy, scaling: Scaling, bounds: Bounds) -> BaseSlot:
    """The base's slot and the actor's features for the centralized observations ``obs`` of ``env``."""
    n = scaling.n
    fraction = base.track_fractions(env)
    dwell = base.oa_dwells(env, fraction)
    total = dwell.sum(axis=1, keepdims=True)
    # A priced rule may leave part of δ T0 unspent: the base's δ is what its dwells spend.
    fraction = np.where(base.priced & (total[:, 0] > 0), total[:, 0] / env.scenario.revisit_interval_s, fraction)
    share = np.divide(dwell, total, out=np.zeros_like(dwell), where=total > 0)
    bank = base.bank
    assert bank is not None  # track_fractions sized it
    features = np.empty((obs.shape[0], feature_size(n)), dtype=np.float32)
    # The costs and dwells, scaled as every agent sees them; then the base's slot.
    scaled, at = scaling.centralized(obs), observation_layout("centralized", n)
    features[:, :n] = scaled[:, at.weighted_cost]
    features[:, n : 2 * n] = scaled[:, at.dwell_s]
    features[:, 2 * n : 3 * n] = share
    features[:, 3 * n] = fraction
    features[:, 3 * n + 1] = np.log1p(bank) / BANK_LOG_SCALE
    features[:, 3 * n + 2] = env.tentative_buffers() > 0
    most = np.minimum(bounds.max_fraction, env.scenario.budget_limit + bank)
    return BaseSlot(features, share, fraction, most)


def dwells(slot: BaseSlot, correction: np.ndarray, bounds: Bounds, t0: float) -> np.ndarray:
    """Dwell times (s), ``(num_envs, N)``, for the actor's ``correction`` (``(num_envs, N + 1)``
    in [-1, 1]) around ``slot``: see the module docs."""
    n = slot.share.shape[1]
    occupied = slot.share > 0
    logits = np.where(occupied, np.log(np.where(occupied, slot.share, 1.0)) + bounds.split * correction[:, :n], -np.inf)
    top = np.max(logits, axis=1, keepdims=True)
    e = np.where(occupied, np.exp(logits - np.where(np.isfinite(top), top, 0.0)), 0.0)
    total = e.sum(axis=1, keepdims=True)
    share = np.divide(e, total, out=np.zeros_like(e), where=total > 0)
    fraction = np.clip(slot.fraction + bounds.fraction * correction[:, n], 0.0, slot.most)
    return share * (fraction * t0)[:, None]


class ResidualPolicy:
    """K members' actors around their CEM-OA rules on one env of K·E radars (member k on envs
    ``[k·E, (k + 1)·E)``; one member is K = 1). Keeps each env's bank between calls, as
    :class:`~cdrl.agents.cem_oa.CemOaPolicy` does."""

    observation = "centralized"
    action_space = "seconds"

    def __init__(self, actors: BatchedMLP, rules: Sequence[BankRule], scaling: Scaling, bounds: Bounds, name: str = NAME) -> None:
        if len(rules) != actors.members:
            raise ValueError(f"{len(rules)} base rules for {actors.members} actors")
        self.actors, self.rules, self.scaling, self.bounds, self._name = actors.eval(), list(rules), scaling, bounds, name
        self.max_tracks = scaling.n
        self._forward = actors.frozen()
        self._base: CemOaPolicy | None = None

    @property
    def name(self) -> str:
        return self._name

    @classmethod
    def stacked(cls, members: list[ResidualPolicy], envs_each: int) -> ResidualPolicy | None:
        """Every member's actor and rule in one policy (:func:`cdrl.policies.stack`); ``None``
        unless each member is one actor and they share the scaling, bounds and layer sizes."""
        if any(m.actors.members != 1 for m in members) or len({(m.scaling, m.bounds, m.actors.sizes) for m in members}) != 1:
            return None
        nets = []
        for m in members:
            net = mlp(list(m.actors.sizes))
            net.load_state_dict(m.actors.member_state_dict(0))
            nets.append(net)
        first = members[0]
        return cls(
            BatchedMLP(first.actors.sizes, nets),
            [m.rules[0] for m in members],
            first.scaling,
            first.bounds,
            f"{first.name} (stacked)",
        )

    def _base_for(self, env: RadarVectorEnv) -> CemOaPolicy:
        k = len(self.rules)
        if env.num_envs % k:
            raise ValueError(f"{env.num_envs} envs do not split among {k} members")
        if self._base is None or len(self._base.rules) != env.num_envs:
            self._base = CemOaPolicy([r for r in self.rules for _ in range(env.num_envs // k)])
        return self._base

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        base = self._base_for(env)
        slot = observe(np.asarray(observations), env, base, self.scaling, self.bounds)
        k = len(self.rules)
        x = torch.from_numpy(slot.features).view(k, -1, slot.features.shape[1])
        correction = torch.tanh(self._forward(x)).reshape(env.num_envs, -1).double().numpy()
        actions = dwells(slot, correction, self.bounds, self.scaling.revisit_interval_s)
        base.pay(env, actions)
        return actions


@dataclass
class ResidualConfig(TrainConfig):
    """RES-DDPG's training (the module docs say what it learns)."""

    scenario: str = "train_long"
    """Training scenario: the one CEM-OA's rules were searched on, never a case file."""
    base: str = option(
        "cem-oa",
        "the CEM-OA rules it corrects: a shipped agent or a run folder (seed s corrects its seed_s)",
        metavar="AGENT|DIR",
    )
    """The CEM-OA rules: a shipped agent name or a run folder of ``seed_<s>/checkpoint.pt``;
    member seed s corrects that source's seed s (train CEM-OA's seed first)."""
    total_steps: int = 400_000
    eval_slots: int = 10_000
    """Held-out episodes at the scenario's own length: a shorter one from an empty sky holds
    almost no target."""
    updates_per_step: int = 1
    learning_starts: int = 20_000
    """Env steps of the base plus exploration noise before the first update."""
    batch_size: int = 256
    actor_lr: float = 1e-4
    critic_lr: float = 3e-4
    tau: float = 0.01
    exploration_noise: float = 0.3
    """Std of the Gaussian noise on the correction ``a`` (clipped to [-1, 1])."""
    critic_warmup: int = option(
        60_000, "env steps after the random/warm-start phase in which only the critic learns", metavar="STEPS"
    )
    """Env steps after ``learning_starts`` in which only the critic learns: the zero actor would
    otherwise follow an untrained critic's gradient away from the base."""
    correction_penalty: float = 0.1
    """Weight of the actor-loss term ``mean(a²)``: a correction must pay for itself in Q."""
    split_bound: float = 0.5
    """:attr:`Bounds.split`."""
    fraction_bound: float = 0.0
    """:attr:`Bounds.fraction`. 0 (the default): the base's δ, so the budget and the scan time
    are CEM-OA's and the actor learns the split alone; at 0.05 the actor learned to raise δ and
    starve the scan (docs/training.md, "RES-DDPG")."""
    max_fraction: float = 0.99
    """:attr:`Bounds.max_fraction`."""
    relabel_slots: bool = True
    """Train on minibatches whose track slots are randomly relabelled (``agents.symmetry``)."""
    reward: str = "tracking"
    """What the critic learns: ``"utility"`` (U_t) or ``"tracking"`` (−Σ w c, the utility without
    its missed-target term, which a correction of the split alone does not change: the scan
    keeps the base's time)."""

    def validate(self) -> None:
        super().validate()
        self.bounds()
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {', '.join(REWARDS)}, got {self.reward!r}")
        if self.batch_size < 1 or self.exploration_noise < 0 or self.correction_penalty < 0 or self.critic_warmup < 0:
            raise ValueError("batch_size must be positive; exploration_noise, correction_penalty, critic_warmup non-negative")

    def bounds(self) -> Bounds:
        return Bounds(self.split_bound, self.fraction_bound, self.max_fraction)


def base_rules(source: str, seeds: Sequence[int]) -> list[BankRule]:
    """The CEM-OA rule of every seed in ``seeds`` from ``source`` (see :attr:`ResidualConfig.base`)."""
    from cdrl import pretrained
    from cdrl.agents import checkpoint, seed_folders

    if source in pretrained.AGENTS:
        if pretrained.AGENTS[source].algo != CEM_OA:
            raise ValueError(f"base {source!r} is not a CEM-OA agent")
        paths = {s: pretrained.path_of(source, s) for s in pretrained.seeds_of(source)}
    else:
        paths = {s: d / "checkpoint.pt" for s, d in seed_folders(source)}
    missing = [s for s in seeds if s not in paths]
    if missing:
        raise ValueError(
            f"base {source!r} has no CEM-OA seed {', '.join(map(str, missing))} "
            f"(train it first: cdrl train --algo cem-oa --seeds ... --out runs/cem-oa, then --base runs/cem-oa)"
        )
    rules = []
    for s in seeds:
        state = checkpoint.load(paths[s])
        if state["algo"] != CEM_OA:
            raise ValueError(f"{paths[s]} is a {state['algo']} checkpoint, not a CEM-OA rule")
        rules.append(BankRule(**state["rule"]))
    return rules


class _PlainPair(nn.Module):
    """One member's freshly initialised actor and critic; the actor's last layer at zero, so the
    correction starts at exactly 0."""

    def __init__(self, d: int, n: int) -> None:
        super().__init__()
        self.actor = mlp([d, *ACTOR_HIDDEN, n + 1])
        self.critic = mlp([d + n + 1, *CRITIC_HIDDEN, 1])
        last = self.actor[-1]
        assert isinstance(last, nn.Linear)
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)


class Residual:
    """RES-DDPG for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives)."""

    algo, name, observation, action_space = ALGO, NAME, "centralized", "seconds"
    loss_names: tuple[str, ...] = ("losses/critic", "losses/actor")

    def __init__(self, config: ResidualConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = scenarios.load(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.t0 = scenario.max_tracks, scenario.revisit_interval_s
        self.scaling, self.bound = Scaling(self.n, self.t0), config.bounds()
        self.rules = base_rules(config.base, [m.base for m in members])
        d, n = feature_size(self.n), self.n
        plain = build_members(members, lambda: _PlainPair(d, n))
        self.actor = BatchedMLP((d, *ACTOR_HIDDEN, n + 1), [p.actor for p in plain])
        self.critic = BatchedMLP((d + n + 1, *CRITIC_HIDDEN, 1), [p.critic for p in plain])
        self.actor_target, self.critic_target = copy.deepcopy(self.actor), copy.deepcopy(self.critic)
        self.actor_opt, self.critic_opt = Adam([self.actor], config.actor_lr), Adam([self.critic], config.critic_lr)
        self.generators = MemberGenerators(members)
        f32 = torch.float32
        self.replay = PopulationReplay(
            self.k,
            min(config.buffer_size, config.total_steps),
            {"obs": ((d,), f32), "action": ((n + 1,), f32), "reward": ((), f32), "next_obs": ((d,), f32)},
        )
        self.updates = 0
        self.actor_starts = config.critic_warmup // config.num_envs * config.updates_per_step
        self._train_base: CemOaPolicy | None = None
        self._slot: tuple[np.ndarray, BaseSlot] | None = None  # the observation it was computed for, and it
        self._acted: tuple[BaseSlot, torch.Tensor] | None = None
        self._greedy: ResidualPolicy | None = None

    def _base(self, env: RadarVectorEnv) -> CemOaPolicy:
        if self._train_base is None:
            self._train_base = CemOaPolicy([r for r in self.rules for _ in range(self.config.num_envs)])
        return self._train_base

    def _observe(self, obs: np.ndarray, env: RadarVectorEnv) -> BaseSlot:
        # The training loop passes the previous step's next_obs as this step's obs: store() has
        # already computed its slot (the base's δ and the bank must not be read twice).
        if self._slot is not None and self._slot[0] is obs:
            return self._slot[1]
        return observe(obs, env, self._base(env), self.scaling, self.bound)

    def act(self, obs: np.ndarray, env_steps: int, env: RadarVectorEnv) -> np.ndarray:
        slot = self._observe(obs, env)
        x = torch.from_numpy(slot.features).view(self.k, -1, slot.features.shape[1])
        with torch.no_grad():
            correction = torch.tanh(self.actor(x))
        noise = self.config.exploration_noise * self.generators.normal(x.shape[1], self.n + 1)
        correction = torch.clamp(correction + noise, -1.0, 1.0)
        actions = dwells(slot, correction.reshape(-1, self.n + 1).double().numpy(), self.bound, self.t0)
        self._base(env).pay(env, actions)
        self._acted = (slot, correction)
        return actions

    def store(self, step: VectorStep) -> None:
        assert self._acted is not None, "store() follows act()"
        slot, correction = self._acted
        nxt = observe(step.next_obs, step.env, self._base(step.env), self.scaling, self.bound)
        self._slot = (step.next_obs, nxt)
        keep = torch.from_numpy(~step.infos["resets"]).view(self.k, -1)
        # The utility (or its tracking part), not the λ-priced reward: the bank keeps the budget
        # (module docs).
        key, sign = REWARDS[self.config.reward]
        reward = torch.from_numpy(self.scaling.reward(sign * step.infos[key])).view(self.k, -1)
        d = slot.features.shape[1]
        self.replay.add(
            keep,
            obs=torch.from_numpy(slot.features).view(self.k, -1, d),
            action=correction.float(),
            reward=reward,
            next_obs=torch.from_numpy(nxt.features).view(self.k, -1, d),
        )

    def update(self) -> dict[str, torch.Tensor]:
        cfg, n, gens = self.config, self.n, self.generators
        b = self.replay.sample(gens.uniform(cfg.batch_size, dtype=torch.float64))
        obs, action, reward, next_obs = b["obs"], b["action"], b["reward"], b["next_obs"]
        if cfg.relabel_slots:
            perm = gens.permutations(cfg.batch_size, n)
            obs, action, next_obs = relabel_slots(perm, (obs, (0, n, 2 * n)), (action, (0,)), (next_obs, (0, n, 2 * n)))
        with torch.no_grad():
            next_action = torch.tanh(self.actor_target(next_obs))
            target = reward + cfg.gamma * self.critic_target(torch.cat([next_obs, next_action], -1)).squeeze(-1)
        q = self.critic(torch.cat([obs, action], -1)).squeeze(-1)
        critic_loss = F.smooth_l1_loss(q, target, reduction="none").mean(dim=1)
        self.critic_opt.step(critic_loss.sum())
        soft_update(self.critic_target, self.critic, cfg.tau)
        self.updates += 1
        if self.updates <= self.actor_starts:
            return {"losses/critic": critic_loss.detach()}
        proposed = torch.tanh(self.actor(obs))
        actor_loss = -self.critic(torch.cat([obs, proposed], -1)).squeeze(-1).mean(dim=1) + cfg.correction_penalty * (
            proposed**2
        ).mean(dim=(1, 2))
        self.actor_opt.step(actor_loss.sum())
        soft_update(self.actor_target, self.actor, cfg.tau)
        return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss.detach()}

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {}

    @property
    def networks(self) -> dict[str, BatchedMLP]:
        return {
            "actor": self.actor,
            "critic": self.critic,
            "actor_target": self.actor_target,
            "critic_target": self.critic_target,
        }

    def member_state(self, k: int) -> dict[str, Any]:
        own = {"scaling": self.scaling.to_dict(), "bounds": self.bound.to_dict(), "rule": self.rules[k].to_dict()}
        return own | actor_critic_state(self, k)

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        load_actor_critic_state(self, k, state)

    def greedy(self, obs: np.ndarray, env: RadarVectorEnv) -> np.ndarray:
        # The policy reads the live actors (frozen() shares their storage) and keeps its own banks.
        if self._greedy is None:
            self._greedy = ResidualPolicy(self.actor, self.rules, self.scaling, self.bound)
        return self._greedy.act(obs, env)


def train(
    config: ResidualConfig,
    out: str | Path,
    seeds: Sequence[int] | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[Path]:
    """Trains RES-DDPG for ``seeds`` (default ``[config.seed]``; several seeds as one population,
    seed s written to ``out/seed_s/``); returns the checkpoints."""
    return run_members(lambda members: Residual(config, members), config, out, seeds, resume, progress)


def policy_from_checkpoint(state: dict[str, Any]) -> ResidualPolicy:
    """The policy of a RES-DDPG checkpoint."""
    scaling = Scaling(**state["scaling"])
    n = scaling.n
    actors = BatchedMLP((feature_size(n), *ACTOR_HIDDEN, n + 1), 1)
    load_member_networks({"actor": actors}, 0, {"actor": state["networks"]["actor"]})
    return ResidualPolicy(actors, [BankRule(**state["rule"])], scaling, Bounds(**state["bounds"]))
