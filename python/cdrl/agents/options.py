"""The ``cdrl train`` options, made from the trainers' config fields.

Every config field is an option. A field declared with :func:`option` (in the config class or
any class it derives from: a subclass that only changes the default keeps the option) is one of
the recipe's options, listed first in ``--help`` with its own help line, flag and metavar; any
other field is an option too, under "every other config field", its help the first sentence of
the field's docstring. Each option is listed once, in :func:`train_options`, with the trainers
whose configs hold it and their defaults; ``cdrl train`` adds one argument per option, refuses
an option the chosen trainer lacks, and sets the fields given; ``cdrl ship`` writes a
checkpoint's config back as the same options (``pretrained.Recipe.command``). A new config field
is a new option — nothing else is kept in step by hand.

Why not a library such as ``tyro``: the options of several trainers share one ``cdrl train``
namespace (``--algo`` picks the trainer, one ``--steps`` means every trainer's ``total_steps``),
which is a union over configs rather than one config per subcommand; the generator is the few
lines below over :func:`dataclasses.fields`.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import inspect
import itertools
import re
import textwrap
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

#: The metadata key under which :func:`option` marks a field.
_KEY = "cdrl.option"


@dataclass(frozen=True)
class OptionSpec:
    """How a config field reads on the command line (declared once, with the field)."""

    help: str
    """One line for ``--help`` (the defaults are appended)."""
    flag: str | None = None
    """The option's name without ``--`` (default: the field's name with ``-`` for ``_``)."""
    metavar: str | None = None
    """The value's placeholder in ``--help``."""
    choices: tuple[str, ...] | None = None
    """The values allowed (checked by the parser)."""
    declared: bool = True
    """Declared with :func:`option` (a recipe option); ``False``: any other config field, made
    an option from its docstring."""


def option(default: Any, help: str, flag: str | None = None, metavar: str | None = None, choices: Any = None) -> Any:
    """A dataclass field with ``default`` that is also a ``cdrl train`` option (see the module
    docs); ``help`` is its line in ``cdrl train --help``, never empty."""
    if not help.strip():
        raise TypeError("a cdrl train option needs a help line")
    spec = OptionSpec(help, flag, metavar, None if choices is None else tuple(choices))
    return dataclasses.field(default=default, metadata={_KEY: spec})


@dataclass
class RunConfig:
    """The options every trainer's config has (its base class): a trainer changes a default by
    redeclaring the field with a plain default, and the option stays."""

    scenario: str = option(
        "train", "training scenario, a name or a .toml path (never a case file); names joined by + train on a mixture"
    )
    """Training scenario (name or .toml path); never a case file. Names joined by ``+``
    (``"train+train_mixed"``) train the centralized agents on a mixture, each member's envs split
    equally among them (:mod:`cdrl.envs.mixture`)."""
    seed: int = option(0, "the seed of a single run, written to --out (--seeds: several)")
    """Base seed of a single run (several seeds name their own)."""
    num_envs: int = option(16, "envs per seed")
    """Envs per seed (what each trainer steps them for: its docs)."""


def declared_options(config_class: type) -> dict[str, OptionSpec]:
    """The option fields of ``config_class`` (by field name), including those a base class declares."""
    specs: dict[str, OptionSpec] = {}
    for cls in reversed(config_class.__mro__):
        for f in getattr(cls, "__dataclass_fields__", {}).values():
            if _KEY in f.metadata:
                specs[f.name] = f.metadata[_KEY]
    present = {f.name for f in dataclasses.fields(config_class)}
    return {name: spec for name, spec in specs.items() if name in present}


def field_docs(config_class: type) -> dict[str, str]:
    """Each field's docstring (the string literal right after its declaration), by field name,
    over ``config_class`` and the classes it derives from (a redeclaration's own docstring wins).
    Read from the classes' source with :mod:`ast`, never run; a class whose source is not
    available gives none."""
    docs: dict[str, str] = {}
    for cls in reversed(config_class.__mro__):
        if not dataclasses.is_dataclass(cls):
            continue
        try:
            tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
        except (OSError, TypeError, SyntaxError):
            continue
        body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
        for node, after in itertools.pairwise(body):
            if (
                isinstance(node, ast.AnnAssign)
                and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr)
                and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)
            ):
                docs[node.target.id] = after.value.value
    return docs


def first_sentence(doc: str) -> str:
    """A docstring's first sentence on one line, without its reST markup (the help line of a
    field that declares none)."""
    text = " ".join(doc.split())
    text = re.sub(r":\w+:`~?([^`]+)`", r"\1", text).replace("``", "")
    end = re.search(r"(?<!e\.g)(?<!i\.e)\.(\s|$)", text)
    return (text[: end.start()] if end else text).strip() or "a config field"


def _yes_no(text: str) -> bool:
    """``true``/``yes``/``1`` → ``True``, ``false``/``no``/``0`` → ``False`` (any case)."""
    value = {"true": True, "yes": True, "1": True, "false": False, "no": False, "0": False}.get(text.lower())
    if value is None:
        raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
    return value


def _or_none(parse: Callable[[str], Any], what: str) -> Callable[[str], Any]:
    def parse_or_none(text: str) -> Any:
        if text.lower() == "none":
            return None
        try:
            return parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what} or 'none', got {text!r}") from None

    return parse_or_none


_PARSERS: dict[type, tuple[Callable[[str], Any], str]] = {
    int: (int, "an integer"),
    float: (float, "a number"),
    str: (str, "a text"),
    bool: (_yes_no, "true or false"),
}


def _one_of(choices: tuple[str, ...]) -> Callable[[str], str]:
    def parse_choice(text: str) -> str:
        if text not in choices:
            raise ValueError(text)
        return text

    return parse_choice


