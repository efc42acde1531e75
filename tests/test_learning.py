"""A short training run learns: after about a minute and a half of training (400 000 env steps,
half the default, the first 50 000 random), CDRL-DDPG beats equal allocation on held-out
episodes of its training scenario, within the budget: the mean paired gain over 8 episodes is
two standard errors above 0 (seed 0 gains 5.5e3 per slot on average, about 0 on four of the 8
episodes). On the pre-calibration Case I, at 240 000 steps (12 000 updates of the default
schedule), seed 0 was still below EA, −2.40e4 against −2.15e4, and at 400 000 it scored −2.02e4;
the calibrated Case I is a test case, the shipped agents' to be measured on, not a learning
test's."""

from pathlib import Path

import numpy as np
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
    # Held-out streams (training draws SeedSequence-derived ones), 8 episodes of 2000 slots;
    # episode k is the same episode for both policies, so the comparison is paired (the train
    # scenario's episodes differ far more from each other than the two policies do).
    kw = {"episodes": 8, "seed": 20_000, "progress": False}
    learned = cdrl.evaluate(policy, "train", **kw)
    equal = cdrl.evaluate(EqualAllocation(), "train", **kw)
    gain = learned.per_episode["utility"] - equal.per_episode["utility"]
    # The mean paired gain, two standard errors clear of 0 (its one-sided ~97.5 % bound).
    assert gain.mean() - 2 * gain.std(ddof=1) / np.sqrt(len(gain)) > 0, gain
    assert learned.aggregate["budget_fraction"].mean <= 0.9 + 0.01
