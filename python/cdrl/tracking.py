"""The extended Kalman filter of one track, the Rust code the env runs.

State ``x = [x, y, ẋ, ẏ]`` (m, m/s), covariance ``P`` (4×4); ``predict(dt, process_noise)``
applies the constant-velocity model with white-acceleration variance ``process_noise``
(σ²_w, m²/s⁴); ``update(z, R)`` takes ``z = [range_m, azimuth_rad]`` and a diagonal ``R``
(m², rad²) and uses the Joseph form with the azimuth innovation wrapped to (−π, π].
"""

from cdrl._core import ExtendedKalmanFilter

__all__ = ["ExtendedKalmanFilter"]
