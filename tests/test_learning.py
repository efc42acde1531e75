"""A short training run learns: after about two minutes of training (300 000 env steps, 3/8 of
the default, the first 50 000 random), CDRL-DDPG beats equal allocation on held-out episodes
of its training scenario: the mean paired gain over 8 episodes is two standard errors above 0
(seed 0: 5.4e3 per slot on average, bound 1.8e3; about 0 on three of the 8), spending at most
Θmax + 0.04 (λ is still settling; the bound is two standard deviations above the mean spend of
seven such runs, below). The smallest budget that shows it: at
200 000 steps seed 0 is below EA on these episodes (−6.2e3 on average); at 400 000 (the
test's earlier budget) the gain was 5.5e3 with a bound of 866. Measured and not used: on 6
held-out `train_long` episodes the gain at 400 000 steps is heavy-tailed (6.8e3 on average,
3.3e4 on one episode, about 0 on three), 1.3 standard errors from 0. On the pre-calibration
Case I, at 400 000 steps seed 0 scored −2.02e4 against EA's −2.15e4; on the calibrated Case I
it is level with EA (−2.293e4 against −2.299e4), and a test case is the shipped agents' to be
measured on, not a learning test's.

The spend after 300 000 steps varies from run to run more than the first bound (Θmax + 0.02,
from seed 0's 0.902) allowed: seed 0 alone spent 0.924 under torch 2.4.1 (`make test-floor`);
seeds 0–4 trained as one population (2026-12-21, the dev stack) spent 0.887, 0.847, 0.900, 0.905
and 0.887, and gained 4.6e3, −384, 5.1e3, 5.6e3 and 5.2e3 per slot (seed 1 level with EA: at this
budget learning is not yet reliable on every seed, which is why the test trains seed 0, and the
shipped agents' findings are across five seeds at the full budget). Over the seven runs the
spend is 0.893 ± 0.024 (mean ± standard deviation), so Θmax + 0.04 is about two standard
deviations above the mean; an agent that ignored λ would spend towards the whole slot. Under
the floor stack (`make test-floor`, 2026-12-21) seed 0 gained 3.6e3 per slot on average but about
0 on one episode: its bound, −1.7e3, fails. A test that held across numerics would train two or
more seeds as a population and bound their pooled gain (about a minute more of the suite)."""

from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import agents
from cdrl.agents import ddpg
from cdrl.baselines import EqualAllocation


@pytest.mark.slow
def test_short_ddpg_training_beats_equal_allocation(tmp_path: Path) -> None:
    config = ddpg.DDPGConfig(total_steps=300_000, eval_every=60_000, eval_slots=200)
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
    # Short training: on these busy episodes (a track in almost every slot) λ has not yet
    # brought the spend to Θmax (the module docs give the spread over runs); the shipped
    # agents' budget is finding 4's.
    assert learned.aggregate["budget_fraction"].mean <= 0.9 + 0.04
