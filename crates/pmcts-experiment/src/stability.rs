//! Whether long missions' maps keep getting better: a stability criterion over an experiment's
//! trials (`cargo xtask stability DIR`), as `experiments/large.toml` registers it.
//!
//! For each mission, at every metric point after [`StabilityRule::after`] samples, the global
//! RMSE may exceed the mission's own running minimum (the smallest RMSE at any metric point up
//! to and including that one) by at most [`StabilityRule::tolerance`]; and for each planner,
//! the mean final RMSE over its seeds must be below the mean RMSE at the first metric point at
//! or after [`StabilityRule::midpoint`] samples. The RMSE is the map's at the mission's metric
//! points, or with [`StabilityScores::EvaluationPoints`] the one at the world's evaluation
//! points (`world.evaluation_points`, scored when the mission's map is).

use crate::error::ExperimentError;
use crate::figures::backend::{DrawResult, draw_png, font};
use crate::figures::colours::planner_colour;
use crate::figures::curves::significant_label;
use crate::figures::figure_error;
use crate::trials::TrialRecord;
use plotters::coord::combinators::BindKeyPoints;
use plotters::prelude::*;
use pmcts_sim::record::{DecisionRecord, EvaluationRecord};
use std::fmt::Write as _;
use std::path::Path;

/// The registered thresholds of a stability criterion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityRule {
    /// Metric points after this many samples are judged.
    pub after: usize,
    /// Largest allowed excess over the running minimum, as a fraction (0.05: 5%).
    pub tolerance: f64,
    /// The mean final RMSE must be below the mean RMSE at this many samples.
    pub midpoint: usize,
    /// Which RMSE is judged.
    pub scores: StabilityScores,
}

/// Which RMSE a [`StabilityRule`] judges.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StabilityScores {
    /// The map's RMSE on the estimation grid at the mission's metric points
    /// ([`DecisionRecord::rmse`]).
    #[default]
    Map,
    /// The RMSE at the world's evaluation points ([`EvaluationRecord::rmse`]).
    EvaluationPoints,
}

/// One mission's part of the criterion.
#[derive(Clone, Debug, PartialEq)]
pub struct MissionStability {
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// The largest `rmse / running minimum - 1` at a judged metric point (0 when none exceeds
    /// it), and the sample count where it happened.
    pub worst_excess: (f64, usize),
    /// RMSE at the first metric point at or after the midpoint (NaN when the mission ended
    /// before it).
    pub rmse_at_midpoint: f64,
    /// RMSE at the last metric point.
    pub final_rmse: f64,
}

impl MissionStability {
    /// Whether the mission's curve stays within the tolerance.
    pub fn holds(&self, rule: &StabilityRule) -> bool {
        self.worst_excess.0 <= rule.tolerance
    }
}

/// A planner's part of the criterion: means over its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerStability {
    /// The planner's label.
    pub planner: String,
    /// Missions (seeds).
    pub missions: usize,
    /// Mean RMSE at the midpoint.
    pub mean_at_midpoint: f64,
    /// Mean final RMSE.
    pub mean_final: f64,
}

impl PlannerStability {
    /// Whether the mean final RMSE is below the mean at the midpoint.
    pub fn holds(&self) -> bool {
        self.mean_final < self.mean_at_midpoint
    }
}

/// The criterion over an experiment's trials.
#[derive(Clone, Debug, PartialEq)]
pub struct StabilityReport {
    /// The thresholds.
    pub rule: StabilityRule,
    /// Every mission, in trial order.
    pub missions: Vec<MissionStability>,
    /// Every planner, in order of first appearance.
    pub planners: Vec<PlannerStability>,
}

/// The scored metric points of a mission: `(samples, rmse)` where the RMSE is finite.
fn metric_points(decisions: &[DecisionRecord]) -> Vec<(usize, f64)> {
    finite(decisions.iter().map(|record| (record.samples, record.rmse)))
}

/// The points whose RMSE is finite.
fn finite(points: impl Iterator<Item = (usize, f64)>) -> Vec<(usize, f64)> {
    points.filter(|point| point.1.is_finite()).collect()
}

