//! Integration tests of pmcts-core: the paper's bandit theorems checked empirically, the search's
//! controls of its own biases, trajectory length and return scaling, properties of the
//! non-dominated set and the hypervolume, the search engine's behaviour, the tree-path contract
//! of `Problem::begin_rollout`, the closed-loop search against the open-loop one, and golden digests of fixed-seed runs. One test binary for the
//! crate: one link, not seven.

mod bandit_theorems;
mod closed_loop;
mod controls;
mod golden;
mod horizon;
mod pareto_properties;
mod search;
mod tree_path;
