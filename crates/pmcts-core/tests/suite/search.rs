//! Behaviour of the search engine: determinism, UCT equivalence, budgets, tree reuse, errors.

use core::cell::Cell;
use core::time::Duration;
use pmcts_core::bandit::Ucb1;
use pmcts_core::chooser::PreferObjective;
use pmcts_core::search::{
    Budget, Clock, ConfigError, NoClock, Normalization, Problem, Search, SearchConfig,
    UniformRollout,
};
use pmcts_core::testbeds::DeepSeaTreasure;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

/// A one-step problem: action `k` ends the episode with the fixed reward vector `rewards[k]`.
struct OneShot {
    rewards: Vec<Vec<f64>>,
}

impl Problem for OneShot {
    type State = bool;
    type Action = usize;
    fn n_objectives(&self) -> usize {
        self.rewards[0].len()
    }
    fn actions(&self, done: &bool, actions: &mut Vec<usize>) {
        if !done {
            actions.extend(0..self.rewards.len());
        }
    }
    fn step(&mut self, _: &bool, action: &usize, reward: &mut [f64]) -> bool {
        reward.copy_from_slice(&self.rewards[*action]);
        true
    }
}

fn config(iterations: u64) -> SearchConfig {
    SearchConfig {
        budget: Budget::iterations(iterations),
        rollout_depth: 30,
        ..SearchConfig::default()
    }
}

