//! Studies: the checked-in study files parse, a tiny study runs every condition, writes its
//! tables, figures and report, resumes without rerunning anything, and rejects bad files.

use crate::common::{files_without_manifests, options, scratch_dir};
use pmcts_experiment::{
    ExperimentError, Overrides, Shard, StudyConfig, run_study, run_study_conditions,
};
use pmcts_sim::config::{FieldConfig, PlanningHorizon, ReturnsKind, SourceShapeKind};
use std::fs;
use std::path::{Path, PathBuf};

fn experiments_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments")
}

fn parse(text: &str) -> Result<StudyConfig, ExperimentError> {
    StudyConfig::from_toml(text, "test-study.toml", false)
}

#[test]
fn the_registered_study_has_its_seven_conditions_at_fifty_seeds() {
    let text = fs::read_to_string(experiments_dir().join("study.toml")).unwrap();
    assert!(StudyConfig::is_study(&text));
    let study = StudyConfig::from_toml(&text, "experiments/study.toml", false).unwrap();
    let names: Vec<&str> = study
        .conditions
        .iter()
        .map(|(c, _)| c.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "default",
            "horizon-old",
            "spread-compact",
            "shape-anisotropic",
            "interval-100",
            "exploration-0_3",
            "compact-interval-100"
        ]
    );
    assert!(study.conditions.iter().all(|(c, _)| c.registered));
    let config = |name: &str| {
        &study
            .conditions
            .iter()
            .find(|(c, _)| c.name == name)
            .unwrap()
            .1
    };
    let default = config("default");
    assert_eq!(default.experiment.seeds, 50);
    assert_eq!(default.mission.search.horizon, PlanningHorizon::Samples(20));
    assert_eq!(
        config("horizon-old").mission.search.horizon,
        PlanningHorizon::TreePlusRollout
    );
    assert_eq!(config("exploration-0_3").mission.search.exploration, 0.3);
    assert_eq!(
        config("interval-100").mission.robot.sampling_interval,
        100.0
    );
    assert_eq!(config("interval-100").mission.sample_budget, 600);
    let synthetic = |name: &str| match &config(name).world.field {
        FieldConfig::Synthetic(synthetic) => synthetic.clone(),
        other => panic!("{name} has a world of real data: {other:?}"),
    };
    assert_eq!(synthetic("default").spread, [800.0, 2_000.0]);
    assert_eq!(synthetic("spread-compact").spread, [300.0, 700.0]);
    assert_eq!(
        synthetic("shape-anisotropic").shape,
        SourceShapeKind::Anisotropic
    );
    assert_eq!(synthetic("compact-interval-100").spread, [300.0, 700.0]);
    assert_eq!(
        config("compact-interval-100")
            .mission
            .robot
            .sampling_interval,
        100.0
    );
    // Every condition differs from the default only in what it names: the same worlds and
    // planners, the same base seed.
    for (condition, experiment) in &study.conditions {
        assert_eq!(experiment.experiment.base_seed, 2019, "{}", condition.name);
        assert_eq!(experiment.planners, default.planners, "{}", condition.name);
    }

    let text = fs::read_to_string(experiments_dir().join("horizon.toml")).unwrap();
    let horizon = StudyConfig::from_toml(&text, "experiments/horizon.toml", false).unwrap();
    let returns: Vec<(PlanningHorizon, ReturnsKind)> = horizon
        .conditions
        .iter()
        .map(|(_, e)| (e.mission.search.horizon, e.mission.search.returns))
        .collect();
    assert_eq!(
        returns,
        [
            (PlanningHorizon::TreePlusRollout, ReturnsKind::Total),
            (PlanningHorizon::Primitives(4), ReturnsKind::Total),
            (PlanningHorizon::Primitives(4), ReturnsKind::PerSample),
            (PlanningHorizon::Samples(20), ReturnsKind::Total),
        ]
    );
}

