//! `VecEnv`: a batch of radars stepped with the GIL released.
//!
//! The batch writes into its own structure-of-arrays buffers; each call hands every buffer
//! back as one fresh numpy array (a copy of the batch, never one object per env), so arrays
//! a caller keeps are never overwritten by a later step.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use radar_core::env::{Model, RadarEnv};
use radar_core::rollout::collect;
use radar_core::vec_env::{OwnedBuffers, VecEnv};

use crate::arrays::{row_major, vector};
use crate::batch;
use crate::errors::to_py;
use crate::kinds::observation_kind;
use crate::outputs::{self, array};
use crate::rollout::PyRolloutPolicy;
use crate::scenario::PyScenario;

/// The most output bytes one `collect` call may allocate; longer rollouts go in chunks.
pub const MAX_COLLECT_BYTES: usize = 8 << 30;

/// A batch of `num_envs` radars of one scenario (see `radar_core::vec_env`).
#[pyclass(module = "cdrl._core", name = "VecEnv")]
pub struct PyVecEnv {
    inner: VecEnv,
    bufs: OwnedBuffers,
    scratch: Vec<f64>,
}

/// The step outputs `outputs` names, or every one.
fn output_names(outputs: Option<&[String]>) -> Vec<&str> {
    match outputs {
        Some(names) => names.iter().map(String::as_str).collect(),
        None => radar_core::outputs::STEP_OUTPUTS
            .iter()
            .map(|(name, _)| *name)
            .collect(),
    }
}

impl PyVecEnv {
    fn obs_shape(&self) -> Vec<usize> {
        batch::obs_shape(&self.inner)
    }
}

#[pymethods]
impl PyVecEnv {
    /// `outputs`: the step outputs `step` returns (default: every one; it must name
    /// `observations`, which a reset returns too); the others are neither allocated nor filled.
    #[new]
    #[pyo3(signature = (scenario, num_envs, seed = 0, observation = "centralized", num_threads = None, outputs = None))]
    fn new(
        scenario: &PyScenario,
        num_envs: usize,
        seed: u64,
        observation: &str,
        num_threads: Option<usize>,
        outputs: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let kind = observation_kind(observation)?;
        let model = Model::new(scenario.inner.clone()).map_err(to_py)?;
        let inner = VecEnv::new(model, num_envs, seed, kind, num_threads).map_err(to_py)?;
        let names = output_names(outputs.as_deref());
        if !names.contains(&"observations") {
            return Err(PyValueError::new_err(
                "outputs must name observations (a reset returns them)",
            ));
        }
        let (m, n, o) = (num_envs, inner.max_tracks(), inner.observation_len());
        let bufs = OwnedBuffers::selected(m, n, o, &names).map_err(to_py)?;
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

    /// Resets every env with one base seed per group of `num_envs / len(seeds)` consecutive
    /// envs (env `j` of group `g` restarts stream `(seeds[g], j)`); returns the observations.
    fn reset_groups<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<u64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (inner, obs) = (&mut self.inner, &mut self.bufs.observations);
        py.detach(|| inner.reset_groups(&seeds, obs))
            .map_err(to_py)?;
        array(py, &self.bufs.observations, &self.obs_shape())
    }

