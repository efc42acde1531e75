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
from dataclasses import dataclass
from typing import Any

import torch
from torch import nn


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
        self.compute_dtype: torch.dtype | None = None
        if not isinstance(members, int):
            for k, m in enumerate(members):
                self.load_member(k, m.state_dict())

    @property
    def members(self) -> int:
        """K, the population size."""
        return int(self.weights[0].shape[0])

    def _apply(self, fn: Any, recurse: bool = True) -> BatchedMLP:
        # ``to(device)`` and the dtype casts may replace the parameters (torch's
        # ``swap_module_params_on_conversion``): the pairs follow them.
        super()._apply(fn, recurse)
        self._layers = list(zip(self.weights, self.biases, strict=True))
        return self

    def compute_in(self, dtype: torch.dtype | None) -> BatchedMLP:
        """Runs the hidden layers in ``dtype`` (``torch.bfloat16``: the CPU's native bf16 kernels,
        which accumulate in fp32 and round each product to bf16) while the parameters stay fp32:
        mixed precision with fp32 master weights, as autocast does it. The input is rounded to
        ``dtype`` once, each hidden layer's weights and bias are cast at every call (Adam moves
        them every step), the hidden activations stay in ``dtype``, and the last layer runs in
        fp32 on them, so the output (a Q-value, an actor's pre-activation) is not rounded to
        bf16 where a TD target or a sigmoid reads it. ``None``: all fp32, bit for bit the plain
        path. Returns the network."""
        self.compute_dtype = dtype
        return self

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _layers_forward(self._layers, x, self.compute_dtype)

    def forward_keeping(self, x: torch.Tensor) -> tuple[torch.Tensor, Tape]:
        """The forward pass without autograd, keeping what :meth:`gradients` needs: the output
        and each layer's factors as multiplied (its input, then the hidden ReLU outputs, and its
        weight, in the layer's precision)."""
        with torch.no_grad():
            tape = Tape([], [])
            out = _layers_forward(self._layers, x, self.compute_dtype, tape)
        return out, tape

    def gradients(self, tape: Tape, grad_out: torch.Tensor) -> list[torch.Tensor]:
        """Backpropagation by hand: the gradients, in ``parameters_in_order`` order, of a loss
        whose gradient with respect to the output of :meth:`forward_keeping` is ``grad_out``.

        In fp32 the ops are the ones autograd's ``BaddbmmBackward`` and ``ReluBackward`` run, in
        the same order, so the gradients equal ``torch.autograd.grad``'s bit for bit
        (``tests/test_population.py``); what is saved is the graph's bookkeeping, about half of
        a small DQN update's time on a CPU (``docs/benchmarks.md``). A ReLU's output is
        positive exactly where its input is, so the layer inputs carry its derivative. In a
        lower ``compute_dtype`` the gradient enters each hidden layer in that dtype (one cast
        per layer), its products run there, and each weight's gradient comes back to fp32; a
        bias's gradient is summed in fp32.
        """
        grads, _ = self._backward(tape, grad_out, parameters=True)
        return grads

    def input_gradient(self, tape: Tape, grad_out: torch.Tensor) -> torch.Tensor:
        """The gradient with respect to the network's input, as :meth:`gradients` computes the
        parameters' (and as autograd would, bit for bit in fp32), without the parameters': a
        DDPG actor's step differentiates through the critic to its action."""
        _, g = self._backward(tape, grad_out, parameters=False)
        return g.float()

    def _backward(self, tape: Tape, g: torch.Tensor, parameters: bool) -> tuple[list[torch.Tensor], torch.Tensor]:
        """The parameters' gradients (if ``parameters``; else none) and, if not, the input's (in
        the input's dtype; with ``parameters`` the second item is not an input gradient)."""
        layers = len(self._layers)
        grads: list[torch.Tensor] = [g] * (2 * layers) if parameters else []
        with torch.no_grad():
            for i in range(layers - 1, -1, -1):
                x, w = tape.inputs[i], tape.weights[i]
                if parameters:
                    grads[i] = torch.bmm(x.transpose(1, 2), g).float()
                    grads[layers + i] = g.sum(1, keepdim=True, dtype=torch.float32)
                if i > 0 or not parameters:
                    g = torch.bmm(g, w.transpose(1, 2))
                if i > 0:
                    g = torch.ops.aten.threshold_backward(g, x, 0.0).to(tape.inputs[i - 1].dtype)  # ReLU's, as autograd
        return grads, g

    def frozen(self) -> Callable[[torch.Tensor], torch.Tensor]:
        """The forward pass with the parameters captured as plain tensors, for inference: the
        same arithmetic without a ``ParameterList`` lookup per layer and call (a third of a
        small network's evaluation time)."""
        layers = [(w.detach(), b.detach()) for w, b in zip(self.weights, self.biases, strict=True)]
        return functools.partial(_layers_forward, layers, dtype=self.compute_dtype)

    def member_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Member ``k``'s parameters as the state dict of a plain ``mlp(sizes)``."""
        return member_view(self, k, [p.detach() for p in self.parameters()])

    @torch.no_grad()
    def load_member(self, k: int, state: dict[str, torch.Tensor]) -> None:
        """Sets member ``k`` from the state dict of a plain ``mlp(sizes)``."""
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            w[k].copy_(state[f"{2 * i}.weight"].T)
            b[k, 0].copy_(state[f"{2 * i}.bias"])


