//! The closed loop: plan, drive, sample, update the GP, refit, record, checkpoint, repeat.
//!
//! One mission is one planner on one world and seed. Each decision:
//!
//! 1. the planner chooses a path from the robot's pose on the GP frozen at that moment
//!    ([`crate::planner::Decider::decide`]);
//! 2. the robot drives it and measures the field (with the sensor's noise) every sampling
//!    interval of arc length along it, stopping at the sample budget. The path never leaves
//!    water ([`crate::safety`]), so no reading is lost; a reading that is not finite would be
//!    dropped and counted ([`MissionOutcome::dropped_samples`]). When no motion stays on water
//!    the mission ends there, [`MissionEnd::Stuck`];
//! 3. the decision's readings update the GP's posterior over the planning grid incrementally,
//!    in one call (rank-one updates, [`pmcts_gp::GridPosterior::observe_points`]:
//!    `O(n^2 + n m + m^2)` per reading for the exact GP, `O(M^2 + M m + m^2)` for the sparse
//!    one, whose readings share all of it but the `M^2`); every `gp.refit_every` decisions the
//!    hyperparameters are refitted by marginal likelihood (bounded L-BFGS with seeded restarts)
//!    and the posterior is rebuilt from all samples, exact or sparse as `gp.model` says; past
//!    `gp.refit_max_samples` samples, refits wait for the samples to grow by `gp.refit_growth`,
//!    which bounds the rebuilding cost per sample, and follow `gp.long_refit`: by default they
//!    fit on `refit_max_samples` evenly spaced samples with restarts and choose the inducing
//!    points afresh; `"warm"` starts from the current values alone and keeps the inducing
//!    points, moving a few onto the new samples ([`crate::config::LongRefit`]);
//! 4. at the metric points (`metrics_every`), the map (the GP mean on the estimation grid,
//!    [`crate::map`]) is scored against the ground truth: RMSE, MAE, hotspot RMSE, hotspot MAE
//!    and the hotspot-sample fraction ([`DecisionRecord`]; NaN between metric points);
//! 5. every `checkpoint_every` decisions the state is checkpointed (when a path is given).
//!
//! **Determinism.** Every random choice flows from the trial seed: ChaCha8 streams of
//! `ChaCha8Rng::seed_from_u64(seed)` for the world (stream 0, [`World::build`]), the search
//! (stream 1), the sensor noise (stream 2), the hyperparameter restarts (stream 3) and the
//! inducing points (stream 4). The
//! search has an iteration budget only (no wall clock), so the same seed gives the same
//! outcome, bit for bit, and a resumed mission equals an uninterrupted one.

use std::path::Path;

use pmcts_env::Sensor;
use pmcts_eval::SampleTally;
use pmcts_motion::{DubinsPath, Pose2};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::checkpoint::{self, Fnv1a};
use crate::config::{MissionConfig, PlannerConfig, ValidMission, ValidPlanner};
use crate::journal;
use crate::online::{OnlinePlanner, Plan, PlannerState, stream};
use crate::record::{DecisionRecord, EvaluationRecord, MissionEnd, MissionOutcome, Sample};
use crate::world::World;

const SENSOR_STREAM: u64 = 2;

/// Options of [`run_mission_with`].
#[derive(Clone, Copy, Default)]
pub struct MissionOptions<'a> {
    /// Checkpoint file: resumed from if it exists, written every `checkpoint_every` decisions,
    /// removed when the mission finishes.
    pub checkpoint: Option<&'a Path>,
    /// Stop (as if interrupted) after this many decisions of this call, before finishing.
    pub stop_after_decisions: Option<usize>,
    /// Called after every decision with its record (e.g. to drive a progress bar).
    pub on_decision: Option<&'a (dyn Fn(&DecisionRecord) + Sync)>,
}

impl std::fmt::Debug for MissionOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MissionOptions")
            .field("checkpoint", &self.checkpoint)
            .field("stop_after_decisions", &self.stop_after_decisions)
            .field("on_decision", &self.on_decision.map(|_| ".."))
            .finish()
    }
}

