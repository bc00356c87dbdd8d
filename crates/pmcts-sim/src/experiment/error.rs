//! The error type of the experiment runner.

use std::path::{Path, PathBuf};

/// Everything that can go wrong when configuring, running, merging or drawing an experiment.
///
/// Every variant names the offending value (key, file, shard, trial) so that the message alone
/// tells the user what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// A file or directory could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A JSON file (trial or manifest) could not be parsed or written.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error, with line and column.
        source: serde_json::Error,
    },
    /// A trial file of a layout version this build does not read.
    #[error("{}: trial file format {found}, this build reads format {expected}", path.display())]
    TrialFormat {
        /// The file.
        path: PathBuf,
        /// The version found in the file.
        found: u32,
        /// The version this build writes and reads.
        expected: u32,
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
    /// A stored trial was produced by another configuration than the current run's.
    #[error(
        "{}: stored trial has configuration hash {stored}, this run has {expected}; \
         remove the old results or choose another output directory",
        path.display()
    )]
    ConfigMismatch {
        /// The trial file.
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
    #[error("{} trial(s) failed: {}", failures.len(), failures.join("; "))]
    Trials {
        /// One message per failed trial, naming it.
        failures: Vec<String>,
    },
    /// A mission could not be set up or run.
    #[error("trial {trial}: {message}")]
    Mission {
        /// The trial's file stem (`<planner>-seed<k>`).
        trial: String,
        /// The mission's error message.
        message: String,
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

impl ExperimentError {
    /// An I/O error on `path`.
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
