//! Experiment configuration: one TOML file per experiment, embedding the world, mission and
//! planner configurations, plus experiment-level keys and `--quick` overrides.
//!
//! ```toml
//! [experiment]
//! name = "synthetic"          # output directory <out>/<name>; ASCII letters, digits, '_', '-'
//! description = "..."         # first paragraph of report.md
//! seeds = 10                  # seed indices 0..seeds (--seeds N)
//! base_seed = 2019            # every world and trial seed derives from it
//! summary_every = 50          # summary.csv rows every this many samples, and at the budget
//! figure_seed = 0             # the seed index drawn in the path figures
//! rescore = false             # also re-score every map under common hyperparameters per seed
//!                             # (rescored.csv, common_hyperparameters.csv; see crate::rescore)
//!
//! [quick]                     # merged over the file for --quick (same layout as the file)
//! experiment = { seeds = 2 }
//! mission = { sample_budget = 100 }
//!
//! [world]                     # pmcts_sim::config::WorldConfig
//! [mission]                   # pmcts_sim::config::MissionConfig (--samples N sets sample_budget)
//! [[planners]]                # pmcts_sim::config::PlannerConfig, one table per planner
//! kind = "information_mcts"
//! ```
//!
//! Unknown keys anywhere are errors naming the key (serde `deny_unknown_fields`), and so are
//! out-of-range values (the dotted key, e.g. `mission.sample_budget`). The `[quick]` overrides
//! are checked on every parse, not only when `--quick` is given.

use super::error::ExperimentError;
use super::manifest::fnv1a64;
use super::progress::TrialProgress;
use super::runner::{ExperimentPlan, RunOptions, RunSummary, TrialRunner, run_plan};
use super::tables::recorded_sample_counts;
use super::trials::{TRIAL_CONTENT, TrialSpec};
use pmcts_sim::SimError;
use pmcts_sim::config::{FieldConfig, GridConfig, MissionConfig, PlannerConfig, WorldConfig};
use pmcts_sim::mission::{MissionOptions, MissionStatus, run_mission_with};
use pmcts_sim::record::{DecisionRecord, MissionOutcome};
use pmcts_sim::world::World;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// A whole experiment: its own settings, the world, the mission and the planners compared.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Experiment-level settings.
    pub experiment: ExperimentSettings,
    /// The world (default: the paper's synthetic world).
    #[serde(default)]
    pub world: WorldConfig,
    /// The mission, shared by every planner (default: the paper's mission).
    #[serde(default)]
    pub mission: MissionConfig,
    /// The planners compared, in report order (default: Information, UCB and Pareto MCTS).
    #[serde(default = "PlannerConfig::paper_planners")]
    pub planners: Vec<PlannerConfig>,
    /// Overrides merged over the file for `--quick` (empty in a resolved configuration).
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub quick: toml::Table,
}

/// The `[experiment]` table.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSettings {
    /// Name of the experiment and of its output directory.
    pub name: String,
    /// What the experiment shows (the report's first paragraph).
    #[serde(default)]
    pub description: String,
    /// Number of seeds; the seed indices are `0..seeds`.
    #[serde(default = "default_seeds")]
    pub seeds: u64,
    /// The seed every world and trial seed derives from.
    #[serde(default)]
    pub base_seed: u64,
    /// `summary.csv` records the metrics every this many samples and at the sample budget.
    #[serde(default = "default_summary_every")]
    pub summary_every: usize,
    /// The seed index drawn in the path figures (the lowest one present if out of range).
    #[serde(default)]
    pub figure_seed: u64,
    /// Whether the outputs also hold every trial's maps re-scored under hyperparameters common
    /// to all planners of a seed (`rescored.csv`, `common_hyperparameters.csv` and a report
    /// section; see [`crate::rescore`]). A boolean; default false. It does not change the
    /// trials, so it is not part of the configuration hash. A study always re-scores.
    #[serde(default)]
    pub rescore: bool,
}

fn default_seeds() -> u64 {
    10
}

fn default_summary_every() -> usize {
    50
}