/// How [`run_mission_with`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum MissionStatus {
    /// The mission is over: its budget spent, or stuck, or at the decision cap
    /// ([`MissionOutcome::end`]).
    Finished(Box<MissionOutcome>),
    /// Stopped by [`MissionOptions::stop_after_decisions`]; `decisions` were done in total.
    Stopped {
        /// Decisions done so far (including those before a resume).
        decisions: usize,
    },
}

/// Runs one mission of `planner` in `world` with the trial `seed` until the sample budget.
///
/// With `checkpoint`, the mission resumes from that file if it exists (same result as an
/// uninterrupted run), writes it every `config.checkpoint_every` decisions, and deletes it at
/// the end. Checkpointing requires `config.search.reuse_tree = false`, since the search tree is
/// not part of the checkpoint. A mission ends when its budget is spent, when no motion from the
/// robot's pose stays on water ([`MissionEnd::Stuck`], with fewer samples), or after
/// `10 * sample_budget` decisions ([`MissionEnd::DecisionCap`], reached only if readings keep
/// being dropped).
///
/// Both configurations are validated ones ([`MissionConfig::validate`],
/// [`PlannerConfig::validate`]), so the mission does not check them again.
///
/// # Errors
/// [`SimError::InvalidConfig`] for a start pose outside the world or on a masked cell
/// (`mission.start`), or checkpointing with `mission.search.reuse_tree = true`,
/// [`SimError::Checkpoint`] / [`SimError::Io`] for checkpoint files, [`SimError::Model`] when the
/// GP cannot be factorised even with the largest jitter.
///
/// ```no_run
/// use pmcts_sim::config::{MissionConfig, PlannerConfig, WorldConfig};
/// use pmcts_sim::{World, run_mission};
/// let world = World::build(&WorldConfig::default().validate()?, 7)?;
/// let planner = PlannerConfig::ParetoMcts { name: None, chooser: Default::default() };
/// let outcome = run_mission(&MissionConfig::default().validate()?, &planner.validate()?, &world, 7, None)?;
/// println!("final RMSE {}", outcome.decisions.last().unwrap().rmse);
/// # Ok::<(), pmcts_sim::SimError>(())
/// ```
pub fn run_mission(
    config: &ValidMission,
    planner: &ValidPlanner,
    world: &World,
    seed: u64,
    checkpoint: Option<&Path>,
) -> Result<MissionOutcome, SimError> {
    let options = MissionOptions {
        checkpoint,
        ..MissionOptions::default()
    };
    finished(run_mission_with(config, planner, world, seed, &options)?)
}

/// The outcome of a finished mission; [`SimError::Unfinished`] for one that stopped before
/// spending its budget (which [`run_mission`] never asks for: a stop there is a fault of the
/// loop, not of the configuration).
fn finished(status: MissionStatus) -> Result<MissionOutcome, SimError> {
    match status {
        MissionStatus::Finished(outcome) => Ok(*outcome),
        MissionStatus::Stopped { decisions } => Err(SimError::Unfinished { decisions }),
    }
}

/// [`run_mission`] with options: a progress callback, and a stop request (used to test resuming).
///
/// # Errors
/// As [`run_mission`].
pub fn run_mission_with(
    config: &ValidMission,
    planner_config: &ValidPlanner,
    world: &World,
    seed: u64,
    options: &MissionOptions<'_>,
) -> Result<MissionStatus, SimError> {
    if options.checkpoint.is_some() && config.search.reuse_tree {
        return Err(SimError::config(
            "mission.search.reuse_tree",
            "must be false when checkpointing (the search tree is not checkpointed), got true",
        ));
    }
    check_start(config, world)?;
    let sensor = Sensor::new(config.sensor.noise_std)
        .map_err(|error| SimError::config("mission.sensor.noise_std", error.to_string()))?;
    let fingerprint = fingerprint(config, planner_config, world, seed);
    let mut run = MissionRun::resume_or_start(
        config,
        planner_config,
        world,
        seed,
        fingerprint,
        options.checkpoint,
    )?;
    match run.decide_until_end(&sensor, options)? {
        LoopEnd::Ended(end) => run.finish(end, seed, options.checkpoint),
        LoopEnd::Stopped => Ok(MissionStatus::Stopped {
            decisions: run.online.state().decisions(),
        }),
    }
}

