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
from cdrl.reporting import CASES, MethodResults, beats_da, beats_ea, prob_improvement

EPISODES = 4
SHIPPED = {recipe.title: name for name, recipe in pretrained.AGENTS.items()}
#: The dense cases the findings are also checked on, for the agents trained for any number of
#: track slots: the two track-slot counts CDRL-SET never saw (``cdrl reproduce`` has all four).
DENSE = ("dense_20", "dense_30")
BUDGET_LIMIT = 0.9
_cache: dict[tuple[str, str], MethodResults] = {}

# Findings the shipped seeds do not show: (test, method, case) → the gap measured with
# EPISODES episodes per seed (results/reproduction.md has the 10-episode figures). Measured on
# the seeds retrained at SNR0 2.492 on the cases of 2026-12-24 (docs/case-calibration.md). Three
# of CDRL-DQL's five seeds lose the fast Case III arc target's track and keep it, its cost
# growing to ~1e14 (a track is deleted only when its target leaves, docs/model.md §5): the
# retrain issue's lost-track rule and DQL recipe are what that needs.
NOT_REACHED: dict[tuple[str, str, str], str] = {
    ("beats_ea", "CDRL-DDPG", "case4"): "P(CDRL-DDPG > EA) = 0.20",
    ("beats_ea", "CDRL-DQL", "case2"): "P(CDRL-DQL > EA) = 0.80",
    ("beats_ea", "CDRL-DQL", "case3_fast"): "P(CDRL-DQL > EA) = 0.30",
    ("beats_ea", "CDRL-DQL", "case4"): "P(CDRL-DQL > EA) = 0.15",
    ("beats_ea", "CDRL-SET", "case1"): "P(CDRL-SET > EA) = 0.00",
    ("beats_ea", "CDRL-SET", "case2"): "P(CDRL-SET > EA) = 0.05",
    ("beats_ea", "CDRL-SET", "case3_slow"): "P(CDRL-SET > EA) = 0.80",
    ("beats_ea", "CDRL-SET", "case3_fast"): "P(CDRL-SET > EA) = 0.80",
    ("beats_ea", "CDRL-SET", "case4"): "P(CDRL-SET > EA) = 0.00",
    (
        "beats_da",
        "CDRL-DDPG",
        "case4",
    ): "CDRL-DDPG IQM -5.45e+04 [-5.473e+04, -5.429e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    (
        "beats_da",
        "CDRL-DQL",
        "case2",
    ): "CDRL-DQL IQM -4.028e+04 [-4.046e+04, -4.007e+04] against DA -4.12e+04 [-4.149e+04, -4.027e+04]",
    (
        "beats_da",
        "CDRL-DQL",
        "case4",
    ): "CDRL-DQL IQM -5.541e+04 [-5.578e+04, -5.494e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    (
        "beats_da",
        "CDRL-SET",
        "case2",
    ): "CDRL-SET IQM -4.44e+04 [-4.859e+04, -4.277e+04] against DA -4.12e+04 [-4.149e+04, -4.027e+04]",
    (
        "beats_da",
        "CDRL-SET",
        "case4",
    ): "CDRL-SET IQM -5.73e+04 [-6.007e+04, -5.619e+04] against DA -5.428e+04 [-5.43e+04, -5.427e+04]",
    ("comparable", "CDRL-DQL", "case2"): "CDRL-DQL IQM -4.028e+04 against CDRL-DDPG's -3.867e+04 (-4.2%)",
    ("comparable", "CDRL-DQL", "case3_slow"): "CDRL-DQL IQM -9046 against CDRL-DDPG's -7716 (-17.2%)",
    ("comparable", "CDRL-DQL", "case3_fast"): "CDRL-DQL IQM -4.418e+13 against CDRL-DDPG's -7936 (−5.6e11 %)",
    ("t_init", "CDRL-DQL", "case1"): "CDRL-DQL T_init 149 s against the fastest baseline's 136 s",
    (
        "behaviour",
        "CDRL-SET",
        "case2",
    ): "Case II: weights, corr(w, Δ share): seeds [ 0.8065  0.4099 -0.3795 -0.1149 -0.6075], IQM -0.02816, EA 0",
    (
        "no_shortcut",
        "CDRL-DQL",
        "case4",
    ): "CDRL-DQL N_miss 0.0091 (OA 0.004025 [0.00285, 0.0052]), never confirmed 0.00 (OA 0 [0, 0])",
    ("beats_oa", "CDRL-DDPG", "case1"): "CDRL-DDPG IQM -17341.9 [-17404.3, -17265.9] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-DDPG", "case2"): "CDRL-DDPG IQM -38670.2 [-38822.1, -38559.2] against OA -38132 [-38313.6, -37482.3]",
    (
        "beats_oa",
        "CDRL-DDPG",
        "case3_slow",
    ): "CDRL-DDPG IQM -7716.08 [-7815.26, -7585.32] against OA -7362.64 [-7381.87, -7344.44]",
    (
        "beats_oa",
        "CDRL-DDPG",
        "case3_fast",
    ): "CDRL-DDPG IQM -7935.94 [-8022.65, -7797.55] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-DDPG", "case4"): "CDRL-DDPG IQM -54503.2 [-54728.7, -54287.9] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CDRL-DQL", "case1"): "CDRL-DQL IQM -17667.2 [-17816.4, -17550.6] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-DQL", "case2"): "CDRL-DQL IQM -40277.8 [-40459.8, -40070.5] against OA -38132 [-38313.6, -37482.3]",
    ("beats_oa", "CDRL-DQL", "case3_slow"): "CDRL-DQL IQM -9046.16 [-9530.36, -8719.87] against OA -7362.64 [-7381.87, -7344.44]",
    (
        "beats_oa",
        "CDRL-DQL",
        "case3_fast",
    ): "CDRL-DQL IQM -4.41784e+13 [-8.57809e+13, -5.32352e+12] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-DQL", "case4"): "CDRL-DQL IQM -55408 [-55782.4, -54938.3] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CEM-OA", "case3_slow"): "CEM-OA IQM -7349.29 [-7349.88, -7348.4] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CEM-OA", "case3_fast"): "CEM-OA IQM -7564.4 [-7565.15, -7563.42] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-SET", "case1"): "CDRL-SET IQM -20501.7 [-21503.3, -19363] against OA -17107.2 [-17178.3, -17033.5]",
    ("beats_oa", "CDRL-SET", "case2"): "CDRL-SET IQM -44402.7 [-48587.5, -42773.1] against OA -38132 [-38313.6, -37482.3]",
    ("beats_oa", "CDRL-SET", "case3_slow"): "CDRL-SET IQM -10406.7 [-13264.1, -9488.34] against OA -7362.64 [-7381.87, -7344.44]",
    ("beats_oa", "CDRL-SET", "case3_fast"): "CDRL-SET IQM -10476.1 [-13453.9, -9590.57] against OA -7577.92 [-7596.77, -7559.6]",
    ("beats_oa", "CDRL-SET", "case4"): "CDRL-SET IQM -57297.8 [-60074.9, -56192.3] against OA -53525 [-53538.5, -53517.7]",
    ("beats_oa", "CDRL-SET", "dense_20"): "CDRL-SET IQM -711246 [-721418, -704910] against OA -683780 [-684789, -678948]",
    (
        "beats_oa",
        "CDRL-SET",
        "dense_30",
    ): "CDRL-SET IQM -1.30565e+06 [-1.33551e+06, -1.28667e+06] against OA -1.2554e+06 [-1.27479e+06, -1.22931e+06]",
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
    p = prob_improvement(results(method, case), results("EA", case))
    assert beats_ea(results(method, case), results("EA", case)), f"P({method} > EA) = {p:.2f} on {case}"


@pytest.mark.parametrize(("method", "case"), params("beats_da", ("case2", "case4"), dense=True))
def test_beats_distance_allocation_intervals_apart(method: str, case: str) -> None:
    ours, da = results(method, case).utility_iqm(), results("DA", case).utility_iqm()
    assert beats_da(results(method, case), results("DA", case)), f"{method} IQM {ours} against DA {da} on {case}"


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
