//! Trajectory length and return scaling: `Horizon::Fixed` gives every backed-up trajectory the
//! same number of steps, `Horizon::TreePlusRollout` keeps the variable-length trajectories, and
//! `ReturnScaling::PerCost` backs up rates instead of sums.

use pmcts_core::search::{
    Budget, ConfigError, Horizon, Problem, ReturnScaling, Search, SearchConfig,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// A walk with `branching` actions per state that ends (terminal) after `terminal_after` steps,
/// if set. Objective 0 pays 1 per step, so a trajectory's return is its length; objective 1 pays
/// a pseudo-random amount per (depth, action), so the search has something to prefer. Action
/// `k` costs `k + 1`. The problem logs the length of every trajectory it was asked to simulate.
struct Walk {
    branching: usize,
    terminal_after: Option<u32>,
    current: Option<(u32, bool)>,
    log: Vec<(u32, bool)>,
}

impl Walk {
    fn new(branching: usize, terminal_after: Option<u32>) -> Self {
        Self {
            branching,
            terminal_after,
            current: None,
            log: Vec::new(),
        }
    }

    /// The `(steps, ended in a terminal state)` of every trajectory simulated so far.
    fn trajectories(mut self) -> Vec<(u32, bool)> {
        self.log.extend(self.current.take());
        self.log
    }
}

impl Problem for Walk {
    type State = u32;
    type Action = usize;

    fn n_objectives(&self) -> usize {
        2
    }

    fn actions(&self, _: &u32, actions: &mut Vec<usize>) {
        actions.extend(0..self.branching);
    }

    fn step(&mut self, depth: &u32, action: &usize, reward: &mut [f64]) -> u32 {
        reward[0] = 1.0;
        reward[1] = ((depth * 7 + *action as u32 * 13) % 10) as f64 / 10.0;
        let next = depth + 1;
        let terminal = self.is_terminal(&next);
        if let Some((steps, ended)) = &mut self.current {
            *steps += 1;
            *ended = terminal;
        }
        next
    }

    fn begin_trajectory(&mut self, _: &u32) {
        self.log.extend(self.current.replace((0, false)));
    }

    fn is_terminal(&self, depth: &u32) -> bool {
        self.terminal_after.is_some_and(|steps| *depth >= steps)
    }

    fn step_cost(&self, _: &u32, action: &usize) -> f64 {
        (*action + 1) as f64
    }
}

fn search_config(iterations: u64, horizon: Horizon, max_depth: Option<u32>) -> SearchConfig {
    SearchConfig {
        budget: Budget::iterations(iterations),
        max_depth,
        rollout_depth: 1,
        horizon,
        ..SearchConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Every trajectory has exactly `horizon` steps unless it reached a terminal state first,
    /// whatever the tree's depth limit and however deep the tree has grown; so every root child's
    /// mean of objective 0 (one per step) is the horizon itself.
    #[test]
    fn a_fixed_horizon_gives_every_trajectory_the_same_length(
        branching in 1usize..5,
        horizon in 1u32..8,
        max_depth in proptest::option::of(1u32..5),
        terminal_after in proptest::option::of(1u32..10),
        iterations in 1u64..300,
        seed in 0u64..1000,
    ) {
        let mut walk = Walk::new(branching, terminal_after);
        let mut search = Search::new(search_config(iterations, Horizon::Fixed(horizon), max_depth), 2).unwrap();
        let result = search.run(&mut walk, &0, &mut ChaCha8Rng::seed_from_u64(seed));
        let expected = terminal_after.map_or(horizon, |t| t.min(horizon));
        let trajectories = walk.trajectories();
        prop_assert_eq!(trajectories.len() as u64, iterations);
        for (steps, ended) in trajectories {
            prop_assert!(steps == horizon || (ended && steps < horizon),
                "a trajectory of {} steps (terminal: {}) under a horizon of {}", steps, ended, horizon);
            prop_assert_eq!(steps, expected);
        }
        for child in &result.children {
            prop_assert_eq!(child.mean_return[0], f64::from(expected));
        }
    }

    /// The old behaviour stays reachable: the tree path plus `rollout_depth` steps, so the length
    /// varies between `1 + rollout_depth` and `max_depth + rollout_depth`.
    #[test]
    fn tree_plus_rollout_keeps_the_variable_length(
        branching in 1usize..4,
        max_depth in 1u32..4,
        iterations in 1u64..300,
        seed in 0u64..1000,
    ) {
        let mut walk = Walk::new(branching, None);
        let config = search_config(iterations, Horizon::TreePlusRollout, Some(max_depth));
        let mut search = Search::new(config, 2).unwrap();
        search.run(&mut walk, &0, &mut ChaCha8Rng::seed_from_u64(seed));
        for (steps, _) in walk.trajectories() {
            prop_assert!((2..=max_depth + 1).contains(&steps), "{} steps", steps);
        }
    }

    /// Per-cost scaling backs up `sum of rewards / sum of costs`: with a reward equal to the
    /// step's cost every trajectory's rate is exactly 1, whatever its actions.
    #[test]
    fn per_cost_returns_are_rates(
        horizon in 1u32..6,
        iterations in 1u64..200,
        seed in 0u64..1000,
    ) {
        struct Priced(Walk);
        impl Problem for Priced {
            type State = u32;
            type Action = usize;
            fn n_objectives(&self) -> usize { 1 }
            fn actions(&self, state: &u32, actions: &mut Vec<usize>) { self.0.actions(state, actions) }
            fn step(&mut self, depth: &u32, action: &usize, reward: &mut [f64]) -> u32 {
                reward[0] = self.0.step_cost(depth, action);
                depth + 1
            }
            fn step_cost(&self, state: &u32, action: &usize) -> f64 { self.0.step_cost(state, action) }
        }
        let config = SearchConfig {
            return_scaling: ReturnScaling::PerCost,
            ..search_config(iterations, Horizon::Fixed(horizon), None)
        };
        let mut search = Search::new(config, 1).unwrap();
        let result = search.run(&mut Priced(Walk::new(3, None)), &0, &mut ChaCha8Rng::seed_from_u64(seed));
        for child in &result.children {
            prop_assert!((child.mean_return[0] - 1.0).abs() < 1e-12, "{:?}", child);
        }
    }
}

#[test]
fn the_old_horizon_lets_visits_lengthen_returns_and_the_fixed_one_does_not() {
    // One action, so the tree grows a single chain: with tree path plus rollout its trajectories
    // lengthen as the chain deepens, and the child's mean of objective 0 exceeds the shortest
    // length; with a fixed horizon of 4 it is exactly 4.
    let run = |horizon| {
        let mut walk = Walk::new(1, None);
        let mut search = Search::new(search_config(50, horizon, Some(3)), 2).unwrap();
        let result = search.run(&mut walk, &0, &mut ChaCha8Rng::seed_from_u64(1));
        (result.children[0].mean_return[0], walk.trajectories())
    };
    let (old_mean, old) = run(Horizon::TreePlusRollout);
    assert!(old.iter().any(|&(steps, _)| steps == 2));
    assert!(old.iter().any(|&(steps, _)| steps == 4));
    assert!(old_mean > 3.5 && old_mean < 4.0, "{old_mean}");
    let (fixed_mean, fixed) = run(Horizon::Fixed(4));
    assert!(fixed.iter().all(|&(steps, _)| steps == 4));
    assert_eq!(fixed_mean, 4.0);
}

#[test]
fn the_default_is_tree_plus_rollout_with_total_returns() {
    let config = SearchConfig::default();
    assert_eq!(config.horizon, Horizon::TreePlusRollout);
    assert_eq!(config.return_scaling, ReturnScaling::Total);
}

#[test]
fn a_zero_horizon_is_rejected() {
    let config = search_config(10, Horizon::Fixed(0), None);
    assert_eq!(
        Search::<usize>::new(config, 2).unwrap_err(),
        ConfigError::ZeroHorizon
    );
    assert!(ConfigError::ZeroHorizon.to_string().contains("horizon"));
}
