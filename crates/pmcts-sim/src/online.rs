//! The planner as a robot's control loop uses it: samples in, "where next?" out.
//!
//! An [`OnlinePlanner`] owns the GP model and the search of one robot. Its loop is the one a
//! field robot runs, with its own vehicle or simulator in place of pmcts's world:
//!
//! 1. [`OnlinePlanner::observe`] adds the samples the robot took (points and values);
//! 2. [`OnlinePlanner::plan`] returns the primitive to drive from the robot's pose, its
//!    waypoints at the sampling interval, the root's Pareto set (each tried primitive with its
//!    mean return vector and visits) and the time the search took, under the mission's
//!    iteration budget or one set with [`OnlinePlanner::set_budget`] (optionally with a
//!    wall-time limit);
//! 3. [`OnlinePlanner::estimate`] gives the current map (mean, and standard deviation on
//!    request) on any grid.
//!
//! Between decisions, the model is refitted on the schedule of [`GpConfig`] (every
//! `refit_every` decisions, exact or sparse as `model` says; see [`crate::mission`]), and
//! [`OnlinePlanner::update_model`] applies it; `plan` does so itself when the caller has not.
//! The mission loop of [`crate::run_mission`] is this planner driven by a simulated world and
//! sensor, so the two share one code path.
//!
//! Every random choice flows from the seed (ChaCha8 streams 1, 3 and 4 of
//! `ChaCha8Rng::seed_from_u64(seed)`: search, refit restarts, inducing points); with an
//! iteration budget the same seed and samples give the same plans, bit for bit.
//!
//! ```
//! use pmcts_motion::Pose2;
//! use pmcts_sim::config::{MissionConfig, PlannerConfig};
//! use pmcts_sim::online::OnlinePlanner;
//! use pmcts_sim::GridSpec;
//!
//! let mut mission = MissionConfig::default();
//! mission.search.iterations = 100;
//! let planner = PlannerConfig::ParetoMcts { name: None, chooser: Default::default() };
//! // A 10 km x 10 km area planned on a 30 x 30 grid, no mask.
//! let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
//! let mut online = OnlinePlanner::new(&mission.validate()?, &planner.validate()?, area, None, 7)?;
//! let mut pose = Pose2::new(1_000.0, 1_000.0, 0.8);
//! for _ in 0..3 {
//!     let plan = online.plan(pose)?;
//!     // Drive `plan.path`; here the "field" is a function of the waypoints.
//!     let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
//!     let values: Vec<f64> = points.iter().map(|p| (p[0] / 2_000.0).sin() * (p[1] / 3_000.0).cos()).collect();
//!     online.observe(&points, &values)?;
//!     pose = plan.path.end();
//!     assert!(!plan.pareto_front.is_empty());
//! }
//! let map = online.estimate(GridSpec::over(60, 60, 10_000.0, 10_000.0), false)?;
//! assert_eq!(map.mean.len(), 3_600);
//! # Ok::<(), pmcts_sim::SimError>(())
//! ```

use std::time::{Duration, Instant};

use pmcts_core::search::{Budget, ChildStats};
use pmcts_gp::{
    ConditionedCovariance, ExactGp, FitOptions, GpError, GridPosterior, HyperparameterSearch,
    InducingSelection, Kernel, PriorMean, SparseGp, select_inducing_points, update_inducing_points,
};
use pmcts_motion::{DubinsPath, Pose2, Workspace};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::config::{
    GpConfig, LongRefit, Lookahead, MissionConfig, PriorMeanConfig, RefitObjective, ValidMission,
    ValidPlanner,
};
use crate::planner::{Decider, LawnmowerState, Motion};
use crate::primitives::PrimitiveTable;
use crate::problem::DecisionInputs;
use crate::record::Sample;
use crate::safety::SafeArea;
use crate::world::{GridSpec, Mask, Surroundings};

mod saved;
pub mod team;

pub use team::{Announcement, TeamSettings, TeammateHotspots};

pub(crate) const PLANNING_STREAM: u64 = 1;
pub(crate) const REFIT_STREAM: u64 = 3;
pub(crate) const INDUCING_STREAM: u64 = 4;

/// The ChaCha8 stream `stream` of `seed`.
pub(crate) fn stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// GP hyperparameters in natural units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hyperparameters {
    /// Signal variance of the kernel.
    pub signal_variance: f64,
    /// Length scale (metres).
    pub length_scale: f64,
    /// Noise variance.
    pub noise_variance: f64,
}

/// Everything of an [`OnlinePlanner`] that changes as it runs (part of a mission checkpoint):
/// restoring it with [`OnlinePlanner::resume`] gives the planner back exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlannerState {
    /// Decisions made.
    decision: usize,
    /// Every sample observed, in order.
    samples: Vec<Sample>,
    hyperparameters: Hyperparameters,
    /// The grid posterior was last rebuilt from `samples[..model_base]`.
    model_base: usize,
    /// The inducing points of the sparse model since that rebuild, `[x, y]`; empty for the
    /// exact model.
    inducing: Vec<[f64; 2]>,
    /// A decision was made since the last model update.
    update_pending: bool,
    /// A refit was due at a decision whose plan had a wall-time limit, and is still owed (see
    /// [`ModelUpdate::Deferred`]).
    refit_owed: bool,
    planning_rng: ChaCha8Rng,
    refit_rng: ChaCha8Rng,
    inducing_rng: ChaCha8Rng,
    lawnmower: Option<LawnmowerState>,
    non_finite_returns: u64,
    /// Arc length loitered since the last primitive (see [`crate::safety`]).
    loitered: f64,
    /// The robot's identity, own samples and teammates' plans, in a team ([`team`]).
    team: Option<team::TeamState>,
}

