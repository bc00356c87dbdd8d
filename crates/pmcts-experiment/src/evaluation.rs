//! Predictive scores at a world's evaluation points (`world.evaluation_points`): RMSE, MAE,
//! SMSE, MSLL and NLPD of the GP's mean and standard deviation, as the sparse-GP mapping
//! literature reports them ([`pmcts_eval::PredictiveMetrics`]).
//!
//! An experiment whose world has evaluation points writes `evaluations.csv`
//! ([`EVALUATIONS_HEADER`], one row per trial and metric point, floats in Rust's shortest
//! round-trip form) and a section of its report with each planner's final scores. A study reads
//! its conditions' tables back ([`read_evaluations`]) and compares conditions on the same world
//! (the same `[world]` table) seed by seed: each condition against every earlier condition of
//! the study file on its world (for a study of models on several maps: every pair of models on
//! each map). Experiments without evaluation points write none of this, so their
//! outputs are what they were.

use crate::error::ExperimentError;
use crate::figures::backend::{DrawResult, draw_png, font};
use crate::figures::colours::planner_colour;
use crate::figures::curves::significant_label;
use crate::markdown::{Align, MarkdownTable};
use crate::report::significant;
use crate::stats::{PairedComparison, Spread};
use crate::trials::TrialRecord;
use plotters::prelude::*;
use pmcts_sim::record::EvaluationRecord;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The table of predictive scores in an experiment directory.
pub const EVALUATIONS_FILE: &str = "evaluations.csv";

/// The header of `evaluations.csv`.
pub const EVALUATIONS_HEADER: &str = "planner,seed,decision,samples,rmse,mae,smse,msll,nlpd";

/// File name of a study's figure of the predictive scores along the missions.
pub const EVALUATION_FIGURE: &str = "evaluation.png";

/// One of the predictive scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Score {
    /// RMSE of the mean.
    Rmse,
    /// MAE of the mean.
    Mae,
    /// Standardised mean squared error.
    Smse,
    /// Mean standardised log loss.
    Msll,
    /// Mean negative log predictive density.
    Nlpd,
}

impl Score {
    /// Every score, in the order of the table's columns.
    pub const ALL: [Score; 5] = [
        Score::Rmse,
        Score::Mae,
        Score::Smse,
        Score::Msll,
        Score::Nlpd,
    ];

    /// The column name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Score::Rmse => "rmse",
            Score::Mae => "mae",
            Score::Smse => "smse",
            Score::Msll => "msll",
            Score::Nlpd => "nlpd",
        }
    }

    /// Its value in `record`.
    #[must_use]
    pub fn of(self, record: &EvaluationRecord) -> f64 {
        match self {
            Score::Rmse => record.rmse,
            Score::Mae => record.mae,
            Score::Smse => record.smse,
            Score::Msll => record.msll,
            Score::Nlpd => record.nlpd,
        }
    }

    /// The title in a report.
    fn title(self) -> &'static str {
        match self {
            Score::Rmse => "RMSE",
            Score::Mae => "MAE",
            Score::Smse => "SMSE",
            Score::Msll => "MSLL",
            Score::Nlpd => "NLPD",
        }
    }
}

/// One trial's predictive scores, as `evaluations.csv` holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialEvaluations {
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// The scores at the metric points, in order.
    pub evaluations: Vec<EvaluationRecord>,
}

/// `evaluations.csv` for `records` (in the order the trials should appear), or `None` when no
/// trial has predictive scores.
#[must_use]
pub fn evaluations_csv(records: &[TrialRecord]) -> Option<String> {
    if records.iter().all(|r| r.outcome.evaluations.is_empty()) {
        return None;
    }
    let mut text = String::from(EVALUATIONS_HEADER);
    text.push('\n');
    for record in records {
        for e in &record.outcome.evaluations {
            let _ = writeln!(
                text,
                "{},{},{},{},{},{},{},{},{}",
                record.spec.planner,
                record.spec.seed_index,
                e.decision,
                e.samples,
                e.rmse,
                e.mae,
                e.smse,
                e.msll,
                e.nlpd
            );
        }
    }
    Some(text)
}

/// Reads an `evaluations.csv` written by [`evaluations_csv`]: one entry per trial, in file
/// order (a trial's rows are consecutive).
///
/// # Errors
/// [`ExperimentError::MissingResults`] naming the file when it cannot be read, has another
/// header, a malformed row, or a trial whose rows are not consecutive.
pub fn read_evaluations(path: &Path) -> Result<Vec<TrialEvaluations>, ExperimentError> {
    Ok(
        crate::tables::read_trial_rows(path, EVALUATIONS_HEADER, parse_row)?
            .into_iter()
            .map(|(planner, seed_index, evaluations)| TrialEvaluations {
                planner,
                seed_index,
                evaluations,
            })
            .collect(),
    )
}

