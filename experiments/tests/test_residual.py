"""RES-DDPG (``experiments.agents.residual``): the zero correction is CEM-OA exactly, the correction's
bounds and the budget by construction hold for the most extreme actor, a checkpoint acts as the
trainer's greedy policy, and bad input is a clear error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents, policies, scenarios
from cdrl.agents.batched import BatchedMLP
from cdrl.agents.cem_oa import BankRule, CemOaPolicy
from cdrl.agents.population import member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.cli import main
from experiments.agents import residual
from experiments.agents.residual import ACTOR_HIDDEN, Bounds, ResidualConfig, ResidualPolicy, feature_size

N, T0, LIMIT = 5, 2.5, 0.9
RULES = [BankRule(0.4, 0.97, 20.0), BankRule(0.6, 0.96, 300.0)]


def actors(bias: float | None = None, members: int = 2, seed: int = 0) -> BatchedMLP:
    """Random actors; with ``bias`` their last layer is zero but for that bias on every output."""
    torch.manual_seed(seed)
    nets = [residual._PlainPair(feature_size(N), N).actor for _ in range(members)]
    if bias is None:
        for net in nets:
            torch.nn.init.normal_(net[-1].weight, std=0.3)
    else:
        for net in nets:
            torch.nn.init.constant_(net[-1].bias, bias)
    return BatchedMLP((feature_size(N), *ACTOR_HIDDEN, N + 1), nets)


def run(policy: policies.Policy, scenario: str, envs: int, slots: int, seed: int = 3, groups: int = 1) -> dict[str, np.ndarray]:
    """``slots`` slots of ``envs`` envs; with ``groups``, group g's envs replay the streams of
    group 0 (as a member's envs do when members run side by side)."""
    scen = scenarios.load(scenario, time={"episode_slots": slots})
    env = cdrl.RadarVectorEnv(envs, scen, seed=seed)
    obs, _ = env.reset(seed=[seed] * groups)
    rows: dict[str, list[np.ndarray]] = {"actions": [], "utility": [], "budget": []}
    for _ in range(slots):
        a = policy.act(obs, env)
        obs, _, _, _, info = env.step(a)
        rows["actions"].append(a)
        rows["utility"].append(info["utility"])
        rows["budget"].append(info["budget_fraction"])
    return {k: np.array(v) for k, v in rows.items()}


def test_the_zero_correction_is_cem_oa() -> None:
    # A fresh actor's last layer is zero: training starts at the base, to the rounding of the
    # share's log and exp (1e-16), which the filters carry forward (to 1e-7 after 800 slots).
    policy = ResidualPolicy(actors(bias=0.0), RULES, Scaling(N, T0), Bounds())
    ours = run(policy, "case1", 4, 800)
    base = run(CemOaPolicy([r for r in RULES for _ in range(2)]), "case1", 4, 800)
    np.testing.assert_allclose(ours["actions"][:50], base["actions"][:50], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(ours["actions"], base["actions"], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(ours["utility"], base["utility"], rtol=1e-6)


@pytest.mark.parametrize("bias", [5.0, -5.0])
def test_the_most_extreme_actor_keeps_the_bounds_and_the_budget(bias: float) -> None:
    # tanh(±5) ≈ ±1: every track's log-share and δ moved as far as the bounds allow, every slot.
    bounds = Bounds(split=0.5, fraction=0.05, max_fraction=0.99)
    policy = ResidualPolicy(actors(bias=bias), RULES, Scaling(N, T0), bounds)
    ours = run(policy, "case1", 4, 1500)
    base = run(CemOaPolicy([r for r in RULES for _ in range(2)]), "case1", 4, 1500)
    fraction = ours["actions"].sum(axis=2) / T0
    assert fraction.max() <= bounds.max_fraction + 1e-12
    # The bank never goes negative, so no episode's mean budget exceeds Θmax (the bank's identity).
    assert ours["budget"].mean(axis=0).max() <= LIMIT + 1e-9
    spent = np.cumsum(LIMIT - fraction, axis=0)
    assert spent.min() >= -1e-9
    # Up to the first slot whose state differs, the split is OA's (equal outputs shift every
    # logit alike) and δ is the base's moved by the whole bound, within [0, most].
    first = int(np.argmax(np.abs(ours["actions"] - base["actions"]).sum(axis=(1, 2)) > 0))
    o, b = ours["actions"][first], base["actions"][first]
    np.testing.assert_allclose(o / o.sum(axis=1, keepdims=True), b / b.sum(axis=1, keepdims=True), rtol=1e-9)
    moved = (o.sum(axis=1) - b.sum(axis=1)) / T0
    assert np.all(moved * np.sign(bias) > 0) and np.all(np.abs(moved) <= bounds.fraction + 1e-12)


def test_dwells_closed_form() -> None:
    slot = residual.BaseSlot(
        features=np.zeros((2, feature_size(3)), np.float32),
        share=np.array([[0.5, 0.5, 0.0], [0.2, 0.3, 0.5]]),
        fraction=np.array([0.9, 0.5]),
        most=np.array([0.92, 0.99]),
    )
    a = np.array([[1.0, -1.0, 1.0, 1.0], [0.0, 0.0, 0.0, -1.0]])
    out = residual.dwells(slot, a, Bounds(split=0.5, fraction=0.05), T0)
    e = np.exp([0.5, -0.5])
    np.testing.assert_allclose(out[0], [e[0] / e.sum() * 0.92 * T0, e[1] / e.sum() * 0.92 * T0, 0.0])  # δ capped at `most`
    np.testing.assert_allclose(out[1], np.array([0.2, 0.3, 0.5]) * 0.45 * T0)


def test_a_checkpoint_acts_as_the_trainers_greedy_policy_and_stacks(tmp_path: Path) -> None:
    config = ResidualConfig(
        total_steps=1200, num_envs=4, learning_starts=400, critic_warmup=400, eval_every=600, eval_slots=100, eval_episodes=2
    )
    paths = residual.train(config, tmp_path, seeds=[0, 1], progress=False)
    loaded = [agents.load(p) for p in paths]
    assert all(isinstance(p, ResidualPolicy) and p.name == "RES-DDPG" for p in loaded)
    algo = residual.Residual(config, [member_seeds(0), member_seeds(1)])
    for k, path in enumerate(paths):
        algo.load_member_state(k, agents.checkpoint.load(path))
    alone = [run(p, "case1", 2, 300)["actions"] for p in loaded]
    together = run(policies.stack(loaded, 2), "case1", 4, 300, groups=2)["actions"]
    np.testing.assert_allclose(together, np.concatenate(alone, axis=1), rtol=1e-5, atol=1e-6)
    greedy = run(residual.ResidualPolicy(algo.actor, algo.rules, algo.scaling, algo.bound), "case1", 4, 300, groups=2)["actions"]
    np.testing.assert_allclose(greedy, together, rtol=1e-5, atol=1e-6)


def test_bad_input_is_a_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match="no CEM-OA seed 7"):
        residual.base_rules("cem-oa", [0, 7])
    with pytest.raises(ValueError, match="not a CEM-OA agent"):
        residual.base_rules("ddpg", [0])
    with pytest.raises(ValueError, match="bounds"):
        ResidualConfig(fraction_bound=2.0).validate()
    with pytest.raises(ValueError, match="3 base rules for 2 actors"):
        ResidualPolicy(actors(), [*RULES, RULES[0]], Scaling(N, T0), Bounds())
    with pytest.raises(ValueError, match="do not split among 2"):
        ResidualPolicy(actors(), RULES, Scaling(N, T0), Bounds()).act(np.zeros((3, 11)), cdrl.RadarVectorEnv(3, "case1", seed=0))
    with pytest.raises(SystemExit) as exit_info:
        main(["train", "--algo", "ddpg", "--base", "cem-oa", "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "--base is an option of --algo res-ddpg" in capsys.readouterr().err