impl PlannerState {
    pub(crate) fn start(config: &MissionConfig, seed: u64) -> PlannerState {
        PlannerState {
            decision: 0,
            samples: Vec::with_capacity(config.sample_budget),
            hyperparameters: Hyperparameters {
                signal_variance: config.gp.signal_variance,
                length_scale: config.gp.length_scale,
                noise_variance: config.gp.noise_variance,
            },
            model_base: 0,
            inducing: Vec::new(),
            update_pending: false,
            refit_owed: false,
            planning_rng: stream(seed, PLANNING_STREAM),
            refit_rng: stream(seed, REFIT_STREAM),
            inducing_rng: stream(seed, INDUCING_STREAM),
            lawnmower: None,
            non_finite_returns: 0,
            loitered: 0.0,
            team: None,
        }
    }

    /// A copy without the samples and the inducing points, the parts that a mission's
    /// journal stores apart (see [`crate::journal`]).
    pub(crate) fn head(&self) -> PlannerState {
        PlannerState {
            decision: self.decision,
            samples: Vec::new(),
            hyperparameters: self.hyperparameters,
            model_base: self.model_base,
            inducing: Vec::new(),
            update_pending: self.update_pending,
            refit_owed: self.refit_owed,
            planning_rng: self.planning_rng.clone(),
            refit_rng: self.refit_rng.clone(),
            inducing_rng: self.inducing_rng.clone(),
            lawnmower: self.lawnmower,
            non_finite_returns: self.non_finite_returns,
            loitered: self.loitered,
            team: self.team.clone(),
        }
    }

    /// The [`PlannerState::head`] `self` with its samples and inducing points given back.
    pub(crate) fn with_growth(
        mut self,
        samples: Vec<Sample>,
        inducing: Vec<[f64; 2]>,
    ) -> PlannerState {
        self.samples = samples;
        self.inducing = inducing;
        self
    }

    /// Decisions made so far.
    pub fn decisions(&self) -> usize {
        self.decision
    }

    /// The samples observed so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// The current hyperparameters.
    pub fn hyperparameters(&self) -> Hyperparameters {
        self.hyperparameters
    }

    /// The inducing points `[x, y]` of the sparse model (empty while the model is exact).
    pub fn inducing_points(&self) -> &[[f64; 2]] {
        &self.inducing
    }

    /// The model was last rebuilt from the first this many samples (the later ones were
    /// streamed into it).
    pub fn model_base(&self) -> usize {
        self.model_base
    }

    /// Trajectories with a non-finite return, summed over the decisions.
    pub fn non_finite_returns(&self) -> u64 {
        self.non_finite_returns
    }
}

/// What [`OnlinePlanner::plan`] chose.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The chosen primitive's index in the robot's library (`None` for a lawnmower's sweep
    /// path, a loiter and an escape).
    pub primitive: Option<usize>,
    /// What kind of motion the path is: a primitive, a lawnmower's sweep or detour, or, when
    /// no primitive was admissible from the pose, a loiter arc or an escape path (see
    /// [`crate::safety`]).
    pub motion: Motion,
    /// The path to drive, from the pose given to `plan`.
    pub path: DubinsPath,
    /// Where the robot samples along it: every sampling interval of arc length.
    pub waypoints: Vec<Pose2>,
    /// The root's children the search tried: primitive index, visits and mean return vector
    /// (raw; `[variance reduction, hotspot value]` for Pareto MCTS).
    pub root: Vec<ChildStats<usize>>,
    /// Indices into `root` of the root's Pareto set.
    pub pareto_front: Vec<usize>,
    /// Search iterations run.
    pub iterations: u64,
    /// Trajectories whose return was not finite.
    pub non_finite_returns: u64,
    /// Trajectories of the search that ended early, at a pose with no admissible primitive
    /// before the horizon.
    pub early_ends: u64,
    /// What became of a model update due before this decision.
    pub model_update: ModelUpdate,
    /// Wall time of the decision (model update, if applied, included).
    pub elapsed: Duration,
}

/// What [`OnlinePlanner::plan`] did with a model update (refit, or switch to the sparse model)
/// due before its search.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ModelUpdate {
    /// None was due: the model is the one of the last sample.
    NotDue,
    /// It was applied before the search.
    Applied,
    /// The hyperparameter search failed from every start (the message says why); the model
    /// was rebuilt with the previous hyperparameters, as the schedule asked.
    RefitFailed(String),
    /// The plan has a wall-time limit, which a refit (unbounded in time) must not eat into:
    /// the update stays due, and [`OnlinePlanner::update_model`], called between decisions
    /// (while the robot drives), applies it.
    Deferred,
    /// It failed; this plan and the next ones use the previous model, which stays in use
    /// until a later refit succeeds. The message says why.
    Failed(String),
}

/// A map of the current estimate (see [`OnlinePlanner::estimate`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// The grid.
    pub grid: GridSpec,
    /// Posterior mean per cell, row-major.
    pub mean: Vec<f64>,
    /// Posterior (latent) standard deviation per cell, when asked for.
    pub std_dev: Option<Vec<f64>>,
}

/// The planner of one robot: its GP model, its search and its samples. See the
/// [module docs](self). It keeps its own copy of the mask's cells ([`SafeArea`]), so it
/// borrows nothing.
#[derive(Debug)]
pub struct OnlinePlanner {
    config: ValidMission,
    planning: GridSpec,
    area: SafeArea,
    table: PrimitiveTable,
    planner: Decider,
    state: PlannerState,
    model: Model,
    grid_points: Vec<f64>,
    mean: Vec<f64>,
    std_dev: Vec<f64>,
    /// Scratch of a team's robot: the held plans' cells, and the covariance given them.
    held_cells: Vec<usize>,
    planned: ConditionedCovariance,
}

