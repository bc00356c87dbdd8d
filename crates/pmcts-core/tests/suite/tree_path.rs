//! The `Problem::begin_rollout` contract: once per iteration, between the tree path and the
//! rollout, and the tree paths it delimits are edges of the search tree (each iteration's tree
//! path extends an earlier iteration's by at most one new edge), so a problem may cache what its
//! steps computed per tree path.

use std::collections::BTreeSet;

use pmcts_core::search::{Budget, Horizon, Problem, Search, SearchConfig};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// A walk that logs, per iteration, the actions of its tree path and of its rollout.
#[derive(Default)]
struct Logged {
    branching: usize,
    /// `(tree path, rollout, begin_rollout calls)` per iteration.
    iterations: Vec<(Vec<usize>, Vec<usize>, u32)>,
    in_rollout: bool,
}

impl Problem for Logged {
    type State = Vec<usize>;
    type Action = usize;

    fn n_objectives(&self) -> usize {
        2
    }

    fn actions(&self, _: &Vec<usize>, actions: &mut Vec<usize>) {
        actions.extend(0..self.branching);
    }

    fn step(&mut self, path: &Vec<usize>, action: &usize, reward: &mut [f64]) -> Vec<usize> {
        let mut next = path.clone();
        next.push(*action);
        // A deterministic reward of the whole path, so that the search prefers some paths.
        let hash = next
            .iter()
            .fold(17usize, |h, a| h.wrapping_mul(31).wrapping_add(a + 1));
        reward[0] = (hash % 7) as f64;
        reward[1] = (hash % 5) as f64;
        let current = self.iterations.last_mut().expect("begin_trajectory first");
        if self.in_rollout {
            current.1.push(*action);
        } else {
            current.0.push(*action);
        }
        next
    }

    fn begin_trajectory(&mut self, root: &Vec<usize>) {
        assert!(root.is_empty());
        self.iterations.push((Vec::new(), Vec::new(), 0));
        self.in_rollout = false;
    }

    fn begin_rollout(&mut self, state: &Vec<usize>) {
        let current = self.iterations.last_mut().expect("begin_trajectory first");
        assert_eq!(
            state, &current.0,
            "begin_rollout gets the state the tree path reached"
        );
        current.2 += 1;
        self.in_rollout = true;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn tree_paths_grow_one_edge_at_a_time(
        branching in 1usize..5,
        fixed in proptest::option::of(1u32..6),
        max_depth in proptest::option::of(1u32..5),
        iterations in 1u64..200,
        seed in 0u64..1000,
    ) {
        let config = SearchConfig {
            budget: Budget::iterations(iterations),
            max_depth,
            rollout_depth: 2,
            horizon: fixed.map_or(Horizon::TreePlusRollout, Horizon::Fixed),
            ..SearchConfig::default()
        };
        let mut problem = Logged { branching, ..Logged::default() };
        let mut search = Search::new(config, 2).unwrap();
        search.run(&mut problem, &Vec::new(), &mut ChaCha8Rng::seed_from_u64(seed));
        prop_assert_eq!(problem.iterations.len() as u64, iterations);
        let mut known: BTreeSet<Vec<usize>> = BTreeSet::new();
        known.insert(Vec::new());
        for (tree, rollout, calls) in &problem.iterations {
            prop_assert_eq!(*calls, 1, "begin_rollout once per iteration");
            prop_assert!(!tree.is_empty(), "every iteration takes at least one tree edge here");
            // All but the last edge were tree edges of earlier iterations.
            prop_assert!(known.contains(&tree[..tree.len() - 1]), "tree path {:?} skips an edge", tree);
            known.insert(tree.clone());
            if let Some(steps) = fixed {
                prop_assert_eq!((tree.len() + rollout.len()) as u32, steps);
            } else {
                prop_assert_eq!(rollout.len(), 2);
            }
        }
    }
}