/// A mission under way: its progress, the online planner that drives it, and the map it
/// scores against the world's ground truth.
struct MissionRun<'a> {
    config: &'a ValidMission,
    world: &'a World,
    /// The checkpoint's fingerprint of the mission.
    fingerprint: u64,
    state: MissionProgress,
    online: OnlinePlanner,
    map: crate::map::EstimationMap,
    /// See [`metrics_every`].
    metrics_every: usize,
    /// Scratch for the driven path's poses.
    path_poses: Vec<Pose2>,
    /// The samples' hotspot and peak counts, kept up to date at each metric point (recounted
    /// from all samples once after a resume).
    tally: SampleTally,
    /// What the checkpoint's journal holds so far.
    journal: JournalPosition,
}

/// How much of a mission the checkpoint's journal ([`crate::journal`]) holds: its valid length
/// (0: none written or read by this run yet), the lengths of the four growing lists it holds
/// (samples, decision records, evaluation records, path poses), and the inducing points of its
/// last frame.
#[derive(Debug, Default)]
struct JournalPosition {
    valid_len: u64,
    totals: [u64; 4],
    inducing: Vec<[f64; 2]>,
}

/// One frame of a mission's journal as written: the samples, records and path poses since the
/// previous frame, the inducing points when they changed since then (always in the first), and
/// the rest of the state whole. [`Frame`] reads it back (the same fields in the same order).
#[derive(Serialize)]
struct FrameOut<'a> {
    /// The lengths of the four lists after this frame, a check on the reader's sums.
    totals: [u64; 4],
    samples: &'a [Sample],
    decisions: &'a [DecisionRecord],
    evaluations: &'a [EvaluationRecord],
    path: &'a [[f64; 3]],
    inducing: Option<&'a [[f64; 2]]>,
    /// The progress without its records and path.
    progress: MissionProgress,
    /// The planner's state without its samples and inducing points.
    planner: PlannerState,
}

/// A frame of a mission's journal as read (see [`FrameOut`]).
#[derive(Deserialize)]
struct Frame {
    totals: [u64; 4],
    samples: Vec<Sample>,
    decisions: Vec<DecisionRecord>,
    evaluations: Vec<EvaluationRecord>,
    path: Vec<[f64; 3]>,
    inducing: Option<Vec<[f64; 2]>>,
    progress: MissionProgress,
    planner: PlannerState,
}

/// The mission state a journal's frames describe, and the journal's position after them; an
/// error (the reason) when the frames' totals do not add up.
fn assemble(frames: Vec<Frame>, valid_len: u64) -> Result<(MissionState, JournalPosition), String> {
    let (mut samples, mut decisions, mut evaluations, mut path) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut inducing = Vec::new();
    let mut last = None;
    for (index, frame) in frames.into_iter().enumerate() {
        samples.extend(frame.samples);
        decisions.extend(frame.decisions);
        evaluations.extend(frame.evaluations);
        path.extend(frame.path);
        if let Some(points) = frame.inducing {
            inducing = points;
        }
        let totals = [
            samples.len(),
            decisions.len(),
            evaluations.len(),
            path.len(),
        ];
        if frame.totals != totals.map(|total| total as u64) {
            return Err(format!(
                "frame {index} says its lists hold {:?} items, they hold {totals:?}",
                frame.totals
            ));
        }
        last = Some((frame.progress, frame.planner));
    }
    let (mut progress, planner) = last.ok_or("no frame")?;
    let totals = [
        samples.len(),
        decisions.len(),
        evaluations.len(),
        path.len(),
    ];
    progress.decisions = decisions;
    progress.evaluations = evaluations;
    progress.path = path;
    let position = JournalPosition {
        valid_len,
        totals: totals.map(|total| total as u64),
        inducing: inducing.clone(),
    };
    let planner = planner.with_growth(samples, inducing);
    Ok((MissionState { progress, planner }, position))
}

