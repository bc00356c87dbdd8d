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
//!   A problem whose steps depend on the state and the action alone can use
//!   [`Search::closed_loop`] instead, which keeps each tried node's state and step rewards and
//!   steps the problem only into new nodes and along the rollout: the same results, bit for
//!   bit, with fewer steps.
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
//!
//! # Layout
//!
//! [`Search`] (this file) holds a search's state and runs the loop of iterations. Beside it:
//! `problem` (the traits a problem implements), `config` (the parameters and their
//! validation), `clock` (injected time), `tree` (the arena), `states` (what a closed-loop
//! search keeps per node), `iteration` (the steps of one iteration), `normalize` (the range of
//! returns seen) and `result` (what a search reports).

mod clock;
mod config;
mod iteration;
mod normalize;
mod problem;
mod result;
mod states;
mod tree;

#[cfg(feature = "std")]
pub use crate::search::clock::StdClock;
pub use crate::search::clock::{Clock, NoClock};
pub use crate::search::config::{
    Budget, ConfigError, Horizon, Normalization, ReturnScaling, SearchConfig,
};
pub use crate::search::problem::{Problem, RolloutPolicy, UniformRollout};
pub use crate::search::result::{ChildStats, SearchResult};
pub use crate::search::states::{ClosedLoop, OpenLoop, StateStore, StateStoreFor};
pub use crate::search::tree::NodeId;

use crate::chooser::ChildChooser;
use crate::search::iteration::Scratch;
use crate::search::normalize::ReturnRange;
use crate::search::tree::Tree;
use rand_core::RngCore;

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
///
/// `N` is what the search keeps of the states its tree path reached: nothing ([`OpenLoop`],
/// from [`new`](Search::new)), or, for problems whose steps depend on the state and the action
/// alone, every tried node's state and step reward ([`ClosedLoop`], from
/// [`closed_loop`](Search::closed_loop)).
#[derive(Clone, Debug)]
pub struct Search<A, N = OpenLoop> {
    config: SearchConfig,
    tree: Tree<A>,
    /// The returns seen, for normalisation and the non-finite rule.
    returns: ReturnRange,
    scratch: Scratch<A>,
    /// The states kept per node (none in an open-loop search).
    states: N,
}

impl<A: Clone> Search<A> {
    /// A search for problems with `n_objectives` objectives; fails if the configuration is
    /// invalid. Once built, a search never fails.
    ///
    /// The search is open loop: every iteration steps the problem from the root along its whole
    /// tree path, so a problem's rewards may depend on the whole trajectory.
    pub fn new(config: SearchConfig, n_objectives: usize) -> Result<Self, ConfigError> {
        Self::with_states(config, n_objectives, OpenLoop)
    }
}

impl<A: Clone, S: Clone> Search<A, ClosedLoop<S>> {
    /// A search that keeps, for every node its tree path has stepped into, the state, step
    /// rewards and step cost the step reached, and steps the problem only from the first node
    /// of a tree path it has not stepped into before (the new node of an expansion) and along
    /// the rollout; fails as [`new`](Search::new) does.
    ///
    /// For a problem whose [`step`](Problem::step) and [`step_cost`](Problem::step_cost) give
    /// the same next state, rewards and cost for the same state and action, whatever came
    /// before in the trajectory (so [`begin_trajectory`](Problem::begin_trajectory) resets
    /// nothing they read), its results are bit for bit those of the open-loop search of
    /// [`new`](Search::new), with fewer steps. For a problem whose rewards depend on the path
    /// (information gain along a path: a place observed earlier is worth less later) they are
    /// not: such a problem needs the open-loop search.
    ///
    /// [`advance`](Search::advance) keeps the subtree but forgets its states: the next search
    /// steps from the root it is given, as an open-loop search would.
    ///
    /// "Closed loop" is meant as in MCTS (each tree node stands for a state), not as a robot's
    /// loop of planning, acting and observing.
    ///
    /// ```
    /// use pmcts_core::search::{Budget, Problem, Search, SearchConfig};
    /// use rand_chacha::ChaCha8Rng;
    /// use rand_core::SeedableRng;
    ///
    /// /// A walk on a line: each step's rewards depend on the position and the step alone.
    /// struct Line;
    /// impl Problem for Line {
    ///     type State = i32;
    ///     type Action = i32;
    ///     fn n_objectives(&self) -> usize { 2 }
    ///     fn actions(&self, _: &i32, actions: &mut Vec<i32>) { actions.extend([-1, 1]); }
    ///     fn step(&mut self, x: &i32, step: &i32, reward: &mut [f64]) -> i32 {
    ///         reward[0] = f64::from(x + step);
    ///         reward[1] = -f64::from((x + step).abs());
    ///         x + step
    ///     }
    /// }
    ///
    /// let config = SearchConfig { budget: Budget::iterations(300), ..SearchConfig::default() };
    /// let mut closed = Search::closed_loop(config, 2)?;
    /// let mut open = Search::new(config, 2)?;
    /// let closed = closed.run(&mut Line, &0, &mut ChaCha8Rng::seed_from_u64(3));
    /// let open = open.run(&mut Line, &0, &mut ChaCha8Rng::seed_from_u64(3));
    /// assert_eq!(closed, open);
    /// # Ok::<(), pmcts_core::search::ConfigError>(())
    /// ```
    pub fn closed_loop(config: SearchConfig, n_objectives: usize) -> Result<Self, ConfigError> {
        Self::with_states(config, n_objectives, ClosedLoop::new())
    }