@dataclass
class Tape:
    """What :meth:`BatchedMLP.forward_keeping` keeps for :meth:`BatchedMLP.gradients`: each
    layer's input and weight as its matmul multiplied them."""

    inputs: list[torch.Tensor]
    weights: list[torch.Tensor]


def _layers_forward(
    layers: list[tuple[torch.Tensor, torch.Tensor]], x: torch.Tensor, dtype: torch.dtype | None = None, tape: Tape | None = None
) -> torch.Tensor:
    """``(K, B, in) → (K, B, out)`` through ``(weight, bias)`` layers, ReLU between them: one
    fused ``baddbmm`` per layer; with ``dtype`` the hidden layers in ``dtype`` (input, weight,
    bias and activations) and the last in fp32 (:meth:`BatchedMLP.compute_in`). ``tape``, if
    given, receives each layer's factors."""
    last = len(layers) - 1
    for i, (w, b) in enumerate(layers):
        if dtype is not None:
            w, b, x = (w, b, x.float()) if i == last else (w.to(dtype), b.to(dtype), x.to(dtype))
        if tape is not None:
            tape.inputs.append(x)
            tape.weights.append(w)
        x = torch.baddbmm(b, x, w)
        if i < last:
            x = torch.relu(x)
    return x


class BatchedLayerNormMLP(nn.Module):
    """K MLPs with layer sizes ``sizes`` and a LayerNorm (each member's own scale and shift)
    before every ReLU, ``(K, B, in) → (K, B, out)``: the batched form of
    ``mlp(sizes, layer_norm=True)`` (the network of the CDRL-PQN experiment,
    ``experiments/agents/pqn.py``). It trains through autograd (no hand-written backward), and
    converts to and from the plain layout as :class:`BatchedMLP`."""

    EPS = 1e-5
    """``nn.LayerNorm``'s default ε, so a member computes what its plain network does."""

    def __init__(self, sizes: Sequence[int], members: Sequence[nn.Sequential] | int) -> None:
        super().__init__()
        self.sizes = tuple(int(s) for s in sizes)
        count = members if isinstance(members, int) else len(members)
        if count < 1:
            raise ValueError(f"a population needs at least one member, got {count}")
        hidden = self.sizes[1:-1]
        self.weights = nn.ParameterList(
            nn.Parameter(torch.zeros(count, self.sizes[i], self.sizes[i + 1])) for i in range(len(self.sizes) - 1)
        )
        self.biases = nn.ParameterList(nn.Parameter(torch.zeros(count, 1, w)) for w in self.sizes[1:])
        self.scales = nn.ParameterList(nn.Parameter(torch.ones(count, 1, w)) for w in hidden)
        self.shifts = nn.ParameterList(nn.Parameter(torch.zeros(count, 1, w)) for w in hidden)
        if not isinstance(members, int):
            for k, m in enumerate(members):
                self.load_member(k, m.state_dict())

    @property
    def members(self) -> int:
        """K, the population size."""
        return int(self.weights[0].shape[0])

    def _plain_keys(self) -> list[tuple[str, str | None]]:
        """Per layer: the plain ``mlp``'s Linear index and its LayerNorm's (``None`` after the
        last layer), as state-dict key prefixes (Linear, LayerNorm, ReLU per hidden layer)."""
        last = len(self.weights) - 1
        return [(f"{3 * i}", f"{3 * i + 1}" if i < last else None) for i in range(last + 1)]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return _layer_norm_forward(list(self.weights), list(self.biases), list(self.scales), list(self.shifts), x)

    def frozen(self) -> Callable[[torch.Tensor], torch.Tensor]:
        """The forward pass on detached parameters, for inference."""
        weights, biases, scales, shifts = (
            [p.detach() for p in group] for group in (self.weights, self.biases, self.scales, self.shifts)
        )
        return functools.partial(_layer_norm_forward, weights, biases, scales, shifts)

    def member_state_dict(self, k: int) -> dict[str, torch.Tensor]:
        """Member ``k``'s parameters as the state dict of a plain ``mlp(sizes, layer_norm=True)``."""
        out: dict[str, torch.Tensor] = {}
        for i, (linear, norm) in enumerate(self._plain_keys()):
            out[f"{linear}.weight"] = self.weights[i][k].detach().T.contiguous().clone()
            out[f"{linear}.bias"] = self.biases[i][k, 0].detach().clone()
            if norm is not None:
                out[f"{norm}.weight"] = self.scales[i][k, 0].detach().clone()
                out[f"{norm}.bias"] = self.shifts[i][k, 0].detach().clone()
        return out

    @torch.no_grad()
    def load_member(self, k: int, state: dict[str, torch.Tensor]) -> None:
        """Sets member ``k`` from the state dict of a plain ``mlp(sizes, layer_norm=True)``."""
        for i, (linear, norm) in enumerate(self._plain_keys()):
            self.weights[i][k].copy_(state[f"{linear}.weight"].T)
            self.biases[i][k, 0].copy_(state[f"{linear}.bias"])
            if norm is not None:
                self.scales[i][k, 0].copy_(state[f"{norm}.weight"])
                self.shifts[i][k, 0].copy_(state[f"{norm}.bias"])


