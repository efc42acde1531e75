//! Shnidman's equation and the Pd table, vectorised over numpy arrays.

use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use radar_core::detection::DetectionTable;

use crate::errors::to_py;

/// Required single-pulse SNR (dB) for each detection probability in `pd`.
#[pyfunction]
#[pyo3(signature = (pd, pfa = 1e-3, n_pulses = 1, swerling = 1))]
pub fn shnidman_snr_db<'py>(
    py: Python<'py>,
    pd: PyReadonlyArrayDyn<'py, f64>,
    pfa: f64,
    n_pulses: u32,
    swerling: u8,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let view = pd.as_array();
    let mut out = Vec::with_capacity(view.len());
    for &p in &view {
        out.push(
            radar_core::detection::shnidman_snr_db(p, pfa, n_pulses, swerling).map_err(to_py)?,
        );
    }
    PyArray1::from_vec(py, out).reshape(view.shape())
}

/// The paper's Pd lookup table (Pd = 0.01 … 0.99 against required SNR in dB).
#[pyclass(module = "cdrl._core", name = "DetectionTable", frozen)]
pub struct PyDetectionTable {
    inner: DetectionTable,
}

#[pymethods]
impl PyDetectionTable {
    #[new]
    #[pyo3(signature = (pfa = 1e-3, n_pulses = 1, swerling = 1))]
    fn new(pfa: f64, n_pulses: u32, swerling: u8) -> PyResult<Self> {
        DetectionTable::new(pfa, n_pulses, swerling)
            .map(|inner| Self { inner })
            .map_err(to_py)
    }

    /// Detection probabilities of the entries.
    #[getter]
    fn pd_levels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.pd_levels())
    }

    /// Required SNR (dB) of the entries.
    #[getter]
    fn snr_db<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.snr_db())
    }

    /// Pd of each SNR (dB) in `snr_db`, by nearest neighbour in the table.
    fn pd<'py>(
        &self,
        py: Python<'py>,
        snr_db: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let view = snr_db.as_array();
        let out: Vec<f64> = view.iter().map(|&s| self.inner.pd_db(s)).collect();
        PyArray1::from_vec(py, out).reshape(view.shape())
    }
}
