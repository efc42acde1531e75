"""Scenario files and the loader: every case loads, overrides apply, bad input is named."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import scenarios
from cdrl._core import Scenario


@pytest.mark.parametrize("name", scenarios.NAMES)
def test_every_case_file_loads(name: str) -> None:
    s = scenarios.load(name)
    assert s.name == name and s.revisit_interval_s == 2.5
    dense = name in scenarios.DENSE_NAMES
    assert s.max_tracks == (int(name.split("_")[1]) if name.startswith("dense") else 10 if dense else 5)
    short = name in ("train", "train_randomized", "train_dense", "train_mixed", "train_crossing", *scenarios.CROSSING_CASES)
    assert s.episode_slots == (2000 if short else 10_000)


def test_the_dense_files_are_their_generators_and_hold_their_occupancy(tmp_path: Path) -> None:
    from tools.cases import make_dense

    for path in make_dense.write(tmp_path):
        assert path.read_text() == scenarios.path_of(path.stem).read_text(), f"{path.stem} was edited by hand"
    for n in make_dense.FROZEN_TRACKS:
        data = tomllib.loads(scenarios.path_of(f"dense_{n}").read_text())
        assert data["tracker"]["max_tracks"] == data["initiation"]["max_buffers"] == n
        targets = [
            make_dense.Target(t["appear_slot"], *t["position_m"], *t["velocity_mps"], t["max_age_slots"]) for t in data["targets"]
        ]
        assert abs(make_dense.mean_present(targets) - 0.8 * n) <= 0.05 * 0.8 * n
        # In progress at slot 0: 0.8 N targets whose remaining lives spread over the age limit.
        first = [t for t in targets if t.appear_slot == 0]
        assert len(first) == round(0.8 * n) and min(t.max_age_slots for t in first) < 1500 < max(t.max_age_slots for t in first)
    threat = tomllib.loads(scenarios.path_of("dense_20_threat").read_text())
    assert threat["targets"] == tomllib.loads(scenarios.path_of("dense_20").read_text())["targets"]
    assert threat["weights"]["kind"] == "asset" and len(threat["interference"]) == 2
    # The spawn probability holds 0.8 N targets: mean lifetime (slots) × rate = 8 at N = 10.
    lifetime = make_dense.mean_lifetime_slots(20_000)
    assert 2500 < lifetime < 3000
    assert make_dense.spawn_probability(10, lifetime) * lifetime / make_dense.INTERVAL_SLOTS == pytest.approx(8.0)


def test_case_one_is_frozen_with_the_papers_five_numbered_targets() -> None:
    text = scenarios.path_of("case1").read_text()
    assert "seed" in text.splitlines()[1]
    targets = tomllib.loads(text)["targets"]
    assert sorted(t["id"] for t in targets) == [1, 2, 3, 4, 5]
    # Case II shares Case I's targets; Case IV has five of its own (docs/model.md §7).
    assert tomllib.loads(scenarios.path_of("case2").read_text())["targets"] == targets
    assert sorted(t["id"] for t in tomllib.loads(scenarios.path_of("case4").read_text())["targets"]) == [1, 2, 3, 4, 5]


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


def test_a_randomised_scenario_draws_each_episodes_features_and_reports_them() -> None:
    env = cdrl.RadarVectorEnv(64, "train_randomized", seed=3)
    env.reset(seed=3)
    drawn = env.episode_features()
    assets = [f["weights"]["asset_position_m"] for f in drawn if f["weights"]["kind"] == "asset"]
    regions = [g for f in drawn for g in f["interference"]]
    # Each feature in about half of the 64 episodes (p = 0.5; 5 standard deviations either way).
    assert 12 < len(assets) < 52 and 12 < sum(bool(f["interference"]) for f in drawn) < 52
    assert all(5000 <= np.hypot(*a) <= 15000 for a in assets)
    assert all(2 <= g["noise_factor"] <= 10 and 5000 <= g["x_max_m"] - g["x_min_m"] <= 10000 for g in regions)
    # The same seed draws the same features; the next episode draws new ones.
    again = cdrl.RadarVectorEnv(64, "train_randomized", seed=3)
    again.reset(seed=3)
    assert again.episode_features() == drawn
    again.reset()
    assert again.episode_features() != drawn
    # A scenario without [randomize] reports its own, and says that it draws nothing; one
    # probability above 0 is enough to draw.
    assert scenarios.load("train_randomized").randomizes and not scenarios.load("case4").randomizes
    assert scenarios.load("train", **{"randomize.interference_probability": 0.1}).randomizes
    case4 = cdrl.RadarVectorEnv(1, "case4", seed=0)
    case4.reset(seed=0)
    assert case4.episode_features()[0]["interference"] == tomllib.loads(scenarios.path_of("case4").read_text())["interference"]


def test_bad_randomisation_is_named() -> None:
    for key, value, words in [
        ("randomize.asset_weights_probability", 1.5, "must lie in \\[0, 1\\]"),
        ("randomize.interference_regions_max", 0, "interference_regions_max"),
        ("randomize.noise_factor_min", 20.0, "must not exceed randomize.noise_factor_max"),
    ]:
        with pytest.raises(cdrl.ConfigError, match=words):
            scenarios.load("train_randomized", **{key: value})


def test_dense_training_at_n_is_train_dense_scaled() -> None:
    from cdrl import scenarios as sc

    assert sc.dense_training(10).to_toml() == sc.load("train_dense").to_toml()
    assert sc.dense_training(20).max_tracks == 20

    def alive(n: int) -> float:
        env = cdrl.RadarVectorEnv(8, sc.dense_training(n), seed=3)
        env.reset(seed=3)
        counts = []
        for t in range(2000):
            env.step(env.baseline_actions("ea", 0.9))
            if t % 50 == 0:
                counts += [len(tr["id"]) for tr in env.targets()]
        return float(np.mean(counts))

    # Twice the slots, twice the spawns and starting targets: twice the targets alive.
    ratio = alive(20) / alive(10)
    assert 1.8 < ratio < 2.2, ratio
    with pytest.raises(ValueError, match="positive integer"):
        sc.dense_training(0)


def test_the_scenario_reference_page_is_the_fields_declaration() -> None:
    # docs/scenario-reference.md is written from the one declaration (python -m tools.scenario_reference).
    page = Path(__file__).resolve().parents[1] / "docs" / "scenario-reference.md"
    assert page.read_text(encoding="utf-8") == scenarios.field_reference()


def test_every_section_field_is_declared_once_with_its_default() -> None:
    fields = Scenario.fields()
    keys = [k for k, _, _ in fields]
    assert len(keys) == len(set(keys))
    # Every key of the default scenario's sections is a declared field, and its default is the
    # one a scenario file without it reads.
    default = tomllib.loads(Scenario.from_toml("").to_toml())
    declared = {k: v for k, v, _ in fields}
    for section, table in default.items():
        if isinstance(table, dict):
            for name, value in table.items():
                assert tomllib.loads(f"v = {declared[f'{section}.{name}']}")["v"] == value, (section, name)
    assert all(doc.strip() for _, _, doc in fields)
