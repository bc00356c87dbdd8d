//! The search's controls of its own biases: the normalisation floor, the tree's depth limit in
//! the problem's units, the count of trajectories that ended early, and the most visited member
//! of the root's Pareto set.

use pmcts_core::search::{
    Budget, ChildStats, ConfigError, Horizon, Problem, Search, SearchConfig, SearchResult,
};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// A one-step problem: action `k` ends the episode with the reward `rewards[k]`.
struct OneShot {
    rewards: Vec<f64>,
}

impl Problem for OneShot {
    type State = bool;
    type Action = usize;
    fn n_objectives(&self) -> usize {
        1
    }
    fn actions(&self, done: &bool, actions: &mut Vec<usize>) {
        if !done {
            actions.extend(0..self.rewards.len());
        }
    }
    fn step(&mut self, _: &bool, action: &usize, reward: &mut [f64]) -> bool {
        reward[0] = self.rewards[*action];
        true
    }
    fn is_terminal(&self, done: &bool) -> bool {
        *done
    }
}

/// A chain of `width` actions per state; the state is the depth. States at `dead_end` have no
/// actions (and are not terminal); `tree_limit` is the problem's own depth limit of the tree.
struct Chain {
    width: usize,
    dead_end: Option<u32>,
    tree_limit: Option<u32>,
}

impl Problem for Chain {
    type State = u32;
    type Action = usize;
    fn n_objectives(&self) -> usize {
        1
    }
    fn actions(&self, depth: &u32, actions: &mut Vec<usize>) {
        if self.dead_end != Some(*depth) {
            actions.extend(0..self.width);
        }
    }
    fn step(&mut self, depth: &u32, action: &usize, reward: &mut [f64]) -> u32 {
        reward[0] = *action as f64;
        depth + 1
    }
    fn ends_tree(&self, depth: &u32) -> bool {
        self.tree_limit.is_some_and(|limit| *depth >= limit)
    }
}

fn config(iterations: u64, horizon: Horizon) -> SearchConfig {
    SearchConfig {
        budget: Budget::iterations(iterations),
        horizon,
        ..SearchConfig::default()
    }
}

fn visits(result: &SearchResult<usize>) -> Vec<u64> {
    let mut visits = vec![0; result.children.len()];
    for child in &result.children {
        visits[child.action] = child.n_visits;
    }
    visits
}

#[test]
fn a_range_floor_keeps_noise_from_being_stretched_over_the_unit_interval() {
    // Two arms whose rewards differ by 1e-6: the plain min-max stretch maps them to 0 and 1, and
    // the search concentrates on the better one; a floor of 1 leaves them 1e-6 apart, and the
    // exploration bonus spreads the visits almost evenly.
    let mut problem = OneShot {
        rewards: vec![0.5, 0.500_001],
    };
    let run = |problem: &mut OneShot, floor: f64| {
        let mut search = Search::new(config(2000, Horizon::Fixed(1)), 1).unwrap();
        search.set_range_floor(&[floor]).unwrap();
        assert_eq!(search.range_floor(), [floor]);
        visits(&search.run(problem, &false, &mut ChaCha8Rng::seed_from_u64(7)))
    };
    let stretched = run(&mut problem, 0.0);
    assert!(stretched[1] > 3 * stretched[0], "{stretched:?}");
    let floored = run(&mut problem, 1.0);
    let (low, high) = (floored[0].min(floored[1]), floored[0].max(floored[1]));
    assert!(high - low <= 20, "{floored:?}");
    // A floor below the range changes nothing.
    assert_eq!(run(&mut problem, 1e-9), stretched);
}

#[test]
fn a_range_floor_must_fit_the_objectives() {
    let mut search = Search::<usize>::new(SearchConfig::default(), 2).unwrap();
    for floor in [&[1.0][..], &[1.0, -1.0], &[f64::NAN, 0.0], &[0.0, 0.0, 0.0]] {
        assert!(matches!(
            search.set_range_floor(floor),
            Err(ConfigError::RangeFloor {
                n_objectives: 2,
                ..
            })
        ));
    }
    assert_eq!(
        search.range_floor(),
        [0.0, 0.0],
        "a rejected floor is not kept"
    );
    let message = search.set_range_floor(&[1.0]).unwrap_err().to_string();
    assert!(
        message.contains("2 finite, non-negative values"),
        "{message}"
    );
}

#[test]
fn the_problem_can_stop_the_tree_at_a_depth_of_its_own() {
    let run = |tree_limit| {
        let mut problem = Chain {
            width: 3,
            dead_end: None,
            tree_limit,
        };
        let mut search = Search::new(config(3000, Horizon::Fixed(6)), 1).unwrap();
        search.run(&mut problem, &0, &mut ChaCha8Rng::seed_from_u64(1));
        search.n_nodes()
    };
    // Stopped at depth 2: the root, 3 children and 9 grandchildren at most.
    assert_eq!(run(Some(2)), 1 + 3 + 9);
    assert!(run(None) > 13, "without the limit the tree grows deeper");
}

#[test]
fn trajectories_that_end_at_a_dead_end_are_counted() {
    let run = |dead_end, horizon| {
        let mut problem = Chain {
            width: 2,
            dead_end,
            tree_limit: None,
        };
        let mut search = Search::new(config(500, Horizon::Fixed(horizon)), 1).unwrap();
        search.run(&mut problem, &0, &mut ChaCha8Rng::seed_from_u64(3))
    };
    // States at depth 2 have no actions: every trajectory of a 4-step horizon ends there early,
    // in the rollout or (once the tree reaches depth 2) in the tree.
    assert_eq!(run(Some(2), 4).early_ends, 500);
    // A 2-step horizon ends at depth 2 anyway: nothing ended early.
    assert_eq!(run(Some(2), 2).early_ends, 0);
    assert_eq!(run(None, 4).early_ends, 0);
}

#[test]
fn the_most_visited_member_of_the_front_is_not_the_most_visited_child() {
    let child = |action, n_visits, mean_return: [f64; 2]| ChildStats {
        action,
        n_visits,
        mean_return: mean_return.to_vec(),
    };
    let result = SearchResult {
        best: Some(0),
        children: vec![
            child(0, 50, [0.1, 0.1]), // most visited, dominated
            child(1, 3, [0.9, 0.2]),  // in the front: most informative, rarely visited
            child(2, 20, [0.5, 0.6]), // in the front, well visited
            child(3, 20, [0.2, 0.9]), // in the front, as visited: the lower index wins the tie
        ],
        pareto_front: vec![1, 2, 3],
        iterations: 93,
        n_nodes: 5,
        non_finite_returns: 0,
        early_ends: 0,
    };
    assert_eq!(result.best_in_front_by(0), Some(1));
    assert_eq!(result.most_visited_in_front(), Some(2));
    let empty = SearchResult::<usize> {
        best: None,
        children: Vec::new(),
        pareto_front: Vec::new(),
        iterations: 0,
        n_nodes: 1,
        non_finite_returns: 0,
        early_ends: 0,
    };
    assert_eq!(empty.most_visited_in_front(), None);
}
