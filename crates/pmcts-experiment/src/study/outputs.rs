//! Writing a study's outputs: every condition read back, the comparisons and diagnostics
//! computed, then the tables, the figures and `report.md` written.

use crate::curves::Metric;
use crate::error::ExperimentError;
use crate::evaluation::{
    ConditionScores, EVALUATION_FIGURE, EVALUATIONS_FILE, draw_figure, read_evaluations,
    study_section,
};
use crate::figures::backend::register_font;
use crate::figures::figure_error;
use crate::study::config::StudyConfig;
use crate::study::diagnostics::world_diagnostics;
use crate::study::figures::{
    DIAGNOSTICS_FIGURE, DIFFERENCES_FIGURE, draw_diagnostics, draw_differences,
};
use crate::study::report;
use crate::study::results::{ConditionResults, comparison_rows, read_condition};
use crate::trials::write_atomically;
use std::path::{Path, PathBuf};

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

    let scores = evaluation_scores(config, study_dir, &results)?;
    if scores.iter().any(|c| !c.trials.is_empty()) {
        let figure = study_dir.join("figures").join(EVALUATION_FIGURE);
        draw_figure(&figure, &scores)?;
        written.push(figure);
    }
    let mut text = report::render(config, &results, &rows, &diagnostics);
    study_section(&mut text, &scores);
    let path = study_dir.join("report.md");
    write_atomically(&path, text.as_bytes())?;
    written.push(path);
    Ok(written)
}

/// Each condition's predictive scores (`evaluations.csv`, when its world has evaluation
/// points), the condition it is compared with (the first of the study on the same world) and
/// its final full-grid RMSE per planner and seed.
///
/// # Errors
/// [`ExperimentError::MissingResults`] for an `evaluations.csv` that cannot be read back.
fn evaluation_scores<'a>(
    config: &'a StudyConfig,
    study_dir: &Path,
    results: &[ConditionResults<'_>],
) -> Result<Vec<ConditionScores<'a>>, ExperimentError> {
    let mut scores = Vec::with_capacity(config.conditions.len());
    for (index, ((condition, experiment), result)) in
        config.conditions.iter().zip(results).enumerate()
    {
        let path = study_dir.join(&condition.name).join(EVALUATIONS_FILE);
        let mut trials = if path.exists() {
            read_evaluations(&path)?
        } else {
            Vec::new()
        };
        trials.retain(|trial| trial.seed_index < experiment.experiment.seeds);
        let first = (config.conditions.iter())
            .position(|(_, other)| other.world == experiment.world)
            .expect("the condition itself");
        let mut grid_rmse = std::collections::BTreeMap::new();
        for (planner, list) in &result.trials {
            for (trial, value) in list.iter().zip(result.finals(planner, Metric::Rmse)) {
                grid_rmse.insert((planner.clone(), trial.seed_index), value);
            }
        }
        scores.push(ConditionScores {
            name: &condition.name,
            against: (first != index).then_some(first),
            trials,
            grid_rmse,
        });
    }
    Ok(scores)
}
