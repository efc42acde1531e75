"""Checkpoint files, safe to load and to lose.

A file is a header line ``cdrl-checkpoint <format> <sha256>`` followed by a ``torch.save``
payload of plain data and tensors (state dicts, numbers, strings, lists): no pickled objects.

* **Loading runs no code**: the payload is read with ``torch.load(weights_only=True)``, which
  refuses anything but tensors and plain containers.
* **Corruption is an error**: the SHA-256 of the payload must match the header, so a truncated,
  zeroed or edited file fails with :class:`CheckpointError` instead of loading silently.
* **Saving is atomic**: the file is written to a temporary file in the same folder, flushed and
  fsynced, then renamed over the old one, so a crash or a full disk during a save leaves the
  previous checkpoint intact.
* **No GPU needed**: every tensor is saved on the CPU, whatever device trained it (``--device
  cuda``), and loaded onto the CPU.
"""

from __future__ import annotations

import hashlib
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from cdrl.files import write_atomic

FORMAT_VERSION = 2
MAGIC = b"cdrl-checkpoint"


class CheckpointError(ValueError):
    """A file that is not a readable cdrl checkpoint (wrong format, corrupted, unsafe content)."""


def on_cpu(data: Any) -> Any:
    """``data`` (plain data and tensors, in dicts, lists and tuples) with every tensor on the CPU;
    a tensor already there is itself, so a CPU payload is saved as it was."""
    if isinstance(data, torch.Tensor):
        return data.cpu()
    if isinstance(data, dict):
        return {k: on_cpu(v) for k, v in data.items()}
    if isinstance(data, list):
        return [on_cpu(v) for v in data]
    if isinstance(data, tuple):
        return tuple(on_cpu(v) for v in data)
    return data


def save(path: str | Path, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` (plain data and tensors, any tensor moved to the CPU) atomically to ``path``."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    torch.save(on_cpu(payload), buffer)
    body = buffer.getvalue()
    header = b"%s %d %s\n" % (MAGIC, FORMAT_VERSION, hashlib.sha256(body).hexdigest().encode())
    write_atomic(p, header + body)
    return p


#: What only resuming needs: a policy file (:func:`export_policy`) leaves these out.
TRAINING_ONLY = ("networks", "optimizers", "generator")


def save_run(
    path: str | Path,
    *,
    algo: str,
    config: dict[str, Any],
    seed: int,
    env_steps: int,
    updates: int,
    wall_s: float,
    **state: Any,
) -> Path:
    """Writes one seed's training checkpoint, the one layout every trainer writes: its trainer
    (``algo``, a key of ``agents.trainers()``), config (as a dict), seed, counters (env steps
    collected, updates or generations made, wall time in s) and ``state``, the trainer's own
    entries (``networks``, ``optimizers``, ``generator`` for resuming, whatever its policy reads)."""
    return save(
        path,
        {"algo": algo, "config": config, "seed": seed, "env_steps": env_steps, "updates": updates, "wall_s": wall_s, **state},
    )


def load(path: str | Path) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save`; raises :class:`CheckpointError` for any other
    file (older formats included: retrain or re-export them)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no checkpoint at {p}")
    raw = p.read_bytes()
    header, newline, body = raw.partition(b"\n")
    fields = header.split(b" ")
    if not newline or len(fields) != 3 or fields[0] != MAGIC:
        raise CheckpointError(f"{p} is not a cdrl checkpoint (format {FORMAT_VERSION})")
    if fields[1] != str(FORMAT_VERSION).encode():
        raise CheckpointError(
            f"{p} is a cdrl checkpoint of format {fields[1].decode(errors='replace')}, this cdrl reads {FORMAT_VERSION}"
        )
    if hashlib.sha256(body).hexdigest().encode() != fields[2]:
        raise CheckpointError(f"{p} is corrupted (its checksum does not match its contents)")
    try:
        data = torch.load(io.BytesIO(body), map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises UnpicklingError, RuntimeError, ... for unsafe or bad payloads
        raise CheckpointError(f"{p}: unreadable checkpoint payload ({type(e).__name__})") from e
    if not isinstance(data, dict) or "algo" not in data:
        raise CheckpointError(f"{p} holds no cdrl training state")
    return data


def export_policy(source: str | Path, target: str | Path, keep: Sequence[str]) -> Path:
    """Writes the policy part of training checkpoint ``source`` to ``target``: the networks
    ``keep`` names (the acting ones, its trainer's ``acting_networks``: :func:`cdrl.agents.export_policy`
    looks them up), scaling and provenance (config, seed, counters), without critics, target
    networks, optimizer moments or generator state. A policy file evaluates like its training
    checkpoint but cannot resume training."""
    state = load(source)
    policy = {k: v for k, v in state.items() if k not in TRAINING_ONLY}
    policy["networks"] = {k: state["networks"][k] for k in keep}
    policy["policy_only"] = True
    return save(target, policy)
