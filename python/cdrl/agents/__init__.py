"""The constrained deep-RL agents: CDRL-DQL (shared per-target DQN) and CDRL-DDPG (one
centralized agent), trained one seed at a time or as a population of seeds in one process
(``agents.training``), their shared pieces (batched networks, replay, seeds, checkpoints,
logs), stable-baselines3 training on the same env, CEM-OA (``agents.cem_oa``: OA with a
learned per-slot tracking fraction, our row beyond the paper) and CDRL-SET (``agents.set_ddpg``).
These are the trainers of the shipped agents; a trainer outside the package (the repository's
``experiments/``: levers tried and not adopted) joins ``cdrl train`` and :func:`load` through
:func:`register`.

``cdrl.agents.load(path)`` turns any checkpoint into a policy for :func:`cdrl.evaluate`;
``cdrl.agents.load_seeds(path)`` loads every seed of a population run (``path/seed_*/``) or of a
shipped agent (``"ddpg"``, ``"dqn"``, ``"cem-oa"``).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cdrl import pretrained
from cdrl.policies import Policy

# The trainers and the checkpoint format import torch: the functions below import them when
# they need them, so that `import cdrl.agents` (the names users type, the command line's
# parser) stays free of torch.

if TYPE_CHECKING:
    from cdrl.agents.options import TrainOption


@dataclass(frozen=True)
class Trainer:
    """What one cdrl trainer provides, under the name its checkpoints store (``state["algo"]``)."""

    config: type
    """Its config class, a dataclass (fields as keyword arguments; those declared with
    ``agents.options.option`` are ``cdrl train`` options)."""
    train: Callable[..., list[Path]]
    """``train(config, out, seeds=None, resume=False, progress=True)``: trains ``seeds`` (a
    single run of ``config.seed`` into ``out`` when ``None``, else seed s into ``out/seed_s``),
    writing ``checkpoint.pt`` (``checkpoint.save_run``) and ``log.csv``; returns the checkpoints."""
    policy: Callable[[dict[str, Any]], Policy]
    """The policy of a loaded checkpoint."""
    acting_networks: tuple[str, ...]
    """The checkpoint's networks a policy file keeps (``export_policy``)."""
    effort: Callable[[dict[str, Any]], tuple[str, str]]
    """What a checkpoint's training took, in the trainer's own units: the work per seed and the
    wall time (``TRAINING.md``)."""
    finished: Callable[[dict[str, Any], Any], bool]
    """Whether a loaded checkpoint has done all the work ``config`` asks for, in the trainer's own
    units (so that resuming it would train nothing)."""


#: Trainers added by :func:`register`, by ``algo`` name, in the order registered.
_REGISTERED: dict[str, Trainer] = {}


def _package_trainers() -> dict[str, Trainer]:
    """The trainers of the package's agents (the shipped agents' rows), by ``algo`` name."""
    from cdrl.agents import cem_oa, ddpg, dqn, set_ddpg, training

    return {
        "ddpg": Trainer(ddpg.DDPGConfig, ddpg.train, ddpg.policy_from_checkpoint, ("actor",), training.effort, training.finished),
        "dqn": Trainer(dqn.DQNConfig, dqn.train, dqn.policy_from_checkpoint, ("q",), training.effort, training.finished),
        cem_oa.ALGO: Trainer(cem_oa.CemOaConfig, cem_oa.train, cem_oa.policy_from_checkpoint, (), cem_oa.effort, cem_oa.finished),
        set_ddpg.ALGO: Trainer(
            set_ddpg.SetDDPGConfig,
            set_ddpg.train,
            set_ddpg.policy_from_checkpoint,
            set_ddpg.ACTOR_PARTS,
            training.effort,
            training.finished,
        ),
    }


def trainers() -> dict[str, Trainer]:
    """Every cdrl trainer by its checkpoints' ``algo`` name: the package's, then those added by
    :func:`register` in this process. ``cdrl train``'s parser, :func:`load` and the sweeps read it
    when they run, not at import, so a trainer registered before them is one of theirs."""
    return _package_trainers() | _REGISTERED


def register(algo: str, trainer: Trainer) -> None:
    """Adds ``trainer`` under ``algo`` (the name its checkpoints store): from then on it is a
    ``cdrl train --algo`` value, its config's option fields are ``cdrl train`` options, and
    :func:`load` reads its checkpoints. A trainer outside the package (the repository's
    ``experiments/`` registers its trainers this way) needs no change to cdrl.
    ``ValueError`` if ``algo`` is taken (a cdrl trainer, an SB3 algorithm or one registered before)."""
    from cdrl.agents import sb3

    if not isinstance(trainer, Trainer):
        raise TypeError(f"register({algo!r}, ...) takes a cdrl.agents.Trainer, not {type(trainer).__name__}")
    if algo in trainers() or algo in sb3.ALGOS:
        raise ValueError(f"algorithm {algo!r} is already a trainer's name")
    _REGISTERED[algo] = trainer


