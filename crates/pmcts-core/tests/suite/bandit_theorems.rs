//! The paper's Theorems 1 and 2, checked empirically on a multi-objective Bernoulli bandit.
//!
//! Arms 0-2 form the Pareto set; arms 3 and 4 are dominated with clear gaps. Theorem 1: the
//! expected number of pulls of a dominated arm grows logarithmically, so going from 10^3 to 10^5
//! total pulls multiplies it by far less than the 100 of linear growth. Theorem 2: the share of
//! selections outside the Pareto set falls toward zero.

use pmcts_core::bandit::ParetoUcb;
use pmcts_core::random::unit_f64;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

const MEANS: [[f64; 2]; 5] = [[0.8, 0.2], [0.2, 0.8], [0.6, 0.6], [0.3, 0.3], [0.05, 0.45]];
const PARETO: [bool; 5] = [true, true, true, false, false];
const SEEDS: u64 = 6;

/// Pulls of every arm after each checkpoint, summed over seeds, and the dominated selections in
/// each window between checkpoints.
fn run(checkpoints: &[u64]) -> (Vec<[u64; 5]>, Vec<u64>) {
    let mut pulls_at = vec![[0u64; 5]; checkpoints.len()];
    let mut dominated_in_window = vec![0u64; checkpoints.len()];
    for seed in 0..SEEDS {
        let mut bandit = ParetoUcb::new(5, 2).unwrap();
        let mut policy_rng = ChaCha8Rng::seed_from_u64(seed);
        let mut reward_rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let mut step = 0u64;
        for (window, &until) in checkpoints.iter().enumerate() {
            while step < until {
                let arm = bandit.select(&mut policy_rng);
                let reward = MEANS[arm].map(|p| {
                    if unit_f64(&mut reward_rng) < p {
                        1.0
                    } else {
                        0.0
                    }
                });
                bandit.update(arm, &reward).unwrap();
                if !PARETO[arm] {
                    dominated_in_window[window] += 1;
                }
                step += 1;
            }
            for (arm, total) in pulls_at[window].iter_mut().enumerate() {
                *total += bandit.pulls(arm);
            }
        }
    }
    (pulls_at, dominated_in_window)
}

#[test]
fn theorems_1_and_2_hold_empirically() {
    let checkpoints = [1_000, 10_000, 100_000];
    let (pulls, dominated) = run(&checkpoints);
    for arm in (0..5).filter(|&arm| !PARETO[arm]) {
        let growth = pulls[2][arm] as f64 / pulls[0][arm] as f64;
        eprintln!(
            "dominated arm {arm}: {} pulls at 1e3, {} at 1e5 (x{growth:.2})",
            pulls[0][arm], pulls[2][arm]
        );
        assert!(
            growth < 10.0,
            "arm {arm} grew x{growth:.2} from 1e3 to 1e5 pulls: not logarithmic"
        );
        assert!(growth > 1.0, "a dominated arm is still explored (Lemma 1)");
    }
    // Theorem 2: the share of dominated selections in each window falls, toward zero.
    let widths = [1_000.0, 9_000.0, 90_000.0];
    let shares: Vec<f64> = dominated
        .iter()
        .zip(widths)
        .map(|(&n, w)| n as f64 / (w * SEEDS as f64))
        .collect();
    eprintln!("share of dominated selections per window: {shares:?}");
    assert!(shares[0] > shares[1] && shares[1] > shares[2], "{shares:?}");
    assert!(shares[2] < 0.05, "{shares:?}");
    // Every Pareto-optimal arm keeps being played: the policy spreads over the whole set.
    for arm in (0..5).filter(|&arm| PARETO[arm]) {
        assert!(
            pulls[2][arm] > 100_000 * SEEDS / 10,
            "Pareto arm {arm} starved: {}",
            pulls[2][arm]
        );
    }
}
