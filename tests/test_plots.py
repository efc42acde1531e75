"""Every plot function writes a non-empty PNG from a tiny result."""

from pathlib import Path

import pytest

from cdrl import plots
from cdrl.baselines import DistanceAllocation, EqualAllocation
from cdrl.evaluation import EvaluationResult, evaluate, sweep


@pytest.fixture(scope="module")
def tiny() -> tuple[EvaluationResult, EvaluationResult]:
    kw = {"episodes": 2, "seed": 0, "progress": False, "time": {"episode_slots": 150}}
    return evaluate(EqualAllocation(), "case2", **kw), evaluate(DistanceAllocation(), "case2", **kw)


def is_png(path: Path) -> bool:
    return path.exists() and path.stat().st_size > 1000 and path.read_bytes()[:4] == b"\x89PNG"


def test_single_result_figures(tiny: tuple[EvaluationResult, EvaluationResult], tmp_path: Path) -> None:
    ea, da = tiny
    for fn in (plots.plot_trajectories, plots.plot_distances, plots.plot_dwell, plots.plot_weights):
        assert is_png(fn(ea, tmp_path / f"{fn.__name__}.png"))
    assert is_png(plots.plot_comparison([ea, da], tmp_path / "comparison.png"))
    written = plots.plot_result(ea, tmp_path / "all")
    assert len(written) == 4 and all(is_png(p) for p in written)


def test_interference_regions_and_sweep(tmp_path: Path) -> None:
    r = evaluate(EqualAllocation(), "case4", episodes=1, progress=False, time={"episode_slots": 100})
    assert is_png(plots.plot_trajectories(r, tmp_path / "case4.png"))
    s = sweep("case1", fractions=(0.5, 0.9), rules=("ea",), episodes=2, progress=False, time={"episode_slots": 100})
    assert is_png(plots.plot_sweep(s, tmp_path / "sweep.png", references={"EA δ=0.9": r}))


def test_moving_average() -> None:
    import numpy as np

    np.testing.assert_allclose(plots.moving_average(np.array([1.0, 2.0, 3.0, 4.0]), 2), [1.0, 1.5, 2.5, 3.5])
