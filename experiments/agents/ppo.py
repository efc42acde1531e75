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

**CDRL-PPO+B** (``bank=True``) acts on two things the radar knows beyond the paper's
observation, the two signals CEM-OA's rule uses (:mod:`cdrl.agents.cem_oa`):

* a budget bank (:class:`~cdrl.agents.bank.BudgetBank`): a slot may track with up to
  ``min(max_track_fraction, Θmax + bank)`` of T0, so the budget empty and frugal slots left is
  spent later, and the episode's mean budget stays ≤ Θmax by construction. While the radar
  confirms a detection, the slot tracks with at most Θmax, as CEM-OA's does: spending the bank
  then starves the confirmation (docs/training.md, "CDRL-PPO+B"). The bank replaces λ
  in the observation, and the agent learns from the utility, not the λ-priced reward: the
  constraint is held by the bank, and the env's λ, updated from each slot alone, would price
  every slot that spends the surplus;
* the confirmation signal (``ddpg.features``): 1 while the radar holds a tentative initiation
  buffer, a detection it is still confirming.

A learned price of missed targets (``miss_multiplier_step > 0``, either learner) holds N_miss at
OA's level, goal 4's constraint: the reward is ``r − μ N_miss``, with one μ per member updated
after each rollout, ``μ ← max(0, μ + step · (N̄_miss − N_miss^OA))``, where N̄_miss is the
rollout's mean and N_miss^OA OA's on episodes of the training scenario that training never
uses (:func:`oa_n_miss`). Without it an agent that sees when a detection is about to become a
track can learn to leave it unconfirmed (docs/findings.md, finding 5).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from cdrl import scenarios
from cdrl.agents.bank import BudgetBank
from cdrl.agents.batched import BatchedMLP, load_optimizer_member_state, optimizer_member_state
from cdrl.agents.ddpg import DDPGPolicy, features
from cdrl.agents.networks import Actor, layer_sizes, mlp
from cdrl.agents.occupancy import capped, executed_fractions_t
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, build_members
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import VectorStep, run_members
from cdrl.baselines import baseline
from cdrl.envs.spaces import observation_layout
from cdrl.envs.vector import RadarVectorEnv
from cdrl.rollouts.loop import MetricSums, run
from experiments.agents.on_policy import (
    OnPolicyConfig,
    Rollout,
    clipped_step,
    continuing,
    following,
    minibatch_indices,
    set_step_size,
    step_size,
)

if TYPE_CHECKING:
    from cdrl._core import Scenario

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

    eval_scenario: str | None = "train"
    """The learning curves' held-out episodes: ``train``'s, whatever the training scenario (500
    slots of ``train_long`` from an empty sky rarely hold a confirmed track)."""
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
    bank: bool = option(
        False,
        "observe a budget bank and the confirmation signal, and spend the bank above Θmax up to "
        "--max-track-fraction (CDRL-PPO+B, beyond the paper)",
    )
    """CDRL-PPO+B (see the module docs): the bank and the confirmation signal in the
    observation, each slot's tracking fraction up to ``min(max_track_fraction, Θmax + bank)``,
    the utility as the reward."""

    miss_multiplier_step: float = option(
        0.0,
        "step of a learned price of missed targets that holds N_miss at OA's on the training scenario "
        "(utility per missed target-slot, per unit of excess N_miss; 0: none; beyond the paper)",
    )
    """Step of μ, the learned price of a missed target-slot (see the module docs); 0: none."""

    def validate(self) -> None:
        super().validate()
        if not (math.isfinite(self.miss_multiplier_step) and self.miss_multiplier_step >= 0.0):
            raise ValueError(f"miss_multiplier_step must be a finite number ≥ 0, got {self.miss_multiplier_step}")
        if self.bank:
            limit = scenarios.load(self.scenario).budget_limit
            if self.max_track_fraction is None or self.max_track_fraction <= limit:
                raise ValueError(
                    f"bank spends the budget above Θmax = {limit:g} up to max_track_fraction, which must lie "
                    f"above it (e.g. 0.97), got {self.max_track_fraction}"
                )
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