/// The mission state of the journal at `path`, if there is one (see [`crate::journal`]).
fn load_journal(
    path: &Path,
    fingerprint: u64,
) -> Result<Option<(MissionState, JournalPosition)>, SimError> {
    let Some((frames, valid_len)) = journal::read::<Frame>(path, fingerprint)? else {
        return Ok(None);
    };
    assemble(frames, valid_len)
        .map(Some)
        .map_err(|reason| SimError::Checkpoint {
            path: path.to_owned(),
            reason: format!("{reason}; delete it to restart the trial"),
        })
}

/// How the decisions of one [`run_mission_with`] call ended.
enum LoopEnd {
    /// The mission is over.
    Ended(MissionEnd),
    /// [`MissionOptions::stop_after_decisions`] stopped it.
    Stopped,
}

impl<'a> MissionRun<'a> {
    /// The mission restored from `checkpoint` when that file exists, else started afresh.
    fn resume_or_start(
        config: &'a ValidMission,
        planner_config: &ValidPlanner,
        world: &'a World,
        seed: u64,
        fingerprint: u64,
        checkpoint: Option<&Path>,
    ) -> Result<MissionRun<'a>, SimError> {
        let resumed = match checkpoint {
            Some(path) => load_journal(path, fingerprint)?,
            None => None,
        };
        let (state, planner_state, journal) = match resumed {
            Some((MissionState { progress, planner }, journal)) => (progress, planner, journal),
            None => (
                MissionProgress::start(config, seed),
                PlannerState::start(config, seed),
                JournalPosition::default(),
            ),
        };
        let online =
            OnlinePlanner::resume(config, planner_config, world.surroundings(), planner_state)?;
        Ok(MissionRun {
            config,
            world,
            fingerprint,
            state,
            online,
            map: crate::map::EstimationMap::new(world),
            metrics_every: metrics_every(config, world),
            path_poses: Vec::new(),
            tally: SampleTally::default(),
            journal,
        })
    }

    /// Plans, drives, records and checkpoints decision after decision, until the budget is
    /// spent, the robot is stuck, the decision cap is reached or `options` asks to stop.
    fn decide_until_end(
        &mut self,
        sensor: &Sensor,
        options: &MissionOptions<'_>,
    ) -> Result<LoopEnd, SimError> {
        let budget = self.config.sample_budget;
        let max_decisions = budget.saturating_mul(10);
        let mut decisions_this_call = 0;
        while self.online.samples().len() < budget {
            if self.online.state().decisions() >= max_decisions {
                return Ok(LoopEnd::Ended(MissionEnd::DecisionCap));
            }
            if options.stop_after_decisions == Some(decisions_this_call) {
                return Ok(LoopEnd::Stopped);
            }
            let plan = match self.online.plan(self.state.pose()) {
                Ok(plan) => plan,
                Err(SimError::Stuck { reason, .. }) => {
                    return Ok(LoopEnd::Ended(MissionEnd::Stuck {
                        decision: self.online.state().decisions(),
                        pose: self.state.position,
                        reason,
                    }));
                }
                Err(error) => return Err(error),
            };
            let samples_before = self.online.samples().len();
            let early_ends = plan.early_ends;
            self.state.drive(
                plan,
                &mut self.online,
                self.world,
                sensor,
                budget,
                &mut self.path_poses,
            )?;
            // Refit the hyperparameters, or switch to the sparse model, when due.
            self.online.update_model()?;
            let record = self.record_decision(samples_before, early_ends, max_decisions)?;
            if let Some(callback) = options.on_decision {
                callback(&record);
            }
            self.state.decisions.push(record);
            decisions_this_call += 1;
            self.checkpoint_if_due(options.checkpoint)?;
        }
        Ok(LoopEnd::Ended(MissionEnd::BudgetSpent))
    }

    /// The record of the decision just driven, scored on the map at the metric points (and at
    /// the last decision), with NaN metrics between them.
    fn record_decision(
        &mut self,
        samples_before: usize,
        early_ends: u64,
        max_decisions: usize,
    ) -> Result<DecisionRecord, SimError> {
        let decision = self.online.state().decisions();
        let n_samples = self.online.samples().len();
        let metrics_every = self.metrics_every;
        let last = n_samples >= self.config.sample_budget || decision >= max_decisions;
        let scored = last
            || metrics_every == 0
            || n_samples / metrics_every > samples_before / metrics_every;
        if scored {
            self.map.update(self.online.posterior())?;
            self.evaluate(decision - 1)?;
        }
        let mean = scored.then(|| self.map.mean());
        let mut record = record(
            self.world,
            decision - 1,
            self.online.samples(),
            &mut self.tally,
            self.state.position,
            mean,
        )?;
        record.early_ends = early_ends;
        Ok(record)
    }

    /// Scores the map at the world's evaluation points, if it has them, as the record of
    /// decision `decision` (see [`evaluation_record`]).
    fn evaluate(&mut self, decision: usize) -> Result<(), SimError> {
        if let Some(set) = self.world.evaluation_points() {
            let record = evaluation_record(
                set,
                self.online.posterior(),
                self.online.samples(),
                decision,
            )?;
            self.state.evaluations.push(record);
        }
        Ok(())
    }

    /// Writes the checkpoint every `checkpoint_every` decisions while the budget is not spent:
    /// one frame appended to its journal, with what changed since the last one.
    fn checkpoint_if_due(&mut self, path: Option<&Path>) -> Result<(), SimError> {
        let Some(path) = path else {
            return Ok(());
        };
        let decision = self.online.state().decisions();
        if !decision.is_multiple_of(self.config.checkpoint_every)
            || self.online.samples().len() >= self.config.sample_budget
        {
            return Ok(());
        }
        let planner = self.online.state();
        let [samples, decisions, evaluations, path_poses] =
            self.journal.totals.map(|total| total as usize);
        let progress = &self.state;
        let inducing = planner.inducing_points();
        let changed = self.journal.valid_len == 0 || inducing != self.journal.inducing.as_slice();
        let frame = FrameOut {
            totals: [
                planner.samples().len(),
                progress.decisions.len(),
                progress.evaluations.len(),
                progress.path.len(),
            ]
            .map(|total| total as u64),
            samples: &planner.samples()[samples..],
            decisions: &progress.decisions[decisions..],
            evaluations: &progress.evaluations[evaluations..],
            path: &progress.path[path_poses..],
            inducing: changed.then_some(inducing),
            progress: progress.head(),
            planner: planner.head(),
        };
        let valid_len = journal::append(path, self.fingerprint, self.journal.valid_len, &frame)?;
        self.journal.totals = frame.totals;
        if changed {
            self.journal.inducing = inducing.to_vec();
        }
        self.journal.valid_len = valid_len;
        Ok(())
    }

    /// The outcome of the mission that ended with `end`: the checkpoint removed, the final map,
    /// and the last decision scored even between metric points (a mission that ended early).
    fn finish(
        mut self,
        end: MissionEnd,
        seed: u64,
        checkpoint: Option<&Path>,
    ) -> Result<MissionStatus, SimError> {
        if let Some(path) = checkpoint {
            checkpoint::remove(path)?;
        }
        self.map.update(self.online.posterior())?;
        let unscored = (self.state.decisions.last()).filter(|last| last.rmse.is_nan());
        if let Some(&DecisionRecord {
            decision,
            early_ends,
            x,
            y,
            theta,
            ..
        }) = unscored
        {
            self.evaluate(decision)?;
            let position = [x, y, theta];
            let last = self.state.decisions.last_mut().expect("checked above");
            *last = record(
                self.world,
                decision,
                self.online.samples(),
                &mut self.tally,
                position,
                Some(self.map.mean()),
            )?;
            last.early_ends = early_ends;
        }
        let world = self.world;
        Ok(MissionStatus::Finished(Box::new(MissionOutcome {
            planner: self.online.planner_config().label().to_owned(),
            seed,
            decisions: self.state.decisions,
            evaluations: self.state.evaluations,
            samples: self.online.samples().to_vec(),
            path: self.state.path,
            grid: world.grid(),
            ground_truth: world.ground_truth().to_vec(),
            final_mean: self.map.into_mean(),
            end,
            dropped_samples: self.state.dropped_samples,
            distance: self.state.distance,
        })))
    }
}

