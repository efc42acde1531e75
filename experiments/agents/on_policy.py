"""What the on-policy learners (CDRL-PQN, CDRL-PPO) share: their config base, the rollout they
collect and learn from, the order of its minibatches, the decaying step size and how their
training effort reads.

An on-policy learner collects ``rollout_steps`` vector steps of ``num_envs`` envs per member into
a :class:`Rollout`, then learns from it alone for ``epochs`` passes of ``minibatches``
minibatches (each member's rows in its own random order) and drops it; there is no replay. The
training loop (``agents.training``) calls its ``update`` after every vector step, and it learns
when the rollout is full. A checkpoint falls between rollouts
(:meth:`OnPolicyConfig.validate`), so none holds experience not learned from yet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch

from cdrl.agents.batched import clip_member_norms
from cdrl.agents.occupancy import check_track_fraction, track_fraction_option
from cdrl.agents.population import MemberGenerators
from cdrl.agents.training import TrainConfig, check_positive_integers


@dataclass
class OnPolicyConfig(TrainConfig):
    """The fields every on-policy learner's config has (see the module docs)."""

    total_steps: int = 802_816
    """Env steps per member: a whole number of rollouts of 32 or 64 envs × 32 or 64 steps
    (the paper's trainers: 800 000)."""
    eval_every: int = 49_152
    """Env steps between log rows and checkpoints (a whole number of rollouts)."""
    updates_per_step: int = 1
    """Calls of ``update`` per vector step: it learns when the rollout is full."""
    learning_starts: int = 0
    """On-policy learners learn from the first rollout on."""
    rollout_steps: int = 32
    """Vector steps per rollout."""
    epochs: int = 2
    """Passes over each rollout."""
    minibatches: int = 32
    """Minibatches per pass."""
    lr: float = 5e-4
    """The optimizer's step size at the start."""
    lr_decay: bool = True
    """Decay the step size linearly to 0 over training (:func:`step_size`)."""
    max_grad_norm: float = 10.0
    """Each member's gradient is scaled down to this norm (over all its parameters) when longer
    (``batched.clip_member_norms``)."""
    max_track_fraction: float | None = track_fraction_option(0.9)
    """The agents' cap on Σ τ / T0 per slot (``agents.occupancy``'s scan floor); ``None``: none."""

    @property
    def rollout_env_steps(self) -> int:
        """Env steps (per member) in one rollout."""
        return self.num_envs * self.rollout_steps

    def validate(self) -> None:
        """Raises ``ValueError`` naming the first field out of range, and unless the learner
        learns once per vector step from the start with ``total_steps`` and ``eval_every`` whole
        rollouts, so that every checkpoint falls between rollouts."""
        super().validate()
        check_positive_integers(self, ("rollout_steps", "epochs", "minibatches"))
        check_track_fraction(self.max_track_fraction)
        if not self.lr > 0.0 or not self.max_grad_norm > 0.0:
            raise ValueError(f"lr and max_grad_norm must be positive, got {self.lr}, {self.max_grad_norm}")
        if self.updates_per_step != 1 or self.learning_starts != 0:
            raise ValueError("an on-policy learner learns once per rollout: updates_per_step must be 1 and learning_starts 0")
        rollout = self.rollout_env_steps
        for name in ("total_steps", "eval_every"):
            value = getattr(self, name)
            if value % rollout:
                lower, upper = value // rollout * rollout, (value // rollout + 1) * rollout
                nearest = f"{lower} or {upper}" if lower else f"{upper}"
                raise ValueError(
                    f"{name} must be a whole number of rollouts of num_envs × rollout_steps = {rollout} env steps, "
                    f"so that every checkpoint falls between rollouts; got {value} (try {nearest})"
                )