def display_name(bank: bool) -> str:
    """CDRL-PPO, or CDRL-PPO+B with the bank."""
    return f"{NAME}+B" if bank else NAME


def oa_n_miss(scenario: Scenario, envs: int, seed: int) -> float:
    """OA's mean N_miss per slot (missed target-slots) over ``envs`` whole episodes of
    ``scenario`` on streams ``(seed, j)``: the level a learned miss price holds an agent to."""
    env = RadarVectorEnv(envs, scenario, infos=("n_miss",))
    obs, _ = env.reset(seed=seed)
    sums = MetricSums(envs, metrics=("n_miss",))
    run(baseline("oa").act, env, obs, scenario.episode_slots, observers=(sums,))
    return float(np.mean(sums.means()["n_miss"]))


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
        self.d = self.layout.row_len + int(config.bank)
        self.scaling = Scaling(self.n, self.t0)
        self.name = display_name(config.bank)
        # The bank of the training envs, and that of the greedy policy's held-out envs.
        self._banks = {"train": BudgetBank(), "greedy": BudgetBank()}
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
        fields |= {"n_miss": ((e,), f32)}
        self.rollout = Rollout(self.k, config.rollout_steps, fields)
        self.updates = 0  # rollouts learned from
        # The learned price of a missed target-slot, one per member, and the level it holds.
        self.miss_multiplier = torch.zeros(self.k, dtype=torch.float64)
        self.miss_target = math.nan
        if config.miss_multiplier_step > 0:
            self.miss_target = oa_n_miss(scenario, config.num_envs, config.eval_seed)
            self.loss_names = (*PPO.loss_names, "miss_multiplier")
        self._acted: tuple[torch.Tensor, ...] | None = None
        # The env's observation after the latest step: the state after the rollout once it is full.
        self._next_obs: np.ndarray | None = None
        self._next_env: RadarVectorEnv | None = None

    def _scaled(self, obs: np.ndarray, env: RadarVectorEnv | None = None, bank: BudgetBank | None = None) -> torch.Tensor:
        """The networks' input, ``(K, E, d)``; with the bank, ``bank`` opened at ``env``'s slot."""
        if not self.config.bank:
            return torch.from_numpy(self.scaling.centralized(np.asarray(obs))).view(self.k, -1, self.d)
        assert env is not None and bank is not None, "CDRL-PPO+B observes the env's bank"
        return torch.from_numpy(banked_features(obs, env, bank, self.scaling)).view(self.k, -1, self.d)

    def _cap(self, env: RadarVectorEnv | None, bank: BudgetBank | None) -> float | torch.Tensor | None:
        """The most each env's slot tracks with: the scan floor, or with the bank its limit
        ``(K, E, 1)`` (after :meth:`_scaled` opened it)."""
        if not self.config.bank:
            return self.config.max_track_fraction
        assert env is not None and bank is not None and self.config.max_track_fraction is not None
        return torch.from_numpy(bank_limits(env, bank, self.config.max_track_fraction)).view(self.k, -1, 1)

    def _dwells(self, fraction: torch.Tensor, env: RadarVectorEnv | None, bank: BudgetBank | None) -> np.ndarray:
        """The slot's dwells (s) for the executed ``fraction`` ``(K, E, N)``, paid into the bank."""
        dwells = fraction.reshape(-1, self.n).double().numpy() * self.t0
        if self.config.bank:
            assert env is not None and bank is not None
            bank.pay(env, dwells)
        return dwells

    def _occupied(self, obs: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(np.asarray(obs)[:, self.layout.weighted_cost] > 0).view(self.k, -1, self.n)

    def lr(self) -> float:
        """The step size of the next rollout's updates."""
        return step_size(self.config, self.updates)

    def act(self, obs: np.ndarray, env_steps: int, env: RadarVectorEnv | None = None) -> np.ndarray:
        bank = self._banks["train"]
        s, occupied = self._scaled(obs, env, bank), self._occupied(obs)
        with torch.no_grad():
            mean = self.actor(s)
            u = mean + self.log_std.exp() * self.generators.normal(s.shape[1], self.n)
            log_prob = gaussian_log_density(u, mean, self.log_std, occupied)
            value = self.value(s).squeeze(-1)
        self._acted = (s, u, occupied, log_prob, value)
        fraction = executed_fractions_t(torch.sigmoid(u), occupied, self._cap(env, bank))
        return self._dwells(fraction, env, bank)

    def store(self, step: VectorStep) -> None:
        assert self._acted is not None, "store() follows act()"
        s, u, occupied, log_prob, value = self._acted
        # A NEXT_STEP reset step (its action ignored) is not a transition.
        keep = torch.from_numpy(~step.infos["resets"]).view(self.k, -1)
        # CDRL-PPO+B learns from the utility: its bank holds the constraint (module docs).
        earned = np.asarray(step.infos["utility"] if self.config.bank else step.rewards, np.float64).reshape(self.k, -1)
        n_miss = np.asarray(step.infos["n_miss"], np.float64).reshape(self.k, -1)
        if self.config.miss_multiplier_step > 0:
            earned = earned - self.miss_multiplier.numpy()[:, None] * n_miss
        reward, missed = torch.from_numpy(self.scaling.reward(earned)), torch.from_numpy(n_miss)
        self.rollout.add(obs=s, u=u, occupied=occupied, log_prob=log_prob, value=value, reward=reward, keep=keep, n_miss=missed)
        self._next_obs = step.next_obs
        self._next_env = step.env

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
            last = self._scaled(self._next_obs, self._next_env, self._banks["train"])
            next_value = following(r["value"], self.value(last).squeeze(-1))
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
        per = cfg.epochs * cfg.minibatches
        out = {name: v / per for name, v in sums.items()} | {"std": self.log_std.detach().exp().mean(dim=(1, 2))}
        if cfg.miss_multiplier_step > 0:
            # Each member's μ from its own rollout's mean N_miss over its transitions.
            kept = r["keep"].double()
            mean = (r["n_miss"].double() * kept).sum((1, 2)) / kept.sum((1, 2)).clamp(min=1.0)
            self.miss_multiplier = (self.miss_multiplier + cfg.miss_multiplier_step * (mean - self.miss_target)).clamp(min=0.0)
            out["miss_multiplier"] = self.miss_multiplier.clone()
        self.rollout.clear()
        self.updates += 1
        return out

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
            "miss_multiplier": float(self.miss_multiplier[k]),
        }

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        self.actor.load_member(k, {key.removeprefix("net."): v for key, v in state["networks"]["actor"].items()})
        self.value.load_member(k, state["networks"]["value"])
        with torch.no_grad():
            self.log_std[k, 0].copy_(state["log_std"])
        load_optimizer_member_state(self.optimizer, self._named_parameters(), k, state["optimizers"]["all"])
        self.generators.set_state(k, state["generator"])
        self.updates = int(state["algorithm_updates"])
        self.miss_multiplier[k] = float(state.get("miss_multiplier", 0.0))

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        bank = self._banks["greedy"]
        fractions = torch.sigmoid(self.actor(self._scaled(obs, env, bank)))
        if not self.config.bank:  # without a scan floor the env scales a sum above 1 itself
            return capped(fractions.reshape(-1, self.n), obs, self.config.max_track_fraction).double().numpy() * self.t0
        return self._dwells(executed_fractions_t(fractions, self._occupied(obs), self._cap(env, bank)), env, bank)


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


