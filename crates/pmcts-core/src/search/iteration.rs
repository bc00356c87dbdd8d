//! One search iteration as named steps (select and expand, roll out, backpropagate), with the
//! scratch buffers they reuse so that the loop does not allocate.
//!
//! The steps take the number of objectives as a const parameter `D`: a search with two
//! objectives runs them compiled for `D = 2`, so that every loop over the objectives has a
//! length known at compile time, and any other search for `D = 0`, the number read at run time
//! (see [`objectives`]). Both do the same floating-point operations in the same order.

use crate::bandit::{pareto_ucb_bonus_over, pareto_ucb_numerator_of_logs};
use crate::chooser::{Candidates, ChildChooser};
use crate::pareto::non_dominated_into;
use crate::random::uniform_index;
use crate::search::tree::{Node, NodeId, add_assign};
use crate::search::{Problem, ReturnScaling, RolloutPolicy, Search, StateStore, StateStoreFor};
use alloc::vec;
use alloc::vec::Vec;
use rand_core::RngCore;

/// The number of objectives of steps compiled for `D`: `D` itself, or `n_objectives` (the
/// search's, known at run time) for `D = 0`.
#[inline(always)]
pub(crate) const fn objectives<const D: usize>(n_objectives: usize) -> usize {
    if D == 0 { n_objectives } else { D }
}

/// The running totals of the current trajectory.
#[derive(Clone, Debug)]
struct Trajectory {
    /// The reward of the last step.
    step_reward: Vec<f64>,
    /// The sum of the step rewards so far.
    total_return: Vec<f64>,
    /// The sum of the step costs so far (kept with [`ReturnScaling::PerCost`] only).
    total_cost: f64,
    /// The cost of the last step (kept with [`ReturnScaling::PerCost`] only, else 0).
    step_cost: f64,
    /// Whether the trajectory ended at a state without actions before its horizon.
    ended_early: bool,
}

impl Trajectory {
    /// Takes `action` in `state` and adds its reward (and, when `per_cost`, its cost) to the
    /// totals; returns the next state.
    #[inline]
    fn step<const D: usize, P: Problem>(
        &mut self,
        problem: &mut P,
        state: &P::State,
        action: &P::Action,
        per_cost: bool,
    ) -> P::State {
        let d = objectives::<D>(self.step_reward.len());
        let step_reward = &mut self.step_reward[..d];
        step_reward.fill(0.0);
        if per_cost {
            self.step_cost = problem.step_cost(state, action);
            self.total_cost += self.step_cost;
        }
        let next = problem.step(state, action, step_reward);
        add_assign(&mut self.total_return[..d], step_reward);
        next
    }

    /// Adds the rewards and the cost of a step kept from an earlier iteration to the totals,
    /// as [`step`](Self::step) added them (the same operations, so the same bits).
    #[inline]
    fn replay<const D: usize>(&mut self, reward: &[f64], cost: f64, per_cost: bool) {
        let d = objectives::<D>(self.step_reward.len());
        if per_cost {
            self.total_cost += cost;
        }
        add_assign(&mut self.total_return[..d], &reward[..d]);
    }

    /// The rewards and the cost of the last step of [`step`](Self::step).
    #[inline]
    fn last_step<const D: usize>(&self) -> (&[f64], f64) {
        let d = objectives::<D>(self.step_reward.len());
        (&self.step_reward[..d], self.step_cost)
    }
}

/// `libm::log(n)` of the integers `n` below [`LogTable::LEN`], each computed the first time it is
/// asked for and kept (across searches too): the UCB bonus takes `ln n` of a visit total in every
/// selection, and the totals repeat.
#[derive(Clone, Debug, Default)]
struct LogTable {
    /// `logs[n] = libm::log(n as f64)`.
    logs: Vec<f64>,
}

impl LogTable {
    /// The integers the table keeps the logarithm of: `0..LEN` (32 KiB).
    const LEN: usize = 1 << 12;

