"""Across-seed statistics of learned agents (and of the baselines beside them), with rliable.

A method's scores on a case form a matrix ``(runs, episodes)``: one row per training seed, one
column per evaluation episode. Episode k is the same episode for every method and seed (the
same case file and noise stream ``(seed, k)``), so the episodes are rliable's *tasks* (strata)
and the seeds its *runs*:

* **IQM** — the interquartile mean over all ``runs × episodes`` scores (rliable's
  ``aggregate_iqm``): robust to the one seed that diverged, less noisy than the median.
* **95 % intervals** — rliable's stratified percentile bootstrap: seeds resampled with
  replacement within every episode. For a method with one run (a baseline, a single seed)
  there is nothing to resample across seeds; its episodes become the runs (one task), so its
  interval is the bootstrap over episodes.
* **Probability of improvement** P(X > Y) — rliable's ``probability_of_improvement``: for every
  episode the Mann–Whitney probability that a run of X scores above a run of Y, averaged over
  episodes. 0.5 is a tie; 1 means X beats Y with every seed on every episode.

Means of the side metrics (T_init, N_miss, budget, tracking cost) get the same bootstrap.
Bootstraps are seeded (``BOOTSTRAP_SEED``), so a table regenerates identically.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

BOOTSTRAP_REPS = 2000
BOOTSTRAP_SEED = 0


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its 95 % bootstrap interval."""

    mean: float
    low: float
    high: float

    def as_dict(self) -> dict[str, float | None]:
        return {
            k: (float(v) if math.isfinite(v) else None) for k, v in (("mean", self.mean), ("low", self.low), ("high", self.high))
        }

    def overlaps(self, other: Estimate) -> bool:
        return self.low <= other.high and other.low <= self.high

    def __format__(self, spec: str) -> str:
        spec = spec or ".4g"
        if not math.isfinite(self.mean):
            return "–"
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            return f"{self.mean:{spec}}"
        return f"{self.mean:{spec}} [{self.low:{spec}}, {self.high:{spec}}]"


def as_matrix(scores: np.ndarray) -> np.ndarray:
    """``(runs, episodes)`` as rliable wants it: a single run's episodes become the runs."""
    m = np.atleast_2d(np.asarray(scores, dtype=np.float64))
    if m.ndim != 2:
        raise ValueError(f"scores must be (runs, episodes), got shape {m.shape}")
    return m.T if m.shape[0] == 1 else m


def iqm(scores: np.ndarray) -> Estimate:
    """Interquartile mean of ``scores`` ``(runs, episodes)`` with its stratified-bootstrap
    95 % interval (see the module docs)."""
    return _bootstrap(scores, _iqm_of_replicates)


def interquartile_mean(scores: np.ndarray) -> float:
    """rliable's ``aggregate_iqm`` (scipy's ``trim_mean`` at 25 % over all scores), written out
    so that the bootstrap can take it over all replicates at once (:func:`_interval`);
    ``tests/test_statistics.py`` holds it equal to rliable's."""
    return float(_iqm_of_replicates(np.asarray(scores, dtype=np.float64)[None])[0, 0])


def _iqm_of_replicates(samples: np.ndarray) -> np.ndarray:
    """The interquartile mean of each replicate ``samples[r]`` (any shape), as ``(reps, 1)``."""
    v = np.sort(samples.reshape(samples.shape[0], -1), axis=1)
    cut = int(0.25 * v.shape[1])
    return v[:, cut : v.shape[1] - cut].mean(axis=1, keepdims=True)


def mean(scores: np.ndarray) -> Estimate:
    """Mean (ignoring NaNs: T_init of an episode without confirmations) with the same bootstrap."""
    return _bootstrap(scores, _nanmean_of_replicates)


def _nanmean_of_replicates(samples: np.ndarray) -> np.ndarray:
    """The mean of each replicate's finite scores, as ``(reps, 1)`` (NaN where none is finite)."""
    flat = samples.reshape(samples.shape[0], -1)
    finite = np.isfinite(flat)
    count = finite.sum(axis=1, keepdims=True)
    total = np.where(finite, flat, 0.0).sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _bootstrap(scores: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray]) -> Estimate:
    m = as_matrix(scores)
    if not np.isfinite(m).any():
        return Estimate(math.nan, math.nan, math.nan)
    point = float(statistic(m[None])[0, 0])
    if m.shape[0] < 2:
        return Estimate(point, math.nan, math.nan)
    low, high = _interval(m, statistic)[:, 0]
    return Estimate(point, float(low), float(high))


