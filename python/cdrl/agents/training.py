"""Pieces both trainers share: seeding, running training statistics, held-out evaluation."""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

from cdrl.policies import Policy


def seed_everything(seed: int) -> np.random.Generator:
    """Seeds Python, numpy and torch; returns the trainer's numpy generator."""
    random.seed(seed)
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


@dataclass
class TrainConfig:
    """What both trainers share: scenario, seeds, collection, replay and evaluation."""

    scenario: str = "train"
    """Training scenario (name or .toml path)."""
    seed: int = 0
    """Seed of the envs, the networks and the exploration."""
    total_steps: int = 800_000
    """Env steps (slots of one radar) to collect, over all envs."""
    num_envs: int = 16
    """Envs stepped together; each vector step gives this many env steps."""
    updates_per_step: int = 2
    """Gradient updates per vector step (update-to-data ratio = this / num_envs)."""
    learning_starts: int = 5_000
    """Env steps before learning starts."""
    gamma: float = 0.9
    """Discount factor (paper: 0.9)."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (paper: 1e6)."""
    eval_every: int = 50_000
    """Env steps between held-out evaluations."""
    eval_episodes: int = 4
    """Episodes of each held-out evaluation."""
    eval_slots: int = 500
    """Slots per held-out evaluation episode."""
    eval_seed: int = 10_000
    """Seed of the held-out evaluation (never used for training)."""
    tensorboard: bool = False
    """Also write TensorBoard scalars."""


@dataclass
class RunningStats:
    """Means over the last ``window`` vector steps of the env's per-step metrics."""

    window: int = 200
    _values: dict[str, deque[float]] = field(default_factory=dict)

    def add(self, infos: dict[str, np.ndarray]) -> None:
        for key in ("utility", "tracking_cost", "n_miss", "budget_fraction", "lagrange_multiplier"):
            self._values.setdefault(key, deque(maxlen=self.window)).append(float(np.mean(infos[key])))

    def means(self) -> dict[str, float]:
        return {f"train_{k}": float(np.mean(v)) for k, v in self._values.items()}


def held_out_evaluation(policy: Policy, scenario: Any, episodes: int, slots: int, seed: int) -> dict[str, float]:
    """Means of a short evaluation on seeds the training never used."""
    from cdrl.evaluation import evaluate

    result = evaluate(
        policy, scenario, episodes=episodes, seed=seed, record_series=False, progress=False, time={"episode_slots": slots}
    )
    agg = result.aggregate
    keys = ("utility", "tracking_cost", "n_miss", "budget_fraction", "lambda_mean")
    return {f"eval_{k}": agg[k].mean for k in keys}


def linear_schedule(start: float, end: float, fraction: float, progress: float) -> float:
    """``start`` → ``end`` linearly over the first ``fraction`` of training, then ``end``."""
    if fraction <= 0:
        return end
    return start + (end - start) * min(1.0, progress / fraction)
