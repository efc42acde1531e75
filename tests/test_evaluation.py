"""The evaluation harness: metrics recomputed by hand, T_init on a scripted scenario,
confidence intervals, and the saved format."""

from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import scenarios
from cdrl.baselines import EqualAllocation, OptimizationAllocation, baseline
from cdrl.evaluation import EvaluationResult, SweepResult, confidence_interval, evaluate, evaluate_members, sweep
from cdrl.policies import stack


def test_metrics_agree_with_a_hand_rolled_loop() -> None:
    scen = scenarios.load("case1", time={"episode_slots": 400})
    result = evaluate(OptimizationAllocation(), scen, episodes=3, seed=11, progress=False)
    env = cdrl.RadarVectorEnv(3, scen, seed=11)
    env.reset(seed=11)
    utility, cost, miss, budget, lam = (np.zeros(3) for _ in range(5))
    lam_max = np.zeros(3)
    for _ in range(400):
        _, _, _, _, info = env.step(env.baseline_actions("oa", 0.9))
        utility += info["utility"]
        cost += info["tracking_cost"]
        miss += info["n_miss"]
        budget += info["budget_fraction"]
        lam += info["lagrange_multiplier"]
        lam_max = np.maximum(lam_max, info["lagrange_multiplier"])
    np.testing.assert_allclose(result.per_episode["utility"], utility / 400)
    np.testing.assert_allclose(result.per_episode["tracking_cost"], cost / 400)
    np.testing.assert_allclose(result.per_episode["n_miss"], miss / 400)
    np.testing.assert_allclose(result.per_episode["budget_fraction"], budget / 400)
    np.testing.assert_allclose(result.per_episode["lambda_mean"], lam / 400)
    np.testing.assert_allclose(result.per_episode["lambda_max"], lam_max)
    # The recorded series is episode 0's.
    assert result.series["utility"].mean() == pytest.approx(result.per_episode["utility"][0])
    assert result.series["dwell_s"].shape == (400, 5)
    np.testing.assert_allclose(result.series["scan_time_s"], 2.5 - result.series["dwell_s"].sum(axis=1), atol=1e-5)


def test_t_init_on_a_scripted_scenario(tmp_path: Path) -> None:
    # Two targets 2 km out (Pd 0.99 even on a short scan), 1-of-1 initiation: each is
    # confirmed in the slot it appears, so T_init = 0; the third appears too late to confirm.
    path = tmp_path / "t.toml"
    path.write_text(
        "[time]\nepisode_slots = 60\n[spawn]\nenabled = false\n[scan]\nfalse_alarm_probability = 0.0\n"
        "[initiation]\nm = 1\nn = 1\n"
        "[[targets]]\nappear_slot = 0\nposition_m = [2000.0, 0.0]\nvelocity_mps = [0.0, 0.0]\n"
        "[[targets]]\nappear_slot = 30\nposition_m = [0.0, 2000.0]\nvelocity_mps = [0.0, 0.0]\n"
    )
    r = evaluate(EqualAllocation(), scenarios.load(path), episodes=4, seed=0, progress=False)
    np.testing.assert_array_equal(r.per_episode["t_init_slots"], 0.0)
    np.testing.assert_array_equal(r.per_episode["confirmed_targets"], 2.0)
    np.testing.assert_array_equal(r.per_episode["never_confirmed"], 0.0)
    # 3-of-4 needs three scans: VVV confirms two slots after the first detection.
    r = evaluate(EqualAllocation(), scenarios.load(path, initiation={"m": 3, "n": 4}), episodes=4, seed=0, progress=False)
    np.testing.assert_array_equal(r.per_episode["t_init_slots"], 2.0)
    np.testing.assert_array_equal(r.per_episode["t_init_s"], 5.0)


def test_confidence_interval() -> None:
    i = confidence_interval(np.array([1.0, 2.0, 3.0, 4.0]))
    half = 3.182 * np.std([1, 2, 3, 4], ddof=1) / 2
    assert (i.mean, i.n) == (2.5, 4) and i.high - i.mean == pytest.approx(half)
    assert np.isnan(confidence_interval(np.array([np.nan])).mean)
    assert confidence_interval(np.array([5.0])).mean == 5.0
    assert i.overlaps(confidence_interval(np.array([4.0, 5.0, 6.0])))


