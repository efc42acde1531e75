//! What both binding envs do over a [`VecEnv`] (`VecEnv`'s batch and `ReplayEnv`'s one replayed
//! env): step with dwell times or levels, the baselines' actions, λ, the slots and the step
//! outputs as numpy. One implementation, so that the replay the reference simulator is held
//! against runs the very code the batch runs.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use radar_core::baselines::allocate_batch_priced;
use radar_core::rng::RandomSource;
use radar_core::vec_env::{OwnedBuffers, VecEnv};

use crate::arrays::{row_major, vector};
use crate::errors::{self, to_py};
use crate::kinds::baseline_kind;
use crate::outputs::{self, array};

/// What a binding env's noise source must be for the batch's methods (a thread may step it).
pub trait Source: RandomSource + Send + Sync {}
impl<R: RandomSource + Send + Sync> Source for R {}

/// The batch's observation shape, `(M, …)`.
pub fn obs_shape<R: Source>(inner: &VecEnv<R>) -> Vec<usize> {
    outputs::obs_shape(
        inner.observation_kind(),
        inner.num_envs(),
        inner.max_tracks(),
    )
}

/// `Ok` if `shape` is `(num_envs, max_tracks)`; else an `ActionError` naming `what`.
pub fn check_shape<R: Source>(inner: &VecEnv<R>, shape: &[usize], what: &str) -> PyResult<()> {
    let (m, n) = (inner.num_envs(), inner.max_tracks());
    if shape == [m, n] {
        Ok(())
    } else {
        Err(errors::ActionError::new_err(format!(
            "{what} must have shape ({m}, {n}) (num_envs, max_tracks), got {shape:?}"
        )))
    }
}

/// The step outputs in `bufs` as a dict of fresh numpy arrays.
pub fn step_dict<'py, R: Source>(
    py: Python<'py>,
    inner: &VecEnv<R>,
    bufs: &OwnedBuffers,
) -> PyResult<Bound<'py, PyDict>> {
    outputs::step_dict(py, bufs.clone(), &obs_shape(inner), 1, inner.max_tracks())
}

/// Steps every env with dwell times (s), `(num_envs, max_tracks)`, the GIL released.
pub fn step<R: Source>(
    py: Python<'_>,
    inner: &mut VecEnv<R>,
    bufs: &mut OwnedBuffers,
    actions: &PyReadonlyArray2<'_, f64>,
) -> PyResult<()> {
    check_shape(inner, actions.shape(), "actions")?;
    let owned = row_major(actions);
    py.detach(|| inner.step(&owned, bufs.view())).map_err(to_py)
}

/// Steps every env with dwell levels in `0..L`, `(num_envs, max_tracks)`, the GIL released.
pub fn step_levels<R: Source>(
    py: Python<'_>,
    inner: &mut VecEnv<R>,
    bufs: &mut OwnedBuffers,
    levels: &PyReadonlyArray2<'_, i64>,
) -> PyResult<()> {
    check_shape(inner, levels.shape(), "actions")?;
    let owned = row_major(levels);
    py.detach(|| inner.step_levels(&owned, bufs.view()))
        .map_err(to_py)
}

/// The dwell times (s) `baseline` picks for every env's next slot, `(num_envs, max_tracks)`,
/// written through `scratch`, with one track fraction (and one price of dwell, OA only) per
/// env or one for all.
pub fn baseline_actions<'py, R: Source>(
    py: Python<'py>,
    inner: &VecEnv<R>,
    scratch: &mut Vec<f64>,
    baseline: &str,
    track_fractions: &PyReadonlyArray1<'py, f64>,
    prices: &PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let kind = baseline_kind(baseline)?;
    // Copied so that no numpy borrow is held while the GIL is released.
    let (fractions, prices) = (vector(track_fractions), vector(prices));
    let (m, n) = (inner.num_envs(), inner.max_tracks());
    scratch.resize(m * n, 0.0);
    py.detach(|| allocate_batch_priced(inner, kind, &fractions, &prices, scratch))
        .map_err(to_py)?;
    array(py, scratch, &[m, n])
}

/// The current λ of every env (the multiplier that prices the next action).
pub fn lagrange_multipliers<'py, R: Source>(
    py: Python<'py>,
    inner: &VecEnv<R>,
) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(
        py,
        inner
            .envs()
            .iter()
            .map(radar_core::RadarEnv::lagrange_multiplier)
            .collect(),
    )
}

/// The slot index of every env (the next step simulates this slot).
pub fn slots<'py, R: Source>(py: Python<'py>, inner: &VecEnv<R>) -> Bound<'py, PyArray1<i64>> {
    PyArray1::from_vec(
        py,
        inner.envs().iter().map(|e| i64::from(e.slot())).collect(),
    )
}