/// A trial's `(samples, rmse)` points of the RMSE that `scores` names, where it is finite.
pub fn scored_points(record: &TrialRecord, scores: StabilityScores) -> Vec<(usize, f64)> {
    match scores {
        StabilityScores::Map => metric_points(&record.outcome.decisions),
        StabilityScores::EvaluationPoints => evaluation_points(&record.outcome.evaluations),
    }
}

fn evaluation_points(evaluations: &[EvaluationRecord]) -> Vec<(usize, f64)> {
    finite(
        evaluations
            .iter()
            .map(|record| (record.samples, record.rmse)),
    )
}

/// One mission's figures under `rule`, from its `(samples, rmse)` points in order.
pub fn assess_mission(
    planner: &str,
    seed_index: u64,
    points: &[(usize, f64)],
    rule: &StabilityRule,
) -> MissionStability {
    let mut running = f64::INFINITY;
    let mut worst = (0.0_f64, 0);
    for &(samples, rmse) in points {
        running = running.min(rmse);
        let excess = rmse / running - 1.0;
        if samples > rule.after && excess > worst.0 {
            worst = (excess, samples);
        }
    }
    let at_midpoint = points
        .iter()
        .find(|(samples, _)| *samples >= rule.midpoint)
        .map_or(f64::NAN, |point| point.1);
    MissionStability {
        planner: planner.to_owned(),
        seed_index,
        worst_excess: worst,
        rmse_at_midpoint: at_midpoint,
        final_rmse: points.last().map_or(f64::NAN, |point| point.1),
    }
}

impl StabilityReport {
    /// The criterion over `records` (trials of one experiment).
    pub fn assess(records: &[TrialRecord], rule: StabilityRule) -> StabilityReport {
        let missions: Vec<MissionStability> = records
            .iter()
            .map(|record| {
                assess_mission(
                    &record.spec.planner,
                    record.spec.seed_index,
                    &scored_points(record, rule.scores),
                    &rule,
                )
            })
            .collect();
        let mut planners: Vec<PlannerStability> = Vec::new();
        for mission in &missions {
            if planners.iter().all(|p| p.planner != mission.planner) {
                let own: Vec<&MissionStability> = missions
                    .iter()
                    .filter(|m| m.planner == mission.planner)
                    .collect();
                let mean = |f: fn(&MissionStability) -> f64| {
                    own.iter().map(|m| f(m)).sum::<f64>() / own.len() as f64
                };
                planners.push(PlannerStability {
                    planner: mission.planner.clone(),
                    missions: own.len(),
                    mean_at_midpoint: mean(|m| m.rmse_at_midpoint),
                    mean_final: mean(|m| m.final_rmse),
                });
            }
        }
        StabilityReport {
            rule,
            missions,
            planners,
        }
    }

    /// Whether every mission and every planner meets the criterion (false without missions).
    pub fn met(&self) -> bool {
        !self.missions.is_empty()
            && self.missions.iter().all(|m| m.holds(&self.rule))
            && self.planners.iter().all(PlannerStability::holds)
    }

    /// The report as Markdown: the verdict, then one table per part.
    pub fn markdown(&self) -> String {
        let rule = &self.rule;
        let mut out = String::new();
        let held = self.missions.iter().filter(|m| m.holds(rule)).count();
        let _ = writeln!(
            out,
            "Stability criterion: **{}**, on {}. S1 (every metric point after {} samples at \
             most {}% above the mission's running minimum) holds for {held} of {} missions; S2 \
             (mean final RMSE below the mean at {} samples) holds for {} of {} planners.\n",
            if self.met() { "met" } else { "not met" },
            match rule.scores {
                StabilityScores::Map => "the map's RMSE at the metric points",
                StabilityScores::EvaluationPoints => "the RMSE at the evaluation points",
            },
            rule.after,
            100.0 * rule.tolerance,
            self.missions.len(),
            rule.midpoint,
            self.planners.iter().filter(|p| p.holds()).count(),
            self.planners.len()
        );
        out.push_str(
            "| planner | seed | largest excess over the running minimum | at samples | RMSE at \
             midpoint | final RMSE | S1 |\n|---|---:|---:|---:|---:|---:|---|\n",
        );
        for m in &self.missions {
            let at = if m.worst_excess.1 == 0 {
                "-".to_owned()
            } else {
                m.worst_excess.1.to_string()
            };
            let _ = writeln!(
                out,
                "| {} | {} | {:.2}% | {at} | {:.4} | {:.4} | {} |",
                m.planner,
                m.seed_index,
                100.0 * m.worst_excess.0,
                m.rmse_at_midpoint,
                m.final_rmse,
                if m.holds(rule) { "holds" } else { "fails" }
            );
        }
        out.push_str(
            "\n| planner | missions | mean RMSE at midpoint | mean final RMSE | S2 |\n\
             |---|---:|---:|---:|---|\n",
        );
        for p in &self.planners {
            let _ = writeln!(
                out,
                "| {} | {} | {:.4} | {:.4} | {} |",
                p.planner,
                p.missions,
                p.mean_at_midpoint,
                p.mean_final,
                if p.holds() { "holds" } else { "fails" }
            );
        }
        out
    }
}

