//! `InformativePlanning`: the informative-planning problem of one decision, as a core [`Problem`].
//!
//! # State, actions, rewards
//!
//! * **State** ([`PlanningState`]): the robot's pose, the depth below the root and the number
//!   of samples the trajectory has taken so far (so that a trajectory stops at the mission's
//!   remaining sample budget, or at a horizon counted in samples: [`Problem::is_terminal`]).
//! * **Actions**: indices into the motion-primitive library (15 Dubins primitives by default),
//!   offered only if they are admissible ([`crate::safety::SafeArea`]): every check point
//!   (start, every sampling interval, end) in the workspace and, for a world with a mask, the
//!   whole path on observable water with a safe continuation at its end.
//! * **Rewards**, computed on the GP frozen at the start of the decision
//!   ([`GridPosterior`]); no GP refit ever happens in the tree:
//!   1. *variance reduction*: `sum over planning cells g of [var(g) - var(g | samples of the
//!      trajectory)]`, exact for samples at planning-grid cell centres;
//!   2. *hotspot value*: the sum of the predicted GP mean at the trajectory's samples;
//!   3. *UCB value* (UCB MCTS): `sum over the samples of mu(x) + sqrt(beta_t) sigma(x)`, with
//!      `sigma` the frozen GP's standard deviation and `beta_t` from [`crate::planner::gp_ucb_beta`].
//!
//! # Per-step rewards (the choice, and why)
//!
//! The engine backs up the sum of per-step rewards over the whole trajectory (tree path plus
//! rollout), so every per-step reward here is an exact increment of its trajectory objective:
//!
//! * variance reduction: the step's reward is the variance its samples remove **given the
//!   samples of the earlier steps of the same trajectory** (sequential conditioning, one
//!   rank-one step per cell, a step's cells in one [`SequentialConditioner::add_grid_points`]
//!   call, which gives the bits of one `add_grid_point` after another). The increments
//!   telescope: their sum is exactly the reduction of the trajectory's whole sample set, so a
//!   place observed earlier on the path is worth less later, and revisiting it is not rewarded
//!   twice. The scratch is reset in [`Problem::begin_trajectory`]. The alternative, rewarding
//!   only the last step with the total, gives the same backed-up return but spends the same work;
//!   increments keep every step's reward meaningful to a rollout policy.
//! * hotspot and UCB values are sums over samples, so the per-step reward is the step's own sum.
//!
//! A step's cost ([`Problem::step_cost`]) is its number of samples, so that
//! `returns = "per_sample"` backs up rewards per sample.
//!
//! # Speed: what is precomputed
//!
//! Per mission, the primitives are solved once in the robot frame ([`PrimitiveTable`], in [`crate::primitives`]); a step
//! only rotates and translates their sample offsets. Per decision, the grid posterior (mean,
//! standard deviation and full covariance over the planning grid) is computed once by the
//! mission. **Samples are snapped to the planning-grid cell that contains them**, so a sample
//! costs one column update of `O(j m)` (`j` samples so far in the trajectory, `m` grid cells)
//! instead of a cross-covariance with all training samples (`O(n m)` with `n` in the
//! thousands). With the paper's 333 m cells and a 200 m sampling interval the snap moves a sample
//! by at most half a cell diagonal (236 m), well below the length scales of the fields.
//! Within one step, the `r` samples that share a cell are conditioned on as one observation with
//! noise variance `noise / r` (their mean is a sufficient statistic for the latent value there),
//! which is exact and removes about half of the conditioning work.
//!
//! **Every iteration conditions its trajectory from the start.** The conditioner's row
//! update is one pass over the earlier rows (for two of a step's cells at a time), so
//! conditioning a tree path's cells again costs less than keeping every tree edge's rows and
//! copying them back (measured in `docs/performance.md`).

use std::time::Instant;

use pmcts_core::search::Problem;
use pmcts_gp::{ConditionerWork, GridPosterior, SequentialConditioner};
use pmcts_motion::Pose2;

use crate::SimError;
use crate::config::NormalizationFloor;
use crate::primitives::PrimitiveTable;
use crate::safety::SafeArea;
use crate::world::GridSpec;

