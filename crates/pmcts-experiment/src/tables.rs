//! CSV tables: `summary.csv` (one row per planner, seed and recorded sample count), one
//! per-decision table per trial, and `all_decisions.csv` (every field of every decision record
//! of every trial, in one table: what a study reads back from its conditions).
//!
//! The metrics "at `c` samples" of a trial are those recorded after the first decision at which
//! the robot had taken at least `c` samples: a decision takes several samples at once, so this is
//! the first state of the mission with `c` samples in hand. A trial that ended before `c` samples
//! has no row for `c`. Floats are written with Rust's shortest round-trip formatting (`NaN` for an
//! undefined metric), so the same records always give the same bytes.

use crate::error::ExperimentError;
use crate::trials::TrialRecord;
use pmcts_eval::Metric;
use pmcts_sim::record::DecisionRecord;
use std::fmt::Write as _;
use std::path::Path;

/// The header of `summary.csv` (part of the public contract).
pub const SUMMARY_HEADER: &str =
    "planner,seed,samples,rmse,mae,hotspot_rmse,hotspot_mae,hotspot_fraction";

/// The header of a per-decision table.
pub const DECISIONS_HEADER: &str =
    "decision,samples,rmse,mae,hotspot_rmse,hotspot_mae,hotspot_fraction,x,y,theta";

/// The file of every decision record of every trial in an experiment directory.
pub const ALL_DECISIONS_FILE: &str = "all_decisions.csv";

/// The header of `all_decisions.csv`: the trial (`planner`, `seed` index), then every field of
/// a decision record, the eight metrics in the order of `pmcts_eval::Metric::ALL`.
pub const ALL_DECISIONS_HEADER: &str = "planner,seed,decision,samples,rmse,mae,hotspot_rmse,\
                                        hotspot_mae,hotspot_fraction,peak_rmse,peak_mae,\
                                        peak_fraction,early_ends,x,y,theta";

/// The header of `rescored.csv`: the layout of `summary.csv` with all eight metrics
/// (`pmcts_eval::Metric::ALL`, in that order).
pub const RESCORED_HEADER: &str = "planner,seed,samples,rmse,mae,hotspot_rmse,hotspot_mae,\
                                   hotspot_fraction,peak_rmse,peak_mae,peak_fraction";

/// Appends one row of a metric table (`summary.csv`, `rescored.csv`): `planner,seed,samples`,
/// then `values`, each in Rust's shortest round-trip formatting (`NaN` when undefined).
pub(crate) fn write_metric_row(
    text: &mut String,
    planner: &str,
    seed_index: u64,
    samples: usize,
    values: impl IntoIterator<Item = f64>,
) {
    let _ = write!(text, "{planner},{seed_index},{samples}");
    for value in values {
        let _ = write!(text, ",{value}");
    }
    text.push('\n');
}

/// The recorded sample counts: every multiple of `every` up to `budget`, and `budget` itself.
#[must_use]
pub fn recorded_sample_counts(every: usize, budget: usize) -> Vec<usize> {
    if every == 0 || budget == 0 {
        return if budget == 0 {
            Vec::new()
        } else {
            vec![budget]
        };
    }
    let mut counts: Vec<usize> = (1..=budget / every).map(|k| k * every).collect();
    if counts.last() != Some(&budget) {
        counts.push(budget);
    }
    counts
}

/// The decision record of the first decision with at least `samples` samples that holds
/// metrics (every decision does, unless the mission computes them at metric points only; see
/// `MissionConfig::metrics_every`), if any.
#[must_use]
pub fn record_at(decisions: &[DecisionRecord], samples: usize) -> Option<&DecisionRecord> {
    // Sample counts never decrease along a mission, so the first match is found by bisection.
    let index = decisions.partition_point(|record| record.samples < samples);
    decisions[index..]
        .iter()
        .find(|record| !record.rmse.is_nan())
}