def banked_features(obs: np.ndarray, env: RadarVectorEnv, bank: BudgetBank, scaling: Scaling) -> np.ndarray:
    """CDRL-PPO+B's input ``(num_envs, 2N+2)``: the scaled observation with the bank (opened at
    ``env``'s slot) in λ's place, and the confirmation signal (``ddpg.features``)."""
    out = features(obs, env, scaling, confirming=True)
    bank.open(env)
    out[:, observation_layout("centralized", scaling.n).multiplier] = bank.feature()
    return out


def bank_limits(env: RadarVectorEnv, bank: BudgetBank, cap: float) -> np.ndarray:
    """The most each env's next slot may track with (fraction of T0): ``min(cap, Θmax + bank)``,
    Θmax while the radar confirms a detection."""
    return bank.limits(env, cap, while_confirming=1.0)


class BankedPolicy:
    """CDRL-PPO+B's trained policy: ``sigmoid(μ)`` of its observation, each env's slot scaled
    down to its bank's limit, the slot paid into the bank. It keeps each env's bank between calls
    (:class:`~cdrl.agents.bank.BudgetBank`), so one instance serves episodes in sequence."""

    observation = "centralized"

    def __init__(self, actor: Actor, scaling: Scaling, cap: float, name: str = display_name(True)) -> None:
        self.name = name
        self.actor = actor.eval()
        self.scaling = scaling
        self.max_tracks = scaling.n
        self.cap = cap
        self._bank = BudgetBank()
        # The sigmoid's inputs for a batch of inputs: one actor's, or a stack's (``stacked``).
        self._preactivations: Callable[[torch.Tensor], torch.Tensor] = self.actor.net

    @classmethod
    def stacked(cls, members: list[BankedPolicy], envs_each: int) -> BankedPolicy | None:
        """The members' actors as one batched network, member k on envs ``[k·E, (k + 1)·E)``
        (:func:`cdrl.policies.stack`); ``None`` unless they share the scaling, the cap and the
        layer sizes."""
        sizes = {layer_sizes(m.actor.net) for m in members}
        if len({(m.scaling, m.cap) for m in members}) != 1 or len(sizes) != 1:
            return None
        forward, k = BatchedMLP(sizes.pop(), [m.actor.net for m in members]).eval().frozen(), len(members)
        first = members[0]
        policy = cls(first.actor, first.scaling, first.cap, f"{first.name} (stacked)")
        policy._preactivations = lambda s: forward(s.view(k, envs_each, -1)).reshape(k * envs_each, -1)
        return policy

    @property
    def bank(self) -> np.ndarray | None:
        """Each env's bank (fractions of T0), or ``None`` before the first slot."""
        return self._bank.saved

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        if env is None:
            raise ValueError(f"{self.name} observes the radar's bank and buffers: it needs the env it acts in")
        s = torch.from_numpy(banked_features(observations, env, self._bank, self.scaling))
        limit = torch.from_numpy(bank_limits(env, self._bank, self.cap))[:, None]
        # In float64, as DDPGPolicy's cap: a float32 sum scaled to the limit lands above it.
        fractions = capped(torch.sigmoid(self._preactivations(s)).double(), observations, limit)
        dwells = fractions.numpy() * self.scaling.revisit_interval_s
        self._bank.pay(env, dwells)
        return dwells


def policy_from_checkpoint(state: dict) -> DDPGPolicy | BankedPolicy:
    """The mean's policy, ``sigmoid(μ)``, capped as trained (with the bank: a :class:`BankedPolicy`)."""
    scaling = Scaling(**state["scaling"])
    config = state.get("config", {})
    bank = bool(config.get("bank", False))
    actor = Actor(observation_layout("centralized", scaling.n).row_len + int(bank), scaling.n)
    actor.load_state_dict(state["networks"]["actor"])
    if bank:
        return BankedPolicy(actor, scaling, float(config["max_track_fraction"]))
    return DDPGPolicy(actor, scaling, NAME, cap=config.get("max_track_fraction"))
