//! `ReplayEnv`: one radar driven by an externally supplied noise sequence, to hold the Rust
//! core step by step against another implementation (`cdrl.reference`). It is a one-env
//! `VecEnv` whose random source is the replayed sequence, so stepping, autoreset, levels and
//! baselines are the batch's own code.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use radar_core::env::{Model, Observation, RadarEnv};
use radar_core::rng::ReplaySource;
use radar_core::vec_env::{OwnedBuffers, VecEnv};

use crate::arrays::{Entries, floats};
use crate::batch;
use crate::errors::to_py;
use crate::kinds::observation_kind;
use crate::outputs::{self, array};
use crate::scenario::PyScenario;

/// One radar replaying given uniforms (each in [0, 1)) and standard normals, in the draw order
/// documented in `radar_core` (scan, dwell, spawn and reset draw sites).
#[pyclass(module = "cdrl._core", name = "ReplayEnv")]
pub struct PyReplayEnv {
    inner: VecEnv<ReplaySource>,
    bufs: OwnedBuffers,
    /// Whether the episode the constructor started has been stepped (a first `reset` then
    /// returns that episode instead of starting another).
    stepped: bool,
    scratch: Vec<f64>,
}

impl PyReplayEnv {
    fn obs_shape(&self) -> Vec<usize> {
        batch::obs_shape(&self.inner)
    }

    fn check_source(&self) -> PyResult<()> {
        let source = self.inner.envs()[0].source();
        if source.exhausted() {
            let (u, n) = source.consumed();
            return Err(PyValueError::new_err(format!(
                "the noise sequence ran out ({u} uniforms and {n} normals asked for)"
            )));
        }
        Ok(())
    }

    fn outputs<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.stepped = true;
        self.check_source()?;
        batch::step_dict(py, &self.inner, &self.bufs)
    }
}

#[pymethods]
impl PyReplayEnv {
    #[new]
    #[pyo3(signature = (scenario, uniforms, normals, observation = "centralized"))]
    fn new(
        scenario: &PyScenario,
        uniforms: PyReadonlyArray1<'_, f64>,
        normals: PyReadonlyArray1<'_, f64>,
        observation: &str,
    ) -> PyResult<Self> {
        let kind: Observation = observation_kind(observation)?;
        let u = floats(&uniforms, "uniforms", Entries::Finite)?;
        if u.iter().any(|x| !(0.0..1.0).contains(x)) {
            return Err(PyValueError::new_err("uniforms must lie in [0, 1)"));
        }
        let n = floats(&normals, "normals", Entries::Finite)?;
        let model = Model::new(scenario.inner.clone()).map_err(to_py)?;
        let env = RadarEnv::with_source(model.clone(), ReplaySource::new(u, n));
        let inner = VecEnv::from_envs(model, vec![env], kind, Some(1)).map_err(to_py)?;
        let bufs = OwnedBuffers::for_env(&inner);
        let this = Self {
            inner,
            bufs,
            stepped: false,
            scratch: Vec::new(),
        };
        this.check_source()?;
        Ok(this)
    }

    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    #[getter]
    fn max_tracks(&self) -> usize {
        self.inner.max_tracks()
    }

    /// Draws consumed so far: (uniforms, normals).
    #[getter]
    fn consumed(&self) -> (usize, usize) {
        self.inner.envs()[0].source().consumed()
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
        let obs = &mut self.bufs.observations;
        if self.stepped {
            self.inner.restart(obs).map_err(to_py)?;
            self.check_source()?;
        } else {
            // The constructor's episode: its first observation again, nothing drawn.
            let kind = self.inner.observation_kind();
            self.inner.envs()[0]
                .write_observation(kind, obs)
                .map_err(to_py)?;
        }
        self.stepped = false;
        array(py, &self.bufs.observations, &self.obs_shape())
    }

    /// One step with dwell times (s), shape `(1, max_tracks)`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        batch::step(py, &mut self.inner, &mut self.bufs, &actions)?;
        self.outputs(py)
    }

    /// One step with dwell levels, shape `(1, max_tracks)`, each in `0..L`.
    fn step_levels<'py>(
        &mut self,
        py: Python<'py>,
        levels: PyReadonlyArray2<'py, i64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        batch::step_levels(py, &mut self.inner, &mut self.bufs, &levels)?;
        self.outputs(py)
    }

    /// The dwell times a baseline (`"ea"`, `"da"`, `"oa"`) picks for the next slot, `(1, N)`,
    /// at the track fractions and prices given (one value each: the same signature as `VecEnv`'s).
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

    fn lagrange_multipliers<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        batch::lagrange_multipliers(py, &self.inner)
    }

    fn tracks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        outputs::tracks_dict(py, self.inner.envs(), self.inner.max_tracks())
    }

    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        outputs::targets_list(py, self.inner.envs())
    }

    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        batch::slots(py, &self.inner)
    }
}
