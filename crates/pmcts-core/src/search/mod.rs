//! The Monte Carlo tree search engine: Pareto MCTS (paper Alg. 1) over any [`Problem`].
//!
//! # How an iteration runs
//!
//! 1. **Selection.** From the root, descend through fully expanded nodes. At each, compute the
//!    Pareto UCB vector of every child (normalised mean return plus
//!    `exploration * sqrt((4 ln n + ln D) / (2 n_k))`), keep the non-dominated children and let the
//!    [`ChildChooser`] pick one (uniformly at random by default).
//! 2. **Expansion.** At the first node with untried actions, try one of them chosen uniformly at
//!    random.
//! 3. **Simulation.** From the new node, follow the [`RolloutPolicy`] (uniformly random actions by
//!    default): for `rollout_depth` steps with [`Horizon::TreePlusRollout`], or until the whole
//!    trajectory has `n` steps with [`Horizon::Fixed`]`(n)`.
//! 4. **Backpropagation.** Add the return vector of the whole trajectory (its sum of step
//!    rewards, or that sum per unit of step cost with [`ReturnScaling::PerCost`]) to every node
//!    on the tree path.
//!
//! # Design decisions
//!
//! - **Open loop.** Nodes store statistics and the action that leads to them, not states: every
//!   iteration re-simulates [`Problem::step`] from the root along the tree path. This lets a
//!   problem's rewards depend on the whole trajectory (information gain does: a place observed
//!   earlier on the path is worth less later), at the cost of repeating the steps along the path.
//! - **Whole-trajectory returns.** Every node on the path is credited with the return of the
//!   trajectory from the root (tree path plus rollout). Siblings share the path to their parent, so
//!   comparing them on whole returns or on returns from their own step onward is equivalent for
//!   dominance; whole returns keep one normalisation range for the entire tree.
//! - **Horizon.** With [`Horizon::TreePlusRollout`] a trajectory is the tree path (whose length
//!   grows as the tree deepens under a child) plus `rollout_depth` steps, so the returns of a
//!   much-visited child come from longer trajectories than those of a rarely visited sibling;
//!   with raw sums the much-visited child looks better on every objective at once, for its length
//!   alone. [`Horizon::Fixed`] gives every trajectory the same number of steps (the rollout
//!   fills up what the tree path leaves), so siblings are compared on equally long futures; a
//!   trajectory is shorter only when it reaches a terminal state or a state without actions.
//! - **Return scaling.** Equal step counts need not mean equal lengths when actions differ in
//!   size (motion primitives of different lengths take different numbers of samples).
//!   [`ReturnScaling::PerCost`] backs up the return divided by the trajectory's total
//!   [`Problem::step_cost`], a rate (reward per sample, per metre) that no longer grows with the
//!   length of the actions; [`ReturnScaling::Total`] (the default) backs up the plain sum.
//! - **Normalisation.** The bound assumes rewards in `[0, 1]`. With
//!   [`Normalization::MinMax`] (the default) each objective of a mean return is mapped by
//!   `(mean - min) / (max - min)`, where `min` and `max` are the smallest and largest returns of
//!   that objective seen so far in the search (raw sums are stored; normalisation is applied when
//!   computing the bound). If all returns of an objective are equal its normalised means are 0.
//!   [`Normalization::None`] uses raw means, for problems whose returns already lie in `[0, 1]`.
//! - **Arena tree.** Nodes live in one `Vec`, addressed by [`NodeId`]; the children of a node are
//!   contiguous, so the selection loop walks contiguous memory. The tree's buffers are kept across
//!   searches and reused.
//! - **Non-finite rewards** (a documented rule, not an error): if a trajectory's return has a NaN
//!   or infinite component, that component is replaced by the smallest finite return seen so far
//!   for that objective (0 if none yet), so it counts as the worst outcome; the count is reported in
//!   [`SearchResult::non_finite_returns`]. No NaN ever enters the statistics.
//! - **Budget.** An iteration cap always applies, so a search terminates even with a clock that
//!   never advances; a wall-time limit, checked before each iteration through the injected
//!   [`Clock`], may stop it earlier.

use crate::bandit::pareto_ucb_bonus;
use crate::chooser::{Candidates, ChildChooser};
use crate::pareto::non_dominated_into;
use crate::random::uniform_index;
use alloc::vec;
use alloc::vec::Vec;
use core::fmt;
use core::time::Duration;
use rand_core::RngCore;