#[test]
fn same_seed_same_result_bit_for_bit() {
    let run = |seed| {
        let mut search = Search::new(config(3000), 2).unwrap();
        search.run(
            &mut DeepSeaTreasure::new(),
            &DeepSeaTreasure::start(),
            &mut ChaCha8Rng::seed_from_u64(seed),
        )
    };
    let (a, b) = (run(42), run(42));
    assert_eq!(a, b);
    let bits = |r: &pmcts_core::search::SearchResult<_>| {
        r.children
            .iter()
            .flat_map(|c| c.mean_return.iter().map(|m| m.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_ne!(
        run(43).children,
        a.children,
        "a different seed explores differently"
    );
}

#[test]
fn one_objective_at_the_root_is_ucb1() {
    // Deterministic rewards in [0, 1] and no normalisation: after every arm is tried once the
    // choices no longer depend on the order they were tried in, so the visit counts of the search's
    // root must equal the pulls of a UCB1 bandit given the same rewards.
    let rewards = [0.31, 0.52, 0.47, 0.12, 0.505];
    let mut problem = OneShot {
        rewards: rewards.iter().map(|&r| vec![r]).collect(),
    };
    let search_config = SearchConfig {
        normalization: Normalization::None,
        ..config(2000)
    };
    let mut search = Search::new(search_config, 1).unwrap();
    let result = search.run(&mut problem, &false, &mut ChaCha8Rng::seed_from_u64(1));
    let mut bandit = Ucb1::new(rewards.len()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..2000 {
        let arm = bandit.select(&mut rng);
        bandit.update(arm, rewards[arm]).unwrap();
    }
    for child in &result.children {
        assert_eq!(
            child.n_visits,
            bandit.pulls(child.action),
            "action {}",
            child.action
        );
    }
    assert_eq!(result.best_action(), Some(&1));
}

#[test]
fn dominated_root_actions_get_few_visits_and_leave_the_front() {
    let rewards = vec![
        vec![1.0, 0.0],
        vec![0.0, 1.0],
        vec![0.6, 0.6],
        vec![0.2, 0.2],
    ];
    let mut problem = OneShot { rewards };
    let mut search = Search::new(config(5000), 2).unwrap();
    let result = search.run(&mut problem, &false, &mut ChaCha8Rng::seed_from_u64(5));
    let visits = |action: usize| {
        result
            .children
            .iter()
            .find(|c| c.action == action)
            .unwrap()
            .n_visits
    };
    assert!(
        visits(3) < 5000 / 20,
        "dominated action visited {} times",
        visits(3)
    );
    let mut front: Vec<usize> = result
        .pareto_front
        .iter()
        .map(|&i| result.children[i].action)
        .collect();
    front.sort_unstable();
    assert_eq!(front, vec![0, 1, 2]);
}

#[test]
fn a_preferred_objective_makes_the_search_scalar() {
    let rewards = vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.5, 0.5]];
    let mut problem = OneShot { rewards };
    let mut search = Search::new(config(3000), 2).unwrap();
    let result = search.run_with(
        &mut problem,
        &false,
        &mut PreferObjective(1),
        &mut UniformRollout,
        &NoClock,
        &mut ChaCha8Rng::seed_from_u64(9),
    );
    assert_eq!(result.best_action(), Some(&1));
    assert_eq!(
        result
            .best_in_front_by(0)
            .map(|i| result.children[i].action),
        Some(0)
    );
}

/// A problem whose second action returns NaN.
struct Poisoned;

impl Problem for Poisoned {
    type State = bool;
    type Action = usize;
    fn n_objectives(&self) -> usize {
        2
    }
    fn actions(&self, done: &bool, actions: &mut Vec<usize>) {
        if !done {
            actions.extend([0, 1]);
        }
    }
    fn step(&mut self, _: &bool, action: &usize, reward: &mut [f64]) -> bool {
        if *action == 1 {
            reward[0] = f64::NAN;
            reward[1] = 2.0;
        } else {
            reward[0] = 1.0;
            reward[1] = 1.0;
        }
        true
    }
}

#[test]
fn non_finite_returns_count_as_the_worst_and_never_reach_the_statistics() {
    let mut search = Search::new(config(200), 2).unwrap();
    let result = search.run(&mut Poisoned, &false, &mut ChaCha8Rng::seed_from_u64(3));
    assert!(result.non_finite_returns > 0);
    assert_eq!(
        result.non_finite_returns,
        result
            .children
            .iter()
            .find(|c| c.action == 1)
            .unwrap()
            .n_visits
    );
    assert!(
        result
            .children
            .iter()
            .all(|c| c.mean_return.iter().all(|m| m.is_finite()))
    );
}

/// A clock that advances one millisecond each time it is read.
struct TickingClock(Cell<u64>);

impl Clock for TickingClock {
    fn now(&self) -> Duration {
        let ms = self.0.get();
        self.0.set(ms + 1);
        Duration::from_millis(ms)
    }
}

#[test]
fn a_time_budget_stops_the_search() {
    let budget = Budget::iterations_and_time(1_000_000, Duration::from_millis(10));
    let mut search = Search::new(
        SearchConfig {
            budget,
            ..config(1)
        },
        2,
    )
    .unwrap();
    let result = search.run_with(
        &mut DeepSeaTreasure::new(),
        &DeepSeaTreasure::start(),
        &mut pmcts_core::chooser::Uniform,
        &mut UniformRollout,
        &TickingClock(Cell::new(0)),
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    // Read once at the start and once before each iteration: iterations 1..=9 see 1..=9 ms.
    assert_eq!(result.iterations, 9);
}

#[test]
fn the_depth_limit_bounds_the_tree() {
    let mut search = Search::new(
        SearchConfig {
            max_depth: Some(1),
            ..config(500)
        },
        2,
    )
    .unwrap();
    let result = search.run(
        &mut DeepSeaTreasure::new(),
        &DeepSeaTreasure::start(),
        &mut ChaCha8Rng::seed_from_u64(0),
    );
    assert_eq!(
        result.n_nodes,
        1 + 4,
        "only the root's four children are ever expanded"
    );
}

#[test]
fn tree_reuse_keeps_the_chosen_subtree() {
    let reuse = SearchConfig {
        reuse_tree: true,
        ..config(2000)
    };
    let mut search = Search::new(reuse, 2).unwrap();
    let mut problem = DeepSeaTreasure::new();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let start = DeepSeaTreasure::start();
    let result = search.run(&mut problem, &start, &mut rng);
    // Advance along "right", which never ends the episode.
    let best = result
        .children
        .iter()
        .position(|c| c.action == pmcts_core::testbeds::Move::Right)
        .unwrap();
    let kept_visits = result.children[best].n_visits;
    assert!(search.advance(best));
    assert_eq!(
        search.n_visits(pmcts_core::search::NodeId::ROOT),
        Some(kept_visits)
    );
    assert!(search.n_nodes() < result.n_nodes);
    // The kept subtree's statistics carry over into the next search.
    let next_state = DeepSeaTreasure::next(&start, result.children[best].action);
    let second = search.run(&mut problem, &next_state, &mut rng);
    let total: u64 = second.children.iter().map(|c| c.n_visits).sum();
    // Every iteration of the second search adds one visit below the root, on top of the kept ones
    // (less the kept root's own first visit, which went to no child).
    assert_eq!(
        total,
        kept_visits - 1 + 2000,
        "visits {total} should include the kept {kept_visits}"
    );

    // Without reuse, advancing empties the tree.
    let mut fresh = Search::new(config(100), 2).unwrap();
    let result = fresh.run(&mut problem, &start, &mut rng);
    assert!(!fresh.advance(result.best.unwrap()));
    assert_eq!(fresh.n_nodes(), 1);
}

#[test]
fn invalid_configurations_are_rejected() {
    let cases = [
        (
            SearchConfig {
                budget: Budget::iterations(0),
                ..SearchConfig::default()
            },
            2,
            ConfigError::ZeroIterations,
        ),
        (
            SearchConfig {
                budget: Budget::iterations_and_time(5, Duration::ZERO),
                ..SearchConfig::default()
            },
            2,
            ConfigError::ZeroTime,
        ),
        (SearchConfig::default(), 0, ConfigError::ZeroObjectives),
        (
            SearchConfig {
                exploration: -1.0,
                ..SearchConfig::default()
            },
            2,
            ConfigError::InvalidExploration { value: -1.0 },
        ),
    ];
    for (config, n_objectives, expected) in cases {
        assert_eq!(
            Search::<usize>::new(config, n_objectives).unwrap_err(),
            expected
        );
    }
    let nan = SearchConfig {
        exploration: f64::NAN,
        ..SearchConfig::default()
    };
    assert!(matches!(
        Search::<usize>::new(nan, 2),
        Err(ConfigError::InvalidExploration { .. })
    ));
    assert!(
        ConfigError::ZeroIterations
            .to_string()
            .contains("max_iterations")
    );
}

#[test]
fn the_budget_can_be_changed_between_searches_and_is_validated() {
    let mut problem = OneShot {
        rewards: vec![vec![1.0, 0.0], vec![0.0, 1.0], vec![0.5, 0.5]],
    };
    let mut search = Search::new(config(40), 2).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    assert_eq!(search.run(&mut problem, &false, &mut rng).iterations, 40);
    search.set_budget(Budget::iterations(7)).unwrap();
    search.reset();
    assert_eq!(search.run(&mut problem, &false, &mut rng).iterations, 7);
    assert_eq!(
        search.set_budget(Budget::iterations(0)),
        Err(ConfigError::ZeroIterations)
    );
    assert_eq!(
        search.set_budget(Budget::iterations_and_time(5, Duration::ZERO)),
        Err(ConfigError::ZeroTime)
    );
    // A rejected budget leaves the previous one.
    assert_eq!(search.config().budget, Budget::iterations(7));
}
