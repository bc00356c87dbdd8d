//! Running a study: its conditions, each as an experiment (those already finished are read, not
//! run again), then its outputs once every condition is there.

use crate::config::ExperimentConfig;
use crate::error::ExperimentError;
use crate::experiment::run_experiment;
use crate::manifest::{MANIFEST_FILE, Manifest};
use crate::rescore::RESCORED_FILE;
use crate::runner::{RunOptions, RunSummary};
use crate::study::config::{Condition, StudyConfig};
use crate::study::outputs::write_study_report;
use crate::tables::ALL_DECISIONS_FILE;
use std::path::{Path, PathBuf};

/// What a study run did, condition by condition.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySummary {
    /// The study's directory.
    pub study_dir: PathBuf,
    /// Each condition's run (those run or finished; not the waiting ones).
    pub conditions: Vec<RunSummary>,
    /// The study's own outputs (empty for a shard, and while conditions are waiting).
    pub outputs: Vec<PathBuf>,
    /// The conditions neither run by this call nor finished before it (see
    /// [`run_study_conditions`]); the study's report waits for them.
    pub waiting: Vec<String>,
}

/// Runs every condition of a study as an experiment under `<out>/<study>/` (finished trials are
/// skipped, `options.shard` applies to each condition), then, unless this is a shard, writes
/// the study's report ([`write_study_report`]).
///
/// `on_condition` is called before each condition runs, with its index and name (for progress).
///
/// # Errors
/// As [`run_experiment`] for each condition, and as [`write_study_report`].
pub fn run_study(
    config: &StudyConfig,
    options: &RunOptions,
    on_condition: impl FnMut(usize, &Condition),
) -> Result<StudySummary, ExperimentError> {
    run_study_conditions(config, options, &[], on_condition)
}

/// As [`run_study`], for the conditions named in `only` (every condition when it is empty): a
/// study longer than one sitting can run a few conditions at a time, in any order, on one
/// machine or several. The others are left as they are; the study's report is written once
/// every condition has finished (this run's or an earlier one's), and until then
/// [`StudySummary::waiting`] names the conditions it waits for.
///
/// # Errors
/// [`SimError::InvalidConfig`](pmcts_sim::SimError::InvalidConfig) on `condition` (as
/// [`ExperimentError::Sim`]) for a name the study does not have (nothing runs); otherwise as
/// [`run_study`].
pub fn run_study_conditions(
    config: &StudyConfig,
    options: &RunOptions,
    only: &[String],
    mut on_condition: impl FnMut(usize, &Condition),
) -> Result<StudySummary, ExperimentError> {
    if let Some(unknown) = only
        .iter()
        .find(|name| !config.conditions.iter().any(|(c, _)| &c.name == *name))
    {
        let known: Vec<&str> = config
            .conditions
            .iter()
            .map(|(c, _)| c.name.as_str())
            .collect();
        return Err(ExperimentError::config(
            "condition",
            format!(
                "`{unknown}`: the study `{}` has no such condition (it has: {})",
                config.study.name,
                known.join(", ")
            ),
        ));
    }
    let study_dir = config.dir(&options.out_dir);
    let condition_options = RunOptions {
        out_dir: study_dir.clone(),
        ..options.clone()
    };
    let mut conditions = Vec::with_capacity(config.conditions.len());
    let mut waiting = Vec::new();
    for (index, (condition, experiment)) in config.conditions.iter().enumerate() {
        let dir = study_dir.join(&condition.name);
        let finished = if options.shard.is_none() {
            finished_condition(experiment, &dir)?
        } else {
            None
        };
        let selected = only.is_empty() || only.contains(&condition.name);
        match finished {
            Some(summary) => {
                if selected {
                    on_condition(index, condition);
                }
                conditions.push(summary);
            }
            None if selected => {
                on_condition(index, condition);
                conditions.push(run_experiment(experiment, &condition_options)?);
            }
            None => waiting.push(condition.name.clone()),
        }
    }
    let outputs = if options.shard.is_some() || !waiting.is_empty() {
        Vec::new()
    } else {
        write_study_report(config, &study_dir)?
    };
    Ok(StudySummary {
        study_dir,
        conditions,
        outputs,
        waiting,
    })
}

/// The summary of a condition whose directory `dir` already holds its finished outputs: the
/// manifest of a whole run (not of a shard) with the condition's configuration hash, its seed
/// count and every trial, and the tables the study reads (`all_decisions.csv`, `rescored.csv`)
/// beside its `report.md`. Such a condition is neither run nor rewritten (its re-scoring is not
/// repeated), and needs no trial files: its tables are its results. `None` for anything else,
/// which [`run_experiment`] then runs or resumes.
///
/// # Errors
/// [`ExperimentError::ConfigMismatch`] naming the manifest when it is of another configuration
/// (its results are never overwritten, with or without their trials); [`ExperimentError::Json`]
/// or an I/O error for a manifest that cannot be read.
fn finished_condition(
    experiment: &ExperimentConfig,
    dir: &Path,
) -> Result<Option<RunSummary>, ExperimentError> {
    let path = dir.join(MANIFEST_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let manifest = Manifest::read(&path)?;
    let expected = experiment.config_hash()?;
    if manifest.shard.is_none() && manifest.config_hash != expected {
        // The results of another configuration: never overwritten, whether or not their
        // trials are there (the runner refuses stored trials of another hash the same way).
        return Err(ExperimentError::ConfigMismatch {
            path,
            stored: manifest.config_hash,
            expected,
        });
    }
    let trials = manifest.trials_run + manifest.trials_skipped;
    let complete = manifest.shard.is_none()
        && manifest.seeds.len() as u64 == experiment.experiment.seeds
        && trials == experiment.experiment.seeds as usize * experiment.planners.len()
        && [ALL_DECISIONS_FILE, RESCORED_FILE, "report.md"]
            .iter()
            .all(|file| dir.join(file).is_file());
    Ok(complete.then(|| RunSummary {
        experiment_dir: dir.to_path_buf(),
        trials_run: 0,
        trials_skipped: trials,
        outputs: Vec::new(),
        wall_time_seconds: 0.0,
    }))
}