impl OnlinePlanner {
    /// A planner for `planner` with the robot, GP and search of `mission`, over the workspace
    /// spanned by the planning grid `area` (variance reduction is scored on its cells), keeping
    /// off the points `mask` forbids, with every random choice drawn from `seed`.
    ///
    /// Both configurations are validated ones ([`MissionConfig::validate`],
    /// [`crate::config::PlannerConfig::validate`]).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for an area of fewer than 2 x 2 cells (key `area`), a mask
    /// that allows no cell (key `mask`), or primitives the motion model rejects
    /// (`mission.robot`); [`SimError::Model`] if the prior cannot be built.
    pub fn new(
        mission: &ValidMission,
        planner: &ValidPlanner,
        area: GridSpec,
        mask: Option<&dyn Mask>,
        seed: u64,
    ) -> Result<OnlinePlanner, SimError> {
        OnlinePlanner::build(
            mission,
            planner,
            area,
            mask,
            PlannerState::start(mission, seed),
        )
    }

    /// A planner over `surroundings` (a simulated world's planning grid and mask), started
    /// afresh from `seed`.
    ///
    /// # Errors
    /// As [`OnlinePlanner::new`].
    pub fn in_surroundings(
        mission: &ValidMission,
        planner: &ValidPlanner,
        surroundings: Surroundings<'_>,
        seed: u64,
    ) -> Result<OnlinePlanner, SimError> {
        OnlinePlanner::resume(
            mission,
            planner,
            surroundings,
            PlannerState::start(mission, seed),
        )
    }

    /// A planner over `surroundings` restored from `state` (taken with
    /// [`OnlinePlanner::state`] from a planner of the same mission and planner configuration):
    /// the model is rebuilt exactly as it was.
    ///
    /// # Errors
    /// As [`OnlinePlanner::new`].
    pub fn resume(
        mission: &ValidMission,
        planner: &ValidPlanner,
        surroundings: Surroundings<'_>,
        state: PlannerState,
    ) -> Result<OnlinePlanner, SimError> {
        OnlinePlanner::build(
            mission,
            planner,
            surroundings.planning,
            surroundings.mask,
            state,
        )
    }

    fn build(
        mission: &ValidMission,
        planner_config: &ValidPlanner,
        area: GridSpec,
        mask: Option<&dyn Mask>,
        state: PlannerState,
    ) -> Result<OnlinePlanner, SimError> {
        if area.rows < 2 || area.cols < 2 {
            return Err(SimError::config(
                "area",
                format!(
                    "must have at least 2 x 2 cells, got {} x {}",
                    area.rows, area.cols
                ),
            ));
        }
        let workspace = Workspace::new(area.x_min, area.x_max, area.y_min, area.y_max)
            .map_err(|error| SimError::config("area", error.to_string()))?;
        let table = PrimitiveTable::new(mission)?;
        let mut safe_area = SafeArea::new(&table, workspace, mask)?;
        safe_area.set_lookahead(mission.robot.lookahead == Lookahead::Always);
        let mut planner = Decider::new(planner_config, mission, area)?;
        if let Some(lawnmower) = state.lawnmower {
            planner.set_lawnmower_state(lawnmower);
        }
        let grid_points = area.centres();
        let model = Model::restore(&mission.gp, &state, &grid_points)?;
        let cells = area.len();
        Ok(OnlinePlanner {
            config: mission.clone(),
            planning: area,
            area: safe_area,
            table,
            planner,
            state,
            model,
            grid_points,
            mean: vec![0.0; cells],
            std_dev: vec![0.0; cells],
            held_cells: Vec::new(),
            planned: ConditionedCovariance::default(),
        })
    }

    /// Adds samples: `points[i]` (`[x, y]`, metres) measured `values[i]`. They update the
    /// model at once, in one call for the whole batch (rank-one updates, no refit; bit for bit
    /// the model of adding them one at a time, and cheaper per sample for the sparse model:
    /// [`pmcts_gp::GridPosterior::observe_points`]).
    ///
    /// All or nothing: when any sample is rejected, or the model cannot take the batch, no
    /// sample of it is added and the model is the one from before the call.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `observe`) for mismatched lengths, a non-finite point
    /// or value, a point outside the area, or values so large that the model's mean overflows;
    /// [`SimError::Model`] if the update fails (the model stays as it was).
    pub fn observe(&mut self, points: &[[f64; 2]], values: &[f64]) -> Result<(), SimError> {
        self.check_samples(points, values)?;
        let (before, base) = (self.state.samples.len(), self.state.model_base);
        let samples: Vec<Sample> = points
            .iter()
            .zip(values)
            .map(|(point, &value)| Sample {
                x: point[0],
                y: point[1],
                value,
            })
            .collect();
        if let Err(error) = self.observe_samples(&samples) {
            self.roll_back(before, base)?;
            return Err(error);
        }
        self.model.posterior.means(&mut self.mean);
        if let Some(cell) = self.mean.iter().position(|m| !m.is_finite()) {
            self.roll_back(before, base)?;
            return Err(SimError::config(
                "observe",
                format!(
                    "values this large make the model's mean overflow (cell {cell}); nothing \
                     was added"
                ),
            ));
        }
        Ok(())
    }

    /// An error naming the first sample that is not finite or not in the area.
    fn check_samples(&self, points: &[[f64; 2]], values: &[f64]) -> Result<(), SimError> {
        if points.len() != values.len() {
            return Err(SimError::config(
                "observe",
                format!(
                    "needs one value per point, got {} points and {} values",
                    points.len(),
                    values.len()
                ),
            ));
        }
        let workspace = self.area.workspace();
        for (index, (p, v)) in points.iter().zip(values).enumerate() {
            let place = if !(p[0].is_finite() && p[1].is_finite() && v.is_finite()) {
                "is not finite"
            } else if !workspace.contains(p[0], p[1]) {
                "lies outside the area"
            } else {
                continue;
            };
            let area = &self.planning;
            return Err(SimError::config(
                "observe",
                format!(
                    "sample {index}, ({}, {}) = {}, {place} (the area is [{}, {}] x [{}, {}]); \
                     nothing was added",
                    p[0], p[1], v, area.x_min, area.x_max, area.y_min, area.y_max
                ),
            ));
        }
        Ok(())
    }