/// A sequential decision problem with vector rewards.
///
/// `D` = [`n_objectives`](Problem::n_objectives) objectives, all maximised. The search calls
/// [`begin_trajectory`](Problem::begin_trajectory) at the start of every iteration, then
/// [`step`](Problem::step) along the tree path, then [`begin_rollout`](Problem::begin_rollout),
/// then `step` along the rollout, in order, so `step` may keep per-trajectory state in `self`
/// (for example sequential GP conditioning along a path).
///
/// Every tree step of an iteration is an edge of the search tree: the same sequence of actions
/// from the root always reaches the same node, and the tree path of an iteration extends a path
/// some earlier iteration took by at most one new edge. A problem whose step is expensive and
/// deterministic may therefore cache per tree path what its steps computed (bounded in memory)
/// and reuse it in later iterations; `begin_rollout` tells it where the cacheable part ends.
pub trait Problem {
    /// A state of the problem (the search clones it along each trajectory).
    type State: Clone;
    /// An action (stored in the tree, one per node).
    type Action: Clone;

    /// The number of objectives `D` of every reward vector.
    fn n_objectives(&self) -> usize;

    /// Appends the actions available in `state` to `actions` (which the caller has cleared).
    /// No actions means the trajectory ends there.
    fn actions(&self, state: &Self::State, actions: &mut Vec<Self::Action>);

    /// Applies `action` in `state`, writes the `D` rewards of the step into `reward` (length `D`,
    /// zeroed by the caller) and returns the next state.
    fn step(
        &mut self,
        state: &Self::State,
        action: &Self::Action,
        reward: &mut [f64],
    ) -> Self::State;

    /// Called with the root state before each trajectory; resets per-trajectory state.
    fn begin_trajectory(&mut self, root: &Self::State) {
        let _ = root;
    }

    /// Called once per iteration after the tree path (selection and expansion) and before the
    /// rollout, with the state the tree path reached, even when no rollout step follows. The
    /// steps after it are random rollout steps, not tree edges. Default: nothing.
    fn begin_rollout(&mut self, state: &Self::State) {
        let _ = state;
    }

    /// Whether no action may be taken from `state`. Default: never terminal.
    fn is_terminal(&self, state: &Self::State) -> bool {
        let _ = state;
        false
    }

    /// Whether the tree may not grow below `state` (the trajectory goes on as a rollout): a
    /// depth limit in the problem's own units, such as the samples a path has taken, besides
    /// [`SearchConfig::max_depth`] in steps. Default: never.
    fn ends_tree(&self, state: &Self::State) -> bool {
        let _ = state;
        false
    }

    /// The cost of taking `action` in `state` (for example the samples or metres it takes), used
    /// by [`ReturnScaling::PerCost`]; must be finite and non-negative. Default: 1 per step.
    fn step_cost(&self, state: &Self::State, action: &Self::Action) -> f64 {
        let _ = (state, action);
        1.0
    }
}

/// Chooses the actions of the simulation (rollout) phase.
pub trait RolloutPolicy<P: Problem> {
    /// The index in `actions` (never empty) of the action to take in `state`. An index out of
    /// range is replaced by a uniformly random one.
    fn choose<R: RngCore>(
        &mut self,
        problem: &P,
        state: &P::State,
        actions: &[P::Action],
        rng: &mut R,
    ) -> usize;
}

/// The paper's default policy: a uniformly random available action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UniformRollout;

impl<P: Problem> RolloutPolicy<P> for UniformRollout {
    fn choose<R: RngCore>(
        &mut self,
        _: &P,
        _: &P::State,
        actions: &[P::Action],
        rng: &mut R,
    ) -> usize {
        uniform_index(rng, actions.len())
    }
}

/// A source of elapsed time, injected so the core needs no operating system.
pub trait Clock {
    /// Time since an arbitrary fixed origin; must not decrease.
    fn now(&self) -> Duration;
}

/// A clock that never advances: only the iteration cap limits a search that uses it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoClock;

impl Clock for NoClock {
    fn now(&self) -> Duration {
        Duration::ZERO
    }
}

/// The operating system's monotonic clock.
#[cfg(feature = "std")]
#[derive(Clone, Copy, Debug)]
pub struct StdClock(std::time::Instant);

#[cfg(feature = "std")]
impl Default for StdClock {
    fn default() -> Self {
        Self(std::time::Instant::now())
    }
}

#[cfg(feature = "std")]
impl Clock for StdClock {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
}

/// How much a search may do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Budget {
    /// The most iterations a search runs (at least 1).
    pub max_iterations: u64,
    /// An optional wall-time limit, checked before every iteration.
    #[cfg_attr(feature = "serde", serde(default))]
    pub max_time: Option<Duration>,
}

impl Budget {
    /// At most `max_iterations` iterations.
    pub const fn iterations(max_iterations: u64) -> Self {
        Self {
            max_iterations,
            max_time: None,
        }
    }

