"""CDRL-SAC, beyond the paper: soft actor-critic (Haarnoja et al. 2018) in CDRL-DDPG's place,
with the same dual variable λ in the reward (a Lagrangian SAC), the same observation, the same
executed-and-capped actions and the same n-step replay; a population of K seeds at once.

What differs from CDRL-DDPG (``agents.ddpg``, whose replay, windows and penalties it keeps):

* the actor is stochastic: its last layer gives each track slot a mean μ and a log standard
  deviation, the slot's dwell fraction is ``sigmoid(u)`` with ``u ~ N(μ, σ²)`` (a squashed
  Gaussian), and it explores by sampling, not by added noise;
* two critics, each with a Polyak target, and the smaller of the two in every target and in the
  actor's loss (clipped double Q, as TD3 and SAC do);
* the objective adds the policy's entropy over the occupied slots, weighted by a temperature α
  per member that is tuned to keep that entropy at ``target_entropy`` nats per occupied slot;
* the trained policy is the mean's: ``sigmoid(μ)``, capped as CDRL-DDPG's is (``DDPGPolicy``).

The paper's authors report SAC more stable and more sample-efficient than DDPG on this problem;
issue 23 lists it as a lever (docs/training.md, "CDRL-SAC").
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cdrl.agents.batched import Adam, BatchedMLP, actor_critic_state, load_actor_critic_state
from cdrl.agents.ddpg import DDPG, DDPGConfig, DDPGPolicy
from cdrl.agents.networks import Actor, Critic, soft_update
from cdrl.agents.occupancy import executed_fractions_t
from cdrl.agents.population import MemberSeeds, build_members
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import run_members
from cdrl.envs.spaces import observation_layout

ALGO = "sac"
NAME = "CDRL-SAC"
#: The log standard deviation's range (the usual SAC bounds: σ from 0.007 to 7.4 in u).
LOG_STD_RANGE = (-5.0, 2.0)


@dataclass
class SACConfig(DDPGConfig):
    """CDRL-SAC: CDRL-DDPG's recipe (its defaults, n-step targets and scan floor included) with
    SAC's actor, twin critics and entropy temperature. ``exploration_noise`` is unused (the
    policy explores by sampling) and ``warm_start`` / ``observe_confirming`` are not offered."""

    initial_alpha: float = 0.05
    """The entropy temperature α at the start, in reward units per nat (rewards are scaled by
    ``Scaling.reward_scale``: 1e4 m² a unit)."""
    alpha_lr: float = 3e-4
    """Adam's step on log α."""
    target_entropy: float = -3.0
    """The entropy α keeps the policy at, per occupied track slot, in nats of the dwell fraction
    (about a standard deviation of 0.012 of T0 for a Gaussian); empty slots do not count. SAC's
    usual −1 per action dimension (0.09 of T0) held the policy so wide that it left a third of
    the slot to the scan (docs/training.md, "CDRL-SAC")."""

    def validate(self) -> None:
        super().validate()
        if self.warm_start is not None or self.observe_confirming:
            raise ValueError("CDRL-SAC trains from scratch on the paper's observation: no warm_start, no observe_confirming")
        if self.precision != "fp32":
            raise ValueError("CDRL-SAC builds its own networks and has no bf16 path: precision must be fp32")
        if self.device != "cpu":
            raise ValueError("CDRL-SAC builds its own networks on the CPU and has no GPU path: device must be cpu")
        if self.compile:
            raise ValueError("CDRL-SAC's update runs through autograd and has no compiled path: compile must be false")
        if not self.initial_alpha > 0.0 or not self.alpha_lr > 0.0:
            raise ValueError(f"initial_alpha and alpha_lr must be positive, got {self.initial_alpha}, {self.alpha_lr}")


