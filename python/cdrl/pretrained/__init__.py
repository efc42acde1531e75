"""The shipped CDRL agents: several training seeds of each (see ``TRAINING.md`` beside this file
for how they were trained). ``<name>/seed_<s>.pt`` is seed s of the agent :data:`AGENTS` names
(``ddpg``: CDRL-DDPG, ``dqn``: CDRL-DQL, ``cem-oa``: CEM-OA, our extra row beyond the paper,
``set``: CDRL-SET, the agent for any number of track slots),
each with its training log ``seed_<s>_log.csv``; the files hold the policy only
(``agents.export_policy``)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).parent


@dataclass(frozen=True)
class Recipe:
    """How a shipped agent is trained: its trainer and the config fields it sets beyond the
    trainer's defaults (each a ``cdrl train`` option). Plain data: ``cdrl.agents.recipes``
    makes its config, trains it and writes its command line."""

    title: str
    """Its name in tables."""
    algo: str
    """The trainer (a key of ``cdrl.agents.trainers()``: ``"ddpg"``, ``"dqn"``, ``"cem-oa"``)."""
    options: dict[str, Any] = field(default_factory=dict)
    """Config fields beyond the trainer's defaults."""


#: The shipped agents by name (their folders here), in the order tables show them.
AGENTS = {
    "ddpg": Recipe("CDRL-DDPG", "ddpg"),
    "dqn": Recipe("CDRL-DQL", "dqn"),
    "cem-oa": Recipe("CEM-OA", "cem-oa"),
    "set": Recipe("CDRL-SET", "set-ddpg"),
}


def _check(name: str) -> Path:
    if name not in AGENTS:
        raise ValueError(f"unknown shipped agent {name!r}; expected one of {', '.join(AGENTS)}")
    return HERE / name


def seeds_of(name: str) -> list[int]:
    """The shipped seeds of agent ``name`` (a key of :data:`AGENTS`), in order."""
    found = [re.fullmatch(r"seed_(\d+)\.pt", p.name) for p in _check(name).glob("seed_*.pt")]
    seeds = sorted(int(m.group(1)) for m in found if m)
    if not seeds:
        raise FileNotFoundError(f"no shipped {name} agents in {HERE / name}; train them with `cdrl reproduce --train`")
    return seeds


def path_of(name: str, seed: int | None = None) -> Path:
    """The checkpoint of shipped seed ``seed`` (default: the first shipped seed)."""
    s = seeds_of(name)[0] if seed is None else seed
    path = _check(name) / f"seed_{s}.pt"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing; shipped seeds of {name}: {seeds_of(name)}")
    return path


def log_of(name: str, seed: int) -> Path:
    """The training log (CSV) of shipped seed ``seed``."""
    return _check(name) / f"seed_{seed}_log.csv"
