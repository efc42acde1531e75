"""CDRL-PPO, beyond the paper: proximal policy optimisation (Schulman et al. 2017) of one
centralized agent over many envs, with the env's dual variable λ in the reward (the Lagrangian
of CDRL-DDPG's construction, updated every slot by the env), for a population of K seeds.

What it keeps from CDRL-DDPG (``agents.ddpg``): the paper's centralized observation, the actor
network (2N+1 → 256 → 128 → N, a sigmoid to each slot's dwell fraction), the actor's scan
floor (``max_track_fraction``: executed fractions scaled down to it), and the trained policy,
``sigmoid(μ)`` capped (a :class:`~cdrl.agents.ddpg.DDPGPolicy`).

What differs: the policy is a Gaussian in the sigmoid's input, ``u ~ N(μ(s), σ²)`` with one
learned log σ per track slot, each occupied slot's fraction ``sigmoid(u)``; it learns on-policy
from rollouts of ``rollout_steps`` vector steps of ``num_envs`` envs per member — the clipped
surrogate objective on GAE(λ) advantages, a value network (2N+1 → 100 → 100 → 1) on the
discounted returns — with no replay. The ratio of two policies' densities of the same ``u`` is
that of the fractions (the sigmoid's Jacobian cancels), so the density is taken in ``u``, over
the occupied slots only. Checkpoints fall between rollouts, as CDRL-PQN's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cdrl import scenarios
from cdrl.agents.batched import BatchedMLP, load_optimizer_member_state, optimizer_member_state
from cdrl.agents.ddpg import DDPGPolicy, capped, executed_fractions_t
from cdrl.agents.networks import Actor, mlp
from cdrl.agents.on_policy import (
    OnPolicyConfig,
    Rollout,
    clipped_step,
    continuing,
    following,
    minibatch_indices,
    set_step_size,
    step_size,
)
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, build_members
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import run_members
from cdrl.envs.spaces import observation_layout

ALGO = "ppo"
NAME = "CDRL-PPO"
#: The value network's hidden widths: the paper's critic's, without the action input.
VALUE_HIDDEN = (100, 100)


@dataclass
class PPOConfig(OnPolicyConfig):
    """CDRL-PPO hyperparameters: the task's where the paper fixes them (γ, the observation, the
    actor's widths, CDRL-DDPG's training scenario and scan floor), PPO's common continuous-control
    defaults otherwise (GAE λ 0.95, clip 0.2, 10 epochs of 32 minibatches, Adam 3e-4 decaying to
    0, gradient norm 0.5, value weight 0.5, no entropy bonus, log σ starting at 0), over 64 envs
    × 64-step rollouts."""

    num_envs: int = 64
    """Envs per member."""
    rollout_steps: int = 64
    """Vector steps per rollout."""
    epochs: int = 10
    """Passes over each rollout."""
    lr: float = 3e-4
    """Adam's step size at the start (actor, value network and log σ)."""
    max_grad_norm: float = 0.5
    """Each member's gradient is scaled down to this norm when longer."""
    gae_lambda: float = option(0.95, "λ of CDRL-PPO's GAE advantages")
    """λ of the GAE advantages."""
    clip: float = 0.2
    """The surrogate's clip on the probability ratio, 1 ± this."""
    value_weight: float = 0.5
    """Weight of the value network's squared error in the loss."""
    initial_log_std: float = 0.0
    """log σ of every slot's Gaussian at the start (in the sigmoid's input)."""

    def validate(self) -> None:
        super().validate()
        if not 0.0 <= self.gae_lambda <= 1.0:
            raise ValueError(f"gae_lambda must lie in [0, 1], got {self.gae_lambda}")
        if not self.clip > 0.0 or not self.value_weight > 0.0:
            raise ValueError(f"clip and value_weight must be positive, got {self.clip}, {self.value_weight}")


def gae_advantages(
    reward: torch.Tensor, value: torch.Tensor, next_value: torch.Tensor, continues: torch.Tensor, gamma: float, lam: float
) -> torch.Tensor:
    """GAE(λ) advantages ``(..., T, E)`` of a rollout of T steps of E envs.

    ``value[t]`` is V(s_t), ``next_value[t]`` V(s_{t+1}) (the state step t leads to, a truncated
    episode's last state included), and ``continues[t]`` whether step t + 1 is the next
    transition of the same episode (false at the rollout's last step and before a reset step):
    ``A_t = δ_t + γ λ A_{t+1}`` where it continues, else ``δ_t``, with
    ``δ_t = r_t + γ V(s_{t+1}) − V(s_t)`` (the task has no terminal state: every step bootstraps).
    """
    steps = reward.shape[-2]
    delta = reward + gamma * next_value - value
    advantages = torch.empty_like(reward)
    later = torch.zeros_like(delta[..., 0, :])
    for t in range(steps - 1, -1, -1):
        later = delta[..., t, :] + gamma * lam * torch.where(continues[..., t, :], later, 0.0)
        advantages[..., t, :] = later
    return advantages