    /// At most `max_iterations` iterations and at most `max_time` of wall time.
    pub const fn iterations_and_time(max_iterations: u64, max_time: Duration) -> Self {
        Self {
            max_iterations,
            max_time: Some(max_time),
        }
    }
}

/// How mean returns are scaled before the UCB bound is added (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Normalization {
    /// Per objective, by the minimum and maximum return seen so far in the search.
    #[default]
    MinMax,
    /// Raw means; use only when returns already lie in `[0, 1]`.
    None,
}

/// How long a trajectory (tree path plus rollout) is; see the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Horizon {
    /// The tree path, then [`SearchConfig::rollout_depth`] rollout steps: trajectories through
    /// deeper parts of the tree are longer.
    #[default]
    TreePlusRollout,
    /// Every trajectory has exactly this many steps (at least 1) unless it reaches a terminal
    /// state or a state without actions first. The tree is not expanded below this depth, and
    /// [`SearchConfig::rollout_depth`] is not used.
    Fixed(u32),
}

/// What a trajectory backs up; see the module docs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ReturnScaling {
    /// The sum of the step rewards.
    #[default]
    Total,
    /// The sum of the step rewards divided by the sum of their [`Problem::step_cost`]s (the sum
    /// itself when the costs add up to 0).
    PerCost,
}

/// Search parameters, checked by [`SearchConfig::validate`] (and by [`Search::new`]).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SearchConfig {
    /// Iterations and optional wall time.
    pub budget: Budget,
    /// The deepest tree node that may be expanded (the root has depth 0); `None` for no limit.
    pub max_depth: Option<u32>,
    /// The most steps of the rollout after the tree path ([`Horizon::TreePlusRollout`] only).
    pub rollout_depth: u32,
    /// How long a trajectory is.
    pub horizon: Horizon,
    /// Whether a trajectory backs up its total return or its return per unit of cost.
    pub return_scaling: ReturnScaling,
    /// Multiplies the exploration bonus; 1.0 is the paper's bound, 0 is greedy.
    pub exploration: f64,
    /// How mean returns are scaled before the bound is added.
    pub normalization: Normalization,
    /// Whether [`Search::advance`] keeps the chosen child's subtree as the next root.
    pub reuse_tree: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            budget: Budget::iterations(1000),
            max_depth: None,
            rollout_depth: 5,
            horizon: Horizon::TreePlusRollout,
            return_scaling: ReturnScaling::Total,
            exploration: 1.0,
            normalization: Normalization::MinMax,
            reuse_tree: false,
        }
    }
}

impl SearchConfig {
    /// Checks every invariant the search relies on.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.budget.max_iterations == 0 {
            return Err(ConfigError::ZeroIterations);
        }
        if self.budget.max_time == Some(Duration::ZERO) {
            return Err(ConfigError::ZeroTime);
        }
        if self.horizon == Horizon::Fixed(0) {
            return Err(ConfigError::ZeroHorizon);
        }
        if !(self.exploration.is_finite() && self.exploration >= 0.0) {
            return Err(ConfigError::InvalidExploration {
                value: self.exploration,
            });
        }
        Ok(())
    }
}

/// A search configuration that cannot be used.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ConfigError {
    /// `budget.max_iterations` was 0.
    ZeroIterations,
    /// `budget.max_time` was zero.
    ZeroTime,
    /// The problem has no objectives.
    ZeroObjectives,
    /// `horizon` was `Fixed(0)`.
    ZeroHorizon,
    /// `exploration` must be finite and non-negative.
    InvalidExploration {
        /// The value given.
        value: f64,
    },
    /// A normalisation range floor must hold one finite, non-negative value per objective.
    RangeFloor {
        /// Values given.
        len: usize,
        /// Objectives of the search.
        n_objectives: usize,
    },
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ZeroIterations => write!(f, "budget.max_iterations must be at least 1, got 0"),
            Self::ZeroTime => write!(f, "budget.max_time must be positive, got 0"),
            Self::ZeroObjectives => write!(f, "the number of objectives must be at least 1, got 0"),
            Self::ZeroHorizon => write!(f, "a fixed horizon must be at least 1 step, got 0"),
            Self::InvalidExploration { value } => {
                write!(
                    f,
                    "exploration must be finite and non-negative, got {value}"
                )
            }
            Self::RangeFloor { len, n_objectives } => write!(
                f,
                "a range floor must hold {n_objectives} finite, non-negative values (one per \
                 objective), got {len} values or a negative or non-finite one"
            ),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ConfigError {}

/// The index of a node in the search tree's arena. The root is always `NodeId(0)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The root of the tree.
    pub const ROOT: Self = Self(0);
}

