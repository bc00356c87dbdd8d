//! The one error type of pmcts-sim: every failure names the key, value or file at fault.

use std::path::{Path, PathBuf};

/// Everything that can go wrong when building a world, running a mission, or configuring,
/// running, merging or drawing an experiment.
///
/// Every variant names the offending value (key, file, option, shard, trial) so that the
/// message alone tells the user what to fix. Configuration errors carry the dotted key as it
/// appears in an experiment file (`world.*`, `mission.*`, `planner.*`), e.g.
/// `mission.sample_budget must be > 0, got 0`. A failed trial ([`SimError::Mission`]) keeps the
/// mission's own error as its [`source`](std::error::Error::source).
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
    /// A JSON file (trial or manifest) could not be parsed or written.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error, with line and column.
        #[source]
        source: serde_json::Error,
    },
    /// A trial file of a layout version this build does not read.
    #[error(
        "{}: trial file format {found}, this build reads format {expected}; delete it to run \
         the trial again",
        path.display()
    )]
    TrialFormat {
        /// The file.
        path: PathBuf,
        /// The version found in the file.
        found: u32,
        /// The version this build writes.
        expected: u32,
    },
    /// A trial file whose content does not match its checksum: it was altered or damaged after
    /// it was written. It is never used; delete it to run the trial again.
    #[error(
        "{}: trial file checksum {found} does not match its content ({computed}): the file was \
         altered or damaged; delete it to run the trial again",
        path.display()
    )]
    TrialChecksum {
        /// The file.
        path: PathBuf,
        /// The checksum stored in the file (`none` when missing).
        found: String,
        /// The checksum of the content as read.
        computed: String,
    },
    /// An experiment configuration is not valid TOML or has unknown keys or wrong types.
    #[error("configuration {origin}: {message}")]
    ConfigSyntax {
        /// Where the configuration came from (a file path, or `built-in <name>`).
        origin: String,
        /// The parser's message, naming the key and its line.
        message: String,
    },
    /// A configuration value is out of range.
    #[error("configuration {origin}: `{key}` {message}")]
    ConfigValue {
        /// Where the configuration came from.
        origin: String,
        /// The offending key, as a dotted TOML path (e.g. `experiment.seeds`).
        key: String,
        /// What is wrong with its value.
        message: String,
    },
    /// No built-in experiment has this name (and no `--config` file was given).
    #[error("unknown experiment `{name}`; built-in experiments: {}", known.join(", "))]
    UnknownExperiment {
        /// The requested name.
        name: String,
        /// The built-in names.
        known: Vec<String>,
    },
    /// A run option is out of range (e.g. `--jobs 0`, `--shard 3/2`).
    #[error("option `{option}`: {message}")]
    Option {
        /// The option, as spelled on the command line.
        option: String,
        /// What is wrong with its value.
        message: String,
    },
    /// A stored trial, or a study condition's manifest, was produced by another configuration
    /// than the current run's.
    #[error(
        "{}: stored results have configuration hash {stored}, this run has {expected}; \
         remove the old results or choose another output directory",
        path.display()
    )]
    ConfigMismatch {
        /// The trial file or manifest.
        path: PathBuf,
        /// The hash stored in the file.
        stored: String,
        /// The hash of the current configuration.
        expected: String,
    },
    /// Shards or stored trials that cannot be combined.
    #[error("cannot merge {}: {message}", path.display())]
    Merge {
        /// The directory or file that does not fit.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// An experiment directory without a manifest or without trials.
    #[error("{}: {message}", path.display())]
    MissingResults {
        /// The directory.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// One or more trials failed; the others were still run and stored.
    #[error("{} trial(s) failed: {}", failures.len(), join_messages(failures))]
    Trials {
        /// One error per failed trial, in trial order, each naming its trial (usually a
        /// [`SimError::Mission`]).
        failures: Vec<SimError>,
    },
    /// A mission could not be set up or run.
    ///
    /// [`Error::source`](std::error::Error::source) returns the boxed mission error, so the
    /// chain of causes goes on from it; to inspect it as a value, match this variant's `source`
    /// field or downcast the source to `Box<SimError>`.
    #[error("trial {trial}: {source}")]
    Mission {
        /// The trial's file stem (`<planner>-seed<k>`).
        trial: String,
        /// The mission's error.
        #[source]
        source: Box<SimError>,
    },
    /// A figure could not be drawn.
    #[error("figure {}: {message}", path.display())]
    Figure {
        /// The PNG file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
    /// The worker thread pool could not be built.
    #[error("thread pool: {message}")]
    ThreadPool {
        /// The pool builder's message.
        message: String,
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

/// The messages of `errors`, separated by `; `.
fn join_messages(errors: &[SimError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
