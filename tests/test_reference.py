"""The Rust core against the independent numpy reference (cdrl.reference).

Driven by one externally supplied noise sequence and one action sequence, the two must agree
step by step (observations, rewards, metrics, track states, truth) to 1e-9; under their own
random streams, their episode statistics must agree within confidence intervals.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

import cdrl
from cdrl import scenarios
from cdrl.evaluation import confidence_interval
from cdrl.reference import ReferenceRadarEnv

METRICS = ("utility", "tracking_cost", "n_miss", "budget_fraction", "requested_fraction", "lagrange_multiplier", "cost")
METRICS += ("targets_present", "tracks", "confirmations", "confirmed_target_id", "confirmed_initiation_slots")
METRICS += ("max_track_cost", "lost_tracks")

STRESS = """
name = "stress"
[time]
episode_slots = 150
[motion]
truth_process_noise = 0.5
[spawn]
interval_slots = 15
probability = 0.6
max_age_slots = 60
[scan]
false_alarm_probability = 0.4
[tracker]
max_tracks = 2
[[targets]]
appear_slot = 0
position_m = [19800.0, 0.0]
velocity_mps = [4.0, 0.0]
[[targets]]
appear_slot = 0
position_m = [-3000.0, 4000.0]
velocity_mps = [1.0, 1.0]
max_age_slots = 25
[[targets]]
appear_slot = 2
position_m = [6000.0, -2000.0]
velocity_mps = [-1.0, 0.5]
[[targets]]
appear_slot = 4
position_m = [-7000.0, -7000.0]
velocity_mps = [0.5, 0.5]
"""


def close(a: object, b: object) -> None:
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    scale = max(1.0, float(np.abs(b).max())) if b.size else 1.0
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * scale)


def actions(rng: np.random.Generator, n: int = 5) -> np.ndarray:
    """Zero dwells, over-budget actions and ordinary ones for ``n`` track slots (each dwell
    scaled by 5 / n, so that the sums are what five slots would request)."""
    r = rng.random()
    if r < 0.2:
        return np.zeros(n)
    if r < 0.4:
        return rng.uniform(0.0, 2.0 * 5 / n, n)
    return rng.uniform(0.0, 0.6 * 5 / n, n)


def run_pair(scenario: cdrl.Scenario, steps: int, seed: int, starve: int = 0) -> dict[str, int]:
    """Steps the core and the reference side by side; with ``starve`` > 0, track slot 0 gets
    no dwell for ``starve`` slots in every ``2 * starve``, so that tracks are lost."""
    rng = np.random.default_rng(seed)
    noise = (rng.random(400_000), rng.standard_normal(400_000))
    rust, ref = cdrl.RadarEnv(scenario, noise=noise), ReferenceRadarEnv(scenario, noise=noise)
    close(rust.reset()[0], ref.reset()[0])
    n = scenario.max_tracks
    seen = {"confirmations": 0, "zero": 0, "over": 0, "false_alarm_tracks": 0, "exits": 0, "queue_full": 0, "lost": 0}
    held: set[int] = set()
    for t in range(steps):
        if t % 25 == 0:  # the replaying binding's baseline allocation, on the state both hold
            for rule in ("ea", "da"):  # the reference has no OA
                close(rust.baseline_action(rule, 0.8), ref.baseline_action(rule, 0.8))
        a = actions(rng, n)
        if starve and t % (2 * starve) < starve:
            a[0] = 0.0
        o1, r1, te1, tr1, i1 = rust.step(a)
        o2, r2, te2, tr2, i2 = ref.step(a)
        close(o1, o2)
        close(r1, r2)
        assert (te1, tr1) == (te2, tr2), t
        for key in METRICS:
            close(i1[key], i2[key])
        t1, t2 = rust.tracks(), ref.tracks()
        np.testing.assert_array_equal(t1["active"], t2["active"])
        np.testing.assert_array_equal(t1["target_id"], t2["target_id"])
        close(t1["state"], t2["state"])
        close(t1["covariance"], t2["covariance"])
        g1, g2 = rust.targets(), ref.targets()
        np.testing.assert_array_equal(g1["id"], g2["id"])
        np.testing.assert_array_equal(g1["age"], g2["age"])
        close(g1["state"], g2["state"])
        seen["confirmations"] += int(i1["confirmations"])
        seen["zero"] += int(not a.any())
        seen["over"] += int(i1["requested_fraction"] > 1.0 and i1["tracks"] > 0)
        seen["false_alarm_tracks"] += int((t1["active"] & (t1["target_id"] < 0)).any())
        seen["exits"] += int(i1["targets_present"] > len(g1["id"]))
        seen["queue_full"] += int(i1["tracks"] == n and i1["n_miss"] > 0)
        # A track lost (docs/model.md §5): its target still present, its track gone.
        now = {int(i) for i in t1["target_id"][t1["active"]] if i >= 0}
        seen["lost"] += len((held - now) & {int(i) for i in g1["id"]})
        assert int(i1["lost_tracks"]) >= len((held - now) & {int(i) for i in g1["id"]})
        held = now
        if tr1:
            close(rust.reset()[0], ref.reset()[0])
            held = set()
            seen["resets"] = seen.get("resets", 0) + 1
    assert rust._core.consumed == tuple(ref.noise.used)
    return seen


# Every scenario file but dense_30 (the reference's assignment is a brute-force search,
# exponential in the initiation buffers: 30 there, 5 s a slot; dense_20 checks N > 5) and the
# crossing scenarios (their association is checked against Stone Soup, their pairs by the core's
# tests; the reference refuses both).
CROSSING = scenarios.CROSSING_CASES + scenarios.CROSSING_TRAINING


@pytest.mark.parametrize("name", [n for n in scenarios.NAMES if n != "dense_30" and n not in CROSSING])
def test_step_by_step_on_every_case_file(name: str) -> None:
    # The dense scenarios' 10-30 tracks make the numpy reference slow: shorter episodes. An
    # episode whose first target appears late (Case IV's, at slot 3200) runs until 400 slots past it.
    listed = tomllib.loads(scenarios.path_of(name).read_text(encoding="utf-8"))
    first = min((int(t["appear_slot"]) for t in listed.get("targets", []) + listed.get("arc_targets", [])), default=0)
    slots = first + 400 if name in scenarios.PAPER_NAMES else 150
    scenario = scenarios.load(name, time={"episode_slots": slots})
    seen = run_pair(scenario, slots + 100, seed=sum(map(ord, name)))  # past the end and into a second episode
    assert seen["confirmations"] >= 1 and seen["zero"] > 0 and seen["over"] > 0 and seen["resets"] == 1


def test_the_reference_refuses_what_it_does_not_implement() -> None:
    with pytest.raises(ValueError, match="reliable association"):
        ReferenceRadarEnv(scenarios.load("parallel_gnn"))
    with pytest.raises(ValueError, match="spawn model"):
        ReferenceRadarEnv(scenarios.load("train", spawn={"pair_probability": 0.5}))


def test_step_by_step_under_stress(tmp_path: Path) -> None:
    path = tmp_path / "stress.toml"
    path.write_text(STRESS)
    seen = run_pair(scenarios.load(path), 300, seed=4)
    # The scenario exercises every path: confirmations, exits, a full initiation queue, zero and
    # over-budget actions.
    assert seen["confirmations"] >= 4, seen
    assert seen["exits"] >= 2, seen
    assert seen["queue_full"] > 0, seen
    assert seen["zero"] > 0 and seen["over"] > 0, seen


def test_step_by_step_when_tracks_are_lost(tmp_path: Path) -> None:
    """Starved tracks are lost (docs/model.md §5) in the same slot in both, and their targets
    re-enter through the scan."""
    path = tmp_path / "stress.toml"
    path.write_text(STRESS)
    seen = run_pair(scenarios.load(path, tracker={"max_tracks": 3}), 300, seed=5, starve=40)
    assert seen["lost"] >= 3, seen
    seen = run_pair(scenarios.load("train", time={"episode_slots": 400}), 400, seed=6, starve=40)
    assert seen["lost"] >= 3 and seen["confirmations"] >= seen["lost"], seen


def test_per_target_observation_agrees() -> None:
    rng = np.random.default_rng(8)
    noise = (rng.random(100_000), rng.standard_normal(100_000))
    scenario = scenarios.load("train", time={"episode_slots": 100})
    rust = cdrl.RadarEnv(scenario, observation="per_target", noise=noise)
    ref = ReferenceRadarEnv(scenario, observation="per_target", noise=noise)
    close(rust.reset()[0], ref.reset()[0])
    for _ in range(100):
        levels = rng.integers(0, 11, 5)
        o1, *_ = rust.step(levels)
        o2, *_ = ref.step(levels * 0.25)
        close(o1, o2)


def test_replay_errors() -> None:
    with pytest.raises(ValueError, match="ran out"):
        cdrl.RadarEnv("train", noise=(np.full(3, 0.5), np.zeros(3)))  # the reset draws 14
    env = cdrl.RadarEnv("train", noise=(np.full(40, 0.5), np.zeros(3)))
    env.reset()
    with pytest.raises(ValueError, match="ran out"):
        for _ in range(100):
            env.step(np.full(5, 0.3))
    with pytest.raises(ValueError, match="uniforms"):
        cdrl.RadarEnv("train", noise=(np.full(3, 1.5), np.zeros(3)))
    with pytest.raises(ValueError, match="seed"):
        cdrl.RadarEnv("train", noise=(np.full(30, 0.5), np.zeros(3))).reset(seed=1)
    ref = ReferenceRadarEnv("train", noise=(np.full(40, 0.5), np.zeros(3)))
    with pytest.raises(ValueError, match="ran out"):
        for _ in range(100):
            ref.step(np.full(5, 0.3))


def test_statistics_agree_under_their_own_streams() -> None:
    """Mean utility, N_miss, T_init and confirmations over seeded train episodes under EA."""
    episodes, slots = 16, 600
    scenario = scenarios.load("train", time={"episode_slots": slots})

    rust = {"utility": [], "n_miss": [], "t_init": [], "confirmations": []}
    vec = cdrl.RadarVectorEnv(episodes, scenario, seed=100)
    vec.reset(seed=100)
    sums = np.zeros((3, episodes))
    inits: list[list[int]] = [[] for _ in range(episodes)]
    for _ in range(slots):
        _, _, _, _, info = vec.step(vec.baseline_actions("ea", 0.9))
        sums += [info["utility"], info["n_miss"], info["confirmations"]]
        for e in range(episodes):
            inits[e] += [
                int(s)
                for i, s in zip(info["confirmed_target_id"][e], info["confirmed_initiation_slots"][e], strict=False)
                if i >= 0 and s >= 0
            ]
    rust["utility"], rust["n_miss"], rust["confirmations"] = list(sums[0] / slots), list(sums[1] / slots), list(sums[2])
    rust["t_init"] = [float(np.mean(x)) if x else np.nan for x in inits]

    ref: dict[str, list[float]] = {"utility": [], "n_miss": [], "t_init": [], "confirmations": []}
    for e in range(episodes):
        env = ReferenceRadarEnv(scenario, seed=1000 + e)
        env.reset()
        u = m = c = 0.0
        ts: list[int] = []
        for _ in range(slots):
            _, _, _, _, info = env.step(env.baseline_action("ea", 0.9))
            u, m, c = u + info["utility"], m + info["n_miss"], c + info["confirmations"]
            ts += [
                int(s)
                for i, s in zip(info["confirmed_target_id"], info["confirmed_initiation_slots"], strict=False)
                if i >= 0 and s >= 0
            ]
        ref["utility"].append(u / slots)
        ref["n_miss"].append(m / slots)
        ref["confirmations"].append(c)
        ref["t_init"].append(float(np.mean(ts)) if ts else np.nan)
    for key in rust:
        a, b = confidence_interval(np.array(rust[key])), confidence_interval(np.array(ref[key]))
        assert a.overlaps(b), f"{key}: Rust {a} vs reference {b}"


def test_step_by_step_with_every_episode_randomised() -> None:
    # Both features drawn in every episode, four episodes: the draws, the weights and the
    # interference each episode runs with agree with the reference's own implementation.
    scenario = scenarios.load(
        "train_randomized",
        randomize={"asset_weights_probability": 1.0, "interference_probability": 1.0},
        time={"episode_slots": 100},
    )
    seen = run_pair(scenario, 350, seed=21)
    assert seen["confirmations"] >= 1 and seen["resets"] == 3
