//! The extended Kalman filter of one track, the same code the env runs.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use radar_core::dynamics::process_noise as q_matrix;
use radar_core::ekf::Ekf;
use radar_core::types::{Covariance, Measurement, MeasurementCovariance, State};

use crate::arrays::{Entries, fixed, square};
use crate::errors::to_py;

/// EKF with state `[x, y, ẋ, ẏ]` (m, m/s), measurement `[range_m, azimuth_rad]`.
#[pyclass(module = "cdrl._core", name = "ExtendedKalmanFilter")]
pub struct PyExtendedKalmanFilter {
    inner: Ekf,
}

#[pymethods]
impl PyExtendedKalmanFilter {
    #[new]
    #[allow(non_snake_case)]
    fn new(x: PyReadonlyArray1<'_, f64>, P: PyReadonlyArray2<'_, f64>) -> PyResult<Self> {
        let x = fixed::<4>(&x, "x", Entries::Finite)?;
        let p = square::<4>(&P, "P", Entries::Finite)?;
        let cov = Covariance::from_fn(|i, j| p[i][j]);
        if cov != cov.transpose() || cov.cholesky().is_none() {
            return Err(PyValueError::new_err(
                "P must be symmetric positive definite",
            ));
        }
        Ok(Self {
            inner: Ekf::new(State::from(x), cov),
        })
    }

    /// Constant-velocity prediction over `dt` seconds with white-acceleration variance
    /// `process_noise` (`σ²_w`, m²/s⁴).
    fn predict(&mut self, dt: f64, process_noise: f64) -> PyResult<()> {
        if !(dt.is_finite() && dt >= 0.0 && process_noise.is_finite() && process_noise >= 0.0) {
            return Err(PyValueError::new_err(
                "dt and process_noise must be finite and non-negative",
            ));
        }
        self.inner.predict(dt, &q_matrix(dt, process_noise));
        Ok(())
    }

    /// Joseph-form update with `z = [range_m, azimuth_rad]` and diagonal noise `R` (m², rad²).
    #[allow(non_snake_case)]
    fn update(
        &mut self,
        z: PyReadonlyArray1<'_, f64>,
        R: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<()> {
        let z = fixed::<2>(&z, "z", Entries::Finite)?;
        let r = square::<2>(&R, "R", Entries::Finite)?;
        if r[0][1] != 0.0 || r[1][0] != 0.0 {
            return Err(PyValueError::new_err(
                "R must be diagonal: range and azimuth noises are independent",
            ));
        }
        self.inner
            .update(
                &Measurement::from(z),
                &MeasurementCovariance::new(r[0][0], 0.0, 0.0, r[1][1]),
            )
            .map_err(to_py)
    }

    /// The state estimate (a copy).
    #[getter]
    fn x<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.x.as_slice())
    }

    /// The covariance (a copy).
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_slice(py, self.inner.p.transpose().as_slice()).reshape([4, 4])
    }
}
