//! Shared helpers of the experiment module's unit tests: synthetic mission outcomes and scratch
//! directories.

use pmcts_sim::GridSpec;
use pmcts_sim::record::{DecisionRecord, MissionOutcome, Sample};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::path::PathBuf;

/// A decision record whose metrics are simple functions of `value`.
pub(crate) fn decision(index: usize, samples: usize, value: f64) -> DecisionRecord {
    DecisionRecord {
        decision: index,
        samples,
        rmse: value,
        mae: value / 2.0,
        hotspot_rmse: value * 1.5,
        hotspot_mae: value * 0.75,
        hotspot_fraction: 1.0 / (1.0 + value),
        peak_rmse: value * 2.0,
        peak_mae: value,
        peak_fraction: 0.5 / (1.0 + value),
        early_ends: index as u64 % 3,
        x: 100.0 * index as f64,
        y: 50.0 * index as f64,
        theta: 0.1 * index as f64,
    }
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1_u64 << 53) as f64
}

/// A mission outcome on a `grid_size x grid_size` grid over a 10 km square: decisions of
/// `samples_per_decision` samples each until at least `budget` samples, with errors that fall as
/// samples accrue, all drawn from a ChaCha8 stream seeded by the planner label and `seed`.
pub(crate) fn synthetic_outcome(
    planner: &str,
    seed: u64,
    budget: usize,
    samples_per_decision: usize,
    grid_size: usize,
) -> MissionOutcome {
    let label_hash = planner
        .bytes()
        .fold(0_u64, |hash, byte| hash.wrapping_mul(31) ^ u64::from(byte));
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ label_hash);
    let extent = 10_000.0;
    let grid = GridSpec {
        rows: grid_size,
        cols: grid_size,
        x_min: 0.0,
        x_max: extent,
        y_min: 0.0,
        y_max: extent,
    };
    let ground_truth: Vec<f64> = (0..grid_size * grid_size)
        .map(|_| uniform(&mut rng))
        .collect();
    let final_mean: Vec<f64> = ground_truth
        .iter()
        .map(|v| v + 0.1 * (uniform(&mut rng) - 0.5))
        .collect();
    let mut decisions = Vec::new();
    let mut samples = Vec::new();
    let mut path = vec![[extent / 2.0, extent / 2.0, 0.0]];
    let mut taken = 0;
    while taken < budget.max(1) {
        for _ in 0..samples_per_decision.max(1) {
            let (x, y) = (extent * uniform(&mut rng), extent * uniform(&mut rng));
            samples.push(Sample {
                x,
                y,
                value: uniform(&mut rng),
            });
            path.push([x, y, 0.0]);
        }
        taken = samples.len();
        let mut record = decision(
            decisions.len(),
            taken,
            1.0 / (1.0 + taken as f64) + 0.01 * uniform(&mut rng),
        );
        record.hotspot_fraction = uniform(&mut rng);
        decisions.push(record);
    }
    MissionOutcome {
        planner: planner.to_owned(),
        seed,
        decisions,
        evaluations: Vec::new(),
        samples,
        path,
        grid,
        ground_truth,
        final_mean,
        end: pmcts_sim::record::MissionEnd::BudgetSpent,
        dropped_samples: 0,
        distance: 200.0 * taken as f64,
    }
}

/// A fresh, empty scratch directory unique to this process and `name`.
pub(crate) fn temporary_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pmcts-sim-{}-{name}", std::process::id()));
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("scratch directory can be removed");
    }
    std::fs::create_dir_all(&dir).expect("scratch directory can be created");
    dir
}