/// `summary.csv` for `records` (already in the order the rows should appear).
#[must_use]
pub fn summary_csv(records: &[TrialRecord], sample_counts: &[usize]) -> String {
    let mut text = String::with_capacity(64 * records.len() * sample_counts.len().max(1));
    text.push_str(SUMMARY_HEADER);
    text.push('\n');
    for record in records {
        for &count in sample_counts {
            if let Some(decision) = record_at(&record.outcome.decisions, count) {
                write_metric_row(
                    &mut text,
                    &record.spec.planner,
                    record.spec.seed_index,
                    count,
                    Metric::ERRORS
                        .into_iter()
                        .chain([Metric::HotspotFraction])
                        .map(|metric| decision.metric(metric)),
                );
            }
        }
    }
    text
}

/// The per-decision table of one trial.
#[must_use]
pub fn decisions_csv(decisions: &[DecisionRecord]) -> String {
    let mut text = String::with_capacity(96 * (decisions.len() + 1));
    text.push_str(DECISIONS_HEADER);
    text.push('\n');
    for record in decisions {
        let _ = writeln!(
            text,
            "{},{},{},{},{},{},{},{},{},{}",
            record.decision,
            record.samples,
            record.rmse,
            record.mae,
            record.hotspot_rmse,
            record.hotspot_mae,
            record.hotspot_fraction,
            record.x,
            record.y,
            record.theta,
        );
    }
    text
}

/// `all_decisions.csv` for `records` (already in the order the trials should appear): one row
/// per decision record, every field, floats in Rust's shortest round-trip formatting, so that
/// [`read_all_decisions`] gives back the records bit for bit.
#[must_use]
pub fn all_decisions_csv(records: &[TrialRecord]) -> String {
    let rows: usize = records.iter().map(|r| r.outcome.decisions.len()).sum();
    let mut text = String::with_capacity(200 * (rows + 1));
    text.push_str(ALL_DECISIONS_HEADER);
    text.push('\n');
    for record in records {
        for d in &record.outcome.decisions {
            let _ = writeln!(
                text,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                record.spec.planner,
                record.spec.seed_index,
                d.decision,
                d.samples,
                d.rmse,
                d.mae,
                d.hotspot_rmse,
                d.hotspot_mae,
                d.hotspot_fraction,
                d.peak_rmse,
                d.peak_mae,
                d.peak_fraction,
                d.early_ends,
                d.x,
                d.y,
                d.theta,
            );
        }
    }
    text
}

/// One trial's decision records, as `all_decisions.csv` holds them.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialDecisions {
    /// The planner's label.
    pub planner: String,
    /// The seed index.
    pub seed_index: u64,
    /// The decision records, in order.
    pub decisions: Vec<DecisionRecord>,
}

/// Reads an `all_decisions.csv` written by [`all_decisions_csv`]: one entry per trial, in file
/// order (a trial's rows are consecutive).
///
/// # Errors
/// [`ExperimentError::MissingResults`] naming the file when it cannot be read, has another
/// header, a malformed row, or a trial whose rows are not consecutive.
pub fn read_all_decisions(path: &Path) -> Result<Vec<TrialDecisions>, ExperimentError> {
    Ok(
        read_trial_rows(path, ALL_DECISIONS_HEADER, parse_decision_row)?
            .into_iter()
            .map(|(planner, seed_index, decisions)| TrialDecisions {
                planner,
                seed_index,
                decisions,
            })
            .collect(),
    )
}

/// The rows of a per-trial table at `path` (`header`, then rows that `parse` reads into the
/// planner, the seed index and a record), grouped by trial in file order: `(planner, seed
/// index, records)`.
///
/// # Errors
/// [`ExperimentError::MissingResults`] naming the file when it cannot be read, has another
/// header, a malformed row, or a trial whose rows are not consecutive.
pub(crate) fn read_trial_rows<R>(
    path: &Path,
    header: &str,
    parse: impl Fn(&str) -> Option<(&str, u64, R)>,
) -> Result<Vec<(String, u64, Vec<R>)>, ExperimentError> {
    let missing = |message: String| ExperimentError::MissingResults {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path)
        .map_err(|error| missing(format!("cannot be read ({error})")))?;
    let mut lines = text.lines();
    if lines.next() != Some(header) {
        return Err(missing(format!(
            "does not start with the header `{header}`"
        )));
    }
    let mut trials: Vec<(String, u64, Vec<R>)> = Vec::new();
    for (index, line) in lines.enumerate() {
        let (planner, seed_index, record) = parse(line)
            .ok_or_else(|| missing(format!("line {} is malformed: {line}", index + 2)))?;
        match trials.last_mut() {
            Some(last) if last.0 == planner && last.1 == seed_index => last.2.push(record),
            _ => {
                if trials.iter().any(|t| t.0 == planner && t.1 == seed_index) {
                    return Err(missing(format!(
                        "line {}: the rows of trial {planner} seed {seed_index} are not \
                         consecutive",
                        index + 2
                    )));
                }
                trials.push((planner.to_owned(), seed_index, vec![record]));
            }
        }
    }
    Ok(trials)
}