/// Command-line overrides, applied after `--quick`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    /// `--seeds N`: number of seeds.
    pub seeds: Option<u64>,
    /// `--samples N`: the mission's sample budget.
    pub samples: Option<usize>,
    /// `--field FILE`: a real grid as the world's field. It replaces a synthetic or a
    /// `grid_crops` field, or the
    /// configured grid together with its array name and crop (give `--array` for the new file).
    pub field: Option<PathBuf>,
    /// `--array NAME`: the array of an `.npz` or the variable of a NetCDF file.
    pub array: Option<String>,
    /// `--select DIM=I` (repeatable): the index of a leading dimension of a NetCDF variable.
    pub select: Vec<(String, usize)>,
}

fn syntax_error(origin: &str, error: &toml::de::Error) -> ExperimentError {
    ExperimentError::ConfigSyntax {
        origin: origin.to_owned(),
        message: error.to_string().trim_end().to_owned(),
    }
}

/// A validation error of a world, mission or planner configuration, with `origin` added to a
/// [`SimError::InvalidConfig`]; any other error is passed on as it is
/// ([`ExperimentError::Sim`]).
fn with_origin(origin: &str, error: SimError) -> ExperimentError {
    match error {
        SimError::InvalidConfig { key, reason } => {
            ExperimentError::config_value(origin, key, reason)
        }
        other => ExperimentError::Sim(other),
    }
}

/// Merges `overrides` into `base`: tables key by key (recursively), every other value replaced.
pub(super) fn deep_merge(base: &mut toml::Table, overrides: &toml::Table) {
    for (key, value) in overrides {
        match (base.get_mut(key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(inner_overrides)) => {
                deep_merge(inner, inner_overrides);
            }
            _ => {
                base.insert(key.clone(), value.clone());
            }
        }
    }
}

/// `fnv1a64:<16 hex digits>` of the bytes of the data file `path`, which stands for the path in
/// the configuration hash; an error naming `key` if the file cannot be read.
fn content_hash(path: &Path, key: &str) -> Result<serde_json::Value, ExperimentError> {
    let bytes = std::fs::read(path).map_err(|source| ExperimentError::ConfigValue {
        origin: "of this run".to_owned(),
        key: key.to_owned(),
        message: format!("cannot read {}: {source}", path.display()),
    })?;
    Ok(serde_json::Value::String(format!(
        "fnv1a64:{:016x}",
        fnv1a64(&bytes)
    )))
}

/// Why `--array` and `--select` do not apply to a `grid_crops` world: its sources each name
/// their own array and selection, and one option cannot say which source it means.
fn crops_override_message() -> String {
    "does not apply to a grid_crops world, whose sources each name their own array and \
     selection: set them in the experiment file's [[world.field.sources]], or give --field FILE \
     to use one grid instead"
        .to_owned()
}

