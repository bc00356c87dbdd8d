//! A study file: the `[study]` table and the `[[conditions]]`, each resolved into the
//! experiment it runs, parsed and checked once.

use crate::config::{ExperimentConfig, Overrides, deep_merge, is_label};
use crate::error::ExperimentError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
    pub fn apply(&mut self, overrides: &Overrides) -> Result<(), ExperimentError> {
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

/// The condition's name as the report and figures show it: marked when it was added after the
/// study was registered.
pub(crate) fn condition_label(condition: &Condition) -> String {
    if condition.registered {
        condition.name.clone()
    } else {
        format!("{} (added later)", condition.name)
    }
}
