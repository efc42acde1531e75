"""The on-policy learners, CDRL-PQN and CDRL-PPO: the Q(λ) returns and the GAE advantages
against direct sums and closed forms, the Gaussian density against torch's, the batched
LayerNorm network against the plain one, and short runs that train, resume exactly, keep the
members independent, and load and stack as the paper's agents' policies do. CDRL-PPO+B: its
policy against the bank and features rebuilt from what the env reports, the mean budget's
bound, and the learned miss price's update against its formula."""

from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents, scenarios
from cdrl.agents import checkpoint
from cdrl.agents.batched import BatchedLayerNormMLP
from cdrl.agents.networks import Actor, mlp
from cdrl.agents.population import member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.agents.training import VectorStep
from cdrl.envs.spaces import observation_layout
from experiments.agents import ppo, pqn
from tests.test_dqn import assert_stack_acts_as_each_alone

# The busy skies of ``train``: tracks from the first slots on, so that the tiny runs learn.
TINY = {"scenario": "train", "num_envs": 8, "rollout_steps": 8, "minibatches": 4, "total_steps": 384, "eval_every": 192}
TINY |= {"eval_episodes": 1, "eval_slots": 30}


def assert_same_networks(a: dict, b: dict, names: tuple[str, ...]) -> None:
    """Two checkpoints' networks equal to the rounding of batched kernels of different K."""
    for net in names:
        for key, value in a["networks"][net].items():
            torch.testing.assert_close(b["networks"][net][key], value, rtol=1e-4, atol=1e-5, msg=f"{net} {key}")


def assert_learned(state: dict, first: dict, names: tuple[str, ...]) -> None:
    """Some parameter moved from the first checkpoint's (so the runs compared did learn)."""
    assert any(
        not torch.equal(state["networks"][n][key], first["networks"][n][key]) for n in names for key in state["networks"][n]
    )


def reference_returns(reward: np.ndarray, next_q: np.ndarray, continues: np.ndarray, gamma: float, lam: float) -> np.ndarray:
    """Q(λ) as the λ-weighted mix of n-step returns (Watkins' forward view), summed directly for
    every start: the n-step return for n up to where the agent stops, weighted (1 − λ) λ^(n−1),
    and the longest one taking the rest of the weight."""
    steps, agents_ = reward.shape
    out = np.zeros_like(reward)
    for a in range(agents_):
        for t in range(steps):
            last = t  # the last step the agent's chain reaches from t
            while last < steps - 1 and continues[last, a]:
                last += 1
            longest, total = last - t + 1, 0.0
            for n in range(1, longest + 1):
                g = sum(gamma**i * reward[t + i, a] for i in range(n)) + gamma**n * next_q[t + n - 1, a]
                total += (lam ** (n - 1) if n == longest else (1 - lam) * lam ** (n - 1)) * g
            out[t, a] = total
    return out


def test_q_lambda_returns_are_the_forward_views_mix() -> None:
    rng = np.random.default_rng(3)
    reward, next_q = rng.normal(size=(2, 9, 7)), rng.normal(size=(2, 9, 7))
    continues = rng.random((2, 9, 7)) < 0.7
    continues[:, -1] = False
    for lam in (0.0, 0.65, 1.0):
        got = pqn.q_lambda_returns(*(torch.from_numpy(x) for x in (reward, next_q, continues)), 0.9, lam).numpy()
        for m in range(2):
            np.testing.assert_allclose(got[m], reference_returns(reward[m], next_q[m], continues[m], 0.9, lam), rtol=1e-12)
    # λ = 0 is the one-step target whatever continues; λ = 1 on an unbroken chain the rollout's
    # discounted return with the last bootstrap.
    r, q = torch.from_numpy(reward[0]), torch.from_numpy(next_q[0])
    torch.testing.assert_close(pqn.q_lambda_returns(r, q, torch.from_numpy(continues[0]), 0.9, 0.0), r + 0.9 * q)
    chain = torch.ones(9, 7, dtype=torch.bool)
    chain[-1] = False
    full = pqn.q_lambda_returns(r, q, chain, 0.9, 1.0)
    expected = sum(0.9**i * r[i] for i in range(9)) + 0.9**9 * q[-1]
    torch.testing.assert_close(full[0], expected)


