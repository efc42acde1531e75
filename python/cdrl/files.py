"""Writing files so that a crash, a full disk or Ctrl-C never leaves half a file: every file the
package writes goes through :func:`write_atomic` (a temporary file in the same folder, flushed
and fsynced, then renamed over the target), so a reader sees the old file or the new one."""

from __future__ import annotations

import io
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def write_with(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Replaces ``path`` by what ``write(tmp)`` writes to a temporary path beside it, once that
    is complete and on disk; creates the parent folder. For writers that want a path (pyarrow)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
    tmp = Path(name)
    try:
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; these are ordinary files
        write(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return p


def write_atomic(path: str | Path, data: bytes) -> Path:
    """Replaces ``path`` by ``data`` all at once."""
    return write_with(path, lambda tmp: tmp.write_bytes(data))


def write_text(path: str | Path, text: str) -> Path:
    """:func:`write_atomic` for UTF-8 text."""
    return write_atomic(path, text.encode())


def write_npz(path: str | Path, arrays: dict[str, Any]) -> Path:
    """:func:`write_atomic` for a compressed ``.npz`` of ``arrays``."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return write_atomic(path, buffer.getvalue())
