"""The component functions against closed forms and an independent numpy EKF."""

import numpy as np
import pytest

from cdrl.detection import DetectionTable, shnidman_snr_db
from cdrl.tracking import ExtendedKalmanFilter


def test_shnidman_check_values_and_vectorisation() -> None:
    assert shnidman_snr_db(0.9) == pytest.approx(18.548, abs=1e-3)
    assert shnidman_snr_db(0.9, swerling=0) == pytest.approx(10.807, abs=1e-3)
    grid = np.array([[0.3, 0.5], [0.7, 0.9]])
    out = shnidman_snr_db(grid, 1e-3, 1, 1)
    assert isinstance(out, np.ndarray) and out.shape == (2, 2)
    # Against the exact Swerling 1 single-pulse formula Pd = Pfa^(1/(1+SNR)).
    exact = 10 * np.log10(np.log(1e-3) / np.log(grid) - 1)
    np.testing.assert_allclose(out, exact, atol=0.6)
    with pytest.raises(ValueError, match="pd"):
        shnidman_snr_db([0.5, 1.2])
    with pytest.raises(ValueError, match="swerling"):
        shnidman_snr_db(0.5, swerling=9)


def test_detection_table() -> None:
    t = DetectionTable(pfa=1e-3, n_pulses=1, swerling=1)
    np.testing.assert_allclose(t.pd_levels, np.arange(1, 100) / 100)
    assert (np.diff(t.snr_db) > 0).all()
    np.testing.assert_allclose(t.pd(t.snr_db), t.pd_levels)
    assert t.pd(np.array([-50.0, 80.0])).tolist() == [0.0, 0.99]
    assert t.pd(np.array([[t.snr_db[89]]])).shape == (1, 1)
    with pytest.raises(ValueError):
        DetectionTable(pfa=0.0)


def numpy_ekf_step(x, P, z, R, dt, q):
    """An independent textbook EKF (standard covariance form, general inverse)."""
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    g = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
    x, P = F @ x, F @ P @ F.T + q * g @ g.T
    r = np.hypot(x[0], x[1])
    H = np.array([[x[0] / r, x[1] / r, 0, 0], [-x[1] / r**2, x[0] / r**2, 0, 0]])
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    nu = z - np.array([r, np.arctan2(x[1], x[0])])
    nu[1] = (nu[1] + np.pi) % (2 * np.pi) - np.pi
    return x + K @ nu, (np.eye(4) - K @ H) @ P


def test_ekf_matches_a_textbook_numpy_step() -> None:
    x0 = np.array([6000.0, -2500.0, 1.5, 0.3])
    P0 = np.diag([900.0, 400.0, 25.0, 16.0])
    z = np.array([6510.0, -0.39])
    R = np.diag([9.0, 4e-6])
    f = ExtendedKalmanFilter(x0, P0)
    f.predict(2.5, 16.0)
    f.update(z, R)
    xe, Pe = numpy_ekf_step(x0, P0, z, R, 2.5, 16.0)
    np.testing.assert_allclose(f.x, xe, rtol=1e-9)
    np.testing.assert_allclose(f.P, Pe, rtol=1e-7, atol=1e-9)


def test_ekf_bad_input() -> None:
    with pytest.raises(ValueError, match="x must have 4 entries"):
        ExtendedKalmanFilter(np.zeros(3), np.eye(4))
    with pytest.raises(ValueError, match="positive definite"):
        ExtendedKalmanFilter(np.zeros(4), -np.eye(4))
    f = ExtendedKalmanFilter(np.array([1000.0, 0, 0, 0]), np.eye(4))
    with pytest.raises(ValueError, match="diagonal"):
        f.update(np.array([1000.0, 0.0]), np.array([[1.0, 0.1], [0.1, 1.0]]))
    with pytest.raises(ValueError, match="finite"):
        f.update(np.array([np.nan, 0.0]), np.eye(2))
    with pytest.raises(ValueError):
        f.update(np.array([1000.0, 0.0]), np.diag([0.0, 1.0]))
    with pytest.raises(ValueError):
        f.predict(-1.0, 16.0)
    np.testing.assert_array_equal(f.x, [1000.0, 0, 0, 0])