/// An error naming `mission.start` unless the start lies in the world and on water.
fn check_start(config: &MissionConfig, world: &World) -> Result<(), SimError> {
    let grid = world.grid();
    for (key, value, low, high) in [
        ("mission.start.x", config.start.x, grid.x_min, grid.x_max),
        ("mission.start.y", config.start.y, grid.y_min, grid.y_max),
    ] {
        if !(low..=high).contains(&value) {
            return Err(SimError::config(
                key,
                format!("must lie in the world [{low}, {high}], got {value}"),
            ));
        }
    }
    if !world.is_observable(config.start.x, config.start.y) {
        return Err(SimError::config(
            "mission.start",
            format!(
                "({}, {}) lies on a masked cell of the field (land, or no data there)",
                config.start.x, config.start.y
            ),
        ));
    }
    Ok(())
}

/// The sample interval between metric points (0: every decision); see
/// [`MissionConfig::metrics_every`].
pub(crate) fn metrics_every(config: &MissionConfig, world: &World) -> usize {
    if config.metrics_every > 0 {
        config.metrics_every
    } else if world.grid() == world.planning_grid() {
        0
    } else {
        (config.sample_budget / 50).max(1)
    }
}

/// The mission's own progress (the planner's state is the [`OnlinePlanner`]'s).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct MissionProgress {
    /// Robot pose `[x, y, theta]`.
    position: [f64; 3],
    decisions: Vec<DecisionRecord>,
    /// The predictive scores at the evaluation points, one per metric point.
    evaluations: Vec<EvaluationRecord>,
    path: Vec<[f64; 3]>,
    sensor_rng: ChaCha8Rng,
    /// Readings that were not finite.
    dropped_samples: usize,
    /// Arc length driven.
    distance: f64,
}

