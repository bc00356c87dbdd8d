//! Trials and their files: one JSON file per finished trial, written atomically.
//!
//! A trial file holds the experiment name, the configuration hash, the trial's identity and
//! seeds, and the whole [`MissionOutcome`]. JSON has no NaN, yet ground truths carry NaN for
//! masked cells, so every float that may be non-finite is stored as a number when finite, `null`
//! for NaN and the strings `"inf"` / `"-inf"` for infinities. The file is written to a temporary
//! name in the same directory, synced and renamed, so a reader never sees half a trial.

use crate::error::ExperimentError;
use pmcts_sim::GridSpec;
use pmcts_sim::record::{DecisionRecord, EvaluationRecord, MissionEnd, MissionOutcome, Sample};
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Version of the trial-file layout written today, and the only one read. Format 2 added a
/// checksum; format 3 how the mission ended, the readings it dropped and the distance it drove
/// (which files of formats 1 and 2 do not hold: their trials are run again); format 4 the
/// peak-cell metrics and the early-ended trajectories of every decision.
pub const TRIAL_FORMAT: u32 = 4;

/// Version of what a trial file holds (its fields and their meaning), part of the configuration
/// hash; bump it when a field changes. Content 2 came with format 3, and with the planners
/// that keep a masked world's robot on water.
pub(crate) const TRIAL_CONTENT: u32 = 2;

/// `fnv1a64:<16 hex digits>` of the compact JSON of everything in the file but the checksum.
///
/// The check re-serialises what was parsed, so it covers the file's content, not its layout: any
/// change of a value, a key or the structure is a mismatch, whitespace is not.
fn checksum(stored: &StoredTrial) -> Result<String, serde_json::Error> {
    let bytes = serde_json::to_vec(stored)?;
    Ok(format!("fnv1a64:{:016x}", crate::manifest::fnv1a64(&bytes)))
}

/// One trial of an experiment: a planner on a seed index, with its derived seeds.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrialSpec {
    /// Position in the experiment's trial order, `seed_index * n_planners + planner_index`.
    pub trial_index: u64,
    /// Position of the planner in the configuration's planner list.
    pub planner_index: usize,
    /// The planner's label (as in `summary.csv`).
    pub planner: String,
    /// The seed index (the `seed` column of `summary.csv`).
    pub seed_index: u64,
    /// Seed of the world, shared by all planners of this seed index.
    pub world_seed: u64,
    /// Seed of the trial's own random stream.
    pub trial_seed: u64,
}

impl TrialSpec {
    /// The file stem shared by the trial's files: `<planner>-seed<index, 4 digits>`.
    #[must_use]
    pub fn file_stem(&self) -> String {
        format!("{}-seed{:04}", self.planner, self.seed_index)
    }
}

/// A finished trial as stored on disk.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRecord {
    /// The experiment's name.
    pub experiment: String,
    /// Hash of the configuration that produced the trial.
    pub config_hash: String,
    /// Which trial this is.
    pub spec: TrialSpec,
    /// What the mission produced.
    pub outcome: MissionOutcome,
}

impl TrialRecord {
    /// Serialises the record as pretty-printed JSON (deterministic: same record, same bytes).
    ///
    /// # Errors
    /// [`ExperimentError::Json`] if serialisation fails (it does not for well-formed records).
    pub fn to_json(&self, path: &Path) -> Result<Vec<u8>, ExperimentError> {
        let json_error = |source| ExperimentError::Json {
            path: path.to_path_buf(),
            source,
        };
        let mut stored = StoredTrial {
            format: TRIAL_FORMAT,
            checksum: None,
            experiment: self.experiment.clone(),
            config_hash: self.config_hash.clone(),
            spec: self.spec.clone(),
            outcome: StoredOutcome::from(&self.outcome),
        };
        stored.checksum = Some(checksum(&stored).map_err(json_error)?);
        let mut bytes = serde_json::to_vec_pretty(&stored).map_err(json_error)?;
        bytes.push(b'\n');
        Ok(bytes)
    }

