//! The traits a problem implements to be searched: [`Problem`] (states, actions, vector rewards)
//! and [`RolloutPolicy`] (the actions of the simulation phase), with the paper's default policy.

use crate::random::uniform_index;
use alloc::vec::Vec;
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
/// and reuse it in later iterations; `begin_rollout` tells it where the cacheable part ends. A
/// problem whose steps depend on the state and the action alone needs no cache of its own:
/// [`Search::closed_loop`](crate::search::Search::closed_loop) keeps each tree node's state.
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
    /// [`SearchConfig::max_depth`](crate::search::SearchConfig::max_depth) in steps. Default:
    /// never.
    fn ends_tree(&self, state: &Self::State) -> bool {
        let _ = state;
        false
    }

    /// The cost of taking `action` in `state` (for example the samples or metres it takes), used
    /// by [`ReturnScaling::PerCost`](crate::search::ReturnScaling::PerCost); must be finite and
    /// non-negative. Default: 1 per step.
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
