"""CDRL-PQN, beyond the paper: CDRL-DQL's per-target agents and shared reward learned by PQN
(Gallici et al. 2025, "Simplifying Deep Temporal Difference Learning") instead of DQN, for a
population of K seeds at once.

What it keeps from CDRL-DQL (``agents.dqn``): one Q-network shared by every track slot's agent,
each active slot's agent picking a dwell level ε-greedily from its own observation row, the
env's dual variable λ in the shared reward, the reward scaling, the agents' cap on the slot's
tracking time and the greedy policy (a :class:`~cdrl.agents.dqn.DQNPolicy`).

What differs — PQN's three changes to DQN:

* **no replay and no target network**: the population collects ``rollout_steps`` vector steps
  from ``num_envs`` envs per member, learns from that rollout alone for ``epochs`` passes of
  ``minibatches`` minibatches, and drops it;
* **Q(λ) targets**: each agent's return mixes the one-step bootstrap with the rest of its own
  rollout, ``G_t = r_t + γ [(1 − λ) max_a Q(s_{t+1}, a) + λ G_{t+1}]``
  (:func:`q_lambda_returns`), with the Q-values of the network that collected the rollout;
* **LayerNorm** before every ReLU of the paper's 64-64 network, which is what lets PQN drop the
  target network (the paper's analysis) — RAdam, a gradient-norm bound per member and a linearly
  decaying step size, as PQN's published configurations.

Checkpoints fall between rollouts (:meth:`PQNConfig.validate` asks ``eval_every`` and
``total_steps`` to be whole rollouts), so that none holds half a rollout: a resumed run restarts
its envs from their seeds with the checkpoint's λ, as every trainer's does, and loses no
collected experience it has not learned from.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from cdrl import scenarios
from cdrl.agents.batched import BatchedLayerNormMLP, load_optimizer_member_state, optimizer_member_state
from cdrl.agents.dqn import DQNPolicy, active_rows, agent_transitions, epsilon_greedy, features, row_length
from cdrl.agents.networks import QNetwork, layer_sizes
from cdrl.agents.occupancy import LevelActions
from cdrl.agents.options import option
from cdrl.agents.population import MemberGenerators, MemberSeeds, build_members
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import VectorStep, linear_schedule, run_members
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
    from cdrl.envs.vector import RadarVectorEnv

ALGO = "pqn"
NAME = "CDRL-PQN"


@dataclass
class PQNConfig(OnPolicyConfig):
    """CDRL-PQN hyperparameters: the task's where the paper fixes them (γ, the levels, the
    network's widths), PQN's published MinAtar configuration otherwise (32-step rollouts, 2
    epochs of 32 minibatches, λ = 0.65, RAdam 5e-4 decaying to 0, gradient norm 10, ε from 1 to
    0.05 over the first tenth), but 32 envs where it has 128: the best of six one-change
    variants screened on the training scenarios (docs/training.md, "CDRL-PQN")."""

    scenario: str = "train_long"
    """Training scenario (CDRL-DQL's; never a case file)."""
    eval_scenario: str | None = "train"
    """The learning curves' held-out episodes (CDRL-DQL's)."""
    num_envs: int = 32
    """Envs per member: four times the updates per env step of PQN's 128, which scored higher
    on both training scenarios."""
    td_lambda: float = option(0.65, "λ of CDRL-PQN's Q(λ) targets (0: one-step, 1: the rollout's return)")
    """λ of the Q(λ) targets (:func:`q_lambda_returns`)."""
    epsilon: float = 0.05
    """Final exploration rate."""
    epsilon_start: float = 1.0
    """Initial exploration rate, decayed linearly to ``epsilon``."""
    exploration_fraction: float = 0.1
    """Fraction of training over which ε decays."""
    max_track_fraction: float | None = 0.95
    """The agents' cap on Σ τ / T0 per slot (CDRL-DQL's)."""

    def validate(self) -> None:
        """:meth:`OnPolicyConfig.validate`'s checks, and ``td_lambda``, ``epsilon`` and
        ``epsilon_start`` in [0, 1] (``ValueError`` naming the field otherwise)."""
        super().validate()
        if not 0.0 <= self.td_lambda <= 1.0:
            raise ValueError(f"td_lambda must lie in [0, 1], got {self.td_lambda}")
        if not 0.0 <= self.epsilon <= 1.0 or not 0.0 <= self.epsilon_start <= 1.0:
            raise ValueError(f"epsilon and epsilon_start must lie in [0, 1], got {self.epsilon}, {self.epsilon_start}")


def q_lambda_returns(
    reward: torch.Tensor, next_q: torch.Tensor, continues: torch.Tensor, gamma: float, lam: float
) -> torch.Tensor:
    """Q(λ) returns ``(..., T, R)`` of a rollout of T steps of R agents.

    ``reward[t]`` is step t's reward, ``next_q[t]`` = max_a Q(s_{t+1}, a) the bootstrap after it,
    and ``continues[t]`` whether step t + 1 is the same agent's next transition in the rollout
    (false at the last step, after a reset and where the slot's track is gone). Backwards from
    the end: ``G_t = r_t + γ [(1 − λ) q_{t+1} + λ G_{t+1}]`` where the agent continues, else
    ``r_t + γ q_{t+1}``; λ = 0 is the one-step target, λ = 1 the rollout's discounted return
    bootstrapped where it stops.
    """
    steps = reward.shape[-2]
    returns = torch.empty_like(reward)
    later = next_q[..., steps - 1, :]
    for t in range(steps - 1, -1, -1):
        bootstrap = next_q[..., t, :]
        if t < steps - 1:
            bootstrap = torch.where(continues[..., t, :], (1.0 - lam) * bootstrap + lam * later, bootstrap)
        later = reward[..., t, :] + gamma * bootstrap
        returns[..., t, :] = later
    return returns


class PQN:
    """CDRL-PQN for the population ``members`` (the :class:`~cdrl.agents.training.Algorithm`
    the training loop drives; see the module docs)."""

    algo, name, observation = ALGO, NAME, "per_target"
    loss_names: tuple[str, ...] = ("losses/q",)

    def __init__(self, config: PQNConfig, members: Sequence[MemberSeeds]) -> None:
        scenario = scenarios.load(config.scenario)
        self.config, self.k = config, len(members)
        self.n, self.levels = scenario.max_tracks, scenario.dwell_levels
        self.row = row_length(self.n, False)
        self.scaling = Scaling(self.n, scenario.revisit_interval_s)
        self.to_actions = LevelActions(scenario.revisit_interval_s, self.levels, config.max_track_fraction)
        self.action_space = self.to_actions.action_space
        plain = build_members(members, lambda: QNetwork(self.row, self.levels, layer_norm=True))
        self.q = BatchedLayerNormMLP(layer_sizes(plain[0].net), [p.net for p in plain])
        self.params = list(self.q.parameters())
        self.optimizer = torch.optim.RAdam(self.params, lr=config.lr)
        self.generators = MemberGenerators(members)
        rows, f32 = config.num_envs * self.n, torch.float32
        fields: dict[str, tuple[tuple[int, ...], torch.dtype]] = {"obs": ((rows, self.row), f32), "reward": ((rows,), f32)}
        fields |= {"level": ((rows,), torch.long), "keep": ((rows,), torch.bool)}
        self.rollout = Rollout(self.k, config.rollout_steps, fields)
        self.updates = 0  # rollouts learned from
        self._acted: tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None = None
        # The env's observation after the latest step: the state after the rollout once it is
        # full (every earlier step's next state is the next step's own, ``on_policy.following``).
        self._next_obs: np.ndarray | None = None

    def _scaled(self, obs: np.ndarray) -> torch.Tensor:
        """``(K·E, N, 2N+2)`` observations → ``(K, E·N, row)`` network inputs, one row per agent."""
        return torch.from_numpy(features(obs, None, self.scaling, False)).view(self.k, -1, self.row)

    def epsilon(self, env_steps: int) -> float:
        cfg = self.config
        return linear_schedule(cfg.epsilon_start, cfg.epsilon, cfg.exploration_fraction, env_steps / cfg.total_steps)

    def lr(self) -> float:
        """The step size of the next rollout's updates."""
        return step_size(self.config, self.updates)

    def act(self, obs: np.ndarray, env_steps: int, env: RadarVectorEnv | None = None) -> np.ndarray:
        s = self._scaled(obs)
        active = torch.from_numpy(active_rows(obs)).view(self.k, -1)
        with torch.no_grad():
            values = self.q(s)
        level = epsilon_greedy(values, active, self.generators, self.epsilon(env_steps))
        self._acted = (s, active, level)
        return self.to_actions(level.view(-1, self.n).numpy())

    def store(self, step: VectorStep) -> None:
        assert self._acted is not None, "store() follows act()"
        s, active, level = self._acted
        keep, reward = agent_transitions(active, step.infos["resets"], step.rewards, self.scaling)
        self.rollout.add(obs=s, level=level, reward=reward, keep=keep)
        self._next_obs = step.next_obs

    def update(self) -> dict[str, torch.Tensor]:
        """Learns from the rollout once it is complete (``rollout_steps`` stores); nothing before."""
        cfg, r = self.config, self.rollout.data
        if not self.rollout.full:
            return {}
        assert self._next_obs is not None
        k, t, rows = self.k, cfg.rollout_steps, r["keep"].shape[-1]
        with torch.no_grad():
            next_rows = following(r["obs"], self._scaled(self._next_obs)).view(k, t * rows, self.row)
            next_q = self.q(next_rows).max(-1).values.view(k, t, rows)
            # Step t + 1's row continues step t's agent when it is kept (a track held, no reset).
            returns = q_lambda_returns(r["reward"], next_q, continuing(r["keep"]), cfg.gamma, cfg.td_lambda).view(k, -1)
        obs, level = r["obs"].view(k, t * rows, self.row), r["level"].view(k, -1)
        keep = r["keep"].view(k, -1).to(torch.float32)
        set_step_size(self.optimizer, self.lr())
        members = torch.arange(k)[:, None]
        total = torch.zeros(k)
        for _ in range(cfg.epochs):
            for idx in minibatch_indices(self.generators, t * rows, cfg.minibatches):
                q = self.q(obs[members, idx]).gather(-1, level[members, idx].unsqueeze(-1)).squeeze(-1)
                mask = keep[members, idx]
                # Each member's mean squared error over its kept rows; their sum's gradient is
                # each member's own.
                loss = 0.5 * (mask * (q - returns[members, idx]) ** 2).sum(1) / mask.sum(1).clamp(min=1.0)
                clipped_step(self.optimizer, self.params, loss, cfg.max_grad_norm)
                total += loss.detach()
        self.rollout.clear()
        self.updates += 1
        return {"losses/q": total / (cfg.epochs * cfg.minibatches)}

    def log_extras(self, env_steps: int) -> dict[str, float]:
        return {"epsilon": self.epsilon(env_steps), "lr": self.lr()}

    def member_state(self, k: int) -> dict[str, Any]:
        return {
            "scaling": self.scaling.to_dict(),
            "levels": self.levels,
            "networks": {"q": {f"net.{key}": v for key, v in self.q.member_state_dict(k).items()}},
            "optimizers": {"q": optimizer_member_state(self.optimizer, list(self.q.named_parameters()), k)},
            "generator": self.generators.get_state(k),
            "algorithm_updates": self.updates,
        }

    def load_member_state(self, k: int, state: dict[str, Any]) -> None:
        self.q.load_member(k, {key.removeprefix("net."): v for key, v in state["networks"]["q"].items()})
        load_optimizer_member_state(self.optimizer, list(self.q.named_parameters()), k, state["optimizers"]["q"])
        self.generators.set_state(k, state["generator"])
        self.updates = int(state["algorithm_updates"])

    @torch.no_grad()
    def greedy(self, obs: np.ndarray, env: RadarVectorEnv | None = None) -> np.ndarray:
        active = torch.from_numpy(active_rows(obs)).view(self.k, -1)
        greedy = self.q(self._scaled(obs)).argmax(-1)
        return self.to_actions(torch.where(active, greedy, 0).view(-1, self.n).numpy())


def train(
    config: PQNConfig,
    out: str | Path,
    seeds: Sequence[int] | None = None,
    resume: bool = False,
    progress: bool = True,
) -> list[Path]:
    """Trains CDRL-PQN for ``seeds`` (as :func:`cdrl.agents.dqn.train`); returns the checkpoints."""
    return run_members(lambda members: PQN(config, members), config, out, seeds, resume, progress)


def policy_from_checkpoint(state: dict) -> DQNPolicy:
    """The greedy policy of the trained Q-network (with its LayerNorms), capped as trained."""
    scaling = Scaling(**state["scaling"])
    q = QNetwork(row_length(scaling.n, False), state["levels"], layer_norm=True)
    q.load_state_dict(state["networks"]["q"])
    cap = state.get("config", {}).get("max_track_fraction")
    return DQNPolicy(q, scaling, LevelActions(scaling.revisit_interval_s, state["levels"], cap), name=NAME)
