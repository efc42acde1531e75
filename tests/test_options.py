"""``cdrl train``'s options are made from the trainers' configs (``cdrl.agents.options``)."""

from __future__ import annotations

import dataclasses
import shlex

import pytest

from cdrl import agents
from cdrl.agents import options, recipes
from cdrl.agents.dqn import DQNConfig
from cdrl.agents.options import option, train_options
from cdrl.cli import _DEFAULT, build_parser
from cdrl.pretrained import Recipe


def test_every_option_is_a_field_of_each_trainer_that_takes_it_with_its_default() -> None:
    configs = agents.train_configs()
    made = agents.train_options()
    named = {"scenario", "total_steps", "num_envs", "seed", "gamma", "warm_start", "max_track_fraction", "generations"}
    assert named <= set(made)
    assert set(made["max_track_fraction"].defaults) == {"ddpg", "dqn"}
    for name, opt in made.items():
        for algo, default in opt.defaults.items():
            assert getattr(configs[algo](), name) == default
        not_taking = set(configs) - set(opt.defaults)
        assert all(name not in {f.name for f in dataclasses.fields(configs[a])} or name == "seed" for a in not_taking), name
    # A subclass that only changes a default keeps its base's option.
    assert made["scenario"].defaults["dqn"] == DQNConfig().scenario == "train_long"


def test_a_written_command_line_parses_back_to_its_config() -> None:
    trained = DQNConfig(max_track_fraction=None, num_envs=8, scenario="train", total_steps=1234, eval_every=99)
    line = recipes.command(Recipe("DQN", "dqn"), "x", "0-2", trained.to_dict())
    args = build_parser().parse_args(shlex.split(line)[1:])
    made = agents.train_options()
    config = DQNConfig()
    options.apply(config, "dqn", {n: getattr(args, n) for n in made if getattr(args, n) is not _DEFAULT}, made)
    assert config == trained and args.seeds == "0-2"


def test_an_option_of_another_trainer_is_refused_by_name() -> None:
    made = agents.train_options()
    with pytest.raises(ValueError, match=r"--generations is an option of --algo cem-oa, not of ddpg"):
        options.apply(agents.train_configs()["ddpg"](), "ddpg", {"generations": 3}, made)


def test_a_bool_option_alone_means_true_and_takes_a_value() -> None:
    parse = build_parser().parse_args
    assert parse(["train", "--algo", "ddpg", "--observe-confirming"]).observe_confirming is True
    assert parse(["train", "--algo", "ddpg", "--observe-confirming", "no"]).observe_confirming is False
    assert parse(["train", "--algo", "ddpg", "--warm-start", "none"]).warm_start is None
    with pytest.raises(SystemExit):
        parse(["train", "--algo", "ddpg", "--warm-start", "pa"])


def test_two_configs_declaring_one_field_as_different_options_are_an_error() -> None:
    @dataclasses.dataclass
    class A:
        steps: int = option(1, "steps")

    @dataclasses.dataclass
    class B:
        steps: int = option(2, "steps", flag="n")

    @dataclasses.dataclass
    class C:
        steps: tuple = option((), "steps")

    assert train_options({"a": A, "a2": A})["steps"].defaults == {"a": 1, "a2": 1}
    with pytest.raises(TypeError, match="another option"):
        train_options({"a": A, "b": B})
    with pytest.raises(TypeError, match="int, float, str or bool"):
        train_options({"c": C})


def test_a_field_declared_without_option_is_an_option_helped_by_its_docstring() -> None:
    @dataclasses.dataclass
    class Base:
        size: int = 3
        """Items per batch, e.g. three (the paper's). Longer words follow here."""

    @dataclasses.dataclass
    class Derived(Base):
        rate: float | None = None
        """The rate :math:`r` of :class:`~cdrl.agents.dqn.DQN`, in ``1/s``."""
        kept: bool = option(False, "a recipe option")

    assert options.field_docs(Derived) == {
        "size": "Items per batch, e.g. three (the paper's). Longer words follow here.",
        "rate": "The rate :math:`r` of :class:`~cdrl.agents.dqn.DQN`, in ``1/s``.",
    }
    made = train_options({"d": Derived})
    assert made["size"].spec.help == "Items per batch, e.g. three (the paper's)"
    assert made["rate"].spec.help == "The rate r of cdrl.agents.dqn.DQN, in 1/s"
    assert not made["size"].spec.declared and made["kept"].spec.declared
    assert made["rate"].optional and made["rate"].parse("none") is None and made["rate"].parse("0.5") == 0.5


def test_every_field_of_a_trainer_is_reachable_from_the_command_line() -> None:
    args = build_parser().parse_args(shlex.split("train --algo dqn --batch-size 64 --target-update-every 1000 --out r"))
    assert (args.batch_size, args.target_update_every) == (64, 1000)
    args = build_parser().parse_args(shlex.split("train --algo ddpg --actor-lr 1e-4 --tau 0.005 --out r"))
    assert (args.actor_lr, args.tau) == (1e-4, 0.005)
