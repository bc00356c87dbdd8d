//! Golden digests: fixed-seed searches, bandit runs and non-dominated sets, each reduced to one
//! 64-bit digest of everything it produced, checked against the values committed in `EXPECTED`.
//!
//! A search's digest covers the visit count of every node of its tree, the root children's
//! actions, visit counts and mean returns (the reward sums divided by the visits) as `f64` bit
//! patterns, the chosen child, the root's Pareto set and the counters of the result; so a change
//! to the order of any floating-point operation, to a tie rule or to a random draw shows up here
//! even when every behavioural test still passes.
//!
//! To bless an intended change of results, run
//! `cargo test -p pmcts-core --test suite golden -- --nocapture`, check that every changed case
//! is meant to change, and replace `EXPECTED` by the table the failing test prints.

use pmcts_core::bandit::ParetoUcb;
use pmcts_core::chooser::Uniform;
use pmcts_core::chooser::{Candidates, ChildChooser, FnChooser, Lexicographic, PreferObjective};
use pmcts_core::pareto::{non_dominated, non_dominated_pairwise, non_dominated_sweep_2d};
use pmcts_core::random::{uniform_index, unit_f64};
use pmcts_core::search::{
    Budget, Horizon, NoClock, NodeId, Normalization, Problem, ReturnScaling, Search, SearchConfig,
    SearchResult, UniformRollout,
};
use pmcts_core::testbeds::{DeepSeaTreasure, Move, SubmarineState};
use pmcts_test_support::Digest;
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// The committed digest of every case, by name.
const EXPECTED: &[(&str, u64)] = &[
    ("dst_uniform_seed_1", 0x49ff4a96ecf78bc8),
    ("dst_uniform_seed_2", 0x634942512fd59e71),
    ("dst_uniform_seed_3", 0x20923fd37f4d3824),
    ("dst_prefer_objective_0", 0xab66c2a8ae6e979d),
    ("dst_lexicographic_1_0", 0x3f26981cbcb68156),
    ("dst_out_of_range_chooser", 0x9b41940589745b43),
    ("dst_raw_means_low_exploration", 0x20c9f7673341e1ad),
    ("dst_fixed_horizon_per_cost_depth_6", 0x9bf5a0a11a335955),
    ("dst_reused_tree", 0x0495e88a605c198c),
    ("lattice_1_objective_4_wide", 0xbc8d1a88eb71aa7b),
    ("lattice_2_objectives_5_wide", 0x0d4260414cd61832),
    ("lattice_2_objectives_40_wide", 0x5766f7a3380176ed),
    ("lattice_2_objectives_70_wide", 0xea7c8e91d99cc490),
    ("lattice_3_objectives_7_wide", 0x24beee35fec28bfb),
    ("lattice_4_objectives_70_wide", 0x19ce6a84212fda82),
    ("bandit_5_arms_2_objectives", 0x7e759dbdb0badaea),
    ("bandit_4_arms_3_objectives", 0x7fa1b9ba02dfb4ca),
    ("front_sets", 0xa17c94010b80e05c),
];

/// The digest of a search and its result; `action` encodes an action as a word.
fn search_digest<A: Clone>(
    search: &Search<A>,
    result: &SearchResult<A>,
    action: impl Fn(&A) -> u64,
) -> u64 {
    let mut digest = Digest::new();
    digest.word(result.iterations);
    digest.word(result.n_nodes as u64);
    digest.word(result.non_finite_returns);
    digest.word(result.early_ends);
    digest.word(result.best.map_or(u64::MAX, |best| best as u64));
    for child in &result.children {
        digest.word(action(&child.action));
        digest.word(child.n_visits);
        child.mean_return.iter().for_each(|&m| digest.float(m));
    }
    result
        .pareto_front
        .iter()
        .for_each(|&i| digest.word(i as u64));
    for node in 0..search.n_nodes() {
        digest.word(search.n_visits(NodeId(node as u32)).unwrap_or(u64::MAX));
    }
    digest.value()
}

fn move_word(action: &Move) -> u64 {
    *action as u64
}

fn dst_config(iterations: u64) -> SearchConfig {
    SearchConfig {
        budget: Budget::iterations(iterations),
        rollout_depth: 30,
        ..SearchConfig::default()
    }
}

/// A Deep Sea Treasure search from the start with `chooser` and seed `seed`.
fn dst_search<C: ChildChooser>(config: SearchConfig, chooser: &mut C, seed: u64) -> u64 {
    let mut search = Search::new(config, 2).unwrap();
    let result = search.run_with(
        &mut DeepSeaTreasure::new(),
        &DeepSeaTreasure::start(),
        chooser,
        &mut UniformRollout,
        &NoClock,
        &mut ChaCha8Rng::seed_from_u64(seed),
    );
    search_digest(&search, &result, move_word)
}