    /// Parses a record written by [`TrialRecord::to_json`]; `path` names the file in errors.
    ///
    /// # Errors
    /// [`ExperimentError::Json`] for malformed (for example truncated) files,
    /// [`ExperimentError::TrialFormat`] for another layout version,
    /// [`ExperimentError::TrialChecksum`] for a file whose content does not match its checksum
    /// (altered or damaged).
    pub fn from_json(bytes: &[u8], path: &Path) -> Result<Self, ExperimentError> {
        let json_error = |source| ExperimentError::Json {
            path: path.to_path_buf(),
            source,
        };
        let mut stored: StoredTrial = serde_json::from_slice(bytes).map_err(json_error)?;
        match stored.format {
            TRIAL_FORMAT => {
                let Some(found) = stored.checksum.take() else {
                    return Err(ExperimentError::TrialChecksum {
                        path: path.to_path_buf(),
                        found: "none".to_owned(),
                        computed: checksum(&stored).map_err(json_error)?,
                    });
                };
                let computed = checksum(&stored).map_err(json_error)?;
                if found != computed {
                    return Err(ExperimentError::TrialChecksum {
                        path: path.to_path_buf(),
                        found,
                        computed,
                    });
                }
            }
            found => {
                return Err(ExperimentError::TrialFormat {
                    path: path.to_path_buf(),
                    found,
                    expected: TRIAL_FORMAT,
                });
            }
        }
        Ok(Self {
            experiment: stored.experiment,
            config_hash: stored.config_hash,
            spec: stored.spec,
            outcome: stored.outcome.into(),
        })
    }

    /// Reads and parses a trial file.
    ///
    /// # Errors
    /// [`ExperimentError::Io`] if the file cannot be read, else as [`TrialRecord::from_json`].
    pub fn read(path: &Path) -> Result<Self, ExperimentError> {
        let bytes = fs::read(path).map_err(|source| ExperimentError::io(path, source))?;
        Self::from_json(&bytes, path)
    }
}

/// The directory of trial files inside an experiment directory.
#[must_use]
pub fn trials_dir(experiment_dir: &Path) -> PathBuf {
    experiment_dir.join("trials")
}

/// The path of a trial's file inside an experiment directory.
#[must_use]
pub fn trial_path(experiment_dir: &Path, spec: &TrialSpec) -> PathBuf {
    trials_dir(experiment_dir).join(format!("{}.json", spec.file_stem()))
}

/// Every trial file (`*.json`) of an experiment directory, sorted by file name.
///
/// # Errors
/// [`ExperimentError::Io`] if the directory cannot be listed, or a file cannot be read or parsed.
pub fn read_all(experiment_dir: &Path) -> Result<Vec<TrialRecord>, ExperimentError> {
    let dir = trials_dir(experiment_dir);
    let entries = fs::read_dir(&dir).map_err(|source| ExperimentError::io(&dir, source))?;
    let mut paths = Vec::new();
    for entry in entries {
        let path = entry
            .map_err(|source| ExperimentError::io(&dir, source))?
            .path();
        if path
            .extension()
            .is_some_and(|extension| extension == "json")
        {
            paths.push(path);
        }
    }
    paths.sort();
    paths.iter().map(|path| TrialRecord::read(path)).collect()
}

/// Writes `bytes` to `path` atomically: a temporary file beside it, synced, then renamed.
///
/// The temporary name carries the process id, so two processes (shards sharing a directory)
/// never write the same temporary file.
///
/// # Errors
/// [`ExperimentError::Io`] naming the path that failed.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    fs::create_dir_all(dir).map_err(|source| ExperimentError::io(dir, source))?;
    let file_name = path
        .file_name()
        .map(|name| name.to_string_lossy().into_owned());
    let temporary = dir.join(format!(
        ".{}.{}.tmp",
        file_name.unwrap_or_default(),
        std::process::id()
    ));
    let result = (|| {
        let mut file = fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()
    })();
    if let Err(source) = result {
        // Best effort: a leftover temporary file is harmless (it is never read), so a failure to
        // remove it must not hide the original error.
        let _ = fs::remove_file(&temporary);
        return Err(ExperimentError::io(&temporary, source));
    }
    fs::rename(&temporary, path).map_err(|source| ExperimentError::io(path, source))
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredTrial {
    format: u32,
    /// `None` only while the checksum is computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    checksum: Option<String>,
    experiment: String,
    config_hash: String,
    spec: TrialSpec,
    outcome: StoredOutcome,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredOutcome {
    planner: String,
    seed: u64,
    decisions: Vec<StoredDecision>,
    // Only for a world with evaluation points, so that other trial files keep their bytes.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    evaluations: Vec<StoredEvaluation>,
    samples: Vec<[JsonFloat; 3]>,
    path: Vec<[JsonFloat; 3]>,
    grid: StoredGrid,
    ground_truth: Vec<JsonFloat>,
    final_mean: Vec<JsonFloat>,
    end: StoredEnd,
    dropped_samples: usize,
    distance: JsonFloat,
}

/// How the mission ended: `budget`, `stuck` (with where and why) or `decision_cap`.
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum StoredEnd {
    Budget,
    Stuck {
        decision: usize,
        pose: [JsonFloat; 3],
        reason: String,
    },
    DecisionCap,
}

impl From<&MissionEnd> for StoredEnd {
    fn from(end: &MissionEnd) -> Self {
        match end {
            MissionEnd::BudgetSpent => StoredEnd::Budget,
            MissionEnd::Stuck {
                decision,
                pose,
                reason,
            } => StoredEnd::Stuck {
                decision: *decision,
                pose: pose.map(JsonFloat),
                reason: reason.clone(),
            },
            MissionEnd::DecisionCap => StoredEnd::DecisionCap,
        }
    }
}

impl From<StoredEnd> for MissionEnd {
    fn from(end: StoredEnd) -> Self {
        match end {
            StoredEnd::Budget => MissionEnd::BudgetSpent,
            StoredEnd::Stuck {
                decision,
                pose,
                reason,
            } => MissionEnd::Stuck {
                decision,
                pose: pose.map(|value| value.0),
                reason,
            },
            StoredEnd::DecisionCap => MissionEnd::DecisionCap,
        }
    }
}

/// An [`EvaluationRecord`], with NaN kept as in the decision records.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredEvaluation {
    decision: usize,
    samples: usize,
    rmse: JsonFloat,
    mae: JsonFloat,
    smse: JsonFloat,
    msll: JsonFloat,
    nlpd: JsonFloat,
}

