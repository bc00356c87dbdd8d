//! Experiments with real missions: the checked-in experiment files parse and validate, a tiny
//! experiment gives byte-identical outputs with one and with two threads, and the real-grid
//! experiment runs on the shared data.

use crate::common;
use crate::common::{files_without_manifests, options};
use pmcts_experiment::checkpoint_path;
use pmcts_experiment::team::TeamExperimentConfig;
use pmcts_experiment::{
    ExperimentConfig, ExperimentError, MissionTrials, Overrides, SUMMARY_HEADER, StudyConfig,
    TrialProgress, TrialRunner, TrialSpec, redraw, run_experiment,
};
use pmcts_sim::{MissionOptions, MissionStatus, SimError, World, run_mission_with};
use std::fs;
use std::path::{Path, PathBuf};

fn experiments_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments")
}

/// The error that `error` reports through [`std::error::Error::source`], as a `SimError`.
fn mission_cause(error: &ExperimentError) -> &SimError {
    std::error::Error::source(error)
        .and_then(|cause| cause.downcast_ref::<Box<SimError>>())
        .unwrap_or_else(|| panic!("no SimError source in {error:?}"))
}

fn scratch(name: &str) -> PathBuf {
    common::scratch_dir("experiment_missions", name)
}

/// A tiny version of the synthetic experiment: two seeds, few samples, few iterations.
fn tiny_synthetic() -> ExperimentConfig {
    let text = fs::read_to_string(experiments_dir().join("synthetic.toml")).unwrap();
    let mut config =
        ExperimentConfig::from_toml(&text, "experiments/synthetic.toml", true).unwrap();
    config.mission.search.iterations = 40;
    config.experiment.summary_every = 10;
    config
        .apply(&Overrides {
            seeds: Some(2),
            samples: Some(24),
            ..Overrides::default()
        })
        .unwrap();
    config
}

#[test]
fn the_checked_in_experiments_parse_and_validate_with_and_without_quick() {
    let mut names = Vec::new();
    for entry in fs::read_dir(experiments_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path
            .extension()
            .is_some_and(|extension| extension == "toml")
        {
            let text = fs::read_to_string(&path).unwrap();
            let origin = path.display().to_string();
            let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
            if TeamExperimentConfig::is_team(&text) {
                // A team experiment (tests/suite/team.rs): Pareto MCTS among its planners, a
                // shorter quick run.
                let full = TeamExperimentConfig::from_toml(&text, &origin, false).unwrap();
                let quick = TeamExperimentConfig::from_toml(&text, &origin, true).unwrap();
                assert_eq!(full.experiment.name, stem, "{origin}");
                assert!(
                    quick.mission.sample_budget < full.mission.sample_budget,
                    "{origin}"
                );
                assert!(
                    full.planners.iter().any(|p| p.label() == "pareto_mcts"),
                    "{origin}"
                );
                names.push(full.experiment.name.clone());
                continue;
            }
            let configs = if StudyConfig::is_study(&text) {
                // A study: every condition is an experiment of its own (tests/suite/study.rs).
                let full = StudyConfig::from_toml(&text, &origin, false).unwrap();
                let quick = StudyConfig::from_toml(&text, &origin, true).unwrap();
                assert_eq!(
                    full.study.name,
                    path.file_stem().unwrap().to_string_lossy(),
                    "{origin}"
                );
                names.push(full.study.name.clone());
                full.conditions
                    .into_iter()
                    .zip(quick.conditions)
                    .map(|((condition, full), (_, quick))| (condition.name, full, quick))
                    .collect()
            } else {
                let full = ExperimentConfig::from_toml(&text, &origin, false).unwrap();
                let quick = ExperimentConfig::from_toml(&text, &origin, true).unwrap();
                assert_eq!(
                    full.experiment.name,
                    path.file_stem().unwrap().to_string_lossy(),
                    "{origin}"
                );
                names.push(full.experiment.name.clone());
                vec![(full.experiment.name.clone(), full, quick)]
            };
            for (name, full, quick) in configs {
                let origin = format!("{origin} ({name})");
                assert!(
                    quick.mission.sample_budget < full.mission.sample_budget,
                    "{origin}: --quick must be shorter"
                );
                // The paper's planners, in the paper's order; Pareto MCTS in every experiment
                // but a study of the model alone, which may run one planner (`sparse` runs
                // Pareto MCTS, `poam` and `poam-refits` Information MCTS, the closest to POAM's own planner).
                let labels = full.planner_labels();
                let paper = ["information_mcts", "ucb_mcts", "pareto_mcts"];
                let model_study =
                    labels.len() == 1 && ["sparse", "poam", "poam-refits"].contains(&stem.as_str());
                assert!(
                    model_study || labels.iter().any(|label| label == "pareto_mcts"),
                    "{origin}"
                );
                assert!(
                    paper
                        .iter()
                        .filter(|label| labels.iter().any(|l| l == *label))
                        .eq(labels.iter()),
                    "{origin}: {labels:?}"
                );
            }
        }
    }
    names.sort();
    assert_eq!(
        names,
        [
            "horizon",
            "large",
            "ocean",
            "ocean-worlds",
            "poam",
            "poam-refits",
            "real",
            "real-worlds",
            "sparse",
            "study",
            "study-controls",
            "study-lookahead",
            "synthetic",
            "team"
        ]
    );
}