def squashed_sample(out: torch.Tensor, noise: torch.Tensor, occupied: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Dwell fractions ``sigmoid(μ + σ ε)`` ``(..., N)`` and their log-density ``(...)`` summed over
    the occupied slots, from the actor's outputs ``(..., 2N)`` (μ, then log σ) and standard normal
    ``noise`` ``(..., N)``. The density is of the fractions: the Gaussian's, less
    ``log sigmoid'(u) = log a + log(1 − a)``, written with ``logsigmoid`` so that it stays finite
    where a rounds to 0 or 1. Empty slots get fraction 0 and add nothing."""
    n = out.shape[-1] // 2
    mean, log_std = out[..., :n], out[..., n:].clamp(*LOG_STD_RANGE)
    u = mean + log_std.exp() * noise
    log_normal = -0.5 * noise**2 - log_std - 0.5 * math.log(2.0 * math.pi)
    log_jacobian = torch.nn.functional.logsigmoid(u) + torch.nn.functional.logsigmoid(-u)
    mask = occupied.to(out.dtype)
    return torch.sigmoid(u) * mask, ((log_normal - log_jacobian) * mask).sum(-1)


class SAC(DDPG):
    """CDRL-SAC for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives): :class:`~cdrl.agents.ddpg.DDPG`'s replay, windows, storage and
    penalties, with the networks and the update of SAC."""

    algo, name = ALGO, NAME
    loss_names: tuple[str, ...] = ("losses/critic", "losses/actor", "alpha")
    """The losses and each member's temperature α."""

    config: SACConfig

    def __init__(self, config: SACConfig, members: Sequence[MemberSeeds]) -> None:
        super().__init__(config, members)  # its replay and windows, with the networks below
        self.name = NAME

    def _build_networks(self, members: Sequence[MemberSeeds]) -> None:
        """The actor (2N outputs), two critics and their targets (none for the actor: SAC's
        targets sample the actor itself), the optimizers and log α."""
        config, d, n = self.config, self.d, self.n
        plain = build_members(members, lambda: _SacMember(d, n))
        self.actor = BatchedMLP((d, *Actor.HIDDEN, 2 * n), [p.actor.net for p in plain])
        self.critic = BatchedMLP((d + n, *Critic.HIDDEN, 1), [p.critic.net for p in plain])
        self.critic2 = BatchedMLP((d + n, *Critic.HIDDEN, 1), [p.critic2.net for p in plain])
        self.critic_target, self.critic2_target = copy.deepcopy(self.critic), copy.deepcopy(self.critic2)
        self.actor_opt = Adam([self.actor], config.actor_lr)
        self.critic_opt = Adam([self.critic, self.critic2], config.critic_lr)
        # log α per member with its own Adam moments (a (K,) vector: one step for all members,
        # each member's gradient its own batch's).
        self.log_alpha = torch.full((self.k,), math.log(config.initial_alpha))
        self._alpha_moments = (torch.zeros(self.k), torch.zeros(self.k), torch.tensor(0.0))

    @property
    def alpha(self) -> torch.Tensor:
        return self.log_alpha.exp()

    @torch.no_grad()
    def _explore(self, s: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
        """A sample of the policy: it explores by its own spread, not by added noise."""
        fraction, _ = squashed_sample(self.actor(s), self.generators.normal(s.shape[1], self.n), occupied)
        return fraction

    def _min_q(self, first: BatchedMLP, second: BatchedMLP, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([obs, action], -1)
        return torch.minimum(first(x), second(x)).squeeze(-1)

    def update(self) -> dict[str, torch.Tensor]:
        cfg, n, gens, cost = self.config, self.n, self.generators, self.layout.weighted_cost
        if (batch := self._minibatch()) is None:
            return {}
        obs, action, reward, next_obs = batch
        alpha = self.alpha.detach().unsqueeze(-1)
        target = self.td_target(reward, next_obs, alpha)
        x = torch.cat([obs, action], -1)
        q1, q2 = self.critic(x).squeeze(-1), self.critic2(x).squeeze(-1)
        critic_loss = (self.td_loss(q1, target, reduction="none") + self.td_loss(q2, target, reduction="none")).mean(dim=1)
        self.critic_opt.step(critic_loss.sum())
        soft_update(self.critic_target, self.critic, cfg.tau)
        soft_update(self.critic2_target, self.critic2, cfg.tau)
        self.updates += 1
        if self.updates <= self.actor_starts:
            return {"losses/critic": critic_loss.detach(), "alpha": self.alpha}
        occupied = obs[..., cost] > 0
        out = self.actor(obs)
        proposed, log_prob = squashed_sample(out, gens.normal(cfg.batch_size, n), occupied)
        overshoot = torch.relu(proposed.sum(-1) - (1.0 if cfg.max_track_fraction is None else cfg.max_track_fraction))
        saturation = torch.relu(out[..., :n].abs() - cfg.saturation_limit)
        actor_loss = (
            (alpha * log_prob - self._min_q(self.critic, self.critic2, obs, proposed)).mean(dim=1)
            + cfg.budget_penalty * (overshoot**2).mean(dim=1)
            + cfg.saturation_penalty * (saturation**2).mean(dim=(1, 2))
        )
        self.actor_opt.step(actor_loss.sum())
        # α towards the target entropy: d/d log α of −α (log π + H̄ · occupied slots).
        slack = (log_prob.detach() + cfg.target_entropy * occupied.sum(-1)).mean(dim=1)
        self._alpha_step(-self.alpha * slack)
        return {"losses/critic": critic_loss.detach(), "losses/actor": actor_loss.detach(), "alpha": self.alpha}

    def _alpha_step(self, grad: torch.Tensor) -> None:
        """One Adam step on log α with gradient ``grad`` ``(K,)`` (torch's defaults, β = 0.9, 0.999)."""
        m, v, t = self._alpha_moments
        t.add_(1.0)
        m.mul_(0.9).add_(0.1 * grad)
        v.mul_(0.999).add_(0.001 * grad**2)
        step = self.config.alpha_lr * (m / (1 - 0.9**t)) / ((v / (1 - 0.999**t)).sqrt() + 1e-8)
        self.log_alpha.sub_(step)

    @torch.no_grad()
    def td_target(self, reward: torch.Tensor, next_obs: torch.Tensor, alpha: torch.Tensor | None = None) -> torch.Tensor:
        """The critics' soft target for transitions ``(K, B)``: the smaller target critic's value
        of an action the actor samples n steps on, executed as the env would, less α times its
        log-density, discounted by γ^n (transitions never end)."""
        cfg = self.config
        a = self.alpha.unsqueeze(-1) if alpha is None else alpha
        occupied = next_obs[..., self.layout.weighted_cost] > 0
        sampled, log_prob = squashed_sample(self.actor(next_obs), self.generators.normal(next_obs.shape[1], self.n), occupied)
        executed = executed_fractions_t(sampled, occupied, cfg.max_track_fraction)
        soft = self._min_q(self.critic_target, self.critic2_target, next_obs, executed) - a * log_prob
        return reward + cfg.gamma**cfg.n_step * soft

    @property
    def networks(self) -> dict[str, BatchedMLP]:
        return {
            "actor": self.actor,
            "critic": self.critic,
            "critic2": self.critic2,
            "critic_target": self.critic_target,
            "critic2_target": self.critic2_target,
        }

    def member_state(self, k: int) -> dict[str, Any]:
        state = {"scaling": self.scaling.to_dict(), **actor_critic_state(self, k)}
        state["optimizers"]["critic2"] = self.critic_opt.member_state(self.critic2, k)
        m, v, t = self._alpha_moments
        state["log_alpha"] = {"value": float(self.log_alpha[k]), "exp_avg": float(m[k]), "exp_avg_sq": float(v[k])}
        state["log_alpha"]["step"] = float(t)
        return state

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        load_actor_critic_state(self, k, state)
        self.critic_opt.load_member_state(self.critic2, k, state["optimizers"]["critic2"])
        saved, (m, v, t) = state["log_alpha"], self._alpha_moments
        self.log_alpha[k], m[k], v[k] = saved["value"], saved["exp_avg"], saved["exp_avg_sq"]
        t.fill_(saved["step"])

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: object = None) -> np.ndarray:
        # The mean's policy: the actor's first N outputs (the log standard deviations follow).
        s, occupied = self._observed(obs, env)
        return self._greedy_dwells(self.actor(s)[..., : self.n], occupied)


class _SacMember(torch.nn.Module):
    """One member's freshly initialised actor (2N outputs) and two critics (in this order)."""

    def __init__(self, d: int, n: int) -> None:
        super().__init__()
        self.actor, self.critic, self.critic2 = Actor(d, 2 * n), Critic(d, n), Critic(d, n)


def train(
    config: SACConfig,
    out: str | Path,
    seeds: Sequence[int] | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[Path]:
    """Trains CDRL-SAC for ``seeds`` (as :func:`cdrl.agents.ddpg.train`); returns the checkpoints."""
    return run_members(lambda members: SAC(config, members), config, out, seeds, resume, progress)


def policy_from_checkpoint(state: dict) -> DDPGPolicy:
    """The mean's policy, ``sigmoid(μ)``: the actor's first N outputs as a plain actor."""
    scaling = Scaling(**state["scaling"])
    n, d = scaling.n, observation_layout("centralized", scaling.n).row_len
    saved = dict(state["networks"]["actor"])  # keys "net.<layer>.weight" / ".bias"
    last = max(int(key.split(".")[1]) for key in saved)
    for key in (f"net.{last}.weight", f"net.{last}.bias"):
        saved[key] = saved[key][:n]  # the means' rows; the log standard deviations' go
    actor = Actor(d, n)
    actor.load_state_dict(saved)
    return DDPGPolicy(actor, scaling, NAME, cap=state.get("config", {}).get("max_track_fraction"))
