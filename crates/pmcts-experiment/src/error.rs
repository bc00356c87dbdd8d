//! The one error type of pmcts-experiment: every failure names the key, option, file, shard or
//! trial at fault.

use pmcts_sim::SimError;
use std::path::{Path, PathBuf};

/// Everything that can go wrong when configuring, running, merging or drawing an experiment or
/// a study.
///
/// Every variant names the offending value (key, file, option, shard, trial) so that the
/// message alone tells the user what to fix. An error of the simulator (a world that does not
/// build, a mission configuration out of range) passes through as [`ExperimentError::Sim`],
/// with its own message. A failed trial ([`ExperimentError::Mission`]) keeps the mission's own
/// error as its [`source`](std::error::Error::source).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// An error of the simulator, such as a world or mission configuration value out of range
    /// or a grid file that cannot be loaded, outside any trial. It prints as the simulator's
    /// error, and its [`source`](std::error::Error::source) is that error's source.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A file or directory of the harness (results, manifests, figures) could not be read or
    /// written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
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
        /// One error per failed trial, in trial order, each naming its trial (usually an
        /// [`ExperimentError::Mission`]).
        failures: Vec<ExperimentError>,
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

impl ExperimentError {
    /// A simulator configuration error ([`SimError::InvalidConfig`], as
    /// [`ExperimentError::Sim`]) for `key` with the given reason: `<key> <reason>`, for a value
    /// given outside an experiment file (a study condition's name, a crop's land fraction).
    pub fn config(key: impl Into<String>, reason: impl Into<String>) -> Self {
        ExperimentError::Sim(SimError::config(key, reason))
    }

    /// An [`ExperimentError::ConfigValue`]: the value of `key` in the configuration from
    /// `origin` is out of range.
    pub fn config_value(origin: &str, key: impl Into<String>, message: impl Into<String>) -> Self {
        ExperimentError::ConfigValue {
            origin: origin.to_owned(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// An [`ExperimentError::Io`] on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        ExperimentError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The messages of `errors`, separated by `; `.
fn join_messages(errors: &[ExperimentError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn a_simulator_error_prints_and_chains_as_it_is() {
        let inner = SimError::config("mission.sample_budget", "must be > 0, got 0");
        let text = inner.to_string();
        let error = ExperimentError::from(inner);
        assert_eq!(error.to_string(), text);
        assert!(error.source().is_none());
        let config = ExperimentError::config("mission.sample_budget", "must be > 0, got 0");
        assert_eq!(config.to_string(), text);
    }

    #[test]
    fn a_failed_trial_keeps_the_mission_error_as_its_source() {
        let error = ExperimentError::Mission {
            trial: "pareto_mcts-seed0000".to_owned(),
            source: Box::new(SimError::Unfinished { decisions: 3 }),
        };
        assert_eq!(
            error.to_string(),
            "trial pareto_mcts-seed0000: the mission stopped after 3 decisions without finishing"
        );
        let source = error
            .source()
            .and_then(|s| s.downcast_ref::<Box<SimError>>());
        assert!(
            matches!(
                source.map(|s| &**s),
                Some(SimError::Unfinished { decisions: 3 })
            ),
            "{error:?}"
        );
        let trials = ExperimentError::Trials {
            failures: vec![error, ExperimentError::config("planners", "has none")],
        };
        assert_eq!(
            trials.to_string(),
            "2 trial(s) failed: trial pareto_mcts-seed0000: the mission stopped after 3 \
             decisions without finishing; planners has none"
        );
    }
}
