//! `VecEnv`: a batch of radars stepped with the GIL released.
//!
//! The batch writes into its own structure-of-arrays buffers; each call hands every buffer
//! back as one fresh numpy array (a copy of the batch, never one object per env), so arrays
//! a caller keeps are never overwritten by a later step.

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods, ToPyArray};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use radar_core::baselines::{Baseline, allocate_batch};
use radar_core::env::{Model, Observation};
use radar_core::vec_env::{OwnedBuffers, VecEnv};

use crate::errors::{self, to_py};
use crate::scenario::PyScenario;

/// A batch of `num_envs` radars of one scenario (see `radar_core::vec_env`).
#[pyclass(module = "cdrl._core", name = "VecEnv")]
pub struct PyVecEnv {
    inner: VecEnv,
    bufs: OwnedBuffers,
    scratch: Vec<f64>,
}

fn observation_kind(name: &str) -> PyResult<Observation> {
    match name {
        "ddpg" => Ok(Observation::Ddpg),
        "per_target" => Ok(Observation::PerTarget),
        other => Err(PyValueError::new_err(format!(
            "unknown observation {other:?}; expected \"ddpg\" or \"per_target\""
        ))),
    }
}

fn baseline_kind(name: &str) -> PyResult<Baseline> {
    match name {
        "ea" => Ok(Baseline::Equal),
        "da" => Ok(Baseline::Distance),
        "oa" => Ok(Baseline::Optimization),
        other => Err(PyValueError::new_err(format!(
            "unknown baseline {other:?}; expected \"ea\", \"da\" or \"oa\""
        ))),
    }
}

/// A fresh numpy array of `shape` holding a copy of `data` (one allocation, no reshape).
fn array<'py, T: numpy::Element + Copy>(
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

impl PyVecEnv {
    fn obs_shape(&self) -> Vec<usize> {
        let (m, n) = (self.inner.num_envs(), self.inner.max_tracks());
        match self.inner.observation_kind() {
            Observation::Ddpg => vec![m, 2 * n + 1],
            Observation::PerTarget => vec![m, n, 2 * n + 2],
        }
    }

