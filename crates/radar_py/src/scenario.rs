//! `Scenario`: a validated scenario, read from TOML with optional overrides.

use pyo3::prelude::*;
use radar_core::Scenario;

use crate::errors::to_py;

/// What `__reduce__` returns: the constructor and its arguments (TOML text, no overrides).
type Reduced<'py> = (Bound<'py, PyAny>, (String, Vec<(String, String)>));

/// A validated radar scenario (see the TOML files in `cdrl/scenarios/`).
#[pyclass(module = "cdrl._core", name = "Scenario", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub inner: Scenario,
}

#[pymethods]
impl PyScenario {
    /// Parses and validates TOML text; `overrides` are (dotted key, TOML literal) pairs.
    #[staticmethod]
    #[pyo3(signature = (text, overrides = Vec::new()))]
    fn from_toml(text: &str, overrides: Vec<(String, String)>) -> PyResult<Self> {
        Scenario::from_toml_with_overrides(text, &overrides)
            .map(|inner| Self { inner })
            .map_err(to_py)
    }

    /// Every field of the scenario's sections: `(dotted key, default as a TOML literal, doc)`,
    /// in order (the one declaration in `radar_core::config`, which the reference page of
    /// the scenario fields is written from).
    #[staticmethod]
    fn fields() -> Vec<(&'static str, String, &'static str)> {
        Scenario::field_docs()
    }

    /// Every field as TOML, defaults included.
    fn to_toml(&self) -> String {
        self.inner.to_toml_string()
    }

    /// Pickles (and deep-copies) as its TOML text, which rebuilds an equal scenario.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let rebuild = py.get_type::<Self>().getattr("from_toml")?;
        Ok((rebuild, (self.inner.to_toml_string(), Vec::new())))
    }

    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Number of track slots `N`.
    #[getter]
    fn max_tracks(&self) -> usize {
        self.inner.max_tracks()
    }

    /// Revisit interval `T0` (s).
    #[getter]
    fn revisit_interval_s(&self) -> f64 {
        self.inner.time.revisit_interval_s
    }

    /// Slots per episode.
    #[getter]
    fn episode_slots(&self) -> u32 {
        self.inner.time.episode_slots
    }

    /// Number of discrete dwell levels `L`.
    #[getter]
    fn dwell_levels(&self) -> u32 {
        self.inner.action.dwell_levels
    }

    /// Budget limit `Θmax`.
    #[getter]
    fn budget_limit(&self) -> f64 {
        self.inner.reward.budget_limit
    }

    /// Initial dual variable `λ0`.
    #[getter]
    fn initial_lagrange_multiplier(&self) -> f64 {
        self.inner.dual.initial
    }

    /// Whether episodes draw their own weights or interference regions (`[randomize]`).
    #[getter]
    fn randomizes(&self) -> bool {
        self.inner.randomize.draws_anything()
    }

    /// Whether steps score GOSPA and track swaps (`[association]`: any rule but `truth`, or
    /// `score = true`); where not, those step outputs hold 0.
    #[getter]
    fn scores_gospa(&self) -> bool {
        self.inner.association.scores()
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, max_tracks={}, episode_slots={})",
            self.inner.name,
            self.inner.max_tracks(),
            self.inner.time.episode_slots
        )
    }
}
