"""CDRL-DQL: one DQN shared by all per-target agents, with the env's dual variable λ in the
shared reward (paper, "Constrained Deep Reinforcement Learning Framework with Deep
Q-learning").

The loop, top to bottom: each active track slot's agent picks a dwell level ε-greedily from
the shared network's Q-values for its own observation row; every env steps with all levels;
one transition per active agent per slot (its row, its level, the shared reward, its next row)
goes to the replay buffer; ``updates_per_step`` gradient updates of the DQN on the TD target of
the target network follow, which is copied from the DQN every ``target_update_every`` updates.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from cdrl import scenarios
from cdrl.agents import checkpoint
from cdrl.agents.buffers import ReplayBuffer
from cdrl.agents.logging import RunLogger
from cdrl.agents.networks import QNetwork, soft_update
from cdrl.agents.scaling import Scaling
from cdrl.agents.symmetry import relabel_slots
from cdrl.agents.training import RunningStats, TrainConfig, held_out_evaluation, linear_schedule, seed_everything
from cdrl.envs.vector import RadarVectorEnv


@dataclass
class DQNConfig(TrainConfig):
    """CDRL-DQL hyperparameters; defaults are the paper's where it gives them."""

    updates_per_step: int = 4
    """Gradient updates per vector step."""
    batch_size: int = 32
    """Minibatch size (paper: 32)."""
    lr: float = 1e-4
    """Learning rate, Adam (paper: 0.0001)."""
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


def active_rows(obs: np.ndarray) -> np.ndarray:
    """Which per-target rows belong to a confirmed track: their own cost entry is positive."""
    return obs[..., 0] > 0


class DQNPolicy:
    """The trained DQN as a policy: each active slot's greedy dwell level, 0 for empty slots."""

    name = "CDRL-DQL"
    observation = "per_target"

    def __init__(self, q: QNetwork, scaling: Scaling) -> None:
        self.q = q.eval()
        self.scaling = scaling

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        obs = np.asarray(observations)
        levels = self.q(torch.as_tensor(self.scaling.per_target(obs))).argmax(-1).numpy()
        return np.where(active_rows(obs), levels, 0).astype(np.int64)