/// Two searches with tree reuse: the second continues the subtree of the first's best action.
fn dst_reused(seed: u64) -> u64 {
    let config = SearchConfig {
        reuse_tree: true,
        ..dst_config(600)
    };
    let mut search = Search::new(config, 2).unwrap();
    let mut problem = DeepSeaTreasure::new();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let first = search.run(&mut problem, &DeepSeaTreasure::start(), &mut rng);
    let best = first.best.unwrap();
    let next: SubmarineState =
        DeepSeaTreasure::next(&DeepSeaTreasure::start(), first.children[best].action);
    assert!(search.advance(best));
    let second = search.run(&mut problem, &next, &mut rng);
    let mut digest = Digest::new();
    digest.word(search_digest(&search, &first, move_word));
    digest.word(search_digest(&search, &second, move_word));
    digest.value()
}

/// A walk of `width` actions per step and `n_objectives` objectives, terminal at depth 12. A
/// step's reward is a fixed pseudo-random function of the path so far and the action, one of the
/// eight sevenths `0/7..=7/7`: equal values (ties in dominance) are common, and sums of sevenths
/// are rounded, so that reordering an accumulation changes their bits.
struct Lattice {
    width: usize,
    n_objectives: usize,
}

/// SplitMix64's finaliser.
pub(crate) fn mix(mut value: u64) -> u64 {
    value = (value ^ (value >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    value = (value ^ (value >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    value ^ (value >> 31)
}

impl Problem for Lattice {
    /// (depth, hash of the path).
    type State = (u32, u64);
    type Action = usize;

    fn n_objectives(&self) -> usize {
        self.n_objectives
    }

    fn actions(&self, _: &(u32, u64), actions: &mut Vec<usize>) {
        actions.extend(0..self.width);
    }

    fn step(&mut self, state: &(u32, u64), action: &usize, reward: &mut [f64]) -> (u32, u64) {
        let hash = mix(state.1 ^ (*action as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        for (objective, value) in reward.iter_mut().enumerate() {
            *value = ((hash >> (8 * objective)) & 7) as f64 / 7.0;
        }
        (state.0 + 1, hash)
    }

    fn is_terminal(&self, state: &(u32, u64)) -> bool {
        state.0 >= 12
    }
}

fn lattice_search(width: usize, n_objectives: usize, iterations: u64, seed: u64) -> u64 {
    let config = SearchConfig {
        budget: Budget::iterations(iterations),
        rollout_depth: 4,
        ..SearchConfig::default()
    };
    let mut search = Search::new(config, n_objectives).unwrap();
    let mut problem = Lattice {
        width,
        n_objectives,
    };
    let result = search.run(&mut problem, &(0, 1), &mut ChaCha8Rng::seed_from_u64(seed));
    search_digest(&search, &result, |&a| a as u64)
}

/// The arms a Pareto UCB bandit with Bernoulli rewards of `means` pulls, in order.
fn bandit_run(means: &[Vec<f64>], pulls: usize, seed: u64) -> u64 {
    let n_objectives = means[0].len();
    let mut bandit = ParetoUcb::new(means.len(), n_objectives).unwrap();
    let mut policy_rng = ChaCha8Rng::seed_from_u64(seed);
    let mut reward_rng = ChaCha8Rng::seed_from_u64(seed + 1000);
    let mut digest = Digest::new();
    let mut reward = vec![0.0; n_objectives];
    for _ in 0..pulls {
        let arm = bandit.select(&mut policy_rng);
        for (value, &p) in reward.iter_mut().zip(&means[arm]) {
            *value = if unit_f64(&mut reward_rng) < p {
                1.0
            } else {
                0.0
            };
        }
        bandit.update(arm, &reward).unwrap();
        digest.word(arm as u64);
    }
    bandit
        .ucb_vectors()
        .unwrap()
        .iter()
        .for_each(|&u| digest.float(u));
    digest.value()
}

/// Random point sets of 0 to 80 points and 1 to 4 objectives, with many ties and a few NaN
/// coordinates, and the non-dominated set every public function gives for each.
fn front_sets(seed: u64) -> u64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut digest = Digest::new();
    for _ in 0..400 {
        let n_objectives = 1 + uniform_index(&mut rng, 4);
        let n_points = uniform_index(&mut rng, 81);
        let coarse = rng.next_u64() % 2 == 0;
        let points: Vec<f64> = (0..n_points * n_objectives)
            .map(|_| match uniform_index(&mut rng, 200) {
                0 => f64::NAN,
                _ if coarse => uniform_index(&mut rng, 5) as f64,
                _ => unit_f64(&mut rng),
            })
            .collect();
        let front = non_dominated(&points, n_objectives);
        assert_eq!(front, non_dominated_pairwise(&points, n_objectives));
        if n_objectives == 2 && points.iter().all(|v| !v.is_nan()) {
            assert_eq!(front, non_dominated_sweep_2d(&points));
        }
        digest.word(n_points as u64);
        front.iter().for_each(|&i| digest.word(i as u64));
    }
    digest.value()
}

/// A chooser that always answers out of range, so that the search's fallback picks.
fn out_of_range(_: &Candidates<'_>, _: &mut dyn RngCore) -> usize {
    usize::MAX
}

fn cases() -> Vec<(&'static str, u64)> {
    let bernoulli = |rows: &[&[f64]]| rows.iter().map(|r| r.to_vec()).collect::<Vec<_>>();
    vec![
        (
            "dst_uniform_seed_1",
            dst_search(dst_config(2000), &mut Uniform, 1),
        ),
        (
            "dst_uniform_seed_2",
            dst_search(dst_config(2000), &mut Uniform, 2),
        ),
        (
            "dst_uniform_seed_3",
            dst_search(dst_config(2000), &mut Uniform, 3),
        ),
        (
            "dst_prefer_objective_0",
            dst_search(dst_config(1500), &mut PreferObjective(0), 4),
        ),
        (
            "dst_lexicographic_1_0",
            dst_search(dst_config(1500), &mut Lexicographic(vec![1, 0]), 5),
        ),
        (
            "dst_out_of_range_chooser",
            dst_search(dst_config(1500), &mut FnChooser(out_of_range), 6),
        ),
        (
            "dst_raw_means_low_exploration",
            dst_search(
                SearchConfig {
                    normalization: Normalization::None,
                    exploration: 0.3,
                    ..dst_config(1500)
                },
                &mut Uniform,
                7,
            ),
        ),
        (
            "dst_fixed_horizon_per_cost_depth_6",
            dst_search(
                SearchConfig {
                    horizon: Horizon::Fixed(25),
                    return_scaling: ReturnScaling::PerCost,
                    max_depth: Some(6),
                    ..dst_config(1500)
                },
                &mut Uniform,
                8,
            ),
        ),
        ("dst_reused_tree", dst_reused(9)),
        ("lattice_1_objective_4_wide", lattice_search(4, 1, 1500, 10)),
        (
            "lattice_2_objectives_5_wide",
            lattice_search(5, 2, 1500, 11),
        ),
        (
            "lattice_2_objectives_40_wide",
            lattice_search(40, 2, 1500, 12),
        ),
        (
            "lattice_2_objectives_70_wide",
            lattice_search(70, 2, 1500, 13),
        ),
        (
            "lattice_3_objectives_7_wide",
            lattice_search(7, 3, 1500, 14),
        ),
        (
            "lattice_4_objectives_70_wide",
            lattice_search(70, 4, 1500, 15),
        ),
        (
            "bandit_5_arms_2_objectives",
            bandit_run(
                &bernoulli(&[
                    &[0.8, 0.2],
                    &[0.2, 0.8],
                    &[0.6, 0.6],
                    &[0.3, 0.3],
                    &[0.05, 0.45],
                ]),
                3000,
                16,
            ),
        ),
        (
            "bandit_4_arms_3_objectives",
            bandit_run(
                &bernoulli(&[
                    &[0.5, 0.5, 0.5],
                    &[0.9, 0.1, 0.4],
                    &[0.4, 0.4, 0.4],
                    &[0.1, 0.9, 0.6],
                ]),
                3000,
                17,
            ),
        ),
        ("front_sets", front_sets(18)),
    ]
}

#[test]
fn golden_digests_are_unchanged() {
    let actual = cases();
    let table: String = actual
        .iter()
        .map(|(name, digest)| format!("    (\"{name}\", 0x{digest:016x}),\n"))
        .collect();
    println!("const EXPECTED: &[(&str, u64)] = &[\n{table}];");
    let changed: Vec<&str> = actual
        .iter()
        .filter(|case| !EXPECTED.contains(case))
        .map(|(name, _)| *name)
        .collect();
    assert!(
        changed.is_empty() && EXPECTED.len() == actual.len(),
        "golden digests changed for {changed:?}; if intended, bless with the table above (see \
         the module docs)"
    );
}

#[test]
fn the_same_case_gives_the_same_digest_twice() {
    assert_eq!(lattice_search(5, 2, 300, 1), lattice_search(5, 2, 300, 1));
    assert_ne!(
        lattice_search(5, 2, 300, 1),
        lattice_search(5, 2, 300, 2),
        "a different seed searches differently"
    );
}