#[test]
fn a_tiny_experiment_is_byte_identical_with_one_and_two_threads() {
    let root = scratch("jobs");
    let config = tiny_synthetic();
    let one = run_experiment(&config, &options(&root.join("one"), 1)).unwrap();
    let two = run_experiment(&config, &options(&root.join("two"), 2)).unwrap();
    assert_eq!(one.trials_run, 6);
    let one_files = files_without_manifests(&one.experiment_dir);
    let two_files = files_without_manifests(&two.experiment_dir);
    assert_eq!(
        one_files.keys().collect::<Vec<_>>(),
        two_files.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &one_files {
        assert!(
            two_files[name] == *bytes,
            "{name} differs between --jobs 1 and --jobs 2"
        );
    }
    let summary = String::from_utf8(one_files["summary.csv"].clone()).unwrap();
    assert_eq!(summary.lines().next(), Some(SUMMARY_HEADER));
    // 3 planners x 2 seeds x recorded counts 10, 20, 24.
    assert_eq!(summary.lines().count(), 1 + 3 * 2 * 3);
    for line in summary.lines().skip(1) {
        let fields: Vec<&str> = line.split(',').collect();
        let values: Vec<f64> = fields[3..]
            .iter()
            .map(|value| value.parse().unwrap())
            .collect();
        assert!(
            values
                .iter()
                .all(|value| value.is_finite() && *value >= 0.0),
            "{line}"
        );
        assert!(values[4] <= 1.0, "hotspot fraction above 1: {line}");
    }
    // Both planners of a seed face the same world: the stored ground truths agree.
    let truth = |planner: &str| {
        let record: serde_json::Value =
            serde_json::from_slice(&one_files[&format!("trials/{planner}-seed0001.json")]).unwrap();
        record["outcome"]["ground_truth"].clone()
    };
    assert_eq!(truth("information_mcts"), truth("pareto_mcts"));
    assert_ne!(truth("information_mcts"), {
        let record: serde_json::Value =
            serde_json::from_slice(&one_files["trials/information_mcts-seed0000.json"]).unwrap();
        record["outcome"]["ground_truth"].clone()
    });

    // A rerun skips everything; redrawing reproduces the same files.
    let again = run_experiment(&config, &options(&root.join("one"), 2)).unwrap();
    assert_eq!((again.trials_run, again.trials_skipped), (0, 6));
    redraw(&one.experiment_dir).unwrap();
    assert!(files_without_manifests(&one.experiment_dir) == one_files);
}

#[test]
fn an_interrupted_trial_resumes_from_its_checkpoint_with_the_same_result() {
    let root = scratch("resume");
    let mut config = tiny_synthetic();
    config.mission.checkpoint_every = 1;
    let fresh = run_experiment(&config, &options(&root.join("fresh"), 2)).unwrap();

    // Interrupt one trial after two decisions, as a killed run would leave it.
    let plan = config.plan().unwrap();
    let spec = &plan.trials()[4];
    let experiment_dir = root.join("resumed").join(&plan.name);
    let checkpoint = checkpoint_path(&experiment_dir, spec);
    fs::create_dir_all(checkpoint.parent().unwrap()).unwrap();
    let world = World::build(&config.world.validate().unwrap(), spec.world_seed).unwrap();
    let options_stop = MissionOptions {
        checkpoint: Some(&checkpoint),
        stop_after_decisions: Some(2),
        on_decision: None,
    };
    let planner = &config.planners[spec.planner_index];
    let status = run_mission_with(
        &config.mission.validate().unwrap(),
        &planner.validate().unwrap(),
        &world,
        spec.trial_seed,
        &options_stop,
    );
    assert!(
        matches!(status, Ok(MissionStatus::Stopped { decisions: 2 })),
        "{status:?}"
    );
    assert!(checkpoint.exists());

    let resumed = run_experiment(&config, &options(&root.join("resumed"), 2)).unwrap();
    assert_eq!(resumed.trials_run, 6);
    assert!(
        !checkpoint.exists(),
        "the checkpoint is removed once the trial is stored"
    );
    let expected = files_without_manifests(&fresh.experiment_dir);
    assert!(files_without_manifests(&resumed.experiment_dir) == expected);

    // The runner hands the mission that very file: a damaged checkpoint fails that trial only.
    let damaged_dir = root.join("damaged").join(&plan.name);
    let damaged = checkpoint_path(&damaged_dir, spec);
    fs::create_dir_all(damaged.parent().unwrap()).unwrap();
    fs::write(&damaged, b"not a checkpoint").unwrap();
    match run_experiment(&config, &options(&root.join("damaged"), 2)) {
        Err(ExperimentError::Trials { failures }) => {
            assert_eq!(failures.len(), 1, "{failures:?}");
            let failure = &failures[0];
            assert!(
                matches!(failure, ExperimentError::Mission { trial, .. }
                    if *trial == spec.file_stem()),
                "{failure:?}"
            );
            let message = failure.to_string();
            assert!(
                message.starts_with(&format!("trial {}: checkpoint ", spec.file_stem())),
                "{message}"
            );
            // The mission's own error is kept as the source, not flattened into the message.
            let cause = mission_cause(failure);
            assert!(
                matches!(cause, SimError::Checkpoint { path, .. } if *path == damaged),
                "{cause:?}"
            );
            assert!(message.ends_with(&cause.to_string()), "{message}");
        }
        other => panic!("expected one failed trial, got {other:?}"),
    }
    assert_eq!(fs::read_dir(damaged_dir.join("trials")).unwrap().count(), 5);
}

#[test]
fn a_trial_that_cannot_start_names_the_trial_and_keeps_the_cause() {
    let config = tiny_synthetic();
    let spec = TrialSpec {
        trial_index: 99,
        planner_index: config.planners.len(),
        planner: "absent".to_owned(),
        seed_index: 2,
        world_seed: 1,
        trial_seed: 2,
    };
    let checkpoint = scratch("absent").join("absent.bin");
    let error = MissionTrials::new(&config)
        .run_trial(&spec, &checkpoint, &TrialProgress::hidden())
        .unwrap_err();
    let ExperimentError::Mission { trial, source } = &error else {
        panic!("expected a failed mission, got {error:?}");
    };
    assert_eq!(trial, "absent-seed0002");
    assert!(
        matches!(&**source, SimError::InvalidConfig { key, reason }
            if key == "planners" && reason.contains(&format!("number {}", spec.planner_index))),
        "{source:?}"
    );
    let cause = mission_cause(&error);
    assert!(std::ptr::eq(cause, &**source));
    assert_eq!(error.to_string(), format!("trial absent-seed0002: {cause}"));
    assert!(!checkpoint.exists());
}

#[test]
fn the_real_experiment_runs_on_the_shared_grid() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let text = fs::read_to_string(experiments_dir().join("real.toml")).unwrap();
    let mut config = ExperimentConfig::from_toml(&text, "experiments/real.toml", true).unwrap();
    config.resolve_paths(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."));
    config.mission.search.iterations = 30;
    config
        .apply(&Overrides {
            seeds: Some(1),
            samples: Some(20),
            ..Overrides::default()
        })
        .unwrap();
    let expected = data.join("topobathy.npz");
    match &config.world.field {
        pmcts_sim::config::FieldConfig::Grid(grid) => {
            assert_eq!(
                fs::canonicalize(&grid.path).unwrap(),
                fs::canonicalize(&expected).unwrap()
            );
        }
        other => panic!("the real experiment must use a grid, got {other:?}"),
    }
    let root = scratch("real");
    let summary = run_experiment(&config, &options(&root, 2)).unwrap();
    assert_eq!(summary.trials_run, 3);
    // A rerun from scratch, on one thread, writes the same bytes (the manifest aside).
    let rerun_root = scratch("real-rerun");
    let rerun = run_experiment(&config, &options(&rerun_root, 1)).unwrap();
    let (first, second) = (
        files_without_manifests(&root),
        files_without_manifests(&rerun_root),
    );
    assert!(first.keys().any(|name| name.ends_with(".png")));
    assert_eq!(
        first.keys().collect::<Vec<_>>(),
        second.keys().collect::<Vec<_>>()
    );
    for (name, bytes) in &first {
        assert!(second[name] == *bytes, "{name} differs between the runs");
    }
    assert_eq!(rerun.trials_run, 3);
    let report = fs::read_to_string(summary.experiment_dir.join("report.md")).unwrap();
    assert!(report.contains("| pareto_mcts | 1 | 20 |"), "{report}");
    for figure in [
        "errors.png",
        "hotspot_fraction.png",
        "paths_pareto_mcts.png",
    ] {
        assert!(
            summary.experiment_dir.join("figures").join(figure).exists(),
            "{figure}"
        );
    }
}

/// `experiment large --quick` as CI runs it: the full-resolution SRTM grid (129,600 estimation
/// cells) with a 30 x 30 planning grid, the GP switching to the sparse model mid-mission, maps
/// and metrics at the metric points only.
#[test]
fn the_large_experiment_runs_quick_on_the_full_resolution_grid() {
    let Some(_data) = common::shared_data() else {
        return;
    };
    let text = fs::read_to_string(experiments_dir().join("large.toml")).unwrap();
    let mut config = ExperimentConfig::from_toml(&text, "experiments/large.toml", true).unwrap();
    config.resolve_paths(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."));
    assert!(config.mission.gp.is_sparse_at(config.mission.sample_budget));
    let root = scratch("large");
    let summary = run_experiment(&config, &options(&root, 2)).unwrap();
    assert_eq!(summary.trials_run, 3);
    let trials = pmcts_experiment::read_trials(&summary.experiment_dir).unwrap();
    for trial in &trials {
        let outcome = &trial.outcome;
        assert_eq!((outcome.grid.rows, outcome.grid.cols), (360, 360));
        assert_eq!(outcome.final_mean.len(), 129_600);
        assert_eq!(outcome.samples.len(), 600);
        let scored = outcome
            .decisions
            .iter()
            .filter(|d| d.rmse.is_finite())
            .count();
        assert_eq!(scored, 600 / 100, "{}: metric points", outcome.planner);
        let last = outcome.decisions.last().unwrap();
        assert!(last.rmse.is_finite() && last.rmse < 0.5);
    }
    let csv = fs::read_to_string(summary.experiment_dir.join("summary.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 * 3, "{csv}");
}

/// A field file that cannot be loaded is one error, naming the file, raised before any trial
/// runs (not one failure per trial after they started); no trial file or checkpoint is left.
#[test]
fn a_bad_field_file_fails_once_before_any_trial() {
    let root = scratch("bad-field");
    let field = root.join("bad.csv");
    fs::write(&field, "1,2,3\n4,five,6\n").unwrap();
    let mut config = tiny_synthetic();
    config
        .apply(&Overrides {
            field: Some(field.clone()),
            ..Overrides::default()
        })
        .unwrap();
    let error = run_experiment(&config, &options(&root.join("out"), 2)).unwrap_err();
    assert!(
        !matches!(
            error,
            ExperimentError::Trials { .. } | ExperimentError::Mission { .. }
        ),
        "reported per trial: {error:?}"
    );
    let message = error.to_string();
    assert!(message.contains("bad.csv"), "{message}");
    let experiment_dir = root.join("out").join(&config.experiment.name);
    let trials: Vec<_> = fs::read_dir(experiment_dir.join("trials"))
        .unwrap()
        .collect();
    assert!(trials.is_empty(), "{trials:?}");
    assert!(!experiment_dir.join("checkpoints").exists());
}
