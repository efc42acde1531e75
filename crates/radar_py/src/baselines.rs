//! The optimization-based allocation for one radar, for users and tests.

use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use radar_core::baselines::{OaModel, OaTrack};

use crate::arrays::{Entries, floats};
use crate::scenario::PyScenario;

/// OA's dwell times (s) for tracks at `predicted_ranges_m` with `weights`, sharing `budget_s`.
#[pyfunction]
#[pyo3(signature = (predicted_ranges_m, weights, budget_s, scenario, noise_multipliers = None))]
pub fn oa_dwell_times<'py>(
    py: Python<'py>,
    predicted_ranges_m: PyReadonlyArray1<'py, f64>,
    weights: PyReadonlyArray1<'py, f64>,
    budget_s: f64,
    scenario: &PyScenario,
    noise_multipliers: Option<PyReadonlyArray1<'py, f64>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let ranges = floats(&predicted_ranges_m, "predicted_ranges_m", Entries::Positive)?;
    let weights = floats(&weights, "weights", Entries::Positive)?;
    let factors = match &noise_multipliers {
        Some(a) => floats(a, "noise_multipliers", Entries::Positive)?,
        None => vec![1.0; ranges.len()],
    };
    if weights.len() != ranges.len() || factors.len() != ranges.len() {
        return Err(PyValueError::new_err(
            "predicted_ranges_m, weights and noise_multipliers must have the same length",
        ));
    }
    if !(budget_s.is_finite() && budget_s >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "budget_s must be finite and non-negative, got {budget_s}"
        )));
    }
    let tracks: Vec<OaTrack> = ranges
        .iter()
        .zip(&weights)
        .zip(&factors)
        .map(|((&range_m, &weight), &noise_factor)| OaTrack {
            range_m,
            weight,
            noise_factor,
        })
        .collect();
    let mut out = vec![0.0; tracks.len()];
    OaModel::from_scenario(&scenario.inner).allocate(&tracks, budget_s, &mut out);
    Ok(PyArray1::from_vec(py, out))
}

/// OA's steady-state position cost `c(τ)` (m²) of one track, the function OA minimises.
#[pyfunction]
#[pyo3(signature = (dwell_s, predicted_range_m, scenario, noise_multiplier = 1.0))]
pub fn oa_track_cost(
    dwell_s: f64,
    predicted_range_m: f64,
    scenario: &PyScenario,
    noise_multiplier: f64,
) -> PyResult<f64> {
    if !(predicted_range_m.is_finite()
        && predicted_range_m > 0.0
        && noise_multiplier.is_finite()
        && noise_multiplier > 0.0)
    {
        return Err(PyValueError::new_err(
            "predicted_range_m and noise_multiplier must be finite and positive",
        ));
    }
    let track = OaTrack {
        range_m: predicted_range_m,
        weight: 1.0,
        noise_factor: noise_multiplier,
    };
    Ok(OaModel::from_scenario(&scenario.inner).cost(&track, dwell_s))
}
