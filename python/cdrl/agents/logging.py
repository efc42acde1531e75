"""Training logs: a CSV file per run (and TensorBoard scalars, when asked and installed)."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any


class RunLogger:
    """Appends one row per log call to ``DIR/log.csv``; columns are fixed by the first row."""

    def __init__(self, directory: str | Path, tensorboard: bool = False) -> None:
        self.path = Path(directory) / "log.csv"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._columns: list[str] | None = None
        if self.path.exists():
            with self.path.open() as f:
                header = f.readline().strip()
            self._columns = header.split(",") if header else None
        self._writer: Any = None
        if tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter
            except ImportError as e:
                raise RuntimeError("TensorBoard logging needs the tensorboard package: pip install 'cdrl[tensorboard]'") from e
            self._writer = SummaryWriter(str(self.path.parent / "tensorboard"))

    def log(self, row: dict[str, float]) -> None:
        """Writes ``row`` (its keys must match the first row's)."""
        if self._columns is None:
            self._columns = list(row)
            with self.path.open("w", newline="") as f:
                csv.writer(f).writerow(self._columns)
        with self.path.open("a", newline="") as f:
            csv.writer(f).writerow([row.get(c, "") for c in self._columns])
        if self._writer is not None:
            step = int(row.get("env_steps", 0))
            for key, value in row.items():
                if key != "env_steps" and value == value:  # skip NaN
                    self._writer.add_scalar(key.replace("_", "/", 1), value, step)

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()


def read_log(path: str | Path) -> dict[str, list[float]]:
    """A ``log.csv`` as columns of floats (empty cells become NaN)."""
    with Path(path).open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    return {k: [float(r[k]) if r[k] not in ("", None) else float("nan") for r in rows] for k in rows[0]}
