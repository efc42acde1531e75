"""CDRL-SET, the agent for any number of track slots: its actor is permutation-equivariant and
blind to empty slots, its critic permutation-invariant (properties checked on random inputs, not
against its own earlier output); one checkpoint acts at N = 5, 10 and 20; it trains, resumes,
exports and stacks like the other trainers."""

from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents, policies, scenarios
from cdrl.agents import checkpoint, set_ddpg
from cdrl.agents.population import member_seeds
from cdrl.agents.scaling import Scaling
from cdrl.cli import main
from cdrl.evaluation import evaluate

TINY = {"total_steps": 960, "num_envs": 8, "learning_starts": 320, "eval_every": 480, "eval_episodes": 2, "eval_slots": 40}


def random_observations(n: int, envs: int, rng: np.random.Generator) -> np.ndarray:
    """Centralized observations with about a third of the slots empty (zero cost; the dwell
    entry of an empty slot keeps what its last track got, as the env's does after a deletion)."""
    cost = rng.lognormal(7.0, 2.0, (envs, n)) * (rng.random((envs, n)) > 0.35)
    dwell = rng.random((envs, n)) * 2.5 / n
    lam = rng.lognormal(8.0, 1.5, (envs, 1))
    return np.concatenate([cost, dwell, lam], axis=1)


@pytest.fixture(scope="module")
def algo() -> set_ddpg.SetDDPG:
    return set_ddpg.SetDDPG(set_ddpg.SetDDPGConfig(total_steps=1000), [member_seeds(3)])


def test_a_policy_leaves_the_actor_it_is_given_trainable(algo: set_ddpg.SetDDPG) -> None:
    before = [p.requires_grad for p in algo.actor.parameters()]
    set_ddpg.SetPolicy(algo.actor, algo.scaling, 0.9).act(random_observations(5, 4, np.random.default_rng(1)))
    assert before and all(before) and [p.requires_grad for p in algo.actor.parameters()] == before


def test_the_actor_is_permutation_equivariant_and_blind_to_empty_slots(algo: set_ddpg.SetDDPG) -> None:
    rng = np.random.default_rng(0)
    for n in (1, 5, 7, 23):
        obs = random_observations(n, 64, rng)
        policy = set_ddpg.SetPolicy(algo.actor, algo.scaling, 0.9)
        dwell = policy.act(obs)
        occupied = obs[:, :n] > 0
        assert dwell.shape == (64, n)
        assert (dwell[~occupied] == 0).all() and (dwell[occupied] > 0).all()
        # The tracks never take more than Θmax T0.
        assert (dwell.sum(axis=1) <= 0.9 * 2.5 * (1 + 1e-6)).all()
        perm = rng.permutation(n)
        permuted = obs.copy()
        permuted[:, :n], permuted[:, n : 2 * n] = obs[:, perm], obs[:, n + perm]
        np.testing.assert_allclose(policy.act(permuted), dwell[:, perm], rtol=1e-5, atol=1e-9)
        # What an empty slot's row holds (its last dwell) changes nothing.
        scrambled = obs.copy()
        scrambled[:, n : 2 * n] = np.where(occupied, obs[:, n : 2 * n], rng.random((64, n)))
        np.testing.assert_allclose(policy.act(scrambled), dwell, rtol=1e-5, atol=1e-9)
        # Nor do empty slots added at the end: the same radar with more slots acts alike.
        wider = np.concatenate([obs[:, :n], np.zeros((64, 3)), obs[:, n : 2 * n], np.ones((64, 3)), obs[:, -1:]], axis=1)
        out = policy.act(wider)
        np.testing.assert_allclose(out[:, :n], dwell, rtol=1e-5, atol=1e-9)
        assert (out[:, n:] == 0).all()


def test_without_the_scan_token_the_tracks_take_exactly_the_budget(algo: set_ddpg.SetDDPG) -> None:
    assert not algo.config.learn_scan  # the default
    obs = random_observations(6, 64, np.random.default_rng(5))
    obs[0, :6] = 0.0  # a radar holding no track: all scan
    dwell = set_ddpg.SetPolicy(algo.actor, algo.scaling, 0.9).act(obs)
    np.testing.assert_allclose(dwell[1:].sum(axis=1), 0.9 * 2.5, rtol=1e-6)
    # Never past it, not even by the float32 shares' rounding (the env counts a slot over Θmax
    # when its fraction exceeds it by 1e-9).
    assert (dwell.sum(axis=1) / 2.5 <= 0.9 + 1e-12).all()
    assert (dwell[0] == 0).all()


def test_with_the_scan_token_the_scan_takes_more_than_its_floor(algo: set_ddpg.SetDDPG) -> None:
    learned = set_ddpg.SetActor(algo.actor.embed, algo.actor.track, algo.actor.scan, learn_scan=True)
    obs = random_observations(6, 64, np.random.default_rng(5))
    dwell = set_ddpg.SetPolicy(learned, algo.scaling, 0.9).act(obs)
    # The scan token's softmax share is never 0, so the tracks take less than Θmax T0.
    assert (dwell.sum(axis=1) < 0.9 * 2.5).all()


