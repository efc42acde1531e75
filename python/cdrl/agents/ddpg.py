"""CDRL-DDPG: one centralized DDPG agent whose reward carries the env's dual variable λ
(paper, "Constrained Deep Reinforcement Learning Framework with DDPG").

The loop, top to bottom: act with the actor plus Gaussian exploration noise, step every env,
store the valid transitions, and every vector step make ``updates_per_step`` gradient updates
of the critic (TD target with the target networks) and the actor (deterministic policy
gradient), each followed by a Polyak update of the target networks. λ is updated inside every
env from the executed dwells (MODEL.md §6), so the networks and λ learn together.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import cast

import numpy as np
import torch
from tqdm import tqdm

from cdrl import scenarios
from cdrl.agents import checkpoint
from cdrl.agents.buffers import ReplayBuffer
from cdrl.agents.logging import RunLogger
from cdrl.agents.networks import Actor, Critic, soft_update
from cdrl.agents.scaling import Scaling
from cdrl.agents.symmetry import relabel_slots
from cdrl.agents.training import RunningStats, TrainConfig, held_out_evaluation, seed_everything
from cdrl.envs.vector import RadarVectorEnv


@dataclass
class DDPGConfig(TrainConfig):
    """CDRL-DDPG hyperparameters; defaults are the paper's where it gives them. The first
    ``learning_starts`` env steps act at random, uniformly over the splits of T0 between the
    occupied slots and the scan."""

    batch_size: int = 128
    """Minibatch size (paper: 128)."""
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


class DDPGPolicy:
    """The trained actor as a policy: dwell = actor(scaled observation) · T0."""

    name = "CDRL-DDPG"
    observation = "ddpg"

    def __init__(self, actor: Actor, scaling: Scaling) -> None:
        self.actor = actor.eval()
        self.scaling = scaling

    @torch.inference_mode()
    def act(self, observations: np.ndarray, env: object = None) -> np.ndarray:
        s = torch.as_tensor(self.scaling.ddpg(np.asarray(observations)))
        return self.actor(s).numpy().astype(np.float64) * self.scaling.revisit_interval_s


def random_splits(rng: np.random.Generator, occupied: np.ndarray) -> np.ndarray:
    """Dwell fractions uniform on the simplex of (occupied slots, scan): empty slots get 0 and
    every radar spends at most T0, so the warm-up does not drive λ up for nothing."""
    e = rng.exponential(size=(occupied.shape[0], occupied.shape[1] + 1))
    e[:, :-1] *= occupied
    return (e[:, :-1] / e.sum(axis=1, keepdims=True)).astype(np.float32)


def executed_fractions_t(fraction: torch.Tensor, occupied: torch.Tensor) -> torch.Tensor:
    """What the env executes (MODEL.md §6): empty slots 0, scaled down to sum 1 when above.
    In torch, for the target actor's proposals; :func:`executed_fractions` for numpy."""
    f = fraction * occupied
    return f / torch.clamp(f.sum(-1, keepdim=True), min=1.0)


def executed_fractions(fraction: np.ndarray, occupied: np.ndarray) -> np.ndarray:
    """:func:`executed_fractions_t` on numpy arrays, as float32 for the replay buffer."""
    f = executed_fractions_t(torch.from_numpy(np.asarray(fraction)), torch.from_numpy(np.asarray(occupied)))
    return f.numpy().astype(np.float32)


def build(obs_dim: int, n: int) -> dict[str, torch.nn.Module]:
    actor, critic = Actor(obs_dim, n), Critic(obs_dim, n)
    actor_target, critic_target = Actor(obs_dim, n), Critic(obs_dim, n)
    actor_target.load_state_dict(actor.state_dict())
    critic_target.load_state_dict(critic.state_dict())
    return {"actor": actor, "critic": critic, "actor_target": actor_target, "critic_target": critic_target}