def _layer_norm_forward(
    weights: Sequence[torch.Tensor],
    biases: Sequence[torch.Tensor],
    scales: Sequence[torch.Tensor],
    shifts: Sequence[torch.Tensor],
    x: torch.Tensor,
) -> torch.Tensor:
    """``(K, B, in) → (K, B, out)``: Linear, then LayerNorm and ReLU after every hidden layer."""
    last = len(weights) - 1
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        x = torch.baddbmm(b, x, w)
        if i < last:
            x = torch.nn.functional.layer_norm(x, x.shape[-1:], eps=BatchedLayerNormMLP.EPS)
            x = torch.relu(x * scales[i] + shifts[i])
    return x


@torch.no_grad()
def clip_member_norms(grads: Sequence[torch.Tensor], max_norm: float) -> None:
    """Scales each member's gradient in place to a norm (over all of ``grads``, each ``(K, ...)``)
    of at most ``max_norm``: the bound of every member depends on its own gradient alone, as
    ``clip_grad_norm_`` on the member's own network would (up to its ε)."""
    k = grads[0].shape[0]
    norm = torch.stack([(g.reshape(k, -1) ** 2).sum(1) for g in grads]).sum(0).sqrt()
    factor = (max_norm / (norm + 1e-6)).clamp(max=1.0)
    for g in grads:
        g.mul_(factor.view(k, *([1] * (g.dim() - 1))))


def optimizer_member_state(optimizer: torch.optim.Optimizer, named: Sequence[tuple[str, torch.Tensor]], k: int) -> dict:
    """Member ``k``'s slice of a ``torch.optim`` Adam-family optimizer's moments over population
    parameters ``named`` (``(name, (K, ...) parameter)``), by name, and the shared step count
    (the moments of a parameter not stepped yet are left out)."""
    moments: dict[str, Any] = {"step": 0.0, "exp_avg": {}, "exp_avg_sq": {}}
    for name, p in named:
        if state := optimizer.state.get(p):
            moments["step"] = float(state["step"])
            moments["exp_avg"][name] = state["exp_avg"][k].clone()
            moments["exp_avg_sq"][name] = state["exp_avg_sq"][k].clone()
    return moments