    /// Resets the envs where `mask` is true; returns all observations.
    fn reset_some<'py>(
        &mut self,
        py: Python<'py>,
        mask: PyReadonlyArray1<'py, bool>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mask = vector(&mask);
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
        batch::step(py, &mut self.inner, &mut self.bufs, &actions)?;
        batch::step_dict(py, &self.inner, &self.bufs)
    }

    /// Raises the error `step` would raise for `actions`, without stepping.
    fn check_actions(&self, actions: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        batch::check_shape(&self.inner, actions.shape(), "actions")?;
        self.inner
            .check_actions(&row_major(&actions))
            .map_err(to_py)
    }

    /// Raises the error `step_levels` would raise for `levels`, without stepping.
    fn check_levels(&self, levels: PyReadonlyArray2<'_, i64>) -> PyResult<()> {
        batch::check_shape(&self.inner, levels.shape(), "actions")?;
        self.inner
            .level_dwells(&row_major(&levels))
            .map(drop)
            .map_err(to_py)
    }

    /// Steps every env with discrete dwell levels in `0..L`, shape `(num_envs, max_tracks)`, int64.
    fn step_levels<'py>(
        &mut self,
        py: Python<'py>,
        levels: PyReadonlyArray2<'py, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        batch::step_levels(py, &mut self.inner, &mut self.bufs, &levels)?;
        batch::step_dict(py, &self.inner, &self.bufs)
    }

    /// The dwell times a baseline (`"ea"`, `"da"` or `"oa"`) picks for every env's next slot,
    /// with one track fraction (and one price of dwell, OA only) for every env or one for all.
    fn baseline_actions<'py>(
        &mut self,
        py: Python<'py>,
        baseline: &str,
        track_fractions: PyReadonlyArray1<'py, f64>,
        prices: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        batch::baseline_actions(
            py,
            &self.inner,
            &mut self.scratch,
            baseline,
            &track_fractions,
            &prices,
        )
    }

    /// The current λ of every env (the multiplier that prices the next action).
    fn lagrange_multipliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        batch::lagrange_multipliers(py, &self.inner)
    }

    /// Sets every env's λ (one finite, non-negative value per env), e.g. to resume training.
    fn set_lagrange_multipliers(&mut self, values: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        self.inner
            .set_lagrange_multipliers(&vector(&values))
            .map_err(to_py)
    }

    /// Confirmed tracks: `active` (M, N), `state` (M, N, 4), `covariance` (M, N, 4, 4),
    /// `target_id` (M, N; −1 for a false track or an empty slot), `cost` and `weight` (M, N).
    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs::tracks_dict(py, self.inner.envs(), self.inner.max_tracks())
    }

    /// Truth targets per env: a list of dicts with `id` (K,), `state` (K, 4), `age` (K,)
    /// and `first_slot` (K,).
    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        outputs::targets_list(py, self.inner.envs())
    }

    /// Each env's current weights rule and interference regions, as TOML text (the scenario's
    /// unless its `[randomize]` section drew them for this episode).
    fn episode_features(&self) -> Vec<String> {
        self.inner
            .envs()
            .iter()
            .map(RadarEnv::features_toml)
            .collect()
    }

    /// The number of tentative initiation buffers of every env: detections the radar is still
    /// confirming (a confirmed buffer waiting for a free track slot does not count).
    fn tentative_buffers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(
            py,
            self.inner
                .envs()
                .iter()
                .map(|e| e.tentative_buffers() as i64)
                .collect(),
        )
    }

    /// The slot index of every env (the next step simulates this slot).
    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        batch::slots(py, &self.inner)
    }

    /// Steps every env `slots` slots under `policy` without returning to Python between slots
    /// (the GIL released throughout): the executed actions `(slots, M, N)` and the step outputs
    /// as in `step`, each with a leading slot axis. At most `MAX_COLLECT_BYTES` of output.
    #[pyo3(signature = (policy, slots, outputs = None))]
    fn collect<'py>(
        &mut self,
        py: Python<'py>,
        policy: &mut PyRolloutPolicy,
        slots: usize,
        outputs: Option<Vec<String>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let (m, n, o) = (
            self.inner.num_envs(),
            self.inner.max_tracks(),
            self.inner.observation_len(),
        );
        let names = output_names(outputs.as_deref());
        let per_slot = self.bytes_per_slot(outputs.clone())?;
        if slots == 0 || slots.saturating_mul(per_slot) > MAX_COLLECT_BYTES {
            return Err(PyValueError::new_err(format!(
                "slots must lie in [1, {}] for {m} envs (at most {} GiB per call), got {slots}; \
                 collect in chunks",
                MAX_COLLECT_BYTES / per_slot,
                MAX_COLLECT_BYTES >> 30
            )));
        }
        let mut actions = vec![0.0; slots * m * n];
        let mut out = OwnedBuffers::selected(slots * m, n, o, &names).map_err(to_py)?;
        let (inner, p) = (&mut self.inner, &mut policy.inner);
        py.detach(|| collect(inner, p, slots, &mut actions, out.view()))
            .map_err(to_py)?;
        let obs_shape = [&[slots][..], &self.obs_shape()].concat();
        Ok((
            outputs::owned(py, actions, &[slots, m, n])?,
            outputs::step_dict(py, out, &obs_shape, 2, n)?,
        ))
    }

    /// Bytes one slot of `collect` allocates for the whole batch: the step outputs named in
    /// `outputs` (default: every one) and the executed actions.
    #[pyo3(signature = (outputs = None))]
    fn bytes_per_slot(&self, outputs: Option<Vec<String>>) -> PyResult<usize> {
        let (m, n, o) = (
            self.inner.num_envs(),
            self.inner.max_tracks(),
            self.inner.observation_len(),
        );
        let per_env = OwnedBuffers::bytes_per_env_of(n, o, &output_names(outputs.as_deref()))
            .map_err(to_py)?;
        Ok(m * (per_env + std::mem::size_of::<f64>() * n))
    }

    /// The current observation of every env (what the last step or reset returned).
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut obs = vec![0.0; self.inner.num_envs() * self.inner.observation_len()];
        self.inner.write_observations(&mut obs).map_err(to_py)?;
        outputs::owned(py, obs, &self.obs_shape())
    }

    /// Whether each env waits for its autoreset (it ended an episode in the last step).
    fn pending_resets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, self.inner.pending_resets())
    }

    /// The whole simulation state as bytes (CBOR, see `radar_core::snapshot`): random stream
    /// positions, truth, tracks, initiation buffers, λ, slots and pending autoresets.
    fn get_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        let inner = &self.inner;
        let bytes = py.detach(|| inner.state());
        PyBytes::new(py, &bytes)
    }

    /// Restores a state from `get_state` of a batch of the same scenario and size; a
    /// `ValueError` says why a state does not fit, and then nothing changes.
    fn set_state(&mut self, state: &[u8]) -> PyResult<()> {
        self.inner.set_state(state).map_err(to_py)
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