def test_the_batched_layer_norm_network_is_each_plain_one() -> None:
    torch.manual_seed(0)
    plain = [mlp([12, 64, 64, 11], layer_norm=True) for _ in range(3)]
    with torch.no_grad():  # LayerNorm's affine parameters away from their 1 and 0 starts
        for p in plain:
            p[1].weight.uniform_(0.5, 1.5)
            p[4].bias.uniform_(-0.3, 0.3)
    batched = BatchedLayerNormMLP((12, 64, 64, 11), plain)
    x = torch.randn(3, 20, 12)
    out = batched(x)
    for k, p in enumerate(plain):
        torch.testing.assert_close(out[k], p(x[k]))
        state = batched.member_state_dict(k)
        assert state.keys() == p.state_dict().keys()
        for key, value in p.state_dict().items():
            assert torch.equal(state[key], value), key
    torch.testing.assert_close(batched.frozen()(x), out)


def test_pqn_trains_resumes_and_members_are_independent(tmp_path: Path) -> None:
    config = pqn.PQNConfig(**TINY)
    pair = pqn.train(config, tmp_path / "pair", seeds=[0, 1], progress=False)
    [alone] = pqn.train(config, tmp_path / "alone", seeds=[1], progress=False)
    state = checkpoint.load(pair[1])
    assert state["algo"] == "pqn" and state["updates"] == 6 and state["env_steps"] == 384
    assert "6 rollouts, 48 gradient updates" in agents.trainers()["pqn"].effort(state)[0]
    # Member 1 of the pair learns what it learns alone.
    assert_same_networks(state, checkpoint.load(alone), ("q",))
    # A run stopped after three rollouts resumes from its checkpoint and goes on learning.
    half = pqn.PQNConfig(**(TINY | {"total_steps": 192}))
    [path] = pqn.train(half, tmp_path / "resumed", progress=False)
    first = checkpoint.load(path)
    pqn.train(config, tmp_path / "resumed", resume=True, progress=False)
    resumed = checkpoint.load(path)
    assert resumed["updates"] == 6 and resumed["env_steps"] == 384
    assert_learned(resumed, first, ("q",))
    assert [line.split(",")[0] for line in (tmp_path / "resumed" / "log.csv").read_text().splitlines()[1:]] == ["192", "384"]
    members = [p for _, p in agents.load_seeds(tmp_path / "pair")]
    assert [m.name for m in members] == ["CDRL-PQN"] * 2
    assert_stack_acts_as_each_alone(members, sliced=True)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"total_steps": 400}, "whole number of rollouts of num_envs × rollout_steps = 64 env steps.*try 384 or 448"),
        ({"eval_every": 100}, "eval_every must be a whole number of rollouts"),
        ({"updates_per_step": 2}, "learns once per rollout"),
        ({"td_lambda": 1.5}, "td_lambda must lie in"),
        ({"minibatches": 0}, "minibatches must be a positive integer"),
        ({"max_track_fraction": 1.5}, "max_track_fraction must lie in"),
    ],
)
def test_bad_pqn_configs_are_refused_by_name(change: dict, message: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=message):
        pqn.train(pqn.PQNConfig(**(TINY | change)), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def reference_gae(reward: np.ndarray, value: np.ndarray, next_value: np.ndarray, continues: np.ndarray, gamma: float, lam: float):
    """GAE as its defining sum: A_t = Σ_l (γλ)^l δ_{t+l} over the steps the episode continues."""
    delta = reward + gamma * next_value - value
    out = np.zeros_like(reward)
    steps, envs = reward.shape
    for e in range(envs):
        for t in range(steps):
            total, ahead = 0.0, 0
            while True:
                total += (gamma * lam) ** ahead * delta[t + ahead, e]
                if t + ahead == steps - 1 or not continues[t + ahead, e]:
                    break
                ahead += 1
            out[t, e] = total
    return out


def test_gae_advantages_are_their_defining_sum() -> None:
    rng = np.random.default_rng(5)
    reward, value, next_value = (rng.normal(size=(3, 11, 6)) for _ in range(3))
    continues = rng.random((3, 11, 6)) < 0.8
    continues[:, -1] = False
    for lam in (0.0, 0.95, 1.0):
        got = ppo.gae_advantages(*(torch.from_numpy(x) for x in (reward, value, next_value, continues)), 0.9, lam).numpy()
        for m in range(3):
            expected = reference_gae(reward[m], value[m], next_value[m], continues[m], 0.9, lam)
            np.testing.assert_allclose(got[m], expected, rtol=1e-12, atol=1e-12)
    # λ = 0: the one-step TD error.
    r, v, nv = (torch.from_numpy(x[0]) for x in (reward, value, next_value))
    torch.testing.assert_close(ppo.gae_advantages(r, v, nv, torch.from_numpy(continues[0]), 0.9, 0.0), r + 0.9 * nv - v)


def test_the_gaussian_density_is_torchs_over_the_occupied_slots() -> None:
    torch.manual_seed(2)
    u, mean = torch.randn(4, 30, 5, dtype=torch.float64), torch.randn(4, 30, 5, dtype=torch.float64)
    log_std = torch.randn(4, 1, 5, dtype=torch.float64) * 0.5
    occupied = torch.rand(4, 30, 5) < 0.6
    expected = (torch.distributions.Normal(mean, log_std.exp()).log_prob(u) * occupied).sum(-1)
    torch.testing.assert_close(ppo.gaussian_log_density(u, mean, log_std, occupied), expected, rtol=1e-12, atol=1e-12)


PPO_TINY = TINY | {"epochs": 2}


def test_ppo_trains_resumes_and_acts_as_its_capped_mean(tmp_path: Path) -> None:
    config = ppo.PPOConfig(**PPO_TINY)
    pair = ppo.train(config, tmp_path / "pair", seeds=[0, 1], progress=False)
    [alone] = ppo.train(config, tmp_path / "alone", seeds=[1], progress=False)
    state = checkpoint.load(pair[1])
    assert state["algo"] == "ppo" and state["updates"] == 6
    assert "losses/policy" in (tmp_path / "pair" / "seed_0" / "log.csv").read_text()
    assert_same_networks(state, checkpoint.load(alone), ("actor", "value"))
    half = ppo.PPOConfig(**(PPO_TINY | {"total_steps": 192}))
    [path] = ppo.train(half, tmp_path / "resumed", progress=False)
    first = checkpoint.load(path)
    ppo.train(config, tmp_path / "resumed", resume=True, progress=False)
    resumed = checkpoint.load(path)
    assert resumed["updates"] == 6 and not torch.equal(resumed["log_std"], first["log_std"])
    assert_learned(resumed, first, ("actor", "value"))
    members = [p for _, p in agents.load_seeds(tmp_path / "pair")]
    assert [m.name for m in members] == ["CDRL-PPO"] * 2
    from cdrl.policies import stack

    assert stack(members, 3).name == "CDRL-PPO (stacked)"
    # The policy is the Gaussian's mean through the sigmoid, scaled down to the 0.9 cap.
    env = cdrl.RadarVectorEnv(6, "case1", seed=2, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=2)
    scaling, t0 = Scaling(**state["scaling"]), env.scenario.revisit_interval_s
    actor = Actor(scaling.centralized(obs).shape[-1], scaling.n)
    actor.load_state_dict(checkpoint.load(pair[0])["networks"]["actor"])
    for _ in range(60):
        together = stack(members, 3).act(obs, env)
        for k, m in enumerate(members):  # to the rounding of a batched matmul
            np.testing.assert_allclose(together[3 * k : 3 * (k + 1)], m.act(obs[3 * k : 3 * (k + 1)], env), rtol=1e-6)
        with torch.no_grad():
            mean = actor(torch.from_numpy(scaling.centralized(obs))).double().numpy()  # sigmoid(μ)
        occupied = obs[:, : scaling.n] > 0
        total = (mean * occupied).sum(-1, keepdims=True)
        expected = mean * occupied * np.where(total > 0.9, 0.9 / np.maximum(total, 1e-12), 1.0) * t0
        np.testing.assert_allclose(members[0].act(obs, env), expected, rtol=1e-6, atol=1e-9)
        assert (members[0].act(obs, env).sum(-1) <= 0.9 * t0 + 1e-9).all()
        obs, *_ = env.step(together)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"total_steps": 400}, "whole number of rollouts"),
        ({"learning_starts": 64}, "learns once per rollout"),
        ({"gae_lambda": -0.1}, "gae_lambda must lie in"),
        ({"clip": 0.0}, "clip and value_weight must be positive"),
    ],
)
def test_bad_ppo_configs_are_refused_by_name(change: dict, message: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=message):
        ppo.train(ppo.PPOConfig(**(PPO_TINY | change)), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_ppo_with_the_bank_learns_from_the_utility_and_spends_only_what_was_saved(tmp_path: Path) -> None:
    config = ppo.PPOConfig(**(PPO_TINY | {"bank": True, "max_track_fraction": 0.97}))
    # What it stores is the utility, not the λ-priced reward: the bank holds the constraint.
    learner = ppo.PPO(config, [member_seeds(0)])
    env = cdrl.RadarVectorEnv(8, config.scenario, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=0)
    priced = []
    for t in range(3):
        actions = learner.act(obs, 0, env)
        next_obs, rewards, _, _, infos = env.step(actions)
        learner.store(VectorStep(obs, actions, rewards, next_obs, infos, env))
        obs = next_obs
        priced.append(not np.allclose(rewards, infos["utility"]))
        np.testing.assert_array_equal(learner.rollout.data["reward"][0, t].numpy(), learner.scaling.reward(infos["utility"]))
    assert priced[0]  # λ0 > 0 prices the env's first reward

    paths = ppo.train(config, tmp_path / "pair", seeds=[0, 1], progress=False)
    members = [p for _, p in agents.load_seeds(tmp_path / "pair")]
    assert [m.name for m in members] == ["CDRL-PPO+B"] * 2
    with pytest.raises(ValueError, match="needs the env it acts in"):
        members[0].act(obs)
    # The policy, against the bank and the features rebuilt here from what the env reports (on
    # the training scenario, whose skies hold several tracks: the tiny actor's dwells then add up
    # past Θmax, so the cap and the bank are both exercised).
    scen = scenarios.load("train", time={"episode_slots": 400})
    env = cdrl.RadarVectorEnv(6, scen, seed=2, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=2)
    state = checkpoint.load(paths[0])
    scaling, t0, limit = Scaling(**state["scaling"]), scen.revisit_interval_s, scen.budget_limit
    actor = Actor(scaling.centralized(obs).shape[-1] + 1, scaling.n)
    actor.load_state_dict(state["networks"]["actor"])
    at = observation_layout("centralized", scaling.n)
    saved, budgets, confirmations = np.zeros(6), [], 0
    for _ in range(scen.episode_slots):
        x = scaling.centralized(obs)
        x[:, at.multiplier] = np.log1p(saved) / np.log1p(100.0)
        confirming = env.tentative_buffers() > 0
        x = np.concatenate([x, confirming[:, None]], axis=1).astype(np.float32)
        with torch.no_grad():
            mean = actor(torch.from_numpy(x)).double().numpy()
        occupied = obs[:, : scaling.n] > 0
        # Up to Θmax + bank, at most the cap, and Θmax while a detection is being confirmed.
        room = np.where(confirming, limit, np.minimum(0.97, limit + saved))[:, None]
        total = (mean * occupied).sum(-1, keepdims=True)
        expected = mean * occupied * np.where(total > room, room / np.maximum(total, 1e-12), 1.0) * t0
        ours = members[0].act(obs, env)
        np.testing.assert_allclose(ours, expected, rtol=1e-5, atol=1e-9)
        confirmations += int((confirming & occupied.any(-1)).sum())
        obs, _, _, _, infos = env.step(ours)
        budgets.append(infos["budget_fraction"])
        saved += limit - infos["budget_fraction"]
    budgets_ = np.array(budgets)
    assert (budgets_ > limit + 1e-9).any() and confirmations > 0  # it spends above Θmax where the bank allows
    assert (budgets_.mean(axis=0) <= limit + 1e-12).all()
    np.testing.assert_allclose(members[0].bank, limit * scen.episode_slots - budgets_.sum(axis=0), atol=1e-9)
    # Stacked, each member's envs see what that member alone would do there (its bank included).
    from cdrl.policies import stack

    together = stack(members, 3)
    assert together is not None and together.name == "CDRL-PPO+B (stacked)"
    env = cdrl.RadarVectorEnv(6, "case1", seed=2, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=2)
    for _ in range(60):
        a = together.act(obs, env)
        for k, m in enumerate(members):  # to the rounding of a batched matmul
            rows = slice(3 * k, 3 * (k + 1))
            np.testing.assert_allclose(a[rows], m.act(obs, env)[rows], rtol=1e-5, atol=1e-9)
        obs, *_ = env.step(a)


@pytest.mark.parametrize("cap", [0.9, None])
def test_a_bank_needs_a_cap_above_the_budget_limit(cap: float | None, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="must lie above it"):
        ppo.train(ppo.PPOConfig(**(PPO_TINY | {"bank": True, "max_track_fraction": cap})), tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_the_miss_price_rises_by_its_step_times_the_excess_over_oas_n_miss() -> None:
    config = ppo.PPOConfig(**(PPO_TINY | {"miss_multiplier_step": 2e5, "eval_seed": 7}))
    learner = ppo.PPO(config, [member_seeds(0), member_seeds(1)])
    # OA's level: its mean N_miss over whole episodes of the training scenario, seed (7, j).
    scen = scenarios.load(config.scenario)
    env = cdrl.RadarVectorEnv(config.num_envs, scen)
    env.reset(seed=7)
    missed = sum(env.step(env.baseline_actions("oa"))[4]["n_miss"].sum() for _ in range(scen.episode_slots))
    assert learner.miss_target == pytest.approx(missed / (config.num_envs * scen.episode_slots), rel=1e-12)
    assert learner.loss_names[-1] == "miss_multiplier"
    env = cdrl.RadarVectorEnv(2 * config.num_envs, scen, observation="centralized", action_space="seconds")
    obs, _ = env.reset(seed=[0, 1])
    for _ in range(2):
        price = learner.miss_multiplier.numpy().copy()
        n_miss = []
        for t in range(config.rollout_steps):
            actions = learner.act(obs, 0, env)
            next_obs, rewards, _, _, infos = env.step(actions)
            learner.store(VectorStep(obs, actions, rewards, next_obs, infos, env))
            obs = next_obs
            n_miss.append(infos["n_miss"].reshape(2, -1))
            # The reward it learns from is the env's less μ per missed target-slot.
            expected = learner.scaling.reward(rewards.reshape(2, -1) - price[:, None] * n_miss[-1])
            np.testing.assert_array_equal(learner.rollout.data["reward"][:, t].numpy(), expected)
        out = learner.update()
        excess = np.stack(n_miss).mean(axis=(0, 2)) - learner.miss_target  # no reset step in 8 slots
        np.testing.assert_allclose(learner.miss_multiplier.numpy(), np.maximum(0.0, price + 2e5 * excess), rtol=1e-12)
        np.testing.assert_array_equal(out["miss_multiplier"].numpy(), learner.miss_multiplier.numpy())
    assert (learner.miss_multiplier > 0).all()  # the first slots of `train` miss every target
    restored = ppo.PPO(config, [member_seeds(0), member_seeds(1)])
    restored.load_member_state(1, learner.member_state(1))
    assert restored.miss_multiplier[1] == learner.miss_multiplier[1] and restored.miss_multiplier[0] == 0


def test_a_negative_miss_price_step_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="miss_multiplier_step must be"):
        ppo.train(ppo.PPOConfig(**(PPO_TINY | {"miss_multiplier_step": -1.0})), tmp_path / "run", progress=False)
