//! Writing a study's outputs: every condition read back, the comparisons and diagnostics
//! computed, then the tables, the figures and `report.md` written.

use crate::error::ExperimentError;
use crate::figures::backend::register_font;
use crate::figures::figure_error;
use crate::study::config::StudyConfig;
use crate::study::diagnostics::world_diagnostics;
use crate::study::figures::{
    DIAGNOSTICS_FIGURE, DIFFERENCES_FIGURE, draw_diagnostics, draw_differences,
};
use crate::study::report;
use crate::study::results::{comparison_rows, read_condition};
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

    let text = report::render(config, &results, &rows, &diagnostics);
    let path = study_dir.join("report.md");
    write_atomically(&path, text.as_bytes())?;
    written.push(path);
    Ok(written)
}
