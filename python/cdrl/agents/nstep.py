"""n-step transitions: each env's last n steps folded into ``(s_t, a_t, R_t, s_{t+n})`` with
``R_t = Σ_{i<n} γ^i r_{t+i}``, so that a TD target ``R_t + γ^n Q(s_{t+n}, ·)`` sees n rewards
before it bootstraps.

Why a trainer wants it here: the radar's observation does not hold its initiation buffers, so
a critic cannot bootstrap the value of a scan that opens or extends one — it shows in the
reward only at the confirmation, one to three slots later (3-of-4), when N_miss falls. An
n-step return carries that reward back to the scan's slot without the state having to. The
window does not correct for the behaviour policy of the stored steps (as Rainbow and D4PG do
not), a bias that grows with n.

Episode boundaries: a NEXT_STEP reset step (``keep`` false) is no transition and empties its
env's window, so a window never spans two episodes; the last n − 1 steps of an episode, whose
window the reset cuts short, are dropped rather than stored with a shorter horizon (the
replay keeps one discount for every transition). The window is not part of a checkpoint: a
resumed run starts it empty, as it starts its replay empty.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from cdrl.agents.options import option


def check_horizon(n: object) -> None:
    """Raises ``ValueError`` unless ``n`` is a positive integer."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ValueError(f"n_step must be a positive integer, got {n!r}")


def n_step_option(default: int) -> Any:
    """The ``n_step`` config field with ``default``: one help text for every trainer, whatever
    its default."""
    return option(default, "rewards each TD target sums before it bootstraps (1: the paper's)", metavar="N")


@dataclass
class NStepOption:
    """The ``n_step`` field of a trainer's config that stores n-step transitions (a base class,
    so that the option is declared once for every trainer that has it)."""

    n_step: int = n_step_option(1)
    """The TD target's horizon: ``Σ_{i<n} γ^i r_{t+i} + γ^n Q'(s_{t+n}, ·)``. 1 is the paper's
    one-step target; more carries a confirmation's reward back to the scans that made it, which
    the observation does not show."""


class NStepWindow:
    """The last ``n`` steps of ``(K, E)`` envs (``K`` members of ``E`` envs each), as rings of
    tensors ``(n, K, E, ...)``; :meth:`push` adds a step and returns the transitions it
    completes."""

    def __init__(self, n: int, gamma: float) -> None:
        check_horizon(n)
        self.n = n
        # γ^i for i < n, oldest step first; float64 so that the sum is rounded once, to the
        # reward's dtype, when it is returned.
        self.discounts = torch.tensor([gamma**i for i in range(n)], dtype=torch.float64)
        self.rings: dict[str, torch.Tensor] = {}
        self.count: torch.Tensor | None = None
        """Per env, how many of the ring's newest steps belong to its current episode (≤ n)."""
        self.head = 0

    def push(
        self, keep: torch.Tensor, reward: torch.Tensor, **fields: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
        """Adds one vector step — ``keep`` ``(K, E)`` bool (false: a reset step, no transition),
        ``reward`` ``(K, E)`` and the step's ``fields`` ``(K, E, ...)`` (the observation and
        action it started from) — and returns ``(complete, returns, oldest)``: where an env's
        window now holds n steps of one episode, the discounted sum of their rewards, and the
        fields of the window's oldest step. Entries where ``complete`` is false are meaningless."""
        if self.count is None:  # the rings live where the steps do (``agents.device``)
            at = reward.device
            self.count = torch.zeros(keep.shape, dtype=torch.long, device=at)
            self.rings = {name: torch.zeros((self.n, *v.shape), dtype=v.dtype, device=at) for name, v in fields.items()}
            self.rings["reward"] = torch.zeros((self.n, *reward.shape), dtype=reward.dtype, device=at)
            self.discounts = self.discounts.to(at)
        for name, v in (*fields.items(), ("reward", reward)):
            self.rings[name][self.head] = v
        self.count = torch.where(keep, torch.clamp(self.count + 1, max=self.n), torch.zeros_like(self.count))
        complete = self.count == self.n
        # After writing at `head`, the oldest of the n newest steps sits at head + 1 (mod n).
        order = [(self.head + 1 + i) % self.n for i in range(self.n)]
        rewards = self.rings["reward"][order].double()
        returns = torch.einsum("i,i...->...", self.discounts, rewards).to(reward.dtype)
        oldest = {name: self.rings[name][order[0]].clone() for name in fields}
        self.head = (self.head + 1) % self.n
        return complete, returns, oldest
