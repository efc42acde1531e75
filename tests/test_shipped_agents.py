"""The paper's findings, checked on every shipped seed of every shipped agent with across-seed
statistics (``cdrl.statistics``), against the baselines on the same episodes.

Findings the shipped seeds do not show are strict expected failures whose reason records the
measured gap: they document it, and turn into errors the day a retrained population shows it.
Each (method, case) is evaluated once for ``EPISODES`` episodes per seed (episode 0 recorded
for the behaviour findings) and cached for the module.
"""

from __future__ import annotations

import numpy as np
import pytest

import cdrl
from cdrl import agents, behaviour, pretrained, statistics
from cdrl.agents import recipes
from cdrl.baselines import baseline
from cdrl.policies import action_space_of
from cdrl.reporting import MethodResults, beats_da, beats_ea, prob_improvement
from cdrl.scenarios import CASES

EPISODES = 4
SHIPPED = {recipe.title: name for name, recipe in pretrained.AGENTS.items()}
#: The dense cases the findings are also checked on, for the agents trained for any number of
#: track slots: the two track-slot counts CDRL-SET never saw (``cdrl reproduce`` has all four).
DENSE = ("dense_20", "dense_30")
BUDGET_LIMIT = 0.9
_cache: dict[tuple[str, str], MethodResults] = {}