/// Draws every mission's RMSE curve of `scores` (one line per mission, one colour per planner,
/// log axis) to a PNG at `path`.
///
/// # Errors
/// [`ExperimentError`] when the figure cannot be drawn or written.
pub fn draw_stability_curves(
    path: &Path,
    records: &[TrialRecord],
    scores: StabilityScores,
) -> Result<(), ExperimentError> {
    crate::figures::backend::register_font()?;
    draw_curves(path, records, scores).map_err(|error| figure_error(path, &*error))
}

/// Every mission's `(samples, rmse)` metric points with its planner, and the planners in order
/// of first appearance.
type MissionCurves<'a> = (Vec<(&'a str, Vec<(f64, f64)>)>, Vec<&'a str>);

fn mission_curves(records: &[TrialRecord], scores: StabilityScores) -> MissionCurves<'_> {
    let curves: Vec<(&str, Vec<(f64, f64)>)> = records
        .iter()
        .map(|record| {
            let points = scored_points(record, scores)
                .into_iter()
                .map(|(samples, rmse)| (samples as f64, rmse))
                .collect();
            (record.spec.planner.as_str(), points)
        })
        .collect();
    let mut planners: Vec<&str> = Vec::new();
    for (planner, _) in &curves {
        if !planners.contains(planner) {
            planners.push(planner);
        }
    }
    (curves, planners)
}

fn draw_curves(path: &Path, records: &[TrialRecord], scores: StabilityScores) -> DrawResult {
    let (curves, planners) = mission_curves(records, scores);
    let caption = match scores {
        StabilityScores::Map => "global RMSE of every mission along the mission (log scale)",
        StabilityScores::EvaluationPoints => {
            "RMSE at the evaluation points of every mission along the mission (log scale)"
        }
    };
    let values = || curves.iter().flat_map(|(_, points)| points.iter());
    let right = values().map(|p| p.0).fold(1.0, f64::max);
    let low = values()
        .map(|p| p.1)
        .filter(|v| *v > 0.0)
        .fold(f64::INFINITY, f64::min);
    let high = values().map(|p| p.1).fold(0.0, f64::max);
    let (bottom, top) = if low.is_finite() && high > low {
        (0.9 * low, 1.1 * high)
    } else {
        (1e-3, 1.0)
    };
    draw_png(path, (1200, 700), |root| {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(root)
            .caption(caption, font(21))
            .margin(16)
            .margin_right(30)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(
                0.0..right,
                (bottom..top)
                    .log_scale()
                    .with_key_points(fine_log_ticks(bottom, top)),
            )?;
        chart
            .configure_mesh()
            .x_label_formatter(&|samples| format!("{samples:.0}"))
            .y_label_formatter(&|value| significant_label(*value))
            .x_desc("samples")
            .y_desc("RMSE")
            .label_style(font(15))
            .axis_desc_style(font(17))
            .draw()?;
        for (index, planner) in planners.iter().enumerate() {
            let colour = planner_colour(index);
            let mut first = true;
            for (owner, points) in curves.iter().filter(|(owner, _)| owner == planner) {
                let series = chart.draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(2),
                ))?;
                if first {
                    series.label(*owner).legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 24, y)], colour.stroke_width(3))
                    });
                    first = false;
                }
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(font(16))
            .draw()?;
        Ok(())
    })
}