def train_configs() -> dict[str, type]:
    """The config class of every ``cdrl train --algo`` value: the cdrl trainers', then SB3's."""
    from cdrl.agents import sb3

    return {name: t.config for name, t in trainers().items()} | dict.fromkeys(sb3.ALGOS, sb3.SB3Config)


def train_options() -> dict[str, TrainOption]:
    """Every ``cdrl train`` option, by config field (``agents.options``)."""
    from cdrl.agents.options import train_options as made_from

    return made_from(train_configs())


def load(path: str | Path) -> Policy:
    """The policy of a checkpoint written by a cdrl trainer (``.pt``, or a run folder holding
    ``checkpoint.pt``) or an SB3 run (``.zip``)."""
    p = Path(path)
    if p.is_dir():
        candidates = [p / "checkpoint.pt", p / "model.zip"]
        p = next((c for c in candidates if c.exists()), candidates[0])
    if p.suffix == ".zip":
        from cdrl.agents.sb3 import load_policy

        return load_policy(p)
    from cdrl.agents import checkpoint

    return _policy(checkpoint.load(p), p)


def export_policy(source: str | Path, target: str | Path) -> Path:
    """Writes the policy part of training checkpoint ``source`` to ``target``, keeping the
    networks its trainer acts with (:func:`cdrl.agents.checkpoint.export_policy`)."""
    from cdrl.agents import checkpoint

    keep = trainer_of(checkpoint.load(source), source).acting_networks
    return checkpoint.export_policy(source, target, keep)


def trainer_of(state: dict[str, Any], path: str | Path) -> Trainer:
    """The trainer that wrote checkpoint ``state`` (read from ``path``)."""
    from cdrl.agents import checkpoint

    known = trainers()
    if state["algo"] not in known:
        # A trainer outside the package writes checkpoints this version reads once it is registered.
        raise checkpoint.CheckpointError(
            f"{path}: unknown algorithm {state['algo']!r} (known: {', '.join(known)}; a trainer outside cdrl "
            "is known once registered with cdrl.agents.register, as `python -m experiments` does for the "
            "repository's experiments)"
        )
    return known[state["algo"]]


def _policy(state: dict[str, Any], path: Path) -> Policy:
    """The policy of checkpoint ``state``, read from ``path``."""
    from cdrl.agents import checkpoint

    trainer = trainer_of(state, path)
    try:
        return trainer.policy(state)
    except (KeyError, TypeError, ValueError, RuntimeError) as e:
        # A readable file whose content is not what this version's trainer writes (another
        # version's fields, a hand-edited rule): name the file, not the missing key's line.
        raise checkpoint.CheckpointError(
            f"{path}: not a {state['algo']} checkpoint this version can read ({type(e).__name__}: {e})"
        ) from e


def seed_folders(path: str | Path) -> list[tuple[int, Path]]:
    """``(seed, folder)`` of every ``path/seed_<s>/`` holding a checkpoint, by seed."""
    found = []
    for d in Path(path).glob("seed_*"):
        m = re.fullmatch(r"seed_(\d+)", d.name)
        if m and (d / "checkpoint.pt").exists():
            found.append((int(m.group(1)), d))
    return sorted(found)


def load_seeds(spec: str | Path) -> list[tuple[int, Policy]]:
    """Every seed's policy: a shipped agent's name (``"ddpg"``, ``"dqn"``, ``"cem-oa"``), a population run
    folder (``seed_*/checkpoint.pt``), or a single checkpoint (its own seed)."""
    from cdrl.agents import checkpoint

    if isinstance(spec, str) and spec in pretrained.AGENTS:
        return [(s, load(pretrained.path_of(spec, s))) for s in pretrained.seeds_of(spec)]
    folders = seed_folders(spec)
    if folders:
        return [(s, load(d)) for s, d in folders]
    p = Path(spec)
    file = p / "checkpoint.pt" if p.is_dir() else p
    state = checkpoint.load(file)
    seed = state.get("seed")
    if not isinstance(seed, int):
        raise checkpoint.CheckpointError(f"{file}: names no seed (an integer 'seed' entry)")
    return [(seed, _policy(state, file))]
