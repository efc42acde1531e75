"""GNN, JPDA and GOSPA against Stone Soup's on identical inputs (docs/model.md §11).

Each scene is a cluster of tracks (their predictions: means and covariances) and one dwell's
returns (range and azimuth with each one's own diagonal noise). cdrl's association
(``cdrl._core.associate``, the code a dwell under ``[association]`` runs) and Stone Soup's
associators with the same measurement model, gate, detection probability and clutter density
must give the same posteriors to 1e-9, JPDA the same association probabilities, and GOSPA the
same distance and parts. Stone Soup's EKF is given the analytic Jacobian of the range-azimuth
model, and its Joseph-form covariance update, so the two filters agree to rounding.
"""

from __future__ import annotations

import datetime

import numpy as np
import pytest

# A dev dependency: installed by `make test`; absent from the floor stack (`make test-floor`).
pytest.importorskip("stonesoup")

from stonesoup.base import Property
from stonesoup.dataassociator.neighbour import GNNWith2DAssignment
from stonesoup.dataassociator.probability import JPDA
from stonesoup.functions import gm_reduce_single
from stonesoup.gater.distance import DistanceGater
from stonesoup.hypothesiser.distance import DistanceHypothesiser
from stonesoup.hypothesiser.probability import PDAHypothesiser
from stonesoup.measures import Euclidean, SquaredMahalanobis
from stonesoup.metricgenerator.ospametric import GOSPAMetric
from stonesoup.models.measurement.nonlinear import NonLinearGaussianMeasurement
from stonesoup.models.transition.linear import CombinedLinearGaussianTransitionModel, ConstantVelocity
from stonesoup.predictor.kalman import ExtendedKalmanPredictor
from stonesoup.types.array import StateVector
from stonesoup.types.detection import Detection
from stonesoup.types.state import GaussianState, State
from stonesoup.types.track import Track
from stonesoup.updater.kalman import ExtendedKalmanUpdater

from cdrl import _core

T0 = datetime.datetime(2026, 1, 1)
GATE_PROBABILITY = 0.99
GATE = -2.0 * np.log1p(-GATE_PROBABILITY)
DETECTION_PROBABILITY = 0.9
CLUTTER_DENSITY = 1.9e-3  # per m·rad: scan.pfa = 1e-3 per 15 m range cell of a 2° beam


class RangeAzimuth(NonLinearGaussianMeasurement):
    """cdrl's measurement ``h(x) = [√(x² + y²), atan2(y, x)]`` of a state ``[x, y, ẋ, ẏ]``,
    with its analytic Jacobian (Stone Soup's own range-bearing model orders the pair the other
    way round and wraps the bearing)."""

    ndim_state: int = Property(default=4)
    mapping: tuple[int, ...] = Property(default=(0, 1))

    @property
    def ndim_meas(self) -> int:
        return 2

    def function(self, state, noise=False, **kwargs):  # type: ignore[no-untyped-def]
        x, y = float(state.state_vector[0, 0]), float(state.state_vector[1, 0])
        return StateVector([np.hypot(x, y), np.arctan2(y, x)])

    def jacobian(self, state, **kwargs):  # type: ignore[no-untyped-def]
        x, y = float(state.state_vector[0, 0]), float(state.state_vector[1, 0])
        r2 = x * x + y * y
        r = np.sqrt(r2)
        return np.array([[x / r, y / r, 0.0, 0.0], [-y / r2, x / r2, 0.0, 0.0]])


def _scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """2–3 tracks of targets close together (about 8 km out, 40° azimuth) and 1–6 returns
    among them: some from the targets, some clutter, each with its own noise."""
    k = int(rng.integers(1, 4))
    centre = np.array([8000.0 * np.cos(0.7), 8000.0 * np.sin(0.7)])
    means = np.zeros((k, 4))
    covs = np.zeros((k, 4, 4))
    for i in range(k):
        means[i, :2] = centre + rng.normal(0.0, 40.0, 2)
        means[i, 2:] = rng.normal(0.0, 2.0, 2)
        a = rng.normal(size=(4, 4))
        covs[i] = np.diag([900.0, 900.0, 4.0, 4.0]) + 50.0 * (a @ a.T) / 4.0
    m = int(rng.integers(1, 7))
    z = np.zeros((m, 2))
    r = np.zeros((m, 2))
    for j in range(m):
        base = means[rng.integers(k), :2] + rng.normal(0.0, 30.0, 2)
        z[j] = [np.hypot(*base), np.arctan2(base[1], base[0])]
        snr = rng.uniform(0.05, 2.0)
        r[j] = [16.0 / snr, 1e-6 / snr]
    return means, covs, z, r


def _stone_soup(means: np.ndarray, covs: np.ndarray, z: np.ndarray, r: np.ndarray):  # type: ignore[no-untyped-def]
    """Stone Soup's tracks, detections, predictor and updater for a scene."""
    tracks = [Track([GaussianState(StateVector(x), c, timestamp=T0)]) for x, c in zip(means, covs, strict=True)]
    detections = [
        Detection(StateVector(zj), timestamp=T0, measurement_model=RangeAzimuth(noise_covar=np.diag(rj)))
        for zj, rj in zip(z, r, strict=True)
    ]
    # The predictions are given: predicting over 0 s leaves them as they are.
    transition = CombinedLinearGaussianTransitionModel([ConstantVelocity(0.0), ConstantVelocity(0.0)])
    predictor = ExtendedKalmanPredictor(transition)
    updater = ExtendedKalmanUpdater(measurement_model=None, use_joseph_cov=True)
    return tracks, detections, predictor, updater


