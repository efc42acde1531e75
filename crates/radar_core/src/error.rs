//! Typed errors. Every failure a caller can cause is a value here, never a panic.

use thiserror::Error;

/// A scenario that cannot be simulated; names the offending field and value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A field holds a value outside its domain.
    #[error("invalid value for `{field}`: {value} ({reason})")]
    InvalidValue {
        /// Dotted path of the field, e.g. `time.revisit_interval_s`.
        field: String,
        /// The offending value as written.
        value: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// The TOML text does not parse or holds an unknown key.
    #[error("cannot parse scenario: {0}")]
    Parse(String),
    /// The scenario file cannot be read.
    #[error("cannot read scenario file `{path}`: {reason}")]
    Io {
        /// The path that was tried.
        path: String,
        /// The operating-system reason.
        reason: String,
    },
}

impl ConfigError {
    pub(crate) fn invalid(field: &str, value: impl std::fmt::Display, reason: &str) -> Self {
        Self::InvalidValue {
            field: field.to_owned(),
            value: value.to_string(),
            reason: reason.to_owned(),
        }
    }
}

/// An action (a vector of dwell times) that cannot be executed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ActionError {
    /// The action has the wrong number of entries.
    #[error("expected {expected} dwell times, got {got}")]
    WrongLength {
        /// Entries expected (the number of track slots, or envs × slots).
        expected: usize,
        /// Entries given.
        got: usize,
    },
    /// An entry is NaN or infinite.
    #[error("dwell time of env {env}, track slot {track_slot} is not finite ({value})")]
    NonFinite {
        /// Env index in the batch (0 for a single env).
        env: usize,
        /// Track slot index.
        track_slot: usize,
        /// The offending value.
        value: f64,
    },
    /// An entry is negative.
    #[error(
        "dwell time of env {env}, track slot {track_slot} is negative ({value} s); dwell times lie in [0, T0]"
    )]
    Negative {
        /// Env index in the batch (0 for a single env).
        env: usize,
        /// Track slot index.
        track_slot: usize,
        /// The offending value.
        value: f64,
    },
    /// A discrete action index is outside the dwell levels.
    #[error(
        "dwell level of env {env}, track slot {track_slot} is {value}; levels run from 0 to {max}"
    )]
    LevelOutOfRange {
        /// Env index in the batch.
        env: usize,
        /// Track slot index.
        track_slot: usize,
        /// The offending level.
        value: i64,
        /// The largest valid level.
        max: usize,
    },
}

/// A numerical failure of the extended Kalman filter.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum FilterError {
    /// The innovation covariance `S = H P Hᵀ + R` cannot be inverted.
    #[error("innovation covariance is not positive definite (det S = {det})")]
    SingularInnovation {
        /// The determinant found.
        det: f64,
    },
    /// The measurement covariance is not a finite positive diagonal.
    #[error(
        "measurement noise variances must be finite and positive (got {range_var}, {azimuth_var})"
    )]
    InvalidNoise {
        /// Range variance (m²).
        range_var: f64,
        /// Azimuth variance (rad²).
        azimuth_var: f64,
    },
    /// The update produced a NaN or infinite state or covariance.
    #[error("filter produced a non-finite state or covariance")]
    NonFinite,
    /// The predicted position is at the radar, where `h` has no Jacobian.
    #[error("predicted position is at the radar; the measurement Jacobian is undefined")]
    AtOrigin,
}

/// A caller-owned buffer of the wrong size.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("buffer `{name}` has {got} entries, expected {expected}")]
pub struct BufferError {
    /// Which buffer.
    pub name: &'static str,
    /// Entries expected.
    pub expected: usize,
    /// Entries given.
    pub got: usize,
}

/// Any error of the crate.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// See [`ConfigError`].
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// See [`ActionError`].
    #[error(transparent)]
    Action(#[from] ActionError),
    /// See [`FilterError`].
    #[error(transparent)]
    Filter(#[from] FilterError),
    /// See [`BufferError`].
    #[error(transparent)]
    Buffer(#[from] BufferError),
    /// Bytes that are not a state of this env (see [`crate::snapshot`]).
    #[error("not a state of this env: {0}")]
    State(String),
    /// A name that is not one of a fixed set (an observation kind, a baseline).
    #[error("unknown {kind} {name:?}; expected {expected}")]
    UnknownName {
        /// What was named.
        kind: &'static str,
        /// The name given.
        name: String,
        /// The accepted names.
        expected: &'static str,
    },
    /// A function argument outside its domain (e.g. a detection probability of 1.5).
    #[error("invalid argument `{name}`: {value} ({reason})")]
    InvalidArgument {
        /// Argument name.
        name: &'static str,
        /// The value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
}

/// Crate-wide result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