/// Statistics of one child of the root after a search.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ChildStats<A> {
    /// The action that leads to the child.
    pub action: A,
    /// How many iterations went through the child.
    pub n_visits: u64,
    /// The mean (raw, not normalised) return vector of the trajectories through the child.
    pub mean_return: Vec<f64>,
}

/// What a search found.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SearchResult<A> {
    /// The index in `children` of the most visited child (the paper's choice), ties to the lower
    /// index; `None` if the root has no actions.
    pub best: Option<usize>,
    /// Every root child that was tried, in the tree's order. (A child never tried, possible only
    /// when the budget is smaller than the number of root actions, is left out.)
    pub children: Vec<ChildStats<A>>,
    /// Indices into `children` of the children whose mean return vectors are non-dominated:
    /// the root's Pareto set, for a caller to apply a preference.
    pub pareto_front: Vec<usize>,
    /// Iterations run.
    pub iterations: u64,
    /// Nodes in the tree after the search.
    pub n_nodes: usize,
    /// Trajectories whose return had a NaN or infinite component (see the module docs).
    pub non_finite_returns: u64,
    /// Trajectories that ended early: at a state that is not terminal but has no actions,
    /// before their horizon (a robot's path with no admissible primitive). With total returns
    /// such a trajectory sums fewer rewards than its siblings, so the count says how much of
    /// the search that implicit penalty touched.
    #[cfg_attr(feature = "serde", serde(default))]
    pub early_ends: u64,
}

impl<A> SearchResult<A> {
    /// The most visited root action.
    pub fn best_action(&self) -> Option<&A> {
        self.best.map(|index| &self.children[index].action)
    }

    /// The member of the Pareto front with the highest mean return in `objective` (ties to the
    /// lower index), e.g. the most informative Pareto-optimal action.
    pub fn best_in_front_by(&self, objective: usize) -> Option<usize> {
        let mut best: Option<usize> = None;
        for &index in &self.pareto_front {
            let value = self.children[index].mean_return.get(objective).copied()?;
            if best.is_none_or(|b| value > self.children[b].mean_return[objective]) {
                best = Some(index);
            }
        }
        best
    }

    /// The member of the Pareto front with the most visits (ties to the lower index): a
    /// Pareto-optimal action whose mean returns rest on the most trajectories.
    pub fn most_visited_in_front(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for &index in &self.pareto_front {
            if best.is_none_or(|b| self.children[index].n_visits > self.children[b].n_visits) {
                best = Some(index);
            }
        }
        best
    }
}

/// Children not yet listed (the node was never reached with expansion allowed).
const UNLISTED: u32 = u32::MAX;

#[derive(Clone, Copy, Debug)]
struct Node {
    first_child: u32,
    n_children: u32,
    n_expanded: u32,
    n_visits: u32,
}

impl Node {
    const NEW: Self = Self {
        first_child: 0,
        n_children: UNLISTED,
        n_expanded: 0,
        n_visits: 0,
    };
}

/// A Pareto MCTS search over problems with actions of type `A`, with its tree and scratch
/// buffers.
///
/// ```
/// use pmcts_core::search::{Problem, Search, SearchConfig, Budget};
/// use rand_chacha::ChaCha8Rng;
/// use rand_core::SeedableRng;
///
/// /// Walk on a line for three steps: objective 0 likes going right, objective 1 likes going left.
/// struct Line;
/// impl Problem for Line {
///     type State = (i32, u32);
///     type Action = i32;
///     fn n_objectives(&self) -> usize { 2 }
///     fn actions(&self, state: &(i32, u32), actions: &mut Vec<i32>) {
///         if state.1 < 3 { actions.extend([-1, 0, 1]); }
///     }
///     fn step(&mut self, state: &(i32, u32), action: &i32, reward: &mut [f64]) -> (i32, u32) {
///         reward[0] = f64::from(*action);
///         reward[1] = -f64::from(*action);
///         (state.0 + action, state.1 + 1)
///     }
/// }
///
/// let config = SearchConfig { budget: Budget::iterations(500), ..SearchConfig::default() };
/// let mut search = Search::new(config, 2).unwrap();
/// let result = search.run(&mut Line, &(0, 0), &mut ChaCha8Rng::seed_from_u64(1));
/// assert_eq!(result.children.len(), 3);
/// // Every root action is Pareto-optimal: the objectives are in direct conflict.
/// assert_eq!(result.pareto_front.len(), 3);
/// ```
#[derive(Clone, Debug)]
pub struct Search<A> {
    config: SearchConfig,
    n_objectives: usize,
    nodes: Vec<Node>,
    /// Row-major per node: `reward_sums[i * D..(i + 1) * D]`.
    reward_sums: Vec<f64>,
    /// The action leading to node `i` is `incoming[i - 1]` (the root has none).
    incoming: Vec<A>,
    return_min: Vec<f64>,
    return_max: Vec<f64>,
    /// The smallest range of each objective that min-max normalisation divides by.
    range_floor: Vec<f64>,
    has_returns: bool,
    scratch: Scratch<A>,
}

