"""Scenario files and the loader: every case loads, overrides apply, bad input is named."""

import tomllib
from pathlib import Path

import pytest

import cdrl
from cdrl import scenarios


@pytest.mark.parametrize("name", scenarios.NAMES)
def test_every_case_file_loads(name: str) -> None:
    s = scenarios.load(name)
    assert s.name == name
    assert s.max_tracks == 5 and s.revisit_interval_s == 2.5
    assert s.episode_slots == (2000 if name == "train" else 10_000)


def test_case_one_is_frozen_with_five_or_six_targets() -> None:
    text = scenarios.path_of("case1").read_text()
    assert "seed" in text.splitlines()[1]
    targets = tomllib.loads(text)["targets"]
    assert 5 <= len(targets) <= 6
    # Cases II and IV share Case I's targets.
    for other in ("case2", "case4"):
        assert tomllib.loads(scenarios.path_of(other).read_text())["targets"] == targets


def test_overrides_by_section_and_dotted_key() -> None:
    a = scenarios.load("case1", time={"episode_slots": 77}, reward={"budget_limit": 0.8})
    b = scenarios.load("case1", **{"time.episode_slots": 77, "reward.budget_limit": 0.8})
    assert a.episode_slots == b.episode_slots == 77
    assert a.budget_limit == 0.8
    assert scenarios.load(a) is a


def test_unknown_scenario_typo_and_range_errors() -> None:
    with pytest.raises(cdrl.ConfigError, match="unknown scenario 'case9'"):
        scenarios.load("case9")
    with pytest.raises(cdrl.ConfigError, match="episode_slot"):
        scenarios.load("train", time={"episode_slot": 10})
    with pytest.raises(cdrl.ConfigError, match=r"reward\.budget_limit"):
        scenarios.load("train", reward={"budget_limit": 1.5})
    with pytest.raises(cdrl.ConfigError, match=r"time\.revisit_interval_s"):
        scenarios.load("train", time={"revisit_interval_s": float("nan")})
    with pytest.raises(cdrl.ConfigError, match="cannot read"):
        scenarios.load("/no/such/file.toml")
    assert issubclass(cdrl.ConfigError, ValueError)


def test_a_scenario_file_path(tmp_path: Path) -> None:
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\n[tracker]\nmax_tracks = 3\n')
    s = scenarios.load(path)
    assert (s.name, s.max_tracks) == ("mine", 3)
    path.write_text("[tracker]\nmax_trucks = 3\n")
    with pytest.raises(cdrl.ConfigError, match="max_trucks"):
        scenarios.load(path)
