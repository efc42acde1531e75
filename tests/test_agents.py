"""The trainers and their shared pieces: buffers, target updates, action bounds, λ, checkpoints,
resuming, tiny smoke runs of every algorithm."""

from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import checkpoint, ddpg, dqn, occupancy
from cdrl.agents.networks import Actor, soft_update
from cdrl.agents.scaling import Scaling
from cdrl.policies import action_space_of

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 2, "eval_slots": 40}


def test_soft_and_hard_target_updates() -> None:
    a, b = Actor(11, 5), Actor(11, 5)
    before = [p.clone() for p in b.parameters()]
    soft_update(b, a, 0.25)
    for t, s, old in zip(b.parameters(), a.parameters(), before, strict=True):
        torch.testing.assert_close(t, 0.75 * old + 0.25 * s)
    soft_update(b, a, 1.0)
    for t, s in zip(b.parameters(), a.parameters(), strict=True):
        torch.testing.assert_close(t, s)


def test_scaling() -> None:
    s = Scaling(5, 2.5)
    obs = np.array([[np.e - 1, 0, 0, 0, 0, 2.5, 0, 0, 0, 1.25, 5000.0]])
    out = s.centralized(obs)
    assert out.dtype == np.float32
    np.testing.assert_allclose(out[0, [0, 5, 9, 10]], [1 / 12, 1.0, 0.5, np.log1p(0.5)], rtol=1e-6)
    assert s.reward(np.array([-2e4]))[0] == pytest.approx(-2.0)


def test_ddpg_warmup_and_executed_fractions() -> None:
    occupied = torch.tensor([[True, False, True, False, False], [False] * 5, [True] * 5]).repeat_interleave(200, dim=0)
    f = occupancy.simplex_splits(torch.empty(600, 6).exponential_(generator=torch.Generator().manual_seed(0)), occupied)
    assert (f[200:400] == 0).all() and (f[:200, [1, 3, 4]] == 0).all()
    assert (f >= 0).all() and (f.sum(dim=1) <= 1 + 1e-6).all()
    # uniform on the simplex of (2 slots, scan): each share has mean 1/3
    np.testing.assert_allclose(f[:200, [0, 2]].mean(dim=0).numpy(), 1 / 3, atol=0.05)
    raw = np.array([[0.9, 0.7, 0.6, 0.0, 0.0], [0.2, 0.3, 0.0, 0.0, 0.0]], np.float32)
    executed = occupancy.executed_fractions(raw, np.array([[True, False, True, False, False], [True, True, False, False, False]]))
    np.testing.assert_allclose(executed, [[0.6, 0, 0.4, 0, 0], [0.2, 0.3, 0, 0, 0]], rtol=1e-6)


