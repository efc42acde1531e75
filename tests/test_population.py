"""Population training: batched networks against plain ones, seeds from SeedSequence, grouped
env seeding, replay per member, and the independence of the members."""

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import checkpoint, ddpg, dqn
from cdrl.agents.batched import Adam, BatchedMLP, parameters_in_order
from cdrl.agents.networks import dueling_q, dueling_q_gradient, mlp
from cdrl.agents.population import MemberGenerators, PopulationReplay, member_seeds, parse_seeds
from cdrl.agents.training import TrainingRun
from cdrl.envs.spaces import observation_layout

TINY = {"total_steps": 1280, "num_envs": 8, "learning_starts": 320, "eval_every": 640, "eval_episodes": 1, "eval_slots": 30}


def test_batched_mlp_matches_plain_mlps_forward_backward_and_adam() -> None:
    torch.manual_seed(0)
    plain = [mlp([7, 16, 5, 3]) for _ in range(3)]
    batched = BatchedMLP((7, 16, 5, 3), plain)
    x = torch.randn(3, 11, 7)
    out = batched(x)
    for k, net in enumerate(plain):
        torch.testing.assert_close(out[k], net(x[k]))
    # One Adam step on the sum of the members' losses = one Adam step of each plain net alone.
    opt = Adam([batched], 1e-2)
    plain_opts = [torch.optim.Adam(n.parameters(), lr=1e-2) for n in plain]
    for _ in range(3):
        opt.step((batched(x) ** 2).mean(dim=(1, 2)).sum())
        for k, (net, o) in enumerate(zip(plain, plain_opts, strict=True)):
            o.zero_grad()
            (net(x[k]) ** 2).mean().backward()
            o.step()
    for k, net in enumerate(plain):
        for name, value in batched.member_state_dict(k).items():
            torch.testing.assert_close(value, net.state_dict()[name], rtol=1e-5, atol=1e-6)
    # The moments a checkpoint carries are torch's own, in the plain layout.
    saved = opt.member_state(batched, 1)
    assert saved["step"] == 3.0
    named = dict(plain[1].named_parameters())
    for name, value in saved["exp_avg"].items():
        torch.testing.assert_close(value, plain_opts[1].state[named[name]]["exp_avg"], rtol=1e-5, atol=1e-7)


def test_adam_reads_a_transposed_gradient_as_the_same_values() -> None:
    """torch's fused Adam kernel reads a gradient's memory in its parameter's order, so a
    transposed gradient (what autograd returns for a weight used transposed) must give the
    step of its contiguous copy, not of its memory read wrongly."""
    steps = []
    for layout in ("contiguous", "transposed"):
        torch.manual_seed(2)
        net = BatchedMLP((4, 6, 3), 2)
        with torch.no_grad():
            for p in net.parameters():
                p.copy_(torch.randn_like(p))
        opt = Adam([net], 1e-2)
        grads = [torch.randn(p.shape, generator=torch.Generator().manual_seed(i)) for i, p in enumerate(parameters_in_order(net))]
        if layout == "transposed":
            grads = [g.transpose(1, 2).contiguous().transpose(1, 2) for g in grads]
            assert not grads[0].is_contiguous()
        opt.apply(grads)
        steps.append([p.detach().clone() for p in parameters_in_order(net)])
    assert all(torch.equal(a, b) for a, b in zip(*steps, strict=True))


@pytest.mark.parametrize(("sizes", "members", "batch"), [((12, 64, 64, 11), 1, 32), ((7, 16, 5, 3), 3, 48)])
def test_batched_mlp_gradients_by_hand_are_autograds_bit_for_bit(sizes: tuple[int, ...], members: int, batch: int) -> None:
    torch.manual_seed(1)
    net = BatchedMLP(sizes, [mlp(list(sizes)) for _ in range(members)])
    x = torch.randn(members, batch, sizes[0])
    upstream = torch.randn(members, batch, sizes[-1]) * (torch.rand(members, batch, sizes[-1]) < 0.5)
    leaf = x.clone().requires_grad_()
    expected = torch.autograd.grad((net(leaf) * upstream).sum(), [*net.weights, *net.biases, leaf])
    out, tape = net.forward_keeping(x)
    assert torch.equal(out, net(x)) and not out.requires_grad
    got = [*net.gradients(tape, upstream), net.input_gradient(tape, upstream)]
    assert len(got) == len(expected)
    for g, e in zip(got, expected, strict=True):
        assert g.shape == e.shape and torch.equal(g, e)


