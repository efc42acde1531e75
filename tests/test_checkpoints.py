"""Checkpoints and the trainer registry (``agents.checkpoint``, ``agents.load``): tiny runs of each
trainer saved, resumed and loaded; bad files refused without running code; registration."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

import cdrl
from cdrl import agents
from cdrl.agents import checkpoint, ddpg, dqn
from cdrl.agents.networks import Actor
from cdrl.agents.scaling import Scaling
from cdrl.policies import action_space_of

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 2, "eval_slots": 40}


@pytest.mark.parametrize(
    ("module", "extra"),
    [(ddpg, {}), (dqn, {}), (dqn, {"dueling": True}), (dqn, {"average_rate": 0.01})],
    ids=["ddpg", "dqn", "dqn-dueling", "dqn-averaged"],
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
