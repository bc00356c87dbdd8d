//! What a search reports: the root's children ([`ChildStats`]) and its Pareto set
//! ([`SearchResult`]).

use crate::pareto::non_dominated_into;
use crate::search::tree::{NodeId, Tree};
use alloc::vec::Vec;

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

impl<A: Clone> SearchResult<A> {
    /// The result of a search whose tree is `tree`, after `iterations` iterations of which
    /// `non_finite_returns` had a non-finite return and `early_ends` ended early.
    pub(crate) fn of_tree(
        tree: &Tree<A>,
        iterations: u64,
        non_finite_returns: u64,
        early_ends: u64,
    ) -> Self {
        let children = tried_root_children(tree);
        let best = most_visited(&children);
        let means: Vec<f64> = children
            .iter()
            .flat_map(|c| c.mean_return.iter().copied())
            .collect();
        let mut pareto_front = Vec::new();
        non_dominated_into(&means, tree.n_objectives(), &mut pareto_front);
        Self {
            best,
            children,
            pareto_front,
            iterations,
            n_nodes: tree.len(),
            non_finite_returns,
            early_ends,
        }
    }
}

/// The statistics of every root child that was tried, in the tree's order.
fn tried_root_children<A: Clone>(tree: &Tree<A>) -> Vec<ChildStats<A>> {
    let root = tree.node(NodeId::ROOT);
    let mut children = Vec::new();
    if root.is_listed() {
        for offset in 0..root.n_expanded {
            let child = root.child(offset);
            let n_visits = u64::from(tree.node(child).n_visits);
            if n_visits == 0 {
                continue;
            }
            let mean_return = tree
                .reward_sum(child)
                .iter()
                .map(|&s| s / n_visits as f64)
                .collect();
            children.push(ChildStats {
                action: tree.incoming(child).clone(),
                n_visits,
                mean_return,
            });
        }
    }
    children
}

/// The index of the most visited child, ties to the lower index; `None` if there is none.
fn most_visited<A>(children: &[ChildStats<A>]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (index, child) in children.iter().enumerate() {
        if best.is_none_or(|b| child.n_visits > children[b].n_visits) {
            best = Some(index);
        }
    }
    best
}
