//! The experiment runner on a deterministic stand-in mission: byte-identical outputs at any
//! thread count, reruns that skip finished trials, configuration mismatches, shards and merging,
//! failures that keep finished trials, and redrawing from stored trials.

use crate::common;
use crate::common::{files_without_manifests, options};
use pmcts_experiment::{
    ExperimentError, ExperimentPlan, SUMMARY_HEADER, Shard, TrialProgress, TrialRecord,
    TrialRunner, TrialSpec, merge, redraw, run_plan,
};
use pmcts_sim::GridSpec;
use pmcts_sim::SimError;
use pmcts_sim::record::{DecisionRecord, MissionOutcome, Sample};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};
use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A stand-in mission: a random walk whose samples, errors and field are drawn from the trial's
/// seeds, so every output is a deterministic function of the trial specification.
struct WalkRunner {
    budget: usize,
    fail_planner: Option<String>,
    checkpoints: Mutex<Vec<PathBuf>>,
}

impl WalkRunner {
    fn new(budget: usize) -> Self {
        Self {
            budget,
            fail_planner: None,
            checkpoints: Mutex::new(Vec::new()),
        }
    }
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1_u64 << 53) as f64
}

impl TrialRunner for WalkRunner {
    fn run_trial(
        &self,
        spec: &TrialSpec,
        checkpoint: &Path,
        progress: &TrialProgress,
    ) -> Result<MissionOutcome, ExperimentError> {
        self.checkpoints
            .lock()
            .unwrap()
            .push(checkpoint.to_path_buf());
        if self.fail_planner.as_deref() == Some(spec.planner.as_str()) && spec.seed_index == 1 {
            return Err(ExperimentError::Mission {
                trial: spec.file_stem(),
                source: Box::new(SimError::InvalidConfig {
                    key: "stand-in".to_owned(),
                    reason: "failure".to_owned(),
                }),
            });
        }
        // A checkpoint the mission would write while running; the runner removes it afterwards.
        fs::write(checkpoint, b"state").unwrap();
        let mut world = ChaCha8Rng::seed_from_u64(spec.world_seed);
        let mut rng = ChaCha8Rng::seed_from_u64(spec.trial_seed);
        let (rows, cols, extent) = (8, 8, 10_000.0);
        let ground_truth: Vec<f64> = (0..rows * cols).map(|_| uniform(&mut world)).collect();
        let final_mean: Vec<f64> = ground_truth
            .iter()
            .map(|v| v + 0.2 * (uniform(&mut rng) - 0.5))
            .collect();
        let (mut x, mut y, mut theta) = (1_000.0, 1_000.0, 0.7);
        let mut path = vec![[x, y, theta]];
        let mut samples = Vec::new();
        let mut decisions = Vec::new();
        while samples.len() < self.budget {
            let per_decision = 3 + (rng.next_u64() % 5) as usize;
            theta += uniform(&mut rng) - 0.5;
            for _ in 0..per_decision.min(self.budget - samples.len()) {
                x = (x + 200.0 * theta.cos()).clamp(0.0, extent);
                y = (y + 200.0 * theta.sin()).clamp(0.0, extent);
                path.push([x, y, theta]);
                samples.push(Sample {
                    x,
                    y,
                    value: uniform(&mut rng),
                });
            }
            progress.set_samples(samples.len());
            let error = 1.0 / (1.0 + 0.05 * samples.len() as f64) + 0.02 * uniform(&mut rng);
            decisions.push(DecisionRecord {
                decision: decisions.len(),
                samples: samples.len(),
                rmse: error,
                mae: 0.7 * error,
                hotspot_rmse: 1.2 * error,
                hotspot_mae: 0.9 * error,
                hotspot_fraction: 0.3 + 0.1 * spec.planner_index as f64 + 0.05 * uniform(&mut rng),
                peak_rmse: 1.5 * error,
                peak_mae: 1.1 * error,
                peak_fraction: 0.1 + 0.1 * spec.planner_index as f64 + 0.05 * uniform(&mut rng),
                early_ends: decisions.len() as u64 % 4,
                x,
                y,
                theta,
            });
        }
        let grid = GridSpec {
            rows,
            cols,
            x_min: 0.0,
            x_max: extent,
            y_min: 0.0,
            y_max: extent,
        };
        Ok(MissionOutcome {
            planner: spec.planner.clone(),
            seed: spec.trial_seed,
            decisions,
            evaluations: Vec::new(),
            samples,
            path,
            grid,
            ground_truth,
            final_mean,
            end: pmcts_sim::record::MissionEnd::BudgetSpent,
            dropped_samples: 0,
            distance: 0.0,
        })
    }
}