def train(config: DDPGConfig, out: str | Path, resume: str | Path | None = None, progress: bool = True) -> Path:
    """Trains CDRL-DDPG; writes ``out/checkpoint.pt`` and ``out/log.csv``; returns the checkpoint."""
    out = Path(out)
    rng = seed_everything(config.seed)
    torch.set_num_threads(1)  # small networks: one thread beats contention with the env's workers
    scenario = scenarios.load(config.scenario)
    n, t0 = scenario.max_tracks, scenario.revisit_interval_s
    obs_dim = 2 * n + 1
    scaling = Scaling(n, t0)
    nets = build(obs_dim, n)
    actor = cast(Actor, nets["actor"])
    actor_opt = torch.optim.Adam(nets["actor"].parameters(), lr=config.actor_lr)
    critic_opt = torch.optim.Adam(nets["critic"].parameters(), lr=config.critic_lr)
    env_steps, updates, wall = 0, 0, 0.0
    env = RadarVectorEnv(config.num_envs, scenario, seed=config.seed)
    obs, _ = env.reset(seed=config.seed)
    if resume is not None:
        state = checkpoint.load(resume)
        for name, net in nets.items():
            net.load_state_dict(state["networks"][name])
        actor_opt.load_state_dict(state["optimizers"]["actor"])
        critic_opt.load_state_dict(state["optimizers"]["critic"])
        env_steps, updates, wall = state["env_steps"], state["updates"], state["wall_s"]
        env.set_lagrange_multipliers(np.resize(state["lagrange_multipliers"], config.num_envs))
        obs[:, -1] = env.lagrange_multipliers
    buffer = ReplayBuffer(min(config.buffer_size, config.total_steps), (obs_dim,), (n,))
    td_loss = torch.nn.functional.smooth_l1_loss if config.huber_loss else torch.nn.functional.mse_loss
    logger = RunLogger(out, config.tensorboard)
    stats = RunningStats()
    started = time.perf_counter() - wall
    next_eval = (env_steps // config.eval_every + 1) * config.eval_every
    path = out / "checkpoint.pt"
    bar = tqdm(total=config.total_steps, initial=env_steps, unit="step", desc="CDRL-DDPG", disable=not progress)
    while env_steps < config.total_steps:
        # 1. Act: random splits at first, then the actor plus Gaussian exploration noise.
        s = scaling.ddpg(obs)
        occupied = obs[:, :n] > 0
        if env_steps < config.learning_starts:
            fraction = random_splits(rng, occupied)
        else:
            with torch.inference_mode():
                fraction = nets["actor"](torch.as_tensor(s)).numpy()
            fraction = np.clip(fraction + rng.normal(0.0, config.exploration_noise, fraction.shape), 0.0, 1.0)
        # 2. Step every env; λ moves inside each env.
        next_obs, rewards, terminations, _truncations, infos = env.step(fraction.astype(np.float64) * t0)
        # 3. Store the transitions with the executed fractions; a NEXT_STEP reset step (its
        #    action ignored) is not one.
        valid = ~infos["resets"]
        executed = executed_fractions(fraction, occupied)
        buffer.add(s[valid], executed[valid], scaling.reward(rewards)[valid], scaling.ddpg(next_obs)[valid], terminations[valid])
        obs = next_obs
        env_steps += config.num_envs
        stats.add(infos)
        bar.update(config.num_envs)
        # 4. Learn: critic to the TD target, actor up the critic's gradient, targets by Polyak.
        if env_steps >= config.learning_starts:
            for _ in range(config.updates_per_step):
                o, a, r, o2, d = buffer.sample(config.batch_size, rng)
                if config.relabel_slots:
                    o, a, o2 = relabel_slots(rng, n, (o, (0, n)), (a, (0,)), (o2, (0, n)))
                b_obs, b_act, b_rew, b_next, b_done = (torch.as_tensor(x) for x in (o, a, r, o2, d))
                with torch.no_grad():
                    next_action = executed_fractions_t(nets["actor_target"](b_next), b_next[:, :n] > 0)
                    target_q = b_rew + config.gamma * (1.0 - b_done) * nets["critic_target"](b_next, next_action)
                critic_loss = td_loss(nets["critic"](b_obs, b_act), target_q)
                critic_opt.zero_grad()
                critic_loss.backward()
                critic_opt.step()
                z = actor.preactivations(b_obs)
                proposed = torch.sigmoid(z) * (b_obs[:, :n] > 0)
                overshoot = torch.relu(proposed.sum(-1) - 1.0)
                saturation = torch.relu(z.abs() - config.saturation_limit)
                actor_loss = (
                    -nets["critic"](b_obs, proposed).mean()
                    + config.budget_penalty * (overshoot**2).mean()
                    + config.saturation_penalty * (saturation**2).mean()
                )
                actor_opt.zero_grad()
                actor_loss.backward()
                actor_opt.step()
                soft_update(nets["critic_target"], nets["critic"], config.tau)
                soft_update(nets["actor_target"], nets["actor"], config.tau)
                updates += 1
        # 5. Log, evaluate on held-out seeds, checkpoint.
        if env_steps >= next_eval or env_steps >= config.total_steps:
            next_eval += config.eval_every
            row = {"env_steps": env_steps, "updates": updates, "wall_s": time.perf_counter() - started, **stats.means()}
            row |= held_out_evaluation(
                DDPGPolicy(actor, scaling), config.scenario, config.eval_episodes, config.eval_slots, config.eval_seed
            )
            nets["actor"].train()
            logger.log(row)
            bar.set_postfix(
                utility=f"{row['train_utility']:.3g}",
                lam=f"{row['train_lagrange_multiplier']:.3g}",
                budget=f"{row['train_budget_fraction']:.3f}",
            )
            checkpoint.save(
                path,
                {
                    "algo": "ddpg",
                    "config": asdict(config),
                    "scaling": scaling.to_dict(),
                    "networks": {k: v.state_dict() for k, v in nets.items()},
                    "optimizers": {"actor": actor_opt.state_dict(), "critic": critic_opt.state_dict()},
                    "env_steps": env_steps,
                    "updates": updates,
                    "wall_s": time.perf_counter() - started,
                    "lagrange_multipliers": env.lagrange_multipliers.tolist(),
                },
            )
    bar.close()
    logger.close()
    return path


def policy_from_checkpoint(state: dict) -> DDPGPolicy:
    scaling = Scaling(**state["scaling"])
    actor = Actor(2 * scaling.n + 1, scaling.n)
    actor.load_state_dict(state["networks"]["actor"])
    return DDPGPolicy(actor, scaling)