#[derive(Clone, Debug)]
struct Scratch<A> {
    path: Vec<u32>,
    actions: Vec<A>,
    step_reward: Vec<f64>,
    trajectory_return: Vec<f64>,
    trajectory_cost: f64,
    /// Whether the current trajectory ended at a state without actions before its horizon.
    early_end: bool,
    norm_offset: Vec<f64>,
    norm_scale: Vec<f64>,
    ucb: Vec<f64>,
    means: Vec<f64>,
    front: Vec<usize>,
}

impl<A: Clone> Search<A> {
    /// A search for problems with `n_objectives` objectives; fails if the configuration is
    /// invalid. Once built, a search never fails.
    pub fn new(config: SearchConfig, n_objectives: usize) -> Result<Self, ConfigError> {
        config.validate()?;
        if n_objectives == 0 {
            return Err(ConfigError::ZeroObjectives);
        }
        let mut search = Self {
            config,
            n_objectives,
            nodes: Vec::new(),
            reward_sums: Vec::new(),
            incoming: Vec::new(),
            return_min: vec![0.0; n_objectives],
            return_max: vec![0.0; n_objectives],
            range_floor: vec![0.0; n_objectives],
            has_returns: false,
            scratch: Scratch {
                path: Vec::new(),
                actions: Vec::new(),
                step_reward: vec![0.0; n_objectives],
                trajectory_return: vec![0.0; n_objectives],
                trajectory_cost: 0.0,
                early_end: false,
                norm_offset: vec![0.0; n_objectives],
                norm_scale: vec![1.0; n_objectives],
                ucb: Vec::new(),
                means: Vec::new(),
                front: Vec::new(),
            },
        };
        search.reset();
        Ok(search)
    }

    /// The configuration.
    pub fn config(&self) -> &SearchConfig {
        &self.config
    }

    /// Changes the budget of the next searches (an online planner's per-call iteration or
    /// wall-time budget); the tree is kept.
    ///
    /// # Errors
    /// [`ConfigError::ZeroIterations`] or [`ConfigError::ZeroTime`], leaving the budget as it
    /// was.
    pub fn set_budget(&mut self, budget: Budget) -> Result<(), ConfigError> {
        let config = SearchConfig {
            budget,
            ..self.config
        };
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// Sets the smallest range that [`Normalization::MinMax`] divides each objective by:
    /// `(mean - min) / max(max - min, floor)`. With a floor, an objective whose returns barely
    /// differ (pure noise early in a mission) keeps a small normalised spread instead of being
    /// stretched over `[0, 1]` against the exploration bonus. Default: 0 for every objective
    /// (the plain min-max stretch); kept across searches and [`reset`](Self::reset).
    ///
    /// # Errors
    /// [`ConfigError::RangeFloor`] when `floor` does not hold one finite, non-negative value
    /// per objective, leaving the floor as it was.
    pub fn set_range_floor(&mut self, floor: &[f64]) -> Result<(), ConfigError> {
        if floor.len() != self.n_objectives || floor.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
            return Err(ConfigError::RangeFloor {
                len: floor.len(),
                n_objectives: self.n_objectives,
            });
        }
        self.range_floor.copy_from_slice(floor);
        Ok(())
    }

    /// The range floor of each objective (see [`set_range_floor`](Self::set_range_floor)).
    pub fn range_floor(&self) -> &[f64] {
        &self.range_floor
    }

    /// The number of objectives `D`.
    pub fn n_objectives(&self) -> usize {
        self.n_objectives
    }

    /// The number of nodes in the tree (at least 1, the root).
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// How many iterations went through `node`, or `None` if there is no such node.
    pub fn n_visits(&self, node: NodeId) -> Option<u64> {
        self.nodes
            .get(node.0 as usize)
            .map(|n| u64::from(n.n_visits))
    }

    /// Empties the tree (keeping its allocations) and forgets the normalisation range.
    pub fn reset(&mut self) {
        self.nodes.clear();
        self.reward_sums.clear();
        self.incoming.clear();
        self.nodes.push(Node::NEW);
        self.reward_sums.resize(self.n_objectives, 0.0);
        self.has_returns = false;
    }