/// Ticks of a logarithmic axis spanning less than a decade or two: 1, 1.5, 2, 3, ..., 9 times
/// the powers of ten within `[bottom, top]`.
fn fine_log_ticks(bottom: f64, top: f64) -> Vec<f64> {
    let mut ticks = Vec::new();
    let (first, last) = (bottom.log10().floor() as i32, top.log10().ceil() as i32);
    for exponent in first..=last {
        for mantissa in [1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0] {
            let tick = mantissa * 10f64.powi(exponent);
            if (bottom..=top).contains(&tick) {
                ticks.push(tick);
            }
        }
    }
    ticks
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(decision: usize, samples: usize, rmse: f64) -> DecisionRecord {
        DecisionRecord {
            decision,
            samples,
            rmse,
            mae: f64::NAN,
            hotspot_rmse: f64::NAN,
            hotspot_mae: f64::NAN,
            hotspot_fraction: f64::NAN,
            peak_rmse: f64::NAN,
            peak_mae: f64::NAN,
            peak_fraction: f64::NAN,
            early_ends: 0,
            x: 0.0,
            y: 0.0,
            theta: 0.0,
        }
    }

    fn decisions(points: &[(usize, f64)]) -> Vec<DecisionRecord> {
        points
            .iter()
            .enumerate()
            .map(|(decision, &(samples, rmse))| record(decision, samples, rmse))
            .collect()
    }

    const RULE: StabilityRule = StabilityRule {
        after: 2_000,
        tolerance: 0.05,
        midpoint: 5_000,
        scores: StabilityScores::Map,
    };

    #[test]
    fn a_rise_after_the_threshold_fails_and_one_before_it_does_not() {
        // Falls to 0.10 by 3,000, rises 4% (within 5%), ends at 0.08.
        let steady = decisions(&[
            (1_000, 0.2),
            (1_500, 0.25),
            (3_000, 0.1),
            (5_000, 0.104),
            (10_000, 0.08),
        ]);
        let m = assess_mission("p", 0, &metric_points(&steady), &RULE);
        assert!(m.holds(&RULE), "{m:?}");
        assert!((m.worst_excess.0 - 0.04).abs() < 1e-12);
        assert_eq!(m.worst_excess.1, 5_000);
        assert_eq!((m.rmse_at_midpoint, m.final_rmse), (0.104, 0.08));
        // The rise at 1,500 (25%) comes before 2,000 and is not judged; NaN points are skipped.
        let mut jumpy = steady.clone();
        jumpy.insert(3, record(9, 4_000, f64::NAN));
        jumpy[4].rmse = 0.106;
        let m = assess_mission("p", 1, &metric_points(&jumpy), &RULE);
        assert!(!m.holds(&RULE), "{m:?}");
        assert_eq!(m.worst_excess.1, 5_000);
    }

    #[test]
    fn evaluation_scores_are_judged_like_the_maps() {
        let evaluation = |samples: usize, rmse: f64| EvaluationRecord {
            decision: samples / 5,
            samples,
            rmse,
            mae: f64::NAN,
            smse: f64::NAN,
            msll: f64::NAN,
            nlpd: f64::NAN,
        };
        let records = [
            evaluation(1_000, 30.0),
            evaluation(2_500, f64::NAN),
            evaluation(3_000, 20.0),
            evaluation(5_000, 21.5),
        ];
        let points = evaluation_points(&records);
        assert_eq!(points, [(1_000, 30.0), (3_000, 20.0), (5_000, 21.5)]);
        let m = assess_mission("p", 0, &points, &RULE);
        assert!(!m.holds(&RULE), "a 7.5% rise after 2,000 samples: {m:?}");
        assert!((m.worst_excess.0 - 0.075).abs() < 1e-12);
    }

    #[test]
    fn a_mission_ending_before_the_midpoint_has_no_midpoint_value() {
        let short = decisions(&[(1_000, 0.2), (2_000, 0.1)]);
        let m = assess_mission("p", 0, &metric_points(&short), &RULE);
        assert!(m.rmse_at_midpoint.is_nan());
        assert_eq!(m.final_rmse, 0.1);
    }
}