def _interval(m: np.ndarray, statistic: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """rliable's stratified percentile bootstrap (``StratifiedBootstrap(m).conf_int(...,
    method="percentile")``) of ``statistic``, which maps replicates ``(reps, runs, episodes)``
    to ``(reps, outputs)``; returns ``(2, outputs)``: low, high.

    rliable resamples the runs within every episode, drawing each replicate's indices with
    ``np.random.choice`` from numpy's legacy global generator, and arch evaluates the statistic
    once per replicate in a Python loop (0.2 s an interval, some 250 intervals a report). Here
    all replicates' indices come from one call on the same generator, seeded the same way —
    the same numbers in the same order — and the statistic runs once on all of them:
    ``tests/test_statistics.py`` holds the intervals equal to rliable's. The global generator
    is seeded for the call and restored after it: the same scores give the same interval in
    every run."""
    [rows] = _replicate_rows(m)
    values = statistic(m[rows, np.arange(m.shape[1])])
    return np.stack([np.percentile(values, 2.5, axis=0), np.percentile(values, 97.5, axis=0)])


def _replicate_rows(*matrices: np.ndarray) -> list[np.ndarray]:
    """For each ``(runs, episodes)`` matrix in turn, the run indices of :data:`BOOTSTRAP_REPS`
    replicates ``(reps, runs, episodes)``, drawn from numpy's legacy global generator seeded
    with :data:`BOOTSTRAP_SEED` (rliable's draws) and restored after: the same scores give the
    same interval in every run."""
    saved = np.random.get_state()  # noqa: NPY002
    np.random.seed(BOOTSTRAP_SEED)  # noqa: NPY002
    try:
        return [np.random.choice(m.shape[0], (BOOTSTRAP_REPS, *m.shape), replace=True) for m in matrices]  # noqa: NPY002
    finally:
        np.random.set_state(saved)  # noqa: NPY002


def relative_change(new: np.ndarray | float, old: np.ndarray | float) -> np.ndarray:
    """``(new − old) / |old|``, elementwise; 0 where both are 0 (an episode too short to hold a
    target scores 0 for every method) and ±∞ where ``old`` alone is 0."""
    a, b = np.asarray(new, np.float64), np.asarray(old, np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(b == 0.0, np.where(a == 0.0, 0.0, np.copysign(np.inf, a)), (a - b) / np.abs(b))


def relative_gap(x: np.ndarray, y: np.ndarray) -> Estimate:
    """:func:`relative_change` of two populations' IQMs, ``IQM(x)`` against ``IQM(y)``, from
    scores ``(runs, episodes)`` over the same episodes, with its 95 % interval from rliable's stratified *independent*
    bootstrap (``StratifiedIndependentBootstrap``: each population's runs resampled within every
    episode, the two independently, the ratio taken per replicate): whether two populations of
    one recipe differ by more than their seeds can resolve. Interval NaN where either has one
    run; ``tests/test_statistics.py`` checks it against rliable's."""
    mx, my = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if mx.ndim != 2 or my.ndim != 2 or mx.shape[1] != my.shape[1]:
        raise ValueError(f"both populations need (runs, episodes) scores over the same episodes, got {mx.shape} and {my.shape}")

    def gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return relative_change(_iqm_of_replicates(a), _iqm_of_replicates(b))

    point = float(gap(mx[None], my[None])[0, 0])
    if mx.shape[0] < 2 or my.shape[0] < 2:
        return Estimate(point, math.nan, math.nan)
    rx, ry = _replicate_rows(mx, my)
    episodes = np.arange(mx.shape[1])
    values = gap(mx[rx, episodes], my[ry, episodes])[:, 0]
    return Estimate(point, float(np.percentile(values, 2.5)), float(np.percentile(values, 97.5)))


def probability_of_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) of two methods' scores, each ``(runs, episodes)`` over the same episodes."""
    from rliable import metrics

    x2, y2 = np.atleast_2d(np.asarray(x, np.float64)), np.atleast_2d(np.asarray(y, np.float64))
    if x2.shape[1] != y2.shape[1]:
        raise ValueError(f"both methods need the same episodes, got {x2.shape[1]} and {y2.shape[1]}")
    return float(metrics.probability_of_improvement(x2, y2))


def performance_profile(scores: dict[str, np.ndarray], thresholds: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The score-distribution performance profile (rliable's definition): for every method, the
    fraction of its ``runs × episodes`` scores above each threshold, and its stratified-bootstrap
    band ``(2, T)`` (a single run's band is its point)."""
    taus = np.asarray(thresholds, dtype=np.float64)

    def profile(samples: np.ndarray) -> np.ndarray:
        return (samples.reshape(samples.shape[0], -1, 1) > taus).mean(axis=1)

    out = {}
    for name, raw in scores.items():
        m = as_matrix(raw)
        points = profile(m[None])[0]
        out[name] = (points, _interval(m, profile) if m.shape[0] > 1 else np.stack([points, points]))
    return out
