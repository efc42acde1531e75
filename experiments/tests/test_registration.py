"""The experiments join cdrl through ``cdrl.agents.register`` alone: importing ``experiments``
registers their trainers after the package's, their config fields become ``cdrl train``
options, and ``python -m experiments`` is cdrl's command line with them."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import experiments
from cdrl import agents
from experiments.agents.residual import ResidualConfig

ROOT = Path(__file__).parents[2]


def test_importing_experiments_registers_their_trainers_after_the_packages() -> None:
    assert list(agents.trainers()) == ["ddpg", "dqn", "cem-oa", "set-ddpg", *experiments.agents.TRAINERS]
    assert list(experiments.agents.TRAINERS) == ["pqn", "ppo", "sac", "res-ddpg"]


def test_their_options_are_cdrl_train_options_with_their_defaults() -> None:
    configs = agents.train_configs()
    made = agents.train_options()
    assert set(made["max_track_fraction"].defaults) == {"ddpg", "dqn", "sac", "pqn", "ppo"}
    for name, opt in made.items():
        for algo, default in opt.defaults.items():
            assert getattr(configs[algo](), name) == default
    assert {f.name for f in dataclasses.fields(ResidualConfig)} >= {"base", "split_bound"}
    # A subclass that only changes a default keeps its base's option.
    assert made["scenario"].defaults["res-ddpg"] == ResidualConfig().scenario == "train_long"


def test_python_m_experiments_is_cdrls_command_line_with_them() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "experiments", "train", "--help"], cwd=ROOT, capture_output=True, text=True, check=True
    )
    assert "the trainer: ddpg, dqn, cem-oa, set-ddpg, pqn, ppo, sac, res-ddpg" in " ".join(done.stdout.split())
    assert "--base" in done.stdout and "--gae-lambda" in done.stdout