/// Everything that changes during a mission (the body of a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct MissionState {
    progress: MissionProgress,
    planner: PlannerState,
}

impl MissionProgress {
    fn start(config: &MissionConfig, seed: u64) -> MissionProgress {
        let start = config.start;
        MissionProgress {
            position: [start.x, start.y, wrap_angle(start.theta)],
            decisions: Vec::new(),
            evaluations: Vec::new(),
            path: vec![[start.x, start.y, wrap_angle(start.theta)]],
            sensor_rng: stream(seed, SENSOR_STREAM),
            dropped_samples: 0,
            distance: 0.0,
        }
    }

    fn pose(&self) -> Pose2 {
        Pose2::new(self.position[0], self.position[1], self.position[2])
    }

    /// A copy without the records and the path, which a journal's frames store apart.
    fn head(&self) -> MissionProgress {
        MissionProgress {
            position: self.position,
            decisions: Vec::new(),
            evaluations: Vec::new(),
            path: Vec::new(),
            sensor_rng: self.sensor_rng.clone(),
            dropped_samples: self.dropped_samples,
            distance: self.distance,
        }
    }

    /// Drives `plan` (cut at the sample budget), measures the field at its waypoints and gives
    /// the finite readings to `online` in one batch; counts the others, the distance and the
    /// path.
    fn drive(
        &mut self,
        plan: Plan,
        online: &mut OnlinePlanner,
        world: &World,
        sensor: &Sensor,
        budget: usize,
        scratch: &mut Vec<Pose2>,
    ) -> Result<(), SimError> {
        let interval = online.primitives().library().robot().sampling_interval();
        let remaining = budget.saturating_sub(online.samples().len());
        let (sample_poses, driven) = cut_at_budget(plan, remaining, interval);
        let mut readings = Vec::with_capacity(sample_poses.len());
        for at in &sample_poses {
            let value = sensor.measure(world.field(), at.x, at.y, &mut self.sensor_rng);
            if value.is_finite() {
                readings.push(Sample {
                    x: at.x,
                    y: at.y,
                    value,
                });
            } else {
                self.dropped_samples += 1;
            }
        }
        online.observe_samples(&readings)?;
        self.distance += driven.length();
        append_path(&driven, interval, scratch, &mut self.path);
        let end = driven.end();
        self.position = [end.x, end.y, wrap_angle(end.theta)];
        Ok(())
    }
}