@torch.no_grad()
def load_optimizer_member_state(
    optimizer: torch.optim.Optimizer, named: Sequence[tuple[str, torch.Tensor]], k: int, moments: dict
) -> None:
    """The inverse of :func:`optimizer_member_state` (a population resumes in lockstep, so every
    member carries the same step count)."""
    for name, p in named:
        if name not in moments["exp_avg"]:
            continue
        state = optimizer.state.setdefault(p, {})
        if not state:
            state.update(step=torch.tensor(0.0), exp_avg=torch.zeros_like(p), exp_avg_sq=torch.zeros_like(p))
        state["step"].fill_(moments["step"])
        state["exp_avg"][k].copy_(moments["exp_avg"][name])
        state["exp_avg_sq"][k].copy_(moments["exp_avg_sq"][name])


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

    The arithmetic is torch's own fused Adam kernel (``torch._fused_adam_``, what
    ``torch.optim.Adam(fused=True)`` and its functional form ``torch.optim.adam.adam`` run);
    what this class leaves out is their per-step bookkeeping, which cost three times the kernel
    itself here (97 µs for the ``Optimizer``, 31 µs for the functional form, 10 µs for the
    kernel and the step count, per step of a 64-64 DQN: ``docs/benchmarks.md``). The kernel
    reads one step count per tensor; every tensor shares one here (they always step together),
    so the count is advanced by one op instead of one per tensor. :meth:`step` takes the loss and
    differentiates it with ``torch.autograd.grad`` with respect to these parameters only, so no
    ``.grad`` is accumulated anywhere (the DDPG actor's loss runs through the critic without
    touching the critic's gradients) and nothing needs zeroing; :meth:`apply` takes gradients
    computed elsewhere (:meth:`BatchedMLP.gradients`).
    """

    def __init__(
        self, nets: Sequence[BatchedMLP], lr: float, betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8
    ) -> None:
        self.nets = list(nets)
        self.params: list[torch.Tensor] = [p for n in self.nets for p in parameters_in_order(n)]
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self.step_count = torch.tensor(0.0, device=self.params[0].device)  # the fused kernel's, where the parameters are
        self._steps = [self.step_count] * len(self.params)

    def step(self, loss: torch.Tensor) -> None:
        """One Adam step on the gradient of ``loss`` (a scalar)."""
        self.apply(list(torch.autograd.grad(loss, self.params)))

    def apply(self, grads: list[torch.Tensor]) -> None:
        """One Adam step on ``grads``, one per parameter in this optimizer's order (what
        :meth:`BatchedMLP.gradients` returns for a single network)."""
        with torch.no_grad():
            self.step_count.add_(1.0)
            torch._fused_adam_(
                self.params,
                # The kernel reads each gradient's memory in its parameter's order: a transposed
                # gradient (one autograd returns for a weight used transposed) would be read
                # wrongly without an error. Contiguous ones pass through as they are.
                [g.contiguous() for g in grads],
                self.exp_avg,
                self.exp_avg_sq,
                [],
                self._steps,
                lr=self.lr,
                beta1=self.betas[0],
                beta2=self.betas[1],
                weight_decay=0.0,
                eps=self.eps,
                amsgrad=False,
                maximize=False,
            )

    def _slices(self, net: BatchedMLP) -> slice:
        start = sum(len(parameters_in_order(n)) for n in self.nets[: self.nets.index(net)])
        return slice(start, start + len(parameters_in_order(net)))

    def member_state(self, net: BatchedMLP, k: int) -> dict[str, object]:
        """Member ``k``'s moment estimates for ``net`` (plain layout) and the step count."""
        s = self._slices(net)
        return {
            "step": float(self.step_count),
            "exp_avg": member_view(net, k, self.exp_avg[s]),
            "exp_avg_sq": member_view(net, k, self.exp_avg_sq[s]),
        }

    def load_member_state(self, net: BatchedMLP, k: int, saved: dict) -> None:
        """Restores what :meth:`member_state` saved into member ``k``'s slice (a population
        resumes in lockstep, so every member carries the same step count)."""
        s = self._slices(net)
        load_member_view(net, k, self.exp_avg[s], saved["exp_avg"])
        load_member_view(net, k, self.exp_avg_sq[s], saved["exp_avg_sq"])
        self.step_count.fill_(float(saved["step"]))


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