def _ours(rule: str, means: np.ndarray, covs: np.ndarray, z: np.ndarray, r: np.ndarray) -> dict:  # type: ignore[type-arg]
    return _core.associate(
        rule,
        means,
        covs,
        z,
        r,
        gate_probability=GATE_PROBABILITY,
        detection_probability=DETECTION_PROBABILITY,
        clutter_density=CLUTTER_DENSITY,
    )


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.allclose(a, b, rtol=1e-9, atol=1e-9))


SCENES = range(40)


@pytest.mark.parametrize("scene", SCENES)
def test_gnn_equals_stone_soups_gnn(scene: int) -> None:
    means, covs, z, r = _scene(np.random.default_rng(scene))
    tracks, detections, predictor, updater = _stone_soup(means, covs, z, r)
    hypothesiser = DistanceHypothesiser(predictor, updater, measure=SquaredMahalanobis(), missed_distance=GATE)
    theirs = GNNWith2DAssignment(hypothesiser).associate(tracks, detections, T0)
    ours = _ours("gnn", means, covs, z, r)
    for i, track in enumerate(tracks):
        hyp = theirs[track]
        if hyp:
            post = updater.update(hyp)
            assert ours["took"][i]
            assert ours["assignment"][i] == detections.index(hyp.measurement)
            assert _close(ours["means"][i], np.asarray(post.state_vector).ravel())
            assert _close(ours["covariances"][i], np.asarray(post.covar))
        else:
            assert not ours["took"][i] and ours["assignment"][i] == -1
            assert np.array_equal(ours["means"][i], means[i])


@pytest.mark.parametrize("scene", SCENES)
def test_jpda_equals_stone_soups_jpda(scene: int) -> None:
    means, covs, z, r = _scene(np.random.default_rng(1000 + scene))
    tracks, detections, predictor, updater = _stone_soup(means, covs, z, r)
    hypothesiser = PDAHypothesiser(
        predictor,
        updater,
        clutter_spatial_density=CLUTTER_DENSITY,
        prob_detect=DETECTION_PROBABILITY,
        prob_gate=GATE_PROBABILITY,
    )
    gated = DistanceGater(hypothesiser, measure=SquaredMahalanobis(), gate_threshold=GATE)
    theirs = JPDA(gated).associate(tracks, detections, T0)
    ours = _ours("jpda", means, covs, z, r)
    assert not ours["fallback"]
    for i, track in enumerate(tracks):
        hyps = theirs[track]
        beta = np.zeros(len(detections) + 1)
        states, weights = [], []
        for hyp in hyps:
            column = 0 if not hyp else 1 + detections.index(hyp.measurement)
            beta[column] = float(hyp.probability)
            states.append(updater.update(hyp) if hyp else hyp.prediction)
            weights.append(float(hyp.probability))
        assert _close(ours["marginals"][i], beta)
        if len(hyps) == 1:  # nothing gated: the track coasts
            assert not ours["took"][i]
            continue
        mean, cov = gm_reduce_single(
            np.hstack([np.asarray(s.state_vector) for s in states]),
            np.stack([np.asarray(s.covar) for s in states], axis=2),
            np.asarray(weights),
        )
        assert ours["took"][i]
        assert _close(ours["means"][i], np.asarray(mean).ravel())
        assert _close(ours["covariances"][i], np.asarray(cov))


@pytest.mark.parametrize("scene", range(30))
def test_gospa_equals_stone_soups(scene: int) -> None:
    rng = np.random.default_rng(2000 + scene)
    # Sets of 0 to 5 points, not both empty (Stone Soup needs a timestamp from one of them).
    tracks = rng.uniform(0.0, 1500.0, (int(rng.integers(0, 6)), 2))
    truths = rng.uniform(0.0, 1500.0, (int(rng.integers(1 if len(tracks) == 0 else 0, 6)), 2))
    cutoff = float(rng.uniform(100.0, 800.0))
    metric = GOSPAMetric(c=cutoff, p=2, measure=Euclidean(mapping=(0, 1)))
    single, _ = metric.compute_gospa_metric(
        [State(StateVector(t), timestamp=T0) for t in tracks], [State(StateVector(t), timestamp=T0) for t in truths]
    )
    theirs = single.value
    ours = _core.gospa(tracks.reshape(-1, 2), truths.reshape(-1, 2), cutoff)
    for key in ("distance", "localisation", "missed", "false"):
        assert ours[key] == pytest.approx(float(theirs[key]), rel=1e-9, abs=1e-9), key


def test_bad_inputs_are_clear_errors() -> None:
    means, covs, z, r = _scene(np.random.default_rng(0))
    with pytest.raises(ValueError, match="rule"):
        _core.associate("mht", means, covs, z, r, gate_probability=0.99, detection_probability=0.9, clutter_density=1e-3)
    with pytest.raises(ValueError, match="gate_probability"):
        _core.associate("gnn", means, covs, z, r, gate_probability=1.0, detection_probability=0.9, clutter_density=1e-3)
    with pytest.raises(ValueError, match="noise_variances"):
        _core.associate("gnn", means, covs, z, -r, gate_probability=0.99, detection_probability=0.9, clutter_density=1e-3)
    with pytest.raises(ValueError, match="cutoff_m"):
        _core.gospa(np.zeros((1, 2)), np.zeros((1, 2)), 0.0)
