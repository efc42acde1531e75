//! The extended Kalman filter of one track, the same code the env runs.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use radar_core::dynamics::process_noise as q_matrix;
use radar_core::ekf::Ekf;
use radar_core::types::{Covariance, Measurement, MeasurementCovariance, State};

use crate::errors::to_py;

fn vector<const K: usize>(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<[f64; K]> {
    let s = a.as_slice().map_err(|_| {
        PyValueError::new_err(format!("{name} must be a contiguous float64 vector"))
    })?;
    let v: [f64; K] = s.try_into().map_err(|_| {
        PyValueError::new_err(format!("{name} must have {K} entries, got {}", s.len()))
    })?;
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("{name} must be finite")))
    }
}

fn matrix<const K: usize>(a: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<[[f64; K]; K]> {
    if a.shape() != [K, K] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({K}, {K}), got {:?}",
            a.shape()
        )));
    }
    let v = a.as_array();
    let m: [[f64; K]; K] = std::array::from_fn(|i| std::array::from_fn(|j| v[(i, j)]));
    if m.iter().flatten().all(|x| x.is_finite()) {
        Ok(m)
    } else {
        Err(PyValueError::new_err(format!("{name} must be finite")))
    }
}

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
        let x = vector::<4>(&x, "x")?;
        let p = matrix::<4>(&P, "P")?;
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
        let z = vector::<2>(&z, "z")?;
        let r = matrix::<2>(&R, "R")?;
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