/// What the mission needs to know at a decision.
#[derive(Debug)]
pub struct DecisionInputs<'a> {
    /// The primitives of the mission's robot.
    pub table: &'a PrimitiveTable,
    /// The planning grid.
    pub planning: GridSpec,
    /// Where the robot may drive: the workspace, the mask and the admissibility rule.
    pub area: &'a SafeArea,
    /// Arc length loitered since the last primitive was chosen (see [`crate::safety`]).
    pub loitered: f64,
    /// The GP frozen at this decision, over the planning grid.
    pub posterior: &'a GridPosterior,
    /// Its predictive mean per cell.
    pub mean: &'a [f64],
    /// Its predictive standard deviation per cell.
    pub std_dev: &'a [f64],
    /// The GP's covariance conditioned on teammates' planned samples (a team's robot holding
    /// their plans, [`crate::online`]'s team part), which the information objective then
    /// scores against; `std_dev` is then its standard deviation.
    pub planned: Option<&'a pmcts_gp::ConditionedCovariance>,
    /// Samples taken so far.
    pub samples_taken: usize,
    /// The mission's sample budget.
    pub sample_budget: usize,
    /// Index of this decision, from 0.
    pub decision: usize,
    /// When the decision began: a wall-time limit of the search budget counts from here, so
    /// that the work before the search (the model's numbers, the reward's setup) is inside it.
    pub started: Instant,
}

/// The robot's state inside the search tree.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanningState {
    /// Pose after the primitives of the trajectory so far.
    pub pose: Pose2,
    /// Primitives from the root.
    pub depth: u32,
    /// Samples the trajectory has taken so far.
    pub samples: u32,
}

impl PlanningState {
    /// The root state at `pose`.
    pub fn root(pose: Pose2) -> PlanningState {
        PlanningState {
            pose,
            depth: 0,
            samples: 0,
        }
    }
}

/// What the search maximises: the reward vector of every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RewardKind {
    /// D = 1: variance reduction (Information MCTS).
    Information,
    /// D = 1: `sum mu + beta_sqrt * sigma` over the samples (UCB MCTS).
    Ucb {
        /// `sqrt(beta_t)`.
        beta_sqrt: f64,
    },
    /// D = 2: (variance reduction, sum of predicted means) (Pareto MCTS).
    Pareto,
    /// D = 1: `w_0 * reduction / scale_0 + w_1 * hotspot / scale_1` (weighted-sum MCTS).
    WeightedSum {
        /// The weights `w`.
        weights: [f64; 2],
        /// The per-decision scales of the two objectives.
        scales: [f64; 2],
    },
}

impl RewardKind {
    /// Number of objectives `D`.
    pub fn n_objectives(&self) -> usize {
        match self {
            RewardKind::Pareto => 2,
            _ => 1,
        }
    }

    /// The normalisation floor of each objective (see
    /// [`SearchSettings::normalization_floor`](crate::config::SearchSettings::normalization_floor)):
    /// `information` for variance reduction, `value` for the objectives in field units, none
    /// for the weighted sum (its terms are already divided by per-decision scales).
    pub fn range_floor(&self, floor: NormalizationFloor) -> Vec<f64> {
        match self {
            RewardKind::Information => vec![floor.information],
            RewardKind::Ucb { .. } => vec![floor.value],
            RewardKind::Pareto => vec![floor.information, floor.value],
            RewardKind::WeightedSum { .. } => vec![0.0],
        }
    }

    fn needs_information(&self) -> bool {
        !matches!(self, RewardKind::Ucb { .. })
    }
}

/// The informative-planning problem of one decision, on the GP frozen at that decision.
#[derive(Debug)]
pub struct InformativePlanning<'a> {
    table: &'a PrimitiveTable,
    area: &'a SafeArea,
    grid: GridSpec,
    reward: RewardKind,
    mean: &'a [f64],
    std_dev: &'a [f64],
    conditioner: SequentialConditioner<'a>,
    /// Noise variance of one sample (the posterior's: GP noise plus jitter, GP units).
    noise_variance: f64,
    /// Scratch: the distinct cells of one step's samples and how many samples fell in each.
    step_cells: Vec<(usize, u32)>,
    /// Scratch: the step's cells with their noise variances, and their gains.
    step_noise: Vec<(usize, f64)>,
    step_gains: Vec<f64>,
    samples_remaining: u32,
    /// The tree stops below a path of this many samples (`u32::MAX`: no limit).
    max_tree_samples: u32,
}

