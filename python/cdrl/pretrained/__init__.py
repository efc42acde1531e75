"""The shipped CDRL agents: several training seeds of each (see ``TRAINING.md`` beside this file
for how they were trained). ``ddpg/seed_<s>.pt`` is seed s of CDRL-DDPG, ``dqn/seed_<s>.pt`` of
CDRL-DQL, each with its training log ``seed_<s>_log.csv``; the files hold the policy only
(``agents.checkpoint.export_policy``)."""

from __future__ import annotations

import re
from pathlib import Path

HERE = Path(__file__).parent
AGENTS = {"ddpg": "CDRL-DDPG", "dqn": "CDRL-DQL"}


def _check(name: str) -> Path:
    if name not in AGENTS:
        raise ValueError(f"unknown shipped agent {name!r}; expected one of {', '.join(AGENTS)}")
    return HERE / name


def seeds_of(name: str) -> list[int]:
    """The shipped seeds of ``"ddpg"`` (CDRL-DDPG) or ``"dqn"`` (CDRL-DQL), in order."""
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
