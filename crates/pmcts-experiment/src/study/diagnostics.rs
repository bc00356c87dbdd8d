//! The per-world diagnostics of a study: properties of the reference condition's worlds, rebuilt
//! from their seeds, against the focus planner's final RMSE difference there, with Pearson's and
//! Spearman's correlations.

use crate::config::ExperimentConfig;
use crate::curves::Metric;
use crate::error::ExperimentError;
use crate::seeding;
use crate::stats::student_t_two_sided_p;
use crate::study::results::ConditionResults;
use pmcts_sim::config::FieldConfig;
use pmcts_sim::world::World;

/// Properties of one world of the reference condition, and the focus planner's final RMSE
/// difference against the first baseline there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldDiagnostic {
    /// The seed index.
    pub seed_index: u64,
    /// Focus minus baseline final RMSE on this world.
    pub rmse_difference: f64,
    /// Fraction of estimation cells above the midpoint of the field's range.
    pub hotspot_area_fraction: f64,
    /// Smallest distance between two source centres (metres; NaN for a grid world or a single
    /// source).
    pub source_separation: f64,
    /// Largest minus smallest ground-truth value on the estimation grid.
    pub field_range: f64,
}

/// The diagnostics of the reference condition's worlds.
pub(crate) fn world_diagnostics(
    results: &ConditionResults<'_>,
    experiment: &ExperimentConfig,
    focus: &str,
    baseline: &str,
) -> Result<Vec<WorldDiagnostic>, ExperimentError> {
    let difference: Vec<f64> = results
        .finals(baseline, Metric::Rmse)
        .iter()
        .zip(results.finals(focus, Metric::Rmse))
        .map(|(b, f)| f - b)
        .collect();
    let Some(trials) = results.trials.get(focus) else {
        return Ok(Vec::new());
    };
    let base_seed = experiment.experiment.base_seed;
    let mut rows = Vec::with_capacity(trials.len());
    for (trial, rmse_difference) in trials.iter().zip(difference) {
        // The world as the trial's mission built it, and the ground truth it scored against.
        let world = World::build(
            &experiment.world.validate()?,
            seeding::world_seed(base_seed, trial.seed_index),
        )?;
        let truth: Vec<f64> = world
            .ground_truth()
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        let (low, high) = truth
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let midpoint = 0.5 * (low + high);
        let hotspot_area_fraction =
            truth.iter().filter(|&&v| v > midpoint).count() as f64 / truth.len().max(1) as f64;
        let source_separation = if matches!(experiment.world.field, FieldConfig::Synthetic(_)) {
            let sources = world.sources().unwrap_or(&[]);
            let mut closest = f64::NAN;
            for (i, a) in sources.iter().enumerate() {
                for b in &sources[i + 1..] {
                    let distance = (a.centre_x - b.centre_x).hypot(a.centre_y - b.centre_y);
                    closest = if closest.is_nan() {
                        distance
                    } else {
                        closest.min(distance)
                    };
                }
            }
            closest
        } else {
            f64::NAN
        };
        rows.push(WorldDiagnostic {
            seed_index: trial.seed_index,
            rmse_difference,
            hotspot_area_fraction,
            source_separation,
            field_range: high - low,
        });
    }
    Ok(rows)
}

/// The diagnostics' world properties by name, each with its value per world.
pub(crate) fn diagnostic_properties(
    diagnostics: &[WorldDiagnostic],
) -> [(&'static str, Vec<f64>); 3] {
    [
        (
            "hotspot area fraction",
            diagnostics
                .iter()
                .map(|d| d.hotspot_area_fraction)
                .collect(),
        ),
        (
            "source separation (m)",
            diagnostics.iter().map(|d| d.source_separation).collect(),
        ),
        (
            "field range",
            diagnostics.iter().map(|d| d.field_range).collect(),
        ),
    ]
}

/// Pearson's correlation of the finite pairs, with the two-sided p-value of `r = 0`.
pub(crate) fn pearson(x: &[f64], y: &[f64]) -> (f64, f64, usize) {
    let pairs: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(&a, &b)| (a, b))
        .collect();
    let n = pairs.len();
    if n < 3 {
        return (f64::NAN, f64::NAN, n);
    }
    let mean = |values: &mut dyn Iterator<Item = f64>| values.sum::<f64>() / n as f64;
    let mx = mean(&mut pairs.iter().map(|p| p.0));
    let my = mean(&mut pairs.iter().map(|p| p.1));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(a, b) in &pairs {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
        syy += (b - my) * (b - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return (f64::NAN, f64::NAN, n);
    }
    let r = (sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0);
    let degrees = (n - 2) as f64;
    let p = if r.abs() >= 1.0 {
        0.0
    } else {
        student_t_two_sided_p(r * (degrees / (1.0 - r * r)).sqrt(), degrees)
    };
    (r, p, n)
}

/// Ranks (1-based, ties averaged) of the finite values; NaN stays NaN.
fn ranks(values: &[f64]) -> Vec<f64> {
    let mut order: Vec<usize> = (0..values.len())
        .filter(|&i| values[i].is_finite())
        .collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let mut ranks = vec![f64::NAN; values.len()];
    let mut start = 0;
    while start < order.len() {
        let mut end = start;
        while end + 1 < order.len() && values[order[end + 1]] == values[order[start]] {
            end += 1;
        }
        let rank = (start + end) as f64 / 2.0 + 1.0;
        for &index in &order[start..=end] {
            ranks[index] = rank;
        }
        start = end + 1;
    }
    ranks
}

/// Spearman's rank correlation: Pearson's on the ranks of the pairs where both are finite.
pub(crate) fn spearman(x: &[f64], y: &[f64]) -> (f64, f64, usize) {
    let keep: Vec<usize> = (0..x.len().min(y.len()))
        .filter(|&i| x[i].is_finite() && y[i].is_finite())
        .collect();
    let xs: Vec<f64> = keep.iter().map(|&i| x[i]).collect();
    let ys: Vec<f64> = keep.iter().map(|&i| y[i]).collect();
    pearson(&ranks(&xs), &ranks(&ys))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_average_ties() {
        assert_eq!(ranks(&[3.0, 1.0, 3.0, 2.0]), vec![3.5, 1.0, 3.5, 2.0]);
        let with_nan = ranks(&[f64::NAN, 5.0, 4.0]);
        assert!(with_nan[0].is_nan());
        assert_eq!(&with_nan[1..], &[2.0, 1.0]);
    }

    #[test]
    fn correlations_match_hand_computed_values() {
        // x = 1..5, y = 2x + noise: Python's statistics.correlation gives 0.9970839152783122.
        let x = [1.0, 2.0, 3.0, 4.0, 5.0];
        let y = [2.1, 3.9, 6.2, 7.8, 10.5];
        let (r, p, n) = pearson(&x, &y);
        assert_eq!(n, 5);
        assert!((r - 0.997_083_915_278_312_2).abs() < 1e-12, "{r}");
        assert!(p < 0.01, "{p}");
        // Monotone: Spearman's rho is exactly 1.
        let (rho, _, _) = spearman(&x, &y);
        assert!((rho - 1.0).abs() < 1e-12);
        // Anti-correlated and with a NaN pair dropped.
        let (r, _, n) = pearson(&[1.0, 2.0, f64::NAN, 4.0], &[4.0, 3.0, 0.0, 1.0]);
        assert_eq!(n, 3);
        assert!(r < -0.9);
        assert!(pearson(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).0.is_nan());
    }
}