impl From<&EvaluationRecord> for StoredEvaluation {
    fn from(record: &EvaluationRecord) -> Self {
        let EvaluationRecord {
            decision,
            samples,
            rmse,
            mae,
            smse,
            msll,
            nlpd,
        } = *record;
        Self {
            decision,
            samples,
            rmse: JsonFloat(rmse),
            mae: JsonFloat(mae),
            smse: JsonFloat(smse),
            msll: JsonFloat(msll),
            nlpd: JsonFloat(nlpd),
        }
    }
}

impl From<StoredEvaluation> for EvaluationRecord {
    fn from(stored: StoredEvaluation) -> Self {
        Self {
            decision: stored.decision,
            samples: stored.samples,
            rmse: stored.rmse.0,
            mae: stored.mae.0,
            smse: stored.smse.0,
            msll: stored.msll.0,
            nlpd: stored.nlpd.0,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredGrid {
    rows: usize,
    cols: usize,
    x_min: JsonFloat,
    x_max: JsonFloat,
    y_min: JsonFloat,
    y_max: JsonFloat,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StoredDecision {
    decision: usize,
    samples: usize,
    rmse: JsonFloat,
    mae: JsonFloat,
    hotspot_rmse: JsonFloat,
    hotspot_mae: JsonFloat,
    hotspot_fraction: JsonFloat,
    // Absent from files of format 3 and before, which the format check then rejects.
    #[serde(default)]
    peak_rmse: JsonFloat,
    #[serde(default)]
    peak_mae: JsonFloat,
    #[serde(default)]
    peak_fraction: JsonFloat,
    #[serde(default)]
    early_ends: u64,
    x: JsonFloat,
    y: JsonFloat,
    theta: JsonFloat,
}

fn floats(values: &[f64]) -> Vec<JsonFloat> {
    values.iter().copied().map(JsonFloat).collect()
}

fn unwrap_floats(values: Vec<JsonFloat>) -> Vec<f64> {
    values.into_iter().map(|value| value.0).collect()
}

impl From<&MissionOutcome> for StoredOutcome {
    fn from(outcome: &MissionOutcome) -> Self {
        let MissionOutcome {
            planner,
            seed,
            decisions,
            evaluations,
            samples,
            path,
            grid,
            ground_truth,
            final_mean,
            end,
            dropped_samples,
            distance,
        } = outcome;
        Self {
            planner: planner.clone(),
            seed: *seed,
            decisions: decisions.iter().map(StoredDecision::from).collect(),
            evaluations: evaluations.iter().map(StoredEvaluation::from).collect(),
            samples: samples
                .iter()
                .map(|sample| {
                    [
                        JsonFloat(sample.x),
                        JsonFloat(sample.y),
                        JsonFloat(sample.value),
                    ]
                })
                .collect(),
            path: path.iter().map(|pose| pose.map(JsonFloat)).collect(),
            grid: StoredGrid {
                rows: grid.rows,
                cols: grid.cols,
                x_min: JsonFloat(grid.x_min),
                x_max: JsonFloat(grid.x_max),
                y_min: JsonFloat(grid.y_min),
                y_max: JsonFloat(grid.y_max),
            },
            ground_truth: floats(ground_truth),
            final_mean: floats(final_mean),
            end: StoredEnd::from(end),
            dropped_samples: *dropped_samples,
            distance: JsonFloat(*distance),
        }
    }
}

impl From<StoredOutcome> for MissionOutcome {
    fn from(stored: StoredOutcome) -> Self {
        Self {
            planner: stored.planner,
            seed: stored.seed,
            decisions: stored
                .decisions
                .into_iter()
                .map(DecisionRecord::from)
                .collect(),
            evaluations: (stored.evaluations.into_iter())
                .map(EvaluationRecord::from)
                .collect(),
            samples: stored
                .samples
                .into_iter()
                .map(|[x, y, value]| Sample {
                    x: x.0,
                    y: y.0,
                    value: value.0,
                })
                .collect(),
            path: stored
                .path
                .into_iter()
                .map(|pose| pose.map(|value| value.0))
                .collect(),
            grid: GridSpec {
                rows: stored.grid.rows,
                cols: stored.grid.cols,
                x_min: stored.grid.x_min.0,
                x_max: stored.grid.x_max.0,
                y_min: stored.grid.y_min.0,
                y_max: stored.grid.y_max.0,
            },
            ground_truth: unwrap_floats(stored.ground_truth),
            final_mean: unwrap_floats(stored.final_mean),
            end: stored.end.into(),
            dropped_samples: stored.dropped_samples,
            distance: stored.distance.0,
        }
    }
}

impl From<&DecisionRecord> for StoredDecision {
    fn from(record: &DecisionRecord) -> Self {
        let DecisionRecord {
            decision,
            samples,
            rmse,
            mae,
            hotspot_rmse,
            hotspot_mae,
            hotspot_fraction,
            peak_rmse,
            peak_mae,
            peak_fraction,
            early_ends,
            x,
            y,
            theta,
        } = *record;
        Self {
            decision,
            samples,
            rmse: JsonFloat(rmse),
            mae: JsonFloat(mae),
            hotspot_rmse: JsonFloat(hotspot_rmse),
            hotspot_mae: JsonFloat(hotspot_mae),
            hotspot_fraction: JsonFloat(hotspot_fraction),
            peak_rmse: JsonFloat(peak_rmse),
            peak_mae: JsonFloat(peak_mae),
            peak_fraction: JsonFloat(peak_fraction),
            early_ends,
            x: JsonFloat(x),
            y: JsonFloat(y),
            theta: JsonFloat(theta),
        }
    }
}

impl From<StoredDecision> for DecisionRecord {
    fn from(stored: StoredDecision) -> Self {
        Self {
            decision: stored.decision,
            samples: stored.samples,
            rmse: stored.rmse.0,
            mae: stored.mae.0,
            hotspot_rmse: stored.hotspot_rmse.0,
            hotspot_mae: stored.hotspot_mae.0,
            hotspot_fraction: stored.hotspot_fraction.0,
            peak_rmse: stored.peak_rmse.0,
            peak_mae: stored.peak_mae.0,
            peak_fraction: stored.peak_fraction.0,
            early_ends: stored.early_ends,
            x: stored.x.0,
            y: stored.y.0,
            theta: stored.theta.0,
        }
    }
}

/// A float that survives JSON: finite as a number, NaN as `null`, infinities as strings.
#[derive(Clone, Copy, Debug)]
struct JsonFloat(f64);

impl Default for JsonFloat {
    fn default() -> Self {
        JsonFloat(f64::NAN)
    }
}

impl Serialize for JsonFloat {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let value = self.0;
        if value.is_finite() {
            serializer.serialize_f64(value)
        } else if value.is_nan() {
            serializer.serialize_none()
        } else if value > 0.0 {
            serializer.serialize_str("inf")
        } else {
            serializer.serialize_str("-inf")
        }
    }
}

impl<'de> Deserialize<'de> for JsonFloat {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct FloatVisitor;
        impl Visitor<'_> for FloatVisitor {
            type Value = JsonFloat;
            fn expecting(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
                formatter.write_str("a number, null (NaN), \"inf\" or \"-inf\"")
            }
            fn visit_f64<E: de::Error>(self, value: f64) -> Result<JsonFloat, E> {
                Ok(JsonFloat(value))
            }
            #[allow(
                clippy::cast_precision_loss,
                reason = "JSON integers stand for floats here"
            )]
            fn visit_i64<E: de::Error>(self, value: i64) -> Result<JsonFloat, E> {
                Ok(JsonFloat(value as f64))
            }
            #[allow(
                clippy::cast_precision_loss,
                reason = "JSON integers stand for floats here"
            )]
            fn visit_u64<E: de::Error>(self, value: u64) -> Result<JsonFloat, E> {
                Ok(JsonFloat(value as f64))
            }
            fn visit_none<E: de::Error>(self) -> Result<JsonFloat, E> {
                Ok(JsonFloat(f64::NAN))
            }
            fn visit_unit<E: de::Error>(self) -> Result<JsonFloat, E> {
                Ok(JsonFloat(f64::NAN))
            }
            fn visit_str<E: de::Error>(self, value: &str) -> Result<JsonFloat, E> {
                match value {
                    "inf" => Ok(JsonFloat(f64::INFINITY)),
                    "-inf" => Ok(JsonFloat(f64::NEG_INFINITY)),
                    other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
                }
            }
        }
        deserializer.deserialize_any(FloatVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{synthetic_outcome, temporary_dir};

    fn spec() -> TrialSpec {
        TrialSpec {
            trial_index: 7,
            planner_index: 1,
            planner: "ucb_mcts".to_owned(),
            seed_index: 2,
            world_seed: 11,
            trial_seed: 13,
        }
    }

    #[test]
    fn records_round_trip_through_json_with_non_finite_values() {
        let mut outcome = synthetic_outcome("ucb_mcts", 2, 40, 5, 3);
        outcome.ground_truth[0] = f64::NAN;
        outcome.ground_truth[1] = f64::INFINITY;
        outcome.final_mean[2] = f64::NEG_INFINITY;
        outcome.decisions[0].hotspot_rmse = f64::NAN;
        let record = TrialRecord {
            experiment: "synthetic".to_owned(),
            config_hash: "0123456789abcdef".to_owned(),
            spec: spec(),
            outcome,
        };
        let path = Path::new("trial.json");
        let bytes = record.to_json(path).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.contains("null") && text.contains("\"inf\"") && text.contains("\"-inf\""));
        let back = TrialRecord::from_json(&bytes, path).unwrap();
        assert!(back.outcome.ground_truth[0].is_nan());
        assert_eq!(back.outcome.ground_truth[1], f64::INFINITY);
        assert_eq!(back.outcome.final_mean[2], f64::NEG_INFINITY);
        assert!(back.outcome.decisions[0].hotspot_rmse.is_nan());
        // Everything else is bit-for-bit equal, and a second serialisation gives the same bytes.
        assert!(
            back.to_json(path).unwrap() == bytes,
            "a second serialisation changed the bytes"
        );
        assert_eq!(back.spec, record.spec);
        assert_eq!(back.outcome.samples, record.outcome.samples);
        assert_eq!(back.outcome.path, record.outcome.path);
    }

    #[test]
    fn malformed_and_foreign_files_are_errors_naming_the_file() {
        let path = Path::new("results/x/trials/a.json");
        let error = TrialRecord::from_json(b"{ not json", path).unwrap_err();
        assert!(
            matches!(&error, ExperimentError::Json { path: p, .. } if p == path),
            "{error}"
        );
        assert!(error.to_string().contains("results/x/trials/a.json"));

        let record = TrialRecord {
            experiment: "synthetic".to_owned(),
            config_hash: "ab".to_owned(),
            spec: spec(),
            outcome: synthetic_outcome("ucb_mcts", 2, 20, 5, 2),
        };
        let text = String::from_utf8(record.to_json(path).unwrap()).unwrap();
        assert!(text.contains("\"checksum\": \"fnv1a64:"), "{text}");
        let format = format!("\"format\": {TRIAL_FORMAT}");
        let future = text.replacen(&format, "\"format\": 99", 1);
        let error = TrialRecord::from_json(future.as_bytes(), path).unwrap_err();
        assert!(matches!(
            error,
            ExperimentError::TrialFormat {
                found: 99,
                expected: TRIAL_FORMAT,
                ..
            }
        ));
        let extra = text.replacen(&format, &format!("{format}, \"surprise\": 0"), 1);
        assert_ne!(extra, text);
        assert!(TrialRecord::from_json(extra.as_bytes(), path).is_err());
        let bad_float = text.replacen("\"x_min\": 0.0", "\"x_min\": \"zero\"", 1);
        assert_ne!(bad_float, text);
        assert!(TrialRecord::from_json(bad_float.as_bytes(), path).is_err());
        // Truncated anywhere: an error naming the file, never a record.
        for cut in [1, text.len() / 3, text.len() / 2, text.len() - 3] {
            let error = TrialRecord::from_json(&text.as_bytes()[..cut], path).unwrap_err();
            assert!(
                error.to_string().contains("results/x/trials/a.json"),
                "{error}"
            );
        }
    }

    /// Any change of a value is caught by the checksum, whatever digit it hits; changes that
    /// keep every value (whitespace, a digit past a float's precision) are not errors.
    #[test]
    fn altered_files_fail_their_checksum() {
        let path = Path::new("results/x/trials/a.json");
        let record = TrialRecord {
            experiment: "synthetic".to_owned(),
            config_hash: "ab".to_owned(),
            spec: spec(),
            outcome: synthetic_outcome("ucb_mcts", 2, 20, 5, 2),
        };
        let bytes = record.to_json(path).unwrap();
        let mut altered_values = 0;
        for (position, &byte) in bytes.iter().enumerate() {
            if !byte.is_ascii_digit() {
                continue;
            }
            let mut altered = bytes.clone();
            altered[position] = if byte == b'9' { b'0' } else { byte + 1 };
            match TrialRecord::from_json(&altered, path) {
                // Only a digit past a float's precision, which leaves every value as it was.
                Ok(read) => assert!(read == record, "digit {position} changed a value unnoticed"),
                Err(ExperimentError::TrialChecksum { .. }) => altered_values += 1,
                // A digit of the format or the checksum itself, or one that breaks a number.
                Err(_) => {}
            }
        }
        assert!(altered_values > 100, "{altered_values}");
        let text = String::from_utf8(bytes.clone()).unwrap();
        let reflowed = text.replace(": ", ":  ").replace(",\n", " ,\n");
        assert_eq!(
            TrialRecord::from_json(reflowed.as_bytes(), path).unwrap(),
            record
        );
        // A format-2 file without its checksum is not trusted.
        let stripped: String = text
            .lines()
            .filter(|line| !line.contains("\"checksum\""))
            .collect::<Vec<_>>()
            .join("\n");
        assert!(matches!(
            TrialRecord::from_json(stripped.as_bytes(), path),
            Err(ExperimentError::TrialChecksum { found, .. }) if found == "none"
        ));
        // Earlier formats (1 and 2 without the mission's end, 3 without the peak metrics) are
        // run again.
        for old in 1..TRIAL_FORMAT {
            let legacy = stripped.replacen(
                &format!("\"format\": {TRIAL_FORMAT}"),
                &format!("\"format\": {old}"),
                1,
            );
            assert_ne!(legacy, stripped);
            assert!(matches!(
                TrialRecord::from_json(legacy.as_bytes(), path),
                Err(ExperimentError::TrialFormat { found, expected: TRIAL_FORMAT, .. })
                    if found == old
            ));
        }
    }

    #[test]
    fn atomic_write_leaves_only_the_final_file() {
        let dir = temporary_dir("atomic-write");
        let path = dir.join("nested/trial.json");
        write_atomically(&path, b"first").unwrap();
        write_atomically(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        let names: Vec<String> = fs::read_dir(dir.join("nested"))
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["trial.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn read_all_lists_trials_in_file_name_order() {
        let dir = temporary_dir("read-all");
        for (planner, seed_index) in [("b", 1_u64), ("a", 0), ("a", 1)] {
            let spec = TrialSpec {
                planner: planner.to_owned(),
                seed_index,
                ..spec()
            };
            let record = TrialRecord {
                experiment: "e".to_owned(),
                config_hash: "h".to_owned(),
                outcome: synthetic_outcome(planner, seed_index, 10, 5, 2),
                spec,
            };
            let path = trial_path(&dir, &record.spec);
            write_atomically(&path, &record.to_json(&path).unwrap()).unwrap();
        }
        fs::write(trials_dir(&dir).join("notes.txt"), "ignored").unwrap();
        let stems: Vec<String> = read_all(&dir)
            .unwrap()
            .iter()
            .map(|record| record.spec.file_stem())
            .collect();
        assert_eq!(stems, ["a-seed0000", "a-seed0001", "b-seed0001"]);
        fs::remove_dir_all(&dir).unwrap();
    }
}
