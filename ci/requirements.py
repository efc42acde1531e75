"""Prints the requirements pyproject.toml declares for cdrl and the extras named on the command
line, one per line, for ``uv pip install -r`` (or ``pip install -r``).

The Makefile installs them before ``maturin develop --release`` builds and installs cdrl itself:
``pip install -e .[dev]`` would build the extension once more through maturin's build backend
(a second release build of the Rust core, about 70 s on a 2-core host) only for ``maturin
develop`` to rebuild it.
"""

from __future__ import annotations

import re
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
    return [*project["dependencies"], *dict.fromkeys(r for extra in extras for r in extra_requirements(project, extra))]


def extra_requirements(project: dict, extra: str) -> list[str]:
    """An extra's requirements, with its references to the project's own extras (``cdrl[docs]``
    in ``dev``, as pip reads them) replaced by theirs: an installer given the list would look
    for cdrl itself on the package index."""
    own = re.compile(rf"{re.escape(project['name'])}\[(?P<extras>[^\]]+)\]$")
    out = []
    for requirement in project["optional-dependencies"][extra]:
        match = own.match(requirement.replace(" ", ""))
        if match:
            out += [r for name in match["extras"].split(",") for r in extra_requirements(project, name)]
        else:
            out.append(requirement)
    return out


if __name__ == "__main__":
    print("\n".join(requirements(sys.argv[1:])))
