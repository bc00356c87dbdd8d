//! Team experiments: byte-identical reruns and resumption, shards, stored trials that do not
//! fit, bad configuration, and the checked-in experiment's quick run on both its worlds.

use std::fs;
use std::path::{Path, PathBuf};

use pmcts_experiment::ExperimentError;
use pmcts_experiment::Shard;
use pmcts_experiment::team::{TeamExperimentConfig, TeamTrialRecord, run_team_experiment};

use crate::common::{files_without_manifests, scratch_dir};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A tiny team experiment on the synthetic world: 1 and 2 robots, two kinds of sharing.
const TINY: &str = r#"
[experiment]
name = "tiny-team"
seeds = 2
base_seed = 5
predictions = "A test's."

[mission]
sample_budget = 24
metrics_every = 8
search = { iterations = 30 }

[[planners]]
kind = "pareto_mcts"

[[planners]]
kind = "information_mcts"

[[worlds]]
name = "synthetic"
starts = [{ x = 2000.0, y = 2000.0, theta = 0.5 }, { x = 8000.0, y = 8000.0, theta = -2.5 }]

[worlds.world]

[[conditions]]
name = "k1"
robots = 1

[[conditions]]
name = "k2-plans"
robots = 2
baselines = ["k1", "k2-none"]

[[conditions]]
name = "k2-none"
robots = 2
communication = { share = "none" }
planners = ["pareto_mcts"]
"#;

fn tiny() -> TeamExperimentConfig {
    TeamExperimentConfig::from_toml(TINY, "tiny", false).unwrap()
}

#[test]
fn a_team_experiment_reruns_byte_for_byte_and_resumes_what_is_stored() {
    let config = tiny();
    // 2 seeds x (k1 and k2-plans with both planners, k2-none with Pareto MCTS only).
    assert_eq!(config.trials().len(), 10);
    let first = scratch_dir("team", "first");
    let summary = run_team_experiment(&config, &root(), &first, Some(2), None).unwrap();
    assert_eq!((summary.trials_run, summary.trials_skipped), (10, 0));
    let dir = first.join("tiny-team");
    let files = files_without_manifests(&dir);
    for name in ["summary.csv", "curves.csv", "comparisons.csv", "report.md"] {
        assert!(files.contains_key(name), "{name}");
    }
    let manifest = fs::read_to_string(dir.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"trials_run\": 10") && manifest.contains("\"git_revision\""));
    let figure = fs::read(dir.join("figures/paths_synthetic_k2-plans_pareto_mcts.png")).unwrap();
    assert_eq!(&figure[1..4], b"PNG");
    let report = String::from_utf8(files["report.md"].clone()).unwrap();
    assert!(
        report.contains("A test's.")
            && report.contains("| synthetic | k2-none | pareto_mcts | 2 |")
    );
    assert!(!report.contains("k2-none | information_mcts"));
    let comparisons = String::from_utf8(files["comparisons.csv"].clone()).unwrap();
    assert!(comparisons.contains("k2-plans - k2-none"));
    // One thread, from scratch: the same bytes.
    let second = scratch_dir("team", "second");
    run_team_experiment(&config, &root(), &second, Some(1), None).unwrap();
    assert_eq!(files_without_manifests(&second.join("tiny-team")), files);
    // Again into the first directory: nothing runs, the same bytes.
    let again = run_team_experiment(&config, &root(), &first, Some(2), None).unwrap();
    assert_eq!((again.trials_run, again.trials_skipped), (0, 10));
    assert_eq!(files_without_manifests(&dir), files);
    // A team of one in the experiment is the single robot: its samples at the metric points.
    let summary = String::from_utf8(files["summary.csv"].clone()).unwrap();
    assert_eq!(summary.lines().filter(|l| l.contains(",k1,")).count(), 4);
}

