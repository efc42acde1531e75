"""A short training run learns: after about three minutes of training (240 000 env steps, the
first 50 000 random), CDRL-DDPG beats equal allocation on Case I (utility intervals apart)
within the budget."""

from pathlib import Path

import pytest

import cdrl
from cdrl import agents
from cdrl.agents import ddpg
from cdrl.baselines import EqualAllocation


@pytest.mark.slow
def test_short_ddpg_training_beats_equal_allocation(tmp_path: Path) -> None:
    config = ddpg.DDPGConfig(total_steps=240_000, eval_every=80_000, eval_slots=200)
    [path] = ddpg.train(config, tmp_path / "ddpg", progress=False)
    policy = agents.load(path)
    kw = {"episodes": 3, "seed": 0, "progress": False}
    learned = cdrl.evaluate(policy, "case1", **kw).aggregate
    equal = cdrl.evaluate(EqualAllocation(), "case1", **kw).aggregate
    assert learned["utility"].low > equal["utility"].high, (learned["utility"], equal["utility"])
    assert learned["budget_fraction"].mean <= 0.9 + 0.01
