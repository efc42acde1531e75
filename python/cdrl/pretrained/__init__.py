"""The shipped CDRL agents (see ``TRAINING.md`` beside this file for how they were trained)."""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).parent
AGENTS = {"ddpg": "ddpg.pt", "dqn": "dqn.pt"}


def path_of(name: str) -> Path:
    """The checkpoint of a shipped agent: ``"ddpg"`` (CDRL-DDPG) or ``"dqn"`` (CDRL-DQL)."""
    if name not in AGENTS:
        raise ValueError(f"unknown shipped agent {name!r}; expected one of {', '.join(AGENTS)}")
    path = _HERE / AGENTS[name]
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing; train it with `cdrl reproduce --train`")
    return path


def log_of(name: str) -> Path:
    """The training log (CSV) of a shipped agent."""
    return _HERE / f"{name}_log.csv"