impl<'a> InformativePlanning<'a> {
    /// The problem of one decision, on the frozen GP of `inputs`.
    ///
    /// `inputs.area` says which of `inputs.table`'s primitives are admissible,
    /// `inputs.posterior` is the GP frozen at the decision over the planning grid
    /// `inputs.planning`, `inputs.mean` and `inputs.std_dev` its predictive mean and standard
    /// deviation per cell (precomputed by the caller); `samples_remaining` is the most samples a
    /// trajectory may take (the mission's remaining sample budget, or less for a horizon counted
    /// in samples).
    pub fn new(
        inputs: &DecisionInputs<'a>,
        reward: RewardKind,
        samples_remaining: usize,
    ) -> InformativePlanning<'a> {
        let DecisionInputs {
            table,
            area,
            planning,
            posterior,
            mean,
            std_dev,
            planned,
            ..
        } = *inputs;
        let grid = planning;
        debug_assert_eq!(posterior.n_points(), grid.len());
        debug_assert_eq!(mean.len(), grid.len());
        debug_assert_eq!(std_dev.len(), grid.len());
        let capacity = 8 * table.max_samples_per_primitive().max(1);
        InformativePlanning {
            table,
            area,
            grid,
            reward,
            mean,
            std_dev,
            conditioner: planned
                .and_then(|planned| {
                    SequentialConditioner::over_planned(posterior, planned, capacity).ok()
                })
                .unwrap_or_else(|| SequentialConditioner::with_capacity(posterior, capacity)),
            noise_variance: posterior.noise_variance(),
            step_cells: Vec::with_capacity(table.max_samples_per_primitive()),
            step_noise: Vec::with_capacity(table.max_samples_per_primitive()),
            step_gains: Vec::with_capacity(table.max_samples_per_primitive()),
            samples_remaining: u32::try_from(samples_remaining).unwrap_or(u32::MAX),
            max_tree_samples: u32::MAX,
        }
    }

    /// The tree grows below a node only while its path holds fewer than `limit` samples
    /// (`None`: no limit; see
    /// [`SearchSettings::max_tree_samples`](crate::config::SearchSettings::max_tree_samples)).
    pub fn set_max_tree_samples(&mut self, limit: Option<usize>) {
        self.max_tree_samples = limit.map_or(u32::MAX, |n| u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// Counts the variance reduction over the cells where `cells` is true only (the cells the
    /// robot may enter; see
    /// [`SearchSettings::information_cells`](crate::config::SearchSettings::information_cells)).
    ///
    /// # Errors
    /// [`SimError::Model`] when `cells` does not hold one entry per planning cell.
    pub fn set_information_cells(&mut self, cells: &'a [bool]) -> Result<(), SimError> {
        Ok(self.conditioner.set_gain_points(Some(cells))?)
    }

    /// With `cells`, counts the variance reduction over those cells only (see
    /// [`set_information_cells`](Self::set_information_cells)); returns the number of cells
    /// the information objective counts (all planning cells without `cells`).
    ///
    /// # Errors
    /// As [`set_information_cells`](Self::set_information_cells).
    pub fn restrict_information(&mut self, cells: Option<&'a [bool]>) -> Result<usize, SimError> {
        match cells {
            Some(cells) => {
                self.set_information_cells(cells)?;
                Ok(cells.iter().filter(|&&counted| counted).count())
            }
            None => Ok(self.grid.len()),
        }
    }

    /// The conditioning done since the problem was made (see [`ConditionerWork`]).
    pub fn conditioning_work(&self) -> ConditionerWork {
        self.conditioner.work()
    }

    /// The reward kind.
    pub fn reward(&self) -> RewardKind {
        self.reward
    }

    /// Replaces the reward kind (e.g. to set weighted-sum scales after
    /// [`InformativePlanning::single_step_objectives`]).
    pub fn set_reward(&mut self, reward: RewardKind) {
        self.reward = reward;
        self.conditioner.reset();
    }

    /// The primitives admissible from `pose`, in library order, appended to `out`.
    pub fn admissible_from(&self, pose: Pose2, out: &mut Vec<usize>) {
        for index in 0..self.table.len() {
            if self.area.is_admissible(pose, index) {
                out.push(index);
            }
        }
    }

    /// For every admissible primitive at `pose`, its (variance reduction, hotspot value) as a
    /// one-step trajectory; appended to `out` as `(primitive, [reduction, hotspot])`.
    pub fn single_step_objectives(&mut self, pose: Pose2, out: &mut Vec<(usize, [f64; 2])>) {
        let mut actions = Vec::new();
        self.admissible_from(pose, &mut actions);
        let root = PlanningState::root(pose);
        for action in actions {
            self.conditioner.reset();
            let (reduction, hotspot, _) = self.evaluate_step(&root, action, true, 0.0);
            out.push((action, [reduction, hotspot]));
        }
        self.conditioner.reset();
    }

    /// Conditions the scratch on the samples of `action` from `state`; returns (variance
    /// reduction, sum of means, sum of `mu + beta_sqrt sigma`).
    ///
    /// The step's samples are grouped by grid cell: `r` samples in one cell are conditioned on
    /// as one observation with noise variance `noise / r`, their mean being a sufficient
    /// statistic for the latent value there. This is exact and does not depend on the order of
    /// the samples within the step, so the step's increment is unchanged; it saves the quadratic
    /// cost of repeated candidates (consecutive samples 200 m apart often share a 333 m cell).
    fn evaluate_step(
        &mut self,
        state: &PlanningState,
        action: usize,
        information: bool,
        beta_sqrt: f64,
    ) -> (f64, f64, f64) {
        let shape = &self.table.shapes[action];
        let count = self.step_samples(state, action) as usize;
        let (sin_theta, cos_theta) = state.pose.theta.sin_cos();
        self.step_cells.clear();
        for local in &shape.samples[..count] {
            let x = state.pose.x + cos_theta * local.x - sin_theta * local.y;
            let y = state.pose.y + sin_theta * local.x + cos_theta * local.y;
            let cell = self.grid.cell_of(x, y);
            match self.step_cells.iter_mut().find(|(seen, _)| *seen == cell) {
                Some((_, repeats)) => *repeats += 1,
                None => self.step_cells.push((cell, 1)),
            }
        }
        let (mut reduction, mut hotspot, mut ucb) = (0.0, 0.0, 0.0);
        for &(cell, repeats) in &self.step_cells {
            let weight = f64::from(repeats);
            let mu = self.mean[cell];
            hotspot += weight * mu;
            ucb += weight * (mu + beta_sqrt * self.std_dev[cell]);
        }
        if information {
            // The step's cells in one call (their rows share one pass over the earlier rows),
            // each with the noise of its repeats; the gains are summed in the cells' order.
            self.step_noise.clear();
            self.step_noise.extend(
                self.step_cells
                    .iter()
                    .map(|&(cell, repeats)| (cell, self.noise_variance / f64::from(repeats))),
            );
            self.step_gains.clear();
            self.step_gains.resize(self.step_cells.len(), 0.0);
            // A NaN gain means a non-positive pivot, impossible with positive noise; the engine
            // turns the NaN into the worst return seen and counts it. An error (a noise
            // variance the GP refuses) makes the whole step's reduction NaN.
            match self
                .conditioner
                .add_grid_points(&self.step_noise, &mut self.step_gains)
            {
                Ok(()) => reduction = self.step_gains.iter().fold(0.0, |sum, gain| sum + gain),
                Err(_) => reduction = f64::NAN,
            }
        }
        (reduction, hotspot, ucb)
    }

    /// The samples primitive `action` takes from `state` (cut at the remaining budget).
    fn step_samples(&self, state: &PlanningState, action: usize) -> u32 {
        let remaining = self.samples_remaining.saturating_sub(state.samples) as usize;
        self.table.shapes[action].samples.len().min(remaining) as u32
    }

    fn next_state(&self, state: &PlanningState, action: usize) -> PlanningState {
        PlanningState {
            pose: state.pose.compose(self.table.shapes[action].end),
            depth: state.depth + 1,
            samples: state.samples + self.step_samples(state, action),
        }
    }
}

impl Problem for InformativePlanning<'_> {
    type State = PlanningState;
    type Action = usize;

    fn n_objectives(&self) -> usize {
        self.reward.n_objectives()
    }

    fn actions(&self, state: &PlanningState, actions: &mut Vec<usize>) {
        self.admissible_from(state.pose, actions);
    }

    fn begin_trajectory(&mut self, _root: &PlanningState) {
        self.conditioner.reset();
    }

    fn step(&mut self, state: &PlanningState, action: &usize, reward: &mut [f64]) -> PlanningState {
        let kind = self.reward;
        let beta_sqrt = match kind {
            RewardKind::Ucb { beta_sqrt } => beta_sqrt,
            _ => 0.0,
        };
        let rewards = self.evaluate_step(state, *action, kind.needs_information(), beta_sqrt);
        write_reward(kind, rewards, reward);
        self.next_state(state, *action)
    }

    fn is_terminal(&self, state: &PlanningState) -> bool {
        state.samples >= self.samples_remaining
    }

    fn ends_tree(&self, state: &PlanningState) -> bool {
        state.samples >= self.max_tree_samples
    }

    /// The samples the step takes, so that per-cost returns are returns per sample.
    fn step_cost(&self, state: &PlanningState, action: &usize) -> f64 {
        f64::from(self.step_samples(state, *action))
    }
}

/// Writes the reward vector of `kind` from a step's (variance reduction, sum of means, sum of
/// `mu + beta_sqrt sigma`).
fn write_reward(kind: RewardKind, (reduction, hotspot, ucb): (f64, f64, f64), reward: &mut [f64]) {
    match kind {
        RewardKind::Information => reward[0] = reduction,
        RewardKind::Ucb { .. } => reward[0] = ucb,
        RewardKind::Pareto => {
            reward[0] = reduction;
            reward[1] = hotspot;
        }
        RewardKind::WeightedSum { weights, scales } => {
            reward[0] = weights[0] * reduction / scales[0] + weights[1] * hotspot / scales[1];
        }
    }
}
