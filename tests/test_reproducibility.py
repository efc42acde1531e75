"""The recipe check (``cdrl.reproducibility``, ``cdrl check-recipe``): its verdicts from
hand-made results whose statistics are known, and a smoke run at tiny size end to end (the real
check trains five seeds per recipe and is recorded in docs/training.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cdrl import reproducibility
from cdrl.agents import dqn
from cdrl.cli import main
from cdrl.evaluation import EvaluationResult
from cdrl.reporting import MethodResults, prob_improvement, share_above_ea
from cdrl.scenarios import CASES

TINY = {"total_steps": 1280, "num_envs": 8, "learning_starts": 320, "eval_every": 640, "eval_episodes": 1, "eval_slots": 30}


def method(name: str, utility: np.ndarray, max_cost: float = 1e4, seeds: list[int] | None = None) -> MethodResults:
    """A method on Case II whose seeds score ``utility`` ``(seeds, episodes)``."""
    utility = np.atleast_2d(utility)
    runs = [
        EvaluationResult(
            policy=name,
            scenario="case2",
            seed=0,
            slots=10,
            revisit_interval_s=2.5,
            budget_limit=0.9,
            track_fraction=None,
            decision_latency_us=1.0,
            per_episode={"utility": row, "max_track_cost": np.full(row.shape, max_cost)},
        )
        for row in utility
    ]
    return MethodResults(name, "case2", runs, seeds if seeds is not None else (list(range(len(runs))) if len(runs) > 1 else None))


def test_a_case_holds_within_the_tolerance_and_fails_outside_it_or_above_the_cost_bound() -> None:
    rng = np.random.default_rng(0)
    episodes = 10
    ea, da = method("EA", np.full(episodes, -120.0)), method("DA", np.full(episodes, -110.0))
    shipped = method("shipped", -100.0 + rng.normal(0, 0.1, (5, episodes)), seeds=[0, 1, 2, 3, 4])
    close = method("fresh", -102.0 + rng.normal(0, 0.1, (5, episodes)), seeds=[5, 6, 7, 8, 9])
    check = reproducibility.CaseCheck("case2", shipped, close, ea, da)
    assert check.iqm_gap == pytest.approx(-0.02, abs=1e-3)
    assert check.verdicts(shipped) == {"EA": True, "DA": True} and check.failures == []
    # Seeds 0.1 apart around a 2 % gap: its interval is tight around it and clear of 0.
    gap = check.gap_interval
    assert gap.mean == pytest.approx(check.iqm_gap) and -0.021 < gap.low < gap.mean < gap.high < -0.019
    # Seeds that spread 10 % apart: the same gap is one five seeds cannot resolve.
    noisy = method("fresh", -102.0 + rng.normal(0, 10.0, (5, episodes)), seeds=[5, 6, 7, 8, 9])
    wide = reproducibility.CaseCheck("case2", shipped, noisy, ea, da).gap_interval
    assert wide.low < 0 < wide.high
    # 5 % off: outside the ±3 %; and below DA, so the DA verdict differs too.
    far = method("fresh", -105.0 + rng.normal(0, 0.1, (5, episodes)), seeds=[5, 6, 7, 8, 9])
    fails = reproducibility.CaseCheck("case2", shipped, far, ea, da).failures
    assert any("IQM -5.0%" in f for f in fails), fails
    worse = method("fresh", -112.0 + rng.normal(0, 0.1, (5, episodes)), seeds=[5, 6, 7, 8, 9])
    fails = reproducibility.CaseCheck("case2", shipped, worse, ea, da).failures
    assert any(f.startswith("beats DA: shipped True, fresh False") for f in fails), fails
    # ... with the margins the verdict thresholds: the shipped interval ~10 above DA's, the fresh ~2 below.
    [da_failure] = [f for f in fails if f.startswith("beats DA")]
    shipped_margin, fresh_margin = (
        float(v) for v in da_failure.split("(IQM low − DA's IQM high ")[1].split(", needs")[0].split(" / ")
    )
    assert shipped_margin == pytest.approx(10.0, abs=0.3) and fresh_margin == pytest.approx(-2.0, abs=0.3), da_failure
    assert da_failure.endswith("needs > 0)")
    # A fresh population at EA's level half the time: the EA verdict flips, and its P shows it.
    half = np.where(np.arange(episodes) % 2 == 0, -130.0, -100.0)[None, :] + rng.normal(0, 0.1, (5, episodes))
    fails = reproducibility.CaseCheck("case2", shipped, method("fresh", half, seeds=[5, 6, 7, 8, 9]), ea, da).failures
    # Every fresh seed is at EA's level in half the episodes, and the failure names each so.
    assert any(
        f == "beats EA: shipped True, fresh False (P(X > EA) 1.000 / 0.500, needs ≥ 0.9; seeds above EA in under 0.9 "
        "of the episodes: shipped none / fresh 5 (0.500), 6 (0.500), 7 (0.500), 8 (0.500), 9 (0.500))"
        for f in fails
    ), fails
    # One seed of five below EA in every episode: P = 0.8, and the failure names that seed alone.
    one_low = np.where(np.arange(5)[:, None] == 3, -130.0, -100.0) + rng.normal(0, 0.1, (5, episodes))
    fails = reproducibility.CaseCheck("case2", shipped, method("fresh", one_low, seeds=[5, 6, 7, 8, 9]), ea, da).failures
    assert any(f.endswith("in under 0.9 of the episodes: shipped none / fresh 8 (0.000))") for f in fails), fails
    # ... and the report's seed table shows that seed at EA's level, the others above it.
    check = reproducibility.CaseCheck("case2", shipped, method("fresh", one_low, seeds=[5, 6, 7, 8, 9]), ea, da)
    header, _, row = reproducibility.seed_table([check])[2:5]
    cells = {k.strip(): v.strip() for k, v in zip(header.strip("|").split("|"), row.strip("|").split("|"), strict=True)}
    assert cells["EA"] == "-120" and cells["fresh 8"].startswith("-130") and cells["fresh 8"].endswith("[0.000]")
    assert all(
        cells[f"{side} {seed}"].endswith("[1.000]") for side, seed in [("shipped", 0), ("shipped", 4), ("fresh", 5), ("fresh", 9)]
    )
    costly = method("fresh", -100.0 + rng.normal(0, 0.1, (5, episodes)), max_cost=2e6, seeds=[5, 6, 7, 8, 9])
    fails = reproducibility.CaseCheck("case2", shipped, costly, ea, da).failures
    assert fails == ["a track cost 2e+06 m² (bound 1e+06)"]


def test_each_seeds_share_above_ea_averages_to_the_populations_p() -> None:
    """Against one EA run, rliable's P(X > EA) is the mean over seeds of each seed's share of
    episodes above EA (ties half): the per-seed shares split P, they do not restate it."""
    rng = np.random.default_rng(1)
    x = rng.integers(-5, 5, (7, 40)).astype(float)  # integers, so that ties occur
    ea = rng.integers(-5, 5, 40).astype(float)
    pop, base = method("x", x, seeds=list(range(10, 17))), method("EA", ea)
    shares = share_above_ea(pop, base)
    assert list(shares) == list(range(10, 17))
    expected = [((row > ea).sum() + 0.5 * (row == ea).sum()) / 40 for row in x]
    assert list(shares.values()) == pytest.approx(expected)
    assert np.mean(list(shares.values())) == pytest.approx(prob_improvement(pop, base), abs=1e-12)
    with pytest.raises(ValueError, match="same episodes"):
        share_above_ea(pop, method("EA", ea[:30]))
    with pytest.raises(ValueError, match="without seeds"):
        share_above_ea(MethodResults("x", "case2", pop.results, None), base)


def test_a_smoke_check_of_tiny_populations_end_to_end(tmp_path: Path) -> None:
    dqn.train(dqn.DQNConfig(**TINY), tmp_path / "zero", seeds=[0, 1], progress=False)
    dqn.train(dqn.DQNConfig(**TINY), tmp_path / "five", seeds=[5, 6], progress=False)
    checks = reproducibility.check(
        "dqn", tmp_path / "five", episodes=1, out=tmp_path / "check", against=tmp_path / "zero", time={"episode_slots": 200}
    )
    assert [c.case for c in checks] == list(CASES)
    assert all(c.fresh.seeds == [5, 6] and c.shipped.seeds == [0, 1] for c in checks)
    md, js = reproducibility.write(tmp_path / "check", "dqn", checks, "cdrl check-recipe dqn --seeds 5-6")
    record = json.loads(js.read_text())
    assert [c["case"] for c in record["cases"]] == list(CASES)
    assert all(isinstance(c["failures"], list) and set(c["verdicts_fresh"]) == {"EA", "DA"} for c in record["cases"])
    assert all(set(c["iqm_gap_interval"]) == {"mean", "low", "high"} for c in record["cases"])
    assert all(0.0 <= c["verdict_statistics_fresh"]["EA"] <= 1.0 for c in record["cases"])
    assert all(
        set(c["share_above_ea_by_seed"]["fresh"]) == {"5", "6"} and set(c["share_above_ea_by_seed"]["shipped"]) == {"0", "1"}
        for c in record["cases"]
    )
    assert all(
        c["verdicts_fresh"]["DA"] == (c["verdict_statistics_fresh"]["DA"] > 0) for c in record["cases"]
    )  # the verdict is its statistic's threshold
    assert md.read_text().count("\n| Case") == 2 * len(CASES)  # the cases' table and the seeds'
    assert "| case | EA | DA | shipped 0 | shipped 1 | fresh 5 | fresh 6 |" in md.read_text()
    # The same seeds on both sides are refused: fresh seeds must be new ones.
    with pytest.raises(ValueError, match="shipped seeds"):
        reproducibility.check("dqn", tmp_path / "zero", episodes=1, against=tmp_path / "zero")


def test_the_command_line_refuses_bad_input_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for argv, message in [
        (["check-recipe", "dqm", "--out", str(tmp_path / "o")], "did you mean 'dqn'"),
        (["check-recipe", "dqn", "--episodes", "0", "--out", str(tmp_path / "o")], "--episodes 0"),
        (["check-recipe", "dqn", "--trained", str(tmp_path / "none"), "--out", str(tmp_path / "o")], "none"),
    ]:
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
