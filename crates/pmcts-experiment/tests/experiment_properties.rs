//! Invariants of the experiment runner's building blocks, checked with proptest: trial files
//! round-trip every float bit for bit, seeds never collide, recorded counts and curves are
//! well-formed, and the statistics stay in range.

use pmcts_experiment::stats::{PairedComparison, Spread, sign_test_p, student_t_quantile};
use pmcts_experiment::{
    Metric, TrialRecord, TrialSpec, curve_grid, interpolate, mean_curve, recorded_sample_counts,
    seeding,
};
use pmcts_sim::record::{DecisionRecord, GridSpec, MissionEnd, MissionOutcome, Sample};
use proptest::prelude::*;
use std::collections::HashSet;
use std::path::Path;

/// Any float, with NaN and the infinities far more often than uniform bits would give them.
fn any_float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(-0.0),
    ]
}

fn same_float(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

fn decisions_with(samples: &[usize], values: &[f64]) -> Vec<DecisionRecord> {
    samples
        .iter()
        .zip(values)
        .enumerate()
        .map(|(decision, (&samples, &value))| DecisionRecord {
            decision,
            samples,
            rmse: value,
            mae: value,
            hotspot_rmse: value,
            hotspot_mae: value,
            hotspot_fraction: value,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        })
        .collect()
}

/// Strictly increasing sample counts with finite metric values.
fn mission_decisions() -> impl Strategy<Value = Vec<DecisionRecord>> {
    prop::collection::vec((1_usize..20, 0.0_f64..10.0), 1..15).prop_map(|steps| {
        let mut total = 0;
        let counts: Vec<usize> = steps
            .iter()
            .map(|(step, _)| {
                total += step;
                total
            })
            .collect();
        let values: Vec<f64> = steps.iter().map(|(_, value)| *value).collect();
        decisions_with(&counts, &values)
    })
}

proptest! {
    #[test]
    fn trial_files_round_trip_every_float(
        values in prop::collection::vec(any_float(), 1..40),
        metrics in prop::collection::vec(any_float(), 8),
    ) {
        let outcome = MissionOutcome {
            planner: "pareto_mcts".to_owned(),
            seed: 3,
            decisions: decisions_with(&[1, 2], &metrics[..2]),
            samples: values.chunks(3).map(|chunk| Sample {
                x: chunk[0],
                y: *chunk.get(1).unwrap_or(&0.0),
                value: *chunk.get(2).unwrap_or(&0.0),
            }).collect(),
            path: values.iter().map(|v| [*v, metrics[2], metrics[3]]).collect(),
            grid: GridSpec {
                rows: 1,
                cols: values.len(),
                x_min: metrics[4],
                x_max: metrics[5],
                y_min: metrics[6],
                y_max: metrics[7],
            },
            ground_truth: values.clone(),
            final_mean: values.iter().rev().copied().collect(),
            end: if metrics[0].is_sign_negative() {
                MissionEnd::Stuck {
                    decision: values.len(),
                    pose: [metrics[1], metrics[2], metrics[3]],
                    reason: "boxed in".to_owned(),
                }
            } else {
                MissionEnd::BudgetSpent
            },
            dropped_samples: values.len() / 2,
            distance: metrics[4],
        };
        let record = TrialRecord {
            experiment: "e".to_owned(),
            config_hash: "h".to_owned(),
            spec: TrialSpec {
                trial_index: 0,
                planner_index: 0,
                planner: "pareto_mcts".to_owned(),
                seed_index: 0,
                world_seed: 1,
                trial_seed: 2,
            },
            outcome,
        };
        let path = Path::new("trial.json");
        let bytes = record.to_json(path).unwrap();
        let back = TrialRecord::from_json(&bytes, path).unwrap();
        for (a, b) in record.outcome.ground_truth.iter().zip(&back.outcome.ground_truth) {
            prop_assert!(same_float(*a, *b), "{a} came back as {b}");
        }
        for (a, b) in record.outcome.path.iter().flatten().zip(back.outcome.path.iter().flatten()) {
            prop_assert!(same_float(*a, *b), "{a} came back as {b}");
        }
        prop_assert!(same_float(record.outcome.grid.x_min, back.outcome.grid.x_min));
        prop_assert!(same_float(record.outcome.decisions[1].rmse, back.outcome.decisions[1].rmse));
        prop_assert!(same_float(record.outcome.distance, back.outcome.distance));
        prop_assert_eq!(record.outcome.dropped_samples, back.outcome.dropped_samples);
        match (&record.outcome.end, &back.outcome.end) {
            (MissionEnd::BudgetSpent, MissionEnd::BudgetSpent) => {}
            (
                MissionEnd::Stuck { decision, pose, reason },
                MissionEnd::Stuck { decision: d, pose: p, reason: r },
            ) => {
                prop_assert_eq!((decision, reason), (d, r));
                for (a, b) in pose.iter().zip(p) {
                    prop_assert!(same_float(*a, *b), "{a} came back as {b}");
                }
            }
            (a, b) => prop_assert!(false, "{a:?} came back as {b:?}"),
        }
        prop_assert!(back.to_json(path).unwrap() == bytes);
    }

    #[test]
    fn seeds_of_distinct_indices_never_collide(
        base in any::<u64>(),
        first in 0_u64..1_000_000,
        offset in 1_u64..1_000_000,
    ) {
        let second = first + offset;
        prop_assert_ne!(seeding::trial_seed(base, first), seeding::trial_seed(base, second));
        prop_assert_ne!(seeding::world_seed(base, first), seeding::world_seed(base, second));
        let seeds: HashSet<u64> =
            [seeding::trial_seed(base, first), seeding::world_seed(base, first)].into();
        prop_assert_eq!(seeds.len(), 2);
    }

    #[test]
    fn recorded_counts_increase_and_end_at_the_budget(
        every in 1_usize..500,
        budget in 1_usize..5_000,
    ) {
        let counts = recorded_sample_counts(every, budget);
        prop_assert_eq!(counts.last().copied(), Some(budget));
        prop_assert!(counts.windows(2).all(|pair| pair[0] < pair[1]));
        prop_assert!(counts.iter().all(|count| *count == budget || count % every == 0));
        let grid = curve_grid(budget);
        prop_assert_eq!(grid.last().copied(), Some(budget));
        prop_assert!(grid.len() <= 201);
    }

    #[test]
    fn interpolation_stays_between_the_bracketing_decisions(
        decisions in mission_decisions(),
        probe in 0_usize..300,
    ) {
        if let Some(value) = interpolate(&decisions, Metric::Rmse, probe) {
            let after = decisions.partition_point(|record| record.samples < probe);
            let upper = decisions[after].rmse;
            let lower =
                if decisions[after].samples == probe { upper } else { decisions[after - 1].rmse };
            prop_assert!(value >= lower.min(upper) - 1e-12 && value <= lower.max(upper) + 1e-12);
        } else {
            let (first, last) = (decisions[0].samples, decisions[decisions.len() - 1].samples);
            prop_assert!(probe < first || probe > last);
        }
    }

    #[test]
    fn curve_bands_contain_their_means(trials in prop::collection::vec(mission_decisions(), 1..6)) {
        let views: Vec<&[DecisionRecord]> = trials.iter().map(Vec::as_slice).collect();
        let max = trials.iter().map(|t| t.last().unwrap().samples).max().unwrap();
        for point in mean_curve(&views, Metric::Mae, &curve_grid(max)) {
            prop_assert!(point.low <= point.mean + 1e-12 && point.mean <= point.high + 1e-12);
            prop_assert!((point.high - point.mean - (point.mean - point.low)).abs() < 1e-9);
        }
    }

    #[test]
    fn statistics_stay_in_range(
        values in prop::collection::vec(-1e6_f64..1e6, 2..30),
        shift in -10.0_f64..10.0,
    ) {
        let spread = Spread::of(&values);
        prop_assert!(spread.std_dev >= 0.0 && spread.ci95_half_width >= 0.0);
        let shifted: Vec<f64> = values.iter().map(|v| v + shift).collect();
        let comparison = PairedComparison::of(&values, &shifted);
        prop_assert!((comparison.difference.mean - shift).abs() < 1e-6);
        prop_assert!(comparison.b_greater + comparison.b_less <= comparison.pairs);
        if comparison.t_p_value.is_finite() {
            prop_assert!((0.0..=1.0).contains(&comparison.t_p_value));
        }
        prop_assert!((0.0..=1.0).contains(&comparison.sign_p_value));
    }

    #[test]
    fn sign_test_is_symmetric_and_t_quantiles_decrease(
        wins in 0_usize..60,
        losses in 0_usize..60,
        degrees in 1.0_f64..200.0,
    ) {
        let p = sign_test_p(wins, losses);
        prop_assert!((0.0..=1.0).contains(&p));
        prop_assert_eq!(p, sign_test_p(losses, wins));
        prop_assert!(student_t_quantile(0.975, degrees) > student_t_quantile(0.975, degrees + 1.0));
        prop_assert!(student_t_quantile(0.975, degrees) > 1.959);
    }
}
