//! Invariants of the experiment runner's building blocks, checked with proptest: trial files
//! round-trip every float bit for bit, seeds never collide, recorded counts and curves are
//! well-formed, and the paired tests agree with the textbook formulas computed here.

use pmcts_experiment::stats::{PairedComparison, sign_test_p, student_t_quantile};
use pmcts_experiment::{
    Metric, TrialRecord, TrialSpec, curve_grid, interpolate, mean_curve, recorded_sample_counts,
    seeding,
};
use pmcts_sim::GridSpec;
use pmcts_sim::record::{DecisionRecord, EvaluationRecord, MissionEnd, MissionOutcome, Sample};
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
            peak_rmse: value,
            peak_mae: value,
            peak_fraction: value,
            early_ends: 0,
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

/// The paired t test of `differences` computed from the textbook, independently of
/// `pmcts_experiment::stats`: `None` below two differences or without spread.
struct TextbookPairedT {
    mean: f64,
    /// Sample standard deviation (`n - 1` in the denominator).
    std_dev: f64,
    /// `mean / (std_dev / sqrt(n))`.
    t: f64,
    /// Two-sided p-value with `n - 1` degrees of freedom.
    p: f64,
    /// `t_{0.975, n - 1} * std_dev / sqrt(n)`.
    ci95_half_width: f64,
}

fn textbook_paired_t(differences: &[f64]) -> Option<TextbookPairedT> {
    let n = differences.len();
    let degrees = u32::try_from(n.checked_sub(1)?).ok().filter(|d| *d >= 1)?;
    let count = f64::from(degrees + 1);
    let mean = differences.iter().sum::<f64>() / count;
    let sum_of_squares: f64 = differences.iter().map(|d| (d - mean).powi(2)).sum();
    let std_dev = (sum_of_squares / f64::from(degrees)).sqrt();
    if std_dev == 0.0 {
        return None;
    }
    let standard_error = std_dev / count.sqrt();
    let t = mean / standard_error;
    Some(TextbookPairedT {
        mean,
        std_dev,
        t,
        p: textbook_t_p(t, degrees),
        ci95_half_width: textbook_t_critical_95(degrees) * standard_error,
    })
}

/// `P[|T| >= |t|]` for Student's t with an integer number of degrees of freedom, by the
/// closed forms of Abramowitz and Stegun 26.7.3 (odd) and 26.7.4 (even): with
/// `theta = atan(|t| / sqrt(degrees))`, `A = P[|T| < |t|]` is a finite sum of powers of
/// `cos theta`, each term the previous times `(k - 1) / k * cos^2 theta`. No incomplete beta
/// function, unlike the crate.
fn textbook_t_p(t: f64, degrees: u32) -> f64 {
    let theta = (t.abs() / f64::from(degrees).sqrt()).atan();
    let (sin, cos) = theta.sin_cos();
    let cos_squared = cos * cos;
    let inside = if degrees % 2 == 1 {
        // (2 / pi) (theta + sin (cos + 2/3 cos^3 + ... + [2 4 .. (v-3)] / [1 3 .. (v-2)] cos^(v-2)))
        let mut series = 0.0;
        if degrees > 1 {
            let mut term = cos;
            series = term;
            for k in (3..degrees).step_by(2) {
                term *= f64::from(k - 1) / f64::from(k) * cos_squared;
                series += term;
            }
        }
        2.0 / std::f64::consts::PI * (theta + sin * series)
    } else {
        // sin (1 + 1/2 cos^2 + 1 3 / (2 4) cos^4 + ... + [1 3 .. (v-3)] / [2 4 .. (v-2)] cos^(v-2))
        let mut term = 1.0;
        let mut series = 1.0;
        for k in (2..degrees).step_by(2) {
            term *= f64::from(k - 1) / f64::from(k) * cos_squared;
            series += term;
        }
        sin * series
    };
    1.0 - inside
}

/// The two-sided 95% critical value `t_{0.975, degrees}`: [`textbook_t_p`] `= 0.05`, by
/// bisection.
fn textbook_t_critical_95(degrees: u32) -> f64 {
    let (mut low, mut high) = (0.0_f64, 100.0_f64);
    for _ in 0..200 {
        let middle = 0.5 * (low + high);
        if textbook_t_p(middle, degrees) > 0.05 {
            low = middle;
        } else {
            high = middle;
        }
    }
    0.5 * (low + high)
}

/// The exact two-sided sign test in integers: `min(1, 2 sum_{k <= min} C(n, k) / 2^n)`.
fn exact_sign_test_p(wins: usize, losses: usize) -> f64 {
    let n = wins + losses;
    if n == 0 {
        return 1.0;
    }
    let mut choose: u128 = 1; // C(n, k), updated exactly
    let mut tail: u128 = 0;
    for k in 0..=wins.min(losses) {
        if k > 0 {
            choose = choose * (n - k + 1) as u128 / k as u128;
        }
        tail += choose;
    }
    (2.0 * tail as f64 / 2.0_f64.powi(i32::try_from(n).unwrap())).min(1.0)
}

