"""Networks of a training population: K independent MLPs evaluated as one batched matmul.

A population trains K agents in lockstep. Stacking their weights as ``(K, in, out)`` tensors
turns K small forward/backward passes into one ``baddbmm`` per layer, so the per-op overhead
that dominates a small network's update on a CPU is paid once for all K. Nothing mixes members:
every op is either elementwise or a reduction inside one member's slice, the population's loss
is the *sum* of the members' losses (so each member's gradient is its own), and Adam is
elementwise — so member k learns exactly what it would learn alone, up to the rounding of the
batched kernels.

Each member converts to and from the layout of :func:`cdrl.agents.networks.mlp` (``nn.Linear``
stores ``weight`` as ``(out, in)``), so a member's checkpoint loads into the plain networks that
the policies and evaluation use.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from typing import Any

import torch
from torch import nn
from torch.optim.adam import adam as functional_adam


class BatchedMLP(nn.Module):
    """K MLPs with layer sizes ``sizes`` and ReLU between layers: ``(K, B, in) → (K, B, out)``.

    Built from K plain ``mlp(sizes)`` modules (their initialisation, so a member starts where the
    plain network seeded alike would), or empty with ``members`` for loading.
    """

    def __init__(self, sizes: Sequence[int], members: Sequence[nn.Sequential] | int) -> None:
        super().__init__()
        self.sizes = tuple(int(s) for s in sizes)
        count = members if isinstance(members, int) else len(members)
        if count < 1:
            raise ValueError(f"a population needs at least one member, got {count}")
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for i in range(len(self.sizes) - 1):
            self.weights.append(nn.Parameter(torch.zeros(count, self.sizes[i], self.sizes[i + 1])))
            self.biases.append(nn.Parameter(torch.zeros(count, 1, self.sizes[i + 1])))
        # The (weight, bias) pairs as one plain list: iterating the ParameterLists costs a
        # string-keyed lookup per layer and call (a tenth of a small DQN update). The pairs are
        # the parameters themselves, which every load writes in place, and a deepcopy maps them
        # to the copy's own.
        self._layers = list(zip(self.weights, self.biases, strict=True))
        if not isinstance(members, int):
            for k, m in enumerate(members):
                self.load_member(k, m.state_dict())

    @property
    def members(self) -> int:
        """K, the population size."""
        return int(self.weights[0].shape[0])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _layers_forward(self._layers, x)

    def frozen(self) -> Callable[[torch.Tensor], torch.Tensor]:
        """The forward pass with the parameters captured as plain tensors, for inference: the
        same arithmetic without a ``ParameterList`` lookup per layer and call (a third of a
        small network's evaluation time)."""
        layers = [(w.detach(), b.detach()) for w, b in zip(self.weights, self.biases, strict=True)]
        return functools.partial(_layers_forward, layers)

    def member_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Member ``k``'s parameters as the state dict of a plain ``mlp(sizes)``."""
        return member_view(self, k, [p.detach() for p in self.parameters()])

    @torch.no_grad()
    def load_member(self, k: int, state: dict[str, torch.Tensor]) -> None:
        """Sets member ``k`` from the state dict of a plain ``mlp(sizes)``."""
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            w[k].copy_(state[f"{2 * i}.weight"].T)
            b[k, 0].copy_(state[f"{2 * i}.bias"])


def _layers_forward(layers: list[tuple[torch.Tensor, torch.Tensor]], x: torch.Tensor) -> torch.Tensor:
    """``(K, B, in) → (K, B, out)`` through ``(weight, bias)`` layers, ReLU between them."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        x = torch.baddbmm(b, x, w)
        if i < last:
            x = torch.relu(x)
    return x


def member_networks(nets: dict[str, BatchedMLP], k: int) -> dict[str, dict[str, torch.Tensor]]:
    """Member ``k`` of every named network, each as the state dict of a plain module that holds
    its ``mlp`` as ``net`` (``Actor``, ``Critic``, ``QNetwork``), for a checkpoint."""
    return {name: {f"net.{key}": v for key, v in net.member_state_dict(k).items()} for name, net in nets.items()}


def load_member_networks(nets: dict[str, BatchedMLP], k: int, saved: dict[str, dict[str, torch.Tensor]]) -> None:
    """The inverse of :func:`member_networks`."""
    for name, net in nets.items():
        net.load_member(k, {key.removeprefix("net."): v for key, v in saved[name].items()})


def member_view(net: BatchedMLP, k: int, tensors: Sequence[torch.Tensor]) -> dict[str, torch.Tensor]:
    """Member ``k``'s slice of per-parameter ``tensors`` (the parameters themselves, or an
    optimizer's moment estimates, in ``net.parameters()`` order) in the plain layout."""
    out: dict[str, torch.Tensor] = {}
    layers = len(net.weights)
    for i in range(layers):
        w, b = tensors[i], tensors[layers + i]
        out[f"{2 * i}.weight"] = w[k].T.contiguous().clone()
        out[f"{2 * i}.bias"] = b[k, 0].clone()
    return out


def load_member_view(net: BatchedMLP, k: int, tensors: Sequence[torch.Tensor], state: dict[str, torch.Tensor]) -> None:
    """The inverse of :func:`member_view`: writes ``state`` into member ``k``'s slice of ``tensors``."""
    layers = len(net.weights)
    with torch.no_grad():
        for i in range(layers):
            tensors[i][k].copy_(state[f"{2 * i}.weight"].T)
            tensors[layers + i][k, 0].copy_(state[f"{2 * i}.bias"])


def parameters_in_order(net: BatchedMLP) -> list[nn.Parameter]:
    """``net``'s parameters in the order :func:`member_view` expects (weights, then biases)."""
    return [*net.weights, *net.biases]


class Adam:
    """Adam over a population's parameters, one fused kernel per step for every tensor.

    The arithmetic is torch's own (``torch.optim.adam.adam``, the functional form of
    ``torch.optim.Adam``, with ``fused=True``); what this class leaves out is the ``Optimizer``
    object's per-step bookkeeping, which cost three times the kernel itself here (97 µs against
    30 µs per step for a 64-64 DQN: ``docs/benchmarks.md``). :meth:`step` takes the loss and
    differentiates it with ``torch.autograd.grad`` with respect to these parameters only, so no
    ``.grad`` is accumulated anywhere (the DDPG actor's loss runs through the critic without
    touching the critic's gradients) and nothing needs zeroing.
    """

    def __init__(
        self, nets: Sequence[BatchedMLP], lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8
    ) -> None:
        self.nets = list(nets)
        self.params: list[torch.Tensor] = [p for n in self.nets for p in parameters_in_order(n)]
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self.steps = [torch.tensor(0.0) for _ in self.params]

    def step(self, loss: torch.Tensor) -> None:
        """One Adam step on the gradient of ``loss`` (a scalar)."""
        grads = list(torch.autograd.grad(loss, self.params))
        with torch.no_grad():
            functional_adam(
                self.params,
                grads,
                self.exp_avg,
                self.exp_avg_sq,
                [],
                self.steps,
                fused=True,
                amsgrad=False,
                beta1=self.betas[0],
                beta2=self.betas[1],
                lr=self.lr,
                weight_decay=0.0,
                eps=self.eps,
                maximize=False,
            )

    def _slices(self, net: BatchedMLP) -> slice:
        start = sum(len(parameters_in_order(n)) for n in self.nets[: self.nets.index(net)])
        return slice(start, start + len(parameters_in_order(net)))

    def member_state(self, net: BatchedMLP, k: int) -> dict[str, object]:
        """Member ``k``'s moment estimates for ``net`` (plain layout) and the step count."""
        s = self._slices(net)
        return {
            "step": float(self.steps[0]),
            "exp_avg": member_view(net, k, self.exp_avg[s]),
            "exp_avg_sq": member_view(net, k, self.exp_avg_sq[s]),
        }

    def load_member_state(self, net: BatchedMLP, k: int, saved: dict) -> None:
        """Restores what :meth:`member_state` saved into member ``k``'s slice (a population
        resumes in lockstep, so every member carries the same step count)."""
        s = self._slices(net)
        load_member_view(net, k, self.exp_avg[s], saved["exp_avg"])
        load_member_view(net, k, self.exp_avg_sq[s], saved["exp_avg_sq"])
        for t in self.steps:
            t.fill_(float(saved["step"]))


def actor_critic_state(algo: Any, k: int) -> dict[str, Any]:
    """Member ``k``'s part of an actor-critic population's checkpoint (DDPG, RES-DDPG): every
    network of ``algo.networks``, both optimizers' moments, its generator and the update count."""
    return {
        "networks": member_networks(algo.networks, k),
        "optimizers": {
            "actor": algo.actor_opt.member_state(algo.actor, k),
            "critic": algo.critic_opt.member_state(algo.critic, k),
        },
        "generator": algo.generators.get_state(k),
        "algorithm_updates": algo.updates,
    }


def load_actor_critic_state(algo: Any, k: int, state: dict[str, Any]) -> None:
    """The inverse of :func:`actor_critic_state`."""
    load_member_networks(algo.networks, k, state["networks"])
    algo.actor_opt.load_member_state(algo.actor, k, state["optimizers"]["actor"])
    algo.critic_opt.load_member_state(algo.critic, k, state["optimizers"]["critic"])
    algo.generators.set_state(k, state["generator"])
    algo.updates = int(state.get("algorithm_updates", 0))