    /// Forgets the samples from `len` on and rebuilds the model the state describes: exactly
    /// the one before they were observed.
    fn roll_back(&mut self, len: usize, model_base: usize) -> Result<(), SimError> {
        self.state.samples.truncate(len);
        self.state.model_base = model_base.min(len);
        self.model = Model::restore(&self.config.gp, &self.state, &self.grid_points)?;
        Ok(())
    }

    /// Adds a batch of samples (finite by construction of the caller) in one model update;
    /// on error neither the model nor the samples change.
    pub(crate) fn observe_samples(&mut self, samples: &[Sample]) -> Result<(), SimError> {
        if self.restandardise_due() {
            let mut all = self.state.samples.clone();
            all.extend_from_slice(samples);
            self.model = Model::rebuild(
                &self.config.gp,
                self.state.hyperparameters,
                &all,
                &self.state.inducing,
                &self.grid_points,
            )?;
            self.state.model_base = all.len();
            self.state.samples = all;
        } else {
            self.model.observe(samples)?;
            self.state.samples.extend_from_slice(samples);
        }
        self.count_own_samples(samples.len());
        Ok(())
    }

    /// Whether new samples rebuild the model instead of conditioning it. With
    /// `normalize_output` the standardisation (the samples' mean and standard deviation) is
    /// fixed when the model is built, and the hyperparameters refer to standardised values; a
    /// model built from fewer than `refit_min_samples` samples (from none, at the start) would
    /// apply them to raw values until the first refit. Such a model is rebuilt on every
    /// observation instead (`O(n^3)` for `n < refit_min_samples`), so that its map and its
    /// standard deviations are in the field's units from the first sample on.
    fn restandardise_due(&self) -> bool {
        let gp = &self.config.gp;
        gp.normalize_output
            && self.state.inducing.is_empty()
            && self.state.model_base < gp.refit_min_samples.max(2)
    }

    /// Sets the search budget of the next plans (see [`Decider::set_budget`]).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for zero iterations or a zero time limit.
    pub fn set_budget(&mut self, budget: Budget) -> Result<(), SimError> {
        self.planner.set_budget(budget)
    }

    /// Refits the model if a refit is due after the last decision (and switches to the sparse
    /// model once the samples call for it); a no-op when already done since that decision.
    /// [`OnlinePlanner::plan`] calls it first unless its budget has a wall-time limit; call it
    /// yourself between decisions to keep refits out of a deadline-bound plan, or to see the
    /// refitted model before the next plan (as the mission loop does before scoring its map).
    ///
    /// # Errors
    /// [`SimError::Model`] if the rebuilt model cannot be factorised. The previous model then
    /// stays in use (and the hyperparameters, inducing points and random streams with it): the
    /// next plan works, and the next due refit tries again.
    ///
    /// Returns what it did: [`ModelUpdate::NotDue`], [`ModelUpdate::Applied`] or
    /// [`ModelUpdate::RefitFailed`].
    pub fn update_model(&mut self) -> Result<ModelUpdate, SimError> {
        if !self.state.update_pending {
            return Ok(ModelUpdate::NotDue);
        }
        let refit_due = self.refit_due();
        let switch_due = self.switch_due();
        // Settled whatever happens: a failed update is not retried before the next due one.
        self.state.update_pending = false;
        self.state.refit_owed = false;
        if !(refit_due || switch_due) {
            return Ok(ModelUpdate::NotDue);
        }
        let gp = &self.config.gp;
        let state = &self.state;
        let n = state.samples.len();
        // Built aside and committed only when all of it succeeded.
        let mut refit_rng = state.refit_rng.clone();
        let mut inducing_rng = state.inducing_rng.clone();
        let (hyperparameters, outcome, inducing) = if gp.long_refit == LongRefit::Warm {
            warm_update(gp, state, refit_due, &mut refit_rng, &mut inducing_rng)?
        } else {
            let (hyperparameters, outcome) = if refit_due {
                short_refit(gp, state.hyperparameters, &state.samples, &mut refit_rng)?
            } else {
                (state.hyperparameters, ModelUpdate::Applied)
            };
            let inducing = if gp.is_sparse_at(n) {
                inducing_points(gp, hyperparameters, &state.samples, &mut inducing_rng)?
            } else {
                Vec::new()
            };
            (hyperparameters, outcome, inducing)
        };
        let model = Model::rebuild(
            gp,
            hyperparameters,
            &state.samples,
            &inducing,
            &self.grid_points,
        )?;
        let state = &mut self.state;
        state.hyperparameters = hyperparameters;
        state.model_base = n;
        state.inducing = inducing;
        state.refit_rng = refit_rng;
        state.inducing_rng = inducing_rng;
        self.model = model;
        Ok(outcome)
    }

    /// Whether the schedule of [`GpConfig`] calls for a refit after the last decision.
    fn refit_due(&self) -> bool {
        let gp = &self.config.gp;
        let state = &self.state;
        let n = state.samples.len();
        gp.refit_every > 0
            && (state.refit_owed || state.decision.is_multiple_of(gp.refit_every))
            && n >= gp.refit_min_samples.max(2)
            && (n <= gp.refit_max_samples || n as f64 >= gp.refit_growth * state.model_base as f64)
    }

