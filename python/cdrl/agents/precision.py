"""The arithmetic of a trainer's networks: fp32, or bf16 matmuls where the CPU has them.

A population's update is bound by its small matmuls (docs/benchmarks.md). With
``precision = "bf16"`` every :class:`~cdrl.agents.batched.BatchedMLP` of the trainer runs its
hidden layers in bf16 (oneDNN's kernels, which accumulate in fp32 and round each product to
bf16: the input, the weights, the biases and the hidden activations in bf16, as autocast runs a
linear layer) and its last layer in fp32, so the outputs a TD target or a sigmoid reads are not
rounded to bf16; the parameters, Adam's moments, the gradients handed to Adam, the losses and the
replay stay fp32: mixed precision with fp32 master weights, and the policy a checkpoint holds is
fp32 and acts in fp32. Only a CPU with native bf16 instructions (AVX512_BF16, or AMX) runs
bf16 faster than fp32; elsewhere the kernels emulate it, several times slower, so the option
is refused there. On a GPU (``--device cuda``, ``agents.device``) the same products run in
cuBLAS's bf16 kernels, which need compute capability 8.0 (Ampere) or newer: the option is
refused on an older card, whatever the CPU.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from cdrl.agents.device import native_cuda_bf16
from cdrl.agents.options import option

#: The precisions a gradient trainer offers.
PRECISIONS = ("fp32", "bf16")
#: The CPU flags (Linux's /proc/cpuinfo) that mean native bf16 matmuls.
NATIVE_BF16_FLAGS = ("avx512_bf16", "amx_bf16")


@functools.cache
def cpu_flags() -> frozenset[str]:
    """This machine's CPU flags (empty where ``/proc/cpuinfo`` is not there to read)."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return frozenset()
    flags: set[str] = set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "flags":
            flags.update(value.split())
    return frozenset(flags)


def native_bf16() -> bool:
    """Whether this CPU multiplies bf16 natively (AVX512_BF16 or AMX)."""
    return bool(cpu_flags() & set(NATIVE_BF16_FLAGS))


def check_precision(precision: str, device: str = "cpu") -> None:
    """``ValueError`` unless ``precision`` is one of :data:`PRECISIONS` and runs natively on
    ``device`` (a valid one: :func:`cdrl.agents.device.check_device` first)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    if precision == "bf16" and device != "cpu":
        if not native_cuda_bf16(device):
            raise ValueError(
                f"precision bf16 on --device {device} needs a GPU of compute capability 8.0 (Ampere) or newer; "
                "this one emulates bf16: train with --precision fp32"
            )
        return
    if precision == "bf16" and not native_bf16():
        raise ValueError(
            "precision bf16 needs a CPU with native bf16 matmuls (AVX512_BF16 or AMX); this one has "
            "neither, and its emulated bf16 is slower than fp32: train with --precision fp32"
        )


def compute_dtype(precision: str) -> torch.dtype | None:
    """The dtype :meth:`~cdrl.agents.batched.BatchedMLP.compute_in` takes for ``precision``
    (``None``: fp32 throughout)."""
    return torch.bfloat16 if precision == "bf16" else None


def precision_option() -> Any:
    """The ``precision`` field of a gradient trainer's config, the ``cdrl train`` option declared
    once for every trainer that has it."""
    return option(
        "fp32",
        "the networks' hidden layers: fp32, or bf16 with fp32 weights and accumulation "
        "(CPUs with AVX512_BF16 or AMX, GPUs from Ampere on)",
        choices=PRECISIONS,
    )


@dataclass
class PrecisionOption:
    """The ``precision`` field of a gradient trainer's config (a base class, so that the option
    is declared once for every trainer that has it; its ``validate`` calls
    :func:`check_precision`)."""

    precision: str = precision_option()
    """The networks' hidden layers: ``fp32``, or ``bf16`` (products, activations) with fp32
    weights, moments, accumulation and output layers where the CPU has native bf16 (with
    ``--device cuda``: where the GPU does, compute capability 8.0 or newer). The shipped
    recipes' is fp32."""