    /// `libm::log(n as f64)`, the same bits.
    #[inline]
    fn log(&mut self, n: u64) -> f64 {
        match self.logs.get(n as usize) {
            Some(&log) => log,
            None => self.log_missing(n),
        }
    }

    /// [`log`](Self::log) of an `n` not in the table yet: fills it up to `n` if `n` is below
    /// [`LEN`](Self::LEN).
    #[cold]
    fn log_missing(&mut self, n: u64) -> f64 {
        if n as usize >= Self::LEN {
            return libm::log(n as f64);
        }
        let filled = self.logs.len() as u64;
        self.logs.extend((filled..=n).map(|k| libm::log(k as f64)));
        self.logs[n as usize]
    }
}

/// Buffers an iteration reuses.
#[derive(Clone, Debug)]
pub(crate) struct Scratch<A> {
    /// The tree path of the current iteration, root first.
    path: Vec<NodeId>,
    /// The actions of a node being listed or of a rollout step.
    actions: Vec<A>,
    trajectory: Trajectory,
    /// The normalisation of the current iteration: `(mean - offset) * scale` per objective.
    norm_offset: Vec<f64>,
    norm_scale: Vec<f64>,
    /// Per child of the node being selected from, row-major: normalised means and UCB vectors.
    means: Vec<f64>,
    ucb: Vec<f64>,
    /// The non-dominated children of the node being selected from.
    front: Vec<usize>,
    /// `ln D`, the part of the UCB bonus's numerator that every selection shares.
    log_n_objectives: f64,
    /// `ln n` of the visit totals seen so far.
    logs: LogTable,
}

impl<A> Scratch<A> {
    /// Empty buffers for `n_objectives` objectives.
    pub(crate) fn new(n_objectives: usize) -> Self {
        Self {
            path: Vec::new(),
            actions: Vec::new(),
            trajectory: Trajectory {
                step_reward: vec![0.0; n_objectives],
                total_return: vec![0.0; n_objectives],
                total_cost: 0.0,
                step_cost: 0.0,
                ended_early: false,
            },
            norm_offset: vec![0.0; n_objectives],
            norm_scale: vec![1.0; n_objectives],
            means: Vec::new(),
            ucb: Vec::new(),
            front: Vec::new(),
            log_n_objectives: libm::log(n_objectives as f64),
            logs: LogTable::default(),
        }
    }

    /// Whether the last iteration's trajectory ended at a state without actions before its
    /// horizon.
    #[inline]
    pub(crate) fn ended_early(&self) -> bool {
        self.trajectory.ended_early
    }

    /// Zeroes the trajectory's totals and starts its tree path at the root.
    #[inline]
    fn begin_trajectory(&mut self) {
        self.trajectory.total_return.fill(0.0);
        self.trajectory.total_cost = 0.0;
        self.trajectory.ended_early = false;
        self.path.clear();
        self.path.push(NodeId::ROOT);
    }
}

impl<A: Clone, N: StateStore> Search<A, N> {
    /// One iteration, compiled for `D` objectives (see [`objectives`]); returns false if the
    /// trajectory's return was not finite.
    #[inline]
    pub(crate) fn iterate<const D: usize, P, C, Ro, R>(
        &mut self,
        problem: &mut P,
        root: &P::State,
        chooser: &mut C,
        rollout: &mut Ro,
        rng: &mut R,
    ) -> bool
    where
        P: Problem<Action = A>,
        N: StateStoreFor<P::State>,
        C: ChildChooser,
        Ro: RolloutPolicy<P>,
        R: RngCore,
    {
        self.returns.normalization_into(
            self.config.normalization,
            &mut self.scratch.norm_offset,
            &mut self.scratch.norm_scale,
        );
        problem.begin_trajectory(root);
        let state = root.clone();
        self.scratch.begin_trajectory();
        let (state, depth) = self.select_expand::<D, _, _, _>(problem, state, chooser, rng);
        problem.begin_rollout(&state);
        let rollout_steps = self.config.rollout_steps(depth);
        self.rollout::<D, _, _, _>(problem, state, rollout_steps, rollout, rng);
        self.backpropagate::<D>()
    }