    /// Whether the samples call for the switch to the sparse model.
    fn switch_due(&self) -> bool {
        self.config.gp.is_sparse_at(self.state.samples.len()) && self.state.inducing.is_empty()
    }

    /// Applies a due model update before a plan, or defers it when the plan is deadline-bound.
    fn update_before_plan(&mut self) -> ModelUpdate {
        if !self.state.update_pending {
            return ModelUpdate::NotDue;
        }
        let deadline = self.planner.budget().is_some_and(|b| b.max_time.is_some());
        if deadline {
            if self.refit_due() {
                self.state.refit_owed = true;
                return ModelUpdate::Deferred;
            }
            if self.switch_due() {
                return ModelUpdate::Deferred;
            }
        }
        self.update_model()
            .unwrap_or_else(|error| ModelUpdate::Failed(error.to_string()))
    }

    /// Chooses the primitive to drive from `pose` (after any due model update: see
    /// [`Plan::model_update`]).
    ///
    /// The path never leaves the area or, with a mask, water ([`crate::safety`]); when no
    /// primitive is admissible the plan is a loiter arc or an escape path ([`Plan::motion`]).
    ///
    /// **Deadlines.** With a wall-time limit ([`OnlinePlanner::set_budget`]) the limit counts
    /// from the call, and the search checks it before every iteration, so the call returns
    /// within the limit plus one search iteration and the choice's bookkeeping (measured in
    /// `docs/reliability.md`). A due refit is not run inside it but deferred to
    /// [`OnlinePlanner::update_model`].
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `pose`) for a non-finite pose, one outside the area or
    /// one on a masked cell, before anything changes; [`SimError::Stuck`] when no motion from
    /// `pose` stays on water (nothing changes either: the robot may be moved and `plan` called
    /// again). A failed model update is not an error of the plan: see [`ModelUpdate::Failed`].
    pub fn plan(&mut self, pose: Pose2) -> Result<Plan, SimError> {
        let started = Instant::now();
        self.check_pose(pose)?;
        let model_update = self.update_before_plan();
        self.model.posterior.means(&mut self.mean);
        let planned = self.condition_on_held_plans()?;
        let inputs = DecisionInputs {
            table: &self.table,
            planning: self.planning,
            area: &self.area,
            loitered: self.state.loitered,
            posterior: &self.model.posterior,
            mean: &self.mean,
            std_dev: &self.std_dev,
            planned: planned.then_some(&self.planned),
            samples_taken: self.own_samples(),
            sample_budget: self.config.sample_budget,
            decision: self.state.decision,
            started,
        };
        let rng_before = self.state.planning_rng.clone();
        let choice = match self
            .planner
            .decide(&inputs, pose, &mut self.state.planning_rng)
        {
            Ok(choice) => choice,
            Err(error) => {
                // A plan that fails changes nothing: the next one draws the same numbers.
                self.state.planning_rng = rng_before;
                return Err(error);
            }
        };
        self.state.lawnmower = self.planner.lawnmower_state();
        self.state.loitered = if choice.motion == Motion::Loiter {
            self.state.loitered + choice.path.length()
        } else {
            0.0
        };
        self.state.decision += 1;
        self.state.update_pending = true;
        self.state.non_finite_returns += choice.non_finite_returns;
        let mut waypoints = Vec::new();
        self.table
            .library()
            .robot()
            .sample_along(&choice.path, &mut waypoints);
        Ok(Plan {
            primitive: choice.primitive,
            motion: choice.motion,
            path: choice.path,
            waypoints,
            root: choice.root,
            pareto_front: choice.pareto_front,
            iterations: choice.iterations,
            non_finite_returns: choice.non_finite_returns,
            early_ends: choice.early_ends,
            model_update,
            elapsed: started.elapsed(),
        })
    }

    /// The standard deviations the search sees, into `self.std_dev`: the model's, or for a
    /// team's robot holding teammates' plans, the ones given those plans too (with the
    /// covariance in `self.planned`, and the means discounted if the settings say so: see
    /// [`team`]). Returns whether plans are held.
    fn condition_on_held_plans(&mut self) -> Result<bool, SimError> {
        let mut cells = std::mem::take(&mut self.held_cells);
        self.held_cells(&mut cells);
        self.held_cells = cells;
        self.keep_apart();
        let posterior = &self.model.posterior;
        posterior.std_devs(&mut self.std_dev);
        if self.held_cells.is_empty() {
            return Ok(false);
        }
        posterior.condition_covariance(
            &self.held_cells,
            posterior.noise_variance(),
            &mut self.planned,
        )?;
        if self.discounts_hotspots() {
            let lowest = self.mean.iter().copied().fold(f64::INFINITY, f64::min);
            for (cell, mean) in self.mean.iter_mut().enumerate() {
                let (before, after) = (self.std_dev[cell], self.planned.variance(cell).sqrt());
                let kept = if before > 0.0 {
                    (after / before).min(1.0)
                } else {
                    1.0
                };
                *mean = lowest + kept * (*mean - lowest);
            }
        }
        self.planned.std_devs(&mut self.std_dev);
        Ok(true)
    }

    /// An error naming `pose` unless it is finite, in the area and, with a mask, allowed.
    fn check_pose(&self, pose: Pose2) -> Result<(), SimError> {
        let area = &self.planning;
        let place = if !pose.is_finite() {
            "is not finite"
        } else if !self.area.workspace().contains(pose.x, pose.y) {
            "lies outside the area"
        } else if !self.area.allows(pose.x, pose.y) {
            "lies on a masked cell"
        } else {
            return Ok(());
        };
        Err(SimError::config(
            "pose",
            format!(
                "({}, {}, {}) {place} (the area is [{}, {}] x [{}, {}])",
                pose.x, pose.y, pose.theta, area.x_min, area.x_max, area.y_min, area.y_max
            ),
        ))
    }

    /// Where the robot may drive, and how it is checked.
    pub fn safe_area(&self) -> &SafeArea {
        &self.area
    }

    /// The current estimate on `grid`: the posterior mean, and the latent standard deviation
    /// with `with_std_dev`, at every cell centre (`O(n)` or `O(M)` per cell for the mean,
    /// `O(n^2)` or `O(M^2)` for the deviation; see [`crate::map`]).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `grid`) for an empty grid; [`SimError::Model`] on a
    /// failed prediction.
    pub fn estimate(&self, grid: GridSpec, with_std_dev: bool) -> Result<Estimate, SimError> {
        grid.check_cells("grid")?;
        let mut mean = vec![0.0; grid.len()];
        let mut std_dev = with_std_dev.then(|| vec![0.0; grid.len()]);
        if grid == self.planning {
            // The planning posterior's own numbers, which the planner sees.
            self.model.posterior.means(&mut mean);
            if let Some(std_dev) = &mut std_dev {
                self.model.posterior.std_devs(std_dev);
            }
        } else {
            crate::map::posterior_map(
                &self.model.posterior,
                &grid.centres(),
                &mut mean,
                std_dev.as_deref_mut(),
            )?;
        }
        Ok(Estimate {
            grid,
            mean,
            std_dev,
        })
    }

    /// The model's prediction at arbitrary `points` (`[x, y]`, metres; outside the area too):
    /// the posterior mean, and with `with_std_dev` the latent standard deviation, or with
    /// `include_noise` as well that of a noisy reading (the model's noise variance added), as
    /// predictive scores such as NLPD use it. `O(n)` or `O(M)` per point for the mean,
    /// `O(n^2)` or `O(M^2)` for the deviation, like [`OnlinePlanner::estimate`].
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `points`) for a point that is not finite;
    /// [`SimError::Model`] on a failed prediction.
    pub fn predict(
        &self,
        points: &[[f64; 2]],
        with_std_dev: bool,
        include_noise: bool,
    ) -> Result<(Vec<f64>, Option<Vec<f64>>), SimError> {
        if let Some(index) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(SimError::config(
                "points",
                format!("point {index}, {:?}, is not finite", points[index]),
            ));
        }
        let flat: Vec<f64> = points.iter().flatten().copied().collect();
        let mut mean = vec![0.0; points.len()];
        let mut std_dev = (with_std_dev || include_noise).then(|| vec![0.0; points.len()]);
        crate::map::posterior_map(
            &self.model.posterior,
            &flat,
            &mut mean,
            std_dev.as_deref_mut(),
        )?;
        if include_noise && let Some(std_dev) = &mut std_dev {
            let (_, scale) = self.model.posterior.output_transform();
            let noise = self.model.posterior.noise_variance() * scale * scale;
            for s in std_dev.iter_mut() {
                *s = (*s * *s + noise).sqrt();
            }
        }
        Ok((mean, std_dev))
    }

    /// The mission configuration the planner was built with.
    pub fn mission(&self) -> &ValidMission {
        &self.config
    }

    /// The planner configuration it was built with.
    pub fn planner_config(&self) -> &ValidPlanner {
        self.planner.config()
    }

    /// The planning grid.
    pub fn planning_grid(&self) -> GridSpec {
        self.planning
    }

    /// The samples observed so far.
    pub fn samples(&self) -> &[Sample] {
        &self.state.samples
    }

    /// The planner's state, to checkpoint it ([`OnlinePlanner::resume`]).
    pub fn state(&self) -> &PlannerState {
        &self.state
    }

    /// The GP posterior over the planning grid.
    pub fn posterior(&self) -> &GridPosterior {
        &self.model.posterior
    }

    /// The robot's motion primitives.
    pub fn primitives(&self) -> &PrimitiveTable {
        &self.table
    }
}

