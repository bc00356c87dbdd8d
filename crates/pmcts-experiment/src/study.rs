//! A pre-registered study: one base experiment run under a fixed list of conditions, each a set
//! of overrides, and one report that compares the planners condition by condition.
//!
//! A study file is an experiment file (`[experiment]`, `[world]`, `[mission]`, `[[planners]]`,
//! `[quick]`) plus two more parts:
//!
//! ```toml
//! [study]
//! name = "study"              # output directory <out>/<name>/, one sub-directory per condition
//! description = "..."
//! reference = "default"       # the condition the per-world diagnostics use
//! baseline = "information_mcts"   # the planners compared with `focus`, in order
//! focus = "pareto_mcts"
//!
//! [[conditions]]
//! name = "default"            # the condition's directory <out>/<study>/<name>/
//! factor = "default"          # what it varies (conditions of one factor share it)
//! level = "fixed horizon, broad, isotropic, 200 m, c = 1"
//! registered = true           # false marks a condition added after the study was registered
//! set = {}                    # merged over the base file, like [quick]
//! ```
//!
//! Every condition is a whole experiment (`<out>/<study>/<condition>/` holds its trials,
//! summary, figures and report), so a study resumes where it stopped and shards like any
//! experiment. Every condition re-scores its maps under common hyperparameters
//! (`experiment.rescore` is set whatever the file says; [`crate::rescore`]), so a difference
//! between planners can be read apart from what each planner's own hyperparameter fit learned.
//!
//! A condition is read back from its tables, not its trials: `all_decisions.csv` (every
//! decision record of every trial) and `rescored.csv`; the per-world diagnostics rebuild the
//! reference condition's worlds from their seeds. A condition whose directory holds its whole
//! run's manifest and those tables is finished: a later run of the study neither runs nor
//! rewrites it, even without its trial files. So a study longer than one sitting can go on
//! elsewhere from its finished conditions' tables (about 6 MB for 150 trials of 600 samples,
//! against 43 MB of trials); delete a condition's `manifest.json` to rewrite its outputs from
//! its trials.
//!
//! Once every condition is there, [`write_study_report`] writes `<out>/<study>/`: `report.md`,
//! `conditions.csv` (per condition and planner, each final measure's mean and 95% interval),
//! `comparisons.csv` (per condition, the paired differences of the focus planner against each
//! baseline), `world_diagnostics.csv`, and the figures `figures/differences.png` and
//! `figures/world_diagnostics.png`.
//!
//! The measures compared: the final RMSE, median-rule hotspot RMSE and hotspot-sample fraction,
//! peak-rule RMSE and peak-sample fraction of the planners' own maps, and the final RMSE and
//! peak RMSE under common hyperparameters. `conditions.csv` and `comparisons.csv` name each
//! row's `metric`, `model` (`own_fit`, `common_hyperparameters`, or `none` for a sample
//! fraction) and `hotspot_rule` (`median`, `peak`, or `none` for a global error).

use super::config::{ExperimentConfig, deep_merge, is_label};
use super::curves::{Metric, curve_grid, mean_curve};
use super::error::ExperimentError;
use super::figures::{PngBackend, figure_error, font, register_font};
use super::manifest::{MANIFEST_FILE, Manifest};
use super::report::{p_value, significant};
use super::rescore::{RESCORED_FILE, RescoredPoint, final_value, read_points};
use super::runner::{RunOptions, RunSummary};
use super::seeding;
use super::stats::{PairedComparison, Spread, student_t_two_sided_p};
use super::tables::{ALL_DECISIONS_FILE, TrialDecisions, read_all_decisions};
use super::trials::write_atomically;
use plotters::prelude::*;
use pmcts_sim::config::FieldConfig;
use pmcts_sim::world::World;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::error::Error;
use std::path::{Path, PathBuf};

mod report;

/// The `[study]` table.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySettings {
    /// Name of the study and of its output directory.
    pub name: String,
    /// What the study asks (the report's first paragraph).
    #[serde(default)]
    pub description: String,
    /// The condition whose worlds the per-world diagnostics relate to the planners' results.
    pub reference: String,
    /// The planners the focus planner is compared with, in report order.
    pub baselines: Vec<String>,
    /// The planner whose differences against each baseline the study reports.
    pub focus: String,
}

