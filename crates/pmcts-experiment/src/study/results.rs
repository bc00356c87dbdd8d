//! A study condition's results: the measures compared, the condition read back from its tables,
//! and the paired comparisons of the focus planner against each baseline.

use crate::config::ExperimentConfig;
use crate::curves::{Metric, curve_grid, mean_curve};
use crate::error::ExperimentError;
use crate::rescore::{RESCORED_FILE, RescoredPoint, final_value, read_points};
use crate::stats::{PairedComparison, Spread};
use crate::study::config::{Condition, StudyConfig};
use crate::tables::{ALL_DECISIONS_FILE, TrialDecisions, read_all_decisions};
use std::collections::BTreeMap;
use std::path::Path;

/// Which map a compared value scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Model {
    /// The planner's own map, with the hyperparameters its mission fitted.
    OwnFit,
    /// The map re-scored under hyperparameters common to the planners of the seed
    /// ([`crate::rescore`]).
    Common,
}

/// A final quantity the study compares: a metric, of the planner's own map or of the map
/// re-scored under common hyperparameters. The sample fractions depend on the samples only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Measure {
    /// The metric.
    pub(crate) metric: Metric,
    /// The map it scores.
    pub(crate) model: Model,
}

impl Measure {
    const fn own(metric: Metric) -> Self {
        Self {
            metric,
            model: Model::OwnFit,
        }
    }

    const fn common(metric: Metric) -> Self {
        Self {
            metric,
            model: Model::Common,
        }
    }

    /// The model, as written in the CSV tables: `own_fit`, `common_hyperparameters`, or `none`
    /// for a sample fraction.
    pub(crate) fn model_name(self) -> &'static str {
        match (self.metric.higher_is_better(), self.model) {
            (true, _) => "none",
            (false, Model::OwnFit) => "own_fit",
            (false, Model::Common) => "common_hyperparameters",
        }
    }

    /// The model, in words.
    pub(crate) fn model_title(self) -> &'static str {
        match (self.metric.higher_is_better(), self.model) {
            (true, _) => "none (samples only)",
            (false, Model::OwnFit) => "own fit",
            (false, Model::Common) => "common hyperparameters",
        }
    }

    /// The hotspot rule of the metric: `median` (cells above the truth's median), `peak`
    /// (above the midpoint of its range) or `none` for a global error.
    pub(crate) fn rule(self) -> &'static str {
        match self.metric {
            Metric::HotspotRmse | Metric::HotspotMae | Metric::HotspotFraction => "median",
            Metric::PeakRmse | Metric::PeakMae | Metric::PeakFraction => "peak",
            Metric::Rmse | Metric::Mae => "none",
        }
    }

    /// A column title naming the metric, its hotspot rule and its model.
    pub(crate) fn title(self) -> String {
        let rule = match self.rule() {
            "none" => String::new(),
            rule => format!("{rule} rule, "),
        };
        if self.metric.higher_is_better() {
            format!("{} ({})", self.metric.title(), rule.trim_end_matches(", "))
        } else {
            format!("{} ({rule}{})", self.metric.title(), self.model_title())
        }
    }
}

/// The final quantities the study reports, in table order: the planners' own maps (global,
/// median-rule hotspot and peak errors, and the two sample fractions), then the global and peak
/// errors under common hyperparameters.
pub(crate) const MEASURES: [Measure; 7] = [
    Measure::own(Metric::Rmse),
    Measure::own(Metric::HotspotRmse),
    Measure::own(Metric::HotspotFraction),
    Measure::own(Metric::PeakRmse),
    Measure::own(Metric::PeakFraction),
    Measure::common(Metric::Rmse),
    Measure::common(Metric::PeakRmse),
];

/// The planners' own final RMSE: the measure of the difference figure, the crossings and the
/// per-world diagnostics.
pub(crate) const OWN_RMSE: Measure = Measure::own(Metric::Rmse);

/// One condition's results, read back from its `all_decisions.csv` and its `rescored.csv`.
pub(crate) struct ConditionResults<'a> {
    /// The condition.
    pub(crate) condition: &'a Condition,
    /// Per planner label, the trials' decision records in seed order.
    pub(crate) trials: BTreeMap<String, Vec<TrialDecisions>>,
    /// The condition's metric points re-scored under common hyperparameters.
    rescored: Vec<RescoredPoint>,
}