/// The GP posterior over the planning grid, kept current sample by sample.
#[derive(Debug)]
struct Model {
    posterior: GridPosterior,
}

fn fit_options(config: &GpConfig) -> FitOptions {
    FitOptions {
        normalize_output: config.normalize_output,
        prior_mean: match config.prior_mean {
            PriorMeanConfig::SampleMean => PriorMean::SampleMean,
            PriorMeanConfig::Zero if config.normalize_output => PriorMean::SampleMean,
            PriorMeanConfig::Zero => PriorMean::Zero,
            PriorMeanConfig::Constant(value) => PriorMean::Constant(value),
        },
        ..FitOptions::default()
    }
}

fn kernel(config: &GpConfig, hyperparameters: Hyperparameters) -> Result<Kernel, SimError> {
    Ok(Kernel::isotropic(
        config.kernel,
        hyperparameters.signal_variance,
        hyperparameters.length_scale,
    )?)
}

fn inputs_and_targets(samples: &[Sample]) -> (Vec<f64>, Vec<f64>) {
    let inputs = samples.iter().flat_map(|s| [s.x, s.y]).collect();
    let targets = samples.iter().map(|s| s.value).collect();
    (inputs, targets)
}

/// The exact GP of `config` (kernel, prior mean, standardisation) with fixed
/// `hyperparameters`, fitted to `samples`: the model a mission keeps below the sparse
/// threshold, for scoring a set of samples outside a mission (e.g. under hyperparameters
/// common to several planners).
///
/// # Errors
/// [`SimError::Model`] if a hyperparameter is invalid or the factorisation fails.
pub fn exact_gp(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    samples: &[Sample],
) -> Result<ExactGp, SimError> {
    let (inputs, targets) = inputs_and_targets(samples);
    Ok(ExactGp::fit(
        kernel(config, hyperparameters)?,
        hyperparameters.noise_variance,
        &inputs,
        2,
        &targets,
        fit_options(config),
    )?)
}