def _parser(annotation: Any, choices: tuple[str, ...] | None, where: str) -> tuple[Callable[[str], Any], bool]:
    """The text → value function of a field's type (and choices), and whether ``none`` is allowed."""
    args = typing.get_args(annotation)
    optional = isinstance(annotation, types.UnionType) and type(None) in args
    base = next(a for a in args if a is not type(None)) if optional else annotation
    if base not in _PARSERS or (optional and len(args) != 2):
        raise TypeError(f"{where}: an option must be int, float, str or bool (or one of them | None), not {annotation}")
    parse, what = _PARSERS[base]
    if choices is not None:
        if base is not str:
            raise TypeError(f"{where}: choices are for a str option")
        parse, what = _one_of(choices), "one of " + ", ".join(choices)
    if optional:
        return _or_none(parse, what), True

    def parse_plain(text: str) -> Any:
        try:
            return parse(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None

    return parse_plain, False


@dataclass(frozen=True)
class TrainOption:
    """One ``cdrl train`` option: its field, how to read it, and the trainers that take it."""

    field: str
    """The config field it sets."""
    flag: str
    """Its name without ``--``."""
    spec: OptionSpec
    parse: Callable[[str], Any]
    """Text → the field's value (range checks are the config's ``validate``)."""
    is_bool: bool
    optional: bool
    defaults: dict[str, Any]
    """The default of every trainer that takes it, by ``--algo`` name."""

    def shown_defaults(self) -> str:
        """``default X`` (the first trainer's), then ``a, b: Y`` for the trainers whose differs."""
        shown = {
            a: str(v).lower() if isinstance(v, bool) or v is None else f"{v:_}" if isinstance(v, int) else str(v)
            for a, v in self.defaults.items()
        }
        values = list(shown.values())
        common = values[0]
        others: dict[str, list[str]] = {}
        for a, v in shown.items():
            if v != common:
                others.setdefault(v, []).append(a)
        return "; ".join([f"default {common}", *(f"{', '.join(a)}: {v}" for v, a in others.items())])

    def add_to(self, parser: argparse._ActionsContainer, default: Any, every: tuple[str, ...]) -> None:
        """Adds the option to ``parser`` with ``default`` as the not-given marker; ``every``
        names all the trainers (an option of fewer says which take it)."""
        algos = list(self.defaults)
        who = "" if set(algos) == set(every) else ", ".join(algos) + ": "
        metavar = self.spec.metavar or ("true|false" if self.is_bool else None)
        if metavar is None and self.spec.choices:
            metavar = "{" + ",".join([*self.spec.choices, *["none"] * self.optional]) + "}"
        if metavar is None and self.optional:
            metavar = f"{self.field.upper()}|none"
        metavar = metavar or self.flag.upper().replace("-", "_")  # the flag's, not the field's
        kwargs: dict[str, Any] = {"default": default, "help": f"{who}{self.spec.help} ({self.shown_defaults()})"}
        if self.is_bool:
            kwargs |= {"nargs": "?", "const": True}  # --flag alone means true
        parser.add_argument(f"--{self.flag}", dest=self.field, type=self.parse, metavar=metavar, **kwargs)


def train_options(configs: dict[str, type]) -> dict[str, TrainOption]:
    """Every option of the trainers' ``configs`` (config class by ``--algo`` name), by field name.
    ``TypeError`` if two configs declare one field as different options."""
    found: dict[str, TrainOption] = {}
    # A field some config declares reads as declared in every config that holds it.
    declared: dict[str, OptionSpec] = {}
    for cls in configs.values():
        for name, spec in declared_options(cls).items():
            if name in declared and (declared[name].flag, declared[name].choices) != (spec.flag, spec.choices):
                raise TypeError(f"{cls.__name__}.{name} is declared as another option than in an earlier config")
            declared.setdefault(name, spec)
    for algo, cls in configs.items():
        hints = typing.get_type_hints(cls)
        defaults = {f.name: f.default for f in dataclasses.fields(cls)}
        docs = field_docs(cls)
        specs = {
            f.name: declared.get(f.name) or OptionSpec(first_sentence(docs.get(f.name, "")), declared=False)
            for f in dataclasses.fields(cls)
            if f.init
        }
        for name, spec in specs.items():
            parse, optional = _parser(hints[name], spec.choices, f"{cls.__name__}.{name}")
            made = TrainOption(
                name, spec.flag or name.replace("_", "-"), spec, parse, hints[name] is bool, optional, {algo: defaults[name]}
            )
            if name not in found:
                found[name] = made
                continue
            known = found[name]
            if (known.flag, known.is_bool, known.optional, known.spec.choices) != (
                made.flag,
                made.is_bool,
                made.optional,
                spec.choices,
            ):
                raise TypeError(f"{cls.__name__}.{name} is declared as another option than in an earlier config")
            known.defaults[algo] = defaults[name]
    flags = [o.flag for o in found.values()]
    if len(set(flags)) != len(flags):
        raise TypeError(f"two config fields share an option name: {sorted(f for f in flags if flags.count(f) > 1)}")
    return found


def apply(config: Any, algo: str, given: dict[str, Any], options: dict[str, TrainOption]) -> None:
    """Sets ``config``'s fields from the options ``given`` (field → value). ``ValueError`` naming
    the first option that trainer ``algo`` does not take."""
    for name, value in given.items():
        opt = options[name]
        if algo not in opt.defaults:
            takers = list(opt.defaults)
            listed = takers[0] if len(takers) == 1 else ", ".join(takers[:-1]) + " and " + takers[-1]
            raise ValueError(f"--{opt.flag} is an option of --algo {listed}, not of {algo}")
        setattr(config, name, value)
