//! The one mapping from `radar_core` errors to Python exceptions.

use pyo3::PyErr;
use pyo3::exceptions::PyValueError;
use radar_core::Error;

pyo3::create_exception!(
    _core,
    ConfigError,
    PyValueError,
    "An invalid scenario: names the offending field and value."
);
pyo3::create_exception!(
    _core,
    ActionError,
    PyValueError,
    "An action that cannot be executed (wrong shape, NaN, infinite or negative dwell time)."
);

/// Converts a core error into the specific Python exception.
pub fn to_py(e: impl Into<Error>) -> PyErr {
    match e.into() {
        Error::Config(e) => ConfigError::new_err(e.to_string()),
        Error::Action(e) => ActionError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}
