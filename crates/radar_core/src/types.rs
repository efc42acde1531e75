//! Fixed-size linear-algebra types of the 4-state constant-velocity model.
//!
//! The state is `x = [x, y, ẋ, ẏ]ᵀ` (m, m, m/s, m/s) in radar-centred Cartesian coordinates;
//! a measurement is `z = [r, θ]ᵀ` (m, rad).

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Target state `[x, y, ẋ, ẏ]ᵀ` in m and m/s.
pub type State = SVector<f64, 4>;
/// State covariance `P` (or `F`, `Q`, any 4×4 matrix of the model).
pub type Covariance = SMatrix<f64, 4, 4>;
/// Measurement `z = [r, θ]ᵀ` in m and rad.
pub type Measurement = SVector<f64, 2>;
/// Measurement noise covariance `R` (2×2) or innovation covariance `S`.
pub type MeasurementCovariance = SMatrix<f64, 2, 2>;
/// Jacobian `H = ∂h/∂x` (2×4).
pub type Jacobian = SMatrix<f64, 2, 4>;
/// Kalman gain `K` (4×2).
pub type Gain = SMatrix<f64, 4, 2>;
/// A Cartesian position `[x, y]ᵀ` in m.
pub type Position = SVector<f64, 2>;

/// One scan detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Measured range and azimuth (m, rad).
    pub z: Measurement,
    /// The same as a Cartesian position (m).
    pub position: Position,
    /// The target that caused it; `None` for a false alarm.
    pub target_id: Option<u32>,
}
