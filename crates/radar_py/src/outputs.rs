//! The numpy views of step buffers, tracks and targets, shared by every env class.

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::{PyArray1, PyArrayMethods, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use radar_core::RadarEnv;
use radar_core::env::Observation;
use radar_core::outputs::{Column, Width};
use radar_core::rng::RandomSource;
use radar_core::vec_env::OwnedBuffers;

use crate::scenario::PyScenario;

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

/// Shape of the observations of `m` envs with `n` track slots (env axis first).
pub fn obs_shape(kind: Observation, m: usize, n: usize) -> Vec<usize> {
    [&[m][..], &kind.shape(n)].concat()
}

/// The shape of one env's observation of kind `observation` in `scenario`.
#[pyfunction]
pub fn observation_shape(scenario: &PyScenario, observation: &str) -> PyResult<Vec<usize>> {
    let kind: Observation = observation.parse().map_err(crate::errors::to_py)?;
    Ok(kind.shape(scenario.inner.max_tracks()))
}

/// The named segments `(name, start, length)` of one observation row of kind `observation`
/// for `max_tracks` track slots (the core's `Observation::segments`: the one declaration of
/// the layout).
#[pyfunction]
pub fn observation_segments(
    observation: &str,
    max_tracks: usize,
) -> PyResult<Vec<(&'static str, usize, usize)>> {
    let kind: Observation = observation.parse().map_err(crate::errors::to_py)?;
    if max_tracks == 0 {
        return Err(pyo3::exceptions::PyValueError::new_err(
            "max_tracks must be at least 1, got 0",
        ));
    }
    Ok(kind
        .segments(max_tracks)
        .into_iter()
        .map(|s| (s.name, s.start, s.len))
        .collect())
}

/// The dwell time (s) of each of `levels` dwell levels on `[0, revisit_interval_s]`, the core's
/// `level_dwell_s` (what a scenario's `dwell_of_level` executes).
#[pyfunction]
pub fn level_dwell_times(revisit_interval_s: f64, levels: u32) -> PyResult<Vec<f64>> {
    let max = radar_core::config::MAX_DWELL_LEVELS;
    if !(2..=max).contains(&levels) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "levels must be in [2, {max}], got {levels}"
        )));
    }
    if !(revisit_interval_s.is_finite() && revisit_interval_s > 0.0) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "revisit_interval_s must be finite and positive, got {revisit_interval_s}"
        )));
    }
    Ok((0..levels as usize)
        .map(|l| radar_core::config::level_dwell_s(revisit_interval_s, levels, l))
        .collect())
}

/// A numpy array of `shape` that takes over `data` (no copy).
pub fn owned<'py, T: numpy::Element>(
    py: Python<'py>,
    data: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyAny>> {
    let flat = PyArray1::from_vec(py, data);
    if let [_] = shape {
        return Ok(flat.into_any());
    }
    Ok(flat.reshape(shape)?.into_any())
}

/// Every step output (the core's table, `radar_core::outputs`) as a numpy array that takes
/// over the buffer's memory (callers hand in a copy of buffers they reuse). `obs_shape` is the
/// observations' shape, whose first `lead_axes` axes index the rows of `b`: `(M,)` for one
/// step, `(T, M)` for a rollout; per-env outputs have shape `lead`, per-track-slot ones
/// `lead + (n,)`. Counts become int64, numpy's default integer.
pub fn step_dict<'py>(
    py: Python<'py>,
    b: OwnedBuffers,
    obs_shape: &[usize],
    lead_axes: usize,
    n: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let lead = &obs_shape[..lead_axes];
    let per_slot = [lead, &[n]].concat();
    let d = PyDict::new(py);
    for (name, width, column) in b.into_columns() {
        let shape = match width {
            Width::Env => lead,
            Width::TrackSlot => &per_slot[..],
            Width::Observation => obs_shape,
        };
        let value = match column {
            Column::F64(v) => owned(py, v, shape)?,
            Column::Bool(v) => owned(py, v, shape)?,
            Column::I64(v) => owned(py, v, shape)?,
            Column::U32(v) => owned(py, v.into_iter().map(i64::from).collect(), shape)?,
        };
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// The step outputs' names and widths (`"env"`, `"track_slot"`, `"observation"`), in order.
pub fn step_outputs() -> Vec<(&'static str, &'static str)> {
    radar_core::outputs::STEP_OUTPUTS
        .iter()
        .map(|&(name, width)| {
            let w = match width {
                Width::Env => "env",
                Width::TrackSlot => "track_slot",
                Width::Observation => "observation",
            };
            (name, w)
        })
        .collect()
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