def train(config: DQNConfig, out: str | Path, resume: str | Path | None = None, progress: bool = True) -> Path:
    """Trains CDRL-DQL; writes ``out/checkpoint.pt`` and ``out/log.csv``; returns the checkpoint."""
    out = Path(out)
    rng = seed_everything(config.seed)
    torch.set_num_threads(1)
    scenario = scenarios.load(config.scenario)
    n, levels = scenario.max_tracks, scenario.dwell_levels
    row = 2 * n + 2
    scaling = Scaling(n, scenario.revisit_interval_s)
    q, q_target = QNetwork(row, levels), QNetwork(row, levels)
    q_target.load_state_dict(q.state_dict())
    optimizer = torch.optim.Adam(q.parameters(), lr=config.lr)
    env_steps, updates, wall = 0, 0, 0.0
    env = RadarVectorEnv(config.num_envs, scenario, seed=config.seed, observation="per_target")
    obs, _ = env.reset(seed=config.seed)
    if resume is not None:
        state = checkpoint.load(resume)
        q.load_state_dict(state["networks"]["q"])
        q_target.load_state_dict(state["networks"]["q_target"])
        optimizer.load_state_dict(state["optimizers"]["q"])
        env_steps, updates, wall = state["env_steps"], state["updates"], state["wall_s"]
        env.set_lagrange_multipliers(np.resize(state["lagrange_multipliers"], config.num_envs))
        obs[:, :, -1] = env.lagrange_multipliers[:, None]
    buffer = ReplayBuffer(min(config.buffer_size, config.total_steps * n), (row,), (), np.int64)
    logger = RunLogger(out, config.tensorboard)
    stats = RunningStats()
    started = time.perf_counter() - wall
    next_eval = (env_steps // config.eval_every + 1) * config.eval_every
    path = out / "checkpoint.pt"
    bar = tqdm(total=config.total_steps, initial=env_steps, unit="step", desc="CDRL-DQL", disable=not progress)
    while env_steps < config.total_steps:
        # 1. Act: every agent (track slot) ε-greedily on the shared DQN; empty slots dwell 0.
        s = scaling.per_target(obs)
        active = active_rows(obs)
        epsilon = linear_schedule(
            config.epsilon_start, config.epsilon, config.exploration_fraction, env_steps / config.total_steps
        )
        with torch.inference_mode():
            greedy = q(torch.as_tensor(s)).argmax(-1).numpy()
        explore = rng.random(greedy.shape) < epsilon
        action = np.where(explore, rng.integers(0, levels, greedy.shape), greedy)
        action = np.where(active, action, 0).astype(np.int64)
        # 2. Step every env with all agents' levels; λ moves inside each env.
        next_obs, rewards, terminations, _truncations, infos = env.step(action)
        # 3. One transition per active agent, with the shared reward (not across a reset step).
        keep = active & ~infos["resets"][:, None]
        e_idx, k_idx = np.nonzero(keep)
        r = scaling.reward(rewards)
        buffer.add(
            s[e_idx, k_idx], action[e_idx, k_idx], r[e_idx], scaling.per_target(next_obs)[e_idx, k_idx], terminations[e_idx]
        )
        obs = next_obs
        env_steps += config.num_envs
        stats.add(infos)
        bar.update(config.num_envs)
        # 4. Learn: TD target from the target network; copy it every target_update_every updates.
        if env_steps >= config.learning_starts and len(buffer) >= config.batch_size:
            for _ in range(config.updates_per_step):
                o, a, r, o2, d = buffer.sample(config.batch_size, rng)
                if config.relabel_slots:
                    o, o2 = relabel_slots(rng, n, (o, (1, n + 1)), (o2, (1, n + 1)))
                b_obs, b_act, b_rew, b_next, b_done = (torch.as_tensor(x) for x in (o, a, r, o2, d))
                with torch.no_grad():
                    if config.double_q:
                        next_q = q_target(b_next).gather(1, q(b_next).argmax(-1, keepdim=True)).squeeze(1)
                    else:
                        next_q = q_target(b_next).max(-1).values
                    target = b_rew + config.gamma * (1.0 - b_done) * next_q
                q_taken = q(b_obs).gather(1, b_act.unsqueeze(1)).squeeze(1)
                loss = torch.nn.functional.smooth_l1_loss(q_taken, target)
                optimizer.zero_grad()
                loss.backward()
                optimizer.step()
                updates += 1
                if updates % config.target_update_every == 0:
                    soft_update(q_target, q, 1.0)
        # 5. Log, evaluate on held-out seeds, checkpoint.
        if env_steps >= next_eval or env_steps >= config.total_steps:
            next_eval += config.eval_every
            log_row = {
                "env_steps": env_steps,
                "updates": updates,
                "wall_s": time.perf_counter() - started,
                "epsilon": epsilon,
                **stats.means(),
            }
            log_row |= held_out_evaluation(
                DQNPolicy(q, scaling), config.scenario, config.eval_episodes, config.eval_slots, config.eval_seed
            )
            q.train()
            logger.log(log_row)
            bar.set_postfix(
                utility=f"{log_row['train_utility']:.3g}",
                lam=f"{log_row['train_lagrange_multiplier']:.3g}",
                budget=f"{log_row['train_budget_fraction']:.3f}",
            )
            checkpoint.save(
                path,
                {
                    "algo": "dqn",
                    "config": asdict(config),
                    "scaling": scaling.to_dict(),
                    "networks": {"q": q.state_dict(), "q_target": q_target.state_dict()},
                    "optimizers": {"q": optimizer.state_dict()},
                    "env_steps": env_steps,
                    "updates": updates,
                    "wall_s": time.perf_counter() - started,
                    "lagrange_multipliers": env.lagrange_multipliers.tolist(),
                    "levels": levels,
                },
            )
    bar.close()
    logger.close()
    return path


def policy_from_checkpoint(state: dict) -> DQNPolicy:
    scaling = Scaling(**state["scaling"])
    q = QNetwork(2 * scaling.n + 2, state["levels"])
    q.load_state_dict(state["networks"]["q"])
    return DQNPolicy(q, scaling)