    /// Selection and expansion: from the root, descends by the chooser through fully expanded
    /// nodes and tries one untried child of the first node that has one, stepping the problem
    /// along (or, for a node whose step the state store kept, adding up what it kept); returns
    /// the state the tree path reached and its depth.
    #[inline]
    fn select_expand<const D: usize, P, C, R>(
        &mut self,
        problem: &mut P,
        mut state: P::State,
        chooser: &mut C,
        rng: &mut R,
    ) -> (P::State, u32)
    where
        P: Problem<Action = A>,
        N: StateStoreFor<P::State>,
        C: ChildChooser,
        R: RngCore,
    {
        let max_depth = self.config.tree_depth_limit();
        let per_cost = self.config.return_scaling == ReturnScaling::PerCost;
        let mut node = NodeId::ROOT;
        let mut depth = 0u32;
        while !(problem.is_terminal(&state)
            || max_depth.is_some_and(|max| depth >= max)
            || problem.ends_tree(&state))
        {
            let Some((child, expanded)) =
                self.next_child::<D, _, _, _>(node, problem, &state, chooser, rng)
            else {
                break;
            };
            let trajectory = &mut self.scratch.trajectory;
            let d = objectives::<D>(self.tree.n_objectives());
            state = if let Some((kept, reward, cost)) = self.states.kept(child, d) {
                trajectory.replay::<D>(reward, cost, per_cost);
                kept.clone()
            } else {
                let action = self.tree.incoming(child);
                let next = trajectory.step::<D, _>(problem, &state, action, per_cost);
                let (reward, cost) = trajectory.last_step::<D>();
                self.states.keep(child, &next, reward, cost);
                next
            };
            self.scratch.path.push(child);
            node = child;
            depth += 1;
            if expanded {
                break;
            }
        }
        (state, depth)
    }

    /// The child of `node` (reached in `state`, where the tree may grow) that the tree path
    /// takes next, listing the children first if needed: a newly tried child (`true`) while
    /// some are untried, else the chooser's pick. `None` if the tree path ends at `node`.
    #[inline]
    fn next_child<const D: usize, P, C, R>(
        &mut self,
        node: NodeId,
        problem: &P,
        state: &P::State,
        chooser: &mut C,
        rng: &mut R,
    ) -> Option<(NodeId, bool)>
    where
        P: Problem<Action = A>,
        C: ChildChooser,
        R: RngCore,
    {
        if !self.tree.node(node).is_listed() && !self.list_children(node, problem, state) {
            return None;
        }
        let Node {
            n_children,
            n_expanded,
            ..
        } = self.tree.node(node);
        if n_children == 0 {
            // Not terminal (checked by the caller), yet nothing to do: the trajectory ends here.
            self.scratch.trajectory.ended_early = true;
            return None;
        }
        if n_expanded < n_children {
            let pick = n_expanded + uniform_index(rng, (n_children - n_expanded) as usize) as u32;
            Some((self.tree.expand(node, pick), true))
        } else {
            Some((self.select::<D, _, _>(node, chooser, rng), false))
        }
    }

    /// Lists the actions of `node` as unvisited children; false if the arena is full.
    fn list_children<P: Problem<Action = A>>(
        &mut self,
        node: NodeId,
        problem: &P,
        state: &P::State,
    ) -> bool {
        self.scratch.actions.clear();
        problem.actions(state, &mut self.scratch.actions);
        self.tree.list_children(node, &mut self.scratch.actions)
    }