# Findings the shipped seeds do not show: (test, method, case) → the gap measured with
# EPISODES episodes per seed (results/reproduction.md has the 10-episode figures). Measured on
# the seeds retrained on 2026-12-24 with the lost-track rule (docs/model.md §5: a track left
# unmeasured for 3 slots whose beam would point blind is lost, its target missed until the scan
# re-confirms it), under which no seed's track cost runs away (the largest is 7.6e5 m²). CDRL-DQL
# misses more targets than OA in four cases: its seeds still leave tracks unmeasured, now
# losing them instead of keeping them at any cost. CDRL-SET's, retrained on 2026-12-25 on the
# mixture of `train` and `train_mixed` (docs/training.md, "A mixture of the sparse and the mixed
# sky"), measured on that day.
NOT_REACHED: dict[tuple[str, str, str], str] = {
    ("beats_ea", "CDRL-DDPG", "case4"): "P(CDRL-DDPG > EA) = 0.40",
    ("beats_ea", "CDRL-DQL", "case1"): "P(CDRL-DQL > EA) = 0.80",
    ("beats_ea", "CDRL-DQL", "case2"): "P(CDRL-DQL > EA) = 0.75",
    ("beats_ea", "CDRL-DQL", "case3_fast"): "P(CDRL-DQL > EA) = 0.80",
    ("beats_ea", "CDRL-DQL", "case3_slow"): "P(CDRL-DQL > EA) = 0.80",
    ("beats_ea", "CDRL-DQL", "case4"): "P(CDRL-DQL > EA) = 0.35",
    ("beats_ea", "CDRL-SET", "case2"): "P(CDRL-SET > EA) = 0.75",
    ("beats_ea", "CDRL-SET", "case3_fast"): "P(CDRL-SET > EA) = 0.80",
    ("beats_ea", "CDRL-SET", "case4"): "P(CDRL-SET > EA) = 0.40",
    (
        "beats_da",
        "CDRL-DDPG",
        "case4",
    ): "CDRL-DDPG IQM -5.416e+04 [-5.442e+04, -5.391e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    (
        "beats_da",
        "CDRL-DQL",
        "case2",
    ): "CDRL-DQL IQM -4.017e+04 [-4.053e+04, -3.946e+04] against DA -4.12e+04 [-4.149e+04, -4.027e+04]",
    (
        "beats_da",
        "CDRL-DQL",
        "case4",
    ): "CDRL-DQL IQM -5.536e+04 [-5.653e+04, -5.432e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    (
        "beats_da",
        "CDRL-SET",
        "case2",
    ): "CDRL-SET IQM -4.016e+04 [-4.059e+04, -3.955e+04] against DA -4.12e+04 [-4.149e+04, -4.027e+04]",
    (
        "beats_da",
        "CDRL-SET",
        "case4",
    ): "CDRL-SET IQM -5.433e+04 [-5.478e+04, -5.403e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    (
        "beats_da",
        "CDRL-SET",
        "dense_30",
    ): "CDRL-SET IQM -1.366e+06 [-1.409e+06, -1.316e+06] against DA -1.413e+06 [-1.435e+06, -1.384e+06]",
    ("comparable", "CDRL-DQL", "case1"): "CDRL-DQL IQM -1.785e+04 against CDRL-DDPG's -1.732e+04 (-3.0%)",
    ("comparable", "CDRL-DQL", "case2"): "CDRL-DQL IQM -4.017e+04 against CDRL-DDPG's -3.847e+04 (-4.4%)",
    ("comparable", "CDRL-DQL", "case3_fast"): "CDRL-DQL IQM -9492 against CDRL-DDPG's -7839 (-21.1%)",
    ("comparable", "CDRL-DQL", "case3_slow"): "CDRL-DQL IQM -8876 against CDRL-DDPG's -7633 (-16.3%)",
    ("t_init", "CDRL-DQL", "case1"): "CDRL-DQL T_init 268 s against the fastest baseline's 136 s",
    (
        "no_shortcut",
        "CDRL-DQL",
        "case1",
    ): "CDRL-DQL N_miss 0.0536 (OA 0.0271 [0.0093, 0.04793]), never confirmed 0.00 (OA 0 [0, 0])",
    (
        "no_shortcut",
        "CDRL-DQL",
        "case2",
    ): "CDRL-DQL N_miss 0.0578 (OA 0.0271 [0.0093, 0.04793]), never confirmed 0.00 (OA 0 [0, 0])",
    (
        "no_shortcut",
        "CDRL-DQL",
        "case3_fast",
    ): "CDRL-DQL N_miss 0.0031 (OA 0.001225 [0.00065, 0.0018]), never confirmed 0.00 (OA 0 [0, 0])",
    (
        "no_shortcut",
        "CDRL-DQL",
        "case4",
    ): "CDRL-DQL N_miss 0.0144 (OA 0.004025 [0.00285, 0.0052]), never confirmed 0.00 (OA 0 [0, 0])",
    ("beats_oa", "CDRL-DDPG", "case1"): "CDRL-DDPG IQM -17322.8 [-17392.9, -17264] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-DDPG", "case2"): "CDRL-DDPG IQM -38473 [-38563, -38392.8] against OA -38132 [-38313.6, -37482.3]",
    (
        "beats_oa",
        "CDRL-DDPG",
        "case3_fast",
    ): "CDRL-DDPG IQM -7839.33 [-8001.87, -7703.39] against OA -7577.92 [-7596.77, -7559.6]",
    (
        "beats_oa",
        "CDRL-DDPG",
        "case3_slow",
    ): "CDRL-DDPG IQM -7633.31 [-7786.31, -7493.95] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CDRL-DDPG", "case4"): "CDRL-DDPG IQM -54163.1 [-54422.8, -53907.1] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CDRL-DQL", "case1"): "CDRL-DQL IQM -17847.7 [-17977.8, -17385.6] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-DQL", "case2"): "CDRL-DQL IQM -40165.5 [-40525.3, -39458] against OA -38132 [-38313.6, -37482.3]",
    ("beats_oa", "CDRL-DQL", "case3_fast"): "CDRL-DQL IQM -9492.23 [-11158.1, -8770.64] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-DQL", "case3_slow"): "CDRL-DQL IQM -8876.38 [-10451, -8359.19] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CDRL-DQL", "case4"): "CDRL-DQL IQM -55355.6 [-56529.5, -54317.3] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CEM-OA", "case3_fast"): "CEM-OA IQM -7564.4 [-7565.15, -7563.42] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CEM-OA", "case3_slow"): "CEM-OA IQM -7349.29 [-7349.88, -7348.4] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CDRL-SET", "case1"): "CDRL-SET IQM -17400 [-17496.3, -17319.3] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-SET", "case2"): "CDRL-SET IQM -40164.3 [-40590.7, -39551.4] against OA -38132 [-38313.6, -37482.3]",
    ("beats_oa", "CDRL-SET", "case3_fast"): "CDRL-SET IQM -8985.47 [-10127.4, -8567.1] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-SET", "case3_slow"): "CDRL-SET IQM -8399.43 [-9409.71, -7931.11] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CDRL-SET", "case4"): "CDRL-SET IQM -54333.3 [-54781.8, -54035] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CDRL-SET", "dense_20"): "CDRL-SET IQM -725364 [-740958, -709222] against OA -683780 [-684789, -678948]",
    (
        "beats_oa",
        "CDRL-SET",
        "dense_30",
    ): "CDRL-SET IQM -1.36578e+06 [-1.40894e+06, -1.31635e+06] against OA -1.2554e+06 [-1.27479e+06, -1.22931e+06]",
}