    /// Runs a search from `root` with the default policies: uniform child chooser, uniformly
    /// random rollouts, and the operating system's clock for a time budget.
    #[cfg(feature = "std")]
    pub fn run<P, R>(&mut self, problem: &mut P, root: &P::State, rng: &mut R) -> SearchResult<A>
    where
        P: Problem<Action = A>,
        R: RngCore,
    {
        self.run_with(
            problem,
            root,
            &mut crate::chooser::Uniform,
            &mut UniformRollout,
            &StdClock::default(),
            rng,
        )
    }

    /// Runs a search from `root` with the given chooser, rollout policy and clock.
    ///
    /// If the tree holds a subtree kept by [`advance`](Self::advance), the search continues it;
    /// `root` must then be the state that subtree's root stands for.
    ///
    /// # Panics
    ///
    /// If `problem.n_objectives()` differs from the search's (a programming error).
    pub fn run_with<P, C, Ro, K, R>(
        &mut self,
        problem: &mut P,
        root: &P::State,
        chooser: &mut C,
        rollout: &mut Ro,
        clock: &K,
        rng: &mut R,
    ) -> SearchResult<A>
    where
        P: Problem<Action = A>,
        C: ChildChooser,
        Ro: RolloutPolicy<P>,
        K: Clock,
        R: RngCore,
    {
        assert_eq!(
            problem.n_objectives(),
            self.n_objectives,
            "the problem's number of objectives differs from the search's"
        );
        let start = clock.now();
        let mut iterations = 0;
        let mut non_finite_returns = 0;
        let mut early_ends = 0;
        while iterations < self.config.budget.max_iterations {
            if let Some(limit) = self.config.budget.max_time
                && clock.now().saturating_sub(start) >= limit
            {
                break;
            }
            if !self.iterate(problem, root, chooser, rollout, rng) {
                non_finite_returns += 1;
            }
            if self.scratch.early_end {
                early_ends += 1;
            }
            iterations += 1;
        }
        let mut result = self.result(iterations, non_finite_returns);
        result.early_ends = early_ends;
        result
    }

    /// Keeps the subtree of the root child `child_index` (an index into the last result's
    /// `children`) as the new root, if the configuration asks for tree reuse; otherwise, or if
    /// there is no such child, empties the tree. Returns whether a subtree was kept.
    pub fn advance(&mut self, child_index: usize) -> bool {
        let root = self.nodes[0];
        let listed = root.n_children != UNLISTED;
        if !self.config.reuse_tree || !listed || child_index >= root.n_expanded as usize {
            self.reset();
            return false;
        }
        let kept_root = root.first_child + child_index as u32;
        let d = self.n_objectives;
        let mut nodes = Vec::with_capacity(self.nodes.len());
        let mut reward_sums = Vec::with_capacity(self.reward_sums.len());
        let mut incoming = Vec::with_capacity(self.incoming.len());
        // Breadth first: when a node is processed its children get one contiguous block.
        let mut order: Vec<u32> = vec![kept_root];
        let mut position = 0;
        while position < order.len() {
            let old = order[position];
            let mut node = self.nodes[old as usize];
            if node.n_children != UNLISTED {
                let new_first = (order.len()) as u32;
                for child in node.first_child..node.first_child + node.n_children {
                    order.push(child);
                }
                node.first_child = new_first;
            }
            nodes.push(node);
            let old_index = old as usize;
            reward_sums.extend_from_slice(&self.reward_sums[old_index * d..(old_index + 1) * d]);
            if position > 0 {
                incoming.push(self.incoming[old_index - 1].clone());
            }
            position += 1;
        }
        self.nodes = nodes;
        self.reward_sums = reward_sums;
        self.incoming = incoming;
        true
    }