/// One condition of a study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Condition {
    /// Name of the condition and of its directory.
    pub name: String,
    /// The factor it varies (`default` for the reference point).
    pub factor: String,
    /// The factor's level, in words.
    pub level: String,
    /// Whether the condition was part of the study as registered (false: added later, and
    /// marked as such in the report).
    #[serde(default = "registered_by_default")]
    pub registered: bool,
    /// Overrides merged over the base experiment (tables key by key).
    #[serde(default)]
    pub set: toml::Table,
}

fn registered_by_default() -> bool {
    true
}

/// A parsed study: its settings and, per condition, the resolved experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyConfig {
    /// The `[study]` table.
    pub study: StudySettings,
    /// The conditions with their experiments, in file order.
    pub conditions: Vec<(Condition, ExperimentConfig)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyParts {
    study: StudySettings,
    conditions: Vec<Condition>,
}

/// An error unless condition `index` has a label for a name that no earlier condition has.
fn check_condition_name(
    origin: &str,
    index: usize,
    condition: &Condition,
    earlier: &[(Condition, ExperimentConfig)],
) -> Result<(), ExperimentError> {
    let key = format!("conditions[{index}].name");
    if !is_label(&condition.name) {
        return Err(ExperimentError::config_value(
            origin,
            key,
            format!(
                "must use only ASCII letters, digits, '_' and '-', got {:?}",
                condition.name
            ),
        ));
    }
    if earlier.iter().any(|(seen, _)| seen.name == condition.name) {
        return Err(ExperimentError::config_value(
            origin,
            key,
            format!("`{}` names an earlier condition too", condition.name),
        ));
    }
    Ok(())
}

/// The experiment of condition `index`: the base file with the condition's overrides merged in
/// and its name as the experiment's, parsed (with `quick`, under the `[quick]` overrides) and
/// always re-scoring under common hyperparameters ([`crate::rescore`]).
fn condition_experiment(
    origin: &str,
    index: usize,
    condition: &Condition,
    base: &toml::Table,
    quick: bool,
) -> Result<ExperimentConfig, ExperimentError> {
    let mut table = base.clone();
    deep_merge(&mut table, &condition.set);
    let experiment = table
        .entry("experiment")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if let toml::Value::Table(experiment) = experiment {
        experiment.insert("name".to_owned(), condition.name.clone().into());
    }
    let text = toml::to_string(&table).map_err(|error| {
        ExperimentError::config_value(
            origin,
            format!("conditions[{index}]"),
            format!("cannot be rendered: {error}"),
        )
    })?;
    let condition_origin = format!("{origin}, condition `{}`", condition.name);
    let mut config = ExperimentConfig::from_toml(&text, &condition_origin, quick)?;
    config.experiment.rescore = true;
    Ok(config)
}

