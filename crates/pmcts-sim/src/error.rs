//! The one error type of pmcts-sim: every failure names the key, value, file or pose at fault.

use std::path::{Path, PathBuf};

/// Everything that can go wrong when building a world, configuring a planner or a mission,
/// planning, or running a mission.
///
/// Every variant names the offending value (key, file, pose) so that the message alone tells
/// the user what to fix. Configuration errors carry the dotted key as it appears in an
/// experiment file (`world.*`, `mission.*`, `planner.*`), e.g.
/// `mission.sample_budget must be > 0, got 0`. The experiment harness has its own error type,
/// `pmcts_experiment::ExperimentError`, which wraps this one.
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
    /// A file or directory could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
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
    /// A mission stopped before spending its sample budget (it was asked to stop early).
    #[error("the mission stopped after {decisions} decisions without finishing")]
    Unfinished {
        /// The decisions taken before it stopped.
        decisions: usize,
    },
    /// No admissible motion from the robot's pose: every primitive would leave water (or the
    /// workspace), and the robot cannot loiter there, or has loitered a whole circle without
    /// finding one, and no pose of that circle has an escape path (see [`crate::safety`]). The planner never chooses a motion that leaves
    /// water instead; a mission ends here with [`crate::record::MissionEnd::Stuck`].
    #[error("stuck at ({x}, {y}, heading {theta}): {reason}")]
    Stuck {
        /// The robot's x (metres).
        x: f64,
        /// The robot's y (metres).
        y: f64,
        /// The robot's heading (radians).
        theta: f64,
        /// Why no motion is admissible.
        reason: String,
    },
    /// No Dubins path from the robot's pose: a pose the motion model cannot plan from (one that
    /// is not finite, say), reached while the mission runs. Not a configuration error: the start
    /// pose is checked before the mission ([`SimError::InvalidConfig`] on `mission.start`).
    #[error("no Dubins path from ({x}, {y}, heading {theta})")]
    NoPath {
        /// The robot's x (metres).
        x: f64,
        /// The robot's y (metres).
        y: f64,
        /// The robot's heading (radians).
        theta: f64,
    },
}

impl SimError {
    /// A [`SimError::InvalidConfig`] for `key` with the given reason.
    pub fn config(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::InvalidConfig {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// A [`SimError::Io`] on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        SimError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