def step_size(config: OnPolicyConfig, rollouts_done: int) -> float:
    """The step size of the next rollout's updates: ``lr``, decayed linearly to 0 over the
    config's rollouts when ``lr_decay``."""
    if not config.lr_decay:
        return config.lr
    return config.lr * (1.0 - rollouts_done / (config.total_steps // config.rollout_env_steps))


class Rollout:
    """K members' on-policy rollouts of ``steps`` vector steps (PQN's, PPO's) in one set of
    ``(K, steps, ...)`` tensors: :meth:`add` writes the next step of every field, and the
    learner reads :attr:`data` once :attr:`full`, then :meth:`clear` starts the next rollout."""

    def __init__(self, members: int, steps: int, fields: dict[str, tuple[tuple[int, ...], torch.dtype]]) -> None:
        self.steps = int(steps)
        self.data = {name: torch.zeros((members, steps, *shape), dtype=dtype) for name, (shape, dtype) in fields.items()}
        """Every field's ``(K, steps, ...)`` tensor, by name; steps past ``filled`` are stale."""
        self.filled = 0

    @property
    def full(self) -> bool:
        """Whether all ``steps`` steps are written."""
        return self.filled == self.steps

    def add(self, **values: torch.Tensor) -> None:
        """Writes one vector step: every field's ``(K, ...)`` value."""
        if self.full:
            raise RuntimeError("the rollout is full: learn from it and clear() it first")
        for name, v in values.items():
            self.data[name][:, self.filled] = v
        self.filled += 1

    def clear(self) -> None:
        """Starts the next rollout (the tensors are kept and overwritten)."""
        self.filled = 0


def minibatch_indices(generators: MemberGenerators, count: int, minibatches: int) -> tuple[torch.Tensor, ...]:
    """One pass over ``count`` rows in ``minibatches`` near-equal minibatches: ``(K, ~count /
    minibatches)`` row indices each, every member's order a uniform permutation from its own
    generator."""
    return torch.argsort(generators.uniform(count), dim=-1).tensor_split(minibatches, dim=1)


def following(values: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
    """What step t + 1 holds, per step t of a rollout's ``values`` ``(K, T, ...)``: step t + 1's
    own for t < T − 1 (the loop acts on what the env returned, so step t's next state is step
    t + 1's state), and ``last`` ``(K, ...)``, the state after the rollout, for the last step."""
    return torch.cat([values[:, 1:], last[:, None]], dim=1)


def continuing(keep: torch.Tensor) -> torch.Tensor:
    """Whether each step t of a rollout ``(K, T, ...)`` is followed by a kept transition of the
    same agent or episode (step t + 1 kept); never at the rollout's last step."""
    out = torch.zeros_like(keep)
    out[:, :-1] = keep[:, 1:]
    return out


def set_step_size(optimizer: torch.optim.Optimizer, lr: float) -> None:
    """Every parameter group's step size to ``lr``."""
    for group in optimizer.param_groups:
        group["lr"] = lr


def clipped_step(optimizer: torch.optim.Optimizer, params: Sequence[torch.Tensor], loss: torch.Tensor, max_norm: float) -> None:
    """One optimizer step on the gradient of the members' summed ``loss`` ``(K,)`` (each member's
    gradient its own), each member's bounded to norm ``max_norm`` (``batched.clip_member_norms``)."""
    grads = torch.autograd.grad(loss.sum(), list(params))
    clip_member_norms(grads, max_norm)
    for p, g in zip(params, grads, strict=True):
        p.grad = g
    optimizer.step()


def effort(state: dict[str, Any]) -> tuple[str, str]:
    """What an on-policy checkpoint's training took (its update count is of rollouts): its env
    steps, rollouts and gradient updates per member, and the population's wall time."""
    cfg, rollouts = state["config"], int(state["updates"])
    work = (
        f"{state['env_steps']:,} env steps over {cfg['num_envs']} envs, {rollouts:,} rollouts, "
        f"{rollouts * cfg['epochs'] * cfg['minibatches']:,} gradient updates"
    )
    return work, f"{state['wall_s'] / 60:.1f} min for the whole population"