/// An error unless the study's name is a label, its reference names a condition and its
/// planners are in every condition.
fn check_settings(
    origin: &str,
    study: &StudySettings,
    conditions: &[(Condition, ExperimentConfig)],
) -> Result<(), ExperimentError> {
    if !is_label(&study.name) {
        return Err(ExperimentError::config_value(
            origin,
            "study.name",
            format!(
                "must use only ASCII letters, digits, '_' and '-', got {:?}",
                study.name
            ),
        ));
    }
    if !conditions.iter().any(|(c, _)| c.name == study.reference) {
        return Err(ExperimentError::config_value(
            origin,
            "study.reference",
            format!("`{}` names no condition", study.reference),
        ));
    }
    for (condition, config) in conditions {
        let labels = config.planner_labels();
        for planner in study.baselines.iter().chain([&study.focus]) {
            if !labels.contains(planner) {
                return Err(ExperimentError::config_value(
                    origin,
                    "study.focus",
                    format!(
                        "planner `{planner}` is not among the planners of condition `{}` ({})",
                        condition.name,
                        labels.join(", ")
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl StudyConfig {
    /// Whether `text` is a study file (it has a top-level `[study]` table) rather than a plain
    /// experiment file. Invalid TOML is not a study (the experiment parser reports it).
    #[must_use]
    pub fn is_study(text: &str) -> bool {
        toml::from_str::<toml::Table>(text).is_ok_and(|table| table.contains_key("study"))
    }

    /// Parses a study file; with `quick`, the base file's `[quick]` overrides apply to every
    /// condition (after the condition's own overrides).
    ///
    /// # Errors
    /// [`ExperimentError::ConfigSyntax`] for invalid TOML or unknown keys,
    /// [`ExperimentError::ConfigValue`] for a bad value (naming `conditions[i]` and the key), a
    /// duplicate condition name, a reference that names no condition, or planners that are not
    /// in every condition.
    pub fn from_toml(text: &str, origin: &str, quick: bool) -> Result<Self, ExperimentError> {
        let syntax = |error: toml::de::Error| ExperimentError::ConfigSyntax {
            origin: origin.to_owned(),
            message: error.to_string().trim_end().to_owned(),
        };
        let mut base: toml::Table = toml::from_str(text).map_err(syntax)?;
        let mut parts = toml::Table::new();
        for key in ["study", "conditions"] {
            if let Some(value) = base.remove(key) {
                parts.insert(key.to_owned(), value);
            }
        }
        let parts: StudyParts = toml::Value::Table(parts).try_into().map_err(syntax)?;
        if parts.conditions.is_empty() {
            return Err(ExperimentError::config_value(
                origin,
                "conditions",
                "must list at least one condition",
            ));
        }
        let mut conditions = Vec::with_capacity(parts.conditions.len());
        for (index, condition) in parts.conditions.into_iter().enumerate() {
            check_condition_name(origin, index, &condition, &conditions)?;
            let config = condition_experiment(origin, index, &condition, &base, quick)?;
            conditions.push((condition, config));
        }
        let study = parts.study;
        check_settings(origin, &study, &conditions)?;
        Ok(Self { study, conditions })
    }

    /// Makes relative data paths (a grid's, or a `grid_crops` field's sources') absolute
    /// against `base`, in every condition.
    pub fn resolve_paths(&mut self, base: &Path) {
        for (_, config) in &mut self.conditions {
            config.resolve_paths(base);
        }
    }

    /// Applies command-line overrides to every condition.
    ///
    /// # Errors
    /// As [`ExperimentConfig::apply`], for the first condition that rejects them.
    pub fn apply(&mut self, overrides: &super::config::Overrides) -> Result<(), ExperimentError> {
        for (_, config) in &mut self.conditions {
            config.apply(overrides)?;
        }
        Ok(())
    }

    /// The study's directory under `out`.
    #[must_use]
    pub fn dir(&self, out: &Path) -> PathBuf {
        out.join(&self.study.name)
    }
}

/// What a study run did, condition by condition.
#[derive(Clone, Debug, PartialEq)]
pub struct StudySummary {
    /// The study's directory.
    pub study_dir: PathBuf,
    /// Each condition's run (those run or finished; not the waiting ones).
    pub conditions: Vec<RunSummary>,
    /// The study's own outputs (empty for a shard, and while conditions are waiting).
    pub outputs: Vec<PathBuf>,
    /// The conditions neither run by this call nor finished before it (see
    /// [`run_study_conditions`]); the study's report waits for them.
    pub waiting: Vec<String>,
}

/// Runs every condition of a study as an experiment under `<out>/<study>/` (finished trials are
/// skipped, `options.shard` applies to each condition), then, unless this is a shard, writes
/// the study's report ([`write_study_report`]).
///
/// `on_condition` is called before each condition runs, with its index and name (for progress).
///
/// # Errors
/// As [`super::run_experiment`] for each condition, and as [`write_study_report`].
pub fn run_study(
    config: &StudyConfig,
    options: &RunOptions,
    on_condition: impl FnMut(usize, &Condition),
) -> Result<StudySummary, ExperimentError> {
    run_study_conditions(config, options, &[], on_condition)
}

/// As [`run_study`], for the conditions named in `only` (every condition when it is empty): a
/// study longer than one sitting can run a few conditions at a time, in any order, on one
/// machine or several. The others are left as they are; the study's report is written once
/// every condition has finished (this run's or an earlier one's), and until then
/// [`StudySummary::waiting`] names the conditions it waits for.
///
/// # Errors
/// [`SimError::InvalidConfig`](pmcts_sim::SimError::InvalidConfig) on `condition` (as
/// [`ExperimentError::Sim`]) for a name the study does not have (nothing runs); otherwise as
/// [`run_study`].
pub fn run_study_conditions(
    config: &StudyConfig,
    options: &RunOptions,
    only: &[String],
    mut on_condition: impl FnMut(usize, &Condition),
) -> Result<StudySummary, ExperimentError> {
    if let Some(unknown) = only
        .iter()
        .find(|name| !config.conditions.iter().any(|(c, _)| &c.name == *name))
    {
        let known: Vec<&str> = config
            .conditions
            .iter()
            .map(|(c, _)| c.name.as_str())
            .collect();
        return Err(ExperimentError::config(
            "condition",
            format!(
                "`{unknown}`: the study `{}` has no such condition (it has: {})",
                config.study.name,
                known.join(", ")
            ),
        ));
    }
    let study_dir = config.dir(&options.out_dir);
    let condition_options = RunOptions {
        out_dir: study_dir.clone(),
        ..options.clone()
    };
    let mut conditions = Vec::with_capacity(config.conditions.len());
    let mut waiting = Vec::new();
    for (index, (condition, experiment)) in config.conditions.iter().enumerate() {
        let dir = study_dir.join(&condition.name);
        let finished = if options.shard.is_none() {
            finished_condition(experiment, &dir)?
        } else {
            None
        };
        let selected = only.is_empty() || only.contains(&condition.name);
        match finished {
            Some(summary) => {
                if selected {
                    on_condition(index, condition);
                }
                conditions.push(summary);
            }
            None if selected => {
                on_condition(index, condition);
                conditions.push(super::run_experiment(experiment, &condition_options)?);
            }
            None => waiting.push(condition.name.clone()),
        }
    }
    let outputs = if options.shard.is_some() || !waiting.is_empty() {
        Vec::new()
    } else {
        write_study_report(config, &study_dir)?
    };
    Ok(StudySummary {
        study_dir,
        conditions,
        outputs,
        waiting,
    })
}

/// The summary of a condition whose directory `dir` already holds its finished outputs: the
/// manifest of a whole run (not of a shard) with the condition's configuration hash, its seed
/// count and every trial, and the tables the study reads (`all_decisions.csv`, `rescored.csv`)
/// beside its `report.md`. Such a condition is neither run nor rewritten (its re-scoring is not
/// repeated), and needs no trial files: its tables are its results. `None` for anything else,
/// which [`super::run_experiment`] then runs or resumes.
///
/// # Errors
/// [`ExperimentError::ConfigMismatch`] naming the manifest when it is of another configuration
/// (its results are never overwritten, with or without their trials); [`ExperimentError::Json`]
/// or an I/O error for a manifest that cannot be read.
fn finished_condition(
    experiment: &ExperimentConfig,
    dir: &Path,
) -> Result<Option<RunSummary>, ExperimentError> {
    let path = dir.join(MANIFEST_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let manifest = Manifest::read(&path)?;
    let expected = experiment.config_hash()?;
    if manifest.shard.is_none() && manifest.config_hash != expected {
        // The results of another configuration: never overwritten, whether or not their
        // trials are there (the runner refuses stored trials of another hash the same way).
        return Err(ExperimentError::ConfigMismatch {
            path,
            stored: manifest.config_hash,
            expected,
        });
    }
    let trials = manifest.trials_run + manifest.trials_skipped;
    let complete = manifest.shard.is_none()
        && manifest.seeds.len() as u64 == experiment.experiment.seeds
        && trials == experiment.experiment.seeds as usize * experiment.planners.len()
        && [ALL_DECISIONS_FILE, RESCORED_FILE, "report.md"]
            .iter()
            .all(|file| dir.join(file).is_file());
    Ok(complete.then(|| RunSummary {
        experiment_dir: dir.to_path_buf(),
        trials_run: 0,
        trials_skipped: trials,
        outputs: Vec::new(),
        wall_time_seconds: 0.0,
    }))
}

/// Which map a compared value scores.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Model {
    /// The planner's own map, with the hyperparameters its mission fitted.
    OwnFit,
    /// The map re-scored under hyperparameters common to the planners of the seed
    /// ([`crate::rescore`]).
    Common,
}

/// A final quantity the study compares: a metric, of the planner's own map or of the map
/// re-scored under common hyperparameters. The sample fractions depend on the samples only.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Measure {
    metric: Metric,
    model: Model,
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
    fn model_name(self) -> &'static str {
        match (self.metric.higher_is_better(), self.model) {
            (true, _) => "none",
            (false, Model::OwnFit) => "own_fit",
            (false, Model::Common) => "common_hyperparameters",
        }
    }

    /// The model, in words.
    fn model_title(self) -> &'static str {
        match (self.metric.higher_is_better(), self.model) {
            (true, _) => "none (samples only)",
            (false, Model::OwnFit) => "own fit",
            (false, Model::Common) => "common hyperparameters",
        }
    }

    /// The hotspot rule of the metric: `median` (cells above the truth's median), `peak`
    /// (above the midpoint of its range) or `none` for a global error.
    fn rule(self) -> &'static str {
        match self.metric {
            Metric::HotspotRmse | Metric::HotspotMae | Metric::HotspotFraction => "median",
            Metric::PeakRmse | Metric::PeakMae | Metric::PeakFraction => "peak",
            Metric::Rmse | Metric::Mae => "none",
        }
    }

    /// A column title naming the metric, its hotspot rule and its model.
    fn title(self) -> String {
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
const MEASURES: [Measure; 7] = [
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
const OWN_RMSE: Measure = Measure::own(Metric::Rmse);

/// One condition's results, read back from its `all_decisions.csv` and its `rescored.csv`.
struct ConditionResults<'a> {
    condition: &'a Condition,
    /// Per planner label, the trials' decision records in seed order.
    trials: BTreeMap<String, Vec<TrialDecisions>>,
    /// The condition's metric points re-scored under common hyperparameters.
    rescored: Vec<RescoredPoint>,
}

impl ConditionResults<'_> {
    /// The final value of `metric` per seed of `planner` (NaN where the trial has no decision).
    fn finals(&self, planner: &str, metric: Metric) -> Vec<f64> {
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
    fn measure_finals(&self, planner: &str, measure: Measure) -> Vec<f64> {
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
    fn samples_per_decision(&self, planner: &str) -> Vec<f64> {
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

fn read_condition<'a>(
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
fn world_diagnostics(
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

/// Pearson's correlation of the finite pairs, with the two-sided p-value of `r = 0`.
fn pearson(x: &[f64], y: &[f64]) -> (f64, f64, usize) {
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
fn spearman(x: &[f64], y: &[f64]) -> (f64, f64, usize) {
    let keep: Vec<usize> = (0..x.len().min(y.len()))
        .filter(|&i| x[i].is_finite() && y[i].is_finite())
        .collect();
    let xs: Vec<f64> = keep.iter().map(|&i| x[i]).collect();
    let ys: Vec<f64> = keep.iter().map(|&i| y[i]).collect();
    pearson(&ranks(&xs), &ranks(&ys))
}

fn interval(spread: &Spread) -> (f64, f64) {
    (
        spread.mean - spread.ci95_half_width,
        spread.mean + spread.ci95_half_width,
    )
}

fn samples_text(value: Option<usize>) -> String {
    value.map_or_else(|| "never".to_owned(), |s| s.to_string())
}

/// One row of the study's comparison table.
struct ComparisonRow {
    condition: usize,
    baseline: String,
    measure: Measure,
    comparison: PairedComparison,
    first_below: Option<usize>,
    stays_below: Option<usize>,
}

/// Per condition, baseline and measure, the paired comparison of the focus planner against
/// the baseline, in that order.
fn comparison_rows(config: &StudyConfig, results: &[ConditionResults<'_>]) -> Vec<ComparisonRow> {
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

/// Writes the study's report, tables and figures into `study_dir` from the conditions' stored
/// trials and re-scored maps, and returns the files written.
///
/// # Errors
/// [`ExperimentError::Merge`] naming a condition directory that does not hold all its trials
/// yet, [`ExperimentError::MissingResults`] naming a condition's missing `rescored.csv`; I/O and
/// figure errors naming the file.
pub fn write_study_report(
    config: &StudyConfig,
    study_dir: &Path,
) -> Result<Vec<PathBuf>, ExperimentError> {
    let focus = config.study.focus.as_str();
    let mut results = Vec::with_capacity(config.conditions.len());
    for (condition, experiment) in &config.conditions {
        results.push(read_condition(study_dir, condition, experiment)?);
    }
    let rows = comparison_rows(config, &results);
    let reference = results
        .iter()
        .position(|r| r.condition.name == config.study.reference)
        .expect("checked when parsing");
    let first_baseline = config.study.baselines.first().map_or("", String::as_str);
    let diagnostics = world_diagnostics(
        &results[reference],
        &config.conditions[reference].1,
        focus,
        first_baseline,
    )?;

    std::fs::create_dir_all(study_dir.join("figures"))
        .map_err(|source| ExperimentError::io(study_dir, source))?;
    let mut written = Vec::new();
    for (name, text) in [
        ("conditions.csv", report::conditions_csv(config, &results)),
        ("comparisons.csv", report::comparisons_csv(config, &rows)),
        (
            "world_diagnostics.csv",
            report::diagnostics_csv(&diagnostics),
        ),
    ] {
        let path = study_dir.join(name);
        write_atomically(&path, text.as_bytes())?;
        written.push(path);
    }
    register_font()?;
    let figure = study_dir.join("figures").join(DIFFERENCES_FIGURE);
    draw_differences(&figure, config, &rows).map_err(|e| figure_error(&figure, e.as_ref()))?;
    written.push(figure);
    let figure = study_dir.join("figures").join(DIAGNOSTICS_FIGURE);
    draw_diagnostics(&figure, &diagnostics, focus, first_baseline)
        .map_err(|e| figure_error(&figure, e.as_ref()))?;
    written.push(figure);

    let text = report::render(config, &results, &rows, &diagnostics);
    let path = study_dir.join("report.md");
    write_atomically(&path, text.as_bytes())?;
    written.push(path);
    Ok(written)
}

/// File name of the study's difference figure.
pub const DIFFERENCES_FIGURE: &str = "differences.png";
/// File name of the study's per-world diagnostics figure.
pub const DIAGNOSTICS_FIGURE: &str = "world_diagnostics.png";

fn condition_label(condition: &Condition) -> String {
    if condition.registered {
        condition.name.clone()
    } else {
        format!("{} (added later)", condition.name)
    }
}

fn diagnostic_properties(diagnostics: &[WorldDiagnostic]) -> [(&'static str, Vec<f64>); 3] {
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

type DrawResult = Result<(), Box<dyn Error>>;

/// Per condition, the focus planner's final RMSE difference against each baseline with its
/// 95% interval: one panel per baseline, one row per condition, each with the own-fit
/// difference (filled marker, above) and the one under common hyperparameters (open marker,
/// below).
fn draw_differences(path: &Path, config: &StudyConfig, rows: &[ComparisonRow]) -> DrawResult {
    let n = config.conditions.len();
    let baselines = &config.study.baselines;
    let height = 160 + 44 * n as u32;
    let root = PngBackend::new(path, (520 * baselines.len().max(1) as u32 + 240, height))
        .into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "final RMSE, {} minus baseline (mean and 95% interval over seeds; filled: own fit, \
             open: common hyperparameters)",
            config.study.focus
        ),
        font(17),
    )?;
    let (labels_area, panels_area) = root.split_horizontally(240);
    let panels = panels_area.split_evenly((1, baselines.len().max(1)));
    for (baseline, area) in baselines.iter().zip(panels.iter()) {
        let own: Vec<&ComparisonRow> = rows
            .iter()
            .filter(|r| &r.baseline == baseline && r.measure.metric == Metric::Rmse)
            .collect();
        draw_difference_panel(area, baseline, &own, n)?;
    }
    // Condition names, aligned with the rows of the panels' plotting areas.
    let (_, label_height) = labels_area.dim_in_pixel();
    let top = 12 + 17 + 12;
    let bottom = label_height as i32 - 12 - 44;
    let step = f64::from(bottom - top) / n as f64;
    for (index, (condition, _)) in config.conditions.iter().enumerate() {
        let y = top as f64 + step * (index as f64 + 0.5);
        labels_area.draw(&Text::new(
            condition_label(condition),
            (12, y as i32 - 8),
            font(15),
        ))?;
    }
    root.present()?;
    Ok(())
}

/// One baseline's panel of [`draw_differences`]: `rows` are its RMSE rows (both models) of the
/// `n` conditions.
fn draw_difference_panel(
    area: &DrawingArea<PngBackend, plotters::coord::Shift>,
    baseline: &str,
    rows: &[&ComparisonRow],
    n: usize,
) -> DrawResult {
    let extreme = rows
        .iter()
        .flat_map(|r| {
            let (low, high) = interval(&r.comparison.difference);
            [low.abs(), high.abs(), r.comparison.difference.mean.abs()]
        })
        .filter(|v| v.is_finite())
        .fold(0.0_f64, f64::max)
        .max(1e-6)
        * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("vs {baseline}"), font(17))
        .margin(12)
        .x_label_area_size(44)
        .build_cartesian_2d(-extreme..extreme, -0.5..(n as f64 - 0.5))?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .disable_y_axis()
        .x_labels(6)
        .x_desc("difference in final RMSE (negative: focus planner better)")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, -0.5), (0.0, n as f64 - 0.5)],
        BLACK.mix(0.6),
    )))?;
    for row in rows {
        let common = row.measure.model == Model::Common;
        let y = (n - 1 - row.condition) as f64 + if common { -0.18 } else { 0.18 };
        let d = &row.comparison.difference;
        let (low, high) = interval(d);
        let colour = if high < 0.0 {
            RGBColor(44, 160, 44)
        } else if low > 0.0 {
            RGBColor(214, 39, 40)
        } else {
            RGBColor(90, 90, 90)
        };
        if low.is_finite() && high.is_finite() {
            chart.draw_series(std::iter::once(PathElement::new(
                vec![(low, y), (high, y)],
                colour.stroke_width(if common { 2 } else { 3 }),
            )))?;
        }
        if d.mean.is_finite() {
            let style = if common {
                colour.stroke_width(2)
            } else {
                colour.filled()
            };
            chart.draw_series(std::iter::once(Circle::new((d.mean, y), 6, style)))?;
        }
    }
    Ok(())
}

/// Per world of the reference condition, the RMSE difference against each property.
fn draw_diagnostics(
    path: &Path,
    diagnostics: &[WorldDiagnostic],
    focus: &str,
    baseline: &str,
) -> DrawResult {
    let root = PngBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("final RMSE, {focus} minus {baseline}, per world"),
        font(19),
    )?;
    let panels = root.split_evenly((1, 3));
    let difference: Vec<f64> = diagnostics.iter().map(|d| d.rmse_difference).collect();
    let extreme = difference
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(1e-6)
        * 1.1;
    for ((name, values), area) in diagnostic_properties(diagnostics)
        .into_iter()
        .zip(panels.iter())
    {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let (low, high) = finite
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let (low, high) = if low < high {
            let pad = 0.05 * (high - low);
            (low - pad, high + pad)
        } else if low.is_finite() {
            (low - 1.0, low + 1.0)
        } else {
            (0.0, 1.0)
        };
        let (r, p, _) = pearson(&values, &difference);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{name}: r = {}, p = {}", significant(r), p_value(p)),
                font(16),
            )
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(low..high, -extreme..extreme)?;
        chart
            .configure_mesh()
            .x_desc(name)
            .y_desc("RMSE difference")
            .x_labels(6)
            .y_labels(7)
            .label_style(font(13))
            .axis_desc_style(font(14))
            .draw()?;
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(low, 0.0), (high, 0.0)],
            BLACK.mix(0.6),
        )))?;
        chart.draw_series(
            values
                .iter()
                .zip(&difference)
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .map(|(&x, &y)| {
                    let colour = if y < 0.0 {
                        RGBColor(44, 160, 44)
                    } else {
                        RGBColor(214, 39, 40)
                    };
                    Circle::new((x, y), 5, colour.filled())
                }),
        )?;
    }
    root.present()?;
    Ok(())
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
