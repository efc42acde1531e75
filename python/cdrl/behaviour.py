"""How a policy's dwell answers the one feature a case adds to Case I (the paper's behaviour
findings): the weights of Case II, the interference regions of Case IV, the fast arc target of
Case III.

Case II is Case I's episode with one thing changed, and Case IV its own episode with one thing
changed against ``case4_clear`` (the same targets without the interference regions), so the
measure is a paired comparison of the same policy's recorded episodes (episode 0, the same noise
stream): in every
slot where both runs track the same set of at least two targets, each track's **change of dwell
share** (its dwell over the slot's total, case minus Case I) against the feature, both taken
relative to the slot's mean. The response is their pooled correlation (the *within-slot*
correlation of panel statistics) and slope.

Why paired and within the slot: the plain correlation of weight and dwell over all slots mixes
in how many tracks share the slot, since a target tracked alone gets the whole budget. That is
what equal allocation (EA) scores on (0.37 in Case II, more than OA's 0.27; docs/findings.md):
it measures the track count, not the allocation. Paired and within the slot, a policy that
ignores the feature scores 0 (EA exactly, by construction), and OA's answer to the weights is
0.93.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from cdrl.evaluation import EvaluationResult

ARC_TARGET_ID = 4  # the arc target of both Case III files


@dataclass(frozen=True)
class Response:
    """A policy's within-slot response to a feature.

    ``correlation`` is in [-1, 1] (0 when the shares did not move); ``slope`` is the change of
    dwell share per unit of the feature; ``slots`` counts the slots compared."""

    correlation: float
    slope: float
    slots: int


def dwell_shares(dwell_s: np.ndarray) -> np.ndarray:
    """``(T, N)`` dwell shares: each slot's dwells (s) over their sum (0 where nothing dwelt)."""
    total = dwell_s.sum(axis=1, keepdims=True)
    return np.divide(dwell_s, total, out=np.zeros_like(dwell_s, dtype=np.float64), where=total > 0)


def share_response(
    reference_ids: np.ndarray,
    reference_dwell_s: np.ndarray,
    ids: np.ndarray,
    dwell_s: np.ndarray,
    feature: np.ndarray,
) -> Response:
    """The within-slot response of the dwell shares to ``feature``.

    ``ids`` are ``(T, N)`` track target ids (−1: empty or a false track), ``dwell_s`` the
    dwells (s) of the same slots, ``feature`` the feature of each of the treated run's tracks
    (NaN where it is unknown: such slots are skipped); the reference run's arrays likewise.
    Compared: the slots where both runs track the same set of ≥ 2 targets and dwell at all.
    """
    if reference_ids.shape != ids.shape or ids.shape != dwell_s.shape or feature.shape != ids.shape:
        raise ValueError(
            f"shapes differ: ids {ids.shape}, dwell {dwell_s.shape}, feature {feature.shape}, reference {reference_ids.shape}"
        )
    if reference_dwell_s.shape != reference_ids.shape:
        raise ValueError(f"reference dwell {reference_dwell_s.shape} does not match its ids {reference_ids.shape}")
    ref_share, share = dwell_shares(reference_dwell_s), dwell_shares(dwell_s)
    xs: list[np.ndarray] = []
    ds: list[np.ndarray] = []
    for t in range(len(ids)):
        tracked = ids[t] >= 0
        if tracked.sum() < 2 or dwell_s[t].sum() <= 0 or reference_dwell_s[t].sum() <= 0:
            continue
        targets = ids[t][tracked]
        ref_tracked = reference_ids[t] >= 0
        if sorted(targets.tolist()) != sorted(reference_ids[t][ref_tracked].tolist()):
            continue
        x = feature[t][tracked]
        if np.isnan(x).any():
            continue
        order = {int(i): k for k, i in enumerate(reference_ids[t]) if i >= 0}
        before = ref_share[t][[order[int(i)] for i in targets]]
        xs.append(x - x.mean())
        ds.append(share[t][tracked] - before)
    if not xs:
        return Response(correlation=float("nan"), slope=float("nan"), slots=0)
    x, d = np.concatenate(xs), np.concatenate(ds)
    sxx, sdd, sxd = float(x @ x), float(d @ d), float(x @ d)
    # No spread of the feature, or shares that did not move: no response (EA: exactly 0).
    correlation = sxd / np.sqrt(sxx * sdd) if sxx > 0 and sdd > 1e-24 else 0.0
    slope = sxd / sxx if sxx > 0 else 0.0
    return Response(correlation=float(correlation), slope=float(slope), slots=len(xs))


