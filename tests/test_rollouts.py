"""Rollouts and datasets: the core's loop gives the Python loop's arrays bit for bit, chunking
changes nothing, episode metrics match ``cdrl.evaluate``, and the Parquet and Minari datasets
round-trip (and regenerate from their own headers), sharded locally or on Ray alike."""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import cdrl
from cdrl import datasets, rollouts
from cdrl.baselines import baseline
from cdrl.cli import main

SHORT = {"time": {"episode_slots": 60}}


def _same(a: rollouts.RolloutBatch, b: rollouts.RolloutBatch) -> None:
    np.testing.assert_array_equal(a.initial_observations, b.initial_observations)
    for f in ("observations", "actions", "rewards", "terminations", "truncations", "resets"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert a.infos.keys() == b.infos.keys() and a.episodes.keys() == b.episodes.keys()
    for k in a.infos:
        np.testing.assert_array_equal(a.infos[k], b.infos[k], err_msg=k)
    for k in a.episodes:
        # Episode means are cumulative-sum differences: equal across chunkings to rounding.
        np.testing.assert_allclose(a.episodes[k], b.episodes[k], rtol=1e-12, atol=1e-9, err_msg=k)


class InPython:
    """A baseline the rollout code cannot recognise, so it runs through the Python loop."""

    observation = "ddpg"

    def __init__(self, rule: str, track_fraction: float) -> None:
        self.rule, self.track_fraction, self.name = rule, track_fraction, f"{rule}-in-python"
        self.calls = 0

    def act(self, observations: np.ndarray, env: cdrl.RadarVectorEnv) -> np.ndarray:
        self.calls += 1
        return env.baseline_actions(self.rule, self.track_fraction)


@pytest.mark.parametrize("rule", ["ea", "da", "oa"])
def test_the_core_loop_gives_the_python_loops_arrays(rule: str) -> None:
    # 130 slots of 60-slot episodes: two autoresets inside the run.
    fast = rollouts.collect(rule, "train", num_envs=6, slots=130, seed=2, track_fraction=0.8, **SHORT)
    python = InPython(rule, 0.8)
    slow = rollouts.collect(python, "train", num_envs=6, slots=130, seed=2, **SHORT)
    assert python.calls == 130
    _same(fast, slow)
    # A baseline object takes the core's path and gives the same arrays.
    _same(rollouts.collect(baseline(rule, 0.8), "train", num_envs=6, slots=130, seed=2, **SHORT), fast)
    assert fast.observations is not None and fast.observations.shape == (130, 6, 11)
    assert fast.resets is not None and fast.resets.sum() == 2 * 6
    assert fast.infos["tracks"].max() > 0


@pytest.mark.parametrize("policy", ["oa", "random", rollouts.Constant([0.5, 0.4, 0.3, 0.2, 0.1]), rollouts.Uniform(0.1, 0.3)])
def test_chunking_changes_nothing(policy: Any) -> None:
    whole = rollouts.collect(policy, "case2", num_envs=3, slots=140, seed=4, **SHORT)
    _same(rollouts.collect(policy, "case2", num_envs=3, slots=140, seed=4, chunk=17, **SHORT), whole)
    parts = list(rollouts.iter_collect(policy, "case2", num_envs=3, slots=140, seed=4, chunk=50, **SHORT))
    assert [p.first_slot for p in parts] == [0, 50, 100] and parts[-1].slots == 40
    _same(rollouts.RolloutBatch.concatenate(parts), whole)


def test_random_dwell_times_lie_in_their_range() -> None:
    b = rollouts.collect("random", "train", num_envs=8, slots=50, seed=0)
    s = cdrl.scenarios.load("train")
    high = 2 * s.budget_limit * s.revisit_interval_s / s.max_tracks
    assert b.actions is not None and (b.actions >= 0).all() and (b.actions < high).all()
    # 2000 draws of U[0, 0.9): mean 0.45, standard error 0.0058.
    assert abs(b.actions.mean() - high / 2) < 0.03


def test_episode_metrics_match_evaluate() -> None:
    b = rollouts.collect("oa", "case1", num_envs=3, slots=400, seed=5, time={"episode_slots": 400})
    r = cdrl.evaluate(baseline("oa"), "case1", episodes=3, seed=5, progress=False, time={"episode_slots": 400})
    for key in ("utility", "n_miss", "budget_fraction"):
        np.testing.assert_allclose(b.episodes[key], r.per_episode[key], rtol=1e-12, err_msg=key)
    np.testing.assert_array_equal(b.episodes["length"], [400, 400, 400])


def test_record_keeps_only_what_is_asked() -> None:
    b = rollouts.collect("ea", "case1", num_envs=2, slots=5, seed=0, record=("rewards", "actions"))
    assert b.observations is None and not b.infos and b.rewards is not None and b.actions is not None


def test_the_core_fills_only_what_a_record_needs_and_the_same_values() -> None:
    whole = rollouts.collect("da", "case2", num_envs=3, slots=140, seed=4, chunk=50, **SHORT)
    lean = rollouts.collect("da", "case2", num_envs=3, slots=140, seed=4, chunk=50, record=("rewards",), **SHORT)
    assert whole.rewards is not None and lean.rewards is not None
    np.testing.assert_array_equal(lean.rewards, whole.rewards)
    for key, v in whole.episodes.items():
        np.testing.assert_array_equal(lean.episodes[key], v, err_msg=key)
    # Without observations, the next chunk starts from the env's own: the same.
    parts = list(rollouts.iter_collect("da", "case2", num_envs=3, slots=140, seed=4, chunk=50, record=(), **SHORT))
    assert whole.observations is not None
    np.testing.assert_array_equal(parts[1].initial_observations, whole.observations[49])
    assert rollouts.core_outputs(()) == (
        "rewards",
        "terminations",
        "truncations",
        "resets",
        "utility",
        "tracking_cost",
        "n_miss",
        "budget_fraction",
    )
    env = cdrl.RadarVectorEnv(64, "train")
    lean_bytes, all_bytes = env.rollout_bytes_per_slot(rollouts.core_outputs(())), env.rollout_bytes_per_slot()
    assert lean_bytes < all_bytes / 4  # the observations and per-track-slot outputs are most of it
    with pytest.raises(ValueError, match='unknown step output "rewardz"; expected one of observations rewards'):
        env.rollout(cdrl._core.RolloutPolicy.constant(np.zeros(5)), 3, ["rewardz"])


def test_bad_arguments_are_clear_errors() -> None:
    with pytest.raises(ValueError, match="unknown policy"):
        rollouts.collect("greedy", "case1", num_envs=1, slots=2)
    with pytest.raises(ValueError, match="unknown record"):
        rollouts.collect("oa", "case1", num_envs=1, slots=2, record=("obs",))
    with pytest.raises(ValueError, match="slots"):
        rollouts.collect("oa", "case1", num_envs=1, slots=0)
    with pytest.raises(ValueError, match="track_fraction"):
        rollouts.collect("oa", "case1", num_envs=2, slots=2, track_fraction=1.5)
    with pytest.raises(ValueError, match="5 dwell times"):
        rollouts.collect(rollouts.Constant([0.1, 0.2]), "case1", num_envs=1, slots=2)
    with pytest.raises(ValueError, match="low"):
        rollouts.collect(rollouts.Uniform(0.5, 0.1), "case1", num_envs=1, slots=2)
    env = cdrl.RadarVectorEnv(2, "case1", seed=0)
    with pytest.raises(ValueError, match="slots must lie"):
        env.rollout(cdrl._core.RolloutPolicy.constant(np.zeros(5)), 10**12)


def _digest(*arrays: np.ndarray) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def test_a_parquet_dataset_round_trips_and_regenerates_from_its_header(tmp_path: Path) -> None:
    folder = datasets.write_dataset(tmp_path / "a", "da", "train", num_envs=4, episodes=6, seed=9, progress=False, **SHORT)
    header, cols = datasets.read_parquet(folder)
    assert len(cols["env"]) == 6 * 60 and cols["observation"].shape == (360, 11) and cols["action"].shape == (360, 5)
    # Round by round, env by env: envs 0 and 1 give two episodes, envs 2 and 3 one.
    assert [int((cols["env"] == m).sum()) for m in range(4)] == [120, 120, 60, 60]
    assert (cols["step"][cols["env"] == 0] == np.tile(np.arange(60), 2)).all()
    # A transition's next observation is the following transition's observation.
    env0 = cols["env"] == 0
    np.testing.assert_array_equal(cols["next_observation"][env0][:59], cols["observation"][env0][1:60])
    spec = datasets.DatasetSpec.from_header(header)
    again = datasets.write_dataset(
        tmp_path / "b",
        spec.policy,
        spec.scenario(),
        num_envs=spec.num_envs,
        episodes=spec.episodes,
        seed=spec.seed,
        shards=spec.shards,
        track_fraction=spec.track_fraction,
        progress=False,
    )
    _, cols2 = datasets.read_parquet(again)
    assert _digest(*cols.values()) == _digest(*cols2.values())
    # Arrow's own readers open the folder without cdrl: the header's name starts with "_".
    import pyarrow.parquet as pq

    table = pq.read_table(folder)
    assert table.num_rows == 360 and "observation" in table.column_names
    np.testing.assert_array_equal(table.column("env").to_numpy(), cols["env"])
    import pandas as pd

    frame = pd.read_parquet(folder)
    assert len(frame) == 360 and (frame["env"].to_numpy() == cols["env"]).all()
    # A dataset written before the rename (header "dataset.json") still reads.
    (folder / datasets.HEADER_FILE).rename(folder / "dataset.json")
    assert datasets.read_parquet(folder)[0] == header
    with pytest.raises(ValueError, match="already holds"):
        datasets.write_dataset(tmp_path / "a", "da", "train", num_envs=4, episodes=6, seed=9, progress=False, **SHORT)


def test_a_minari_dataset_loads_with_its_spaces_and_the_parquet_arrays(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    minari = pytest.importorskip("minari")
    kwargs = {"num_envs": 3, "episodes": 5, "seed": 1, "shards": 2, "progress": False, **SHORT}
    datasets.write_dataset(tmp_path / "minari", "oa", "case2", format="minari", **kwargs)
    pq = datasets.write_dataset(tmp_path / "pq", "oa", "case2", **kwargs)
    _, cols = datasets.read_parquet(pq)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ds = minari.load_dataset("cdrl/case2/oa-v0")
    assert ds.total_episodes == 5 and ds.total_steps == 5 * 60
    env = cdrl.RadarEnv("case2")
    assert ds.observation_space == env.observation_space
    assert ds.action_space.shape == env.action_space.shape and (ds.action_space.high == env.action_space.high).all()
    header = ds.storage.metadata["cdrl"]
    assert header["shards"] == 2 and header["policy"] == "oa" and "[reward]" in header["scenario_toml"]
    episodes = list(ds.iterate_episodes())
    assert [e.observations.shape for e in episodes] == [(61, 11)] * 5
    # Parquet rows are shard by shard and, within a shard, slot by slot and env by env; Minari
    # holds whole episodes. Regroup the rows into episodes (shard, env, episode) and compare the
    # two as sets (before the case calibration every action of these 60 slots was 0, and a
    # row-order comparison passed without comparing anything).
    shard = np.repeat(np.arange(2), [n * 60 for n in header["shard_episodes"]])
    keys = np.stack([shard, np.asarray(cols["env"]), np.asarray(cols["episode"])], axis=1)
    groups = [np.flatnonzero((keys == k).all(axis=1)) for k in np.unique(keys, axis=0)]

    def as_set(arrays: list[np.ndarray]) -> list[bytes]:
        return sorted(np.ascontiguousarray(a).tobytes() for a in arrays)

    assert np.abs(cols["action"]).sum() > 0
    assert as_set([e.actions for e in episodes]) == as_set([np.asarray(cols["action"])[g] for g in groups])
    assert as_set([e.infos["utility"][1:] for e in episodes]) == as_set([np.asarray(cols["utility"])[g] for g in groups])
    for e in episodes:
        assert e.truncations[-1] and not e.truncations[:-1].any() and not e.terminations.any()
    # The env that made the data comes back (Minari's recover_environment, which d3rlpy's
    # get_minari uses too): the registered env with the whole scenario and its episode length.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        recovered = ds.recover_environment()
    assert recovered.spec is not None and recovered.spec.max_episode_steps == 60
    assert recovered.unwrapped.scenario.to_toml() == cdrl.scenarios.load("case2", **SHORT).to_toml()
    obs, _ = recovered.reset(seed=1)
    assert obs.shape == (11,) and recovered.step(np.zeros(5))[0].shape == (11,)


@pytest.mark.slow
@pytest.mark.ray
def test_ray_shards_give_the_single_process_dataset(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    kwargs = {"num_envs": 2, "episodes": 4, "seed": 3, "shards": 2, "progress": False, **SHORT}
    local = datasets.write_dataset(tmp_path / "local", "ea", "case1", **kwargs)
    remote = datasets.write_dataset(tmp_path / "ray", "ea", "case1", ray=True, **kwargs)
    _, a = datasets.read_parquet(local)
    _, b = datasets.read_parquet(remote)
    assert _digest(*a.values()) == _digest(*b.values())
    assert sorted(p.name for p in Path(local).glob("*.parquet")) == sorted(p.name for p in Path(remote).glob("*.parquet"))


def test_shards_never_share_streams() -> None:
    seeds = datasets.shard_seeds(0, 8)
    assert len(set(seeds)) == 8 and seeds == datasets.shard_seeds(0, 8) and seeds[:4] != datasets.shard_seeds(1, 4)


def test_the_command_line_writes_a_dataset_and_refuses_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    main(["rollouts", "--policy", "ea", "--scenario", "case1", "--num-envs", "2", "--episodes", "2", "--chunk-slots", "500",
          "--out", str(tmp_path / "d")])  # fmt: skip
    header, cols = datasets.read_parquet(tmp_path / "d")
    assert header["episodes"] == 2 and len(cols["env"]) == 2 * 10000
    for bad in (["--num-envs", "0"], ["--episodes", "-1"], ["--format", "csv"], ["--slots", "500"]):
        with pytest.raises(SystemExit) as e:
            main(["rollouts", "--policy", "ea", "--out", str(tmp_path / "e"), *bad])
        assert e.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


@pytest.mark.parametrize("algo", ["ddpg", "dqn"])
def test_a_trained_agent_runs_through_the_vector_loop(algo: str) -> None:
    from cdrl import agents, pretrained
    from cdrl.policies import action_space_of

    seed = pretrained.seeds_of(algo)[0]
    agent = agents.load(pretrained.path_of(algo, seed))
    b = rollouts.collect(agent, "case1", num_envs=2, slots=30, seed=0)
    # The agent's own observation kind and action space: DQN's per-target rows; its levels as
    # capped dwell times (the shipped agents' scan floor), integer levels without the cap.
    expected = (30, 2, 11) if algo == "ddpg" else (30, 2, 5, 12)
    assert b.observations is not None and b.observations.shape == expected
    assert b.actions is not None and b.actions.shape == (30, 2, 5)
    assert (b.actions.dtype.kind == "i") == (action_space_of(agent) == "levels")
    if algo == "dqn":
        assert action_space_of(agent) == "seconds" and (b.actions.sum(-1) <= 0.95 * 2.5 + 1e-9).all()
    np.testing.assert_array_equal(b.initial_observations.shape, expected[1:])


def test_dataset_arguments_are_checked_before_anything_runs(tmp_path: Path) -> None:
    base = {"num_envs": 2, "progress": False, **SHORT}
    with pytest.raises(ValueError, match="unknown format"):
        datasets.write_dataset(tmp_path / "a", "oa", "case1", format="csv", **base)
    with pytest.raises(ValueError, match="policies a header can name"):
        datasets.write_dataset(tmp_path / "a", baseline("oa"), "case1", **base)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least shards"):
        datasets.write_dataset(tmp_path / "a", "oa", "case1", episodes=1, shards=2, **base)
    with pytest.raises(ValueError, match="shards"):
        datasets.write_dataset(tmp_path / "a", "oa", "case1", shards=0, **base)
    assert not (tmp_path / "a").exists()
    datasets.write_dataset(tmp_path / "m", "ea", "case1", episodes=1, format="minari", **base)
    with pytest.raises(ValueError, match="already exists"):
        datasets.write_dataset(tmp_path / "m", "ea", "case1", episodes=1, format="minari", **base)
    with pytest.raises(FileNotFoundError, match=r"dataset\.json"):
        datasets.read_parquet(tmp_path)


def _through_minari(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, policy: str, kwargs: dict[str, Any], dataset_id: str
) -> tuple[Any, Any]:
    """``policy``'s case1 dataset written as Minari's, loaded back by its default id, and the
    env Minari recovers from it (skipped without minari)."""
    minari = pytest.importorskip("minari")
    datasets.write_dataset(tmp_path / "minari", policy, "case1", format="minari", **kwargs)
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ds = minari.load_dataset(dataset_id)
        return ds, ds.recover_environment()


def test_a_shipped_dqn_seed_gives_a_per_target_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The DQN agents' data: one (N, 2N+2) row block per transition, each agent's row its own cost
    # then the centralized vector, and the agent's actions as it sends them to the env (the
    # shipped CDRL-DQL's levels pass its scan-floor cap, so they arrive as dwell seconds).
    from cdrl import agents, pretrained

    kwargs = {"num_envs": 2, "episodes": 2, "seed": 1, "progress": False, **SHORT}
    pq = datasets.write_dataset(tmp_path / "pq", "dqn:0", "case1", **kwargs)
    header, cols = datasets.read_parquet(pq)
    assert header["policy"] == "dqn:0" and header["observation"] == "per_target"
    obs = np.asarray(cols["observation"])
    assert obs.shape == (2 * 60, 5, 12)
    np.testing.assert_array_equal(obs[:, :, 0], obs[:, 0, 1:6])  # agent n's own cost is slot n's
    np.testing.assert_array_equal(obs[:, :, 1:], np.broadcast_to(obs[:, :1, 1:], obs[:, :, 1:].shape))
    # The same arrays as collecting with the agent directly (the header regenerates the data).
    policy = agents.load(pretrained.path_of("dqn", 0))
    direct = rollouts.collect(policy, "case1", num_envs=2, slots=60, seed=datasets.shard_seeds(1, 1)[0], **SHORT)
    assert direct.actions is not None and np.abs(direct.actions).sum() > 0
    np.testing.assert_array_equal(np.asarray(cols["action"]), direct.actions.reshape(-1, 5))
    ds, recovered = _through_minari(tmp_path, monkeypatch, "dqn:0", kwargs, "cdrl/case1/dqn-seed0-v0")
    assert ds.observation_space.shape == (5, 12) and next(ds.iterate_episodes()).observations.shape == (61, 5, 12)
    assert recovered.unwrapped.observation == "per_target"
    for bad in ("dqn:99", "ppo:0", "dqn:x", "dqn:0:seconds", "ddpg:0:levels"):
        with pytest.raises(ValueError, match=r"unknown policy|shipped seeds|acts in dwell levels"):
            datasets.write_dataset(tmp_path / bad.replace(":", "_"), bad, "case1", **kwargs)


def test_a_dqn_seeds_levels_give_a_multidiscrete_dataset(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The paper's DQN action space: each agent's greedy level itself, which the env turns into
    # dwell times (level l is l·T0/(L−1) s); the shipped agent's cap is off, so its sum may pass T0.
    import gymnasium as gym

    from cdrl import agents, pretrained
    from cdrl.agents.dqn import DQNPolicy
    from cdrl.agents.occupancy import LevelActions

    kwargs = {"num_envs": 2, "episodes": 2, "seed": 1, "progress": False, **SHORT}
    pq = datasets.write_dataset(tmp_path / "pq", "dqn:0:levels", "case1", **kwargs)
    header, cols = datasets.read_parquet(pq)
    assert header["policy"] == "dqn:0:levels" and header["action_space"] == "levels"
    actions = np.asarray(cols["action"])
    assert actions.shape == (2 * 60, 5) and actions.dtype.kind == "i"
    assert actions.min() >= 0 and actions.max() <= 10 and actions.sum() > 0
    shipped = agents.load(pretrained.path_of("dqn", 0))
    assert isinstance(shipped, DQNPolicy)
    uncapped = DQNPolicy(shipped.q, shipped.scaling, LevelActions(2.5, 11, None))
    direct = rollouts.collect(uncapped, "case1", num_envs=2, slots=60, seed=datasets.shard_seeds(1, 1)[0], **SHORT)
    assert direct.actions is not None
    np.testing.assert_array_equal(actions, direct.actions.reshape(-1, 5))
    ds, recovered = _through_minari(tmp_path, monkeypatch, "dqn:0:levels", kwargs, "cdrl/case1/dqn-seed0-levels-v0")
    assert ds.action_space == gym.spaces.MultiDiscrete([11] * 5)
    assert recovered.action_space == ds.action_space
    episode = next(ds.iterate_episodes())
    np.testing.assert_array_equal(episode.actions, direct.actions[:, 0])


def test_the_policy_loops_metric_means_are_the_cores_episode_means() -> None:
    # rollouts.loop.run, the loop evaluation, training and CEM-OA share, averages the slot
    # metrics of a whole episode as the core's own rollout does; the per-member reduction sums
    # the members' means slot by slot.
    from cdrl.rollouts import loop

    scen = cdrl.scenarios.load("case2", **SHORT)
    env = cdrl.RadarVectorEnv(4, scen, seed=3)
    obs, _ = env.reset(seed=3)
    sums, members = loop.MetricSums(4), loop.MetricSums(4, reduce=lambda v: v.reshape(2, 2).mean(axis=1))
    decided: list[int] = []
    last = loop.run(InPython("da", 0.9).act, env, obs, 60, observers=(sums, members), before=lambda t, e: decided.append(t))
    assert decided == list(range(60)) and sums.slots == 60 and last.shape == obs.shape
    core = rollouts.collect("da", scen, num_envs=4, slots=60, seed=3, record=())
    for m in ("utility", "tracking_cost", "n_miss", "budget_fraction"):
        np.testing.assert_allclose(sums.means()[m], core.episodes[m], rtol=1e-12, err_msg=m)
    np.testing.assert_allclose(members.means()["utility"], sums.means()["utility"].reshape(2, 2).mean(axis=1), rtol=1e-12)
    assert set(sums.means()) == set(loop.SLOT_METRICS) and loop.reported("lagrange_multiplier") == "lambda_mean"


def test_a_python_policy_collects_the_same_lean_record_as_the_core() -> None:
    class InPython:
        observation, name = "centralized", "da-in-python"

        def act(self, observations: np.ndarray, env: cdrl.RadarVectorEnv) -> np.ndarray:
            return env.baseline_actions("da", 0.8)

    kw = {"num_envs": 3, "slots": 140, "seed": 4, "record": ("rewards",), **SHORT}
    core = rollouts.collect("da", "case2", track_fraction=0.8, **kw)
    python = rollouts.collect(InPython(), "case2", **kw)
    assert core.rewards is not None and python.rewards is not None and not python.infos
    np.testing.assert_array_equal(python.rewards, core.rewards)
    for key, v in core.episodes.items():
        np.testing.assert_allclose(python.episodes[key], v, rtol=1e-12, err_msg=key)