def results(method: str, case: str) -> MethodResults:
    if (method, case) not in _cache:
        if method in SHIPPED:
            seeds = pretrained.seeds_of(SHIPPED[method])
            policies = [agents.load(pretrained.path_of(SHIPPED[method], s)) for s in seeds]
            # The seeds side by side on one env (the same episodes as one run each).
            runs = cdrl.evaluate_members(policies, case, episodes=EPISODES, seed=0, progress=False)
            _cache[(method, case)] = MethodResults(method, case, runs, list(seeds))
        else:
            names = ("EA", "DA", "OA")
            runs = cdrl.evaluate_members([baseline(b.lower()) for b in names], case, episodes=EPISODES, seed=0, progress=False)
            for name, run in zip(names, runs, strict=True):
                _cache[(name, case)] = MethodResults(name, case, [run], None)
    return _cache[(method, case)]


def any_n(method: str) -> bool:
    """Whether the shipped agent is trained for any number of track slots (on a dense scenario)."""
    return recipes.trains_dense(pretrained.AGENTS[SHIPPED[method]])


def param(key: tuple[str, str, str]) -> object:
    """The test case ``(test, method, case)`` as a pytest param of ``(method, case)``, a strict
    expected failure with its measured gap if :data:`NOT_REACHED` holds one."""
    gap = NOT_REACHED.get(key)
    marks = [pytest.mark.xfail(strict=True, reason=gap)] if gap else []
    return pytest.param(key[1], key[2], marks=marks, id=f"{key[1]}-{key[2]}")


def params(test: str, cases: tuple[str, ...] = CASES, dense: bool = False) -> list:
    """Every shipped agent on ``cases``; with ``dense``, also those that act at any N on :data:`DENSE`."""
    return [param((test, method, case)) for method in SHIPPED for case in (*cases, *(DENSE if dense and any_n(method) else ()))]


# Finding 1: every agent beats EA in every case (P(improvement) ≥ 0.9), and DA in Cases II and IV.
@pytest.mark.parametrize(("method", "case"), params("beats_ea", dense=True))
def test_beats_equal_allocation(method: str, case: str) -> None:
    ours, ea = results(method, case), results("EA", case)
    assert beats_ea(ours, ea), f"P({method} > EA) = {prob_improvement(ours, ea):.2f} on {case}"


@pytest.mark.parametrize(("method", "case"), params("beats_da", ("case2", "case4"), dense=True))
def test_beats_distance_allocation_intervals_apart(method: str, case: str) -> None:
    ours, da = results(method, case), results("DA", case)
    assert beats_da(ours, da), f"{method} IQM {ours.utility_iqm()} against DA {da.utility_iqm()} on {case}"


# Finding 1b: the paper's two agents "comparable in all test cases": CDRL-DQL's utility IQM
# within COMPARABLE (relative) of CDRL-DDPG's in every case.
COMPARABLE = 0.03


@pytest.mark.parametrize(("method", "case"), [param(("comparable", "CDRL-DQL", c)) for c in CASES])
def test_dql_comparable_with_ddpg(method: str, case: str) -> None:
    dql, ddpg = results(method, case).utility_iqm().mean, results("CDRL-DDPG", case).utility_iqm().mean
    gap = (dql - ddpg) / abs(ddpg)
    assert abs(gap) <= COMPARABLE, f"{method} IQM {dql:.4g} against CDRL-DDPG's {ddpg:.4g} ({gap:+.1%}) on {case}"