def _autograd_dqn_update(agent: dqn.DQN, optimizer: torch.optim.Optimizer) -> torch.Tensor:
    """CDRL-DQL's update written the plain way (torch's Huber loss, autograd, torch's Adam), as
    it was before the update took its gradients by hand: the reference the update must equal."""
    cfg = agent.config
    ready = agent.replay.size >= cfg.batch_size
    b = agent.replay.sample(agent.generators.uniform(cfg.batch_size, dtype=torch.float64), empty_ok=True)

    def q(net: BatchedMLP, x: torch.Tensor) -> torch.Tensor:
        return dueling_q(net(x)) if cfg.dueling else net(x)

    with torch.no_grad():
        best = q(agent.q, b["next_obs"]).argmax(-1, keepdim=True)
        target = b["reward"] + cfg.gamma * q(agent.q_target, b["next_obs"]).gather(-1, best).squeeze(-1)
    q_taken = q(agent.q, b["obs"]).gather(-1, b["action"].unsqueeze(-1)).squeeze(-1)
    loss = torch.nn.functional.smooth_l1_loss(q_taken, target, reduction="none").mean(dim=1)
    if not bool(ready.all()):
        loss = loss * ready
    optimizer.zero_grad()
    loss.sum().backward()
    optimizer.step()
    return loss.detach()


def test_the_dueling_gradient_is_autograds() -> None:
    torch.manual_seed(3)
    out = torch.randn(4, 7, 12, requires_grad=True)
    upstream = torch.randn(4, 7, 11)
    (expected,) = torch.autograd.grad((dueling_q(out) * upstream).sum(), [out])
    torch.testing.assert_close(dueling_q_gradient(upstream), expected, rtol=1e-6, atol=1e-6)
    q = dueling_q(out.detach())
    # V is the mean Q-value and the greedy level is the largest advantage's.
    torch.testing.assert_close(q.mean(-1), out[..., 0].detach())
    assert torch.equal(q.argmax(-1), out[..., 1:].argmax(-1))


@pytest.mark.parametrize("dueling", [False, True], ids=["plain", "dueling"])
def test_the_dqn_update_is_the_autograd_update_bit_for_bit(dueling: bool) -> None:
    """The hand-written gradient (``BatchedMLP.gradients``), the Huber loss's closed form and the
    bare fused Adam kernel change no bit of what CDRL-DQL learns: two members, one of them below
    a batch at first (its loss masked), against torch's own loss, autograd and ``torch.optim.Adam``;
    with the plain head and with the dueling one."""
    config = dqn.DQNConfig(**TINY, scenario="train", batch_size=8, target_update_every=3, dueling=dueling)

    def filled() -> tuple[dqn.DQN, Callable[[list[int]], None]]:
        agent = dqn.DQN(config, [member_seeds(0), member_seeds(1)])
        rng = torch.Generator().manual_seed(5)

        def add(counts: list[int]) -> None:
            keep = torch.arange(max(counts))[None, :] < torch.tensor(counts)[:, None]
            shape = tuple(keep.shape)
            agent.replay.add(
                keep,
                obs=torch.rand(*shape, agent.row, generator=rng),
                action=torch.randint(0, agent.levels, shape, generator=rng),
                reward=torch.randn(shape, generator=rng) * 3,
                next_obs=torch.rand(*shape, agent.row, generator=rng),
            )

        add([20, 3])
        return agent, add

    agent, add_mine = filled()
    reference, add_theirs = filled()
    params = [*reference.q.weights, *reference.q.biases]
    optimizer = torch.optim.Adam(params, lr=config.lr, fused=True)
    for step in range(8):
        if step == 4:  # member 1 reaches a batch: its mask goes
            add_mine([5, 30])
            add_theirs([5, 30])
        expected = _autograd_dqn_update(reference, optimizer)
        if (step + 1) % config.target_update_every == 0:
            with torch.no_grad():
                torch._foreach_copy_(list(reference.q_target.parameters()), params)
        got = agent.update()["losses/q"]
        assert torch.equal(got, expected), step
        mine = [*agent.q.weights, *agent.q.biases, *agent.q_target.parameters()]
        theirs = [*params, *reference.q_target.parameters()]
        assert all(torch.equal(a, b) for a, b in zip(mine, theirs, strict=True)), step
    assert float(agent.optimizer.step_count) == 8.0


def test_member_seeds_are_distinct_across_base_seeds() -> None:
    drawn = [member_seeds(s) for s in range(101)]
    values = [v for m in drawn for v in (m.env, m.init, m.torch)]
    assert len(set(values)) == len(values)
    assert member_seeds(7) == member_seeds(7)
    with pytest.raises(ValueError, match="non-negative"):
        member_seeds(-1)


