//! Figures as PNG: per planner the path over the ground truth and the samples over the final
//! estimate (the paper's Fig. 6 and 9), the error curves with a 95% band across seeds (Fig. 7 and
//! 10), and the hotspot-sample fraction (Fig. 11).
//!
//! Fields are drawn cell by cell on the estimation grid with a blue (low) to red (high) colour
//! scale fixed by the ground truth's range, so that truth and estimate are comparable; cells
//! masked in the ground truth are grey in both panels. Coordinates are shown in kilometres.
//!
//! This module names the figure files and draws them all ([`draw_all`]); [`backend`] renders
//! every figure (these and the study's) to PNG with an embedded font, and says how; [`colours`]
//! holds the planners' line colours and the field's colour scale; [`paths`] draws a planner's
//! path-and-estimate figure and [`curves`] the error and hotspot-fraction curves.

pub(crate) mod backend;
pub(crate) mod colours;
pub(crate) mod curves;
pub(crate) mod paths;

use crate::curves::Metric;
use crate::error::ExperimentError;
use crate::trials::TrialRecord;
use backend::register_font;
use colours::planner_colour;
use curves::draw_curves;
use paths::draw_paths;
use pmcts_sim::record::DecisionRecord;
use std::error::Error;
use std::path::{Path, PathBuf};

pub use colours::field_colour;

/// File name of the error-curve figure.
pub const ERRORS_FIGURE: &str = "errors.png";
/// File name of the hotspot-fraction figure.
pub const HOTSPOT_FIGURE: &str = "hotspot_fraction.png";

/// File name of a planner's path-and-estimate figure.
#[must_use]
pub fn paths_figure(planner: &str) -> String {
    format!("paths_{planner}.png")
}

/// The figure error naming the PNG at `path` that `error` kept from being drawn.
pub(crate) fn figure_error(path: &Path, error: &dyn Error) -> ExperimentError {
    ExperimentError::Figure {
        path: path.to_path_buf(),
        message: error.to_string(),
    }
}

/// Draws every figure into `dir` and returns the files written, in order.
///
/// `planners` gives the planner order; `figure_seed` chooses the trial drawn in the path
/// figures (the lowest seed index present when `figure_seed` has no trial).
///
/// # Errors
/// [`ExperimentError::Figure`] naming the PNG that could not be drawn (e.g. a full disk).
pub fn draw_all(
    dir: &Path,
    planners: &[String],
    records: &[TrialRecord],
    figure_seed: u64,
) -> Result<Vec<PathBuf>, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(|source| ExperimentError::io(dir, source))?;
    register_font()?;
    let mut written = Vec::new();
    for (planner_index, planner) in planners.iter().enumerate() {
        let mut own: Vec<&TrialRecord> = records
            .iter()
            .filter(|record| &record.spec.planner == planner)
            .collect();
        own.sort_by_key(|record| record.spec.seed_index);
        let chosen = own
            .iter()
            .find(|record| record.spec.seed_index == figure_seed)
            .or_else(|| own.first());
        if let Some(record) = chosen {
            let path = dir.join(paths_figure(planner));
            draw_paths(
                &path,
                &record.outcome,
                planner_colour(planner_index),
                record.spec.seed_index,
            )
            .map_err(|error| figure_error(&path, error.as_ref()))?;
            written.push(path);
        }
    }
    let grouped = group_by_planner(planners, records);
    let path = dir.join(ERRORS_FIGURE);
    draw_curves(&path, &grouped, &Metric::ERRORS, (1200, 860))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    let path = dir.join(HOTSPOT_FIGURE);
    draw_curves(&path, &grouped, &[Metric::HotspotFraction], (900, 460))
        .map_err(|error| figure_error(&path, error.as_ref()))?;
    written.push(path);
    Ok(written)
}

/// The decision lists of each planner's trials, in seed order.
fn group_by_planner<'a>(
    planners: &'a [String],
    records: &'a [TrialRecord],
) -> Vec<(&'a str, Vec<&'a [DecisionRecord]>)> {
    planners
        .iter()
        .map(|planner| {
            let mut own: Vec<&TrialRecord> = records
                .iter()
                .filter(|record| &record.spec.planner == planner)
                .collect();
            own.sort_by_key(|record| record.spec.seed_index);
            (
                planner.as_str(),
                own.iter()
                    .map(|record| record.outcome.decisions.as_slice())
                    .collect(),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{synthetic_outcome, temporary_dir};
    use crate::trials::TrialSpec;

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(
            &bytes[..8],
            b"\x89PNG\r\n\x1a\n",
            "{} is not a PNG",
            path.display()
        );
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        (width, height)
    }

    #[test]
    fn every_figure_is_drawn_as_a_png_of_the_declared_size() {
        let dir = temporary_dir("figures");
        let planners = vec!["information_mcts".to_owned(), "pareto_mcts".to_owned()];
        let mut records = Vec::new();
        for (planner_index, planner) in planners.iter().enumerate() {
            for seed_index in 0..3 {
                let mut outcome = synthetic_outcome(planner, seed_index, 60, 6, 6);
                outcome.ground_truth[0] = f64::NAN;
                records.push(TrialRecord {
                    experiment: "e".to_owned(),
                    config_hash: "h".to_owned(),
                    spec: TrialSpec {
                        trial_index: seed_index * 2 + planner_index as u64,
                        planner_index,
                        planner: planner.clone(),
                        seed_index,
                        world_seed: 0,
                        trial_seed: 0,
                    },
                    outcome,
                });
            }
        }
        let written = draw_all(&dir, &planners, &records, 1).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|path| path.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "paths_information_mcts.png",
                "paths_pareto_mcts.png",
                "errors.png",
                "hotspot_fraction.png"
            ]
        );
        assert_eq!(png_size(&written[0]), (1200, 560));
        assert_eq!(png_size(&written[2]), (1200, 860));
        assert_eq!(png_size(&written[3]), (900, 460));
        // Drawing is deterministic: the same records give the same bytes.
        let first: Vec<Vec<u8>> = written
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        let again = draw_all(&dir, &planners, &records, 1).unwrap();
        let second: Vec<Vec<u8>> = again
            .iter()
            .map(|path| std::fs::read(path).unwrap())
            .collect();
        assert!(
            first == second,
            "figures differ between two draws of the same records"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