    /// One iteration; returns false if the trajectory's return was not finite.
    fn iterate<P, C, Ro, R>(
        &mut self,
        problem: &mut P,
        root: &P::State,
        chooser: &mut C,
        rollout: &mut Ro,
        rng: &mut R,
    ) -> bool
    where
        P: Problem<Action = A>,
        C: ChildChooser,
        Ro: RolloutPolicy<P>,
        R: RngCore,
    {
        self.prepare_normalization();
        problem.begin_trajectory(root);
        let mut state = root.clone();
        self.scratch.trajectory_return.fill(0.0);
        self.scratch.trajectory_cost = 0.0;
        self.scratch.early_end = false;
        self.scratch.path.clear();
        self.scratch.path.push(0);
        let mut node = 0usize;
        let mut depth = 0u32;
        let (max_depth, rollout_steps) = match self.config.horizon {
            Horizon::TreePlusRollout => (self.config.max_depth, None),
            Horizon::Fixed(steps) => (
                Some(self.config.max_depth.map_or(steps, |max| max.min(steps))),
                Some(steps),
            ),
        };

        // Selection and expansion.
        loop {
            if problem.is_terminal(&state)
                || max_depth.is_some_and(|max| depth >= max)
                || problem.ends_tree(&state)
            {
                break;
            }
            if self.nodes[node].n_children == UNLISTED && !self.list_children(node, problem, &state)
            {
                break;
            }
            let Node {
                first_child,
                n_children,
                n_expanded,
                ..
            } = self.nodes[node];
            if n_children == 0 {
                // Not terminal (checked above), yet nothing to do: the trajectory ends here.
                self.scratch.early_end = true;
                break;
            }
            let expanding = n_expanded < n_children;
            let child = if expanding {
                let pick =
                    n_expanded + uniform_index(rng, (n_children - n_expanded) as usize) as u32;
                let (a, b) = (
                    (first_child + n_expanded) as usize,
                    (first_child + pick) as usize,
                );
                self.incoming.swap(a - 1, b - 1);
                self.nodes[node].n_expanded += 1;
                a
            } else {
                self.select(node, chooser, rng)
            };
            state = self.step(problem, &state, child);
            self.scratch.path.push(child as u32);
            node = child;
            depth += 1;
            if expanding {
                break;
            }
        }

        // Simulation: a fixed horizon fills up what the tree path left.
        problem.begin_rollout(&state);
        let rollout_steps = rollout_steps.map_or(self.config.rollout_depth, |steps| {
            steps.saturating_sub(depth)
        });
        for _ in 0..rollout_steps {
            if problem.is_terminal(&state) {
                break;
            }
            self.scratch.actions.clear();
            problem.actions(&state, &mut self.scratch.actions);
            let n_actions = self.scratch.actions.len();
            if n_actions == 0 {
                self.scratch.early_end = true;
                break;
            }
            let mut index = rollout.choose(problem, &state, &self.scratch.actions, rng);
            if index >= n_actions {
                index = uniform_index(rng, n_actions);
            }
            self.scratch.step_reward.fill(0.0);
            if self.config.return_scaling == ReturnScaling::PerCost {
                self.scratch.trajectory_cost +=
                    problem.step_cost(&state, &self.scratch.actions[index]);
            }
            state = problem.step(
                &state,
                &self.scratch.actions[index],
                &mut self.scratch.step_reward,
            );
            add_assign(
                &mut self.scratch.trajectory_return,
                &self.scratch.step_reward,
            );
        }

        // Backpropagation.
        let cost = self.scratch.trajectory_cost;
        if self.config.return_scaling == ReturnScaling::PerCost && cost > 0.0 {
            for value in &mut self.scratch.trajectory_return {
                *value /= cost;
            }
        }
        let finite = self.sanitize_return();
        self.record_return_range();
        let d = self.n_objectives;
        for &id in &self.scratch.path {
            let id = id as usize;
            let node = &mut self.nodes[id];
            node.n_visits = node.n_visits.saturating_add(1);
            add_assign(
                &mut self.reward_sums[id * d..(id + 1) * d],
                &self.scratch.trajectory_return,
            );
        }
        finite
    }

    /// Steps the problem into `child` and adds the step's reward to the trajectory's return.
    fn step<P: Problem<Action = A>>(
        &mut self,
        problem: &mut P,
        state: &P::State,
        child: usize,
    ) -> P::State {
        self.scratch.step_reward.fill(0.0);
        let action = &self.incoming[child - 1];
        if self.config.return_scaling == ReturnScaling::PerCost {
            self.scratch.trajectory_cost += problem.step_cost(state, action);
        }
        let next = problem.step(state, action, &mut self.scratch.step_reward);
        add_assign(
            &mut self.scratch.trajectory_return,
            &self.scratch.step_reward,
        );
        next
    }

    /// Lists the actions of `node` as unvisited children; false if the arena is full.
    fn list_children<P: Problem<Action = A>>(
        &mut self,
        node: usize,
        problem: &P,
        state: &P::State,
    ) -> bool {
        self.scratch.actions.clear();
        problem.actions(state, &mut self.scratch.actions);
        let first = self.nodes.len();
        let count = self.scratch.actions.len();
        if first + count >= UNLISTED as usize {
            return false;
        }
        self.nodes.extend(core::iter::repeat_n(Node::NEW, count));
        self.reward_sums
            .resize((first + count) * self.n_objectives, 0.0);
        self.incoming.append(&mut self.scratch.actions);
        self.nodes[node].first_child = first as u32;
        self.nodes[node].n_children = count as u32;
        true
    }