pub(super) fn is_label(text: &str) -> bool {
    !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl ExperimentConfig {
    /// Parses and validates an experiment file; with `quick`, its `[quick]` overrides are merged
    /// in first. `origin` names the source in error messages (a path, or `built-in synthetic`).
    ///
    /// # Errors
    /// [`ExperimentError::ConfigSyntax`] for invalid TOML, unknown keys or wrong types (the
    /// message names the key and line), [`ExperimentError::ConfigValue`] for a value out of
    /// range (naming the dotted key).
    pub fn from_toml(text: &str, origin: &str, quick: bool) -> Result<Self, ExperimentError> {
        let mut plain: ExperimentConfig =
            toml::from_str(text).map_err(|error| syntax_error(origin, &error))?;
        let overrides = std::mem::take(&mut plain.quick);
        plain.validate(origin)?;
        let quick_origin = format!("{origin} (with its [quick] overrides)");
        let with_quick = if overrides.is_empty() {
            plain.clone()
        } else {
            let mut table: toml::Table =
                toml::from_str(text).map_err(|error| syntax_error(origin, &error))?;
            table.remove("quick");
            deep_merge(&mut table, &overrides);
            let merged: ExperimentConfig = toml::Value::Table(table)
                .try_into()
                .map_err(|error| syntax_error(&quick_origin, &error))?;
            merged.validate(&quick_origin)?;
            merged
        };
        Ok(if quick { with_quick } else { plain })
    }

    /// Checks every value; errors name the dotted key and `origin`.
    ///
    /// # Errors
    /// [`ExperimentError::ConfigValue`] for the first value out of range.
    pub fn validate(&self, origin: &str) -> Result<(), ExperimentError> {
        let settings = &self.experiment;
        if !is_label(&settings.name) {
            return Err(ExperimentError::config_value(
                origin,
                "experiment.name",
                format!(
                    "must be non-empty and use only ASCII letters, digits, '_' and '-', got {:?}",
                    settings.name
                ),
            ));
        }
        if !(1..=1_000_000).contains(&settings.seeds) {
            return Err(ExperimentError::config_value(
                origin,
                "experiment.seeds",
                format!("must be in 1..=1000000, got {}", settings.seeds),
            ));
        }
        if settings.summary_every == 0 {
            return Err(ExperimentError::config_value(
                origin,
                "experiment.summary_every",
                "must be > 0, got 0",
            ));
        }
        self.world
            .validate()
            .map_err(|error| with_origin(origin, error))?;
        self.mission
            .validate()
            .map_err(|error| with_origin(origin, error))?;
        if self.planners.is_empty() {
            return Err(ExperimentError::config_value(
                origin,
                "planners",
                "must list at least one planner, got none",
            ));
        }
        let mut labels = HashSet::new();
        for (index, planner) in self.planners.iter().enumerate() {
            let prefix = format!("planners[{index}]");
            planner
                .validate_at(&prefix)
                .map_err(|error| with_origin(origin, error))?;
            if !labels.insert(planner.label()) {
                return Err(ExperimentError::config_value(
                    origin,
                    format!("{prefix}.name"),
                    format!(
                        "label `{}` is used by an earlier planner; give each planner a distinct name",
                        planner.label()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Makes every relative data path of the field absolute against `base` (e.g. the project
    /// root): a grid's path, and each path of a `grid_crops` field's sources, by the one rule of
    /// [`FieldConfig::resolve_paths`].
    pub fn resolve_paths(&mut self, base: &Path) {
        self.world.field.resolve_paths(base);
    }

    /// Applies command-line overrides and validates the result.
    ///
    /// # Errors
    /// [`ExperimentError::Option`] naming the option for a value out of range or an `--array`
    /// without a grid field; [`ExperimentError::ConfigValue`] if the result is invalid.
    pub fn apply(&mut self, overrides: &Overrides) -> Result<(), ExperimentError> {
        let option_error = |option: &str, message: String| ExperimentError::Option {
            option: option.to_owned(),
            message,
        };
        if let Some(seeds) = overrides.seeds {
            if !(1..=1_000_000).contains(&seeds) {
                return Err(option_error(
                    "--seeds",
                    format!("must be in 1..=1000000, got {seeds}"),
                ));
            }
            self.experiment.seeds = seeds;
        }
        if let Some(samples) = overrides.samples {
            if samples == 0 {
                return Err(option_error("--samples", "must be > 0, got 0".to_owned()));
            }
            self.mission.sample_budget = samples;
        }
        if let Some(path) = &overrides.field {
            match &mut self.world.field {
                FieldConfig::Grid(grid) => {
                    // The array name and crop describe the configured file, not this one.
                    grid.path.clone_from(path);
                    grid.array = None;
                    grid.select.clear();
                    grid.crop = None;
                }
                // A file given on the command line is one grid, whatever the configured field
                // drew from.
                field @ (FieldConfig::Synthetic(_) | FieldConfig::GridCrops(_)) => {
                    *field = FieldConfig::Grid(GridConfig {
                        path: path.clone(),
                        array: None,
                        select: Default::default(),
                        crop: None,
                        normalise: true,
                        flip_rows: false,
                    });
                }
            }
        }
        if let Some(array) = &overrides.array {
            match &mut self.world.field {
                FieldConfig::Grid(grid) => grid.array = Some(array.clone()),
                FieldConfig::Synthetic(_) => {
                    return Err(option_error(
                        "--array",
                        format!(
                            "`{array}` needs a grid field: give --field FILE or use an experiment with a grid world"
                        ),
                    ));
                }
                FieldConfig::GridCrops(_) => {
                    return Err(option_error("--array", crops_override_message()));
                }
            }
        }
        if !overrides.select.is_empty() {
            match &mut self.world.field {
                FieldConfig::Grid(grid) => grid.select.extend(overrides.select.iter().cloned()),
                FieldConfig::Synthetic(_) => {
                    return Err(option_error(
                        "--select",
                        "needs a grid field: give --field FILE or use an experiment with a grid world"
                            .to_owned(),
                    ));
                }
                FieldConfig::GridCrops(_) => {
                    return Err(option_error("--select", crops_override_message()));
                }
            }
        }
        self.validate("after command-line overrides")
    }

    /// The labels of the planners, in order.
    #[must_use]
    pub fn planner_labels(&self) -> Vec<String> {
        self.planners
            .iter()
            .map(|planner| planner.label().to_owned())
            .collect()
    }

    /// The hash of everything that determines a trial's result: the trial-file format, the
    /// base seed, the world (with every data file's path, of a grid or of a `grid_crops`
    /// source, replaced by a hash of its bytes, so the same data anywhere gives the same hash),
    /// the mission and the planners. It leaves out
    /// the number of seeds (more seeds reuse the finished ones), the summary and figure
    /// settings, and the code itself (the manifest records the git revision).
    ///
    /// FNV-1a (64 bit) of the canonical JSON, as 16 hex digits: a change detector, not a
    /// cryptographic hash.
    ///
    /// # Errors
    /// [`ExperimentError::ConfigValue`] for `world.field.path` (or `world.field.sources[i].path`)
    /// when a grid file cannot be read.
    pub fn config_hash(&self) -> Result<String, ExperimentError> {
        let json_error = |source| ExperimentError::Json {
            path: PathBuf::from("<configuration>"),
            source,
        };
        let mut world = serde_json::to_value(&self.world).map_err(json_error)?;
        match &self.world.field {
            FieldConfig::Synthetic(_) => {}
            FieldConfig::Grid(grid) => {
                world["field"]["path"] = content_hash(&grid.path, "world.field.path")?;
            }
            FieldConfig::GridCrops(crops) => {
                for (index, source) in crops.sources.iter().enumerate() {
                    let key = format!("world.field.sources[{index}].path");
                    world["field"]["sources"][index]["path"] = content_hash(&source.path, &key)?;
                }
            }
        }
        let hashed = serde_json::json!({
            "trial_format": TRIAL_CONTENT,
            "base_seed": self.experiment.base_seed,
            "world": world,
            "mission": serde_json::to_value(&self.mission).map_err(json_error)?,
            "planners": serde_json::to_value(&self.planners).map_err(json_error)?,
        });
        let bytes = serde_json::to_vec(&hashed).map_err(json_error)?;
        Ok(format!("{:016x}", fnv1a64(&bytes)))
    }

    /// The runner's view of the experiment.
    ///
    /// # Errors
    /// As [`ExperimentConfig::config_hash`].
    pub fn plan(&self) -> Result<ExperimentPlan, ExperimentError> {
        let config = serde_json::to_value(self).map_err(|source| ExperimentError::Json {
            path: PathBuf::from("<configuration>"),
            source,
        })?;
        Ok(ExperimentPlan {
            name: self.experiment.name.clone(),
            description: self.experiment.description.clone(),
            config_hash: self.config_hash()?,
            config,
            planners: self.planner_labels(),
            seeds: self.experiment.seeds,
            base_seed: self.experiment.base_seed,
            summary_samples: recorded_sample_counts(
                self.experiment.summary_every,
                self.mission.sample_budget,
            ),
            figure_seed: self.experiment.figure_seed,
            sample_budget: self.mission.sample_budget,
        })
    }
}

/// Runs trials as missions ([`run_mission_with`]) of the configuration's planners.
#[derive(Clone, Copy, Debug)]
pub struct MissionTrials<'a> {
    config: &'a ExperimentConfig,
}

impl<'a> MissionTrials<'a> {
    /// Missions of `config`.
    #[must_use]
    pub fn new(config: &'a ExperimentConfig) -> Self {
        Self { config }
    }
}

impl TrialRunner for MissionTrials<'_> {
    /// Builds the world of `first` (loading its field file, if any), so that a field that
    /// cannot be loaded is reported once, before any trial runs.
    fn prepare(&self, first: &TrialSpec) -> Result<(), ExperimentError> {
        World::build(&self.config.world.validate()?, first.world_seed)?;
        Ok(())
    }

    fn run_trial(
        &self,
        spec: &TrialSpec,
        checkpoint: &Path,
        progress: &TrialProgress,
    ) -> Result<MissionOutcome, ExperimentError> {
        let mission_error = |error: SimError| ExperimentError::Mission {
            trial: spec.file_stem(),
            source: Box::new(error),
        };
        let planner = self
            .config
            .planners
            .get(spec.planner_index)
            .ok_or_else(|| {
                mission_error(SimError::config(
                    "planners",
                    format!(
                        "has no planner number {}, got {} planners",
                        spec.planner_index,
                        self.config.planners.len()
                    ),
                ))
            })?;
        let world = self
            .config
            .world
            .validate()
            .and_then(|world| World::build(&world, spec.world_seed))
            .map_err(mission_error)?;
        // A mission numbers its decisions from 0, counting those restored from a checkpoint, so
        // a first decision numbered N > 0 shows that this call resumed after N decisions (and a
        // restart from scratch, checkpoint or not, says nothing). The kill test reads the line.
        let first_decision = std::sync::atomic::AtomicBool::new(true);
        let report = |record: &DecisionRecord| {
            if first_decision.swap(false, std::sync::atomic::Ordering::Relaxed)
                && record.decision > 0
            {
                eprintln!(
                    "resumed trial {} from decision {}",
                    spec.file_stem(),
                    record.decision
                );
            }
            progress.set_samples(record.samples);
        };
        let options = MissionOptions {
            checkpoint: Some(checkpoint),
            stop_after_decisions: None,
            on_decision: Some(&report),
        };
        match run_mission_with(
            &self.config.mission.validate().map_err(mission_error)?,
            &planner.validate().map_err(mission_error)?,
            &world,
            spec.trial_seed,
            &options,
        )
        .map_err(mission_error)?
        {
            MissionStatus::Finished(outcome) => Ok(*outcome),
            MissionStatus::Stopped { decisions } => {
                Err(mission_error(SimError::Unfinished { decisions }))
            }
        }
    }
}

/// Runs an experiment: every trial of `config` as a mission (see [`run_plan`]).
///
/// # Errors
/// As [`ExperimentConfig::plan`] and [`run_plan`].
pub fn run_experiment(
    config: &ExperimentConfig,
    options: &RunOptions,
) -> Result<RunSummary, ExperimentError> {
    let plan = config.plan()?;
    run_plan(&plan, &MissionTrials::new(config), options)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[experiment]\nname = \"tiny\"\n";

    fn parse(text: &str) -> Result<ExperimentConfig, ExperimentError> {
        ExperimentConfig::from_toml(text, "test.toml", false)
    }

    #[test]
    fn a_minimal_file_takes_the_paper_defaults() {
        let config = parse(MINIMAL).unwrap();
        assert_eq!(config.experiment.seeds, 10);
        assert_eq!(config.experiment.summary_every, 50);
        assert_eq!(config.world, WorldConfig::default());
        assert_eq!(config.mission, MissionConfig::default());
        assert_eq!(
            config.planner_labels(),
            ["information_mcts", "ucb_mcts", "pareto_mcts"]
        );
    }

    #[test]
    fn unknown_keys_are_errors_naming_the_key() {
        let table = [
            ("[experiment]\nname = \"x\"\nseed = 3\n", "seed"),
            (
                "[experiment]\nname = \"x\"\n[mission]\nsample_budgett = 3\n",
                "sample_budgett",
            ),
            (
                "[experiment]\nname = \"x\"\n[world.field]\nkind = \"synthetic\"\nn_source = 2\n",
                "n_source",
            ),
            (
                "[experiment]\nname = \"x\"\n[[planners]]\nkind = \"pareto_mcts\"\nchoser = \"uniform\"\n",
                "choser",
            ),
            ("[experiment]\nname = \"x\"\n[extra]\n", "extra"),
            (
                "[experiment]\nname = \"x\"\n[quick]\nmission = { sample_budget = 5, iterations = 3 }\n",
                "iterations",
            ),
        ];
        for (text, key) in table {
            let error = parse(text).unwrap_err();
            assert!(
                matches!(error, ExperimentError::ConfigSyntax { .. }),
                "{text}: {error}"
            );
            assert!(error.to_string().contains(key), "{text}: {error}");
            assert!(error.to_string().contains("test.toml"), "{error}");
        }
    }

    #[test]
    fn rescore_is_a_boolean_that_defaults_to_false() {
        assert!(!parse(MINIMAL).unwrap().experiment.rescore);
        let on = parse("[experiment]\nname = \"x\"\nrescore = true\n").unwrap();
        assert!(on.experiment.rescore);
        // It does not change a trial, so not the hash either.
        assert_eq!(
            on.config_hash().unwrap(),
            parse(MINIMAL).unwrap().config_hash().unwrap()
        );
        for (text, key) in [
            ("[experiment]\nname = \"x\"\nrescore = \"yes\"\n", "rescore"),
            ("[experiment]\nname = \"x\"\nrescore = 1\n", "rescore"),
            ("[experiment]\nname = \"x\"\nrescored = true\n", "rescored"),
            (
                "[experiment]\nname = \"x\"\n[quick]\nexperiment = { rescore = \"no\" }\n",
                "rescore",
            ),
        ] {
            let error = parse(text).unwrap_err();
            assert!(
                matches!(error, ExperimentError::ConfigSyntax { .. }),
                "{text}: {error}"
            );
            assert!(error.to_string().contains(key), "{text}: {error}");
        }
    }

    #[test]
    fn out_of_range_values_are_errors_naming_the_dotted_key() {
        let table = [
            ("[experiment]\nname = \"a b\"\n", "experiment.name"),
            (
                "[experiment]\nname = \"x\"\nseeds = 0\n",
                "experiment.seeds",
            ),
            (
                "[experiment]\nname = \"x\"\nsummary_every = 0\n",
                "experiment.summary_every",
            ),
            (
                "[experiment]\nname = \"x\"\n[mission]\nsample_budget = 0\n",
                "mission.sample_budget",
            ),
            (
                "[experiment]\nname = \"x\"\n[world]\nwidth = -1.0\n",
                "world.width",
            ),
            ("planners = []\n[experiment]\nname = \"x\"\n", "planners"),
            (
                "[experiment]\nname = \"x\"\n[[planners]]\nkind = \"ucb_mcts\"\ndelta = 2.0\n",
                "planners[0].delta",
            ),
            (
                "[experiment]\nname = \"x\"\n[[planners]]\nkind = \"pareto_mcts\"\n[[planners]]\nkind = \"pareto_mcts\"\n",
                "planners[1].name",
            ),
            (
                "[experiment]\nname = \"x\"\n[quick]\nmission = { sample_budget = 0 }\n",
                "mission.sample_budget",
            ),
        ];
        for (text, key) in table {
            match parse(text).unwrap_err() {
                ExperimentError::ConfigValue { key: found, .. } => assert_eq!(found, key, "{text}"),
                other => panic!("{text}: expected a value error, got {other}"),
            }
        }
    }

    #[test]
    fn quick_overrides_merge_over_the_file_only_when_asked() {
        let text = "[experiment]\nname = \"x\"\nseeds = 20\n[mission]\nsample_budget = 600\n[mission.search]\niterations = 800\n\
                    [quick]\nexperiment = { seeds = 2 }\nmission = { sample_budget = 40, search = { iterations = 50 } }\n";
        let full = ExperimentConfig::from_toml(text, "t", false).unwrap();
        let quick = ExperimentConfig::from_toml(text, "t", true).unwrap();
        assert_eq!(
            (
                full.experiment.seeds,
                full.mission.sample_budget,
                full.mission.search.iterations
            ),
            (20, 600, 800)
        );
        assert_eq!(
            (
                quick.experiment.seeds,
                quick.mission.sample_budget,
                quick.mission.search.iterations
            ),
            (2, 40, 50)
        );
        // Keys the overrides do not name keep the file's values.
        assert_eq!(
            quick.mission.search.max_depth,
            full.mission.search.max_depth
        );
        assert!(full.quick.is_empty() && quick.quick.is_empty());
    }

    #[test]
    fn overrides_set_seeds_samples_and_a_grid_field() {
        let mut config = parse(MINIMAL).unwrap();
        let overrides = Overrides {
            seeds: Some(3),
            samples: Some(120),
            field: Some(PathBuf::from("/data/field.npz")),
            array: Some("topo".to_owned()),
            select: vec![("time".to_owned(), 2)],
        };
        config.apply(&overrides).unwrap();
        assert_eq!(
            (config.experiment.seeds, config.mission.sample_budget),
            (3, 120)
        );
        match &config.world.field {
            FieldConfig::Grid(grid) => {
                assert_eq!(grid.path, Path::new("/data/field.npz"));
                assert_eq!(grid.array.as_deref(), Some("topo"));
            }
            other => panic!("expected a grid field, got {other:?}"),
        }
        let table = [
            (
                Overrides {
                    seeds: Some(0),
                    ..Overrides::default()
                },
                "--seeds",
            ),
            (
                Overrides {
                    samples: Some(0),
                    ..Overrides::default()
                },
                "--samples",
            ),
            (
                Overrides {
                    array: Some("z".to_owned()),
                    ..Overrides::default()
                },
                "--array",
            ),
        ];
        for (overrides, option) in table {
            let mut fresh = parse(MINIMAL).unwrap();
            let error = fresh.apply(&overrides).unwrap_err();
            assert!(
                matches!(&error, ExperimentError::Option { option: found, .. } if found == option),
                "{error}"
            );
        }
    }

    #[test]
    fn a_field_override_drops_the_configured_array_and_crop() {
        let text = "[experiment]\nname = \"x\"\n[world.field]\nkind = \"grid\"\npath = \"a.npz\"\n\
                    array = \"topo\"\ncrop = { row = 0, col = 0, rows = 10, cols = 10 }\n";
        let mut config = parse(text).unwrap();
        let field = Some(PathBuf::from("/data/other.npy"));
        config
            .apply(&Overrides {
                field,
                ..Overrides::default()
            })
            .unwrap();
        match &config.world.field {
            FieldConfig::Grid(grid) => {
                assert_eq!(grid.path, Path::new("/data/other.npy"));
                assert_eq!((grid.array.as_deref(), grid.crop), (None, None));
            }
            other => panic!("expected a grid field, got {other:?}"),
        }
    }

    #[test]
    fn relative_grid_paths_resolve_against_the_base() {
        let text =
            "[experiment]\nname = \"x\"\n[world.field]\nkind = \"grid\"\npath = \"data/a.npz\"\n";
        let mut config = parse(text).unwrap();
        config.resolve_paths(Path::new("/project"));
        match &config.world.field {
            FieldConfig::Grid(grid) => assert_eq!(grid.path, Path::new("/project/data/a.npz")),
            other => panic!("expected a grid field, got {other:?}"),
        }
    }

    const CROPS: &str = "[experiment]\nname = \"x\"\n[world.field]\nkind = \"grid_crops\"\n\
                         crop = { rows = 10, cols = 10 }\n[[world.field.sources]]\n\
                         path = \"data/a.npy\"\n[[world.field.sources]]\npath = \"/abs/b.nc\"\n\
                         array = \"sst\"\n";

    #[test]
    fn grid_crops_sources_resolve_like_a_grid_path() {
        let mut config = parse(CROPS).unwrap();
        config.resolve_paths(Path::new("/project"));
        let FieldConfig::GridCrops(crops) = &config.world.field else {
            panic!("expected a grid_crops field, got {:?}", config.world.field);
        };
        let paths: Vec<&Path> = crops.sources.iter().map(|s| s.path.as_path()).collect();
        assert_eq!(
            paths,
            [Path::new("/project/data/a.npy"), Path::new("/abs/b.nc")]
        );
    }

    #[test]
    fn command_line_fields_on_a_grid_crops_world() {
        // --field replaces the crops by one plain grid.
        let mut config = parse(CROPS).unwrap();
        config
            .apply(&Overrides {
                field: Some(PathBuf::from("/data/one.npy")),
                ..Overrides::default()
            })
            .unwrap();
        match &config.world.field {
            FieldConfig::Grid(grid) => {
                assert_eq!(grid.path, Path::new("/data/one.npy"));
                assert_eq!((grid.array.as_deref(), grid.crop), (None, None));
            }
            other => panic!("expected a grid field, got {other:?}"),
        }
        // --array and --select cannot say which source they mean: errors naming the option.
        let table = [
            (
                Overrides {
                    array: Some("sst".to_owned()),
                    ..Overrides::default()
                },
                "--array",
            ),
            (
                Overrides {
                    select: vec![("time".to_owned(), 1)],
                    ..Overrides::default()
                },
                "--select",
            ),
        ];
        for (overrides, option) in table {
            let mut config = parse(CROPS).unwrap();
            let error = config.apply(&overrides).unwrap_err();
            assert!(
                matches!(&error, ExperimentError::Option { option: found, message }
                    if found == option && message.contains("grid_crops")),
                "{error}"
            );
        }
    }

    #[test]
    fn grid_crops_sources_enter_the_hash_by_content() {
        let dir = crate::test_support::temporary_dir("hash-crops");
        std::fs::create_dir_all(dir.join("data")).unwrap();
        std::fs::write(dir.join("data/a.npy"), b"first").unwrap();
        std::fs::create_dir_all(dir.join("elsewhere/data")).unwrap();
        std::fs::write(dir.join("elsewhere/data/a.npy"), b"first").unwrap();
        let with_b = |b: &[u8], base: &Path| {
            std::fs::write(dir.join("b.nc"), b).unwrap();
            let text = CROPS.replace("/abs/b.nc", &dir.join("b.nc").display().to_string());
            let mut config = parse(&text).unwrap();
            config.resolve_paths(base);
            config.config_hash()
        };
        let hash = with_b(b"second", &dir).unwrap();
        assert_eq!(with_b(b"second", &dir.join("elsewhere")).unwrap(), hash);
        assert_ne!(with_b(b"changed", &dir).unwrap(), hash);
        let error = with_b(b"second", &dir.join("nowhere")).unwrap_err();
        assert!(
            matches!(&error, ExperimentError::ConfigValue { key, .. }
                if key == "world.field.sources[0].path"),
            "{error}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_hash_follows_trial_relevant_keys_only() {
        let base = parse(MINIMAL).unwrap();
        let hash = base.config_hash().unwrap();
        assert_eq!(hash.len(), 16);
        assert_eq!(parse(MINIMAL).unwrap().config_hash().unwrap(), hash);
        let mut more_seeds = base.clone();
        more_seeds.experiment.seeds = 40;
        more_seeds.experiment.summary_every = 7;
        more_seeds.experiment.description = "other words".to_owned();
        assert_eq!(more_seeds.config_hash().unwrap(), hash);
        let mut other_seed = base.clone();
        other_seed.experiment.base_seed = 1;
        assert_ne!(other_seed.config_hash().unwrap(), hash);
        let mut other_budget = base.clone();
        other_budget.mission.sample_budget += 1;
        assert_ne!(other_budget.config_hash().unwrap(), hash);
        let mut fewer_planners = base.clone();
        fewer_planners.planners.pop();
        assert_ne!(fewer_planners.config_hash().unwrap(), hash);
    }

    #[test]
    fn grid_files_enter_the_hash_by_content_not_by_path() {
        let dir = crate::test_support::temporary_dir("hash-grid");
        let (first, second, third) = (dir.join("a.npy"), dir.join("b.npy"), dir.join("c.npy"));
        std::fs::write(&first, b"same bytes").unwrap();
        std::fs::write(&second, b"same bytes").unwrap();
        std::fs::write(&third, b"other bytes").unwrap();
        let hash_of = |path: &Path| {
            let mut config = parse(MINIMAL).unwrap();
            config
                .apply(&Overrides {
                    field: Some(path.to_path_buf()),
                    ..Overrides::default()
                })
                .unwrap();
            config.config_hash()
        };
        assert_eq!(hash_of(&first).unwrap(), hash_of(&second).unwrap());
        assert_ne!(hash_of(&first).unwrap(), hash_of(&third).unwrap());
        let error = hash_of(&dir.join("missing.npy")).unwrap_err();
        assert!(
            matches!(&error, ExperimentError::ConfigValue { key, message, .. }
                if key == "world.field.path" && message.contains("missing.npy")),
            "{error}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_plan_lists_planners_and_recorded_counts() {
        let text = "[experiment]\nname = \"x\"\nseeds = 2\nsummary_every = 250\n[mission]\nsample_budget = 600\n";
        let plan = parse(text).unwrap().plan().unwrap();
        assert_eq!(plan.summary_samples, [250, 500, 600]);
        assert_eq!(plan.trials().len(), 6);
        assert_eq!(plan.config["experiment"]["name"], "x");
        assert_eq!(plan.sample_budget, 600);
    }
}