def test_slot_relabelling() -> None:
    from cdrl.agents.population import MemberGenerators, member_seeds
    from cdrl.agents.symmetry import permute_slot_blocks

    perm = MemberGenerators([member_seeds(0)]).permutations(20_000, 3)[0]
    assert sorted(map(tuple, torch.unique(perm, dim=0).tolist())) == sorted(
        [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    )
    np.testing.assert_allclose((perm == 0).float().mean(dim=0).numpy(), 1 / 3, atol=0.02)  # uniform over positions
    # DDPG row [costs | dwells | λ] with N = 3: both blocks move together, λ stays put.
    x = torch.tensor([[10.0, 20.0, 30.0, 1.0, 2.0, 3.0, 99.0]])
    out = permute_slot_blocks(x, torch.tensor([[2, 0, 1]]), (0, 3))
    assert out.tolist() == [[30.0, 10.0, 20.0, 3.0, 1.0, 2.0, 99.0]]
    assert x.tolist() == [[10.0, 20.0, 30.0, 1.0, 2.0, 3.0, 99.0]]  # input untouched


def test_ddpg_actions_lie_in_the_box() -> None:
    policy = ddpg.DDPGPolicy(Actor(11, 5), Scaling(5, 2.5))
    obs = np.abs(np.random.default_rng(0).normal(0, 1e5, (256, 11)))
    a = policy.act(obs)
    assert a.shape == (256, 5) and (a >= 0).all() and (a <= 2.5).all()


def test_lambda_rises_over_budget_and_falls_under() -> None:
    env = cdrl.RadarVectorEnv(4, "case3_slow", seed=0)
    env.reset(seed=0)
    while not env.tracks()["active"].any(axis=1).all():
        env.step(np.zeros((4, 5)))
    lam = env.lagrange_multipliers().copy()
    env.step(np.full((4, 5), 2.5))
    assert (env.lagrange_multipliers() > lam).all()
    lam = env.lagrange_multipliers().copy()
    env.step(np.zeros((4, 5)))
    assert (env.lagrange_multipliers() < lam).all()


@pytest.mark.parametrize(
    ("module", "extra"), [(ddpg, {}), (dqn, {}), (dqn, {"dueling": True})], ids=["ddpg", "dqn", "dqn-dueling"]
)
def test_smoke_checkpoint_and_resume(module, extra: dict, tmp_path: Path) -> None:
    config = module.DDPGConfig(**TINY) if module is ddpg else module.DQNConfig(**TINY, **extra)
    [path] = module.train(config, tmp_path / "run", progress=False)
    state = checkpoint.load(path)
    assert state["env_steps"] == 640 and state["updates"] > 0 and len(state["lagrange_multipliers"]) == 8
    # save → load → identical actions
    policy, again = agents.load(path), agents.load(tmp_path / "run")
    env = cdrl.RadarVectorEnv(3, "case1", seed=1, observation=policy.observation, action_space=action_space_of(policy))
    obs, _ = env.reset(seed=1)
    for _ in range(120):
        a = policy.act(obs, env)
        np.testing.assert_array_equal(a, again.act(obs, env))
        obs, *_ = env.step(a)
    # a resumed run continues the step count and λ
    config.total_steps = 960
    module.train(config, tmp_path / "run", resume=True, progress=False)
    resumed = checkpoint.load(path)
    assert resumed["env_steps"] == 960 and resumed["updates"] > state["updates"]
    log = (tmp_path / "run" / "log.csv").read_text().splitlines()
    assert [line.split(",")[0] for line in log[1:]] == ["320", "640", "960"]
    # the wrong algorithm, or a policy-only export, does not resume
    other = dqn if module is ddpg else ddpg
    other_config = other.DDPGConfig(**TINY) if other is ddpg else other.DQNConfig(**TINY)
    with pytest.raises(ValueError, match="checkpoint, not"):
        other.train(other_config, tmp_path / "run", resume=True, progress=False)
    agents.export_policy(path, tmp_path / "policy" / "checkpoint.pt")
    np.testing.assert_array_equal(agents.load(tmp_path / "policy").act(obs, env), agents.load(path).act(obs, env))
    with pytest.raises(ValueError, match="policy only"):
        module.train(config, tmp_path / "policy", resume=True, progress=False)


def test_dueling_seeds_stack_and_act_as_each_alone(tmp_path: Path) -> None:
    """Two seeds of a dueling CDRL-DQL, side by side in one batched network (what the evaluation
    runs), pick each the levels it picks alone; a plain and a dueling seed do not stack."""
    from cdrl.policies import stack

    dqn.train(dqn.DQNConfig(**TINY, dueling=True), tmp_path / "duel", seeds=[0, 1], progress=False)
    [plain] = dqn.train(dqn.DQNConfig(**TINY), tmp_path / "plain", progress=False)
    members = [p for _, p in agents.load_seeds(tmp_path / "duel")]
    assert all(m.q.dueling for m in members) and not agents.load(plain).q.dueling
    assert stack([members[0], agents.load(plain)], 3) is None
    assert_stack_acts_as_each_alone(members, sliced=True)


def assert_stack_acts_as_each_alone(members: list, sliced: bool) -> cdrl.RadarVectorEnv:
    """Two CDRL-DQL seeds stacked on one env of 6 radars pick, for 60 slots of Case I, the levels
    each picks alone on its 3 (``sliced``: from its own rows of the observation; otherwise from
    the whole env's, for agents that read the env beyond it); returns the env."""
    from cdrl.policies import stack

    together = stack(members, 3)
    env = cdrl.RadarVectorEnv(6, "case1", seed=2, observation="per_target", action_space=action_space_of(members[0]))
    obs, _ = env.reset(seed=2)
    for _ in range(60):
        a = together.act(obs, env)
        for k, m in enumerate(members):
            rows = slice(3 * k, 3 * (k + 1))
            alone = m.act(obs[rows], env) if sliced else m.act(obs, env)[rows]
            np.testing.assert_array_equal(a[rows], alone)
        obs, *_ = env.step(a)
    return env


def test_range_features_hold_each_rows_own_range_then_every_slots() -> None:
    """The extended per-target row: the scaled observation, its own track's range, then every
    slot's, each the track state's distance over 20 km and 0 for an empty slot."""
    env = cdrl.RadarVectorEnv(3, "case1", seed=4, observation="per_target", action_space="seconds")
    obs, _ = env.reset(seed=4)
    for _ in range(400):
        obs, *_ = env.step(env.baseline_actions("oa"))
    scaling = Scaling(5, env.scenario.revisit_interval_s)
    x = dqn.features(obs, env, scaling, ranges=True)
    tracks = env.tracks()
    r = np.where(tracks["active"], np.linalg.norm(tracks["state"][..., :2], axis=-1), 0.0) / 20_000.0
    assert x.shape == (3, 5, 3 * 5 + 3) == (3, 5, dqn.row_length(5, True)) and tracks["active"].any()
    np.testing.assert_array_equal(x[..., :12], scaling.per_target(obs))
    np.testing.assert_allclose(x[..., 12], r, rtol=1e-6)
    np.testing.assert_allclose(x[..., 13:], np.broadcast_to(r[:, None, :], (3, 5, 5)), rtol=1e-6)
    np.testing.assert_array_equal(dqn.features(obs, None, scaling, ranges=False), scaling.per_target(obs))
    with pytest.raises(ValueError, match="needs the env"):
        dqn.features(obs, None, scaling, ranges=True)


def test_a_range_observing_dql_trains_stacks_and_needs_its_env(tmp_path: Path) -> None:
    from cdrl.policies import stack

    config = dqn.DQNConfig(**TINY, observe_range=True, relabel_slots=True)
    dqn.train(config, tmp_path / "range", seeds=[0, 1], progress=False)
    members = [p for _, p in agents.load_seeds(tmp_path / "range")]
    assert [m.name for m in members] == ["CDRL-DQL+R"] * 2 and members[0].q.net[0].in_features == 18
    [plain] = dqn.train(dqn.DQNConfig(**TINY), tmp_path / "plain", progress=False)
    assert stack([members[0], agents.load(plain)], 3) is None
    env = assert_stack_acts_as_each_alone(members, sliced=False)
    with pytest.raises(ValueError, match="needs the env"):
        members[0].act(env.observe())


def test_resume_restores_lambda(tmp_path: Path) -> None:
    [path] = ddpg.train(ddpg.DDPGConfig(**TINY), tmp_path / "run", progress=False)
    state = checkpoint.load(path)
    state["lagrange_multipliers"] = [123.0] * 8
    checkpoint.save(path, state)
    config = ddpg.DDPGConfig(**{**TINY, "total_steps": 648, "learning_starts": 10_000})
    ddpg.train(config, tmp_path / "run", resume=True, progress=False)
    lam = checkpoint.load(path)["lagrange_multipliers"]
    # One slot on from λ = 123: λ + α g with g ≤ 1 − Θmax = 0.1, so at most 623 (λ0 is 5000).
    assert all(0.0 <= v <= 123.0 + 5000.0 * 0.1 + 1e-9 for v in lam), lam


@pytest.mark.parametrize("algo", ["sb3-td3", "sb3-sac", "sb3-ddpg"])
def test_sb3_smoke(algo: str, tmp_path: Path) -> None:
    from cdrl.agents import sb3

    path = sb3.train(algo, "train", 1200, 0, tmp_path / algo, num_envs=4, progress=False)
    policy = agents.load(path)
    r = cdrl.evaluate(policy, "case1", episodes=1, progress=False, time={"episode_slots": 50})
    assert np.isfinite(r.per_episode["utility"]).all()


def test_bad_checkpoints_fail_clearly_and_never_run_code(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        agents.load(tmp_path / "missing.pt")
    [path] = dqn.train(dqn.DQNConfig(**TINY), tmp_path / "run", progress=False)
    raw = path.read_bytes()
    cases = {
        "empty": b"",
        "zeros": bytes(len(raw)),
        "truncated": raw[: len(raw) // 2],
        "flipped": raw[:-100] + bytes([raw[-100] ^ 1]) + raw[-99:],
        "torch.save, no header": raw[raw.index(b"\n") + 1 :],
    }
    for name, data in cases.items():
        (tmp_path / f"{name}.pt").write_bytes(data)
        with pytest.raises(checkpoint.CheckpointError):
            agents.load(tmp_path / f"{name}.pt")
    # A payload that would run code when unpickled, with a valid header and checksum: refused.
    import hashlib
    import io
    import pickle

    class Exploit:
        def __reduce__(self):
            return (Path(tmp_path / "pwned").write_text, ("ran",))

    body = io.BytesIO()
    torch.save({"algo": "dqn", "x": Exploit()}, body)
    payload = body.getvalue()
    header = b"cdrl-checkpoint %d %s\n" % (checkpoint.FORMAT_VERSION, hashlib.sha256(payload).hexdigest().encode())
    (tmp_path / "evil.pt").write_bytes(header + payload)
    with pytest.raises(checkpoint.CheckpointError):
        checkpoint.load(tmp_path / "evil.pt")
    assert not (tmp_path / "pwned").exists()
    assert pickle  # (imported for the reducer protocol above)
    # A readable checkpoint whose content this version's trainer does not write: named, not a
    # KeyError or TypeError from deep inside the policy's constructor.
    state = checkpoint.load(path)
    for changed in {
        "no algo": {k: v for k, v in state.items() if k != "algo"},
        "no networks": {k: v for k, v in state.items() if k != "networks"},
        "cem-oa without a rule": {"algo": "cem-oa"},
        "cem-oa rule of another version": {"algo": "cem-oa", "rule": {"cap": 0.95, "gain": 1.0}},
    }.values():
        checkpoint.save(tmp_path / "odd.pt", changed)
        with pytest.raises(checkpoint.CheckpointError, match=r"odd\.pt"):
            agents.load(tmp_path / "odd.pt")
    checkpoint.save(tmp_path / "seedless.pt", {k: v for k, v in state.items() if k != "seed"})
    with pytest.raises(checkpoint.CheckpointError, match="names no seed"):
        agents.load_seeds(tmp_path / "seedless.pt")
    assert [s for s, _ in agents.load_seeds(path)] == [state["seed"]]


def test_a_failed_save_keeps_the_previous_checkpoint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = checkpoint.save(tmp_path / "c.pt", {"algo": "ddpg", "value": torch.ones(3)})
    import os

    def full_disk(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full_disk)
    with pytest.raises(OSError, match="No space"):
        checkpoint.save(path, {"algo": "ddpg", "value": torch.zeros(3)})
    monkeypatch.undo()
    assert torch.equal(checkpoint.load(path)["value"], torch.ones(3))
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]  # no temporary file left behind


def test_a_policy_for_another_number_of_track_slots_is_refused() -> None:
    policy = ddpg.DDPGPolicy(Actor(7, 3), Scaling(3, 2.5))
    with pytest.raises(ValueError, match="trained for 3 track slots; case1 has 5"):
        cdrl.evaluate(policy, "case1", episodes=1, progress=False)
    with pytest.raises(ValueError, match="num_envs must be at least 1"):
        cdrl.evaluate(ddpg.DDPGPolicy(Actor(11, 5), Scaling(5, 2.5)), "case1", episodes=1, num_envs=-2, progress=False)


def test_a_registered_trainer_loads_and_takes_its_options_and_a_taken_name_is_refused(tmp_path: Path) -> None:
    from cdrl import pretrained
    from cdrl.cli import build_parser

    shipped = checkpoint.load(pretrained.path_of("dqn", 0))
    checkpoint.save(tmp_path / "mine.pt", shipped | {"algo": "mine"})
    # Unknown until registered: a clear error that says how to register it.
    with pytest.raises(checkpoint.CheckpointError, match=r"mine\.pt: unknown algorithm 'mine' .*cdrl\.agents\.register"):
        agents.load(tmp_path / "mine.pt")
    dql = agents.trainers()["dqn"]
    agents.register("mine", dql)
    assert list(agents.trainers()) == ["ddpg", "dqn", "cem-oa", "set-ddpg", "mine"]
    assert agents.train_options()["max_track_fraction"].defaults["mine"] == dqn.DQNConfig().max_track_fraction
    # The parser is made when it is built, so it has the registered trainer's options.
    args = build_parser().parse_args(["train", "--algo", "mine", "--max-track-fraction", "0.8"])
    assert args.algo == "mine" and args.max_track_fraction == 0.8
    assert isinstance(agents.load(tmp_path / "mine.pt"), dqn.DQNPolicy)
    for taken in ("mine", "ddpg", "sb3-td3"):
        with pytest.raises(ValueError, match=f"algorithm '{taken}' is already a trainer's name"):
            agents.register(taken, dql)
    with pytest.raises(TypeError, match=r"takes a cdrl\.agents\.Trainer"):
        agents.register("other", dql.config)