    /// Pareto UCB selection among the (all visited) children of `node`.
    fn select<C: ChildChooser, R: RngCore>(
        &mut self,
        node: usize,
        chooser: &mut C,
        rng: &mut R,
    ) -> usize {
        let Node {
            first_child,
            n_children,
            ..
        } = self.nodes[node];
        let first = first_child as usize;
        let count = n_children as usize;
        let d = self.n_objectives;
        let children = &self.nodes[first..first + count];
        let n_total: u64 = children.iter().map(|c| u64::from(c.n_visits)).sum();
        let scratch = &mut self.scratch;
        scratch.ucb.clear();
        scratch.means.clear();
        for (offset, child) in children.iter().enumerate() {
            let n_visits = u64::from(child.n_visits.max(1));
            let bonus = self.config.exploration * pareto_ucb_bonus(n_total, n_visits, d);
            let sums = &self.reward_sums[(first + offset) * d..(first + offset + 1) * d];
            let scales = scratch.norm_offset.iter().zip(&scratch.norm_scale);
            for (&sum, (&offset, &scale)) in sums.iter().zip(scales) {
                let normalized = (sum / n_visits as f64 - offset) * scale;
                scratch.means.push(normalized);
                scratch.ucb.push(normalized + bonus);
            }
        }
        non_dominated_into(&scratch.ucb, d, &mut scratch.front);
        let candidates = Candidates {
            indices: &scratch.front,
            ucb: &scratch.ucb,
            means: &scratch.means,
            n_objectives: d,
        };
        let mut chosen = chooser.choose(&candidates, rng);
        if scratch.front.binary_search(&chosen).is_err() {
            chosen = scratch.front[uniform_index(rng, scratch.front.len())];
        }
        first + chosen
    }

    fn prepare_normalization(&mut self) {
        let scratch = &mut self.scratch;
        match self.config.normalization {
            Normalization::MinMax if self.has_returns => {
                for objective in 0..self.n_objectives {
                    let range = (self.return_max[objective] - self.return_min[objective])
                        .max(self.range_floor[objective]);
                    scratch.norm_offset[objective] = self.return_min[objective];
                    scratch.norm_scale[objective] = if range > 0.0 { 1.0 / range } else { 0.0 };
                }
            }
            _ => {
                scratch.norm_offset.fill(0.0);
                scratch.norm_scale.fill(1.0);
            }
        }
    }

    /// Replaces non-finite components of the return by the worst return seen (see module docs).
    fn sanitize_return(&mut self) -> bool {
        let mut finite = true;
        for (objective, value) in self.scratch.trajectory_return.iter_mut().enumerate() {
            if !value.is_finite() {
                finite = false;
                *value = if self.has_returns {
                    self.return_min[objective]
                } else {
                    0.0
                };
            }
        }
        finite
    }

    fn record_return_range(&mut self) {
        let value = &self.scratch.trajectory_return;
        if self.has_returns {
            for ((min, max), &v) in self
                .return_min
                .iter_mut()
                .zip(&mut self.return_max)
                .zip(value)
            {
                *min = min.min(v);
                *max = max.max(v);
            }
        } else {
            self.return_min.copy_from_slice(value);
            self.return_max.copy_from_slice(value);
            self.has_returns = true;
        }
    }

    fn result(&self, iterations: u64, non_finite_returns: u64) -> SearchResult<A> {
        let root = self.nodes[0];
        let d = self.n_objectives;
        let mut children = Vec::new();
        if root.n_children != UNLISTED {
            for child in root.first_child..root.first_child + root.n_expanded {
                let index = child as usize;
                let n_visits = u64::from(self.nodes[index].n_visits);
                if n_visits == 0 {
                    continue;
                }
                let mean_return = self.reward_sums[index * d..(index + 1) * d]
                    .iter()
                    .map(|&s| s / n_visits as f64)
                    .collect();
                children.push(ChildStats {
                    action: self.incoming[index - 1].clone(),
                    n_visits,
                    mean_return,
                });
            }
        }
        let mut best: Option<usize> = None;
        for (index, child) in children.iter().enumerate() {
            if best.is_none_or(|b| child.n_visits > children[b].n_visits) {
                best = Some(index);
            }
        }
        let means: Vec<f64> = children
            .iter()
            .flat_map(|c| c.mean_return.iter().copied())
            .collect();
        let mut pareto_front = Vec::new();
        non_dominated_into(&means, d, &mut pareto_front);
        SearchResult {
            best,
            children,
            pareto_front,
            iterations,
            n_nodes: self.nodes.len(),
            non_finite_returns,
            early_ends: 0,
        }
    }
}

#[inline]
fn add_assign(sum: &mut [f64], value: &[f64]) {
    for (s, &v) in sum.iter_mut().zip(value) {
        *s += v;
    }
}
