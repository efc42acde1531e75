"""Where a gradient trainer's tensors live: the CPU, or a CUDA GPU (``--device cuda``).

The Rust batch of radars runs on the CPU whatever the device. With ``device = "cuda"`` the
trainer's networks, Adam's moments, the replay buffers, the n-step windows, the members' random
generators and every update live on the GPU, and the host and the GPU exchange one copy each
way per vector step (:class:`Transfer`): what the trainer reads of the step (the scaled next
observations, their masks, which steps are transitions, the scaled rewards) goes to the GPU in
one copy when the step is stored, and the next actions come back in one copy when they are
chosen (the next step's observations are the ones stored, so acting copies nothing in). The
held-out evaluations during training run on the same device, one copy each way per slot.

Checkpoints hold CPU tensors whatever the device (:func:`cdrl.agents.checkpoint.save`), so a
shipped file does not need a GPU, and the policies they load act on the CPU.

Random streams: each member's generator is one of its device's (torch's CPU generator, or
CUDA's Philox), seeded alike; a CUDA run draws other numbers than a CPU run of the same seed, so
it learns differently in the draws as well as in the kernels' rounding, and it resumes on a CUDA
device only. ``device = "cpu"`` (the default) computes what the trainers computed before the
option existed, bit for bit (``tests/test_device.py``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
import torch

#: The devices a gradient trainer offers (``cuda:N`` names one GPU of several).
DEVICES = ("cpu", "cuda")
_NAME = re.compile(r"cpu|cuda(:[0-9]+)?")
#: Every array :meth:`Transfer.to_device` packs starts at a multiple of this many bytes (the
#: widest element, float64 or int64), so that each is a plain view of the copied buffer.
_ALIGN = 8


def check_device(device: object) -> None:
    """``ValueError`` unless ``device`` is ``cpu``, or ``cuda`` (``cuda:N``) where torch sees
    that GPU."""
    if not isinstance(device, str) or not _NAME.fullmatch(device):
        raise ValueError(f"device must be one of {', '.join(DEVICES)} (or cuda:N), got {device!r}")
    if device == "cpu":
        return
    if not torch.cuda.is_available():
        raise ValueError(f"--device {device}: torch sees no CUDA device on this machine (train with --device cpu)")
    index = torch.device(device).index
    if index is not None and index >= torch.cuda.device_count():
        raise ValueError(f"--device {device}: torch sees {torch.cuda.device_count()} CUDA device(s) here, numbered from 0")


def native_cuda_bf16(device: str) -> bool:
    """Whether the GPU ``device`` (``cuda``, ``cuda:N``) multiplies bf16 natively: compute
    capability 8.0 (Ampere) or newer; older cards emulate it."""
    return torch.cuda.get_device_capability(torch.device(device)) >= (8, 0)


@dataclass
class DeviceOption:
    """The ``device`` field of a gradient trainer's config (a base class, so that the option is
    declared once for every trainer that has it; the configs' ``validate`` call
    :func:`check_device`, then :func:`~cdrl.agents.precision.check_precision` on that device)."""

    device: str = "cpu"
    """Where the networks, Adam's moments, the replay and the updates live: ``cpu``, or ``cuda``
    (``cuda:N``) for a GPU that torch sees. The radars always run on the CPU; per vector step
    one copy goes to the device and one comes back (``agents.device``). Checkpoints hold CPU
    tensors either way and load on any machine. Not part of a recipe: a run trained on a GPU is
    its recipe's (``cdrl ship`` takes it), though it draws other random numbers than a CPU run
    of the same seed. With ``--precision bf16`` on a GPU, the matmuls run in bf16 with fp32
    accumulation as on a CPU, which needs compute capability 8.0 (Ampere) or newer rather than
    the CPU's AVX512_BF16 or AMX."""


class Transfer:
    """The copies between the host's numpy arrays and a trainer's ``device``: :meth:`to_device`
    moves several arrays in one host-to-device copy, :meth:`to_host` brings one tensor back.

    On the CPU neither copies (``pack`` false): the tensors share the arrays' memory
    (``torch.from_numpy``), as the trainers read them before the option existed. Elsewhere the
    arrays are packed byte for byte into one buffer, copied, and each returned as a view of the
    copy with its own dtype and shape; ``pack=True`` on the CPU runs the same packing (a test
    of it on a machine without a GPU)."""

    def __init__(self, device: str | torch.device = "cpu", pack: bool | None = None) -> None:
        self.device = torch.device(device)
        self.pack = self.device.type != "cpu" if pack is None else pack

    def to_device(self, *arrays: np.ndarray) -> list[torch.Tensor]:
        """The ``arrays`` as tensors on the device (their dtypes and shapes), in one copy."""
        if not self.pack:
            return [torch.from_numpy(a).to(self.device) for a in arrays]
        flat = [np.ascontiguousarray(a).reshape(-1).view(np.uint8) for a in arrays]
        starts = np.cumsum([0] + [-(-f.size // _ALIGN) * _ALIGN for f in flat])
        host = np.empty(int(starts[-1]), np.uint8)
        for f, start in zip(flat, starts[:-1], strict=True):
            host[start : start + f.size] = f
        copied = torch.from_numpy(host).to(self.device)
        return [
            copied[start : start + f.size].view(_torch_dtype(a.dtype)).view(a.shape)
            for a, f, start in zip(arrays, flat, starts[:-1], strict=True)
        ]

    def to_host(self, tensor: torch.Tensor) -> np.ndarray:
        """``tensor`` as a numpy array on the host (on the CPU, its own memory)."""
        return tensor.cpu().numpy()


def _torch_dtype(dtype: np.dtype) -> torch.dtype:
    """The torch dtype of numpy's ``dtype``."""
    return torch.from_numpy(np.empty(0, dtype)).dtype
