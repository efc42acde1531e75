"""Every plot function writes a PNG from a tiny result, and the figures a reader meets first say
what they show: the comparison separates the methods with intervals, the learning curves fit
a page and name their scenarios, and no axis calls the utility τ (the dwell time's symbol)."""

import dataclasses
import struct
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.container import ErrorbarContainer

from cdrl import plots, statistics
from cdrl.baselines import DistanceAllocation, EqualAllocation, OptimizationAllocation
from cdrl.evaluation import EvaluationResult, evaluate, sweep


@pytest.fixture(scope="module")
def tiny() -> tuple[EvaluationResult, EvaluationResult, EvaluationResult]:
    kw = {"episodes": 3, "seed": 0, "progress": False, "time": {"episode_slots": 150}}
    return tuple(evaluate(rule, "case2", **kw) for rule in (EqualAllocation(), DistanceAllocation(), OptimizationAllocation()))


@pytest.fixture
def drawn(monkeypatch: pytest.MonkeyPatch) -> list[plt.Figure]:
    """The figures the plot functions save, kept for inspection (closing a figure keeps its artists)."""
    figures: list[plt.Figure] = []
    save = plots._save

    def keep(fig: plt.Figure, path: str | Path) -> Path:
        figures.append(fig)
        return save(fig, path)

    monkeypatch.setattr(plots, "_save", keep)
    return figures


def is_png(path: Path) -> bool:
    return path.exists() and path.stat().st_size > 1000 and path.read_bytes()[:4] == b"\x89PNG"


def png_size(path: Path) -> tuple[int, int]:
    """Width and height in pixels, from the PNG's IHDR chunk."""
    width, height = struct.unpack(">II", path.read_bytes()[16:24])
    return width, height


def every_label(fig: plt.Figure) -> list[str]:
    texts = [fig.get_suptitle()]
    for ax in fig.axes:
        texts += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title()]
    return texts


def test_single_result_figures(tiny: tuple[EvaluationResult, ...], tmp_path: Path) -> None:
    ea = tiny[0]
    for fn in (plots.plot_trajectories, plots.plot_distances, plots.plot_dwell, plots.plot_weights):
        assert is_png(fn(ea, tmp_path / f"{fn.__name__}.png"))
    written = plots.plot_result(ea, tmp_path / "all")
    assert len(written) == 4 and all(is_png(p) for p in written)


def test_comparison_is_one_interval_per_method_and_the_difference_to_oa(
    tiny: tuple[EvaluationResult, ...], tmp_path: Path, drawn: list[plt.Figure]
) -> None:
    ea, da, oa = tiny
    assert is_png(plots.plot_comparison([ea, da, oa], tmp_path / "comparison.png"))
    (fig,) = drawn
    utility, difference, n_miss = fig.axes
    assert [t.get_text() for t in utility.get_yticklabels()] == ["EA", "DA", "OA"]

    def bars(ax: plt.Axes) -> dict[str, ErrorbarContainer]:
        containers = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        return {c.get_label(): c for c in containers}

    assert list(bars(utility)) == list(bars(n_miss)) == ["EA", "DA", "OA"]
    assert list(bars(difference)) == ["EA", "DA"]  # OA is the dashed zero line
    # Each point is the statistic the reports print: the utility's IQM, and the IQM of the
    # episode-by-episode difference to OA.
    point = bars(utility)["DA"].lines[0].get_xdata()[0]
    assert point == pytest.approx(statistics.iqm(da.per_episode["utility"][None]).mean)
    paired = da.per_episode["utility"] - oa.per_episode["utility"]
    assert bars(difference)["DA"].lines[0].get_xdata()[0] == pytest.approx(statistics.iqm(paired[None]).mean)
    assert "OA" in difference.get_xlabel() and "N_miss" in n_miss.get_xlabel() and "m²" in utility.get_xlabel()
    assert "case2" in fig.get_suptitle() and "95 %" in fig.get_suptitle()


def test_comparison_pools_a_methods_seeds_into_one_row(
    tiny: tuple[EvaluationResult, ...], tmp_path: Path, drawn: list[plt.Figure]
) -> None:
    ea, da, _ = tiny
    second_seed = dataclasses.replace(da, policy="EA")  # a second run under EA's name
    plots.plot_comparison([ea, second_seed, da], tmp_path / "pooled.png")
    (fig,) = drawn
    assert len(fig.axes) == 2  # no OA: no difference panel
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == ["EA (2 seeds)", "DA"]
    assert len([c for c in fig.axes[0].containers if isinstance(c, ErrorbarContainer)]) == 2