fn parse_row(line: &str) -> Option<(&str, u64, EvaluationRecord)> {
    let fields: Vec<&str> = line.split(',').collect();
    let [planner, seed, decision, samples, rest @ ..] = fields.as_slice() else {
        return None;
    };
    let values: Vec<f64> = rest.iter().map(|v| v.parse().ok()).collect::<Option<_>>()?;
    let [rmse, mae, smse, msll, nlpd] = values.as_slice() else {
        return None;
    };
    Some((
        planner,
        seed.parse().ok()?,
        EvaluationRecord {
            decision: decision.parse().ok()?,
            samples: samples.parse().ok()?,
            rmse: *rmse,
            mae: *mae,
            smse: *smse,
            msll: *msll,
            nlpd: *nlpd,
        },
    ))
}

/// The last scored metric point of a trial (the final map), if any.
fn final_record(evaluations: &[EvaluationRecord]) -> Option<&EvaluationRecord> {
    evaluations.iter().rev().find(|e| e.rmse.is_finite())
}

/// A mean with its 95% interval, `mean [low, high]`.
fn mean_and_interval(spread: &Spread) -> String {
    format!(
        "{} [{}, {}]",
        significant(spread.mean),
        significant(spread.mean - spread.ci95_half_width),
        significant(spread.mean + spread.ci95_half_width)
    )
}

/// The final value of `score` per seed index of `planner`'s trials.
fn finals(trials: &[TrialEvaluations], planner: &str, score: Score) -> BTreeMap<u64, f64> {
    trials
        .iter()
        .filter(|t| t.planner == planner)
        .filter_map(|t| Some((t.seed_index, score.of(final_record(&t.evaluations)?))))
        .collect()
}

/// The planners of `trials` in order of first appearance.
fn planners(trials: &[TrialEvaluations]) -> Vec<&str> {
    let mut seen: Vec<&str> = Vec::new();
    for trial in trials {
        if !seen.contains(&trial.planner.as_str()) {
            seen.push(&trial.planner);
        }
    }
    seen
}

/// The trials' scores as [`read_evaluations`] would give them back.
fn trial_evaluations(records: &[TrialRecord]) -> Vec<TrialEvaluations> {
    records
        .iter()
        .filter(|r| !r.outcome.evaluations.is_empty())
        .map(|r| TrialEvaluations {
            planner: r.spec.planner.clone(),
            seed_index: r.spec.seed_index,
            evaluations: r.outcome.evaluations.clone(),
        })
        .collect()
}

/// The experiment report's section "Predictive scores at the evaluation points" (nothing when
/// no trial has them): per planner, each score's final mean with its 95% interval over seeds.
pub(crate) fn report_section(text: &mut String, records: &[TrialRecord]) {
    let trials = trial_evaluations(records);
    if trials.is_empty() {
        return;
    }
    let _ = writeln!(
        text,
        "\n## Predictive scores at the evaluation points\n\nThe final map's mean and standard \
         deviation of a noisy reading at the world's evaluation points, against the truth there \
         (`{EVALUATIONS_FILE}` has every metric point). Mean over seeds [95% interval]. SMSE: \
         1 is a constant map; MSLL: 0 is the samples' own Gaussian, lower is better.\n"
    );
    let mut table = MarkdownTable::header(
        [("planner", Align::Left), ("seeds", Align::Right)]
            .into_iter()
            .chain(Score::ALL.map(|s| (s.title(), Align::Right))),
    );
    for planner in planners(&trials) {
        let columns = Score::ALL.map(|score| {
            let values: Vec<f64> = finals(&trials, planner, score).into_values().collect();
            Spread::of(&values)
        });
        let seeds = columns[0].count.to_string();
        table.row(
            [planner.to_owned(), seeds]
                .into_iter()
                .chain(columns.iter().map(mean_and_interval)),
        );
    }
    table.write_to(text);
}

/// One study condition's scores, as the study section needs them.
pub(crate) struct ConditionScores<'a> {
    /// The condition's name.
    pub(crate) name: &'a str,
    /// The index of the first condition of the study on its world, if another: the
    /// conditions on one world are compared pair by pair.
    pub(crate) against: Option<usize>,
    /// Its trials' scores.
    pub(crate) trials: Vec<TrialEvaluations>,
    /// The final full-grid RMSE per planner and seed index (the estimation grid's).
    pub(crate) grid_rmse: BTreeMap<(String, u64), f64>,
}

