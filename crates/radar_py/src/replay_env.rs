//! `ReplayEnv`: one radar driven by an externally supplied noise sequence, to hold the Rust
//! core step by step against another implementation (`cdrl.reference`). Its interface is a
//! one-env `VecEnv`'s, autoreset included.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use radar_core::baselines::allocate;
use radar_core::env::{Model, Observation, RadarEnv};
use radar_core::rng::ReplaySource;
use radar_core::vec_env::OwnedBuffers;

use crate::errors::{self, to_py};
use crate::outputs::{self, array};
use crate::scenario::PyScenario;
use crate::vec_env::{baseline_kind, observation_kind};

/// One radar replaying given uniforms (each in [0, 1)) and standard normals, in the draw order
/// documented in `radar_core` (scan, dwell, spawn and reset draw sites).
#[pyclass(module = "cdrl._core", name = "ReplayEnv")]
pub struct PyReplayEnv {
    env: RadarEnv<ReplaySource>,
    kind: Observation,
    bufs: OwnedBuffers,
    needs_reset: bool,
    stepped: bool,
}

impl PyReplayEnv {
    fn obs_shape(&self) -> Vec<usize> {
        outputs::obs_shape(self.kind, 1, self.env.scenario().max_tracks())
    }

    fn check_source(&self) -> PyResult<()> {
        let source = self.env.source();
        if source.exhausted() {
            let (u, n) = source.consumed();
            return Err(PyValueError::new_err(format!(
                "the noise sequence ran out ({u} uniforms and {n} normals asked for)"
            )));
        }
        Ok(())
    }

    fn write(&mut self, stepped: Option<&radar_core::StepResult>) {
        let n = self.env.scenario().max_tracks();
        let len = self.kind.len(self.env.scenario());
        self.bufs
            .view()
            .write(0, &self.env, stepped, self.kind, len, n);
    }
}

fn finite_vec(a: &PyReadonlyArray1<'_, f64>, name: &str) -> PyResult<Vec<f64>> {
    let v = a
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be a contiguous float64 vector")))?
        .to_vec();
    if v.iter().all(|x| x.is_finite()) {
        Ok(v)
    } else {
        Err(PyValueError::new_err(format!("{name} must be finite")))
    }
}

#[pymethods]
impl PyReplayEnv {
    #[new]
    #[pyo3(signature = (scenario, uniforms, normals, observation = "ddpg"))]
    fn new(
        scenario: &PyScenario,
        uniforms: PyReadonlyArray1<'_, f64>,
        normals: PyReadonlyArray1<'_, f64>,
        observation: &str,
    ) -> PyResult<Self> {
        let kind = observation_kind(observation)?;
        let u = finite_vec(&uniforms, "uniforms")?;
        if u.iter().any(|x| !(0.0..1.0).contains(x)) {
            return Err(PyValueError::new_err("uniforms must lie in [0, 1)"));
        }
        let n = finite_vec(&normals, "normals")?;
        let model = Model::new(scenario.inner.clone()).map_err(to_py)?;
        let s = model.scenario();
        let bufs = OwnedBuffers::new(1, s.max_tracks(), kind.len(s));
        let env = RadarEnv::with_source(model, ReplaySource::new(u, n));
        let mut this = Self {
            env,
            kind,
            bufs,
            needs_reset: false,
            stepped: false,
        };
        this.check_source()?;
        this.write(None);
        Ok(this)
    }

    #[getter]
    #[allow(clippy::unused_self)] // a getter for parity with VecEnv.num_envs
    fn num_envs(&self) -> usize {
        1
    }

    #[getter]
    fn max_tracks(&self) -> usize {
        self.env.scenario().max_tracks()
    }

    /// Draws consumed so far: (uniforms, normals).
    #[getter]
    fn consumed(&self) -> (usize, usize) {
        self.env.source().consumed()
    }

    /// Starts a new episode on the continuing noise sequence (the first call after
    /// construction returns the episode the constructor already started). A replay has no seed.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        if seed.is_some() {
            return Err(PyValueError::new_err(
                "a ReplayEnv replays its noise sequence and takes no seed",
            ));
        }
        if self.stepped {
            self.env.restart();
            self.check_source()?;
        }
        self.stepped = false;
        self.needs_reset = false;
        self.write(None);
        array(py, &self.bufs.observations, &self.obs_shape())
    }

    /// One step with dwell times (s), shape `(1, max_tracks)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.env.scenario().max_tracks();
        if actions.shape() != [1, n] {
            return Err(errors::ActionError::new_err(format!(
                "actions must have shape (1, {n}), got {:?}",
                actions.shape()
            )));
        }
        let a = outputs::row_major(&actions);
        self.env.validate_action(&a, 0).map_err(to_py)?;
        self.stepped = true;
        if self.needs_reset {
            self.env.restart();
            self.needs_reset = false;
            self.write(None);
        } else {
            let result = self.env.step(&a).map_err(to_py)?;
            self.needs_reset = result.terminated || result.truncated;
            self.write(Some(&result));
        }
        self.check_source()?;
        outputs::step_dict(py, self.bufs.clone(), &self.obs_shape(), 1, n)
    }

    /// The dwell times a baseline (`"ea"`, `"da"`, `"oa"`) picks for the next slot, `(1, N)`.
    fn baseline_actions<'py>(
        &self,
        py: Python<'py>,
        baseline: &str,
        track_fraction: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let kind = baseline_kind(baseline)?;
        let n = self.env.scenario().max_tracks();
        let mut out = vec![0.0; n];
        allocate(&self.env, kind, track_fraction, &mut out).map_err(to_py)?;
        array(py, &out, &[1, n])
    }

    fn lagrange_multipliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, vec![self.env.lagrange_multiplier()])
    }

    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs::tracks_dict(
            py,
            std::slice::from_ref(&self.env),
            self.env.scenario().max_tracks(),
        )
    }

    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        outputs::targets_list(py, std::slice::from_ref(&self.env))
    }

    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        PyArray1::from_vec(py, vec![i64::from(self.env.slot())])
    }
}
