//! `RolloutPolicy`: a policy the core runs by itself, for `VecEnv.collect`.

use numpy::PyReadonlyArray1;
use pyo3::prelude::*;
use radar_core::rollout::Policy;

use crate::arrays::vector;
use crate::errors::to_py;
use crate::kinds::baseline_kind;

/// A built-in policy: a baseline at a tracking fraction, constant dwell times, or uniform
/// random dwell times with its own random streams (kept between `collect` calls).
#[pyclass(module = "cdrl._core", name = "RolloutPolicy")]
pub struct PyRolloutPolicy {
    pub(crate) inner: Policy,
    name: String,
}

#[pymethods]
impl PyRolloutPolicy {
    /// `"ea"`, `"da"` or `"oa"` with tracking fraction δ: one value, or one per env.
    #[staticmethod]
    fn baseline(rule: &str, track_fractions: PyReadonlyArray1<'_, f64>) -> PyResult<Self> {
        Ok(Self {
            inner: Policy::Baseline {
                rule: baseline_kind(rule)?,
                track_fractions: vector(&track_fractions),
            },
            name: rule.to_owned(),
        })
    }

    /// The same dwell times (s, one per track slot) in every env and slot.
    #[staticmethod]
    fn constant(dwells: PyReadonlyArray1<'_, f64>) -> Self {
        Self {
            inner: Policy::Constant(vector(&dwells)),
            name: "constant".to_owned(),
        }
    }

    /// Dwell times uniform on `[low, high)` s; env `m` draws from stream `(seed, m)`.
    #[staticmethod]
    fn uniform(low: f64, high: f64, seed: u64, num_envs: usize) -> PyResult<Self> {
        Ok(Self {
            inner: Policy::uniform(low, high, seed, num_envs).map_err(to_py)?,
            name: "uniform".to_owned(),
        })
    }

    fn __repr__(&self) -> String {
        format!("RolloutPolicy({})", self.name)
    }
}