/// The study report's section on the predictive scores: the final scores per condition and
/// planner, and the paired differences of each condition against every earlier one on its
/// world.
pub(crate) fn study_section(text: &mut String, conditions: &[ConditionScores<'_>]) {
    if conditions.iter().all(|c| c.trials.is_empty()) {
        return;
    }
    let _ = writeln!(
        text,
        "\n## Predictive scores at the evaluation points\n\nFinal maps; mean over seeds [95% \
         interval]. \"grid RMSE\" is the estimation grid's (every cell), the others are at the \
         evaluation points. Figure: `figures/{EVALUATION_FIGURE}`.\n"
    );
    let mut table = MarkdownTable::header(
        [
            ("condition", Align::Left),
            ("planner", Align::Left),
            ("seeds", Align::Right),
            ("grid RMSE", Align::Right),
        ]
        .into_iter()
        .chain(Score::ALL.map(|s| (s.title(), Align::Right))),
    );
    for condition in conditions {
        for planner in planners(&condition.trials) {
            let columns = Score::ALL.map(|score| {
                let values: Vec<f64> = finals(&condition.trials, planner, score)
                    .into_values()
                    .collect();
                Spread::of(&values)
            });
            let grid = grid_rmse(condition, planner);
            let grid = Spread::of(&grid.into_values().collect::<Vec<_>>());
            table.row(
                [
                    condition.name.to_owned(),
                    planner.to_owned(),
                    columns[0].count.to_string(),
                    mean_and_interval(&grid),
                ]
                .into_iter()
                .chain(columns.iter().map(mean_and_interval)),
            );
        }
    }
    table.write_to(text);
    paired_table(text, conditions);
}

/// The final full-grid RMSE of `planner` per seed index.
fn grid_rmse(condition: &ConditionScores<'_>, planner: &str) -> BTreeMap<u64, f64> {
    (condition.grid_rmse.iter())
        .filter(|((owner, _), _)| owner == planner)
        .map(|((_, seed), value)| (*seed, *value))
        .collect()
}

/// The paired differences of each condition against every earlier condition on its world
/// (condition minus earlier), seed by seed.
fn paired_table(text: &mut String, conditions: &[ConditionScores<'_>]) {
    if conditions.iter().all(|c| c.against.is_none()) {
        return;
    }
    let _ = writeln!(
        text,
        "\nPaired differences, condition minus each earlier condition of the study on the same \
         world, seed by seed (negative: the condition's score is lower, for every score here \
         the better direction); \"lower\" counts the seeds where it is lower.\n"
    );
    let mut table = MarkdownTable::header([
        ("condition", Align::Left),
        ("against", Align::Left),
        ("planner", Align::Left),
        ("score", Align::Left),
        ("difference [95% interval]", Align::Right),
        ("lower", Align::Right),
        ("paired t p", Align::Right),
    ]);
    let world = |index: usize| conditions[index].against.unwrap_or(index);
    let pairs = (0..conditions.len())
        .flat_map(|later| (0..later).map(move |earlier| (earlier, later)))
        .filter(|&(earlier, later)| world(earlier) == world(later));
    for (earlier, later) in pairs {
        let (against, condition) = (&conditions[earlier], &conditions[later]);
        for planner in planners(&condition.trials) {
            let grid = (grid_rmse(against, planner), grid_rmse(condition, planner));
            let pairs = std::iter::once(("grid RMSE", grid)).chain(Score::ALL.map(|score| {
                let a = finals(&against.trials, planner, score);
                (
                    score.title(),
                    (a, finals(&condition.trials, planner, score)),
                )
            }));
            for (title, (a, b)) in pairs {
                let seeds: Vec<u64> = a.keys().filter(|s| b.contains_key(s)).copied().collect();
                let a: Vec<f64> = seeds.iter().map(|s| a[s]).collect();
                let b: Vec<f64> = seeds.iter().map(|s| b[s]).collect();
                let paired = PairedComparison::of(&a, &b);
                table.row([
                    condition.name.to_owned(),
                    against.name.to_owned(),
                    planner.to_owned(),
                    title.to_owned(),
                    mean_and_interval(&paired.difference),
                    format!("{} of {}", paired.b_less, paired.pairs),
                    crate::report::p_value(paired.t_p_value),
                ]);
            }
        }
    }
    table.write_to(text);
}

/// The mean of `score` over seeds at each metric point, one line per condition and planner:
/// the `i`-th point of every trial (the trials' metric points fall a few samples apart, past
/// the same multiples of `metrics_every`) at the mean of their sample counts.
fn mean_curves(condition: &ConditionScores<'_>, score: Score) -> Vec<(String, Vec<(f64, f64)>)> {
    planners(&condition.trials)
        .into_iter()
        .map(|planner| {
            let mut by_point: BTreeMap<usize, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
            for trial in condition.trials.iter().filter(|t| t.planner == planner) {
                for (index, e) in trial.evaluations.iter().enumerate() {
                    let (samples, values) = by_point.entry(index).or_default();
                    samples.push(e.samples as f64);
                    values.push(score.of(e));
                }
            }
            let points = by_point
                .into_values()
                .map(|(samples, values)| (Spread::of(&samples).mean, Spread::of(&values).mean))
                .filter(|p| p.1.is_finite())
                .collect();
            let label = if condition.trials.iter().all(|t| t.planner == planner) {
                condition.name.to_owned()
            } else {
                format!("{} {planner}", condition.name)
            };
            (label, points)
        })
        .collect()
}

/// Draws the SMSE and MSLL along the missions (mean over seeds), one row of panels per world
/// (each condition with the conditions compared with it), one line per condition.
///
/// # Errors
/// [`ExperimentError::Figure`] naming the PNG when it cannot be drawn.
pub(crate) fn draw_figure(
    path: &Path,
    conditions: &[ConditionScores<'_>],
) -> Result<(), ExperimentError> {
    draw_panels(path, conditions).map_err(|error| crate::figures::figure_error(path, &*error))
}

fn draw_panels(path: &Path, conditions: &[ConditionScores<'_>]) -> DrawResult {
    let groups: Vec<Vec<&ConditionScores<'_>>> = (0..conditions.len())
        .filter(|&index| conditions[index].against.is_none())
        .map(|first| {
            (conditions.iter().enumerate())
                .filter(|(index, c)| *index == first || c.against == Some(first))
                .map(|(_, c)| c)
                .collect()
        })
        .collect();
    let rows = groups.len().max(1);
    draw_png(path, (1200, 380 * rows as u32), |root| {
        root.fill(&WHITE)?;
        let panels = root.split_evenly((rows, 2));
        for (row, group) in groups.iter().enumerate() {
            for (column, score) in [Score::Smse, Score::Msll].into_iter().enumerate() {
                let curves: Vec<(String, Vec<(f64, f64)>)> = group
                    .iter()
                    .flat_map(|condition| mean_curves(condition, score))
                    .collect();
                let title = format!("{} on the world of {}", score.title(), group[0].name);
                draw_panel(&panels[row * 2 + column], &title, &curves)?;
            }
        }
        Ok(())
    })
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    curves: &[(String, Vec<(f64, f64)>)],
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    let points = || curves.iter().flat_map(|(_, p)| p.iter());
    let right = points().map(|p| p.0).fold(1.0, f64::max);
    let low = points().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let high = points().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    let (low, high) = if low.is_finite() && high > low {
        let pad = 0.05 * (high - low);
        (low - pad, high + pad)
    } else {
        (0.0, 1.0)
    };
    let mut chart = ChartBuilder::on(area)
        .caption(title, font(18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..right, low..high)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|samples| format!("{samples:.0}"))
        .y_label_formatter(&|value| significant_label(*value))
        .x_desc("samples")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    for (index, (label, line)) in curves.iter().enumerate() {
        let colour = planner_colour(index);
        chart
            .draw_series(LineSeries::new(
                line.iter().copied(),
                colour.stroke_width(2),
            ))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(font(13))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{synthetic_outcome, temporary_dir};
    use crate::trials::TrialSpec;

    fn trial(seed_index: u64) -> TrialRecord {
        TrialRecord {
            experiment: "poam".to_owned(),
            config_hash: "cafe".to_owned(),
            spec: TrialSpec {
                trial_index: seed_index,
                planner_index: 0,
                planner: "information_mcts".to_owned(),
                seed_index,
                world_seed: 0,
                trial_seed: 0,
            },
            outcome: synthetic_outcome("information_mcts", seed_index, 30, 10, 2),
        }
    }

    fn evaluation(samples: usize, value: f64) -> EvaluationRecord {
        EvaluationRecord {
            decision: samples / 10,
            samples,
            rmse: value,
            mae: value / 2.0,
            smse: value / 10.0,
            msll: -value,
            nlpd: f64::NAN,
        }
    }

    #[test]
    fn the_table_reads_back_bit_for_bit_and_is_absent_without_scores() {
        let mut records = vec![trial(0), trial(1)];
        assert_eq!(evaluations_csv(&records), None);
        records[0].outcome.evaluations = vec![evaluation(10, 0.1), evaluation(20, 1.0 / 3.0)];
        records[1].outcome.evaluations = vec![evaluation(10, f64::NAN)];
        let text = evaluations_csv(&records).unwrap();
        let path = temporary_dir("evaluations-table").join(EVALUATIONS_FILE);
        std::fs::write(&path, &text).unwrap();
        let back = read_evaluations(&path).unwrap();
        assert_eq!(back.len(), 2);
        for (trial, record) in back.iter().zip(&records) {
            assert_eq!(trial.seed_index, record.spec.seed_index);
            for (a, b) in trial.evaluations.iter().zip(&record.outcome.evaluations) {
                for score in Score::ALL {
                    let (a, b) = (score.of(a), score.of(b));
                    assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
                }
            }
        }
        std::fs::write(&path, text.replace("msll", "mlls")).unwrap();
        assert!(read_evaluations(&path).is_err());
    }

    #[test]
    fn curves_average_the_trials_metric_points_in_order() {
        let trial = |seed_index, points: &[(usize, f64)]| TrialEvaluations {
            planner: "information_mcts".to_owned(),
            seed_index,
            evaluations: points.iter().map(|&(n, v)| evaluation(n, v)).collect(),
        };
        let condition = ConditionScores {
            name: "exact",
            against: None,
            trials: vec![
                trial(0, &[(500, 1.0), (1000, 0.5)]),
                trial(1, &[(503, 3.0), (1004, 1.5)]),
            ],
            grid_rmse: BTreeMap::new(),
        };
        let curves = mean_curves(&condition, Score::Rmse);
        assert_eq!(
            curves,
            [("exact".to_owned(), vec![(501.5, 2.0), (1002.0, 1.0)])]
        );
    }

    #[test]
    fn the_paired_table_compares_conditions_seed_by_seed() {
        let trials = |values: &[f64]| -> Vec<TrialEvaluations> {
            (values.iter().enumerate())
                .map(|(seed, &v)| TrialEvaluations {
                    planner: "information_mcts".to_owned(),
                    seed_index: seed as u64,
                    evaluations: vec![evaluation(100, v)],
                })
                .collect()
        };
        let grid = |values: &[f64]| -> BTreeMap<(String, u64), f64> {
            (values.iter().enumerate())
                .map(|(seed, &v)| (("information_mcts".to_owned(), seed as u64), v))
                .collect()
        };
        let conditions = [
            ConditionScores {
                name: "exact",
                against: None,
                trials: trials(&[1.0, 2.0, 3.0]),
                grid_rmse: grid(&[1.0, 1.0, 1.0]),
            },
            ConditionScores {
                name: "sparse",
                against: Some(0),
                trials: trials(&[1.5, 2.5, 3.5]),
                grid_rmse: grid(&[2.0, 2.0, 0.0]),
            },
            ConditionScores {
                name: "afresh",
                against: Some(0),
                trials: trials(&[1.25, 2.0, 3.25]),
                grid_rmse: grid(&[2.0, 2.0, 0.0]),
            },
        ];
        let mut text = String::new();
        study_section(&mut text, &conditions);
        // RMSE: every seed 0.5 higher; the interval of a constant difference is a point.
        assert!(
            text.contains(
                "| sparse | exact | information_mcts | RMSE | 0.5000 [0.5000, 0.5000] | 0 of 3 |"
            ),
            "{text}"
        );
        // Grid RMSE: +1, +1, -1.
        assert!(
            text.contains("| grid RMSE | 0.3333 [-2.535, 3.202] | 1 of 3 |"),
            "{text}"
        );
        // Every pair on the world: afresh against exact and against sparse too.
        assert!(
            text.contains("| afresh | exact | information_mcts | RMSE | 0.1667 ["),
            "{text}"
        );
        // (differences -0.25, -0.5, -0.25: sd 0.1443, t(0.975, 2) = 4.303, half-width 0.3585)
        assert!(text.contains("| afresh | sparse | information_mcts | RMSE | -0.3333 [-0.6919, 0.02522] | 3 of 3 |"), "{text}");
        // MSLL is -value: lower for the sparse condition on every seed.
        assert!(
            text.contains("| MSLL | -0.5000 [-0.5000, -0.5000] | 3 of 3 |"),
            "{text}"
        );
        let path = temporary_dir("evaluations-figure").join(EVALUATION_FIGURE);
        crate::figures::backend::register_font().unwrap();
        draw_figure(&path, &conditions).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
    }
}