def test_result_round_trips(tmp_path: Path) -> None:
    r = evaluate(EqualAllocation(0.5), "case3_fast", episodes=2, seed=3, progress=False, time={"episode_slots": 120})
    loaded = EvaluationResult.load(r.save(tmp_path / "r"))
    assert (loaded.policy, loaded.scenario, loaded.episodes, loaded.track_fraction) == ("EA", "case3_fast", 2, 0.5)
    for k, v in r.per_episode.items():
        np.testing.assert_array_equal(loaded.per_episode[k], v)
    for k, v in r.series.items():
        np.testing.assert_array_equal(loaded.series[k], v)
    assert loaded.scenario_config["beam_misalignment"]["enabled"] is True
    (tmp_path / "r" / "result.json").write_text('{"format_version": 99}')
    with pytest.raises(ValueError, match="format"):
        EvaluationResult.load(tmp_path / "r")


def test_sweep_round_trips(tmp_path: Path) -> None:
    s = sweep("case1", fractions=(0.3, 0.9), rules=("ea", "oa"), episodes=2, progress=False, time={"episode_slots": 150})
    assert set(s.metrics) == {"EA", "OA"} and len(s.metrics["EA"]["utility"]) == 2
    loaded = SweepResult.load(s.save(tmp_path / "s.json"))
    assert loaded.metrics == s.metrics
    np.testing.assert_array_equal(loaded.fractions, [0.3, 0.9])


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="episodes"):
        evaluate(EqualAllocation(), "case1", episodes=0)
    with pytest.raises(cdrl.ConfigError):
        evaluate(EqualAllocation(), "case7")


def test_the_recorded_episode_keeps_the_features_a_randomised_scenario_drew(tmp_path: Path) -> None:
    from cdrl.plots import plot_result

    scen = scenarios.load(
        "train_randomized",
        randomize={"asset_weights_probability": 1.0, "interference_probability": 1.0},
        time={"episode_slots": 60},
    )
    r = cdrl.evaluate(OptimizationAllocation(), scen, episodes=2, seed=4, progress=False)
    env = cdrl.RadarVectorEnv(2, scen, seed=4)
    env.reset(seed=4)
    assert r.episode_features == env.episode_features()[0] == r.recorded_features
    assert r.recorded_features["weights"]["kind"] == "asset" and r.recorded_features["interference"]
    assert not r.scenario_config["interference"]  # the scenario itself has none
    again = EvaluationResult.load(r.save(tmp_path / "r"))
    assert again.recorded_features == r.recorded_features
    assert any(p.name.endswith("_weights.png") for p in plot_result(again, tmp_path / "figures"))
    # Without [randomize]: nothing extra is stored, and the scenario's own features are in force.
    case4 = cdrl.evaluate(EqualAllocation(), "case4", episodes=1, progress=False, time={"episode_slots": 30})
    assert case4.episode_features == {}
    assert case4.recorded_features["interference"] == case4.scenario_config["interference"]


def _assert_same_runs(alone: EvaluationResult, together: EvaluationResult, rtol: float) -> None:
    assert alone.policy == together.policy
    for key, values in alone.per_episode.items():
        np.testing.assert_allclose(together.per_episode[key], values, rtol=rtol, err_msg=key)
    assert alone.series.keys() == together.series.keys()
    for key, values in alone.series.items():
        np.testing.assert_allclose(together.series[key], values, rtol=rtol, atol=rtol * np.abs(values).max(), err_msg=key)