impl ConditionResults<'_> {
    /// The final value of `metric` per seed of `planner` (NaN where the trial has no decision).
    pub(crate) fn finals(&self, planner: &str, metric: Metric) -> Vec<f64> {
        self.trials.get(planner).map_or_else(Vec::new, |trials| {
            trials
                .iter()
                .map(|trial| {
                    trial
                        .decisions
                        .last()
                        .map_or(f64::NAN, |record| record.metric(metric))
                })
                .collect()
        })
    }

    /// The final value of `measure` per seed of `planner`, in the seed order of its trials
    /// (NaN where there is none, e.g. a trial that was not re-scored).
    pub(crate) fn measure_finals(&self, planner: &str, measure: Measure) -> Vec<f64> {
        match measure.model {
            Model::OwnFit => self.finals(planner, measure.metric),
            Model::Common => self.trials.get(planner).map_or_else(Vec::new, |trials| {
                trials
                    .iter()
                    .map(|trial| {
                        final_value(&self.rescored, planner, trial.seed_index, measure.metric)
                            .unwrap_or(f64::NAN)
                    })
                    .collect()
            }),
        }
    }

    /// The mean number of samples per decision of each trial of `planner` (the mean length of
    /// the primitives it chose, in samples; the last one may be cut at the budget).
    pub(crate) fn samples_per_decision(&self, planner: &str) -> Vec<f64> {
        self.trials.get(planner).map_or_else(Vec::new, |trials| {
            trials
                .iter()
                .map(|trial| match trial.decisions.last() {
                    Some(last) => last.samples as f64 / trial.decisions.len() as f64,
                    None => f64::NAN,
                })
                .collect()
        })
    }

    /// The first sample count (on the figures' curve grid) at which the focus planner's mean
    /// RMSE is below the baseline's, and the count from which it stays below to the end.
    fn crossings(&self, focus: &str, baseline: &str) -> (Option<usize>, Option<usize>) {
        let decisions = |planner: &str| -> Vec<&[pmcts_sim::record::DecisionRecord]> {
            self.trials.get(planner).map_or_else(Vec::new, |trials| {
                trials
                    .iter()
                    .map(|trial| trial.decisions.as_slice())
                    .collect()
            })
        };
        let (focus, baseline) = (decisions(focus), decisions(baseline));
        let max_samples = focus
            .iter()
            .chain(&baseline)
            .filter_map(|d| d.last().map(|r| r.samples))
            .min()
            .unwrap_or(0);
        let grid = curve_grid(max_samples);
        let a = mean_curve(&focus, Metric::Rmse, &grid);
        let b = mean_curve(&baseline, Metric::Rmse, &grid);
        let below: Vec<(usize, bool)> = a
            .iter()
            .filter_map(|p| {
                b.iter()
                    .find(|q| q.samples == p.samples)
                    .map(|q| (p.samples, p.mean < q.mean))
            })
            .collect();
        let first = below
            .iter()
            .find(|(_, is_below)| *is_below)
            .map(|(s, _)| *s);
        let stays = match below.iter().rposition(|(_, is_below)| !*is_below) {
            None => below.first().map(|(s, _)| *s),
            Some(last_above) => below.get(last_above + 1).map(|(s, _)| *s),
        };
        (first, stays)
    }
}

/// Reads `condition` back from its directory under `study_dir`: its `all_decisions.csv`, which
/// must hold every trial of `experiment`, and its `rescored.csv`.
pub(crate) fn read_condition<'a>(
    study_dir: &Path,
    condition: &'a Condition,
    experiment: &ExperimentConfig,
) -> Result<ConditionResults<'a>, ExperimentError> {
    let dir = study_dir.join(&condition.name);
    let expected = experiment.experiment.seeds as usize * experiment.planners.len();
    let path = dir.join(ALL_DECISIONS_FILE);
    if !path.exists() {
        return Err(ExperimentError::Merge {
            path: dir,
            message: format!(
                "has no {ALL_DECISIONS_FILE}: run the study (every shard) to the end first"
            ),
        });
    }
    let mut trials: BTreeMap<String, Vec<TrialDecisions>> = BTreeMap::new();
    let mut held = 0;
    for trial in read_all_decisions(&path)? {
        if trial.seed_index < experiment.experiment.seeds {
            held += 1;
            trials.entry(trial.planner.clone()).or_default().push(trial);
        }
    }
    if held < expected {
        return Err(ExperimentError::Merge {
            path: dir,
            message: format!(
                "holds {held} of the condition's {expected} trials; run the study (every shard) to the end first"
            ),
        });
    }
    for list in trials.values_mut() {
        list.sort_by_key(|trial| trial.seed_index);
    }
    let mut rescored = read_points(&dir.join(RESCORED_FILE))?;
    rescored.retain(|point| point.seed_index < experiment.experiment.seeds);
    Ok(ConditionResults {
        condition,
        trials,
        rescored,
    })
}

/// The 95% interval of the mean, `(low, high)`.
pub(crate) fn interval(spread: &Spread) -> (f64, f64) {
    (
        spread.mean - spread.ci95_half_width,
        spread.mean + spread.ci95_half_width,
    )
}

/// One row of the study's comparison table.
pub(crate) struct ComparisonRow {
    /// The condition's index, in the study's order.
    pub(crate) condition: usize,
    /// The baseline planner.
    pub(crate) baseline: String,
    /// The quantity compared.
    pub(crate) measure: Measure,
    /// The focus planner's values against the baseline's, paired seed by seed.
    pub(crate) comparison: PairedComparison,
    /// The first sample count at which the focus planner's mean RMSE is below the baseline's.
    pub(crate) first_below: Option<usize>,
    /// The sample count from which it stays below to the end.
    pub(crate) stays_below: Option<usize>,
}

/// Per condition, baseline and measure, the paired comparison of the focus planner against
/// the baseline, in that order.
pub(crate) fn comparison_rows(
    config: &StudyConfig,
    results: &[ConditionResults<'_>],
) -> Vec<ComparisonRow> {
    let focus = config.study.focus.as_str();
    let mut rows = Vec::new();
    for (index, result) in results.iter().enumerate() {
        for baseline in &config.study.baselines {
            let (first_below, stays_below) = result.crossings(focus, baseline);
            for measure in MEASURES {
                rows.push(ComparisonRow {
                    condition: index,
                    baseline: baseline.clone(),
                    measure,
                    comparison: PairedComparison::of(
                        &result.measure_finals(baseline, measure),
                        &result.measure_finals(focus, measure),
                    ),
                    first_below,
                    stays_below,
                });
            }
        }
    }
    rows
}