#[test]
fn shards_fill_one_directory_and_the_last_run_writes_the_outputs() {
    let config = tiny();
    let whole = scratch_dir("team", "whole");
    run_team_experiment(&config, &root(), &whole, Some(2), None).unwrap();
    let sharded = scratch_dir("team", "sharded");
    for index in 0..3 {
        let shard = Shard { index, count: 3 };
        let summary =
            run_team_experiment(&config, &root(), &sharded, Some(1), Some(shard)).unwrap();
        // Only the shard's manifest: the outputs wait for every trial.
        let names: Vec<String> = summary
            .outputs
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, [format!("manifest-shard-{index}-of-3.json")]);
    }
    let last = run_team_experiment(&config, &root(), &sharded, Some(1), None).unwrap();
    assert_eq!(last.trials_run, 0);
    assert_eq!(
        files_without_manifests(&sharded.join("tiny-team")),
        files_without_manifests(&whole.join("tiny-team"))
    );
}

#[test]
fn damaged_and_foreign_trials_are_errors_naming_the_file() {
    let config = tiny();
    let out = scratch_dir("team", "damaged");
    run_team_experiment(&config, &root(), &out, Some(2), None).unwrap();
    let spec = &config.trials()[3];
    let path = spec.path(&out.join("tiny-team"));
    let text = fs::read_to_string(&path).unwrap();
    assert!(TeamTrialRecord::read(&path).is_ok());
    // A digit changed.
    let altered = text.replacen("\"samples\": 12", "\"samples\": 13", 1);
    assert_ne!(altered, text);
    fs::write(&path, &altered).unwrap();
    let error = run_team_experiment(&config, &root(), &out, Some(2), None).unwrap_err();
    assert!(
        matches!(&error, ExperimentError::TrialChecksum { path: p, .. } if *p == path),
        "{error}"
    );
    // A trial of another configuration.
    fs::write(&path, &text).unwrap();
    let mut other = config.clone();
    other.mission.search.iterations = 31;
    let error = run_team_experiment(&other, &root(), &out, Some(2), None).unwrap_err();
    assert!(
        matches!(error, ExperimentError::ConfigMismatch { .. }),
        "{error}"
    );
}

#[test]
fn bad_team_experiments_are_errors_naming_the_key() {
    let check = |from: &str, to: &str, key: &str| {
        assert!(TINY.contains(from), "{from}");
        let text = TINY.replacen(from, to, 1);
        let error = TeamExperimentConfig::from_toml(&text, "bad", false).unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains(&format!("`{key}`")) || message.contains(key),
            "{key}: {message}"
        );
    };
    check("seeds = 2", "seeds = 0", "experiment.seeds");
    check(
        "starts = [{ x = 2000.0, y = 2000.0, theta = 0.5 }, { x = 8000.0, y = 8000.0, theta = -2.5 }]",
        "starts = [{ x = 2000.0, y = 2000.0, theta = 0.5 }]",
        "worlds[0].starts",
    );
    check("robots = 1", "robots = 0", "conditions[0].robots");
    check(
        "baselines = [\"k1\", \"k2-none\"]",
        "baselines = [\"k3\"]",
        "conditions[1].baselines",
    );
    check(
        "planners = [\"pareto_mcts\"]",
        "planners = [\"ucb_mcts\"]",
        "conditions[2].planners",
    );
    check("name = \"k2-none\"", "name = \"k1\"", "conditions[2].name");
    check(
        "communication = { share = \"none\" }",
        "communication = { share = \"none\", loss = 1.5 }",
        "conditions[2].communication.loss",
    );
    check("robots = 1\n", "robots = 1\nspeed = 3\n", "unknown field");
}

#[test]
fn the_checked_in_team_experiment_runs_quick_on_both_worlds() {
    let Some(_) = crate::common::shared_data() else {
        return;
    };
    let text = fs::read_to_string(root().join("experiments/team.toml")).unwrap();
    let config = TeamExperimentConfig::from_toml(&text, "team.toml", true).unwrap();
    let out = scratch_dir("team", "quick");
    run_team_experiment(&config, &root(), &out, Some(2), None).unwrap();
    let summary = fs::read_to_string(out.join("team/summary.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().skip(1).collect();
    assert_eq!(rows.len(), config.trials().len());
    // Every robot on water spent its share and none ended stuck.
    for row in rows {
        let fields: Vec<&str> = row.split(',').collect();
        assert_eq!(fields[5], config.mission.sample_budget.to_string(), "{row}");
        assert_eq!(fields[13], "0", "{row}");
    }
}