# Finding 2: Case I track initiation faster than every baseline's.
@pytest.mark.parametrize(("method", "case"), params("t_init", ("case1",)))
def test_case_i_initiation_faster_than_every_baseline(method: str, case: str) -> None:
    ours = results(method, case).side("t_init_s").mean
    fastest = min(results(b, case).side("t_init_s").mean for b in ("EA", "DA", "OA"))
    assert ours < fastest, f"{method} T_init {ours:.3g} s against the fastest baseline's {fastest:.3g} s"


# Finding 3: behaviour, from each seed's recorded episode against its own Case I (or slow-arc)
# episode (cdrl.behaviour), more than EA's (majority of seeds and IQM).
def assert_majority_and_iqm(per_seed: list[float], reference: float, what: str) -> None:
    wins = sum(v > reference for v in per_seed)
    iqm = statistics.iqm(np.array([per_seed]).T).mean
    detail = f"{what}: seeds {np.round(per_seed, 4)}, IQM {iqm:.4g}, EA {reference:.4g}"
    assert wins > len(per_seed) / 2 and iqm > reference, detail


def behaviour_of(method: str, finding: behaviour.Finding) -> list[float]:
    return finding.per_seed(results(method, finding.reference).results, results(method, finding.case).results)


@pytest.mark.parametrize(("method", "case"), params("behaviour", tuple(f.case for f in behaviour.FINDINGS)))
def test_behaviour_shows_more_than_equal_allocation(method: str, case: str) -> None:
    finding = next(f for f in behaviour.FINDINGS if f.case == case)
    assert_majority_and_iqm(behaviour_of(method, finding), behaviour_of("EA", finding)[0], finding.title)


# Finding 4: within the budget on average in every case.
@pytest.mark.parametrize(("method", "case"), params("budget", dense=True))
def test_mean_budget_within_the_limit(method: str, case: str) -> None:
    budget = results(method, case).side("budget_fraction").mean
    assert budget <= BUDGET_LIMIT + 0.01, f"{method} spends {budget:.4f} of T0 on {case}"


# Finding 5: without the shortcut: no more missed or never-confirmed targets than OA.
@pytest.mark.parametrize(("method", "case"), params("no_shortcut", dense=True))
def test_no_more_missed_targets_than_optimization_allocation(method: str, case: str) -> None:
    ours, oa = results(method, case), results("OA", case)
    n_miss, oa_miss = ours.side("n_miss").mean, oa.side("n_miss")
    never, oa_never = ours.side("never_confirmed").mean, oa.side("never_confirmed")

    # OA's own episode-to-episode spread is the tolerance (its interval's upper end), for both
    # counts: with 4 episodes a seed, one target more or less in 20 episodes moves the mean
    # never-confirmed count by 0.05, and torch's AVX2 and AVX-512 kernels alone flip one such
    # target for CDRL-SET on dense_30 (0.55 against OA's 0.50 on an AVX2 host, level on AVX-512).
    def upper(estimate: statistics.Estimate) -> float:
        return estimate.high if np.isfinite(estimate.high) else estimate.mean

    detail = f"{method} N_miss {n_miss:.4f} (OA {oa_miss}), never confirmed {never:.2f} (OA {oa_never})"
    assert n_miss <= upper(oa_miss) and never <= upper(oa_never), detail


# Finding 6, beyond the paper: at or above OA in every case, intervals apart or touching (the
# lower end of the agent's interval at or above the upper end of OA's), under finding 5.
@pytest.mark.parametrize(("method", "case"), params("beats_oa", dense=True))
def test_at_or_above_optimization_allocation(method: str, case: str) -> None:
    ours, oa = results(method, case).utility_iqm(), results("OA", case).utility_iqm()
    assert ours.low >= oa.high, f"{method} IQM {ours:.6g} against OA {oa:.6g} on {case}"


def test_the_shipped_agents_load_and_act_in_bounds() -> None:
    for name in SHIPPED.values():
        assert len(pretrained.seeds_of(name)) >= 5
        for seed in pretrained.seeds_of(name):
            policy = agents.load(pretrained.path_of(name, seed))
            env = cdrl.RadarVectorEnv(2, "case1", seed=0, observation=policy.observation, action_space=action_space_of(policy))
            obs, _ = env.reset(seed=0)
            for _ in range(100):
                obs, *_ = env.step(policy.act(obs, env))
            assert np.isfinite(obs).all()
