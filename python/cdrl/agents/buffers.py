"""A preallocated uniform replay buffer shared by both trainers."""

from __future__ import annotations

import numpy as np


class ReplayBuffer:
    """A ring buffer of ``(obs, action, reward, next_obs, done)`` transitions.

    ``obs_shape`` and ``action_shape`` are per transition; actions are stored with
    ``action_dtype`` (float32 dwell fractions for DDPG, int64 levels for DQN). ``done`` marks a
    true termination (never, in this task): truncated episodes bootstrap.
    """

    def __init__(
        self, capacity: int, obs_shape: tuple[int, ...], action_shape: tuple[int, ...], action_dtype: type = np.float32
    ) -> None:
        if capacity < 1:
            raise ValueError(f"capacity must be positive, got {capacity}")
        self.capacity = int(capacity)
        self.obs = np.zeros((capacity, *obs_shape), np.float32)
        self.next_obs = np.zeros((capacity, *obs_shape), np.float32)
        self.actions: np.ndarray = np.zeros((capacity, *action_shape), action_dtype)
        self.rewards = np.zeros(capacity, np.float32)
        self.dones = np.zeros(capacity, np.float32)
        self.position = 0
        self.size = 0

    def add(self, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray, next_obs: np.ndarray, dones: np.ndarray) -> None:
        """Adds a batch of transitions (first axis: transitions)."""
        k = len(obs)
        idx = (self.position + np.arange(k)) % self.capacity
        self.obs[idx], self.actions[idx], self.rewards[idx] = obs, actions, rewards
        self.next_obs[idx], self.dones[idx] = next_obs, dones
        self.position = int((self.position + k) % self.capacity)
        self.size = min(self.capacity, self.size + k)

    def sample(self, batch_size: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """A uniform batch: obs, actions, rewards, next_obs, dones."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, batch_size)
        return self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx], self.dones[idx]

    def __len__(self) -> int:
        return self.size
