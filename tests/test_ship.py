"""``cdrl ship``: the shipped agents' recipes, their provenance page, and what it refuses."""

from __future__ import annotations

import dataclasses

import pytest

from cdrl import agents, pretrained
from cdrl.agents import dqn, recipes
from cdrl.reproduce import ship

SHORT = {"total_steps": 1280, "num_envs": 8, "eval_every": 640}  # options `cdrl train` sets


@pytest.fixture
def short_dqn_recipe(monkeypatch: pytest.MonkeyPatch) -> None:
    """CDRL-DQL's recipe at test size, so that a short run is the recipe's."""
    monkeypatch.setitem(pretrained.AGENTS, "dqn", pretrained.Recipe("CDRL-DQL", "dqn", dict(SHORT)))


def test_ship_exports_a_run_and_keeps_the_agents_without_one(tmp_path, short_dqn_recipe) -> None:
    target = tmp_path / "pretrained"
    target.mkdir()
    page = (
        "# The shipped agents\n\n## CDRL-DDPG (`ddpg/seed_<s>.pt`)\n\n- command: earlier\n\n"
        "## CEM-OA (`cem-oa/seed_<s>.pt`)\n\n- command: earlier too\n\n"
        "## CDRL-SET (`set/seed_<s>.pt`)\n\n- command: earlier still\n\n## Notes\n\nnot an agent\n"
    )
    (target / "TRAINING.md").write_text(page)
    runs = tmp_path / "runs"
    dqn.train(dqn.DQNConfig(**SHORT), runs / "dqn", seeds=[0, 1], progress=False)
    text = ship(runs, target).read_text()
    assert "- command: earlier\n" in text and "- command: earlier too\n" in text and "- command: earlier still\n" in text
    assert "not an agent" not in text
    assert "`cdrl train --algo dqn --num-envs 8 --steps 1280 --eval-every 640 --seeds 0-1 --out runs/dqn`" in text
    assert sorted(p.name for p in (target / "dqn").iterdir()) == ["seed_0.pt", "seed_0_log.csv", "seed_1.pt", "seed_1_log.csv"]
    assert agents.load(target / "dqn" / "seed_1.pt").name == "CDRL-DQL"


def test_ship_refuses_a_run_that_is_not_its_recipes(tmp_path, short_dqn_recipe) -> None:
    runs, target = tmp_path / "runs", tmp_path / "pretrained"
    target.mkdir()
    (target / "TRAINING.md").write_text("# The shipped agents\n\n## CDRL-DDPG (`ddpg/seed_<s>.pt`)\n\n- command: earlier\n")
    dqn.train(dqn.DQNConfig(**SHORT, lr=3e-4), runs / "dqn", seeds=[0], progress=False)
    with pytest.raises(ValueError, match="not trained with its recipe: lr differ"):
        ship(runs, target)
    assert not (target / "dqn").exists()  # nothing replaced


def test_every_config_field_is_a_train_option() -> None:
    # So that a run's command line always reproduces it (cdrl ship writes it).
    for algo, trainer in agents.trainers().items():
        fields = {f.name for f in dataclasses.fields(trainer.config) if f.init} - set(recipes.UNRECORDED)
        assert fields <= recipes.flags().keys(), algo


def test_every_recipe_names_its_options_as_train_flags() -> None:
    for name, recipe in pretrained.AGENTS.items():
        command = recipes.command(recipe, name, "0-4", recipes.config(recipe).to_dict())
        assert command.startswith(f"cdrl train --algo {recipe.algo}")
        for option, value in recipe.options.items():
            assert f"--{recipes.flags()[option]} {value}" in command
    paper = {**dqn.DQNConfig().to_dict(), "max_track_fraction": None}
    command = recipes.command(pretrained.AGENTS["dqn"], "dqn", "0", paper)
    assert command == "cdrl train --algo dqn --max-track-fraction none --seeds 0 --out runs/dqn"


def test_a_field_newer_than_a_checkpoint_reads_as_its_default() -> None:
    recipe = pretrained.AGENTS["dqn"]
    old = recipes.config(recipe).to_dict()
    del old["precision"], old["final_lr"]  # written before these fields existed
    assert recipes.departures(recipe, old) == []
    assert recipes.command(recipe, "dqn", "0-4", old) == "cdrl train --algo dqn --seeds 0-4 --out runs/dqn"
