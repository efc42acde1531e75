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
from cdrl.reporting import CASES, MethodResults, prob_improvement

EPISODES = 4
SHIPPED = {recipe.title: name for name, recipe in pretrained.AGENTS.items()}
#: The dense cases the findings are also checked on, for the agents trained for any number of
#: track slots: the two track-slot counts CDRL-SET never saw (``cdrl reproduce`` has all four).
DENSE = ("dense_20", "dense_30")
BUDGET_LIMIT = 0.9
_cache: dict[tuple[str, str], MethodResults] = {}

# Findings the shipped seeds do not show: (test, method, case) → the gap measured with
# EPISODES episodes per seed (results/reproduction.md has the 10-episode figures).
NOT_REACHED: dict[tuple[str, str, str], str] = {
    ("beats_ea", "CDRL-DQL", "case1"): "P(CDRL-DQL > EA) = 0.60",
    ("beats_ea", "CDRL-DQL", "case2"): "P(CDRL-DQL > EA) = 0.55",
    ("beats_ea", "CDRL-DQL", "case4"): "P(CDRL-DQL > EA) = 0.65",
    ("beats_da", "CDRL-DQL", "case2"): "IQM −4.63e4 [−4.71e4, −4.53e4] against DA's −4.69e4 [−4.70e4, −4.66e4]",
    ("beats_da", "CDRL-DQL", "case4"): "IQM −3.77e4 [−3.84e4, −3.71e4] against DA's −3.83e4 [−3.83e4, −3.82e4]",
    ("t_init", "CDRL-DQL", "case1"): "T_init 80.1 s against the fastest baseline's 62 s",
    ("no_shortcut", "CDRL-DQL", "case1"): "N_miss 0.0192 against OA's 0.0149 [0.0146, 0.0152]",
    ("no_shortcut", "CDRL-DQL", "case2"): "N_miss 0.0330 against OA's 0.0149 [0.0146, 0.0152]",
    ("no_shortcut", "CDRL-DQL", "case4"): "N_miss 0.0373 against OA's 0.0149 [0.0146, 0.0152]",
    ("beats_ea", "CDRL-DDPG", "case4"): "P(CDRL-DDPG > EA) = 0.80 (0.76 over 10 episodes)",
    ("beats_oa", "CDRL-DDPG", "case1"): "IQM −2.177e4 [−2.182e4, −2.166e4] against OA's −2.134e4 (−2.0 %)",
    ("beats_oa", "CDRL-DDPG", "case2"): "IQM −4.594e4 [−4.633e4, −4.534e4] against OA's −4.451e4 (−3.2 %)",
    ("beats_oa", "CDRL-DDPG", "case3_slow"): "IQM −7199 [−7299, −7156] against OA's −6931 (−3.9 %)",
    ("beats_oa", "CDRL-DDPG", "case3_fast"): "IQM −7281 [−7400, −7231] against OA's −7099 (−2.6 %)",
    ("beats_oa", "CDRL-DDPG", "case4"): "IQM −3.766e4 [−3.793e4, −3.729e4] against OA's −3.675e4 (−2.5 %)",
    ("beats_oa", "CDRL-DQL", "case1"): "IQM −2.277e4 against OA's −2.134e4 (−6.7 %)",
    ("beats_oa", "CDRL-DQL", "case2"): "IQM −4.629e4 against OA's −4.451e4 (−4.0 %)",
    ("beats_oa", "CDRL-DQL", "case3_slow"): "IQM −8420 against OA's −6931 (−21 %)",
    ("beats_oa", "CDRL-DQL", "case3_fast"): "IQM −8722 against OA's −7099 (−23 %)",
    ("beats_oa", "CDRL-DQL", "case4"): "IQM −3.772e4 against OA's −3.675e4 (−2.6 %)",
    ("comparable", "CDRL-DQL", "case1"): "IQM −2.277e4 against CDRL-DDPG's −2.177e4 (−4.6 %)",
    ("comparable", "CDRL-DQL", "case3_slow"): "IQM −8420 against CDRL-DDPG's −7199 (−17.0 %)",
    ("comparable", "CDRL-DQL", "case3_fast"): "IQM −8722 against CDRL-DDPG's −7281 (−19.8 %)",
    # CDRL-SET (trained at N = 10 on skies of 1-12 targets) scans more than the baselines on the
    # paper's cases (0.66-0.73 of T0 to the tracks, theirs 0.76-0.90): level with EA there.
    ("beats_ea", "CDRL-SET", "case1"): "P(CDRL-SET > EA) = 0.60: it gives the tracks 0.68 of T0 where EA gives 0.76",
    ("beats_ea", "CDRL-SET", "case2"): "P(CDRL-SET > EA) = 0.40",
    ("beats_ea", "CDRL-SET", "case3_slow"): "P(CDRL-SET > EA) = 0.80",
    ("beats_ea", "CDRL-SET", "case3_fast"): "P(CDRL-SET > EA) = 0.80",
    ("beats_ea", "CDRL-SET", "case4"): "P(CDRL-SET > EA) = 0.40",
    ("beats_da", "CDRL-SET", "case2"): "IQM −4.86e4 [−5.31e4, −4.68e4] against DA's −4.69e4 [−4.70e4, −4.66e4]",
    ("beats_da", "CDRL-SET", "case4"): "IQM −3.88e4 [−4.25e4, −3.80e4] against DA's −3.83e4 [−3.83e4, −3.82e4]",
    ("beats_oa", "CDRL-SET", "case1"): "IQM −2.296e4 against OA's −2.134e4 (−7.6 %)",
    ("beats_oa", "CDRL-SET", "case2"): "IQM −4.863e4 against OA's −4.451e4 (−9.3 %)",
    ("beats_oa", "CDRL-SET", "case3_slow"): "IQM −9978 against OA's −6931 (−44 %)",
    ("beats_oa", "CDRL-SET", "case3_fast"): "IQM −1.017e4 against OA's −7099 (−43 %)",
    ("beats_oa", "CDRL-SET", "case4"): "IQM −3.880e4 against OA's −3.675e4 (−5.6 %)",
    ("beats_oa", "CDRL-SET", "dense_20"): "IQM −6.842e5 [−7.111e5, −6.685e5] against OA's −6.494e5 (−5.4 %)",
    ("beats_oa", "CDRL-SET", "dense_30"): "IQM −1.249e6 [−1.283e6, −1.226e6] against OA's −1.193e6 (−4.7 %)",
    # CEM-OA's bank only fills in empty slots, and Case III's arc targets fill every slot: level.
    ("beats_oa", "CEM-OA", "case3_slow"): "IQM −6917.9 [−6918.4, −6917.0] against OA's −6931.3 [−6950.7, −6913.2]: overlap",
    ("beats_oa", "CEM-OA", "case3_fast"): "IQM −7084.8 [−7085.2, −7084.0] against OA's −7098.6 [−7117.2, −7080.8]: overlap",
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
    assert p >= 0.9, f"P({method} > EA) = {p:.2f} on {case}"


@pytest.mark.parametrize(("method", "case"), params("beats_da", ("case2", "case4"), dense=True))
def test_beats_distance_allocation_intervals_apart(method: str, case: str) -> None:
    ours, da = results(method, case).utility_iqm(), results("DA", case).utility_iqm()
    assert ours.low > da.high, f"{method} IQM {ours} against DA {da} on {case}"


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
