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
//!
//! # Layout
//!
//! [`Search`] (this file) holds the tree and runs the loop of iterations. Beside it: `problem`
//! (the traits a problem implements), `config` (the parameters and their validation), `clock`
//! (injected time) and `result` (what a search reports).

mod clock;
mod config;
mod problem;
mod result;

#[cfg(feature = "std")]
pub use crate::search::clock::StdClock;
pub use crate::search::clock::{Clock, NoClock};
pub use crate::search::config::{
    Budget, ConfigError, Horizon, Normalization, ReturnScaling, SearchConfig,
};
pub use crate::search::problem::{Problem, RolloutPolicy, UniformRollout};
pub use crate::search::result::{ChildStats, SearchResult};

use crate::bandit::pareto_ucb_bonus;
use crate::chooser::{Candidates, ChildChooser};
use crate::pareto::non_dominated_into;
use crate::random::uniform_index;
use alloc::vec;
use alloc::vec::Vec;
use rand_core::RngCore;

/// The index of a node in the search tree's arena. The root is always `NodeId(0)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[repr(transparent)]
pub struct NodeId(pub u32);

impl NodeId {
    /// The root of the tree.
    pub const ROOT: Self = Self(0);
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