    /// The number of nodes whose state the search keeps.
    pub fn n_states_kept(&self) -> usize {
        self.states.n_kept()
    }
}

impl<A: Clone, N: StateStore> Search<A, N> {
    /// A search keeping states in `states`; fails as [`new`](Search::new) does.
    fn with_states(
        config: SearchConfig,
        n_objectives: usize,
        states: N,
    ) -> Result<Self, ConfigError> {
        config.validate()?;
        if n_objectives == 0 {
            return Err(ConfigError::ZeroObjectives);
        }
        Ok(Self {
            config,
            tree: Tree::new(n_objectives),
            returns: ReturnRange::new(n_objectives),
            scratch: Scratch::new(n_objectives),
            states,
        })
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
        self.returns.set_floor(floor)
    }

    /// The range floor of each objective (see [`set_range_floor`](Self::set_range_floor)).
    pub fn range_floor(&self) -> &[f64] {
        self.returns.floor()
    }

    /// The number of objectives `D`.
    pub fn n_objectives(&self) -> usize {
        self.tree.n_objectives()
    }

    /// The number of nodes in the tree (at least 1, the root).
    pub fn n_nodes(&self) -> usize {
        self.tree.len()
    }

    /// How many iterations went through `node`, or `None` if there is no such node.
    pub fn n_visits(&self, node: NodeId) -> Option<u64> {
        self.tree.n_visits(node)
    }

    /// Empties the tree (keeping its allocations) and forgets the normalisation range (and,
    /// in a closed-loop search, the states).
    pub fn reset(&mut self) {
        self.tree.clear();
        self.returns.forget();
        self.states.forget();
    }

    /// Runs a search from `root` with the default policies: uniform child chooser, uniformly
    /// random rollouts, and the operating system's clock for a time budget.
    #[cfg(feature = "std")]
    pub fn run<P, R>(&mut self, problem: &mut P, root: &P::State, rng: &mut R) -> SearchResult<A>
    where
        P: Problem<Action = A>,
        N: StateStoreFor<P::State>,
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
        N: StateStoreFor<P::State>,
        C: ChildChooser,
        Ro: RolloutPolicy<P>,
        K: Clock,
        R: RngCore,
    {
        assert_eq!(
            problem.n_objectives(),
            self.n_objectives(),
            "the problem's number of objectives differs from the search's"
        );
        let (iterations, non_finite_returns, early_ends) = if self.n_objectives() == 2 {
            self.run_iterations::<2, P, C, Ro, K, R>(problem, root, chooser, rollout, clock, rng)
        } else {
            self.run_iterations::<0, P, C, Ro, K, R>(problem, root, chooser, rollout, clock, rng)
        };
        SearchResult::of_tree(&self.tree, iterations, non_finite_returns, early_ends)
    }

    /// The loop of iterations of [`run_with`](Self::run_with), compiled for `D` objectives (2,
    /// or 0 for any number: see the `iteration` module); returns the iterations run, those
    /// whose return was not finite and those that ended early.
    fn run_iterations<const D: usize, P, C, Ro, K, R>(
        &mut self,
        problem: &mut P,
        root: &P::State,
        chooser: &mut C,
        rollout: &mut Ro,
        clock: &K,
        rng: &mut R,
    ) -> (u64, u64, u64)
    where
        P: Problem<Action = A>,
        N: StateStoreFor<P::State>,
        C: ChildChooser,
        Ro: RolloutPolicy<P>,
        K: Clock,
        R: RngCore,
    {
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
            if !self.iterate::<D, P, C, Ro, R>(problem, root, chooser, rollout, rng) {
                non_finite_returns += 1;
            }
            if self.scratch.ended_early() {
                early_ends += 1;
            }
            iterations += 1;
        }
        (iterations, non_finite_returns, early_ends)
    }

    /// Keeps the subtree of the root child `child_index` (an index into the last result's
    /// `children`) as the new root, if the configuration asks for tree reuse; otherwise, or if
    /// there is no such child, empties the tree. Returns whether a subtree was kept.
    pub fn advance(&mut self, child_index: usize) -> bool {
        let root = self.tree.node(NodeId::ROOT);
        if !self.config.reuse_tree || !root.is_listed() || child_index >= root.n_expanded as usize {
            self.reset();
            return false;
        }
        self.tree.keep_subtree(root.child(child_index as u32));
        self.states.forget();
        true
    }
}