def test_the_critic_is_permutation_invariant(algo: set_ddpg.SetDDPG) -> None:
    rng = np.random.default_rng(1)
    n = 9
    s = set_ddpg.set_inputs(random_observations(n, 32, rng), algo.scaling)[None]
    a = algo.actor.fractions(s, 0.9).detach()
    perm = torch.from_numpy(rng.permutation(n))
    sp = torch.cat([s[..., :n][..., perm], s[..., n : 2 * n][..., perm], s[..., -1:]], dim=-1)
    with torch.no_grad():
        torch.testing.assert_close(algo.critic(sp, a[..., perm]), algo.critic(s, a), rtol=1e-5, atol=1e-5)


def test_no_track_is_all_scan(algo: set_ddpg.SetDDPG) -> None:
    obs = np.zeros((2, 11))
    obs[:, -1] = [0.0, 1e5]
    assert (set_ddpg.SetPolicy(algo.actor, algo.scaling, 0.9).act(obs) == 0).all()


def test_trains_resumes_exports_and_acts_at_any_number_of_track_slots(tmp_path: Path) -> None:
    config = set_ddpg.SetDDPGConfig(**TINY)
    paths = set_ddpg.train(config, tmp_path / "run", seeds=[0, 1], progress=False)
    state = checkpoint.load(paths[0])
    assert state["algo"] == "set-ddpg" and state["env_steps"] == 960 and state["updates"] > 0
    # Random splits and the actor alike keep the tracks within Θmax: the env never spends more.
    log = np.genfromtxt(paths[0].parent / "log.csv", delimiter=",", names=True)
    assert (log["train_budget_fraction"] <= 0.9 + 1e-9).all() and (log["eval_budget_fraction"] <= 0.9 + 1e-9).all()
    loaded = [agents.load(p) for p in paths]
    assert all(isinstance(p, set_ddpg.SetPolicy) and p.name == "CDRL-SET" for p in loaded)
    assert not hasattr(loaded[0], "max_tracks")
    # The training loop's greedy actions are the loaded policy's.
    algo = set_ddpg.SetDDPG(config, [member_seeds(0), member_seeds(1)])
    for k, p in enumerate(paths):
        algo.load_member_state(k, checkpoint.load(p))
    rng = np.random.default_rng(2)
    obs = random_observations(10, 6, rng)
    together = algo.greedy(obs)
    np.testing.assert_allclose(together[:3], loaded[0].act(obs[:3]), rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(together[3:], loaded[1].act(obs[3:]), rtol=1e-5, atol=1e-9)
    stacked = policies.stack(loaded, 3)
    assert stacked is not None
    np.testing.assert_allclose(stacked.act(obs), together, rtol=1e-5, atol=1e-9)
    # One checkpoint runs radars of 5, 10 and 20 track slots; stacked evaluation equals single.
    for name in ("case1", "dense_10", "dense_20"):
        short = scenarios.load(name, time={"episode_slots": 200})
        result = evaluate(loaded[0], short, episodes=2, progress=False, record_series=False)
        assert np.isfinite(result.per_episode["utility"]).all()
    # The cap is the env's own Θmax.
    tight = cdrl.RadarVectorEnv(2, scenarios.load("dense_10", reward={"budget_limit": 0.7}), seed=4)
    o, _ = tight.reset(seed=4)
    for _ in range(50):
        o, *_ = tight.step(dwell := loaded[0].act(o, tight))
        assert (dwell.sum(axis=1) <= 0.7 * 2.5 + 1e-9).all()
    # Resume continues the counters; a policy export acts alike and cannot resume.
    config.total_steps = 1440
    set_ddpg.train(config, tmp_path / "run", seeds=[0, 1], resume=True, progress=False)
    assert checkpoint.load(paths[0])["env_steps"] == 1440
    exported = agents.export_policy(paths[0], tmp_path / "policy.pt")
    env = cdrl.RadarVectorEnv(2, "dense_10", seed=4)
    o, _ = env.reset(seed=4)
    np.testing.assert_array_equal(agents.load(exported).act(o, env), agents.load(paths[0]).act(o, env))
    assert set(checkpoint.load(exported)["networks"]) == set(set_ddpg.ACTOR_PARTS)


def test_the_cli_trains_it_on_the_sparse_and_mixed_skies_by_default(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert set_ddpg.SetDDPGConfig().scenario == "train+train_mixed"
    assert "set-ddpg" in agents.train_configs()
    with pytest.raises(SystemExit):
        main(["train", "--algo", "set-ddpg", "--generations", "2", "--out", str(tmp_path / "x")])
    assert "--generations is an option of --algo cem-oa" in capsys.readouterr().err


def test_bad_input_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="width"):
        set_ddpg.SetDDPGConfig(width=0).validate()
    with pytest.raises(ValueError, match="2N\\+1 wide"):
        set_ddpg.set_inputs(np.zeros((2, 10)), Scaling(5, 2.5))
