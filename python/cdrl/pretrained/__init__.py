"""The shipped CDRL agents: several training seeds of each (see ``TRAINING.md`` beside this file
for how they were trained). ``<name>/seed_<s>.pt`` is seed s of the agent :data:`AGENTS` names
(``ddpg``: CDRL-DDPG, ``dqn``: CDRL-DQL, ``cem_oa``: CEM-OA, our extra row beyond the paper),
each with its training log ``seed_<s>_log.csv``; the files hold the policy only
(``agents.checkpoint.export_policy``)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

HERE = Path(__file__).parent


@dataclass(frozen=True)
class Recipe:
    """How a shipped agent is trained: its trainer and the config fields it sets beyond the
    trainer's defaults (each a ``cdrl train`` option, :data:`TRAIN_OPTIONS`)."""

    title: str
    """Its name in tables."""
    algo: str
    """The trainer (``"ddpg"``, ``"dqn"`` or ``"cem-oa"``)."""
    options: dict[str, Any] = field(default_factory=dict)
    """Config fields beyond the trainer's defaults."""

    def config(self) -> Any:
        """The trainer's config with :attr:`options` set."""
        from cdrl.agents import trainers

        return trainers()[self.algo].config(**self.options)

    def train(self, out: Path, seeds: list[int]) -> list[Path]:
        """Trains ``seeds`` of this recipe into ``out/seed_<s>/``; returns the checkpoints."""
        from cdrl.agents import trainers

        return trainers()[self.algo].train(self.config(), out, seeds=seeds)

    def command(self, name: str, seeds: str, config: dict[str, Any]) -> str:
        """The ``cdrl train`` command line that trained ``config`` (a checkpoint's) into
        ``runs/<name>``: every ``cdrl train`` option whose field differs from the trainer's
        default (the recipe's options among them). ``ValueError`` if ``config`` differs from
        the trainer's default in a field no option sets."""
        default = Recipe(self.title, self.algo).config().to_dict()  # the trainer's own defaults
        differ = {k for k, v in default.items() if k not in UNRECORDED and config.get(k) != v}
        if unset := sorted(differ - TRAIN_OPTIONS.keys()):
            raise ValueError(f"{name}'s run was not trained with its recipe: {', '.join(unset)} differ from it")
        shown = {k: "none" if config[k] is None else config[k] for k in differ}
        flags = "".join(f" --{flag} {shown[k]}" for k, flag in TRAIN_OPTIONS.items() if k in shown)
        return f"cdrl train --algo {self.algo}{flags} --seeds {seeds} --out runs/{name}"


#: Config fields that ``cdrl train`` sets, by option name.
TRAIN_OPTIONS = {
    "scenario": "scenario",
    "total_steps": "steps",
    "num_envs": "num-envs",
    "eval_every": "eval-every",
    "warm_start": "warm-start",
    "critic_warmup": "critic-warmup",
    "max_track_fraction": "max-track-fraction",
    "base": "base",
    "observe_confirming": "observe-confirming",
}
#: Config fields that do not change what is learned.
UNRECORDED = ("seed", "tensorboard")


AGENTS = {
    "ddpg": Recipe("CDRL-DDPG", "ddpg"),
    "dqn": Recipe("CDRL-DQL", "dqn"),
    "cem_oa": Recipe("CEM-OA", "cem-oa"),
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
