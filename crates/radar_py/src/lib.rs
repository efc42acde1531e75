//! `cdrl._core`: the Python face of `radar_core`. Every class is a thin wrapper, one file each;
//! all logic lives in `radar_core`, and errors cross the boundary through the `errors` module.

// PyO3 extracts arguments (numpy borrows, vectors) by value.
#![allow(clippy::needless_pass_by_value)]

mod arrays;
mod association;
mod baselines;
mod batch;
mod detection;
mod errors;
mod kinds;
mod outputs;
mod replay_env;
mod rollout;
mod scenario;
mod tracking;
mod vec_env;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ConfigError", m.py().get_type::<errors::ConfigError>())?;
    m.add("ActionError", m.py().get_type::<errors::ActionError>())?;
    m.add("MAX_ENVS", radar_core::vec_env::MAX_ENVS)?;
    m.add("MAX_THREADS", radar_core::vec_env::MAX_THREADS)?;
    m.add("MAX_COLLECT_BYTES", vec_env::MAX_COLLECT_BYTES)?;
    m.add("STEP_OUTPUTS", outputs::step_outputs())?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<vec_env::PyVecEnv>()?;
    m.add_class::<replay_env::PyReplayEnv>()?;
    m.add_class::<rollout::PyRolloutPolicy>()?;
    m.add_class::<detection::PyDetectionTable>()?;
    m.add_class::<tracking::PyExtendedKalmanFilter>()?;
    m.add_function(wrap_pyfunction!(detection::shnidman_snr_db, m)?)?;
    m.add_function(wrap_pyfunction!(association::associate, m)?)?;
    m.add_function(wrap_pyfunction!(association::gospa, m)?)?;
    m.add_function(wrap_pyfunction!(baselines::oa_dwell_times, m)?)?;
    m.add_function(wrap_pyfunction!(baselines::oa_track_cost, m)?)?;
    m.add_function(wrap_pyfunction!(outputs::observation_shape, m)?)?;
    m.add_function(wrap_pyfunction!(outputs::observation_segments, m)?)?;
    m.add_function(wrap_pyfunction!(outputs::level_dwell_times, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
