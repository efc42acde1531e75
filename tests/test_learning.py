"""A short training run learns: after about a minute and a half of training (300 000 env steps,
3/8 of the default, the first 50 000 random), CDRL-DDPG beats equal allocation on held-out
episodes of its training scenario: the interquartile mean of the paired gain over 128 episodes
of 2000 slots has its 95 % bootstrap interval above 0 (the project's statistic,
`cdrl.statistics.iqm`), spending at most Θmax + 0.04 (λ is still settling; the bound is two
standard deviations above the mean spend of seven such runs, below).

Why the IQM over 128 episodes: the paired gains on the train scenario are heavy-tailed (a
track lost on one episode costs −3e4 per slot there, and a third to two fifths of the episodes
are below EA even for a run that learns), so a mean over 8 episodes did not hold from
one run to the next. The earlier test (the mean paired gain over 8 episodes, two standard
errors above 0) passed for seed 0 on the dev stack (5.4e3, bound 1.8e3) but failed under the
floor stack's torch 2.4.1 (`make test-floor`, 2026-12-21: 3.6e3 on average, bound −1.7e3) and
for seeds 1 and 2 of a three-member population on the dev stack (bounds −1.0e4, −160). The same
six checkpoints on 128 held-out episodes (2026-12-21, one host):

| run | IQM gain [95 %] per slot | spend |
|---|---|---|
| seed 0, dev stack (torch 2.16) | 1577 [752, 2892] | 0.864 |
| seed 0, floor stack (torch 2.4.1) | 2490 [1378, 3999] | 0.897 |
| population of seeds 0–2, member 0 | 2362 [1224, 3829] | 0.844 |
| member 1 | 1295 [588, 2433] | 0.834 |
| member 2 | 2368 [1381, 3986] | 0.882 |

The smallest budget that shows it: at 200 000 steps seed 0 is level with EA on these episodes
(an IQM of 60 [−646, 802] per slot; −6.2e3 on average over the earlier 8 episodes), so the
test's interval would not clear 0. On the pre-calibration Case I, at 400 000 steps seed 0
scored −2.02e4 against EA's −2.15e4; on the calibrated Case I it is level with EA (−2.293e4
against −2.299e4), and a test case is the shipped agents' to be measured on, not a learning
test's.

The spend after 300 000 steps varies from run to run more than the first bound (Θmax + 0.02,
from seed 0's 0.902) allowed: seed 0 spent 0.924 under torch 2.4.1 on 8 episodes; seeds 0–4
trained as one population (2026-12-21, the dev stack) spent 0.887, 0.847, 0.900, 0.905 and 0.887.
Over seven runs the spend on 8 episodes is 0.893 ± 0.024 (mean ± standard deviation), so
Θmax + 0.04 is about two standard deviations above the mean; on 128 episodes every run above
spent less (0.834–0.897). An agent that ignored λ would spend towards the whole slot."""

from pathlib import Path

import pytest

import cdrl
from cdrl import agents, statistics
from cdrl.agents import ddpg
from cdrl.baselines import EqualAllocation


@pytest.mark.slow
def test_short_ddpg_training_beats_equal_allocation(tmp_path: Path) -> None:
    config = ddpg.DDPGConfig(total_steps=300_000, eval_every=60_000, eval_slots=200)
    [path] = ddpg.train(config, tmp_path / "ddpg", progress=False)
    policy = agents.load(path)
    # Held-out streams (training draws SeedSequence-derived ones), 128 episodes of 2000 slots;
    # episode k is the same episode for both policies, so the comparison is paired (the train
    # scenario's episodes differ far more from each other than the two policies do).
    kw = {"episodes": 128, "seed": 20_000, "progress": False}
    learned = cdrl.evaluate(policy, "train", **kw)
    equal = cdrl.evaluate(EqualAllocation(), "train", **kw)
    gain = statistics.iqm(learned.per_episode["utility"] - equal.per_episode["utility"])
    # The gain's interquartile mean, its 95 % bootstrap interval clear of 0.
    assert gain.low > 0, gain
    # Short training: on these busy episodes (a track in almost every slot) λ has not yet
    # brought the spend to Θmax (the module docs give the spread over runs); the shipped
    # agents' budget is finding 4's.
    assert learned.aggregate["budget_fraction"].mean <= 0.9 + 0.04