def gaussian_log_density(u: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
    """The log-density ``(...)`` of ``u`` ``(..., N)`` under N(mean, exp(log_std)²), summed over
    the occupied slots."""
    z = (u - mean) / log_std.exp()
    per_slot = -0.5 * z**2 - log_std - 0.5 * math.log(2.0 * math.pi)
    return (per_slot * occupied).sum(-1)


class PPO:
    """CDRL-PPO for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives; see the module docs)."""

    algo, name, observation, action_space = ALGO, NAME, "centralized", "seconds"
    loss_names: tuple[str, ...] = ("losses/policy", "losses/value", "std")

    def __init__(self, config: PPOConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = scenarios.load(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.t0 = scenario.max_tracks, scenario.revisit_interval_s
        self.layout = observation_layout("centralized", self.n)
        self.d = self.layout.row_len
        self.scaling = Scaling(self.n, self.t0)
        plain = build_members(members, lambda: _PlainPair(self.d, self.n))
        self.actor = BatchedMLP((self.d, *Actor.HIDDEN, self.n), [p.actor.net for p in plain])
        self.value = BatchedMLP((self.d, *VALUE_HIDDEN, 1), [p.value for p in plain])
        self.log_std = torch.nn.Parameter(torch.full((self.k, 1, self.n), float(config.initial_log_std)))
        self.params = [*self.actor.parameters(), *self.value.parameters(), self.log_std]
        self.optimizer = torch.optim.Adam(self.params, lr=config.lr)
        self.generators = MemberGenerators(members)
        e, f32 = config.num_envs, torch.float32
        fields: dict[str, tuple[tuple[int, ...], torch.dtype]] = {
            "obs": ((e, self.d), f32),
            "u": ((e, self.n), f32),
            "occupied": ((e, self.n), torch.bool),
        }
        fields |= {"log_prob": ((e,), f32), "value": ((e,), f32), "reward": ((e,), f32), "keep": ((e,), torch.bool)}
        self.rollout = Rollout(self.k, config.rollout_steps, fields)
        self.updates = 0  # rollouts learned from
        self._acted: tuple[torch.Tensor, ...] | None = None
        # The env's observation after the latest step: the state after the rollout once it is full.
        self._next_obs: np.ndarray | None = None

    def _scaled(self, obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(self.scaling.centralized(np.asarray(obs))).view(self.k, -1, self.d)

    def _occupied(self, obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.asarray(obs)[:, self.layout.weighted_cost] > 0).view(self.k, -1, self.n)

    def lr(self) -> float:
        """The step size of the next rollout's updates."""
        return step_size(self.config, self.updates)

    def act(self, obs: np.ndarray, env_steps: int, env: object = None) -> np.ndarray:
        s, occupied = self._scaled(obs), self._occupied(obs)
        with torch.no_grad():
            mean = self.actor(s)
            u = mean + self.log_std.exp() * self.generators.normal(s.shape[1], self.n)
            log_prob = gaussian_log_density(u, mean, self.log_std, occupied)
            value = self.value(s).squeeze(-1)
        self._acted = (s, u, occupied, log_prob, value)
        fraction = executed_fractions_t(torch.sigmoid(u), occupied, self.config.max_track_fraction)
        return fraction.reshape(-1, self.n).double().numpy() * self.t0

    def store(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        infos: dict[str, Any],
        env: object = None,
    ) -> None:
        assert self._acted is not None, "store() follows act()"
        s, u, occupied, log_prob, value = self._acted
        # A NEXT_STEP reset step (its action ignored) is not a transition.
        keep = torch.from_numpy(~infos["resets"]).view(self.k, -1)
        reward = torch.from_numpy(self.scaling.reward(rewards)).view(self.k, -1)
        self.rollout.add(obs=s, u=u, occupied=occupied, log_prob=log_prob, value=value, reward=reward, keep=keep)
        self._next_obs = next_obs

    def update(self) -> dict[str, torch.Tensor]:
        """Learns from the rollout once it is complete (``rollout_steps`` stores); nothing before."""
        cfg, r = self.config, self.rollout.data
        if not self.rollout.full:
            return {}
        assert self._next_obs is not None
        k, t, e = self.k, cfg.rollout_steps, cfg.num_envs
        with torch.no_grad():
            # s_{t+1} is the next step's observation (the loop acts on what the env returned,
            # a truncated episode's last state included), and after the last step the env's now.
            next_value = following(r["value"], self.value(self._scaled(self._next_obs)).squeeze(-1))
            advantages = gae_advantages(r["reward"], r["value"], next_value, continuing(r["keep"]), cfg.gamma, cfg.gae_lambda)
            returns = advantages + r["value"]
        flat = {name: v.flatten(1, 2) for name, v in r.items()}
        advantages, returns = advantages.flatten(1, 2), returns.flatten(1, 2)
        keep = flat["keep"].to(torch.float32)
        set_step_size(self.optimizer, self.lr())
        members = torch.arange(k)[:, None]
        sums = {name: torch.zeros(k) for name in ("losses/policy", "losses/value")}
        for _ in range(cfg.epochs):
            for idx in minibatch_indices(self.generators, t * e, cfg.minibatches):
                mask = keep[members, idx]
                count = mask.sum(1).clamp(min=1.0)
                adv = advantages[members, idx]
                # Each member's advantages normalised over its own minibatch's transitions.
                mean = (adv * mask).sum(1, keepdim=True) / count[:, None]
                std = (((adv - mean) ** 2 * mask).sum(1, keepdim=True) / count[:, None]).sqrt()
                adv = (adv - mean) / (std + 1e-8)
                obs = flat["obs"][members, idx]
                new_log_prob = gaussian_log_density(
                    flat["u"][members, idx], self.actor(obs), self.log_std, flat["occupied"][members, idx]
                )
                ratio = (new_log_prob - flat["log_prob"][members, idx]).exp()
                surrogate = torch.minimum(ratio * adv, ratio.clamp(1.0 - cfg.clip, 1.0 + cfg.clip) * adv)
                policy_loss = -(surrogate * mask).sum(1) / count
                value_loss = 0.5 * (((self.value(obs).squeeze(-1) - returns[members, idx]) ** 2) * mask).sum(1) / count
                loss = policy_loss + cfg.value_weight * value_loss
                clipped_step(self.optimizer, self.params, loss, cfg.max_grad_norm)
                sums["losses/policy"] += policy_loss.detach()
                sums["losses/value"] += value_loss.detach()
        self.rollout.clear()
        self.updates += 1
        per = cfg.epochs * cfg.minibatches
        return {name: v / per for name, v in sums.items()} | {"std": self.log_std.detach().exp().mean(dim=(1, 2))}

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {"lr": self.lr()}

    def _named_parameters(self) -> list[tuple[str, torch.Tensor]]:
        """Every trained parameter by name, in :attr:`params` order (the optimizer's moments)."""
        named: list[tuple[str, torch.Tensor]] = [(f"actor.{n}", p) for n, p in self.actor.named_parameters()]
        return named + [(f"value.{n}", p) for n, p in self.value.named_parameters()] + [("log_std", self.log_std)]

    def member_state(self, k: int) -> dict[str, Any]:
        return {
            "scaling": self.scaling.to_dict(),
            "networks": {
                "actor": {f"net.{key}": v for key, v in self.actor.member_state_dict(k).items()},
                "value": self.value.member_state_dict(k),
            },
            "log_std": self.log_std.detach()[k, 0].clone(),
            "optimizers": {"all": optimizer_member_state(self.optimizer, self._named_parameters(), k)},
            "generator": self.generators.get_state(k),
            "algorithm_updates": self.updates,
        }

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        self.actor.load_member(k, {key.removeprefix("net."): v for key, v in state["networks"]["actor"].items()})
        self.value.load_member(k, state["networks"]["value"])
        with torch.no_grad():
            self.log_std[k, 0].copy_(state["log_std"])
        load_optimizer_member_state(self.optimizer, self._named_parameters(), k, state["optimizers"]["all"])
        self.generators.set_state(k, state["generator"])
        self.updates = int(state["algorithm_updates"])

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: object = None) -> np.ndarray:
        fractions = torch.sigmoid(self.actor(self._scaled(obs))).reshape(-1, self.n)
        return capped(fractions, obs, self.config.max_track_fraction).double().numpy() * self.t0


class _PlainPair(torch.nn.Module):
    """One member's freshly initialised actor and value network (initialised in this order)."""

    def __init__(self, d: int, n: int) -> None:
        super().__init__()
        self.actor, self.value = Actor(d, n), mlp([d, *VALUE_HIDDEN, 1])


def train(
    config: PPOConfig,
    out: str | Path,
    seeds: Sequence[int] | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[Path]:
    """Trains CDRL-PPO for ``seeds`` (as :func:`cdrl.agents.ddpg.train`); returns the checkpoints."""
    return run_members(lambda members: PPO(config, members), config, out, seeds, resume, progress)


def policy_from_checkpoint(state: dict) -> DDPGPolicy:
    """The mean's policy, ``sigmoid(μ)``, capped as trained."""
    scaling = Scaling(**state["scaling"])
    actor = Actor(observation_layout("centralized", scaling.n).row_len, scaling.n)
    actor.load_state_dict(state["networks"]["actor"])
    return DDPGPolicy(actor, scaling, NAME, cap=state.get("config", {}).get("max_track_fraction"))
