"""The paper's networks: the shared per-target DQN, the DDPG actor and critic."""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes: list[int], layer_norm: bool = False) -> nn.Sequential:
    """Linear layers with ReLU between them (none after the last); with ``layer_norm``, a
    LayerNorm (with its affine scale and shift) before every ReLU, as the PQN experiment's network has."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            if layer_norm:
                layers.append(nn.LayerNorm(sizes[i + 1]))
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


def has_layer_norm(net: nn.Sequential) -> bool:
    """Whether an :func:`mlp` was built with ``layer_norm``."""
    return any(isinstance(m, nn.LayerNorm) for m in net)


def layer_sizes(net: nn.Sequential) -> tuple[int, ...]:
    """The layer widths of an :func:`mlp` (input first): what :func:`mlp` was given."""
    linears = [m for m in net if isinstance(m, nn.Linear)]
    return (linears[0].in_features, *(m.out_features for m in linears))


def dueling_q(out: torch.Tensor) -> torch.Tensor:
    """Q-values ``(..., L)`` from a dueling head's outputs ``(..., 1 + L)``, a state value V and
    L advantages A: ``Q = V + A − mean(A)`` (Wang et al. 2016). The mean, not the max, keeps the
    greedy level ``argmax A`` and makes V the mean Q-value."""
    advantage = out[..., 1:]
    return out[..., :1] + advantage - advantage.mean(-1, keepdim=True)


def q_values(out: torch.Tensor, dueling: bool) -> torch.Tensor:
    """The Q-values of a Q-network's outputs: :func:`dueling_q`'s for a dueling head, the
    outputs themselves for the plain one."""
    return dueling_q(out) if dueling else out


def dueling_q_gradient(grad_q: torch.Tensor) -> torch.Tensor:
    """The gradient in a dueling head's outputs ``(..., 1 + L)`` of a function whose gradient in
    the Q-values ``(..., L)`` of :func:`dueling_q` is ``grad_q``: ∂Q_l/∂V = 1 and
    ∂Q_l/∂A_k = [l = k] − 1/L, so V collects the sum of every level's gradient and each A its
    own less their mean."""
    total = grad_q.sum(-1, keepdim=True)
    return torch.cat([total, grad_q - total / grad_q.shape[-1]], dim=-1)


class QNetwork(nn.Module):
    """One DQN shared by every per-target agent: (2N+2) → 64 → 64 → L Q-values, or with
    ``dueling`` → 1 + L outputs combined by :func:`dueling_q`; with ``layer_norm``, a LayerNorm
    before each ReLU (the CDRL-PQN experiment's)."""

    HIDDEN = (64, 64)

    def __init__(self, obs_dim: int, levels: int, dueling: bool = False, layer_norm: bool = False) -> None:
        super().__init__()
        self.dueling = dueling
        self.net = mlp([obs_dim, *self.HIDDEN, levels + int(dueling)], layer_norm)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return q_values(self.net(obs), self.dueling)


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
