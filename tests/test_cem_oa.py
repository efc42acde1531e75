"""CEM-OA (``cdrl.agents.cem_oa``): the rule's closed forms, its budget by construction, OA as
its special case, the tentative-buffer signal, the constrained ranking and the search's files."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import agents, scenarios
from cdrl.agents import cem_oa, checkpoint
from cdrl.agents.cem_oa import OA_RULE, BankRule, CemOaConfig, CemOaPolicy
from cdrl.cli import main

LIMIT = 0.9
T0 = 2.5


def run(policy: CemOaPolicy, scen: object, envs: int, seed: int) -> tuple[cdrl.RadarVectorEnv, dict[str, np.ndarray]]:
    env = cdrl.RadarVectorEnv(envs, scen, seed=seed)
    obs, _ = env.reset(seed=seed)
    rows: dict[str, list[np.ndarray]] = {"budget": [], "delta": [], "tentative": [], "tracks": [], "confirmations": []}
    for _ in range(env.scenario.episode_slots):
        rows["tentative"].append(env.tentative_buffers().copy())
        rows["tracks"].append(env.tracks()["active"].sum(axis=1))
        actions = policy.act(obs, env)
        rows["delta"].append(actions.sum(axis=1) / T0)
        obs, _, _, _, info = env.step(actions)
        rows["budget"].append(info["budget_fraction"])
        rows["confirmations"].append(info["confirmations"])
    return env, {k: np.array(v) for k, v in rows.items()}


def test_a_rule_out_of_range_is_an_error_naming_the_field() -> None:
    for kwargs, field in (
        ({"tentative_fraction": 1.2, "cap": 0.95, "horizon_slots": 10.0}, "tentative_fraction"),
        ({"tentative_fraction": 0.5, "cap": -0.1, "horizon_slots": 10.0}, "cap"),
        ({"tentative_fraction": 0.5, "cap": 0.95, "horizon_slots": 0.0}, "horizon_slots"),
        ({"tentative_fraction": 0.5, "cap": 0.95, "horizon_slots": 0.5}, "horizon_slots"),  # would borrow
        ({"tentative_fraction": 0.5, "cap": 0.95, "horizon_slots": math.inf}, "horizon_slots"),
    ):
        with pytest.raises(ValueError, match=field):
            BankRule(**kwargs)
    with pytest.raises(ValueError, match="elites"):
        CemOaConfig(population=4, elites=5).validate()
    with pytest.raises(ValueError, match="rules for 3 envs"):
        CemOaPolicy([OA_RULE, OA_RULE]).act(np.zeros((3, 11)), cdrl.RadarVectorEnv(3, "case1", seed=0))


def test_the_search_coordinates_map_into_the_bounds() -> None:
    mid = BankRule.from_search(np.zeros(3))
    assert mid.tentative_fraction == pytest.approx(0.6) and mid.cap == pytest.approx(0.95)
    assert mid.horizon_slots == pytest.approx(10**2.5) and mid.price == 0.0
    low, high = BankRule.from_search(np.full(3, -50.0)), BankRule.from_search(np.full(3, 50.0))
    assert (low.tentative_fraction, low.cap, low.horizon_slots) == pytest.approx((0.3, 0.9, 10.0))
    assert (high.tentative_fraction, high.cap, high.horizon_slots) == pytest.approx((0.9, 1.0, 1e4))


def test_a_price_only_ever_shortens_oas_dwells_and_zero_is_oa() -> None:
    # OA's multiplier floored at the price: every track's dwell at most OA's at the same δ (the
    # best dwell falls as the multiplier rises), strictly less in slots whose tracks are cheap.
    scen = scenarios.load("case3_slow", time={"episode_slots": 300})
    env = cdrl.RadarVectorEnv(2, scen, seed=4)
    env.reset(seed=4)
    shorter = 0
    for _ in range(scen.episode_slots):
        oa = env.baseline_actions("oa", LIMIT)
        np.testing.assert_array_equal(env.baseline_actions("oa", LIMIT, 0.0), oa)
        priced = env.baseline_actions("oa", LIMIT, [30.0, 3000.0])
        assert (priced <= oa + 1e-9).all()
        shorter += int((priced.sum(axis=1) < oa.sum(axis=1) - 1e-3).sum())
        env.step(oa)
    assert shorter > scen.episode_slots // 2  # Case III's lone arc target is cheap to track
    for bad, match in ((-1.0, "price"), (math.nan, "price"), ([1.0, 2.0, 3.0], "one value per env")):
        with pytest.raises(ValueError, match=match):
            env.baseline_actions("oa", LIMIT, bad)
    with pytest.raises(ValueError, match='"oa" only'):
        env.baseline_actions("ea", LIMIT, 10.0)
    with pytest.raises(ValueError, match="price"):
        BankRule(0.5, 0.95, 10.0, price=-1.0)


def test_oa_is_the_rule_that_never_spends_the_bank() -> None:
    scen = scenarios.load("case1", time={"episode_slots": 400})
    env = cdrl.RadarVectorEnv(3, scen, seed=5)
    twin = cdrl.RadarVectorEnv(3, scen, seed=5)
    obs, _ = env.reset(seed=5)
    twin.reset(seed=5)
    policy = CemOaPolicy(OA_RULE)
    for _ in range(scen.episode_slots):
        ours, oa = policy.act(obs, env), twin.baseline_actions("oa", LIMIT)
        np.testing.assert_array_equal(ours, oa)
        obs, *_ = env.step(ours)
        twin.step(oa)


@pytest.mark.parametrize(("scenario", "price"), [("train", 0.0), ("case3_fast", 0.0), ("case1", 0.0), ("case3_slow", 100.0)])
def test_the_mean_budget_never_exceeds_the_limit_and_the_bank_is_what_was_saved(scenario: str, price: float) -> None:
    # The most aggressive rule the search can reach: spend at once, up to the whole slot (with a
    # price, the slots it saves on are spent at once too).
    greedy = BankRule(tentative_fraction=0.9, cap=1.0, horizon_slots=1.0, price=price)
    # Case III's second target arrives at slot 2000: the first slot worth more than Θmax.
    scen = scenarios.load(scenario, time={"episode_slots": 2400 if price else 600})
    policy = CemOaPolicy(greedy)
    _, rows = run(policy, scen, 4, 2)
    mean = rows["budget"].mean(axis=0)
    assert (mean <= LIMIT + 1e-12).all(), mean
    # The bank is Θmax T − Σ budget: the closed form of "what was not spent".
    assert policy.bank is not None
    np.testing.assert_allclose(policy.bank, LIMIT * scen.episode_slots - rows["budget"].sum(axis=0), atol=1e-9)
    assert (rows["delta"] > LIMIT + 1e-9).any()  # it does spend above Θmax when the bank allows


def test_while_confirming_the_slot_tracks_with_the_tentative_fraction() -> None:
    rule = BankRule(tentative_fraction=0.4, cap=0.97, horizon_slots=50.0)
    _, rows = run(CemOaPolicy(rule), scenarios.load("case1", time={"episode_slots": 3000}), 3, 0)
    confirming = (rows["tentative"] > 0) & (rows["tracks"] > 0)
    free = (rows["tentative"] == 0) & (rows["tracks"] > 0)
    assert confirming.sum() > 10 and free.sum() > 100
    np.testing.assert_allclose(rows["delta"][confirming], 0.4, atol=1e-9)
    assert (rows["delta"][free] >= LIMIT - 1e-9).all() and (rows["delta"][free] <= 0.97 + 1e-9).all()
    assert (rows["delta"][rows["tracks"] == 0] == 0).all()


def test_every_confirmation_follows_a_tentative_buffer() -> None:
    # M-of-N: a track is confirmed from a buffer that was tentative in the slots before.
    _, rows = run(CemOaPolicy(OA_RULE), scenarios.load("train", time={"episode_slots": 800}), 4, 1)
    slot, env = np.nonzero(rows["confirmations"])
    assert len(slot) >= 4
    for t, e in zip(slot, env, strict=True):
        assert rows["tentative"][: t + 1, e].max() > 0


def test_a_new_episode_empties_the_bank() -> None:
    scen = scenarios.load("case1", time={"episode_slots": 50})
    policy = CemOaPolicy(BankRule(0.5, 1.0, 10.0))
    run(policy, scen, 2, 0)
    assert policy.bank is not None and (policy.bank > 0).all()
    env = cdrl.RadarVectorEnv(2, scen, seed=1)
    obs, _ = env.reset(seed=1)
    policy.act(obs, env)
    np.testing.assert_allclose(policy.bank, LIMIT)  # one empty slot paid in, nothing carried over


def test_feasible_candidates_rank_above_infeasible_ones() -> None:
    res = {"utility": np.array([-10.0, -1.0, -5.0, -2.0]), "n_miss": np.array([0.01, 0.03, 0.02, 0.05])}
    order = np.argsort(cem_oa.rank(res, reference_n_miss=0.02))
    # feasible: 0 (−10) and 2 (−5); infeasible: 1 (excess 0.01) above 3 (excess 0.03)
    assert order.tolist() == [3, 1, 0, 2]


def test_a_short_search_writes_a_safe_checkpoint_and_log_and_repeats_itself(tmp_path: Path) -> None:
    config = CemOaConfig(scenario="train", generations=2, population=4, elites=2, num_envs=2, eval_episodes=2)
    scen_slots = {"time.episode_slots": 200}
    short = tmp_path / "short.toml"
    short.write_text(scenarios.load("train", **scen_slots).to_toml())
    config.scenario = str(short)
    first = cem_oa.train(config, tmp_path / "a", seeds=[3], progress=False)[0]
    again = cem_oa.train(config, tmp_path / "b", seeds=[3], progress=False)[0]
    state = checkpoint.load(first)
    assert state["algo"] == "cem-oa" and state["seed"] == 3 and state["rule"] == checkpoint.load(again)["rule"]
    log = (first.parent / "log.csv").read_text().splitlines()
    assert len(log) == 3 and "eval_utility" in log[0] and "rule_cap" in log[0]
    policy = agents.load(first.parent)
    assert policy.name == "CEM-OA" and isinstance(policy, CemOaPolicy)
    exported = agents.export_policy(first, tmp_path / "policy.pt")
    assert agents.load(exported).rules == policy.rules


def test_cli_trains_cem_oa_and_refuses_options_it_does_not_take(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--algo", "cem-oa", "--steps", "100", "--out", str(tmp_path / "x")])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert "--steps is an option of --algo ddpg, dqn, set-ddpg" in err
    assert "not of cem-oa" in err and err.count("\n") == 1
    short = tmp_path / "short.toml"
    short.write_text(scenarios.load("train", time={"episode_slots": 100}).to_toml())
    # generations etc. are the config's; a tiny scenario and 1 episode per candidate keep it short
    run = ["train", "--algo", "cem-oa", "--scenario", str(short), "--num-envs", "1", "--population", "4"]
    main([*run, "--generations", "2", "--out", str(tmp_path / "run")])
    assert checkpoint.load(tmp_path / "run" / "checkpoint.pt")["config"]["population"] == 4
    assert "evaluate with `cdrl evaluate --policy" in capsys.readouterr().out


def test_a_resumed_search_is_the_uninterrupted_one(tmp_path: Path) -> None:
    short = tmp_path / "short.toml"
    short.write_text(scenarios.load("train", time={"episode_slots": 150}).to_toml())
    config = CemOaConfig(scenario=str(short), generations=4, population=4, elites=2, num_envs=2, eval_episodes=2)
    straight = cem_oa.train(config, tmp_path / "straight", seeds=[1, 2], progress=False)
    cem_oa.train(dataclasses.replace(config, generations=2), tmp_path / "split", seeds=[1, 2], progress=False)
    resumed = cem_oa.train(config, tmp_path / "split", seeds=[1, 2], resume=True, progress=False)
    for a, b in zip(straight, resumed, strict=True):
        sa, sb = checkpoint.load(a), checkpoint.load(b)
        assert sa["rule"] == sb["rule"] and sa["optimizers"] == sb["optimizers"] and sb["updates"] == 4
        rows = (b.parent / "log.csv").read_text().splitlines()
        assert len(rows) == 5 and rows[1:3] != rows[3:]  # two rows, then two more, one header
    with pytest.raises(ValueError, match="already at 4 generations"):
        cem_oa.train(config, tmp_path / "split", seeds=[1], resume=True, progress=False)
    policy_file = agents.export_policy(straight[0], tmp_path / "policy" / "checkpoint.pt")
    assert "optimizers" not in checkpoint.load(policy_file) and "generator" not in checkpoint.load(policy_file)
    with pytest.raises(ValueError, match="cannot resume"):
        cem_oa.train(dataclasses.replace(config, generations=5), policy_file.parent, resume=True, progress=False)