/// One row of `all_decisions.csv`: the planner, the seed index and the record.
fn parse_decision_row(line: &str) -> Option<(&str, u64, DecisionRecord)> {
    let fields: Vec<&str> = line.split(',').collect();
    if fields.len() != 16 {
        return None;
    }
    let float = |i: usize| fields[i].parse::<f64>().ok();
    let record = DecisionRecord {
        decision: fields[2].parse().ok()?,
        samples: fields[3].parse().ok()?,
        rmse: float(4)?,
        mae: float(5)?,
        hotspot_rmse: float(6)?,
        hotspot_mae: float(7)?,
        hotspot_fraction: float(8)?,
        peak_rmse: float(9)?,
        peak_mae: float(10)?,
        peak_fraction: float(11)?,
        early_ends: fields[12].parse().ok()?,
        x: float(13)?,
        y: float(14)?,
        theta: float(15)?,
    };
    Some((fields[0], fields[1].parse().ok()?, record))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{decision, synthetic_outcome};
    use crate::trials::TrialSpec;

    #[test]
    fn recorded_counts_end_at_the_budget() {
        let table: [(usize, usize, &[usize]); 5] = [
            (100, 300, &[100, 200, 300]),
            (100, 250, &[100, 200, 250]),
            (100, 50, &[50]),
            (0, 40, &[40]),
            (10, 0, &[]),
        ];
        for (every, budget, expected) in table {
            assert_eq!(
                recorded_sample_counts(every, budget),
                expected,
                "every {every}, budget {budget}"
            );
        }
    }

    #[test]
    fn record_at_picks_the_first_decision_reaching_the_count() {
        let decisions: Vec<DecisionRecord> = [4, 9, 9, 15, 20]
            .iter()
            .enumerate()
            .map(|(i, &s)| decision(i, s, i as f64))
            .collect();
        let table = [
            (0, Some(0)),
            (4, Some(0)),
            (5, Some(1)),
            (9, Some(1)),
            (10, Some(3)),
            (20, Some(4)),
            (21, None),
        ];
        for (samples, expected) in table {
            assert_eq!(
                record_at(&decisions, samples).map(|r| r.decision),
                expected,
                "at {samples}"
            );
        }
        // A decision between metric points (NaN metrics) is passed over.
        let mut sparse = decisions.clone();
        sparse[3].rmse = f64::NAN;
        assert_eq!(record_at(&sparse, 10).map(|r| r.decision), Some(4));
        sparse[4].rmse = f64::NAN;
        assert_eq!(record_at(&sparse, 10).map(|r| r.decision), None);
    }

    #[test]
    fn summary_has_the_contract_header_and_one_row_per_reached_count() {
        let outcome = synthetic_outcome("pareto_mcts", 3, 30, 7, 2);
        let record = TrialRecord {
            experiment: "e".to_owned(),
            config_hash: "h".to_owned(),
            spec: TrialSpec {
                trial_index: 0,
                planner_index: 0,
                planner: "pareto_mcts".to_owned(),
                seed_index: 3,
                world_seed: 1,
                trial_seed: 2,
            },
            outcome,
        };
        let text = summary_csv(std::slice::from_ref(&record), &[10, 20, 30, 40]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "planner,seed,samples,rmse,mae,hotspot_rmse,hotspot_mae,hotspot_fraction"
        );
        // The synthetic mission ends with 35 samples (5 decisions of 7): no row for 40.
        assert_eq!(lines.len(), 4);
        let fields: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(&fields[..3], ["pareto_mcts", "3", "20"]);
        let expected = record_at(&record.outcome.decisions, 20).unwrap();
        assert_eq!(expected.samples, 21);
        assert_eq!(fields[3].parse::<f64>().unwrap(), expected.rmse);
        assert_eq!(fields[7].parse::<f64>().unwrap(), expected.hotspot_fraction);
    }

    #[test]
    fn the_rescored_header_names_every_metric_in_order() {
        let names: Vec<&str> = Metric::ALL.iter().map(|metric| metric.name()).collect();
        assert_eq!(
            RESCORED_HEADER,
            format!("planner,seed,samples,{}", names.join(","))
        );
    }

    #[test]
    fn decisions_table_round_trips_values_and_nan() {
        let mut decisions = vec![decision(0, 5, 0.125), decision(1, 10, 1.0 / 3.0)];
        decisions[1].hotspot_mae = f64::NAN;
        let text = decisions_csv(&decisions);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], DECISIONS_HEADER);
        let second: Vec<&str> = lines[2].split(',').collect();
        assert_eq!(second.len(), 10);
        assert_eq!(second[3].parse::<f64>().unwrap(), decisions[1].mae);
        assert_eq!(second[5], "NaN");
    }

    fn record(planner: &str, seed_index: u64, decisions: Vec<DecisionRecord>) -> TrialRecord {
        let mut outcome = synthetic_outcome(planner, seed_index, 30, 7, 2);
        outcome.decisions = decisions;
        TrialRecord {
            experiment: "e".to_owned(),
            config_hash: "h".to_owned(),
            spec: TrialSpec {
                trial_index: 0,
                planner_index: 0,
                planner: planner.to_owned(),
                seed_index,
                world_seed: 1,
                trial_seed: 2,
            },
            outcome,
        }
    }

    #[test]
    fn all_decisions_read_back_bit_for_bit() {
        let mut first = vec![decision(0, 5, 0.125), decision(1, 10, 1.0 / 3.0)];
        first[1].hotspot_mae = f64::NAN;
        first[1].peak_rmse = 0.1 + 0.2;
        first[1].early_ends = 17;
        first[0].theta = -std::f64::consts::FRAC_PI_3;
        let second = vec![decision(0, 7, 2.0f64.sqrt())];
        let records = [
            record("pareto_mcts", 4, first),
            record("ucb_mcts", 0, second),
        ];
        let dir = std::env::temp_dir().join(format!("pmcts-all-decisions-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(ALL_DECISIONS_FILE);
        std::fs::write(&path, all_decisions_csv(&records)).unwrap();
        let read = read_all_decisions(&path).unwrap();
        assert_eq!(read.len(), 2);
        for (trial, record) in read.iter().zip(&records) {
            assert_eq!(trial.planner, record.spec.planner);
            assert_eq!(trial.seed_index, record.spec.seed_index);
            assert_eq!(trial.decisions.len(), record.outcome.decisions.len());
            for (a, b) in trial.decisions.iter().zip(&record.outcome.decisions) {
                // Bit for bit, NaN included (NaN != NaN under PartialEq).
                for metric in Metric::ALL {
                    assert_eq!(a.metric(metric).to_bits(), b.metric(metric).to_bits());
                }
                assert_eq!(
                    (a.decision, a.samples, a.early_ends),
                    (b.decision, b.samples, b.early_ends)
                );
                assert_eq!(
                    [a.x, a.y, a.theta].map(f64::to_bits),
                    [b.x, b.y, b.theta].map(f64::to_bits)
                );
            }
        }
        // A header, a row or an order it does not know is an error naming the file.
        let text = all_decisions_csv(&records);
        let lines: Vec<&str> = text.lines().collect();
        let broken = [
            text.replacen("planner,seed", "planner,seed_index", 1),
            format!("{}\n{},extra\n", lines[0], lines[1]),
            format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[3], lines[2]),
        ];
        for text in broken {
            std::fs::write(&path, &text).unwrap();
            let error = read_all_decisions(&path).unwrap_err().to_string();
            assert!(error.contains(ALL_DECISIONS_FILE), "{error}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
