//! The core's enums from their Python names, with the core's error as the Python exception
//! (shared by the envs and the rollout policies, so neither module depends on the other).

use pyo3::prelude::*;
use radar_core::baselines::Baseline;
use radar_core::env::Observation;

use crate::errors::to_py;

/// `"centralized"` (or `"ddpg"`) or `"per_target"`.
pub(crate) fn observation_kind(name: &str) -> PyResult<Observation> {
    name.parse().map_err(to_py)
}

/// `"ea"`, `"da"` or `"oa"`.
pub(crate) fn baseline_kind(name: &str) -> PyResult<Baseline> {
    name.parse().map_err(to_py)
}