fn plan(seeds: u64) -> ExperimentPlan {
    ExperimentPlan {
        name: "walk".to_owned(),
        description: "A stand-in mission.".to_owned(),
        config_hash: "00000000000000aa".to_owned(),
        config: serde_json::json!({ "experiment": { "base_seed": 5, "description": "A stand-in mission." } }),
        planners: vec![
            "information_mcts".to_owned(),
            "ucb_mcts".to_owned(),
            "pareto_mcts".to_owned(),
        ],
        seeds,
        base_seed: 5,
        summary_samples: vec![20, 40, 60],
        figure_seed: 0,
        sample_budget: 60,
    }
}

fn scratch(name: &str) -> PathBuf {
    common::scratch_dir("experiment_runner", name)
}

fn assert_same_files(left: &BTreeMap<String, Vec<u8>>, right: &BTreeMap<String, Vec<u8>>) {
    let left_names: BTreeSet<&String> = left.keys().collect();
    let right_names: BTreeSet<&String> = right.keys().collect();
    assert_eq!(left_names, right_names);
    for (name, bytes) in left {
        assert!(right[name] == *bytes, "{name} differs");
    }
}

#[test]
fn outputs_are_byte_identical_at_any_thread_count() {
    let root = scratch("jobs");
    let plan = plan(4);
    let one = run_plan(&plan, &WalkRunner::new(60), &options(&root.join("one"), 1)).unwrap();
    let two = run_plan(&plan, &WalkRunner::new(60), &options(&root.join("two"), 2)).unwrap();
    assert_eq!((one.trials_run, one.trials_skipped), (12, 0));
    let one_files = files_without_manifests(&one.experiment_dir);
    assert_same_files(&one_files, &files_without_manifests(&two.experiment_dir));

    // The expected files, and nothing left behind (no temporary files, no checkpoints).
    let names: Vec<&str> = one_files.keys().map(String::as_str).collect();
    assert_eq!(
        names
            .iter()
            .filter(|name| name.starts_with("trials/"))
            .count(),
        12
    );
    assert_eq!(
        names
            .iter()
            .filter(|name| name.starts_with("decisions/"))
            .count(),
        12
    );
    for expected in [
        "summary.csv",
        "report.md",
        "figures/errors.png",
        "figures/hotspot_fraction.png",
        "figures/paths_information_mcts.png",
        "figures/paths_ucb_mcts.png",
        "figures/paths_pareto_mcts.png",
        "trials/pareto_mcts-seed0003.json",
        "decisions/ucb_mcts-seed0000.csv",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    assert!(
        !names.iter().any(|name| name.ends_with(".tmp")
            || name.starts_with("checkpoints/") && name.ends_with(".bin"))
    );

    assert!(
        !one.experiment_dir.join("checkpoints").exists(),
        "an empty checkpoint directory was left"
    );

    // summary.csv: the contract header, one row per planner, seed and recorded count, in order.
    let summary = String::from_utf8(one_files["summary.csv"].clone()).unwrap();
    let mut lines = summary.lines();
    assert_eq!(lines.next(), Some(SUMMARY_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|line| line.split(',').collect()).collect();
    assert_eq!(rows.len(), 3 * 4 * 3);
    assert_eq!(&rows[0][..3], ["information_mcts", "0", "20"]);
    assert_eq!(&rows[35][..3], ["pareto_mcts", "3", "60"]);
    assert!(
        rows.iter()
            .all(|row| row.len() == 8 && row[3..].iter().all(|value| value.parse::<f64>().is_ok()))
    );

    // The manifest records the run.
    let manifest: serde_json::Value =
        serde_json::from_slice(&fs::read(one.experiment_dir.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["config_hash"], "00000000000000aa");
    assert_eq!(manifest["jobs"], 1);
    assert_eq!(manifest["seeds"], serde_json::json!([0, 1, 2, 3]));
    assert_eq!(manifest["crate_version"], env!("CARGO_PKG_VERSION"));
    assert!(
        manifest["git_revision"].is_string() && manifest["host"]["cpus"].as_u64().unwrap() >= 1
    );
    assert!(manifest["wall_time_seconds"].as_f64().unwrap() >= 0.0);
    assert!(manifest["started_at"].as_str().unwrap().ends_with('Z'));
}

#[test]
fn a_rerun_skips_finished_trials_and_more_seeds_only_run_the_new_ones() {
    let root = scratch("rerun");
    let runner = WalkRunner::new(60);
    let first = run_plan(&plan(2), &runner, &options(&root, 2)).unwrap();
    let before = files_without_manifests(&first.experiment_dir);
    let again = run_plan(&plan(2), &runner, &options(&root, 2)).unwrap();
    assert_eq!((again.trials_run, again.trials_skipped), (0, 6));
    assert_same_files(&before, &files_without_manifests(&again.experiment_dir));
    // Checkpoints live in the experiment directory, one per trial, and are removed when done.
    let checkpoints = runner.checkpoints.lock().unwrap().clone();
    assert_eq!(checkpoints.len(), 6);
    assert!(
        checkpoints
            .iter()
            .all(|path| path.starts_with(&first.experiment_dir) && !path.exists())
    );

    let more = run_plan(&plan(3), &runner, &options(&root, 2)).unwrap();
    assert_eq!((more.trials_run, more.trials_skipped), (3, 6));
    let fresh = run_plan(
        &plan(3),
        &WalkRunner::new(60),
        &options(&root.join("fresh"), 1),
    )
    .unwrap();
    assert_same_files(
        &files_without_manifests(&more.experiment_dir),
        &files_without_manifests(&fresh.experiment_dir),
    );
}

#[test]
fn stored_trials_of_another_configuration_are_an_error_and_stay_untouched() {
    let root = scratch("mismatch");
    let first = run_plan(&plan(1), &WalkRunner::new(60), &options(&root, 1)).unwrap();
    let before = files_without_manifests(&first.experiment_dir);
    let mut changed = plan(1);
    changed.config_hash = "00000000000000bb".to_owned();
    let error = run_plan(&changed, &WalkRunner::new(60), &options(&root, 1)).unwrap_err();
    match &error {
        ExperimentError::ConfigMismatch {
            stored,
            expected,
            path,
        } => {
            assert_eq!(
                (stored.as_str(), expected.as_str()),
                ("00000000000000aa", "00000000000000bb")
            );
            assert!(
                path.ends_with("trials/information_mcts-seed0000.json"),
                "{}",
                path.display()
            );
        }
        other => panic!("expected a configuration mismatch, got {other}"),
    }
    assert!(error.to_string().contains("remove the old results"));
    assert_same_files(&before, &files_without_manifests(&first.experiment_dir));
}

#[test]
fn shards_merge_into_the_same_outputs_as_a_whole_run() {
    let root = scratch("shards");
    let plan = plan(3);
    let whole = run_plan(
        &plan,
        &WalkRunner::new(60),
        &options(&root.join("whole"), 2),
    )
    .unwrap();
    let mut shard_dirs = Vec::new();
    for index in 0..2 {
        let mut shard_options = options(&root.join(format!("shard{index}")), 1);
        shard_options.shard = Some(Shard::new(index, 2).unwrap());
        let summary = run_plan(&plan, &WalkRunner::new(60), &shard_options).unwrap();
        // Trials 0, 2, 4, ... in shard 0 and 1, 3, 5, ... in shard 1; no summary in a shard.
        assert_eq!(summary.trials_run, if index == 0 { 5 } else { 4 });
        assert!(!summary.experiment_dir.join("summary.csv").exists());
        assert!(
            summary
                .experiment_dir
                .join(format!("manifest-shard-{index}-of-2.json"))
                .exists()
        );
        shard_dirs.push(summary.experiment_dir);
    }
    // Merging only one shard is refused: trials would be missing.
    let error = merge(&shard_dirs[..1], &root.join("partial"), Path::new(".")).unwrap_err();
    assert!(
        matches!(error, ExperimentError::MissingResults { .. }),
        "{error}"
    );
    assert!(
        error.to_string().contains("4 of 9 trials missing"),
        "{error}"
    );

    let merged = merge(
        &shard_dirs,
        &root.join("merged"),
        Path::new(env!("CARGO_MANIFEST_DIR")),
    )
    .unwrap();
    assert_eq!(merged.experiment_dir, root.join("merged/walk"));
    assert_same_files(
        &files_without_manifests(&whole.experiment_dir),
        &files_without_manifests(&merged.experiment_dir),
    );
    let manifest: serde_json::Value =
        serde_json::from_slice(&fs::read(merged.experiment_dir.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["merged_from"].as_array().unwrap().len(), 2);
    assert_eq!(manifest["trials_run"], 9);

    // Merging into one of the shard directories works too (trials already there are kept).
    let in_place = merge(&shard_dirs, &root.join("shard0"), Path::new(".")).unwrap();
    assert_same_files(
        &files_without_manifests(&whole.experiment_dir),
        &files_without_manifests(&in_place.experiment_dir),
    );
}

#[test]
fn merge_refuses_shards_of_different_configurations_or_conflicting_trials() {
    let root = scratch("merge-conflicts");
    let first = run_plan(&plan(1), &WalkRunner::new(60), &options(&root.join("a"), 1)).unwrap();
    let mut other = plan(1);
    other.config_hash = "00000000000000cc".to_owned();
    let second = run_plan(&other, &WalkRunner::new(60), &options(&root.join("b"), 1)).unwrap();
    let error = merge(
        &[first.experiment_dir.clone(), second.experiment_dir],
        &root.join("out"),
        Path::new("."),
    )
    .unwrap_err();
    assert!(matches!(error, ExperimentError::Merge { .. }), "{error}");

    // The same configuration, but one trial edited by hand: its checksum no longer matches.
    let copy = run_plan(&plan(1), &WalkRunner::new(60), &options(&root.join("c"), 1)).unwrap();
    let trial = copy.experiment_dir.join("trials/ucb_mcts-seed0000.json");
    let text = fs::read_to_string(&trial).unwrap();
    let edited = text.replacen("\"rmse\": 0.", "\"rmse\": 1.", 1);
    assert_ne!(edited, text);
    fs::write(&trial, edited).unwrap();
    let error = merge(
        &[first.experiment_dir.clone(), copy.experiment_dir.clone()],
        &root.join("out2"),
        Path::new("."),
    )
    .unwrap_err();
    assert!(
        matches!(&error, ExperimentError::TrialChecksum { path, .. } if *path == trial),
        "{error}"
    );
    // Rewritten with a valid checksum (another run's different result): the duplicate differs.
    let mut record = TrialRecord::from_json(text.as_bytes(), &trial).unwrap();
    record.outcome.decisions[0].rmse += 1.0;
    fs::write(&trial, record.to_json(&trial).unwrap()).unwrap();
    let error = merge(
        &[first.experiment_dir, copy.experiment_dir],
        &root.join("out3"),
        Path::new("."),
    )
    .unwrap_err();
    assert!(
        matches!(&error, ExperimentError::Merge { message, .. } if message.contains("differs")),
        "{error}"
    );
    assert!(
        merge(
            &[root.join("nothing-here")],
            &root.join("out4"),
            Path::new(".")
        )
        .is_err()
    );
}

#[test]
fn failed_trials_are_reported_and_the_others_kept_for_the_rerun() {
    let root = scratch("failures");
    let mut failing = WalkRunner::new(60);
    failing.fail_planner = Some("ucb_mcts".to_owned());
    let error = run_plan(&plan(2), &failing, &options(&root, 2)).unwrap_err();
    match &error {
        ExperimentError::Trials { failures } => {
            assert_eq!(failures.len(), 1, "{failures:?}");
            // The runner passes the trial's error on as it is, cause included.
            match &failures[0] {
                ExperimentError::Mission { trial, source } => {
                    assert_eq!(trial, "ucb_mcts-seed0001");
                    assert!(
                        matches!(&**source, SimError::InvalidConfig { key, .. } if key == "stand-in"),
                        "{source:?}"
                    );
                }
                other => panic!("expected a failed mission, got {other:?}"),
            }
        }
        other => panic!("expected failed trials, got {other}"),
    }
    let message = error.to_string();
    assert!(
        message.starts_with("1 trial(s) failed: ")
            && message.contains("trial ucb_mcts-seed0001: stand-in failure"),
        "{message}"
    );
    let dir = root.join("walk");
    assert_eq!(fs::read_dir(dir.join("trials")).unwrap().count(), 5);
    assert!(!dir.join("summary.csv").exists());
    let rerun = run_plan(&plan(2), &WalkRunner::new(60), &options(&root, 2)).unwrap();
    assert_eq!((rerun.trials_run, rerun.trials_skipped), (1, 5));
}

#[test]
fn redraw_rebuilds_tables_report_and_figures_from_stored_trials() {
    let root = scratch("redraw");
    let run = run_plan(&plan(2), &WalkRunner::new(60), &options(&root, 1)).unwrap();
    let before = files_without_manifests(&run.experiment_dir);
    fs::remove_file(run.experiment_dir.join("summary.csv")).unwrap();
    fs::remove_dir_all(run.experiment_dir.join("figures")).unwrap();
    fs::write(run.experiment_dir.join("report.md"), "stale").unwrap();
    let written = redraw(&run.experiment_dir).unwrap();
    assert!(
        written
            .iter()
            .any(|path| path.ends_with("figures/errors.png"))
    );
    assert_same_files(&before, &files_without_manifests(&run.experiment_dir));
    let error = redraw(&root.join("missing")).unwrap_err();
    assert!(
        matches!(error, ExperimentError::MissingResults { .. }),
        "{error}"
    );
}

#[test]
fn options_out_of_range_are_errors_naming_the_option() {
    let root = scratch("options");
    let error = run_plan(&plan(1), &WalkRunner::new(10), &options(&root, 0)).unwrap_err();
    assert!(error.to_string().contains("--jobs"), "{error}");
    let table = [
        ("3/2", "must be < the count"),
        ("0/0", "must be > 0"),
        ("1-2", "expected i/n"),
        ("a/2", "whole numbers"),
    ];
    for (text, message) in table {
        let error = text.parse::<Shard>().unwrap_err();
        assert!(
            error.to_string().contains("--shard") && error.to_string().contains(message),
            "{text}: {error}"
        );
    }
    let shard: Shard = "1/3".parse().unwrap();
    assert_eq!((shard.index, shard.count), (1, 3));
    assert!(shard.contains(4) && !shard.contains(3));
    assert_eq!(shard.to_string(), "1/3");
}