/// The reference formulas themselves, against published values (Student-t tables and
/// `scipy.stats.t.sf`) and small binomial sums, so that an agreement with a wrong reference
/// cannot pass for a check.
#[test]
fn the_textbook_references_match_published_values() {
    let p_values = [
        (1.0, 1, 0.5),
        (2.0, 10, 0.073_388_0),
        (3.0, 19, 0.007_361_7),
    ];
    for (t, degrees, expected) in p_values {
        let p = textbook_t_p(t, degrees);
        assert!((p - expected).abs() < 1e-6, "t {t}, {degrees}: {p}");
        assert!((textbook_t_p(-t, degrees) - p).abs() < 1e-15);
    }
    // Both parities: two-sided 95% critical values.
    let critical = [
        (1, 12.706_204_7),
        (2, 4.302_652_7),
        (3, 3.182_446_3),
        (5, 2.570_581_8),
        (9, 2.262_157_2),
        (19, 2.093_024_1),
        (30, 2.042_272_5),
    ];
    for (degrees, expected) in critical {
        let value = textbook_t_critical_95(degrees);
        assert!((value - expected).abs() < 1e-6, "{degrees}: {value}");
    }
    assert!((exact_sign_test_p(9, 1) - 22.0 / 1024.0).abs() < 1e-15);
    assert!((exact_sign_test_p(5, 15) - 43_400.0 / 1_048_576.0).abs() < 1e-15);
    assert_eq!(exact_sign_test_p(3, 3), 1.0);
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
            evaluations: vec![EvaluationRecord {
                decision: 1,
                samples: 2,
                rmse: metrics[5],
                mae: metrics[6],
                smse: metrics[7],
                msll: values[0],
                nlpd: metrics[0],
            }],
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

    /// The paired t test, its interval and the sign test agree with the textbook formulas
    /// computed here from scratch ([`textbook_paired_t`], [`exact_sign_test_p`]) on random
    /// pairs with spread, some of them with a missing value (dropped, pair and all).
    #[test]
    fn paired_comparison_matches_the_textbook_formulas(
        rows in prop::collection::vec((-100.0_f64..100.0, -10.0_f64..10.0, 0_u8..16), 2..30),
    ) {
        // One row in sixteen loses its `a` value, one its `b` value.
        let a: Vec<f64> = rows.iter().map(|&(a, _, gap)| if gap == 0 { f64::NAN } else { a }).collect();
        let b: Vec<f64> = rows
            .iter()
            .map(|&(a, step, gap)| if gap == 1 { f64::INFINITY } else { a + step })
            .collect();
        let differences: Vec<f64> = a
            .iter()
            .zip(&b)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(x, y)| y - x)
            .collect();
        let expected = textbook_paired_t(&differences);
        prop_assume!(expected.is_some(), "fewer than two pairs, or no spread");
        let expected = expected.unwrap();
        let comparison = PairedComparison::of(&a, &b);
        prop_assert_eq!(comparison.pairs, differences.len());
        let close = |found: f64, wanted: f64, relative: f64| {
            (found - wanted).abs() <= 1e-12 + relative * wanted.abs()
        };
        prop_assert!(close(comparison.difference.mean, expected.mean, 1e-12),
            "mean {} against {}", comparison.difference.mean, expected.mean);
        prop_assert!(close(comparison.difference.std_dev, expected.std_dev, 1e-10),
            "std dev {} against {}", comparison.difference.std_dev, expected.std_dev);
        prop_assert!(close(comparison.t_statistic, expected.t, 1e-9),
            "t {} against {}", comparison.t_statistic, expected.t);
        // The closed form loses digits to cancellation in `1 - A` near p = 0: absolute 1e-10.
        prop_assert!((comparison.t_p_value - expected.p).abs() <= 1e-10 + 1e-7 * expected.p,
            "p {} against {} (t {}, {} degrees of freedom)",
            comparison.t_p_value, expected.p, expected.t, differences.len() - 1);
        prop_assert!(close(comparison.difference.ci95_half_width, expected.ci95_half_width, 1e-8),
            "95% half-width {} against {}",
            comparison.difference.ci95_half_width, expected.ci95_half_width);
        // The 95% interval leaves out zero exactly when the test rejects at 5%.
        if (comparison.t_p_value - 0.05).abs() > 1e-9 {
            prop_assert_eq!(
                comparison.difference.mean.abs() > comparison.difference.ci95_half_width,
                comparison.t_p_value < 0.05
            );
        }
        let greater = differences.iter().filter(|d| **d > 0.0).count();
        let less = differences.iter().filter(|d| **d < 0.0).count();
        prop_assert_eq!((comparison.b_greater, comparison.b_less), (greater, less));
        prop_assert!((comparison.sign_p_value - exact_sign_test_p(greater, less)).abs() < 1e-12);
    }

    /// Differences without spread (all equal, exactly) or fewer than two pairs have no t
    /// statistic and no t p-value: both NaN, as documented, never a p-value of 0 or 1. The
    /// spread itself is exactly zero, and the sign test still counts the pairs.
    #[test]
    fn paired_t_without_spread_is_undefined(
        a in prop::collection::vec(-1000_i32..1000, 0..30),
        step in -50_i32..50,
    ) {
        let a: Vec<f64> = a.into_iter().map(f64::from).collect();
        let b: Vec<f64> = a.iter().map(|x| x + f64::from(step)).collect();
        let comparison = PairedComparison::of(&a, &b);
        let pairs = a.len();
        prop_assert_eq!(comparison.pairs, pairs);
        prop_assert!(comparison.t_statistic.is_nan(), "t = {}", comparison.t_statistic);
        prop_assert!(comparison.t_p_value.is_nan(), "p = {}", comparison.t_p_value);
        if pairs >= 1 {
            prop_assert_eq!(comparison.difference.mean, f64::from(step));
        }
        if pairs >= 2 {
            prop_assert_eq!(comparison.difference.std_dev, 0.0);
            prop_assert_eq!(comparison.difference.ci95_half_width, 0.0);
        }
        let untied = if step == 0 { 0 } else { pairs };
        let (greater, less) = if step > 0 { (untied, 0) } else { (0, untied) };
        prop_assert_eq!((comparison.b_greater, comparison.b_less), (greater, less));
        prop_assert!((comparison.sign_p_value - exact_sign_test_p(greater, less)).abs() < 1e-12);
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