    fn check_shape(&self, shape: &[usize], what: &str) -> PyResult<()> {
        let (m, n) = (self.inner.num_envs(), self.inner.max_tracks());
        if shape == [m, n] {
            Ok(())
        } else {
            Err(errors::ActionError::new_err(format!(
                "{what} must have shape ({m}, {n}) (num_envs, max_tracks), got {shape:?}"
            )))
        }
    }

    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let b = &self.bufs;
        let (m, n) = (self.inner.num_envs(), self.inner.max_tracks());
        let d = PyDict::new(py);
        d.set_item(
            "observations",
            array(py, &b.observations, &self.obs_shape())?,
        )?;
        d.set_item("rewards", array(py, &b.rewards, &[m])?)?;
        d.set_item("terminations", array(py, &b.terminations, &[m])?)?;
        d.set_item("truncations", array(py, &b.truncations, &[m])?)?;
        d.set_item("resets", array(py, &b.resets, &[m])?)?;
        d.set_item("utility", array(py, &b.utility, &[m])?)?;
        d.set_item("tracking_cost", array(py, &b.tracking_cost, &[m])?)?;
        d.set_item("n_miss", array(py, &b.n_miss, &[m])?)?;
        d.set_item("budget_fraction", array(py, &b.budget_fraction, &[m])?)?;
        d.set_item(
            "requested_fraction",
            array(py, &b.requested_fraction, &[m])?,
        )?;
        d.set_item(
            "lagrange_multiplier",
            array(py, &b.lagrange_multiplier, &[m])?,
        )?;
        d.set_item("targets_present", array(py, &b.targets_present, &[m])?)?;
        d.set_item("tracks", array(py, &b.tracks, &[m])?)?;
        d.set_item("confirmations", array(py, &b.confirmations, &[m])?)?;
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
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed = 0, observation = "ddpg", num_threads = None))]
    fn new(
        scenario: &PyScenario,
        num_envs: usize,
        seed: u64,
        observation: &str,
        num_threads: Option<usize>,
    ) -> PyResult<Self> {
        let kind = observation_kind(observation)?;
        let model = Model::new(scenario.inner.clone()).map_err(to_py)?;
        let inner = VecEnv::new(model, num_envs, seed, kind, num_threads).map_err(to_py)?;
        let bufs = OwnedBuffers::for_env(&inner);
        Ok(Self {
            inner,
            bufs,
            scratch: Vec::new(),
        })
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    #[getter]
    fn max_tracks(&self) -> usize {
        self.inner.max_tracks()
    }

    #[getter]
    fn num_threads(&self) -> usize {
        self.inner.threads()
    }

    #[getter]
    fn observation_shape(&self) -> Vec<usize> {
        self.obs_shape()[1..].to_vec()
    }

    #[getter]
    fn dwell_levels<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.inner.dwell_levels())
    }

    /// Resets every env (`seed`: env `m` restarts stream `(seed, m)`; `None` continues) and
    /// returns the first observations.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        let (inner, obs) = (&mut self.inner, &mut self.bufs.observations);
        py.detach(|| inner.reset(seed, obs)).map_err(to_py)?;
        array(py, &self.bufs.observations, &self.obs_shape())
    }

    /// Resets the envs where `mask` is true; returns all observations.
    fn reset_some<'py>(
        &mut self,
        py: Python<'py>,
        mask: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mask = mask
            .as_slice()
            .map_err(|e| PyValueError::new_err(format!("mask: {e}")))?
            .to_vec();
        self.inner
            .reset_some(&mask, &mut self.bufs.observations)
            .map_err(to_py)?;
        array(py, &self.bufs.observations, &self.obs_shape())
    }

    /// Steps every env with dwell times (s), shape `(num_envs, max_tracks)`, float64.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.check_shape(actions.shape(), "actions")?;
        let slice = actions.as_slice().map_err(|_| {
            errors::ActionError::new_err("actions must be a C-contiguous float64 array")
        })?;
        let (inner, bufs) = (&mut self.inner, &mut self.bufs);
        py.detach(|| inner.step(slice, bufs.view()))
            .map_err(to_py)?;
        self.outputs(py)
    }

    /// Steps every env with discrete dwell levels in `0..L`, shape `(num_envs, max_tracks)`, int64.
    fn step_levels<'py>(
        &mut self,
        py: Python<'py>,
        levels: PyReadonlyArray2<'py, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.check_shape(levels.shape(), "actions")?;
        let slice = levels.as_slice().map_err(|_| {
            errors::ActionError::new_err("actions must be a C-contiguous int64 array")
        })?;
        let (inner, bufs) = (&mut self.inner, &mut self.bufs);
        py.detach(|| inner.step_levels(slice, bufs.view()))
            .map_err(to_py)?;
        self.outputs(py)
    }

    /// The dwell times a baseline (`"ea"`, `"da"` or `"oa"`) picks for every env's next slot.
    fn baseline_actions<'py>(
        &mut self,
        py: Python<'py>,
        baseline: &str,
        track_fraction: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let kind = baseline_kind(baseline)?;
        let (m, n) = (self.inner.num_envs(), self.inner.max_tracks());
        self.scratch.resize(m * n, 0.0);
        let (inner, out) = (&self.inner, &mut self.scratch);
        py.detach(|| allocate_batch(inner, kind, track_fraction, out))
            .map_err(to_py)?;
        array(py, &self.scratch, &[m, n])
    }

    /// The current λ of every env (the multiplier that prices the next action).
    fn lagrange_multipliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let values: Vec<f64> = self
            .inner
            .envs()
            .iter()
            .map(radar_core::RadarEnv::lagrange_multiplier)
            .collect();
        PyArray1::from_vec(py, values)
    }

    /// Confirmed tracks: `active` (M, N), `state` (M, N, 4), `covariance` (M, N, 4, 4),
    /// `target_id` (M, N; −1 for a false track or an empty slot), `cost` and `weight` (M, N).
    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (m, n) = (self.inner.num_envs(), self.inner.max_tracks());
        let mut active = vec![false; m * n];
        let mut state = vec![0.0; m * n * 4];
        let mut cov = vec![0.0; m * n * 16];
        let mut ids = vec![-1i64; m * n];
        let mut cost = vec![0.0; m * n];
        let mut weight = vec![0.0; m * n];
        for (e, env) in self.inner.envs().iter().enumerate() {
            for (k, slot) in env.tracks().iter().enumerate() {
                let Some(t) = slot else { continue };
                let i = e * n + k;
                active[i] = true;
                state[i * 4..(i + 1) * 4].copy_from_slice(t.filter.x.as_slice());
                // nalgebra stores column-major; numpy wants rows: P is symmetric, but transpose anyway.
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

    /// Truth targets per env: a list of dicts with `id` (K,), `state` (K, 4), `age` (K,)
    /// and `first_slot` (K,).
    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for env in self.inner.envs() {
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

    /// The slot index of every env (the next step simulates this slot).
    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(
            py,
            self.inner
                .envs()
                .iter()
                .map(|e| i64::from(e.slot()))
                .collect(),
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "VecEnv(num_envs={}, max_tracks={}, threads={})",
            self.inner.num_envs(),
            self.inner.max_tracks(),
            self.inner.threads()
        )
    }
}