    /// Pareto UCB selection among the (all visited) children of `node`.
    fn select<const D: usize, C: ChildChooser, R: RngCore>(
        &mut self,
        node: NodeId,
        chooser: &mut C,
        rng: &mut R,
    ) -> NodeId {
        let d = objectives::<D>(self.tree.n_objectives());
        let parent = self.tree.node(node);
        let children = self.tree.children(&parent);
        let n_total: u64 = children.iter().map(|c| u64::from(c.n_visits)).sum();
        let scratch = &mut self.scratch;
        let log_n_total = scratch.logs.log(n_total);
        let numerator = pareto_ucb_numerator_of_logs(log_n_total, scratch.log_n_objectives);
        let n_values = children.len() * d;
        scratch.means.resize(n_values, 0.0);
        scratch.ucb.resize(n_values, 0.0);
        let (offset, scale) = (&scratch.norm_offset[..d], &scratch.norm_scale[..d]);
        let rows = (self.tree.children_mean_returns(&parent).chunks_exact(d))
            .zip(scratch.means.chunks_exact_mut(d))
            .zip(scratch.ucb.chunks_exact_mut(d));
        for (child, ((mean_returns, means), ucb)) in children.iter().zip(rows) {
            let n_visits = u64::from(child.n_visits.max(1));
            let bonus = self.config.exploration * pareto_ucb_bonus_over(numerator, n_visits);
            for objective in 0..d {
                let normalized = (mean_returns[objective] - offset[objective]) * scale[objective];
                means[objective] = normalized;
                ucb[objective] = normalized + bonus;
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
        parent.child(chosen as u32)
    }

    /// Simulation: up to `steps` steps of the rollout policy from `state`, until a terminal
    /// state or a state without actions.
    #[inline]
    fn rollout<const D: usize, P, Ro, R>(
        &mut self,
        problem: &mut P,
        mut state: P::State,
        steps: u32,
        rollout: &mut Ro,
        rng: &mut R,
    ) where
        P: Problem<Action = A>,
        Ro: RolloutPolicy<P>,
        R: RngCore,
    {
        let per_cost = self.config.return_scaling == ReturnScaling::PerCost;
        let scratch = &mut self.scratch;
        for _ in 0..steps {
            if problem.is_terminal(&state) {
                break;
            }
            scratch.actions.clear();
            problem.actions(&state, &mut scratch.actions);
            let n_actions = scratch.actions.len();
            if n_actions == 0 {
                scratch.trajectory.ended_early = true;
                break;
            }
            let mut index = rollout.choose(problem, &state, &scratch.actions, rng);
            if index >= n_actions {
                index = uniform_index(rng, n_actions);
            }
            let action = &scratch.actions[index];
            state = scratch
                .trajectory
                .step::<D, _>(problem, &state, action, per_cost);
        }
    }

    /// Backpropagation: scales the trajectory's return per cost if asked, replaces its
    /// non-finite components, widens the return range by it and adds it to every node on the
    /// tree path; false if the return was not finite.
    #[inline]
    fn backpropagate<const D: usize>(&mut self) -> bool {
        let d = objectives::<D>(self.tree.n_objectives());
        let trajectory = &mut self.scratch.trajectory;
        let cost = trajectory.total_cost;
        let total_return = &mut trajectory.total_return[..d];
        if self.config.return_scaling == ReturnScaling::PerCost && cost > 0.0 {
            for value in total_return.iter_mut() {
                *value /= cost;
            }
        }
        let finite = self.returns.sanitize(total_return);
        self.returns.record(total_return);
        // The tree path starts at the root.
        self.tree.record_root_visit(total_return);
        for &id in &self.scratch.path[1..] {
            self.tree.record_visit(id, total_return);
        }
        finite
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_table_gives_libm_bits_in_any_order_of_requests() {
        let mut table = LogTable::default();
        let requests = [7, 3, 0, 1, 4095, 4096, 12, 1_000_000, 4094, 2, 7];
        for n in requests {
            assert_eq!(
                table.log(n).to_bits(),
                libm::log(n as f64).to_bits(),
                "ln {n}"
            );
        }
        assert_eq!(
            table.logs.len(),
            LogTable::LEN,
            "filled up to 4095, no further"
        );
    }
}