#[test]
fn the_poam_study_varies_only_the_model_within_a_map() {
    use pmcts_sim::config::{GpModelKind, LongRefit};
    let text = fs::read_to_string(experiments_dir().join("poam.toml")).unwrap();
    let study = StudyConfig::from_toml(&text, "experiments/poam.toml", false).unwrap();
    assert_eq!(study.conditions.len(), 9);
    let mut maps = Vec::new();
    for (index, (condition, experiment)) in study.conditions.iter().enumerate() {
        let FieldConfig::Grid(grid) = &experiment.world.field else {
            panic!("{}: a grid world", condition.name);
        };
        let map = grid
            .path
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(
            condition.name.ends_with(&map["srtm_".len()..]),
            "{}",
            condition.name
        );
        let gp = &experiment.mission.gp;
        let model = (gp.model, gp.long_refit, gp.inducing_points);
        let expected = match index % 3 {
            0 => (GpModelKind::Exact, LongRefit::Warm, 500),
            1 => (GpModelKind::Sparse, LongRefit::Warm, 500),
            _ => (GpModelKind::Sparse, LongRefit::Afresh, 500),
        };
        assert_eq!(model, expected, "{}", condition.name);
        let points = experiment.world.evaluation_points.unwrap();
        assert_eq!((points.rows, points.cols, points.margin), (50, 50, 1.0));
        assert_eq!(experiment.mission.sample_budget, 5000);
        assert_eq!(experiment.experiment.seeds, 10);
        // The three conditions of a map share its world, so the study pairs them.
        if index % 3 == 0 {
            maps.push(map);
        } else {
            assert_eq!(
                experiment.world,
                study.conditions[index - index % 3].1.world
            );
        }
    }
    assert_eq!(maps, ["srtm_N17E073", "srtm_N43W080", "srtm_N45W123"]);
}

/// A study of two conditions, two seeds and tiny missions.
const TINY: &str = r#"
[study]
name = "tiny-study"
reference = "base"
baselines = ["information_mcts", "ucb_mcts"]
focus = "pareto_mcts"

[[conditions]]
name = "base"
factor = "default"
level = "defaults"

[[conditions]]
name = "old-horizon"
factor = "horizon"
level = "tree + rollout"
registered = false
set = { mission = { search = { horizon = "tree_plus_rollout" } } }

[experiment]
name = "ignored"
seeds = 2
base_seed = 5
summary_every = 10

[mission]
sample_budget = 24

[mission.search]
iterations = 30
"#;

#[test]
fn a_tiny_study_writes_its_report_and_resumes_without_rerunning() {
    let out = scratch_dir("study", "tiny");
    let study = parse(TINY).unwrap();
    let mut seen = Vec::new();
    let summary = run_study(&study, &options(&out, 2), |index, condition| {
        seen.push((index, condition.name.clone()));
    })
    .unwrap();
    assert_eq!(
        seen,
        [(0, "base".to_owned()), (1, "old-horizon".to_owned())]
    );
    let dir = out.join("tiny-study");
    assert_eq!(summary.study_dir, dir);
    assert_eq!(
        summary
            .conditions
            .iter()
            .map(|c| c.trials_run)
            .sum::<usize>(),
        2 * 2 * 3
    );
    for name in [
        "report.md",
        "conditions.csv",
        "comparisons.csv",
        "world_diagnostics.csv",
        "figures/differences.png",
        "figures/world_diagnostics.png",
        "base/summary.csv",
        "old-horizon/report.md",
    ] {
        assert!(dir.join(name).is_file(), "{name} missing");
    }
    let conditions = fs::read_to_string(dir.join("conditions.csv")).unwrap();
    // 2 conditions x 3 planners x (7 measures + samples per decision), plus the header.
    assert_eq!(conditions.lines().count(), 1 + 2 * 3 * 8);
    assert!(
        conditions.contains("old-horizon,horizon,\"tree + rollout\",false,pareto_mcts,rmse,2,")
    );
    let comparisons = fs::read_to_string(dir.join("comparisons.csv")).unwrap();
    // 2 conditions x 2 baselines x 7 measures.
    assert_eq!(comparisons.lines().count(), 1 + 2 * 2 * 7);
    assert!(
        comparisons
            .lines()
            .next()
            .unwrap()
            .ends_with(",model,hotspot_rule")
    );
    let diagnostics = fs::read_to_string(dir.join("world_diagnostics.csv")).unwrap();
    assert_eq!(diagnostics.lines().count(), 1 + 2);
    for line in diagnostics.lines().skip(1) {
        let fields: Vec<f64> = line.split(',').map(|f| f.parse().unwrap()).collect();
        assert!(fields.iter().all(|v| v.is_finite()), "{line}");
        assert!((0.0..=1.0).contains(&fields[2]), "{line}");
        assert!(fields[3] > 0.0 && fields[4] > 0.0, "{line}");
    }
    assert_new_comparisons(&dir, &comparisons);
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(report.contains("old-horizon (added later)"), "{report}");
    assert!(report.contains("| old-horizon | horizon | tree + rollout | no, added later |"));
    assert!(report.contains("## `pareto_mcts` minus `ucb_mcts`"));

    // A rerun finds every trial and writes the same bytes.
    let before = files_without_manifests(&dir);
    let again = run_study(&study, &options(&out, 1), |_, _| {}).unwrap();
    assert_eq!(
        again.conditions.iter().map(|c| c.trials_run).sum::<usize>(),
        0
    );
    assert_eq!(files_without_manifests(&dir), before);
}

