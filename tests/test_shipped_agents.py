"""The paper's qualitative findings, checked on the shipped agents from recorded time series,
with equal allocation (EA) as the control. Findings the shipped agents do not show are strict
expected failures: they document the gap, and turn into errors if a retrained agent shows them.
"""

import numpy as np
import pytest

import cdrl
from cdrl import agents, pretrained
from cdrl.baselines import EqualAllocation
from cdrl.evaluation import EvaluationResult

SHIPPED = {"CDRL-DDPG": "ddpg", "CDRL-DQL": "dqn"}
_cache: dict[tuple[str, str], EvaluationResult] = {}


def run(method: str, case: str) -> EvaluationResult:
    if (method, case) not in _cache:
        policy = EqualAllocation() if method == "EA" else agents.load(pretrained.path_of(SHIPPED[method]))
        _cache[(method, case)] = cdrl.evaluate(policy, case, episodes=1, seed=0, progress=False)
    return _cache[(method, case)]


def dwell_on(r: EvaluationResult, target: int) -> float:
    ids = r.series["track_target_id"]
    return float(r.series["dwell_s"][ids == target].mean())


def weight_dwell_correlation(r: EvaluationResult) -> float:
    ids, w, d = r.series["track_target_id"], r.series["track_weight"], r.series["dwell_s"]
    return float(np.corrcoef(w[ids >= 0], d[ids >= 0])[0, 1])


def interference_preference(r: EvaluationResult) -> float:
    """Mean dwell share of a tracked target inside an interference region minus outside."""
    truth, ids, d = r.series["truth_slot_id_x_y"], r.series["track_target_id"], r.series["dwell_s"]
    regions = r.scenario_config["interference"]
    inside, outside = [], []
    for t, target, x, y in truth:
        k = np.flatnonzero(ids[int(t)] == target)
        if len(k) and d[int(t)].sum() > 0:
            share = d[int(t), k[0]] / d[int(t)].sum()
            hit = any(g["x_min_m"] <= x <= g["x_max_m"] and g["y_min_m"] <= y <= g["y_max_m"] for g in regions)
            (inside if hit else outside).append(share)
    return float(np.mean(inside) - np.mean(outside))


def xfail_for(*methods: str) -> list:
    reason = "the shipped agent does not show this finding (see the README's reproduction section)"
    return [pytest.param(m, marks=pytest.mark.xfail(strict=True, reason=reason)) if m in methods else m for m in SHIPPED]


@pytest.mark.parametrize("method", SHIPPED)
def test_case_iii_more_dwell_to_the_fast_arc_target(method: str) -> None:
    assert dwell_on(run(method, "case3_fast"), 4) > dwell_on(run(method, "case3_slow"), 4)


@pytest.mark.parametrize("method", xfail_for("CDRL-DDPG", "CDRL-DQL"))
def test_case_ii_dwell_follows_the_weights_more_than_equal_allocation(method: str) -> None:
    assert weight_dwell_correlation(run(method, "case2")) > weight_dwell_correlation(run("EA", "case2"))


@pytest.mark.parametrize("method", xfail_for("CDRL-DDPG", "CDRL-DQL"))
def test_case_iv_more_dwell_inside_interference_than_equal_allocation(method: str) -> None:
    assert interference_preference(run(method, "case4")) > interference_preference(run("EA", "case4"))


def test_the_shipped_agents_load_and_act_in_bounds() -> None:
    for name in SHIPPED.values():
        policy = agents.load(pretrained.path_of(name))
        env = cdrl.RadarVectorEnv(2, "case1", seed=0, observation=policy.observation)
        obs, _ = env.reset(seed=0)
        for _ in range(300):
            a = policy.act(obs, env)
            obs, *_ = env.step(a)
        assert np.isfinite(obs).all()
