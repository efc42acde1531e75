"""``cdrl ship``: the shipped agents' recipes, their provenance page, and what it refuses."""

from __future__ import annotations

import pytest

from cdrl import agents, pretrained
from cdrl.agents import dqn, recipes
from cdrl.reproduce import ship

SHORT = {"total_steps": 1280, "num_envs": 8, "eval_every": 640}  # options `cdrl train` sets


def test_ship_exports_a_run_and_keeps_the_agents_without_one(tmp_path) -> None:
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


def test_ship_refuses_a_run_its_command_would_not_reproduce(tmp_path) -> None:
    runs, target = tmp_path / "runs", tmp_path / "pretrained"
    target.mkdir()
    (target / "TRAINING.md").write_text("# The shipped agents\n\n## CDRL-DDPG (`ddpg/seed_<s>.pt`)\n\n- command: earlier\n")
    dqn.train(dqn.DQNConfig(**SHORT, lr=3e-4), runs / "dqn", seeds=[0], progress=False)
    with pytest.raises(ValueError, match="lr"):
        ship(runs, target)
    assert not (target / "dqn").exists()  # nothing replaced


def test_every_recipe_names_its_options_as_train_flags() -> None:
    for name, recipe in pretrained.AGENTS.items():
        command = recipes.command(recipe, name, "0-4", recipes.config(recipe).to_dict())
        assert command.startswith(f"cdrl train --algo {recipe.algo}")
        for option, value in recipe.options.items():
            assert f"--{recipes.flags()[option]} {value}" in command
    paper = {**dqn.DQNConfig().to_dict(), "max_track_fraction": None}
    command = recipes.command(pretrained.AGENTS["dqn"], "dqn", "0", paper)
    assert command == "cdrl train --algo dqn --max-track-fraction none --seeds 0 --out runs/dqn"
