"""Fixed, documented observation and reward scaling, saved with every checkpoint.

The raw quantities span orders of magnitude: weighted tracking costs ~1e2–1e6 m², dwell
times 0–2.5 s, λ ~1e3–1e5, rewards ~−1e4…−1e5. Networks see

* cost entries ``w·c`` → ``log1p(w·c) / cost_log_scale`` (≈ 0–1.2),
* dwell entries ``τ`` → ``τ / T0`` (0–1),
* λ → ``log1p(λ / lambda_scale)`` (λ can run to 1e5 and more while the policy is poor;
  the log keeps those states in range without losing the order),

and learn from ``reward / reward_scale``. The transforms are fixed (no running statistics), so
a checkpoint behaves the same in any env.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from cdrl.envs.spaces import observation_layout


@dataclass(frozen=True)
class Scaling:
    """The constants of the transforms; ``n`` track slots, ``revisit_interval_s`` = T0."""

    n: int
    revisit_interval_s: float
    cost_log_scale: float = 12.0
    lambda_scale: float = 1e4
    reward_scale: float = 1e4

    def centralized(self, obs: np.ndarray) -> np.ndarray:
        """Scales centralized observations ``(..., 2N+1)`` (what the DDPG agent reads) → float32."""
        at = observation_layout("centralized", self.n)
        out = np.empty(obs.shape, dtype=np.float32)
        out[..., at.weighted_cost] = np.log1p(obs[..., at.weighted_cost]) / self.cost_log_scale
        out[..., at.dwell_s] = obs[..., at.dwell_s] / self.revisit_interval_s
        out[..., at.multiplier] = np.log1p(obs[..., at.multiplier] / self.lambda_scale)
        return out

    def per_target(self, obs: np.ndarray) -> np.ndarray:
        """Scales per-target observations ``(..., N, 2N+2)`` → float32."""
        at = observation_layout("per_target", self.n)
        out = np.empty(obs.shape, dtype=np.float32)
        out[..., at.own_weighted_cost] = np.log1p(obs[..., at.own_weighted_cost]) / self.cost_log_scale
        out[..., at.centralized] = self.centralized(obs[..., at.centralized])
        return out

    def reward(self, reward: np.ndarray) -> np.ndarray:
        """Scales rewards → float32."""
        return (np.asarray(reward) / self.reward_scale).astype(np.float32)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)
