"""Checkpoint files: networks, optimizers, scaling, counters and each env's λ, in one file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

FORMAT_VERSION = 1


def save(path: str | Path, payload: dict[str, Any]) -> Path:
    """Writes ``payload`` (plain data and state dicts) with the format version."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format_version": FORMAT_VERSION, **payload}, p)
    return p


def load(path: str | Path) -> dict[str, Any]:
    """Reads a checkpoint written by :func:`save`; refuses other formats."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"no checkpoint at {p}")
    data = torch.load(p, map_location="cpu", weights_only=False)
    if not isinstance(data, dict) or data.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{p} is not a cdrl checkpoint of format {FORMAT_VERSION}")
    return data