def test_parse_seeds() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("3") == [3]
    assert parse_seeds("0,2,5-7,2") == [0, 2, 5, 6, 7]
    for bad in ("", "a", "5-3", "-1", "1-"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


def test_grouped_reset_gives_each_group_its_own_batch() -> None:
    grouped = cdrl.RadarVectorEnv(6, "train", seed=0)
    obs, _ = grouped.reset(seed=[3, 4])
    alone = [cdrl.RadarVectorEnv(3, "train", seed=s) for s in (3, 4)]
    firsts = [a.reset(seed=s)[0] for a, s in zip(alone, (3, 4), strict=True)]
    np.testing.assert_array_equal(obs, np.concatenate(firsts))
    rng = np.random.default_rng(0)
    for _ in range(300):
        a = rng.uniform(0, 0.6, (6, 5))
        obs, r, *_ = grouped.step(a)
        parts = [env.step(a[3 * g : 3 * g + 3]) for g, env in enumerate(alone)]
        np.testing.assert_array_equal(obs, np.concatenate([p[0] for p in parts]))
        np.testing.assert_array_equal(r, np.concatenate([p[1] for p in parts]))
    with pytest.raises(ValueError, match="dividing num_envs"):
        grouped.reset(seed=[1, 2, 3, 4])


def test_population_replay_keeps_each_members_transitions() -> None:
    replay = PopulationReplay(2, 5, {"x": ((), torch.float32)})
    keep = torch.tensor([[True, True, True], [False, True, False]])
    for step in range(3):
        replay.add(keep, x=torch.full((2, 3), float(step)) + torch.tensor([0.0, 0.1, 0.2]))
    assert replay.size.tolist() == [5, 3] and replay.position.tolist() == [4, 3]
    assert sorted(replay.data["x"][0].tolist()) == pytest.approx([1.1, 1.2, 2.0, 2.1, 2.2])
    assert replay.data["x"][1, :3].tolist() == pytest.approx([0.1, 1.1, 2.1])
    gens = MemberGenerators([member_seeds(0), member_seeds(1)])
    batch = replay.sample(gens.uniform(400, dtype=torch.float64))["x"]
    assert batch.shape == (2, 400)
    assert set(np.round(batch[1].numpy().astype(np.float64), 4).tolist()) == {0.1, 1.1, 2.1}  # never an unwritten slot
    with pytest.raises(ValueError, match="empty"):
        PopulationReplay(1, 4, {"x": ((), torch.float32)}).sample(torch.zeros(1, 2, dtype=torch.float64))


def _networks(path: Path) -> dict[str, torch.Tensor]:
    state = checkpoint.load(path)
    return {f"{net}.{k}": v for net, sd in state["networks"].items() for k, v in sd.items()}


@pytest.mark.parametrize("module", [ddpg, dqn])
def test_changing_one_members_seed_leaves_the_others_bit_identical(module, tmp_path: Path) -> None:
    config = module.DDPGConfig(**TINY) if module is ddpg else module.DQNConfig(**TINY)
    a = module.train(config, tmp_path / "a", seeds=[0, 1, 2], progress=False)
    b = module.train(config, tmp_path / "b", seeds=[0, 9, 2], progress=False)
    for k in (0, 2):
        na, nb = _networks(a[k]), _networks(b[k])
        assert all(torch.equal(na[key], nb[key]) for key in na), f"member {k} changed"
    na, nb = _networks(a[1]), _networks(b[1])
    assert not all(torch.equal(na[key], nb[key]) for key in na)
    # ... and a population of one trains what that member trained inside the population.
    single = dataclasses.replace(config, seed=2)
    [alone] = module.train(single, tmp_path / "alone", progress=False)
    ns, n2 = _networks(alone), _networks(a[2])
    for key in ns:
        torch.testing.assert_close(ns[key], n2[key], rtol=1e-4, atol=1e-5)
    # λ moves by α (Σ τ / T0 − Θmax) a slot with α = 5000: the networks' float32 rounding of a
    # dwell (the tolerance above) moves it by ~5000 · 2⁻²⁴ ≈ 3e-4, which shows where λ sits at 0.
    assert checkpoint.load(alone)["lagrange_multipliers"] == pytest.approx(
        checkpoint.load(a[2])["lagrange_multipliers"], rel=1e-6, abs=1e-3
    )


def test_logs_name_losses_lambda_and_budget(tmp_path: Path) -> None:
    ddpg.train(ddpg.DDPGConfig(**TINY), tmp_path / "d", progress=False)
    dqn.train(dqn.DQNConfig(**TINY), tmp_path / "q", progress=False)
    d_head = (tmp_path / "d" / "log.csv").read_text().splitlines()[0].split(",")
    q_head = (tmp_path / "q" / "log.csv").read_text().splitlines()[0].split(",")
    assert {"losses/critic", "losses/actor", "train_lagrange_multiplier", "train_budget_fraction"} <= set(d_head)
    assert {"losses/q", "epsilon", "train_lagrange_multiplier", "train_budget_fraction"} <= set(q_head)


def test_the_batched_held_out_evaluation_is_each_members_own(tmp_path: Path) -> None:
    paths = ddpg.train(ddpg.DDPGConfig(**TINY), tmp_path / "p", seeds=[0, 1], progress=False)
    for path in paths:
        last = (path.parent / "log.csv").read_text().splitlines()
        row = dict(zip(last[0].split(","), last[-1].split(","), strict=True))
        alone = cdrl.evaluate(
            agents.load(path), "train", episodes=1, seed=10_000, progress=False, record_series=False, time={"episode_slots": 30}
        )
        assert float(row["eval_utility"]) == pytest.approx(alone.per_episode["utility"][0], rel=1e-4)
        assert float(row["eval_budget_fraction"]) == pytest.approx(alone.per_episode["budget_fraction"][0], rel=1e-4)


def test_a_members_envs_share_the_mean_of_their_dual_updates(tmp_path: Path) -> None:
    """``dual_scope = "member"``: after a vector step every env of a member holds the mean of
    the paper's per-env updates λ + α (Σ τ/T0 − Θmax), clamped at 0, in the env and in the
    observation; members keep their own λ."""
    config = ddpg.DDPGConfig(**TINY, dual_scope="member")
    members = [member_seeds(0), member_seeds(1)]
    run = TrainingRun(config, ddpg.DDPG(config, members), members, [tmp_path / "a", tmp_path / "b"])
    scen, alpha = run.env.scenario, 5000.0  # the scenario's dual learning rate (docs/model.md §6)
    at = observation_layout("centralized", scen.max_tracks).multiplier
    fractions = np.random.default_rng(0).uniform(0.85, 1.0, (5, 16))
    for t in range(5):
        before = run.env.lagrange_multipliers().copy()
        obs, _, _, _, infos = run.env.step(run.env.baseline_actions("oa", fractions[t]))
        own = np.maximum(0.0, before + alpha * (infos["budget_fraction"] - scen.budget_limit))
        np.testing.assert_allclose(run.env.lagrange_multipliers(), own)  # each env's own rule first
        shared = run._share_multipliers(obs)
        expected = own.reshape(2, 8).mean(axis=1).repeat(8)
        np.testing.assert_allclose(run.env.lagrange_multipliers(), expected)
        np.testing.assert_allclose(shared[:, at], expected)
        np.testing.assert_array_equal(np.delete(shared, at, axis=1), np.delete(obs, at, axis=1))
    lam = run.env.lagrange_multipliers()
    assert lam[0] != lam[8] and lam.min() > 0  # the members' episodes differ, and so do their λ
    with pytest.raises(ValueError, match="dual_scope"):
        ddpg.DDPGConfig(**TINY, dual_scope="batch").validate()


def test_the_held_out_evaluation_runs_on_its_own_scenario(tmp_path: Path) -> None:
    """CDRL-DQL trains on ``train_long`` and logs its held-out episodes on ``train``
    (``eval_scenario``): the log's numbers are that scenario's, and a scenario with another
    number of track slots is refused before training."""
    config = dqn.DQNConfig(**TINY)
    assert (config.scenario, config.eval_scenario) == ("train_long", "train")
    [path] = dqn.train(config, tmp_path / "q", progress=False)
    last = (path.parent / "log.csv").read_text().splitlines()
    row = dict(zip(last[0].split(","), last[-1].split(","), strict=True))
    kw = {"episodes": 1, "seed": 10_000, "progress": False, "record_series": False, "time": {"episode_slots": 30}}
    on_train = cdrl.evaluate(agents.load(path), "train", **kw).per_episode["utility"][0]
    on_long = cdrl.evaluate(agents.load(path), "train_long", **kw).per_episode["utility"][0]
    assert on_train != on_long
    assert float(row["eval_utility"]) == pytest.approx(on_train, rel=1e-4)
    with pytest.raises(ValueError, match="track slots"):
        ddpg.train(ddpg.DDPGConfig(**TINY, eval_scenario="train_dense"), tmp_path / "d", progress=False)
