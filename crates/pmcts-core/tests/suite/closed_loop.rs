//! The closed-loop search (`Search::closed_loop`): on a problem whose steps depend on the state
//! and the action alone, its results are bit for bit those of the open-loop search, under every
//! configuration, across searches and tree reuse, and it steps each tree node once.

use crate::golden::mix;
use pmcts_core::chooser::Uniform;
use pmcts_core::search::{
    Budget, ClosedLoop, Horizon, NoClock, Normalization, Problem, ReturnScaling, Search,
    SearchConfig, SearchResult, StateStore, StateStoreFor, UniformRollout,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// A walk on the integers whose step rewards, step costs and available actions are hashes of
/// the position and the step (Markov), with dead ends, terminal positions and a non-finite
/// reward now and then; it counts its tree and rollout steps.
#[derive(Clone, Debug)]
struct Walk {
    n_objectives: usize,
    tree_steps: u64,
    rollout_steps: u64,
    in_rollout: bool,
}

impl Walk {
    fn new(n_objectives: usize) -> Self {
        Self {
            n_objectives,
            tree_steps: 0,
            rollout_steps: 0,
            in_rollout: false,
        }
    }
}

/// A hash of `x` for each `salt`.
fn hash(x: i64, salt: u64) -> u64 {
    mix((x as u64) ^ salt.wrapping_mul(0x9e37_79b9_7f4a_7c15))
}

impl Problem for Walk {
    /// The position and the number of steps taken.
    type State = (i64, u32);
    type Action = i64;

    fn n_objectives(&self) -> usize {
        self.n_objectives
    }

    fn actions(&self, &(x, _): &(i64, u32), actions: &mut Vec<i64>) {
        // A dead end at one position in 11; elsewhere 1 to 4 moves.
        if !hash(x, 1).is_multiple_of(11) {
            let n = 1 + (hash(x, 2) % 4) as i64;
            actions.extend((1..=n).map(|k| if k % 2 == 0 { k } else { -k }));
        }
    }

    fn step(&mut self, &(x, steps): &(i64, u32), dx: &i64, reward: &mut [f64]) -> (i64, u32) {
        let next = x + dx;
        for (objective, value) in reward.iter_mut().enumerate() {
            let h = hash(next * 7 + dx, 10 + objective as u64);
            *value = if h.is_multiple_of(97) {
                f64::NAN
            } else {
                (h % 1000) as f64 / 37.0 - 10.0
            };
        }
        if self.in_rollout {
            self.rollout_steps += 1;
        } else {
            self.tree_steps += 1;
        }
        (next, steps + 1)
    }

    fn begin_trajectory(&mut self, _: &(i64, u32)) {
        self.in_rollout = false;
    }

    fn begin_rollout(&mut self, _: &(i64, u32)) {
        self.in_rollout = true;
    }

    fn is_terminal(&self, &(x, steps): &(i64, u32)) -> bool {
        steps >= 12 || x.abs() >= 15
    }

    fn step_cost(&self, &(x, _): &(i64, u32), dx: &i64) -> f64 {
        0.5 + (hash(x + dx, 3) % 5) as f64
    }
}

/// Every bit of a result.
fn bits(result: &SearchResult<i64>) -> Vec<u64> {
    let mut bits = vec![
        result.best.map_or(u64::MAX, |b| b as u64),
        result.iterations,
        result.n_nodes as u64,
        result.non_finite_returns,
        result.early_ends,
    ];
    for child in &result.children {
        bits.push(child.action as u64);
        bits.push(child.n_visits);
        bits.extend(child.mean_return.iter().map(|m| m.to_bits()));
    }
    bits.extend(result.pareto_front.iter().map(|&i| i as u64));
    bits
}

/// Runs `searches` searches, advancing to the most visited child between them, and returns
/// every result's bits and the problem.
fn run<N: StateStore + StateStoreFor<(i64, u32)>>(
    search: &mut Search<i64, N>,
    n_objectives: usize,
    searches: usize,
    seed: u64,
) -> (Vec<Vec<u64>>, Walk) {
    let mut problem = Walk::new(n_objectives);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut root = (0, 0);
    let mut results = Vec::new();
    let mut advance_to = None;
    for _ in 0..searches {
        if let Some(best) = advance_to {
            search.advance(best);
        }
        let result = search.run_with(
            &mut problem,
            &root,
            &mut Uniform,
            &mut UniformRollout,
            &NoClock,
            &mut rng,
        );
        results.push(bits(&result));
        let Some(best) = result.best else { break };
        let mut reward = vec![0.0; n_objectives];
        // A copy steps, so that the counts are the searches' steps alone.
        root = problem
            .clone()
            .step(&root, &result.children[best].action, &mut reward);
        if problem.is_terminal(&root) {
            break;
        }
        advance_to = Some(best);
    }
    (results, problem)
}

fn config_strategy() -> impl Strategy<Value = SearchConfig> {
    (
        1u64..300,
        proptest::option::of(1u32..6),
        0u32..5,
        proptest::option::of(1u32..10),
        any::<bool>(),
        any::<bool>(),
        any::<bool>(),
        0.1f64..3.0,
    )
        .prop_map(
            |(iterations, max_depth, rollout_depth, fixed, per_cost, min_max, reuse, c)| {
                SearchConfig {
                    budget: Budget::iterations(iterations),
                    max_depth,
                    rollout_depth,
                    horizon: fixed.map_or(Horizon::TreePlusRollout, Horizon::Fixed),
                    return_scaling: if per_cost {
                        ReturnScaling::PerCost
                    } else {
                        ReturnScaling::Total
                    },
                    exploration: c,
                    normalization: if min_max {
                        Normalization::MinMax
                    } else {
                        Normalization::None
                    },
                    reuse_tree: reuse,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Two objectives run the search compiled for `D = 2`, three the one for any `D`.
    #[test]
    fn a_closed_loop_search_gives_the_open_loop_bits(
        config in config_strategy(),
        n_objectives in 2usize..4,
        searches in 1usize..4,
        seed in 0u64..1000,
    ) {
        let mut open = Search::new(config, n_objectives).unwrap();
        let mut closed = Search::closed_loop(config, n_objectives).unwrap();
        let (open_results, open_walk) = run(&mut open, n_objectives, searches, seed);
        let (closed_results, closed_walk) = run(&mut closed, n_objectives, searches, seed);
        prop_assert_eq!(&closed_results, &open_results);
        prop_assert_eq!(closed_walk.rollout_steps, open_walk.rollout_steps);
        prop_assert!(closed_walk.tree_steps <= open_walk.tree_steps);
    }

    /// From an empty tree, a closed-loop search steps into each node of its tree once: its tree
    /// steps are the states it keeps.
    #[test]
    fn a_closed_loop_search_steps_each_tree_node_once(
        config in config_strategy(),
        seed in 0u64..1000,
    ) {
        let mut closed: Search<i64, ClosedLoop<(i64, u32)>> =
            Search::closed_loop(config, 2).unwrap();
        let (_, walk) = run(&mut closed, 2, 1, seed);
        prop_assert_eq!(walk.tree_steps, closed.n_states_kept() as u64);
        prop_assert!(closed.n_states_kept() < closed.n_nodes());
    }
}

#[test]
fn the_closed_loop_steps_less_on_a_deep_tree_and_reset_forgets_its_states() {
    let config = SearchConfig {
        budget: Budget::iterations(2000),
        rollout_depth: 2,
        ..SearchConfig::default()
    };
    let mut open = Search::new(config, 2).unwrap();
    let mut closed = Search::closed_loop(config, 2).unwrap();
    let (open_results, open_walk) = run(&mut open, 2, 1, 5);
    let (closed_results, closed_walk) = run(&mut closed, 2, 1, 5);
    assert_eq!(closed_results, open_results);
    // Every iteration's tree path is at least one step long, and most are longer.
    assert!(open_walk.tree_steps > 2 * 2000, "{}", open_walk.tree_steps);
    assert!(
        closed_walk.tree_steps <= 2000,
        "{} tree steps",
        closed_walk.tree_steps
    );
    assert!(closed.n_states_kept() > 0);
    closed.reset();
    assert_eq!(closed.n_states_kept(), 0);
    assert_eq!(closed.n_nodes(), 1);
}
