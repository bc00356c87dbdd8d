//! Running an experiment file: its trials as missions of `pmcts-sim` ([`MissionTrials`]), through
//! the runner, which knows nothing of missions or experiment files ([`crate::runner`]).

use crate::config::ExperimentConfig;
use crate::error::ExperimentError;
use crate::progress::TrialProgress;
use crate::runner::{RunOptions, RunSummary, TrialRunner, run_plan};
use crate::trials::TrialSpec;
use pmcts_sim::SimError;
use pmcts_sim::mission::{MissionOptions, MissionStatus, run_mission_with};
use pmcts_sim::record::{DecisionRecord, MissionOutcome};
use pmcts_sim::world::World;
use std::path::Path;

/// Runs trials as missions ([`run_mission_with`]) of the configuration's planners.
#[derive(Clone, Copy, Debug)]
pub struct MissionTrials<'a> {
    config: &'a ExperimentConfig,
}

impl<'a> MissionTrials<'a> {
    /// Missions of `config`.
    #[must_use]
    pub fn new(config: &'a ExperimentConfig) -> Self {
        Self { config }
    }
}

impl TrialRunner for MissionTrials<'_> {
    /// Builds the world of `first` (loading its field file, if any), so that a field that
    /// cannot be loaded is reported once, before any trial runs.
    fn prepare(&self, first: &TrialSpec) -> Result<(), ExperimentError> {
        World::build(&self.config.world.validate()?, first.world_seed)?;
        Ok(())
    }

    fn run_trial(
        &self,
        spec: &TrialSpec,
        checkpoint: &Path,
        progress: &TrialProgress,
    ) -> Result<MissionOutcome, ExperimentError> {
        let mission_error = |error: SimError| ExperimentError::Mission {
            trial: spec.file_stem(),
            source: Box::new(error),
        };
        let planner = self
            .config
            .planners
            .get(spec.planner_index)
            .ok_or_else(|| {
                mission_error(SimError::config(
                    "planners",
                    format!(
                        "has no planner number {}, got {} planners",
                        spec.planner_index,
                        self.config.planners.len()
                    ),
                ))
            })?;
        let world = self
            .config
            .world
            .validate()
            .and_then(|world| World::build(&world, spec.world_seed))
            .map_err(mission_error)?;
        // A mission numbers its decisions from 0, counting those restored from a checkpoint, so
        // a first decision numbered N > 0 shows that this call resumed after N decisions (and a
        // restart from scratch, checkpoint or not, says nothing). The kill test reads the line.
        let first_decision = std::sync::atomic::AtomicBool::new(true);
        let report = |record: &DecisionRecord| {
            if first_decision.swap(false, std::sync::atomic::Ordering::Relaxed)
                && record.decision > 0
            {
                eprintln!(
                    "resumed trial {} from decision {}",
                    spec.file_stem(),
                    record.decision
                );
            }
            progress.set_samples(record.samples);
        };
        let options = MissionOptions {
            checkpoint: Some(checkpoint),
            stop_after_decisions: None,
            on_decision: Some(&report),
        };
        match run_mission_with(
            &self.config.mission.validate().map_err(mission_error)?,
            &planner.validate().map_err(mission_error)?,
            &world,
            spec.trial_seed,
            &options,
        )
        .map_err(mission_error)?
        {
            MissionStatus::Finished(outcome) => Ok(*outcome),
            MissionStatus::Stopped { decisions } => {
                Err(mission_error(SimError::Unfinished { decisions }))
            }
        }
    }
}

/// Runs an experiment: every trial of `config` as a mission (see [`run_plan`]).
///
/// # Errors
/// As [`ExperimentConfig::plan`] and [`run_plan`].
pub fn run_experiment(
    config: &ExperimentConfig,
    options: &RunOptions,
) -> Result<RunSummary, ExperimentError> {
    let plan = config.plan()?;
    run_plan(&plan, &MissionTrials::new(config), options)
}