def test_comparison_keeps_a_diverged_method_off_the_scale(
    tiny: tuple[EvaluationResult, ...], tmp_path: Path, drawn: list[plt.Figure]
) -> None:
    ea, da, oa = tiny
    blown_up = ea.per_episode | {"utility": ea.per_episode["utility"] * 1e9}
    diverged = dataclasses.replace(ea, policy="diverged", per_episode=blown_up)
    fine = [dataclasses.replace(r, policy=f"{r.policy} again") for r in (ea, da)]  # enough rows for quartiles
    plots.plot_comparison([diverged, *fine, ea, da, oa], tmp_path / "diverged.png")
    utility = drawn[0].axes[0]
    low = utility.get_xlim()[0]
    assert low > 1e3 * min(r.per_episode["utility"].min() for r in tiny)  # the axis is the others' scale
    bars = {c.get_label(): c for c in utility.containers if isinstance(c, ErrorbarContainer)}
    assert bars["diverged"].lines[0].get_xdata()[0] == pytest.approx(low)  # an arrowhead at the edge
    assert any("off the scale" in t.get_text() for t in utility.texts)


def _log(rows: int, shift: float = 0.0) -> dict[str, list[float]]:
    steps = [50_000.0 * (k + 1) for k in range(rows)]
    log = {"env_steps": steps}
    for prefix in ("train", "eval"):
        log |= {
            f"{prefix}_utility": [-3e4 + 1e3 * k + shift for k in range(rows)],
            f"{prefix}_tracking_cost": [2e4 - 1e3 * k for k in range(rows)],
            f"{prefix}_n_miss": [0.1] * rows,
            f"{prefix}_budget_fraction": [0.8] * rows,
        }
    return log | {"train_lagrange_multiplier": [5.0, 7.0, 0.0][:rows], "eval_lambda_mean": [11.0] * rows}


CONFIG = {"scenario": "train_long", "eval_scenario": "train", "eval_episodes": 4, "eval_slots": 500}


def test_learning_curves_fit_a_page_and_name_their_scenarios(tmp_path: Path, drawn: list[plt.Figure]) -> None:
    path = plots.plot_learning_curves(_log(3), tmp_path / "one.png", "a run: learning curves", config=CONFIG)
    width, height = png_size(path)
    assert width <= 1500 and width / height < 2.0  # was 2200 × 418
    (fig,) = drawn
    *curves, note = fig.axes
    assert len(curves) == 5 and not note.axison
    for ax in curves:
        assert ax.get_xlabel() == "env steps per seed" and ax.get_ylabel()
        assert ax.get_legend() is None  # the one legend is outside the data, in the last cell
    assert note.get_legend() is not None
    labels = [t.get_text() for t in note.get_legend().get_texts()]
    assert labels == ["training", "held-out evaluation", "Θmax = 0.9"]
    assert "trained on train_long; held-out evaluation on train (4 episodes, 500 slots each)" in fig.get_suptitle()
    lam = curves[4]
    assert lam.get_yscale() == "symlog" and "dual variable" in lam.get_ylabel() and "log scale" in lam.get_ylabel()
    assert any("λ prices the budget" in t.get_text() for t in note.texts)
    assert "m²" in curves[0].get_ylabel() and "m²" in curves[1].get_ylabel() and "T0" in curves[3].get_ylabel()


def test_learning_curves_of_several_seeds_and_an_unknown_scenario(tmp_path: Path, drawn: list[plt.Figure]) -> None:
    plots.plot_learning_curves([_log(3), _log(2, shift=500.0)], tmp_path / "seeds.png", "a population")
    (fig,) = drawn
    labels = [t.get_text() for t in fig.axes[5].get_legend().get_texts()]
    assert labels[:2] == [f"{name}: median of 2 seeds (thin: each seed)" for name in ("training", "held-out evaluation")]
    assert "training scenario not recorded" in fig.get_suptitle()


def test_profiles_name_the_threshold_u_not_tau(
    tiny: tuple[EvaluationResult, ...], tmp_path: Path, drawn: list[plt.Figure]
) -> None:
    scores = {r.policy: r.per_episode["utility"][None] for r in tiny}
    thresholds = np.linspace(-5e4, 0.0, 20)
    profiles = statistics.performance_profile(scores, thresholds)
    path = plots.plot_performance_profiles(profiles, thresholds, tmp_path / "p.png", "t")
    assert is_png(path)
    (fig,) = drawn
    assert not any("τ" in text for text in every_label(fig))  # τ is the dwell time
    assert "utility threshold u" in fig.axes[0].get_xlabel()


def test_interference_regions_and_sweep(tmp_path: Path) -> None:
    r = evaluate(EqualAllocation(), "case4", episodes=1, progress=False, time={"episode_slots": 100})
    assert is_png(plots.plot_trajectories(r, tmp_path / "case4.png"))
    s = sweep("case1", fractions=(0.5, 0.9), rules=("ea",), episodes=2, progress=False, time={"episode_slots": 100})
    assert is_png(plots.plot_sweep(s, tmp_path / "sweep.png", references={"EA δ=0.9": r}))


def test_moving_average() -> None:
    np.testing.assert_allclose(plots.moving_average(np.array([1.0, 2.0, 3.0, 4.0]), 2), [1.0, 1.5, 2.5, 3.5])