def _recorded(result: EvaluationResult, what: str) -> dict[str, np.ndarray]:
    if "track_target_id" not in result.series:
        raise ValueError(
            f"{what}: {result.policy} on {result.scenario} has no recorded series (evaluate with record_series=True)"
        )
    return result.series


def _paired(case1: EvaluationResult, case: EvaluationResult, feature: np.ndarray) -> Response:
    ref, ser = _recorded(case1, "the Case I run"), _recorded(case, "the case run")
    if ref["track_target_id"].shape != ser["track_target_id"].shape:
        shapes = f"{ref['track_target_id'].shape} against {ser['track_target_id'].shape}"
        raise ValueError(f"{case1.scenario} and {case.scenario} recorded different slots: {shapes}")
    return share_response(ref["track_target_id"], ref["dwell_s"], ser["track_target_id"], ser["dwell_s"], feature)


def weight_response(case1: EvaluationResult, case2: EvaluationResult) -> Response:
    """Case II: the dwell share's response to the tracks' weights (the paper: dwell follows
    the weights)."""
    ser = _recorded(case2, "the Case II run")
    return _paired(case1, case2, ser["track_weight"].astype(np.float64))


def inside_interference(result: EvaluationResult) -> np.ndarray:
    """``(T, N)``: 1 where a track's target truly lies in one of the run's interference regions,
    0 outside, NaN where its position was not sampled (truth is recorded every
    ``evaluation.TRUTH_EVERY`` slots) or the track is empty or false."""
    ser = _recorded(result, "the Case IV run")
    ids = ser["track_target_id"]
    regions = result.recorded_features["interference"]
    inside = np.full(ids.shape, np.nan)
    for t, target, x, y in ser["truth_slot_id_x_y"]:
        t, target = int(t), int(target)
        hit = any(g["x_min_m"] <= x <= g["x_max_m"] and g["y_min_m"] <= y <= g["y_max_m"] for g in regions)
        inside[t][ids[t] == target] = float(hit)
    return inside


def interference_response(clear: EvaluationResult, case4: EvaluationResult) -> Response:
    """Case IV: the dwell share's response to a target being inside an interference region
    (the paper: more dwell inside the regions), against the same episode without the regions
    (``case4_clear``); ``slope`` is the share gained inside."""
    return _paired(clear, case4, inside_interference(case4))


def dwell_on(result: EvaluationResult, target: int) -> float:
    """Mean dwell (s) on ``target`` over the recorded slots that track it."""
    ser = _recorded(result, "the run")
    tracked = ser["track_target_id"] == target
    if not tracked.any():
        raise ValueError(f"{result.policy} on {result.scenario} never tracks target {target}")
    return float(ser["dwell_s"][tracked].mean())


def arc_response(slow: EvaluationResult, fast: EvaluationResult) -> float:
    """Case III: mean dwell (s) on the arc target when it is fast minus when it is slow."""
    return dwell_on(fast, ARC_TARGET_ID) - dwell_on(slow, ARC_TARGET_ID)


@dataclass(frozen=True)
class Finding:
    """One behaviour finding: ``measure(reference run, case run)`` of one seed's recorded
    episodes; a positive value shows the behaviour, and a policy blind to the feature scores 0
    (EA exactly, in Cases II and IV)."""

    case: str
    reference: str
    title: str
    measure: Callable[[EvaluationResult, EvaluationResult], float]

    def per_seed(self, references: Sequence[EvaluationResult], runs: Sequence[EvaluationResult]) -> list[float]:
        """The measure of every seed: ``references[i]`` and ``runs[i]`` are seed i's runs of
        :attr:`reference` and :attr:`case`."""
        if len(references) != len(runs):
            raise ValueError(f"{len(references)} runs of {self.reference} against {len(runs)} of {self.case}")
        return [self.measure(ref, run) for ref, run in zip(references, runs, strict=True)]


FINDINGS = (
    Finding(
        "case2",
        "case1",
        "Case II: weights, corr(w, Δ share)",
        lambda ref, run: weight_response(ref, run).correlation,
    ),
    Finding("case3_fast", "case3_slow", "Case III: arc target, fast − slow dwell (s)", arc_response),
    Finding(
        "case4",
        "case4_clear",
        "Case IV: interference, corr(inside, Δ share)",
        lambda ref, run: interference_response(ref, run).correlation,
    ),
)
