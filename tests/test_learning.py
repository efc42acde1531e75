"""A short training run learns: after about a minute and a half of training (400 000 env steps,
half the default, the first 50 000 random), CDRL-DDPG beats equal allocation on Case I (utility
intervals apart) within the budget. (At 240 000 steps, 12 000 updates of the default schedule,
seed 0 was still below EA: −2.40e4 against −2.15e4; at 400 000 it scored −2.02e4.)"""

from pathlib import Path

import pytest

import cdrl
from cdrl import agents
from cdrl.agents import ddpg
from cdrl.baselines import EqualAllocation


@pytest.mark.slow
def test_short_ddpg_training_beats_equal_allocation(tmp_path: Path) -> None:
    config = ddpg.DDPGConfig(total_steps=400_000, eval_every=80_000, eval_slots=200)
    [path] = ddpg.train(config, tmp_path / "ddpg", progress=False)
    policy = agents.load(path)
    kw = {"episodes": 3, "seed": 0, "progress": False}
    learned = cdrl.evaluate(policy, "case1", **kw).aggregate
    equal = cdrl.evaluate(EqualAllocation(), "case1", **kw).aggregate
    assert learned["utility"].low > equal["utility"].high, (learned["utility"], equal["utility"])
    assert learned["budget_fraction"].mean <= 0.9 + 0.01
