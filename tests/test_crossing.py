"""The crossing cases and dwells with origin uncertainty in the env (docs/model.md §11): the
files are their generator's, the targets meet where the generator says, the GOSPA a step
reports is the GOSPA of the env's own tracks and truth, a rollout does not depend on the thread
count, and an unscored scenario reports no association metric."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import baselines, scenarios
from cdrl._core import gospa
from cdrl.envs.vector import RadarVectorEnv
from cdrl.policies import action_space_of
from tools.cases import make_crossing

INFOS = ("gospa", "gospa_localisation", "gospa_missed", "gospa_false", "track_swaps", "tracks", "lost_tracks")


def test_the_crossing_files_are_their_generators_and_their_targets_meet(tmp_path: Path) -> None:
    for path in make_crossing.write(tmp_path):
        assert path.read_text() == scenarios.path_of(path.stem).read_text(), f"{path.stem} was edited by hand"
    t_s = make_crossing.MEET_SLOT * make_crossing.T0_S
    for c in make_crossing.CROSSINGS:
        gnn, jpda = (tomllib.loads(scenarios.path_of(f"{c.name}_{rule}").read_text()) for rule in make_crossing.RULES)
        assert gnn["targets"] == jpda["targets"]
        assert (gnn["association"]["rule"], jpda["association"]["rule"]) == ("gnn", "jpda")
        meeting = gnn["targets"][: len(c.headings_rad)]
        at = [np.add(t["position_m"], np.multiply(t["velocity_mps"], t_s)) for t in meeting]
        spread = max(np.hypot(*(a - b)) for a in at for b in at)
        assert spread == pytest.approx(max(c.offsets_m) - min(c.offsets_m), abs=0.01)
        assert math.hypot(*np.mean(at, axis=0)) == pytest.approx(make_crossing.MEET_RANGE_M, abs=1.0)
        speeds = [math.hypot(*t["velocity_mps"]) for t in gnn["targets"][: len(c.headings_rad)]]
        assert speeds == pytest.approx([make_crossing.SPEED_MPS] * len(speeds))


def _run(case: str, slots: int, num_threads: int | None = None, **overrides: object) -> list[dict[str, np.ndarray]]:
    """DA on ``case`` for ``slots`` slots, 3 envs: each step's infos, with the truth before the
    step and the tracks after it."""
    da = baselines.all_baselines()[1]
    scen = scenarios.load(case, **overrides)
    env = RadarVectorEnv(
        3, scen, seed=5, observation=da.observation, action_space=action_space_of(da), infos=INFOS, num_threads=num_threads
    )
    obs, _ = env.reset(seed=[5])
    out = []
    for _ in range(slots):
        truth = env.targets()
        obs, _, _, _, info = env.step(da.act(obs, env))
        out.append({**{k: np.array(v) for k, v in info.items()}, "truth": truth, "tracks": env.tracks(), "obs": obs.copy()})
    return out


@pytest.mark.parametrize(("case", "overrides"), [("crossing_shallow_jpda", {}), ("case1", {"association.score": True})])
def test_a_steps_gospa_is_that_of_its_tracks_and_truth(case: str, overrides: dict[str, object]) -> None:
    steps = _run(case, 300, **overrides)
    checked = 0
    for step in steps:
        for e in range(3):
            if step["lost_tracks"][e] or len(step["truth"][e]["id"]) == 0:
                continue  # a deletion after the score changes the track set
            tr = step["tracks"]
            tracks = tr["state"][e][tr["active"][e]][:, :2]
            truths = step["truth"][e]["state"][:, :2]
            want = gospa(tracks, truths, 500.0)
            assert step["gospa"][e] == pytest.approx(want["distance"], rel=1e-12)
            assert step["gospa_missed"][e] == pytest.approx(want["missed"], rel=1e-12)
            assert step["gospa_false"][e] == pytest.approx(want["false"], rel=1e-12)
            assert step["track_swaps"][e] <= len(tracks)
            checked += 1
    assert checked > 600


def test_a_jpda_rollout_does_not_depend_on_the_thread_count() -> None:
    one, two = _run("converging_jpda", 400, num_threads=1), _run("converging_jpda", 400, num_threads=2)
    for a, b in zip(one, two, strict=True):
        assert np.array_equal(a["obs"], b["obs"]) and np.array_equal(a["gospa"], b["gospa"])
        assert np.array_equal(a["track_swaps"], b["track_swaps"])


def test_gnn_and_jpda_differ_on_one_episode_and_truth_scores_nothing() -> None:
    da = baselines.all_baselines()[1]
    cases = ("parallel_gnn", "parallel_jpda")
    runs = {c: cdrl.evaluate(da, c, episodes=2, seed=0, progress=False, record_series=False) for c in cases}
    gnn, jpda = (runs[c].per_episode for c in ("parallel_gnn", "parallel_jpda"))
    assert np.all(np.isfinite(gnn["gospa_m"])) and np.all(np.isfinite(jpda["gospa_m"]))
    assert not np.array_equal(gnn["tracking_cost"], jpda["tracking_cost"])
    plain = cdrl.evaluate(da, "case1", episodes=1, seed=0, progress=False, record_series=False, **{"time.episode_slots": 50})
    assert np.isnan(plain.per_episode["gospa_m"]).all() and np.isnan(plain.per_episode["track_swaps"]).all()
