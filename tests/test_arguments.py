"""``cdrl.arguments``: a command's options declared as a dataclass, the parser made from it."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import pytest

from cdrl import cli
from cdrl.arguments import add_arguments, arg, outputs


@dataclasses.dataclass(kw_only=True)
class _Base:
    out: Path = arg(Path("results"), help="where", output=True)


@dataclasses.dataclass(kw_only=True)
class _Command(_Base):
    name: str = arg(help="required")
    count: int | None = arg(None, help="optional count")
    fast: bool = arg(False, help="a flag")
    cases: list[str] = arg(["a", "b"], metavar="CASE", help="one or more")
    kind: str = arg("x", choices=("x", "y"), help="one of two")
    target: Path = arg(help="positional", positional=True)


def _parse(*words: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p, _Command)
    return p.parse_args(list(words))


def test_the_parser_follows_the_fields() -> None:
    args = _parse("dir", "--name", "n")
    assert (args.name, args.count, args.fast, args.cases, args.kind, args.target, args.out) == (
        "n",
        None,
        False,
        ["a", "b"],
        "x",
        Path("dir"),
        Path("results"),
    )
    args = _parse("dir", "--name", "n", "--count", "3", "--fast", "--cases", "c", "d", "--kind", "y", "--out", "o")
    assert (args.count, args.fast, args.cases, args.kind, args.out) == (3, True, ["c", "d"], "y", Path("o"))
    # A list default is copied, never shared between parses.
    first = _parse("dir", "--name", "n")
    first.cases.append("z")
    assert _parse("dir", "--name", "n").cases == ["a", "b"]
    assert outputs(_Command) == ("out",)


BAD = [["dir"], ["--name", "n"], ["dir", "--name", "n", "--kind", "z"], ["dir", "--name", "n", "--count", "x"]]


@pytest.mark.parametrize("words", BAD)
def test_a_missing_or_bad_argument_is_the_parsers_error(words: list[str]) -> None:
    with pytest.raises(SystemExit):
        _parse(*words)


def test_what_cannot_be_an_argument_is_refused_when_the_parser_is_made() -> None:
    @dataclasses.dataclass
    class Undeclared:
        x: int = 1

    @dataclasses.dataclass
    class OnFlag:
        on: bool = arg(True, help="a flag that is on")

    @dataclasses.dataclass
    class Tuple:
        pair: tuple = arg((), help="a pair")

    for bad in (Undeclared, OnFlag, Tuple):
        with pytest.raises(TypeError):
            add_arguments(argparse.ArgumentParser(), bad)
    with pytest.raises(TypeError, match="help line"):
        arg(1, help=" ")


def test_every_command_is_made_from_its_dataclass() -> None:
    parser = cli.build_parser(train_options=False)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    assert list(sub.choices) == list(cli.COMMANDS)
    for name, (options, _, _) in cli.COMMANDS.items():
        dests = {a.dest for a in sub.choices[name]._actions} - {"help"}
        assert {f.name for f in dataclasses.fields(options)} == dests, name