def test_members_side_by_side_get_the_episodes_they_get_alone() -> None:
    """Baselines at several δ, and a method's seeds, on one env: each member's episodes are
    the ones it runs alone (the baselines bit for bit; the stacked networks to the rounding of
    a batched matmul), including the recorded episode and a batch split (num_envs = 2 of 3)."""
    from cdrl import agents, pretrained

    scen = scenarios.load("case2", time={"episode_slots": 300})
    rules = [EqualAllocation(0.5), OptimizationAllocation(), EqualAllocation()]
    together = evaluate_members(rules, scen, episodes=3, seed=5, num_envs=2, progress=False)
    for policy, run in zip(rules, together, strict=True):
        _assert_same_runs(evaluate(policy, scen, episodes=3, seed=5, num_envs=2, progress=False), run, rtol=0.0)
    for name in ("ddpg", "dqn", "cem-oa"):
        seeds = pretrained.seeds_of(name)[:3]
        policies = [agents.load(pretrained.path_of(name, s)) for s in seeds]
        together = evaluate_members(policies, scen, episodes=3, seed=5, progress=False)
        for policy, run in zip(policies, together, strict=True):
            _assert_same_runs(evaluate(policy, scen, episodes=3, seed=5, progress=False), run, rtol=1e-5)


def test_members_that_do_not_stack_run_one_after_another() -> None:
    from cdrl import agents, pretrained

    scen = scenarios.load("case1", time={"episode_slots": 50})
    ddpg = agents.load(pretrained.path_of("ddpg", 0))
    mixed = [OptimizationAllocation(), ddpg]
    assert stack(mixed, 2) is None
    runs = evaluate_members(mixed, scen, episodes=2, seed=1, progress=False)
    assert [r.policy for r in runs] == ["OA", ddpg.name]
    _assert_same_runs(evaluate(ddpg, scen, episodes=2, seed=1, progress=False), runs[1], rtol=0.0)
    with pytest.raises(ValueError, match="no policies"):
        evaluate_members([], scen)


def test_the_reproduction_gives_the_same_numbers_in_worker_processes(tmp_path: Path) -> None:
    from cdrl import agents, pretrained
    from cdrl.reproduce import evaluate_methods

    methods: dict[str, list[tuple[int | None, cdrl.policies.Policy]]] = {
        "CEM-OA": [(s, agents.load(pretrained.path_of("cem-oa", s))) for s in pretrained.seeds_of("cem-oa")[:2]],
        "EA": [(None, baseline("ea"))],
        "OA": [(None, baseline("oa"))],
    }
    short = {"time": {"episode_slots": 120}}
    one = evaluate_methods(methods, ("case4",), 3, 0, tmp_path / "one", 1, **short)
    two = evaluate_methods(methods, ("case4",), 3, 0, tmp_path / "two", 2, **short)  # two tasks, two workers
    assert list(one) == list(two)  # the same order
    for key, mr in one.items():
        assert mr.seeds == two[key].seeds
        for a, b in zip(mr.results, two[key].results, strict=True):
            for metric, values in a.per_episode.items():
                np.testing.assert_array_equal(values, b.per_episode[metric], err_msg=f"{key} {metric}")
    saved = sorted(p.name for p in (tmp_path / "two" / "runs").iterdir())
    assert saved == sorted(p.name for p in (tmp_path / "one" / "runs").iterdir()) and "case4_CEM-OA_seed1" in saved
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        evaluate_methods(methods, ("case1",), 1, 0, tmp_path, 0)


def test_a_result_saved_before_the_track_cost_metrics_loads_with_them_unmeasured(tmp_path: Path) -> None:
    import json

    from cdrl.reporting import MethodResults

    result = cdrl.evaluate(baseline("ea"), "train", episodes=2, progress=False, record_series=False, time={"episode_slots": 50})
    result.save(tmp_path / "r")
    meta = json.loads((tmp_path / "r" / "result.json").read_text())
    for key in ("max_track_cost", "lost_tracks"):
        del meta["per_episode"][key]
    (tmp_path / "r" / "result.json").write_text(json.dumps(meta))
    old = EvaluationResult.load(tmp_path / "r")
    assert np.isnan(old.per_episode["max_track_cost"]).all() and old.per_episode["utility"].shape == (2,)
    assert np.isnan(MethodResults("EA", "train", [old]).max_track_cost())
