//! What a search keeps of the states its tree steps reached: nothing ([`OpenLoop`], the
//! default), or every tried node's state, step reward and step cost ([`ClosedLoop`]), for
//! problems whose steps depend on the state and the action alone.

use crate::search::tree::NodeId;
use alloc::vec::Vec;

mod sealed {
    /// Only this crate's stores implement [`StateStore`](super::StateStore).
    pub trait Sealed {}
}

/// What a [`Search`](crate::search::Search) keeps of the states of its tree's nodes:
/// [`OpenLoop`] or [`ClosedLoop`]. Sealed: the search's results rest on what its two
/// implementations do.
pub trait StateStore: sealed::Sealed {
    /// Forgets every node's state.
    #[doc(hidden)]
    fn forget(&mut self);
}

/// A [`StateStore`] for problems with states of type `S`.
pub trait StateStoreFor<S>: StateStore {
    /// The state, the `d` step rewards and the step cost kept for `node`, if any.
    #[doc(hidden)]
    fn kept(&self, node: NodeId, d: usize) -> Option<(&S, &[f64], f64)>;

    /// Keeps the state the step into `node` reached, with its `d` rewards (`reward.len()`) and
    /// its cost.
    #[doc(hidden)]
    fn keep(&mut self, node: NodeId, state: &S, reward: &[f64], cost: f64);
}

/// The default: a search keeps no states and steps the problem along the whole tree path in
/// every iteration, so a problem's rewards may depend on the whole trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpenLoop;

impl sealed::Sealed for OpenLoop {}

impl StateStore for OpenLoop {
    #[inline(always)]
    fn forget(&mut self) {}
}

impl<S> StateStoreFor<S> for OpenLoop {
    #[inline(always)]
    fn kept(&self, _: NodeId, _: usize) -> Option<(&S, &[f64], f64)> {
        None
    }

    #[inline(always)]
    fn keep(&mut self, _: NodeId, _: &S, _: &[f64], _: f64) {}
}

/// A search that keeps, for every node its tree path has stepped into, the state the step
/// reached, its reward vector and its [`step_cost`](crate::search::Problem::step_cost), and in
/// later iterations adds them up instead of calling [`step`](crate::search::Problem::step)
/// again (see [`Search::closed_loop`](crate::search::Search::closed_loop)).
///
/// About `size_of::<S>() + 8 * (D + 2)` bytes per tried node, in buffers kept across searches.
#[derive(Clone, Debug)]
pub struct ClosedLoop<S> {
    /// `states[i]`: the state the step into node `i` reached, if kept.
    states: Vec<Option<S>>,
    /// Row-major per node, `D` values each: the step rewards of the step into the node.
    rewards: Vec<f64>,
    /// The step cost of the step into each node.
    costs: Vec<f64>,
}

impl<S> ClosedLoop<S> {
    /// No states kept.
    pub(crate) fn new() -> Self {
        Self {
            states: Vec::new(),
            rewards: Vec::new(),
            costs: Vec::new(),
        }
    }

    /// The number of nodes whose state is kept.
    pub(crate) fn n_kept(&self) -> usize {
        self.states.iter().filter(|state| state.is_some()).count()
    }
}

impl<S> sealed::Sealed for ClosedLoop<S> {}

impl<S> StateStore for ClosedLoop<S> {
    fn forget(&mut self) {
        self.states.clear();
        self.rewards.clear();
        self.costs.clear();
    }
}

impl<S: Clone> StateStoreFor<S> for ClosedLoop<S> {
    #[inline]
    fn kept(&self, node: NodeId, d: usize) -> Option<(&S, &[f64], f64)> {
        let i = node.index();
        let state = self.states.get(i)?.as_ref()?;
        Some((state, &self.rewards[i * d..][..d], self.costs[i]))
    }

    #[inline]
    fn keep(&mut self, node: NodeId, state: &S, reward: &[f64], cost: f64) {
        let (i, d) = (node.index(), reward.len());
        if i >= self.states.len() {
            self.states.resize_with(i + 1, || None);
            self.rewards.resize((i + 1) * d, 0.0);
            self.costs.resize(i + 1, 0.0);
        }
        self.states[i] = Some(state.clone());
        self.rewards[i * d..][..d].copy_from_slice(reward);
        self.costs[i] = cost;
    }
}
