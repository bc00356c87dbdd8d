//! Metric curves across seeds: a metric against the number of samples, as a mean with a 95%
//! confidence band (the paper's Fig. 7, 10 and 11).
//!
//! Decisions take several samples at once and different seeds decide at different sample
//! counts, so each trial's curve is first put on a common grid of sample counts by linear
//! interpolation between the decisions that bracket a count (no extrapolation: a trial has no
//! value before its first or after its last decision). At each count the band is the mean across
//! seeds plus and minus the half-width of the Student-t 95% confidence interval of that mean.
//! A count is plotted only where every seed has a value, so the curve never switches silently to
//! a subset of the seeds.

use crate::stats::Spread;
use pmcts_sim::record::DecisionRecord;

pub use pmcts_eval::Metric;

/// One point of a curve across seeds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// Number of samples.
    pub samples: usize,
    /// Mean across seeds.
    pub mean: f64,
    /// Lower edge of the 95% band (the mean when there is a single seed).
    pub low: f64,
    /// Upper edge of the 95% band.
    pub high: f64,
}

/// The metric after `samples` samples, interpolated linearly between the bracketing decisions
/// that hold a value of it; `None` outside that range. Decisions whose value is not finite
/// (between the metric points of a mission on a large estimation grid, see
/// `MissionConfig::metrics_every`) are passed over.
#[must_use]
pub fn interpolate(decisions: &[DecisionRecord], metric: Metric, samples: usize) -> Option<f64> {
    let valid = |record: &&DecisionRecord| record.metric(metric).is_finite();
    let after = decisions.partition_point(|record| record.samples < samples);
    let upper = decisions[after..].iter().find(valid)?;
    if upper.samples == samples {
        return Some(upper.metric(metric));
    }
    let lower = decisions[..after].iter().rev().find(valid)?;
    let (low_value, high_value) = (lower.metric(metric), upper.metric(metric));
    let weight = (samples - lower.samples) as f64 / (upper.samples - lower.samples) as f64;
    Some(low_value + weight * (high_value - low_value))
}

/// The sample counts at which curves are evaluated: about 200 evenly spaced counts up to
/// `max_samples`, always including `max_samples`.
#[must_use]
pub fn curve_grid(max_samples: usize) -> Vec<usize> {
    if max_samples == 0 {
        return Vec::new();
    }
    let step = max_samples.div_ceil(200).max(1);
    let mut grid: Vec<usize> = (1..=max_samples / step).map(|k| k * step).collect();
    if grid.last() != Some(&max_samples) {
        grid.push(max_samples);
    }
    grid
}

/// The mean curve of `metric` over trials (one decision list per seed) on `grid`.
#[must_use]
pub fn mean_curve(trials: &[&[DecisionRecord]], metric: Metric, grid: &[usize]) -> Vec<CurvePoint> {
    let mut points = Vec::with_capacity(grid.len());
    let mut values = Vec::with_capacity(trials.len());
    for &samples in grid {
        values.clear();
        values.extend(
            trials
                .iter()
                .filter_map(|decisions| interpolate(decisions, metric, samples)),
        );
        if trials.is_empty() || values.len() < trials.len() {
            continue;
        }
        let spread = Spread::of(&values);
        let half_width = if spread.ci95_half_width.is_finite() {
            spread.ci95_half_width
        } else {
            0.0
        };
        points.push(CurvePoint {
            samples,
            mean: spread.mean,
            low: spread.mean - half_width,
            high: spread.mean + half_width,
        });
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::student_t_quantile;
    use crate::test_support::decision;
    use approx::assert_relative_eq;

    fn decisions(points: &[(usize, f64)]) -> Vec<DecisionRecord> {
        points
            .iter()
            .enumerate()
            .map(|(i, &(samples, value))| decision(i, samples, value))
            .collect()
    }

    #[test]
    fn interpolation_is_linear_between_decisions_and_absent_outside() {
        let trial = decisions(&[(10, 1.0), (20, 3.0), (40, 2.0)]);
        let table = [
            (9, None),
            (10, Some(1.0)),
            (15, Some(2.0)),
            (20, Some(3.0)),
            (30, Some(2.5)),
            (40, Some(2.0)),
            (41, None),
        ];
        for (samples, expected) in table {
            assert_eq!(
                interpolate(&trial, Metric::Rmse, samples),
                expected,
                "at {samples}"
            );
        }
        assert_eq!(interpolate(&trial, Metric::Mae, 15), Some(1.0));
        // A decision without a value (between metric points) is passed over.
        let mut with_nan = trial.clone();
        with_nan[1].rmse = f64::NAN;
        assert_relative_eq!(
            interpolate(&with_nan, Metric::Rmse, 15).unwrap(),
            1.0 + 5.0 / 30.0
        );
        assert_eq!(
            interpolate(&with_nan, Metric::Rmse, 20),
            Some(1.0 + 1.0 / 3.0)
        );
        assert_eq!(interpolate(&with_nan, Metric::Rmse, 40), Some(2.0));
        with_nan[2].rmse = f64::INFINITY;
        assert_eq!(interpolate(&with_nan, Metric::Rmse, 15), None);
    }

    #[test]
    fn grid_is_even_and_ends_at_the_maximum() {
        assert_eq!(curve_grid(5), [1, 2, 3, 4, 5]);
        let grid = curve_grid(1000);
        assert_eq!(grid.len(), 200);
        assert_eq!((grid[0], grid[199]), (5, 1000));
        let grid = curve_grid(401);
        assert_eq!(*grid.last().unwrap(), 401);
        assert!(grid.windows(2).all(|pair| pair[0] < pair[1]));
        assert!(curve_grid(0).is_empty());
    }

    #[test]
    fn mean_curve_averages_seeds_with_a_t_band_where_all_seeds_have_values() {
        let first = decisions(&[(10, 1.0), (20, 2.0)]);
        let second = decisions(&[(10, 3.0), (30, 5.0)]);
        let trials = [first.as_slice(), second.as_slice()];
        let curve = mean_curve(&trials, Metric::Rmse, &[5, 10, 20, 30]);
        // 5 is before both first decisions, 30 is after the first trial's last decision.
        assert_eq!(
            curve.iter().map(|point| point.samples).collect::<Vec<_>>(),
            [10, 20]
        );
        assert_relative_eq!(curve[0].mean, 2.0);
        let half_width = student_t_quantile(0.975, 1.0) * 2.0_f64.sqrt() / 2.0_f64.sqrt();
        assert_relative_eq!(curve[0].high - curve[0].mean, half_width, epsilon = 1e-9);
        assert_relative_eq!(curve[0].mean - curve[0].low, half_width, epsilon = 1e-9);
        // At 20: 2.0 and the interpolated 4.0.
        assert_relative_eq!(curve[1].mean, 3.0);
        let single = mean_curve(&trials[..1], Metric::Rmse, &[10]);
        assert_eq!((single[0].low, single[0].high), (1.0, 1.0));
    }
}