/// The waypoints and path of `plan` as driven with `remaining` samples left: all of it, or cut
/// after its `remaining`-th waypoint (`interval` metres apart).
pub(crate) fn cut_at_budget(
    plan: Plan,
    remaining: usize,
    interval: f64,
) -> (Vec<Pose2>, DubinsPath) {
    let mut poses = plan.waypoints;
    if poses.len() <= remaining {
        return (poses, plan.path);
    }
    poses.truncate(remaining);
    let driven = plan
        .path
        .truncate(remaining as f64 * interval)
        .unwrap_or(plan.path);
    (poses, driven)
}

/// The record of decision `decision`, with the metrics of the map `mean` on the estimation grid
/// (NaN without one). `tally` counts `samples[..tally.samples()]` already and is brought up to
/// all of them before scoring, so a metric point costs `O(new samples)`, not `O(n)`.
pub(crate) fn record(
    world: &World,
    decision: usize,
    samples: &[Sample],
    tally: &mut SampleTally,
    position: [f64; 3],
    mean: Option<&[f64]>,
) -> Result<DecisionRecord, SimError> {
    let grid = world.grid();
    let scorer = world.scorer();
    let metrics = match mean {
        None => pmcts_eval::Metrics::NAN,
        Some(mean) => {
            for sample in &samples[tally.samples().min(samples.len())..] {
                tally.add(scorer, grid.cell_of(sample.x, sample.y))?;
            }
            if samples.is_empty() {
                scorer.metrics_with_fractions(mean, 0.0, 0.0)
            } else {
                scorer.metrics_from_tally(mean, tally)
            }?
        }
    };
    Ok(DecisionRecord {
        decision,
        samples: samples.len(),
        rmse: metrics.rmse,
        mae: metrics.mae,
        hotspot_rmse: metrics.hotspot_rmse,
        hotspot_mae: metrics.hotspot_mae,
        hotspot_fraction: metrics.hotspot_fraction,
        peak_rmse: metrics.peak_rmse,
        peak_mae: metrics.peak_mae,
        peak_fraction: metrics.peak_fraction,
        early_ends: 0,
        x: position[0],
        y: position[1],
        theta: position[2],
    })
}

/// The map of `posterior` scored at the evaluation points `set` after decision `decision`: the
/// GP's mean and latent variance there ([`crate::map::posterior_map`]), the variance of a noisy
/// reading (plus the model's noise, in target units) for the predictive density, and the
/// samples' values for the MSLL's trivial model. With fewer than two samples, or samples that
/// all read the same value, the scores that need the trivial model are undefined and the
/// record holds NaN scores.
///
/// # Errors
/// [`SimError::Model`] when the map cannot be computed; [`SimError::Metrics`] for a map that is
/// not finite at a point with finite truth.
fn evaluation_record(
    set: &crate::world::EvaluationSet,
    posterior: &pmcts_gp::GridPosterior,
    samples: &[Sample],
    decision: usize,
) -> Result<EvaluationRecord, SimError> {
    let n = set.truth.len();
    let (mut mean, mut std) = (vec![0.0; n], vec![0.0; n]);
    crate::map::posterior_map(posterior, &set.points, &mut mean, Some(&mut std))?;
    let (_, scale) = posterior.output_transform();
    let noise = posterior.noise_variance() * scale * scale;
    for s in &mut std {
        *s = (*s * *s + noise).sqrt();
    }
    let targets: Vec<f64> = samples.iter().map(|sample| sample.value).collect();
    let nan = EvaluationRecord {
        decision,
        samples: samples.len(),
        rmse: f64::NAN,
        mae: f64::NAN,
        smse: f64::NAN,
        msll: f64::NAN,
        nlpd: f64::NAN,
    };
    let trivial_undefined = targets.len() < 2 || targets.iter().all(|&t| t == targets[0]);
    if trivial_undefined {
        return Ok(nan);
    }
    let metrics = pmcts_eval::PredictiveMetrics::new(&set.truth, &mean, &std, &targets)?;
    Ok(EvaluationRecord {
        rmse: metrics.rmse,
        mae: metrics.mae,
        smse: metrics.smse,
        msll: metrics.msll,
        nlpd: metrics.nlpd,
        ..nan
    })
}

