//! Re-scoring under common hyperparameters, end to end: an experiment with `rescore = true`
//! writes `rescored.csv` and `common_hyperparameters.csv`, the same bytes on every run, and
//! with hyperparameters that no mission changed the re-scored maps are the missions' own.

use crate::common::{options, scratch_dir};
use pmcts_eval::Metric;
use pmcts_experiment::rescore::{COMMON_HYPERPARAMETERS_FILE, RESCORED_FILE, read_points};
use pmcts_experiment::{ExperimentConfig, Overrides, RESCORED_HEADER, read_trials, run_experiment};
use std::fs;
use std::path::Path;

/// The synthetic experiment with two seeds of 24-sample missions, re-scored.
fn tiny() -> ExperimentConfig {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments/synthetic.toml");
    let text = fs::read_to_string(path).unwrap();
    let mut config = ExperimentConfig::from_toml(&text, "synthetic.toml", true).unwrap();
    config.mission.search.iterations = 30;
    config.experiment.summary_every = 10;
    config.experiment.rescore = true;
    config
        .apply(&Overrides {
            seeds: Some(2),
            samples: Some(24),
            ..Overrides::default()
        })
        .unwrap();
    config
}

/// No mission refits (`refit_every = 0`) and the common fit's search, of no iterations, fails:
/// every map is re-scored with the initial hyperparameters, which are every mission's own, so
/// the re-scored metrics are the recorded ones; and the failure is in the table and the report.
#[test]
fn without_refits_the_rescored_maps_are_the_missions_own_and_the_failure_shows() {
    let mut config = tiny();
    config.mission.gp.refit_every = 0;
    config.mission.gp.refit_max_iterations = 0;
    let out = scratch_dir("rescore", "own");
    let summary = run_experiment(&config, &options(&out, 2)).unwrap();
    let dir = out.join(&config.experiment.name);
    for name in [RESCORED_FILE, COMMON_HYPERPARAMETERS_FILE] {
        assert!(
            summary.outputs.contains(&dir.join(name)),
            "{name} not listed"
        );
    }
    let fits = fs::read_to_string(dir.join(COMMON_HYPERPARAMETERS_FILE)).unwrap();
    let gp = &config.mission.gp;
    let initial = format!(
        "{},{},{}",
        gp.signal_variance, gp.length_scale, gp.noise_variance
    );
    assert_eq!(fits.lines().count(), 1 + 2, "{fits}");
    for (seed, line) in fits.lines().skip(1).enumerate() {
        assert!(
            line.starts_with(&format!(
                "{seed},{initial},\"the hyperparameter search failed"
            )),
            "{line}"
        );
    }
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("## Under common hyperparameters"),
        "{report}"
    );
    assert!(
        report.contains("**failed, initial values used**"),
        "{report}"
    );

    let points = read_points(&dir.join(RESCORED_FILE)).unwrap();
    let mut compared = 0;
    for trial in read_trials(&dir).unwrap() {
        let own: Vec<_> = trial
            .outcome
            .decisions
            .iter()
            .filter(|record| record.rmse.is_finite())
            .collect();
        let rescored: Vec<_> = points
            .iter()
            .filter(|p| p.planner == trial.spec.planner && p.seed_index == trial.spec.seed_index)
            .collect();
        assert_eq!(rescored.len(), own.len(), "{}", trial.spec.file_stem());
        for (point, record) in rescored.iter().zip(own) {
            assert_eq!(point.samples, record.samples);
            for metric in Metric::ALL {
                let (found, expected) = (point.metrics.get(metric), record.metric(metric));
                assert!(
                    (found - expected).abs() <= 1e-9 * expected.abs().max(1e-3),
                    "{} {metric} at {}: {found} against {expected}",
                    trial.spec.file_stem(),
                    point.samples
                );
                compared += 1;
            }
        }
    }
    assert!(compared >= 2 * 3 * 8, "{compared}");
}

#[test]
fn rescored_tables_are_the_same_bytes_on_every_run() {
    let config = tiny();
    let read = |jobs: usize| {
        let out = scratch_dir("rescore", &format!("bytes-{jobs}"));
        run_experiment(&config, &options(&out, jobs)).unwrap();
        let dir = out.join(&config.experiment.name);
        (
            fs::read(dir.join(RESCORED_FILE)).unwrap(),
            fs::read(dir.join(COMMON_HYPERPARAMETERS_FILE)).unwrap(),
        )
    };
    let (rescored, fits) = read(1);
    assert_eq!(read(3), (rescored.clone(), fits.clone()));
    let rescored = String::from_utf8(rescored).unwrap();
    assert!(rescored.starts_with(&format!("{RESCORED_HEADER}\n")));
    assert!(rescored.lines().count() > 1 + 6);
    let fits = String::from_utf8(fits).unwrap();
    assert!(
        fits.lines().skip(1).all(|line| line.ends_with(",ok")),
        "{fits}"
    );
}

#[test]
fn an_experiment_that_does_not_ask_is_not_rescored() {
    let mut config = tiny();
    config.experiment.rescore = false;
    let out = scratch_dir("rescore", "off");
    run_experiment(&config, &options(&out, 2)).unwrap();
    let dir = out.join(&config.experiment.name);
    assert!(dir.join("summary.csv").is_file());
    assert!(!dir.join(RESCORED_FILE).exists());
    assert!(!dir.join(COMMON_HYPERPARAMETERS_FILE).exists());
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(!report.contains("common hyperparameters"));
}
