"""Command-line arguments declared as dataclass fields: a command's options are one dataclass
(``cli.py`` declares one per ``cdrl`` subcommand), each field declared with :func:`arg` (its
help line, and where needed its flag, metavar, choices, whether it is positional and whether
it names an output folder), and :func:`add_arguments` makes the parser's arguments from it: the
flag from the field's name, the type from its annotation, required where there is no default.
What a command takes is then read in one place, its fields, which ``main`` checks (the output
folders, :func:`outputs`) and the command reads (``args.<field>``).

``cdrl train``'s trainer options are made from the trainers' configs instead
(:mod:`cdrl.agents.options`): one option may belong to several configs with different defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_KEY = "cdrl.argument"


@dataclass(frozen=True)
class ArgumentSpec:
    """How a command's field reads on the command line."""

    help: str
    """Its line in ``--help``."""
    flag: str | None = None
    """The option's name without ``--`` (default: the field's name with ``-`` for ``_``)."""
    metavar: str | None = None
    """The value's placeholder in ``--help``."""
    choices: tuple[str, ...] | None = None
    """The values allowed."""
    positional: bool = False
    """A positional argument rather than an option."""
    output: bool = False
    """A folder the command writes: checked writable before any work starts."""


def arg(
    default: Any = dataclasses.MISSING,
    *,
    help: str,
    flag: str | None = None,
    metavar: str | None = None,
    choices: Any = None,
    positional: bool = False,
    output: bool = False,
) -> Any:
    """A command's field (see the module docs); without ``default`` the argument is required.
    A ``list`` default is copied per use."""
    if not help.strip():
        raise TypeError("a command-line argument needs a help line")
    spec = ArgumentSpec(help, flag, metavar, None if choices is None else tuple(choices), positional, output)
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata={_KEY: spec})
    return dataclasses.field(default=default, metadata={_KEY: spec})


def _spec(f: dataclasses.Field[Any]) -> ArgumentSpec:
    if _KEY not in f.metadata:
        raise TypeError(f"{f.name} is no command-line argument (declare it with cdrl.arguments.arg)")
    return f.metadata[_KEY]


def _base(annotation: Any) -> Any:
    """The annotation without ``| None`` (a ``None`` default means "not given")."""
    args = typing.get_args(annotation)
    if isinstance(annotation, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        if len(rest) != 1:
            raise TypeError(f"an argument is one type or that type | None, not {annotation}")
        return rest[0]
    return annotation


def _own_fields_first(command: type) -> list[dataclasses.Field[Any]]:
    """The fields of ``command`` in ``--help``'s order: its own first (a command's own options
    before those it shares through a base class), then each base class's, nearest first."""
    fields = {f.name: f for f in dataclasses.fields(command)}
    order: list[str] = []
    for cls in command.__mro__:
        order += [name for name in vars(cls).get("__annotations__", {}) if name in fields and name not in order]
    return [fields[name] for name in order]


def add_arguments(parser: argparse.ArgumentParser, command: type) -> None:
    """Adds one argument to ``parser`` per field of the dataclass ``command``, in order: ``bool``
    fields (default ``False``) are flags, ``list[T]`` fields take one or more values, ``Path``,
    ``int``, ``float`` and ``str`` fields one; a field without a default is required."""
    hints = typing.get_type_hints(command)
    for f in _own_fields_first(command):
        spec = _spec(f)
        annotation = _base(hints[f.name])
        has_default = f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        default = f.default if f.default is not dataclasses.MISSING else None
        if f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        kwargs: dict[str, Any] = {"help": spec.help}
        if annotation is bool:
            if default is not False:
                raise TypeError(f"{command.__name__}.{f.name}: a flag is False unless given")
            kwargs["action"] = "store_true"
        else:
            element = typing.get_args(annotation)[0] if typing.get_origin(annotation) is list else annotation
            if element not in (int, float, str, Path):
                raise TypeError(f"{command.__name__}.{f.name}: an argument is int, float, str, Path, bool or a list")
            kwargs["type"] = element
            if element is not annotation:
                kwargs["nargs"] = "+"
            if spec.metavar is not None:
                kwargs["metavar"] = spec.metavar
            if spec.choices is not None:
                kwargs["choices"] = spec.choices
        if spec.positional:
            parser.add_argument(f.name, **kwargs)
            continue
        kwargs["dest"] = f.name
        if has_default:
            kwargs["default"] = default
        else:
            kwargs["required"] = True
        parser.add_argument("--" + (spec.flag or f.name.replace("_", "-")), **kwargs)


def outputs(command: type) -> tuple[str, ...]:
    """The fields of ``command`` that name a folder it writes."""
    return tuple(f.name for f in dataclasses.fields(command) if _spec(f).output)
