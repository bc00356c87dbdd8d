//! The one error type of pmcts-sim: every failure names the key, value or file at fault.

use std::path::PathBuf;

/// Everything that can go wrong when building a world or running a mission.
///
/// Configuration errors carry the dotted key as it appears in an experiment file (`world.*`,
/// `mission.*`, `planner.*`), so the message alone tells the user what to fix, e.g.
/// `mission.sample_budget must be > 0, got 0`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is out of range or inconsistent with another one.
    #[error("{key} {reason}")]
    InvalidConfig {
        /// The dotted key, e.g. `mission.sample_budget`.
        key: String,
        /// What is wrong, including the offending value, e.g. `must be > 0, got 0`.
        reason: String,
    },
    /// A grid file could not be loaded.
    #[error("world.field.path: cannot load {path}: {source}")]
    LoadGrid {
        /// The file given in the configuration.
        path: PathBuf,
        /// What the loader reported.
        #[source]
        source: pmcts_env::Error,
    },
    /// A field could not be built or processed (crop, downsample, normalise, sources).
    #[error("{key}: {source}")]
    Field {
        /// The configuration key whose value was rejected.
        key: String,
        /// What the environment crate reported.
        #[source]
        source: pmcts_env::Error,
    },
    /// The Gaussian-process model failed (e.g. a covariance matrix that stays indefinite).
    #[error("GP model: {0}")]
    Model(#[from] pmcts_gp::GpError),
    /// A metric could not be computed (a non-finite GP estimate).
    #[error("metrics: {0}")]
    Metrics(#[from] pmcts_eval::EvalError),
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A checkpoint could not be encoded, decoded, or does not belong to this mission.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The checkpoint file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
}

impl SimError {
    /// An [`SimError::InvalidConfig`] for `key` with the given reason.
    pub(crate) fn config(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::InvalidConfig {
            key: key.into(),
            reason: reason.into(),
        }
    }
}
