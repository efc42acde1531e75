//! The numpy views of step buffers, tracks and targets, shared by every env class.

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::{PyArray1, PyReadonlyArray2, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use radar_core::RadarEnv;
use radar_core::env::Observation;
use radar_core::rng::RandomSource;
use radar_core::vec_env::OwnedBuffers;

/// An action array copied in row-major (index) order, whatever its memory layout: a
/// Fortran-ordered or strided array means the same as its C-ordered copy, and no numpy borrow
/// is held once the GIL is released.
pub fn row_major<T: numpy::Element + Copy>(a: &PyReadonlyArray2<'_, T>) -> Vec<T> {
    a.as_array().iter().copied().collect()
}

/// A fresh numpy array of `shape` holding a copy of `data` (one allocation, no reshape).
pub fn array<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    data: &[T],
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    if let [_] = shape {
        return Ok(PyArray1::from_slice(py, data).into_any());
    }
    let view = ArrayViewD::from_shape(IxDyn(shape), data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(view.to_pyarray(py).into_any())
}

/// Counts as int64: numpy's default integer, which torch indexing and most consumers expect
/// (the core keeps them as `u32`).
fn counts<'py>(py: Python<'py>, data: &[u32]) -> Bound<'py, PyAny> {
    PyArray1::from_iter(py, data.iter().map(|&c| i64::from(c))).into_any()
}

/// Shape of the observations of `m` envs with `n` track slots (env axis first).
pub fn obs_shape(kind: Observation, m: usize, n: usize) -> Vec<usize> {
    match kind {
        Observation::Ddpg => vec![m, 2 * n + 1],
        Observation::PerTarget => vec![m, n, 2 * n + 2],
    }
}

/// Every step buffer as a fresh array; observations of `obs_shape` (env axis first).
pub fn step_dict<'py>(
    py: Python<'py>,
    b: &OwnedBuffers,
    obs_shape: &[usize],
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let m = obs_shape[0];
    let d = PyDict::new(py);
    d.set_item("observations", array(py, &b.observations, obs_shape)?)?;
    d.set_item("rewards", array(py, &b.rewards, &[m])?)?;
    d.set_item("terminations", array(py, &b.terminations, &[m])?)?;
    d.set_item("truncations", array(py, &b.truncations, &[m])?)?;
    d.set_item("resets", array(py, &b.resets, &[m])?)?;
    d.set_item("utility", array(py, &b.utility, &[m])?)?;
    d.set_item("tracking_cost", array(py, &b.tracking_cost, &[m])?)?;
    d.set_item("n_miss", counts(py, &b.n_miss))?;
    d.set_item("budget_fraction", array(py, &b.budget_fraction, &[m])?)?;
    d.set_item(
        "requested_fraction",
        array(py, &b.requested_fraction, &[m])?,
    )?;
    d.set_item(
        "lagrange_multiplier",
        array(py, &b.lagrange_multiplier, &[m])?,
    )?;
    d.set_item("targets_present", counts(py, &b.targets_present))?;
    d.set_item("tracks", counts(py, &b.tracks))?;
    d.set_item("confirmations", counts(py, &b.confirmations))?;
    d.set_item(
        "confirmed_target_id",
        array(py, &b.confirmed_target_id, &[m, n])?,
    )?;
    d.set_item(
        "confirmed_initiation_slots",
        array(py, &b.confirmed_initiation_slots, &[m, n])?,
    )?;
    Ok(d)
}

/// Confirmed tracks of `envs`: `active` (M, N), `state` (M, N, 4), `covariance` (M, N, 4, 4),
/// `target_id` (M, N; −1 for a false track or an empty slot), `cost` and `weight` (M, N).
pub fn tracks_dict<'py, R: RandomSource>(
    py: Python<'py>,
    envs: &[RadarEnv<R>],
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let m = envs.len();
    let mut active = vec![false; m * n];
    let mut state = vec![0.0; m * n * 4];
    let mut cov = vec![0.0; m * n * 16];
    let mut ids = vec![-1i64; m * n];
    let mut cost = vec![0.0; m * n];
    let mut weight = vec![0.0; m * n];
    for (e, env) in envs.iter().enumerate() {
        for (k, slot) in env.tracks().iter().enumerate() {
            let Some(t) = slot else { continue };
            let i = e * n + k;
            active[i] = true;
            state[i * 4..(i + 1) * 4].copy_from_slice(t.filter.x.as_slice());
            // nalgebra stores column-major; numpy wants rows (P is symmetric, but be exact).
            cov[i * 16..(i + 1) * 16].copy_from_slice(t.filter.p.transpose().as_slice());
            ids[i] = t.target_id.map_or(-1, i64::from);
            cost[i] = t.cost;
            weight[i] = t.weight;
        }
    }
    let d = PyDict::new(py);
    d.set_item("active", array(py, &active, &[m, n])?)?;
    d.set_item("state", array(py, &state, &[m, n, 4])?)?;
    d.set_item("covariance", array(py, &cov, &[m, n, 4, 4])?)?;
    d.set_item("target_id", array(py, &ids, &[m, n])?)?;
    d.set_item("cost", array(py, &cost, &[m, n])?)?;
    d.set_item("weight", array(py, &weight, &[m, n])?)?;
    Ok(d)
}

/// Truth targets per env: dicts with `id` (K,), `state` (K, 4), `age` (K,), `first_slot` (K,).
pub fn targets_list<'py, R: RandomSource>(
    py: Python<'py>,
    envs: &[RadarEnv<R>],
) -> PyResult<Bound<'py, PyList>> {
    let list = PyList::empty(py);
    for env in envs {
        let ts = env.targets();
        let ids: Vec<i64> = ts.iter().map(|t| i64::from(t.id)).collect();
        let ages: Vec<i64> = ts.iter().map(|t| i64::from(t.age)).collect();
        let first: Vec<i64> = ts.iter().map(|t| i64::from(t.first_slot)).collect();
        let states: Vec<f64> = ts.iter().flat_map(|t| t.state.iter().copied()).collect();
        let d = PyDict::new(py);
        d.set_item("id", PyArray1::from_vec(py, ids))?;
        d.set_item("state", array(py, &states, &[ts.len(), 4])?)?;
        d.set_item("age", PyArray1::from_vec(py, ages))?;
        d.set_item("first_slot", PyArray1::from_vec(py, first))?;
        list.append(d)?;
    }
    Ok(list)
}
