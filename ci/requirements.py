"""Prints the requirements pyproject.toml declares for cdrl and the extras named on the command
line, one per line, for ``uv pip install -r`` (or ``pip install -r``).

The Makefile installs them before ``maturin develop --release`` builds and installs cdrl itself:
``pip install -e .[dev]`` would build the extension once more through maturin's build backend
(a second release build of the Rust core, about 70 s on a 2-core host) only for ``maturin
develop`` to rebuild it.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path


def requirements(extras: list[str]) -> list[str]:
    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    optional = project.get("optional-dependencies", {})
    unknown = sorted(set(extras) - set(optional))
    if unknown:
        known = ", ".join(sorted(optional))
        raise SystemExit(f"ci/requirements.py: no extra {', '.join(unknown)} in pyproject.toml; it has {known}")
    return [*project["dependencies"], *(r for extra in extras for r in optional[extra])]


if __name__ == "__main__":
    print("\n".join(requirements(sys.argv[1:])))
