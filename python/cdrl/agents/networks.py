"""The paper's networks: the shared per-target DQN, the DDPG actor and critic."""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes: list[int]) -> nn.Sequential:
    """Linear layers with ReLU between them (none after the last)."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def layer_sizes(net: nn.Sequential) -> tuple[int, ...]:
    """The layer widths of an :func:`mlp` (input first): what :func:`mlp` was given."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    return (linears[0].in_features, *(m.out_features for m in linears))


class QNetwork(nn.Module):
    """One DQN shared by every per-target agent: (2N+2) → 64 → 64 → L Q-values."""

    HIDDEN = (64, 64)

    def __init__(self, obs_dim: int, levels: int) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *self.HIDDEN, levels])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class Actor(nn.Module):
    """The centralized actor: (2N+1) → 256 → 128 → N dwell fractions in [0, 1] (sigmoid);
    the dwell time is the fraction times T0."""

    HIDDEN = (256, 128)

    def __init__(self, obs_dim: int, n: int) -> None:
        super().__init__()
        self.net = mlp([obs_dim, *self.HIDDEN, n])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(obs))

    def preactivations(self, obs: torch.Tensor) -> torch.Tensor:
        """The sigmoid's inputs (for the trainer's saturation penalty)."""
        return self.net(obs)


class Critic(nn.Module):
    """Q(s, a): (2N+1 + N) → 100 → 100 → 1."""

    HIDDEN = (100, 100)

    def __init__(self, obs_dim: int, n: int) -> None:
        super().__init__()
        self.net = mlp([obs_dim + n, *self.HIDDEN, 1])

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=-1)).squeeze(-1)


@torch.no_grad()
def soft_update(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging ``θ' ← (1 − τ) θ' + τ θ`` over all parameters in one fused call
    (a Python loop over parameters cost 4× as much); ``tau = 1`` copies."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)