/// Appends the driven path, every half sampling interval, to the mission path (without
/// repeating its start, which ends the previous path).
pub(crate) fn append_path(
    path: &DubinsPath,
    interval: f64,
    scratch: &mut Vec<Pose2>,
    out: &mut Vec<[f64; 3]>,
) {
    scratch.clear();
    if path.sample_every(0.5 * interval, scratch).is_ok() {
        out.extend(
            scratch
                .iter()
                .skip(1)
                .map(|pose| [pose.x, pose.y, wrap_angle(pose.theta)]),
        );
    }
}

/// The angle in `(-pi, pi]`.
pub(crate) fn wrap_angle(theta: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let wrapped = theta.rem_euclid(TAU);
    if wrapped > PI { wrapped - TAU } else { wrapped }
}

/// A stable fingerprint of everything that determines a mission's outcome.
fn fingerprint(config: &MissionConfig, planner: &PlannerConfig, world: &World, seed: u64) -> u64 {
    let mut hash = Fnv1a::new();
    let text = serde_json::to_string(&(config, planner)).unwrap_or_default();
    hash.write(text.as_bytes());
    hash.write(&seed.to_le_bytes());
    for grid in [world.grid(), world.planning_grid()] {
        for value in [grid.x_min, grid.x_max, grid.y_min, grid.y_max] {
            hash.write(&value.to_bits().to_le_bytes());
        }
        hash.write(&(grid.rows as u64).to_le_bytes());
        hash.write(&(grid.cols as u64).to_le_bytes());
    }
    for value in world.ground_truth() {
        hash.write(&value.to_bits().to_le_bytes());
    }
    if let Some(set) = world.evaluation_points() {
        for value in &set.points {
            hash.write(&value.to_bits().to_le_bytes());
        }
    }
    hash.finish()
}

/// Decodes `bytes` as a mission checkpoint file, as a resumed mission would (the fuzz target of
/// `cargo xtask fuzz checkpoint`). With `sealed`, the bytes are taken as the body of the only
/// frame of a journal with a valid header and checksums, so that the frame decoder behind the
/// checksums is reached.
#[doc(hidden)]
pub fn fuzz_checkpoint(bytes: &[u8], sealed: bool) -> Result<(), SimError> {
    let path = Path::new("<fuzz input>");
    let bytes = if sealed {
        journal::sealed_journal(0, bytes)
    } else {
        bytes.to_vec()
    };
    let (frames, valid_len) = journal::decode::<Frame>(&bytes, path, 0)?;
    if frames.is_empty() {
        return Ok(());
    }
    assemble(frames, valid_len)
        .map(drop)
        .map_err(|reason| SimError::Checkpoint {
            path: path.to_owned(),
            reason,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stopped_mission_is_unfinished_not_misconfigured() {
        let error = finished(MissionStatus::Stopped { decisions: 3 }).unwrap_err();
        assert!(
            matches!(error, SimError::Unfinished { decisions: 3 }),
            "{error:?}"
        );
        assert_eq!(
            error.to_string(),
            "the mission stopped after 3 decisions without finishing"
        );
    }
}
