"""Compiling a trainer's update (``--compile``): its gradient computations through ``torch.compile``.

A small network's update on a CPU is a few hundred op dispatches, and about half of its time is
the work between the matmuls: casts, ReLUs and their masks, the losses' derivatives, each a
separate pass over memory and a separate call (docs/benchmarks.md). CDRL-DDPG and CDRL-DQL write
their gradients by hand (:meth:`~cdrl.agents.batched.BatchedMLP.gradients`), so each
update's arithmetic is a pure function of tensors with no autograd graph in it; with
``compile = True`` the trainer hands those functions to ``torch.compile`` (inductor), which fuses
the elementwise work into a few C++ loops around oneDNN's matmuls. Sampling the replay, Adam and
the Polyak averages stay as they are (one fused kernel each already).

Costs and limits:

- The first update of a process compiles: tens of seconds on two cores (inductor caches the
  kernels on disk, so a later process with the same shapes compiles in a few seconds). A short
  run can be slower compiled than not; ``benches/bench_vs_sb3.py`` counts the compile in.
- It needs a C++ compiler (``g++`` or ``clang++``): refused in one line without one.
- The arithmetic is the eager update's up to rounding (inductor fuses and reorders), so a
  compiled fp32 run is not the eager run bit for bit; like ``--device`` it says where a run ran,
  not what its recipe is (``cdrl ship`` takes it and writes ``--compile`` into the command line).
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import torch

from cdrl.agents.options import option

F = TypeVar("F", bound=Callable[..., Any])

#: The C++ compilers inductor's CPU backend can build its kernels with.
COMPILERS = ("g++", "clang++", "c++")


def check_compile(enabled: bool) -> None:
    """``ValueError`` when ``enabled`` and this machine has no C++ compiler for inductor."""
    if enabled and not any(shutil.which(c) for c in COMPILERS):
        raise ValueError(
            "--compile needs a C++ compiler for torch's inductor (g++ or clang++), and none is on the PATH: "
            "install one, or train without --compile"
        )


def compiled(fn: F, enabled: bool) -> F:
    """``fn`` through ``torch.compile`` (one graph, static shapes) when ``enabled``; else ``fn``."""
    if not enabled:
        return fn
    return torch.compile(fn, fullgraph=True, dynamic=False)  # type: ignore[return-value]


@dataclass
class CompileOption:
    """The ``compile`` field of a trainer whose update can be compiled (a base class, so that the
    option is declared once; the configs' ``validate`` call :func:`check_compile`)."""

    compile: bool = option(False, "compile the update's gradient computations with torch.compile (inductor; faster on long runs)")
    """Run the update's pure-tensor parts (the TD target, each network's loss and hand-written
    gradients) through ``torch.compile``: the same arithmetic up to rounding, the elementwise
    work fused, a compile of tens of seconds at the first update (:mod:`cdrl.agents.compilation`)."""
