"""CDRL-DQL (``agents.dqn``): the dueling head, the range features, stacking seeds, and the stacked
policies acting as each alone (:func:`assert_stack_acts_as_each_alone`, which the experiments'
tests use too)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import agents
from cdrl.agents import dqn
from cdrl.agents.scaling import Scaling
from cdrl.policies import action_space_of

TINY = {"total_steps": 640, "num_envs": 8, "learning_starts": 160, "eval_every": 320, "eval_episodes": 2, "eval_slots": 40}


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


def test_weight_averaging_follows_the_trained_dqn_and_changes_nothing_else(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Under ``average_rate`` τ the checkpoint's acting network ``q`` is the running average of
    the DQN's weights after every update, θ̄ₜ = θ̄ₜ₋₁ + max(τ, 1/t) (θₜ − θ̄ₜ₋₁) (recomputed here
    from the recorded weights: the plain mean of the first 1/τ updates, so nothing of the initial
    weights, then exponential), while the DQN itself (``q_online``), its target network and so
    every transition are those of the run without averaging, bit for bit; the held-out
    evaluation acts with the average; τ = 1 acts with the DQN itself."""
    import torch

    from cdrl.agents import checkpoint

    tau = 0.05
    average: dict[str, list[torch.Tensor]] = {}
    original = dqn.DQN.update

    def recording(self: dqn.DQN) -> dict:
        out = original(self)
        online = [p.detach() for p in self.q.parameters()]
        rate = max(tau, 1.0 / self.updates)
        average["reference"] = [torch.lerp(a, p, rate) for a, p in zip(average.get("reference", online), online, strict=True)]
        assert self.q_average is not None
        average["trained"] = [p.detach().clone() for p in self.q_average.parameters()]
        return out

    [plain] = dqn.train(dqn.DQNConfig(**TINY), tmp_path / "plain", progress=False)
    monkeypatch.setattr(dqn.DQN, "update", recording)
    [averaged] = dqn.train(dqn.DQNConfig(**TINY, average_rate=tau), tmp_path / "averaged", progress=False)
    monkeypatch.undo()
    assert checkpoint.load(averaged)["updates"] > 2 / tau  # both phases of the average ran
    for ours, reference in zip(average["trained"], average["reference"], strict=True):
        torch.testing.assert_close(ours, reference, rtol=0, atol=0)
    p, a = checkpoint.load(plain)["networks"], checkpoint.load(averaged)["networks"]
    assert set(a) == {"q", "q_online", "q_target"} and set(p) == {"q", "q_target"}
    for key in p["q"]:
        torch.testing.assert_close(a["q_online"][key], p["q"][key], rtol=0, atol=0)
        torch.testing.assert_close(a["q_target"][key], p["q_target"][key], rtol=0, atol=0)
    assert any(not torch.equal(a["q"][key], p["q"][key]) for key in p["q"])
    # The training columns of the log are the plain run's; the held-out ones are the average's.
    logs = [(tmp_path / run / "log.csv").read_text().splitlines() for run in ("plain", "averaged")]
    header = logs[0][0].split(",")
    assert logs[1][0].split(",") == header
    columns = [[line.split(",") for line in log[1:]] for log in logs]
    for i, name in enumerate(header):
        same = [row[i] for row in columns[0]] == [row[i] for row in columns[1]]
        if name.startswith("train_") or name.startswith("losses/") or name in ("env_steps", "updates", "epsilon"):
            assert same, name
    assert not all(
        [row[i] for row in columns[0]] == [row[i] for row in columns[1]] for i, n in enumerate(header) if n.startswith("eval_")
    )
    # The policy file keeps the average and acts with it.
    policy = agents.load(agents.export_policy(averaged, tmp_path / "policy" / "checkpoint.pt"))
    for key, value in policy.q.state_dict().items():
        torch.testing.assert_close(value, a["q"][key], rtol=0, atol=0)
    [copied] = dqn.train(dqn.DQNConfig(**TINY, average_rate=1.0), tmp_path / "copied", progress=False)
    c = checkpoint.load(copied)["networks"]
    for key in p["q"]:
        torch.testing.assert_close(c["q"][key], p["q"][key], rtol=0, atol=0)
    with pytest.raises(ValueError, match="average_rate must lie in"):
        dqn.DQNConfig(**TINY, average_rate=0.0).validate()


def test_an_averaged_run_resumes_its_average_and_only_with_its_averaging(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A resumed run with weight averaging starts from the saved average (not from the DQN) and
    goes on with the rate schedule of its restored update count, max(τ, 1/t), to the recurrence
    recomputed from the recorded weights; resumed with the averaging switched (a resumed run's
    config is its command line), it is refused in one line instead of loading the average as
    the DQN. (A resumed run is not the uninterrupted one: the replay is not checkpointed.)"""
    import torch

    from cdrl.agents import checkpoint
    from cdrl.agents.batched import member_networks

    tau, short = 0.05, {**TINY, "total_steps": TINY["total_steps"] // 2}
    [path] = dqn.train(dqn.DQNConfig(**short, average_rate=tau), tmp_path / "run", progress=False)
    saved = checkpoint.load(path)
    average: dict[str, list[torch.Tensor]] = {}
    original = dqn.DQN.update

    def recording(self: dqn.DQN) -> dict:
        assert self.q_average is not None
        if not average:  # the first update after the resume: the average it starts from is the saved one
            for key, value in member_networks({"q": self.q_average, "q_online": self.q}, 0).items():
                for name, tensor in value.items():
                    torch.testing.assert_close(tensor, saved["networks"][key][name], rtol=0, atol=0)
            assert self.updates == saved["updates"]
            average["reference"] = [p.detach().clone() for p in self.q_average.parameters()]
        out = original(self)
        rate = max(tau, 1.0 / self.updates)
        online = [p.detach() for p in self.q.parameters()]
        average["reference"] = [torch.lerp(a, p, rate) for a, p in zip(average["reference"], online, strict=True)]
        average["trained"] = [p.detach().clone() for p in self.q_average.parameters()]
        return out

    monkeypatch.setattr(dqn.DQN, "update", recording)
    dqn.train(dqn.DQNConfig(**TINY, average_rate=tau), tmp_path / "run", resume=True, progress=False)
    monkeypatch.undo()
    assert checkpoint.load(path)["updates"] > saved["updates"]
    for ours, reference in zip(average["trained"], average["reference"], strict=True):
        torch.testing.assert_close(ours, reference, rtol=0, atol=0)
    with pytest.raises(ValueError, match="trained with weight averaging: resume the run with the --average-rate"):
        dqn.train(dqn.DQNConfig(**{**TINY, "total_steps": 960}), tmp_path / "run", resume=True, progress=False)
    dqn.train(dqn.DQNConfig(**short), tmp_path / "plain", progress=False)
    with pytest.raises(ValueError, match="trained without weight averaging: resume the run without --average-rate"):
        dqn.train(dqn.DQNConfig(**TINY, average_rate=tau), tmp_path / "plain", resume=True, progress=False)