/// `gp.inducing_points` inducing points chosen by k-means++ (in the kernel's scaled
/// coordinates) among the samples' positions.
fn inducing_points(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<Vec<[f64; 2]>, SimError> {
    let (inputs, _) = inputs_and_targets(samples);
    let chosen = select_inducing_points(
        &kernel(config, hyperparameters)?,
        &inputs,
        2,
        config.inducing_points,
        InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
        rng,
    )?;
    Ok(chosen.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
}

/// [`refit`] as a model update sees it: the new hyperparameters and
/// [`ModelUpdate::Applied`], or the current ones and [`ModelUpdate::RefitFailed`].
fn short_refit(
    config: &GpConfig,
    current: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<(Hyperparameters, ModelUpdate), SimError> {
    Ok(match refit(config, current, samples, rng)? {
        Ok(hyperparameters) => (hyperparameters, ModelUpdate::Applied),
        Err(reason) => (current, ModelUpdate::RefitFailed(reason)),
    })
}

/// A model update under [`LongRefit::Warm`]: the hyperparameters (refitted when `refit_due`:
/// by [`refit`] up to `refit_max_samples` samples, from the current values alone past them, on
/// the objective of [`GpConfig::long_refit_objective`])
/// and the inducing points of a sparse model (k-means++ at the switch to it, then the current
/// ones, moved by `pmcts_gp::update_inducing_points` at a refit).
fn warm_update(
    config: &GpConfig,
    state: &PlannerState,
    refit_due: bool,
    refit_rng: &mut ChaCha8Rng,
    inducing_rng: &mut ChaCha8Rng,
) -> Result<(Hyperparameters, ModelUpdate, Vec<[f64; 2]>), SimError> {
    let current = state.hyperparameters;
    let samples = &state.samples;
    let long = samples.len() > config.refit_max_samples;
    if !config.is_sparse_at(samples.len()) {
        let (hyperparameters, outcome) = match (refit_due, long) {
            (false, _) => (current, ModelUpdate::Applied),
            (true, false) => short_refit(config, current, samples, refit_rng)?,
            (true, true) => subset_warm_fit(config, current, samples, refit_rng)?,
        };
        return Ok((hyperparameters, outcome, Vec::new()));
    }
    let switch = state.inducing.is_empty();
    let (hyperparameters, outcome) = match (refit_due, long) {
        (false, _) => (current, ModelUpdate::Applied),
        (true, false) => short_refit(config, current, samples, refit_rng)?,
        (true, true) if switch => (current, ModelUpdate::Applied),
        (true, true) => match config.long_refit_objective {
            RefitObjective::Subset => subset_warm_fit(config, current, samples, refit_rng)?,
            RefitObjective::Bound => {
                let mut gp = sparse_gp(config, current, samples, &state.inducing)?;
                warm_fit(config, &mut gp, refit_rng)
            }
        },
    };
    if switch {
        // The first sparse model: k-means++ with the hyperparameters the exact model had
        // (refitted on its samples when due); the bound is fitted from the next refit on.
        let inducing = inducing_points(config, hyperparameters, samples, inducing_rng)?;
        return Ok((hyperparameters, outcome, inducing));
    }
    if !refit_due {
        return Ok((hyperparameters, outcome, state.inducing.clone()));
    }
    let flat: Vec<f64> = state.inducing.iter().flatten().copied().collect();
    let since: Vec<f64> = samples[state.model_base.min(samples.len())..]
        .iter()
        .flat_map(|s| [s.x, s.y])
        .collect();
    let max_moves = (config.inducing_moves * state.inducing.len() as f64).ceil() as usize;
    let update = update_inducing_points(
        &kernel(config, hyperparameters)?,
        &flat,
        &since,
        2,
        max_moves,
        hyperparameters.noise_variance,
        &fit_options(config),
    )?;
    let inducing = update
        .points
        .chunks_exact(2)
        .map(|p| [p[0], p[1]])
        .collect();
    Ok((hyperparameters, outcome, inducing))
}

/// [`warm_fit`] of the exact likelihood on `refit_max_samples` of `samples`, evenly spaced,
/// from the `current` values.
fn subset_warm_fit(
    config: &GpConfig,
    current: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<(Hyperparameters, ModelUpdate), SimError> {
    let subset = evenly_spaced(samples, config.refit_max_samples);
    Ok(warm_fit(
        config,
        &mut exact_gp(config, current, &subset)?,
        rng,
    ))
}

/// The hyperparameter search of `config` from `gp`'s current values alone (no random restarts,
/// at most `long_refit_iterations` iterations):
/// the fitted hyperparameters and [`ModelUpdate::Applied`], or the values before the search
/// and [`ModelUpdate::RefitFailed`] when it fails.
fn warm_fit<G: FittedModel>(
    config: &GpConfig,
    gp: &mut G,
    rng: &mut ChaCha8Rng,
) -> (Hyperparameters, ModelUpdate) {
    let before = gp.hyperparameters();
    // The stopping rules of scipy's L-BFGS-B (factr = 1e7, pgtol = 1e-5), which GPflow's and
    // scikit-learn's fits use, rather than pmcts-gp's stricter defaults: from a warm start the
    // search stops once the objective stops moving instead of running to its iteration cap
    // (each evaluation of the sparse bound costs `O(n M^2)`).
    let search = HyperparameterSearch {
        relative_tolerance: 2.2e-9,
        gradient_tolerance: 1e-5,
        max_iterations: config.long_refit_iterations,
        ..search(config, 0)
    };
    match gp.fit(rng, &search) {
        Ok(()) => (gp.hyperparameters(), ModelUpdate::Applied),
        Err(error) => (
            before,
            ModelUpdate::RefitFailed(format!("the hyperparameter search failed: {error}")),
        ),
    }
}

/// A GP whose hyperparameters a refit fits, in natural units.
trait FittedModel {
    fn hyperparameters(&self) -> Hyperparameters;
    fn fit(&mut self, rng: &mut ChaCha8Rng, search: &HyperparameterSearch) -> Result<(), GpError>;
}

macro_rules! fitted_model {
    ($model:ty) => {
        impl FittedModel for $model {
            fn hyperparameters(&self) -> Hyperparameters {
                Hyperparameters {
                    signal_variance: self.kernel().signal_variance(),
                    length_scale: self.kernel().length_scales()[0],
                    noise_variance: self.noise_variance(),
                }
            }
            fn fit(
                &mut self,
                rng: &mut ChaCha8Rng,
                search: &HyperparameterSearch,
            ) -> Result<(), GpError> {
                self.fit_hyperparameters(rng, search).map(|_| ())
            }
        }
    };
}

fitted_model!(ExactGp);
fitted_model!(SparseGp);

/// The search of a refit: `config`'s bounds and iteration cap, `restarts` random restarts.
fn search(config: &GpConfig, restarts: usize) -> HyperparameterSearch {
    HyperparameterSearch {
        restarts,
        signal_variance_bounds: (
            config.signal_variance_bounds[0],
            config.signal_variance_bounds[1],
        ),
        length_scale_bounds: (config.length_scale_bounds[0], config.length_scale_bounds[1]),
        noise_variance_bounds: (
            config.noise_variance_bounds[0],
            config.noise_variance_bounds[1],
        ),
        max_iterations: config.refit_max_iterations,
        ..HyperparameterSearch::default()
    }
}

/// The sparse GP of `config` with fixed `hyperparameters` over all `samples` and the
/// inducing points `inducing`.
fn sparse_gp(
    config: &GpConfig,
    hyperparameters: Hyperparameters,
    samples: &[Sample],
    inducing: &[[f64; 2]],
) -> Result<SparseGp, SimError> {
    let (inputs, targets) = inputs_and_targets(samples);
    let inducing: Vec<f64> = inducing.iter().flatten().copied().collect();
    Ok(SparseGp::with_inducing(
        kernel(config, hyperparameters)?,
        hyperparameters.noise_variance,
        &inputs,
        2,
        &targets,
        &inducing,
        fit_options(config),
    )?)
}

/// At most `limit` of `samples`, evenly spaced (all of them when there are no more).
fn evenly_spaced(samples: &[Sample], limit: usize) -> Vec<Sample> {
    let n = samples.len();
    if n <= limit {
        return samples.to_vec();
    }
    (0..limit).map(|i| samples[i * n / limit]).collect()
}

impl Model {
    /// The posterior of the GP fitted to `samples` with `hyperparameters`; the one way a model
    /// is built, so that a resumed mission rebuilds exactly what the original run had.
    /// The exact model when `inducing` is empty, else the sparse one on those points.
    fn rebuild(
        config: &GpConfig,
        hyperparameters: Hyperparameters,
        samples: &[Sample],
        inducing: &[[f64; 2]],
        grid_points: &[f64],
    ) -> Result<Model, SimError> {
        let posterior = if inducing.is_empty() {
            GridPosterior::new(&exact_gp(config, hyperparameters, samples)?, grid_points)?
        } else {
            let gp = sparse_gp(config, hyperparameters, samples, inducing)?;
            GridPosterior::from_sparse(&gp, grid_points)?
        };
        Ok(Model { posterior })
    }

    /// The model `state` describes: rebuilt from its first `model_base` samples, then one
    /// rank-one update per later sample, which gives the numbers of the planner that
    /// observed them, bit for bit (a batch of samples gives the bits of its samples one by
    /// one, so it does not matter how the planner's batches fell).
    fn restore(
        config: &GpConfig,
        state: &PlannerState,
        grid_points: &[f64],
    ) -> Result<Model, SimError> {
        let mut model = Model::rebuild(
            config,
            state.hyperparameters,
            &state.samples[..state.model_base],
            &state.inducing,
            grid_points,
        )?;
        for sample in &state.samples[state.model_base..] {
            model.observe(core::slice::from_ref(sample))?;
        }
        Ok(model)
    }

    /// Conditions the posterior on `samples` in one call: all or nothing.
    fn observe(&mut self, samples: &[Sample]) -> Result<(), SimError> {
        let points: Vec<f64> = samples.iter().flat_map(|s| [s.x, s.y]).collect();
        let values: Vec<f64> = samples.iter().map(|s| s.value).collect();
        Ok(self.posterior.observe_points(&points, &values)?)
    }
}

/// Maximum-likelihood hyperparameters from `current` and `config.refit_restarts` seeded
/// restarts within `config`'s bounds, on at most `refit_max_samples` of the samples (evenly
/// spaced): a mission's refit. The inner `Err` is the search's message when every start fails
/// (a mission then keeps `current`).
///
/// # Errors
/// [`SimError::Model`] if the model at `current` cannot be built.
pub fn refit(
    config: &GpConfig,
    current: Hyperparameters,
    samples: &[Sample],
    rng: &mut ChaCha8Rng,
) -> Result<Result<Hyperparameters, String>, SimError> {
    let mut gp = if samples.len() <= config.refit_max_samples {
        exact_gp(config, current, samples)?
    } else {
        exact_gp(
            config,
            current,
            &evenly_spaced(samples, config.refit_max_samples),
        )?
    };
    Ok(
        match gp.fit_hyperparameters(rng, &search(config, config.refit_restarts)) {
            Ok(_) => Ok(gp.hyperparameters()),
            Err(error) => Err(format!("the hyperparameter search failed: {error}")),
        },
    )
}
