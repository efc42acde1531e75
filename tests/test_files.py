"""Atomic writes: a failed write leaves the previous file as it was and no temporary file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cdrl import files


def test_a_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    target = tmp_path / "result.json"
    files.write_text(target, "old")

    def half_then_fail(tmp: Path) -> None:
        tmp.write_text("new but incomplete")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        files.write_with(target, half_then_fail)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_written_files_are_ordinary_files(tmp_path: Path) -> None:
    p = files.write_npz(tmp_path / "deep" / "series.npz", {"a": np.arange(3)})
    np.testing.assert_array_equal(np.load(p)["a"], np.arange(3))
    umask = os.umask(0)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask
