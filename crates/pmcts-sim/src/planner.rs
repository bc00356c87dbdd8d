//! One decision of a planner: Information, UCB, Pareto and weighted-sum MCTS on one engine, and
//! a lawnmower sweep.
//!
//! A [`Decider`] answers "where next, from this pose?" once, on the GP frozen at that moment
//! ([`DecisionInputs`]); the robot's loop around it (observe, update the model, decide) is
//! [`crate::online::OnlinePlanner`]. A decider is a tree search or a lawnmower, never both.
//!
//! Every MCTS planner runs the same [`Search`] (pmcts-core) with the mission's budget, the same
//! [`InformativePlanning`] problem and the same uniformly random rollouts; they differ only in
//! the reward vector ([`RewardKind`]) and in how a child is chosen among the Pareto-optimal ones:
//!
//! | planner | D | reward per sample | chooser in the tree | root decision |
//! |---|---|---|---|---|
//! | Information MCTS | 1 | variance reduction | (UCT) | most visited |
//! | UCB MCTS | 1 | `mu + sqrt(beta_t) sigma` | (UCT) | most visited |
//! | Pareto MCTS, uniform | 2 | (variance reduction, `mu`) | uniform | most visited |
//! | Pareto MCTS, most informative first `N` | 2 | same | prefer objective 0 while samples < N, then uniform | most informative of the root's Pareto set while samples < N, then most visited |
//! | weighted-sum MCTS | 1 | `w . (reduction, mu) / scales` | (UCT) | most visited |
//!
//! **UCB MCTS schedule.** `beta_t = 2 ln(|G| t^2 pi^2 / (6 delta))` (Srinivas, Krause, Kakade
//! and Seeger, "Gaussian Process Optimization in the Bandit Setting: No Regret and Experimental
//! Design", ICML 2010, Theorem 1 for a finite decision set), with `|G|` the number of
//! planning-grid cells, `t` the decision number counted from 1 (mission time: it grows with
//! every replanning step, as in the UCB replanning of Sun et al. 2017 that the paper extends to
//! MCTS) and `delta` the planner's confidence parameter; an optional `beta_scale` multiplies it.
//!
//! The lawnmower sweep ignores the model: it drives Dubins paths along horizontal lanes
//! `spacing` apart, back and forth, one primitive length at a time.

use std::f64::consts::PI;
use std::time::Duration;

use pmcts_core::chooser::ChooserConfig;
use pmcts_core::search::{
    Budget, ChildStats, Horizon, NoClock, Normalization, ReturnScaling, Search, SearchConfig,
    SearchResult, StdClock, UniformRollout,
};
use pmcts_gp::ConditionerWork;
use pmcts_motion::{DubinsPath, Pose2, dubins};
use rand_core::RngCore;
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::config::{
    InformationCells, InformativeRoot, MissionConfig, ParetoChooser, PlannerConfig,
    PlanningHorizon, ReturnsKind, SearchSettings, ValidMission, ValidPlanner,
};
use crate::problem::{DecisionInputs, InformativePlanning, PlanningState, RewardKind};
use crate::safety::SafeArea;
use crate::world::GridSpec;

/// The GP-UCB exploration weight `beta_t = 2 ln(n_cells t^2 pi^2 / (6 delta))` of Srinivas et
/// al. (2010), Theorem 1, for a finite decision set of `n_cells` points at time `t >= 1`.
///
/// ```
/// let early = pmcts_sim::planner::gp_ucb_beta(900, 1, 0.1);
/// let late = pmcts_sim::planner::gp_ucb_beta(900, 100, 0.1);
/// assert!((early - 2.0 * (900.0 * std::f64::consts::PI.powi(2) / 0.6).ln()).abs() < 1e-12);
/// assert!(late > early);
/// ```
pub fn gp_ucb_beta(n_cells: usize, t: usize, delta: f64) -> f64 {
    let t = t.max(1) as f64;
    2.0 * ((n_cells.max(1) as f64) * t * t * PI * PI / (6.0 * delta)).ln()
}

/// The engine's configuration for the mission's search settings.
///
/// A horizon of `N` samples is a fixed horizon of `N` steps (every primitive takes at least one
/// sample, so `N` primitives always reach `N` samples) that [`InformativePlanning`] ends at the
/// `N`-th sample, as it ends a trajectory at the mission's remaining budget.
pub fn search_config(settings: &SearchSettings) -> SearchConfig {
    let steps = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    SearchConfig {
        budget: Budget::iterations(settings.iterations as u64),
        max_depth: Some(steps(settings.max_depth)),
        rollout_depth: steps(settings.rollout_depth),
        horizon: match settings.horizon {
            PlanningHorizon::TreePlusRollout => Horizon::TreePlusRollout,
            PlanningHorizon::Primitives(n) | PlanningHorizon::Samples(n) => {
                Horizon::Fixed(steps(n))
            }
        },
        return_scaling: match settings.returns {
            ReturnsKind::Total => ReturnScaling::Total,
            ReturnsKind::PerSample => ReturnScaling::PerCost,
        },
        exploration: settings.exploration,
        normalization: if settings.normalization {
            Normalization::MinMax
        } else {
            Normalization::None
        },
        reuse_tree: settings.reuse_tree,
    }
}

/// A planner's choice: the path to drive.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// The path from the current pose.
    pub path: DubinsPath,
    /// The primitive index: the MCTS planners' choice, or a lawnmower's detour around a mask;
    /// `None` for a lawnmower's sweep path, a loiter and an escape.
    pub primitive: Option<usize>,
    /// What kind of motion the path is.
    pub motion: Motion,
    /// Search iterations run (0 for the lawnmower).
    pub iterations: u64,
    /// Trajectories whose return was not finite (see pmcts-core).
    pub non_finite_returns: u64,
    /// Trajectories that ended early, at a pose with no admissible primitive before the
    /// horizon (see pmcts-core's `SearchResult::early_ends`).
    pub early_ends: u64,
    /// The root's children that the search tried: primitive index, visits and mean return
    /// vector (raw, per objective of the planner: `[variance reduction, hotspot value]` for
    /// Pareto MCTS). Empty for the lawnmower.
    pub root: Vec<ChildStats<usize>>,
    /// Indices into `root` of its Pareto set (the children whose mean returns are
    /// non-dominated).
    pub pareto_front: Vec<usize>,
    /// The conditioning the decision did (candidate samples and their row updates' multiply-
    /// adds; zero without a search or without an information objective): the work the cost
    /// model of `docs/performance.md` counts.
    pub conditioning: ConditionerWork,
}

/// What kind of motion a [`Choice`] is (see [`crate::safety`] for the last two).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Motion {
    /// A motion primitive the search chose (or, past the sample budget, the first admissible).
    Primitive,
    /// A lawnmower's path along its lanes.
    Sweep,
    /// A primitive the lawnmower drives towards its waypoint when the lane's path is not
    /// admissible.
    Detour,
    /// An arc of a safe loiter circle: no primitive was admissible.
    Loiter,
    /// The shortest admissible Dubins path out of a dead end.
    Escape,
}

impl Motion {
    /// `primitive`, `sweep`, `detour`, `loiter` or `escape`.
    pub fn label(self) -> &'static str {
        match self {
            Motion::Primitive => "primitive",
            Motion::Sweep => "sweep",
            Motion::Detour => "detour",
            Motion::Loiter => "loiter",
            Motion::Escape => "escape",
        }
    }
}

/// The state of a lawnmower sweep, part of a mission checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct LawnmowerState {
    /// Index of the next waypoint.
    pub next: usize,
    /// Whether the sweep currently runs backwards.
    pub reversed: bool,
    /// Detour primitives driven towards the next waypoint since its path was last admissible.
    pub detours: u32,
}

/// Detour primitives a lawnmower drives towards a waypoint whose direct path is not
/// admissible before it skips that waypoint: with primitives of 0.6-1.4 km, about one lane
/// of the paper's 10 km world.
pub const LAWNMOWER_MAX_DETOURS: u32 = 8;

/// A planner's decisions, one at a time: what a [`PlannerConfig`] does each time the robot asks
/// "where next?" from a pose, on the GP frozen at that moment. Between decisions it keeps only
/// what carries over (a reused search tree, the lawnmower's progress); the
/// robot's loop around it (observe, update the model, decide) is
/// [`crate::online::OnlinePlanner`].
#[derive(Debug)]
pub struct Decider {
    config: ValidPlanner,
    strategy: Strategy,
}

/// How a [`Decider`] decides.
#[derive(Debug)]
#[allow(
    clippy::large_enum_variant,
    reason = "one per planner, built once and never moved on a hot path"
)]
enum Strategy {
    /// Information, UCB, Pareto or weighted-sum MCTS: a tree search on the frozen GP.
    Search(TreeSearch),
    /// The lawnmower sweep, which ignores the model.
    Lawnmower(Lawnmower),
}

/// What an MCTS planner scores, from its configuration (see the [module docs](self)).
#[derive(Clone, Copy, Debug)]
enum Objective {
    /// Information MCTS: the variance reduction.
    Information,
    /// UCB MCTS with its GP-UCB schedule.
    Ucb { delta: f64, beta_scale: f64 },
    /// Pareto MCTS with its chooser.
    Pareto { chooser: ParetoChooser },
    /// Weighted-sum MCTS with its weights.
    WeightedSum { weights: [f64; 2] },
}

/// An MCTS planner: its engine and its search settings.
#[derive(Debug)]
struct TreeSearch {
    objective: Objective,
    search: Search<usize>,
    horizon: PlanningHorizon,
    max_tree_samples: Option<usize>,
    informative_root: InformativeRoot,
    information_cells: InformationCells,
    /// With `information_cells = "observable"`, once known: which planning cells the robot may
    /// enter (`None` inside: every cell, so nothing to restrict).
    observable: Option<Option<Vec<bool>>>,
}

impl Decider {
    /// The decider of `config` with the mission's search budget, over the workspace spanned by
    /// `extent` (the lawnmower lays its lanes over it).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] if pmcts-core's search rejects the mission's search settings
    /// (`mission.search`).
    pub fn new(
        config: &ValidPlanner,
        mission: &ValidMission,
        extent: GridSpec,
    ) -> Result<Decider, SimError> {
        let objective = match &**config {
            PlannerConfig::Lawnmower { spacing, .. } => {
                let lawnmower = Lawnmower::new(extent, *spacing, mission.robot.turning_radius);
                return Ok(Decider {
                    config: config.clone(),
                    strategy: Strategy::Lawnmower(lawnmower),
                });
            }
            PlannerConfig::InformationMcts { .. } => Objective::Information,
            PlannerConfig::UcbMcts {
                delta, beta_scale, ..
            } => Objective::Ucb {
                delta: *delta,
                beta_scale: *beta_scale,
            },
            PlannerConfig::ParetoMcts { chooser, .. } => Objective::Pareto { chooser: *chooser },
            PlannerConfig::WeightedSumMcts { weights, .. } => {
                Objective::WeightedSum { weights: *weights }
            }
        };
        Ok(Decider {
            config: config.clone(),
            strategy: Strategy::Search(TreeSearch::new(objective, mission)?),
        })
    }

    /// Sets the search budget of the next decisions (iterations, optionally a wall-time limit;
    /// with a time limit the choice depends on the machine's speed). No effect on the
    /// lawnmower.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] (key `budget`) for zero iterations or a zero time limit.
    pub fn set_budget(&mut self, budget: Budget) -> Result<(), SimError> {
        match &mut self.strategy {
            Strategy::Search(tree) => tree
                .search
                .set_budget(budget)
                .map_err(|error| SimError::config("budget", error.to_string())),
            Strategy::Lawnmower(_) => Ok(()),
        }
    }

    /// The search budget of the next decisions (`None` for the lawnmower, which has no
    /// search).
    pub fn budget(&self) -> Option<Budget> {
        match &self.strategy {
            Strategy::Search(tree) => Some(tree.search.config().budget),
            Strategy::Lawnmower(_) => None,
        }
    }

    /// The planner's configuration.
    pub fn config(&self) -> &ValidPlanner {
        &self.config
    }

    /// The lawnmower's progress (`None` for MCTS planners).
    pub fn lawnmower_state(&self) -> Option<LawnmowerState> {
        match &self.strategy {
            Strategy::Lawnmower(lawnmower) => Some(lawnmower.state),
            Strategy::Search(_) => None,
        }
    }

    /// Restores the lawnmower's progress from a checkpoint (no effect on MCTS planners).
    pub fn set_lawnmower_state(&mut self, state: LawnmowerState) {
        if let Strategy::Lawnmower(lawnmower) = &mut self.strategy {
            lawnmower.state = state;
        }
    }

    /// Chooses the path to drive from `pose`.
    ///
    /// # Errors
    /// [`SimError::Stuck`] when no motion from `pose` is admissible, [`SimError::NoPath`] for
    /// a pose with no Dubins path (a non-finite one), [`SimError::Model`] when the frozen GP
    /// cannot score the decision.
    pub fn decide<R: RngCore>(
        &mut self,
        inputs: &DecisionInputs<'_>,
        pose: Pose2,
        rng: &mut R,
    ) -> Result<Choice, SimError> {
        match &mut self.strategy {
            Strategy::Lawnmower(lawnmower) => lawnmower.decide(inputs, pose),
            Strategy::Search(tree) => tree.decide(inputs, pose, rng),
        }
    }
}

impl TreeSearch {
    /// The engine of `objective` with the mission's search settings.
    fn new(objective: Objective, mission: &MissionConfig) -> Result<TreeSearch, SimError> {
        let template = objective.template();
        let mut search = Search::new(search_config(&mission.search), template.n_objectives())
            .map_err(|error| SimError::config("mission.search", error.to_string()))?;
        search
            .set_range_floor(&template.range_floor(mission.search.normalization_floor))
            .map_err(|error| {
                SimError::config("mission.search.normalization_floor", error.to_string())
            })?;
        Ok(TreeSearch {
            objective,
            search,
            horizon: mission.search.horizon,
            max_tree_samples: mission.search.max_tree_samples,
            informative_root: mission.search.informative_root,
            information_cells: mission.search.information_cells,
            observable: None,
        })
    }

    /// The MCTS decision from `pose`: the search on this decision's problem, or a loiter, an
    /// escape or `Stuck` when no primitive is admissible.
    fn decide<R: RngCore>(
        &mut self,
        inputs: &DecisionInputs<'_>,
        pose: Pose2,
        rng: &mut R,
    ) -> Result<Choice, SimError> {
        let mut problem = decision_problem(inputs, self.horizon, self.max_tree_samples);
        let observable = match self.information_cells {
            InformationCells::Observable => self
                .observable
                .get_or_insert_with(|| observable_cells(inputs.area, inputs.planning))
                .as_deref(),
            InformationCells::All => None,
        };
        let n_cells = problem.restrict_information(observable)?;
        let reward = self.objective.reward(inputs, n_cells, &mut problem, pose);
        problem.set_reward(reward);
        let informative_phase = self.objective.informative_phase(inputs.samples_taken);
        let mut chooser = if informative_phase {
            ChooserConfig::PreferObjective { objective: 0 }
        } else {
            ChooserConfig::Uniform
        };
        // With no admissible primitive there is nothing to search (and a wall-time budget
        // would be spent on empty iterations): loiter, escape or report the robot stuck.
        let mut admissible = Vec::new();
        problem.admissible_from(pose, &mut admissible);
        if admissible.is_empty() {
            self.search.reset();
            return loiter_or_stuck(inputs, pose);
        }
        let root = PlanningState::root(pose);
        let search = &mut self.search;
        let result = run_search(search, &mut problem, &root, &mut chooser, inputs, rng)?;
        let chosen = root_choice(&result, informative_phase, self.informative_root);
        let primitive = match chosen {
            Some(child) => {
                let primitive = result.children[child].action;
                search.advance(child);
                primitive
            }
            None => {
                search.reset();
                // The search scored nothing: past the sample budget there is nothing left to
                // score. The first admissible primitive.
                admissible[0]
            }
        };
        let path = inputs
            .table
            .library()
            .path(pose, primitive)
            .ok_or_else(|| non_finite_pose(pose))?;
        Ok(Choice {
            path,
            primitive: Some(primitive),
            motion: Motion::Primitive,
            iterations: result.iterations,
            non_finite_returns: result.non_finite_returns,
            early_ends: result.early_ends,
            root: result.children,
            pareto_front: result.pareto_front,
            conditioning: problem.conditioning_work(),
        })
    }
}

impl Objective {
    /// The reward kind of the objective, with placeholder parameters (for `D`).
    fn template(self) -> RewardKind {
        match self {
            Objective::Information => RewardKind::Information,
            Objective::Ucb { .. } => RewardKind::Ucb { beta_sqrt: 0.0 },
            Objective::Pareto { .. } => RewardKind::Pareto,
            Objective::WeightedSum { weights } => RewardKind::WeightedSum {
                weights,
                scales: [1.0, 1.0],
            },
        }
    }

    /// Whether a Pareto planner with `chooser = { most_informative_first = N }` has taken
    /// fewer than `N` samples.
    fn informative_phase(self, samples_taken: usize) -> bool {
        matches!(
            self,
            Objective::Pareto {
                chooser: ParetoChooser::MostInformativeFirst(first),
            } if samples_taken < first
        )
    }

    /// The reward of this decision: UCB MCTS's `beta_t` at the decision number over `n_cells`
    /// cells, weighted-sum MCTS's scales from the one-primitive objectives at `pose`.
    fn reward(
        self,
        inputs: &DecisionInputs<'_>,
        n_cells: usize,
        problem: &mut InformativePlanning<'_>,
        pose: Pose2,
    ) -> RewardKind {
        match self {
            Objective::Information => RewardKind::Information,
            Objective::Ucb { delta, beta_scale } => {
                let beta = beta_scale * gp_ucb_beta(n_cells, inputs.decision + 1, delta);
                RewardKind::Ucb {
                    beta_sqrt: beta.max(0.0).sqrt(),
                }
            }
            Objective::Pareto { .. } => RewardKind::Pareto,
            Objective::WeightedSum { weights } => {
                let mut single = Vec::new();
                problem.single_step_objectives(pose, &mut single);
                let scale = |objective: usize| {
                    let largest = single
                        .iter()
                        .map(|(_, values)| values[objective].abs())
                        .fold(0.0, f64::max);
                    if largest.is_finite() && largest > 0.0 {
                        largest
                    } else {
                        1.0
                    }
                };
                RewardKind::WeightedSum {
                    weights,
                    scales: [scale(0), scale(1)],
                }
            }
        }
    }
}

/// Runs `search` from `root`. A wall-time budget counts from the decision's start
/// (`inputs.started`) and needs the system clock; an iteration budget alone never reads it, so
/// that the same seed gives the same choice.
fn run_search<R: RngCore>(
    search: &mut Search<usize>,
    problem: &mut InformativePlanning<'_>,
    root: &PlanningState,
    chooser: &mut ChooserConfig,
    inputs: &DecisionInputs<'_>,
    rng: &mut R,
) -> Result<SearchResult<usize>, SimError> {
    let budget = search.config().budget;
    let Some(limit) = budget.max_time else {
        return Ok(search.run_with(problem, root, chooser, &mut UniformRollout, &NoClock, rng));
    };
    // What is left of the limit once the decision's setup is done (1 ns when it is spent: the
    // search then stops at its first check, and the choice is the first admissible primitive,
    // as for a search that scored nothing).
    let left = limit
        .saturating_sub(inputs.started.elapsed())
        .max(Duration::from_nanos(1));
    let set = |search: &mut Search<usize>, budget: Budget| {
        search
            .set_budget(budget)
            .map_err(|error| SimError::config("budget", error.to_string()))
    };
    set(
        search,
        Budget {
            max_time: Some(left),
            ..budget
        },
    )?;
    let result = search.run_with(
        problem,
        root,
        chooser,
        &mut UniformRollout,
        &StdClock::default(),
        rng,
    );
    set(search, budget)?;
    Ok(result)
}

/// The informative-planning problem of a decision: trajectories end at the mission's remaining
/// budget or, for a horizon in samples, at the horizon; the tree stops at `max_tree_samples`.
fn decision_problem<'a>(
    inputs: &DecisionInputs<'a>,
    horizon: PlanningHorizon,
    max_tree_samples: Option<usize>,
) -> InformativePlanning<'a> {
    let mut samples_remaining = inputs.sample_budget.saturating_sub(inputs.samples_taken);
    if let PlanningHorizon::Samples(horizon) = horizon {
        samples_remaining = samples_remaining.min(horizon);
    }
    let mut problem = InformativePlanning::new(inputs, RewardKind::Information, samples_remaining);
    problem.set_max_tree_samples(max_tree_samples);
    problem
}

/// The root child to take: in the most-informative phase by `rule` within the root's Pareto
/// set, else (and when the set is empty) the most visited.
fn root_choice(
    result: &SearchResult<usize>,
    informative_phase: bool,
    rule: InformativeRoot,
) -> Option<usize> {
    if !informative_phase {
        return result.best;
    }
    match rule {
        InformativeRoot::MostVisited => result.most_visited_in_front(),
        InformativeRoot::LargestMean => result.best_in_front_by(0),
    }
    .or(result.best)
}

/// Which cells of `planning` the robot may enter (their centres allowed by `area`); `None`
/// when every cell is.
fn observable_cells(area: &SafeArea, planning: GridSpec) -> Option<Vec<bool>> {
    let cells: Vec<bool> = (0..planning.len())
        .map(|cell| {
            let (x, y) = planning.centre(cell);
            area.allows(x, y)
        })
        .collect();
    (!cells.iter().all(|&allowed| allowed)).then_some(cells)
}

/// A choice that is only a path (a sweep, a detour, a loiter or an escape): no search ran.
fn plain_choice(path: DubinsPath, primitive: Option<usize>, motion: Motion) -> Choice {
    Choice {
        path,
        primitive,
        motion,
        iterations: 0,
        non_finite_returns: 0,
        early_ends: 0,
        root: Vec::new(),
        pareto_front: Vec::new(),
        conditioning: ConditionerWork::default(),
    }
}

/// The motion when no primitive is admissible from `pose`: one loiter step along a safe
/// circle; after a whole circle of them, or without a safe circle, an escape path; without one
/// from `pose`, the arc to the next pose of the circle (in the direction of loitering, at its
/// check points) from which an escape path leaves (an escape along a Dubins path depends on the
/// heading it starts with); else stuck.
fn loiter_or_stuck(inputs: &DecisionInputs<'_>, pose: Pose2) -> Result<Choice, SimError> {
    let area = inputs.area;
    let circled = inputs.loitered + area.loiter_step() > area.loiter_circle() * (1.0 + 1e-9);
    if !circled && let Some(path) = area.loiter_path(pose) {
        return Ok(plain_choice(path, None, Motion::Loiter));
    }
    if let Some(path) = area.escape_path(pose) {
        return Ok(plain_choice(path, None, Motion::Escape));
    }
    if circled && let Some(path) = area.arc_to_escape(pose) {
        return Ok(plain_choice(path, None, Motion::Loiter));
    }
    let reason = if circled {
        "no primitive became admissible during a whole loiter circle, and no escape path leaves \
         from any pose of it"
    } else {
        "no primitive is admissible, neither loiter circle at the turning radius is clear, and \
         no escape path exists"
    };
    Err(SimError::Stuck {
        x: pose.x,
        y: pose.y,
        theta: pose.theta,
        reason: reason.to_owned(),
    })
}

/// The error of a pose with no Dubins path (a non-finite one): a run-time failure, not a
/// configuration error.
fn non_finite_pose(pose: Pose2) -> SimError {
    SimError::NoPath {
        x: pose.x,
        y: pose.y,
        theta: pose.theta,
    }
}

/// Back-and-forth lanes along x, `spacing` apart.
#[derive(Clone, Debug)]
struct Lawnmower {
    waypoints: Vec<Pose2>,
    state: LawnmowerState,
}

impl Lawnmower {
    fn new(grid: GridSpec, spacing: f64, turning_radius: f64) -> Lawnmower {
        let width = grid.x_max - grid.x_min;
        let height = grid.y_max - grid.y_min;
        let margin = (2.0 * turning_radius).min(0.25 * width);
        let (x_low, x_high) = (grid.x_min + margin, grid.x_max - margin);
        let n_lanes = ((height / spacing).floor() as usize).max(1);
        let first_y = grid.y_min + 0.5 * (height - (n_lanes - 1) as f64 * spacing);
        let mut waypoints = Vec::with_capacity(2 * n_lanes);
        for lane in 0..n_lanes {
            let y = first_y + lane as f64 * spacing;
            if lane % 2 == 0 {
                waypoints.push(Pose2::new(x_low, y, 0.0));
                waypoints.push(Pose2::new(x_high, y, 0.0));
            } else {
                waypoints.push(Pose2::new(x_high, y, PI));
                waypoints.push(Pose2::new(x_low, y, PI));
            }
        }
        Lawnmower {
            waypoints,
            state: LawnmowerState {
                next: 0,
                reversed: false,
                detours: 0,
            },
        }
    }

    /// The next motion: the sweep's path when it is admissible; otherwise the admissible
    /// primitive that ends nearest the waypoint (a detour, at most
    /// [`LAWNMOWER_MAX_DETOURS`] per waypoint before it is skipped); a loiter when nothing is.
    fn decide(&mut self, inputs: &DecisionInputs<'_>, pose: Pose2) -> Result<Choice, SimError> {
        let table = inputs.table;
        let radius = table.library().robot().min_turning_radius();
        let max_length = (0..table.len())
            .filter_map(|index| table.library().path(Pose2::default(), index))
            .map(|path| path.length())
            .fold(0.0, f64::max);
        let before = self.state;
        let path = self
            .next_path(pose, radius, max_length)
            .ok_or_else(|| non_finite_pose(pose))?;
        if inputs.area.is_path_admissible(&path) {
            self.state.detours = 0;
            return Ok(plain_choice(path, None, Motion::Sweep));
        }
        self.state = before;
        let goal = self.waypoint(self.state.next);
        let detour = (0..table.len())
            .filter(|&index| inputs.area.is_admissible(pose, index))
            .filter_map(|index| Some((index, table.library().path(pose, index)?)))
            .min_by(|(_, a), (_, b)| a.end().distance(goal).total_cmp(&b.end().distance(goal)));
        let Some((index, path)) = detour else {
            return loiter_or_stuck(inputs, pose);
        };
        self.state.detours += 1;
        if self.state.detours >= LAWNMOWER_MAX_DETOURS {
            self.advance();
            self.state.detours = 0;
        }
        Ok(plain_choice(path, Some(index), Motion::Detour))
    }

    fn waypoint(&self, index: usize) -> Pose2 {
        if self.state.reversed {
            let forward = self.waypoints[self.waypoints.len() - 1 - index];
            Pose2::new(forward.x, forward.y, forward.theta + PI)
        } else {
            self.waypoints[index]
        }
    }

    fn advance(&mut self) {
        self.state.next += 1;
        if self.state.next >= self.waypoints.len() {
            self.state.reversed = !self.state.reversed;
            self.state.next = 1.min(self.waypoints.len() - 1);
        }
    }

    /// The next path: towards the current waypoint, at most `max_length` long; `None` only for
    /// a non-finite pose.
    fn next_path(&mut self, pose: Pose2, radius: f64, max_length: f64) -> Option<DubinsPath> {
        for _ in 0..=self.waypoints.len() {
            let goal = self.waypoint(self.state.next);
            if let Some(path) = dubins::shortest(pose, goal, radius) {
                if path.length() <= 1e-6 * max_length {
                    self.advance();
                    continue;
                }
                if path.length() <= max_length {
                    self.advance();
                    return Some(path);
                }
                if let Some(part) = path.truncate(max_length) {
                    return Some(part);
                }
            }
            self.advance();
        }
        // Only reached for a non-finite pose; a finite one always has a straight path ahead.
        let ahead = pose.compose(Pose2::new(max_length, 0.0, 0.0));
        dubins::shortest(pose, ahead, radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::WorldConfig;
    use crate::world::World;

    #[test]
    fn beta_grows_with_time_and_shrinks_with_confidence() {
        let cases = [
            (900, 1, 0.1),
            (900, 10, 0.1),
            (900, 100, 0.1),
            (900, 100, 0.5),
        ];
        let betas: Vec<f64> = cases
            .iter()
            .map(|&(cells, t, delta)| gp_ucb_beta(cells, t, delta))
            .collect();
        assert!(betas[0] < betas[1] && betas[1] < betas[2]);
        assert!(betas[3] < betas[2]);
        // 2 ln(|D| t^2 pi^2 / (6 delta)) at |D| = 900, t = 10, delta = 0.1.
        let expected = 2.0 * (900.0 * 100.0 * PI * PI / 0.6f64).ln();
        assert!((betas[1] - expected).abs() < 1e-12);
    }

    #[test]
    fn the_lawnmower_sweeps_lanes_back_and_forth() {
        let world = World::build(&WorldConfig::default().validate().unwrap(), 0).unwrap();
        let mut lawnmower = Lawnmower::new(world.grid(), 2_000.0, 250.0);
        // 10 km / 2 km = 5 lanes, two waypoints each, centred: y = 1000, 3000, ..., 9000.
        assert_eq!(lawnmower.waypoints.len(), 10);
        let ys: Vec<f64> = lawnmower.waypoints.iter().step_by(2).map(|w| w.y).collect();
        assert_eq!(ys, [1_000.0, 3_000.0, 5_000.0, 7_000.0, 9_000.0]);
        assert_eq!(lawnmower.waypoint(0).x, 500.0);
        assert_eq!(lawnmower.waypoint(1).x, 9_500.0);
        // Driving: every path is at most the given length and the sweep reaches the last lane,
        // then turns back.
        let mut pose = Pose2::new(500.0, 500.0, 0.0);
        let mut reversed_at = None;
        for step in 0..400 {
            let path = lawnmower.next_path(pose, 250.0, 1_500.0).unwrap();
            assert!(path.length() <= 1_500.0 + 1e-9);
            pose = path.end();
            if lawnmower.state.reversed && reversed_at.is_none() {
                reversed_at = Some(step);
                assert!((pose.y - 9_000.0).abs() < 1e-6, "reversed at the top lane");
            }
        }
        assert!(reversed_at.is_some());
    }

    #[test]
    fn a_pose_with_no_dubins_path_is_no_path_not_a_configuration_error() {
        let world = World::build(&WorldConfig::default().validate().unwrap(), 0).unwrap();
        let mut lawnmower = Lawnmower::new(world.grid(), 2_000.0, 250.0);
        let pose = Pose2::new(f64::NAN, 500.0, 0.0);
        // What the planners meet at such a pose: no path, which they report as below.
        assert!(lawnmower.next_path(pose, 250.0, 1_500.0).is_none());
        let error = non_finite_pose(pose);
        assert!(
            matches!(error, SimError::NoPath { x, y, theta } if x.is_nan() && y == 500.0 && theta == 0.0),
            "{error:?}"
        );
        assert_eq!(
            error.to_string(),
            "no Dubins path from (NaN, 500, heading 0)"
        );
    }
}
