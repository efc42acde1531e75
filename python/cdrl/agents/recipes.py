"""The shipped agents' recipes (``pretrained.AGENTS``) as configs, trainings and the ``cdrl
train`` command lines that reproduce them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from cdrl import scenarios
from cdrl.agents import train_options, trainers
from cdrl.pretrained import Recipe

#: Config fields that do not change what is learned (a command line leaves them out).
UNRECORDED = ("seed", "tensorboard")
#: Config fields that say where the recipe's arithmetic runs, not what it is: a run that
#: differs from its recipe in them is still its recipe's (:func:`departures`), and its command
#: line names them as it was trained (:func:`command`). ``device``: a GPU runs the same fp32
#: arithmetic in other kernels and draws from other streams, as a CPU run of another seed
#: would; ``compile``: inductor's fused kernels run the same arithmetic up to rounding
#: (``precision``, which changes the arithmetic itself, is part of the recipe).
WHERE_IT_RAN = ("device", "compile")


def config(recipe: Recipe) -> Any:
    """The recipe's trainer config: the trainer's defaults with the recipe's options set."""
    return trainers()[recipe.algo].config(**recipe.options)


def trains_dense(recipe: Recipe) -> bool:
    """Whether the recipe trains on a dense scenario (docs/model.md §10): its agent is meant for
    any number of track slots, and the dense cases are among its tests; a mixture does where any
    part is dense."""
    return any(part in scenarios.DENSE_NAMES for part in scenarios.parts_of(str(config(recipe).scenario)))


def train(recipe: Recipe, out: Path, seeds: list[int]) -> list[Path]:
    """Trains ``seeds`` of the recipe into ``out/seed_<s>/``; returns the checkpoints."""
    return trainers()[recipe.algo].train(config(recipe), out, seeds=seeds)


def flags() -> dict[str, str]:
    """The ``cdrl train`` option of every config field that has one (``agents.options``)."""
    return {name: opt.flag for name, opt in train_options().items() if name not in UNRECORDED}


def departures(recipe: Recipe, trained: dict[str, Any]) -> list[str]:
    """The config fields in which ``trained`` (a checkpoint's config, as a dict) departs from
    the recipe (the trainer's defaults with the recipe's options), those that change nothing
    learned and those of :data:`WHERE_IT_RAN` left out: a run with none is the recipe's."""
    wanted = config(recipe).to_dict()
    # A field newer than the checkpoint reads as its default (what the run trained with).
    return sorted(k for k, v in wanted.items() if k not in UNRECORDED + WHERE_IT_RAN and trained.get(k, v) != v)


def command(recipe: Recipe, name: str, seeds: str, trained: dict[str, Any]) -> str:
    """The ``cdrl train`` command line that trained config ``trained`` (a checkpoint's, as a
    dict) into ``runs/<name>``: every option whose field differs from the trainer's default (the
    recipe's options among them). ``ValueError`` if ``trained`` differs from the default in a
    field no option sets."""
    default = trainers()[recipe.algo].config().to_dict()
    differ = {k for k, v in default.items() if k not in UNRECORDED and trained.get(k, v) != v}
    named = flags()
    if unset := sorted(differ - named.keys()):
        raise ValueError(f"{name}'s run was not trained with its recipe: {', '.join(unset)} differ from it")
    shown = {k: "none" if trained[k] is None else trained[k] for k in differ}
    options = "".join(f" --{flag} {shown[k]}" for k, flag in named.items() if k in shown)
    return f"cdrl train --algo {recipe.algo}{options} --seeds {seeds} --out runs/{name}"