/// A finished condition is kept as its small files (manifest and tables, as a repository keeps
/// them): a study run elsewhere from those alone runs and rewrites nothing of it, and writes the
/// same report bytes; a condition without its tables is rewritten from its trials; the tables
/// of another configuration stop the run.
#[test]
fn a_study_goes_on_from_its_finished_conditions_tables_alone() {
    let out = scratch_dir("study", "tables");
    let study = parse(TINY).unwrap();
    run_study(&study, &options(&out, 2), |_, _| {}).unwrap();
    let dir = out.join("tiny-study");
    let study_files = [
        "report.md",
        "conditions.csv",
        "comparisons.csv",
        "world_diagnostics.csv",
    ];
    let read = |root: &Path, name: &str| fs::read(root.join(name)).unwrap();
    // Elsewhere: only what is not a trial, a checkpoint, a figure or the study's own output.
    let elsewhere = scratch_dir("study", "tables-elsewhere");
    let copy = elsewhere.join("tiny-study");
    for condition in ["base", "old-horizon"] {
        fs::create_dir_all(copy.join(condition)).unwrap();
        for name in [
            "manifest.json",
            "summary.csv",
            "all_decisions.csv",
            "rescored.csv",
            "common_hyperparameters.csv",
            "report.md",
        ] {
            fs::copy(
                dir.join(condition).join(name),
                copy.join(condition).join(name),
            )
            .unwrap();
        }
    }
    let again = run_study(&study, &options(&elsewhere, 1), |_, _| {}).unwrap();
    assert_eq!(
        again
            .conditions
            .iter()
            .map(|c| (c.trials_run, c.trials_skipped, c.outputs.len()))
            .collect::<Vec<_>>(),
        [(0, 6, 0), (0, 6, 0)]
    );
    assert!(
        !copy.join("base/trials").exists(),
        "the condition ran again"
    );
    for name in study_files {
        assert_eq!(read(&copy, name), read(&dir, name), "{name}");
    }

    // A condition whose tables are gone is not finished: its trials are read and its outputs
    // written again, the same bytes.
    let tables = read(&dir, "base/all_decisions.csv");
    fs::remove_file(dir.join("base/all_decisions.csv")).unwrap();
    let rewritten = run_study(&study, &options(&out, 1), |_, _| {}).unwrap();
    assert_eq!(rewritten.conditions[0].trials_skipped, 6);
    assert!(!rewritten.conditions[0].outputs.is_empty());
    assert!(rewritten.conditions[1].outputs.is_empty());
    assert_eq!(read(&dir, "base/all_decisions.csv"), tables);

    // The results of another configuration are never overwritten, even without their trials:
    // the run stops before running anything and names the manifest.
    let manifest_path = copy.join("old-horizon/manifest.json");
    let manifest = fs::read_to_string(&manifest_path).unwrap();
    let hash = serde_json::from_str::<serde_json::Value>(&manifest).unwrap()["config_hash"]
        .as_str()
        .unwrap()
        .to_owned();
    fs::write(&manifest_path, manifest.replace(&hash, "0000000000000000")).unwrap();
    let tables = read(&copy, "old-horizon/all_decisions.csv");
    let error = run_study(&study, &options(&elsewhere, 1), |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(error.contains("old-horizon/manifest.json"), "{error}");
    assert!(!copy.join("old-horizon/trials").exists());
    assert_eq!(read(&copy, "old-horizon/all_decisions.csv"), tables);
}

/// A study run a condition at a time, in any order: the named condition runs and no other, the
/// report waits until every condition has finished, and then it is the report of a whole run;
/// an unknown name stops the run before anything runs.
#[test]
fn a_study_runs_the_conditions_it_is_given_and_reports_once_all_have_run() {
    let study = parse(TINY).unwrap();
    let whole = scratch_dir("study", "select-whole");
    run_study(&study, &options(&whole, 2), |_, _| {}).unwrap();

    let out = scratch_dir("study", "select");
    let dir = out.join("tiny-study");
    let error = run_study_conditions(
        &study,
        &options(&out, 2),
        &["no-such".to_owned()],
        |_, _| panic!("a condition ran"),
    )
    .unwrap_err()
    .to_string();
    assert!(error.starts_with("condition "), "{error}");
    assert!(
        error.contains("`no-such`") && error.contains("base, old-horizon"),
        "{error}"
    );
    assert!(!dir.exists());

    let mut seen = Vec::new();
    let later = ["old-horizon".to_owned()];
    let first = run_study_conditions(&study, &options(&out, 2), &later, |_, c| {
        seen.push(c.name.clone());
    })
    .unwrap();
    assert_eq!(seen, ["old-horizon"]);
    assert_eq!(first.waiting, ["base"]);
    assert!(first.outputs.is_empty());
    assert_eq!(first.conditions.len(), 1);
    assert_eq!(first.conditions[0].trials_run, 6);
    assert!(!dir.join("base").exists(), "an unselected condition ran");
    assert!(!dir.join("report.md").exists());

    let second =
        run_study_conditions(&study, &options(&out, 1), &["base".to_owned()], |_, _| {}).unwrap();
    assert!(second.waiting.is_empty());
    assert_eq!(
        second
            .conditions
            .iter()
            .map(|c| (c.trials_run, c.trials_skipped))
            .collect::<Vec<_>>(),
        [(6, 0), (0, 6)]
    );
    assert!(!second.outputs.is_empty());
    for name in [
        "report.md",
        "conditions.csv",
        "comparisons.csv",
        "world_diagnostics.csv",
    ] {
        assert_eq!(
            fs::read(dir.join(name)).unwrap(),
            fs::read(whole.join("tiny-study").join(name)).unwrap(),
            "{name}"
        );
    }
}

/// Every condition is re-scored, and the comparisons against both baselines hold the global
/// and peak errors under common hyperparameters and the peak-rule error and fraction of the
/// planners' own maps, besides the median-rule ones, each labelled with its model and rule.
fn assert_new_comparisons(dir: &Path, comparisons: &str) {
    for condition in ["base", "old-horizon"] {
        for name in ["rescored.csv", "common_hyperparameters.csv"] {
            assert!(
                dir.join(condition).join(name).is_file(),
                "{condition}/{name}"
            );
        }
    }
    let report = fs::read_to_string(dir.join("report.md")).unwrap();
    for baseline in ["information_mcts", "ucb_mcts"] {
        let rows: Vec<Vec<&str>> = comparisons
            .lines()
            .filter(|line| line.starts_with(&format!("base,{baseline},")))
            .map(|line| line.split(',').collect())
            .collect();
        let labels: Vec<(&str, &str, &str)> = rows
            .iter()
            .map(|fields| (fields[2], fields[14], fields[15]))
            .collect();
        assert_eq!(
            labels,
            [
                ("rmse", "own_fit", "none"),
                ("hotspot_rmse", "own_fit", "median"),
                ("hotspot_fraction", "none", "median"),
                ("peak_rmse", "own_fit", "peak"),
                ("peak_fraction", "none", "peak"),
                ("rmse", "common_hyperparameters", "none"),
                ("peak_rmse", "common_hyperparameters", "peak"),
            ],
            "{baseline}"
        );
        // Two seeds: two pairs, and a finite mean difference, under common hyperparameters too.
        for fields in &rows {
            assert_eq!(fields[3], "2", "{fields:?}");
            assert!(fields[4].parse::<f64>().unwrap().is_finite(), "{fields:?}");
        }
        let section = report
            .split(&format!("## `pareto_mcts` minus `{baseline}`"))
            .nth(1)
            .unwrap()
            .split("\n## ")
            .next()
            .unwrap();
        for row in [
            "| base | rmse | common hyperparameters | none |",
            "| base | peak_rmse | common hyperparameters | peak |",
            "| base | peak_rmse | own fit | peak |",
            "| base | peak_fraction | none (samples only) | peak |",
            "| base | hotspot_rmse | own fit | median |",
        ] {
            assert!(
                section.contains(row),
                "{baseline}: {row} missing in {section}"
            );
        }
    }
    assert!(report.contains("| peak RMSE (peak rule, common hyperparameters) |"));
}

#[test]
fn a_sharded_study_writes_no_report_until_every_shard_has_run() {
    let out = scratch_dir("study", "shards");
    let mut study = parse(TINY).unwrap();
    study
        .apply(&Overrides {
            seeds: Some(1),
            ..Overrides::default()
        })
        .unwrap();
    let first = pmcts_experiment::RunOptions {
        shard: Some(Shard::new(0, 2).unwrap()),
        ..options(&out, 1)
    };
    let summary = run_study(&study, &first, |_, _| {}).unwrap();
    assert!(summary.outputs.is_empty());
    assert!(!out.join("tiny-study/report.md").exists());
    // Writing the report from half the trials is refused, naming the condition directory.
    let error = pmcts_experiment::write_study_report(&study, &out.join("tiny-study")).unwrap_err();
    assert!(error.to_string().contains("base"), "{error}");
    let second = pmcts_experiment::RunOptions {
        shard: Some(Shard::new(1, 2).unwrap()),
        ..options(&out, 1)
    };
    run_study(&study, &second, |_, _| {}).unwrap();
    let whole = run_study(&study, &options(&out, 1), |_, _| {}).unwrap();
    assert_eq!(
        whole.conditions.iter().map(|c| c.trials_run).sum::<usize>(),
        0
    );
    assert!(out.join("tiny-study/report.md").is_file());
}

#[test]
fn bad_study_files_are_errors_naming_the_problem() {
    let cases = [
        (
            TINY.replace("name = \"old-horizon\"", "name = \"base\""),
            "earlier condition",
        ),
        (
            TINY.replace("reference = \"base\"", "reference = \"nope\""),
            "study.reference",
        ),
        (
            TINY.replace("focus = \"pareto_mcts\"", "focus = \"lawnmower\""),
            "lawnmower",
        ),
        (
            TINY.replace("level = \"defaults\"", "level = \"defaults\"\ncolour = 1"),
            "colour",
        ),
        (
            TINY.replace(
                "horizon = \"tree_plus_rollout\"",
                "horizon = { primitives = 0 }",
            ),
            "horizon",
        ),
        (
            TINY.replace("name = \"base\"\nfactor", "name = \"a b\"\nfactor"),
            "conditions[0].name",
        ),
    ];
    for (text, expected) in cases {
        let error = parse(&text).unwrap_err();
        assert!(error.to_string().contains(expected), "{expected}: {error}");
    }
    assert!(!StudyConfig::is_study("[experiment]\nname = \"x\"\n"));
}
