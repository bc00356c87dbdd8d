//! Missions: invariants of an outcome, determinism, checkpoint and resume, errors, planner behaviour.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::common::run_valid;
use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig, WorldConfig};
use pmcts_sim::{MissionOptions, MissionStatus, SimError, World, run_mission, run_mission_with};

/// A short mission: 60 samples, 60 iterations per decision, a refit every 3 decisions.
fn small_mission() -> MissionConfig {
    let mut mission = MissionConfig {
        sample_budget: 60,
        checkpoint_every: 2,
        ..MissionConfig::default()
    };
    mission.search.iterations = 60;
    mission.gp.refit_every = 3;
    mission.gp.refit_min_samples = 10;
    mission.gp.refit_max_iterations = 10;
    mission
}

fn all_planners() -> Vec<PlannerConfig> {
    let mut planners = PlannerConfig::paper_planners();
    planners.push(PlannerConfig::ParetoMcts {
        name: Some("pareto_info".into()),
        chooser: ParetoChooser::MostInformativeFirst(30),
    });
    planners.push(PlannerConfig::WeightedSumMcts {
        name: None,
        weights: [0.5, 0.5],
    });
    planners.push(PlannerConfig::Lawnmower {
        name: None,
        spacing: 1_000.0,
    });
    planners
}

fn scratch_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pmcts-sim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn outcomes_satisfy_the_mission_invariants() {
    let world = World::build(&WorldConfig::default().validate().unwrap(), 11).unwrap();
    let mission = small_mission();
    let grid = world.grid();
    for planner in all_planners() {
        let outcome = run_valid(&mission, &planner, &world, 5);
        let label = planner.label();
        assert_eq!(outcome.planner, label);
        assert_eq!(outcome.seed, 5);
        assert_eq!(outcome.samples.len(), mission.sample_budget, "{label}");
        assert_eq!(outcome.grid, grid);
        assert_eq!(outcome.ground_truth, world.ground_truth());
        assert_eq!(outcome.final_mean.len(), grid.len());
        assert!(outcome.final_mean.iter().all(|v| v.is_finite()));
        let first = outcome.path[0];
        assert_eq!(
            [first[0], first[1]],
            [mission.start.x, mission.start.y],
            "{label}: the path starts at the start pose"
        );
        for sample in &outcome.samples {
            assert!((0.0..=10_000.0).contains(&sample.x) && (0.0..=10_000.0).contains(&sample.y));
            assert!(sample.value.is_finite());
        }
        // Decisions in order, samples growing to the budget, metrics defined.
        let mut previous = 0;
        for (index, record) in outcome.decisions.iter().enumerate() {
            assert_eq!(record.decision, index);
            assert!(record.samples > previous, "{label}: every decision samples");
            previous = record.samples;
            for value in [
                record.rmse,
                record.mae,
                record.hotspot_rmse,
                record.hotspot_mae,
            ] {
                assert!(value.is_finite() && value >= 0.0, "{label}: {record:?}");
            }
            assert!((0.0..=1.0).contains(&record.hotspot_fraction));
        }
        assert_eq!(previous, mission.sample_budget);
        let last = outcome.decisions.last().unwrap();
        let end = outcome.path.last().unwrap();
        assert_eq!([last.x, last.y, last.theta], *end, "{label}");
        // The model learned something: the error dropped from the first decision.
        assert!(last.rmse < outcome.decisions[0].rmse, "{label}");
    }
}

#[test]
fn the_same_seed_gives_the_same_outcome_and_another_seed_does_not() {
    let world = World::build(&WorldConfig::default().validate().unwrap(), 3).unwrap();
    let mission = small_mission();
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    let first = run_valid(&mission, &planner, &world, 21);
    let second = run_valid(&mission, &planner, &world, 21);
    assert_eq!(first, second);
    let bytes = |outcome| serde_json::to_vec(&outcome).unwrap();
    assert_eq!(bytes(first.clone()), bytes(second));
    let other = run_valid(&mission, &planner, &world, 22);
    assert_ne!(first.samples, other.samples);
}

#[test]
fn a_resumed_mission_equals_an_uninterrupted_one() {
    let dir = scratch_dir("resume");
    let world = World::build(&WorldConfig::default().validate().unwrap(), 8).unwrap();
    let mission = small_mission();
    let k = mission.checkpoint_every;
    for planner in all_planners() {
        let label = planner.label().to_owned();
        let uninterrupted = run_valid(&mission, &planner, &world, 99);
        let path = dir.join(format!("{label}.ckpt"));
        // Run 2k + 1 decisions: checkpoints after k and 2k, then one decision that is lost.
        let options = MissionOptions {
            checkpoint: Some(&path),
            stop_after_decisions: Some(2 * k + 1),
            on_decision: None,
        };
        let status = run_mission_with(
            &mission.validate().unwrap(),
            &planner.validate().unwrap(),
            &world,
            99,
            &options,
        )
        .unwrap();
        assert_eq!(
            status,
            MissionStatus::Stopped {
                decisions: 2 * k + 1
            }
        );
        assert!(path.exists(), "{label}: a checkpoint was written");
        // Resume: the counter starts from the checkpoint (2k decisions done).
        let seen = AtomicUsize::new(usize::MAX);
        let callback = |record: &pmcts_sim::record::DecisionRecord| {
            seen.fetch_min(record.decision, Ordering::Relaxed);
        };
        let options = MissionOptions {
            checkpoint: Some(&path),
            stop_after_decisions: None,
            on_decision: Some(&callback),
        };
        let MissionStatus::Finished(resumed) = run_mission_with(
            &mission.validate().unwrap(),
            &planner.validate().unwrap(),
            &world,
            99,
            &options,
        )
        .unwrap() else {
            panic!("{label}: the resumed mission must finish");
        };
        assert_eq!(seen.load(Ordering::Relaxed), 2 * k, "{label}");
        assert_eq!(*resumed, uninterrupted, "{label}");
        let bits = |values: &[f64]| values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&resumed.final_mean), bits(&uninterrupted.final_mean));
        assert!(
            !path.exists(),
            "{label}: the checkpoint is removed at the end"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_checkpoint_of_another_mission_is_refused() {
    let dir = scratch_dir("foreign");
    let world = World::build(&WorldConfig::default().validate().unwrap(), 8).unwrap();
    let mission = small_mission();
    let planner = PlannerConfig::InformationMcts { name: None };
    let path = dir.join("trial.ckpt");
    let options = MissionOptions {
        checkpoint: Some(&path),
        stop_after_decisions: Some(2),
        on_decision: None,
    };
    run_mission_with(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        &world,
        1,
        &options,
    )
    .unwrap();
    let error = run_mission(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        &world,
        2,
        Some(&path),
    )
    .unwrap_err();
    assert!(matches!(error, SimError::Checkpoint { .. }), "{error:?}");
    assert!(error.to_string().contains("trial.ckpt"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_missions_are_errors_that_name_the_key() {
    let world = World::build(&WorldConfig::default().validate().unwrap(), 1).unwrap();
    let planner = PlannerConfig::InformationMcts { name: None };
    let dir = scratch_dir("invalid");
    let checkpoint = dir.join("c.ckpt");
    type Edit = fn(&mut MissionConfig);
    let cases: &[(Edit, bool, &str)] = &[
        (|m| m.start.x = -5.0, false, "mission.start.x"),
        (|m| m.start.y = 10_001.0, false, "mission.start.y"),
        (|m| m.sample_budget = 0, false, "mission.sample_budget"),
        (
            |m| m.search.reuse_tree = true,
            true,
            "mission.search.reuse_tree",
        ),
    ];
    for (edit, with_checkpoint, key) in cases {
        let mut mission = small_mission();
        edit(&mut mission);
        let path = with_checkpoint.then_some(checkpoint.as_path());
        let error = mission
            .validate()
            .and_then(|mission| run_mission(&mission, &planner.validate()?, &world, 1, path))
            .unwrap_err();
        match &error {
            SimError::InvalidConfig { key: got, .. } => assert_eq!(got, key),
            other => panic!("{key}: expected InvalidConfig, got {other:?}"),
        }
        assert!(error.to_string().starts_with(key), "{error}");
    }
    let bad_planner = PlannerConfig::UcbMcts {
        name: None,
        delta: 0.0,
        beta_scale: 1.0,
    };
    let error = bad_planner
        .validate()
        .and_then(|planner| run_mission(&small_mission().validate()?, &planner, &world, 1, None))
        .unwrap_err();
    assert!(error.to_string().starts_with("planner.delta"), "{error}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ucb_mcts_samples_hotspots_more_than_information_mcts() {
    // The paper's qualitative result on a small budget, summed over a few worlds, in the
    // paper's setting: a zero background and a zero prior mean. (With the sample-mean prior,
    // the default, this small test finds the opposite order; experiments/study-controls.toml
    // measures the prior's effect.)
    let mut mission = MissionConfig {
        sample_budget: 150,
        ..MissionConfig::default()
    };
    mission.gp.prior_mean = pmcts_sim::config::PriorMeanConfig::Zero;
    mission.search.iterations = 100;
    let information = PlannerConfig::InformationMcts { name: None };
    let ucb = &PlannerConfig::paper_planners()[1];
    let (mut information_fraction, mut ucb_fraction) = (0.0, 0.0);
    for seed in 0..3 {
        let world = World::build(&WorldConfig::default().validate().unwrap(), seed).unwrap();
        let fraction = |planner: &PlannerConfig| {
            let outcome = run_valid(&mission, planner, &world, seed);
            outcome.decisions.last().unwrap().hotspot_fraction
        };
        information_fraction += fraction(&information);
        ucb_fraction += fraction(ucb);
    }
    assert!(
        ucb_fraction > information_fraction,
        "UCB {ucb_fraction} vs information {information_fraction}"
    );
}

/// The default world with a 5 x 4 lattice of evaluation points 500 m in from its edges.
fn evaluation_world(seed: u64) -> World {
    let config = WorldConfig {
        evaluation_points: Some(pmcts_sim::config::EvaluationPoints {
            rows: 4,
            cols: 5,
            margin: 500.0,
        }),
        ..WorldConfig::default()
    };
    World::build(&config.validate().unwrap(), seed).unwrap()
}

#[test]
fn evaluation_points_lie_on_the_lattice_and_carry_the_field_there() {
    let world = evaluation_world(8);
    let set = world.evaluation_points().unwrap();
    assert_eq!(set.points.len(), 2 * 20);
    // Row-major, y outer from the south, x inner from the west, both ends included.
    assert_eq!(&set.points[..4], &[500.0, 500.0, 2_750.0, 500.0]);
    assert_eq!(&set.points[8..12], &[9_500.0, 500.0, 500.0, 3_500.0]);
    assert_eq!(&set.points[38..], &[9_500.0, 9_500.0]);
    for (point, truth) in set.points.chunks(2).zip(&set.truth) {
        assert_eq!(world.field().value(point[0], point[1]), *truth);
    }
    assert!(
        World::build(&WorldConfig::default().validate().unwrap(), 8)
            .unwrap()
            .evaluation_points()
            .is_none()
    );
}

#[test]
fn a_mission_scores_its_map_at_the_evaluation_points_at_every_metric_point() {
    let world = evaluation_world(8);
    let mut mission = small_mission();
    mission.metrics_every = 20;
    let planner = PlannerConfig::InformationMcts { name: None };
    let outcome = run_valid(&mission, &planner, &world, 5);
    let scored: Vec<_> = (outcome.decisions.iter())
        .filter(|d| d.rmse.is_finite())
        .map(|d| (d.decision, d.samples))
        .collect();
    let evaluated: Vec<_> = (outcome.evaluations.iter())
        .map(|e| (e.decision, e.samples))
        .collect();
    assert_eq!(evaluated, scored);
    assert!(scored.len() >= 3, "{scored:?}");
    for e in &outcome.evaluations {
        for value in [e.rmse, e.mae, e.smse, e.msll, e.nlpd] {
            assert!(value.is_finite(), "{e:?}");
        }
        assert!(e.smse > 0.0 && e.mae <= e.rmse, "{e:?}");
    }
    // More samples give a better map.
    let (first, last) = (outcome.evaluations[0], *outcome.evaluations.last().unwrap());
    assert!(
        last.msll < first.msll || last.rmse < first.rmse,
        "{first:?} -> {last:?}"
    );
    // Without evaluation points the outcome has none, and the map is the same.
    let plain = World::build(&WorldConfig::default().validate().unwrap(), 8).unwrap();
    let without = run_valid(&mission, &planner, &plain, 5);
    assert!(without.evaluations.is_empty());
    // (NaN metrics between metric points: compare their printed form.)
    assert_eq!(
        format!("{:?}", without.decisions),
        format!("{:?}", outcome.decisions)
    );
}

#[test]
fn a_resumed_mission_keeps_its_evaluation_records() {
    let dir = scratch_dir("resume-evaluations");
    let world = evaluation_world(8);
    let mut mission = small_mission();
    mission.metrics_every = 10;
    let planner = PlannerConfig::InformationMcts { name: None };
    let uninterrupted = run_valid(&mission, &planner, &world, 3);
    let path = dir.join("trial.ckpt");
    let stop = MissionOptions {
        checkpoint: Some(&path),
        stop_after_decisions: Some(2 * mission.checkpoint_every + 1),
        on_decision: None,
    };
    let (valid_mission, valid_planner) = (mission.validate().unwrap(), planner.validate().unwrap());
    run_mission_with(&valid_mission, &valid_planner, &world, 3, &stop).unwrap();
    let resumed = run_mission(&valid_mission, &valid_planner, &world, 3, Some(&path)).unwrap();
    assert_eq!(resumed.evaluations, uninterrupted.evaluations);
    assert!(!resumed.evaluations.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_evaluation_points_are_errors_that_name_the_key() {
    type Edit = fn(&mut pmcts_sim::config::EvaluationPoints);
    let cases: &[(Edit, &str)] = &[
        (|p| p.rows = 1, "world.evaluation_points.rows"),
        (|p| p.cols = 0, "world.evaluation_points.cols"),
        (|p| p.margin = -1.0, "world.evaluation_points.margin"),
        (|p| p.margin = f64::NAN, "world.evaluation_points.margin"),
        (|p| p.margin = 5_000.0, "world.evaluation_points.margin"),
        (|p| p.rows = 1 << 23, "world.evaluation_points"),
    ];
    for (edit, key) in cases {
        let mut points = pmcts_sim::config::EvaluationPoints {
            rows: 10,
            cols: 10,
            margin: 0.0,
        };
        edit(&mut points);
        let config = WorldConfig {
            evaluation_points: Some(points),
            ..WorldConfig::default()
        };
        match config.validate().unwrap_err() {
            SimError::InvalidConfig { key: got, .. } => assert_eq!(&got, key),
            other => panic!("{key}: expected InvalidConfig, got {other:?}"),
        }
    }
    let parsed: WorldConfig = toml::from_str("evaluation_points = { rows = 3, cols = 4 }").unwrap();
    assert_eq!(parsed.evaluation_points.unwrap().margin, 0.0);
    assert!(
        toml::from_str::<WorldConfig>("evaluation_points = { rows = 3, cols = 4, step = 1 }")
            .is_err()
    );
}

/// A checkpoint is a journal of frames: a mission stopped, its last frame torn as by a crash,
/// resumed and stopped again (appending over the torn tail), then resumed to the end, equals
/// the uninterrupted mission, with the sparse model whose inducing points change at refits.
#[test]
fn a_journal_with_a_torn_tail_resumes_from_its_last_complete_frame() {
    let dir = scratch_dir("torn-journal");
    let world = World::build(&WorldConfig::default().validate().unwrap(), 8).unwrap();
    let mut mission = small_mission();
    mission.checkpoint_every = 1;
    mission.gp.model = pmcts_sim::config::GpModelKind::Sparse;
    mission.gp.inducing_points = 12;
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    let uninterrupted = run_valid(&mission, &planner, &world, 4);
    let (mission, planner) = (mission.validate().unwrap(), planner.validate().unwrap());
    let path = dir.join("trial.bin");
    let stop = |decisions| MissionOptions {
        checkpoint: Some(&path),
        stop_after_decisions: Some(decisions),
        on_decision: None,
    };
    let status = run_mission_with(&mission, &planner, &world, 4, &stop(4)).unwrap();
    assert_eq!(status, MissionStatus::Stopped { decisions: 4 });
    let written = std::fs::read(&path).unwrap();
    // Tear the last frame (decision 4): the next run resumes after decision 3.
    std::fs::write(&path, &written[..written.len() - 5]).unwrap();
    let seen = AtomicUsize::new(usize::MAX);
    let callback = |record: &pmcts_sim::record::DecisionRecord| {
        seen.fetch_min(record.decision, Ordering::Relaxed);
    };
    let options = MissionOptions {
        checkpoint: Some(&path),
        stop_after_decisions: Some(3),
        on_decision: Some(&callback),
    };
    let status = run_mission_with(&mission, &planner, &world, 4, &options).unwrap();
    assert_eq!(
        seen.load(Ordering::Relaxed),
        3,
        "resumed after the third decision"
    );
    assert_eq!(status, MissionStatus::Stopped { decisions: 6 });
    // Each frame holds what changed, so six frames take about 6/4 of four frames' bytes
    // (frames of the whole state would take 21/10 of them).
    let grown = std::fs::metadata(&path).unwrap().len() as usize;
    assert!(
        grown > written.len() && 4 * grown < 7 * written.len(),
        "{grown} vs {}",
        written.len()
    );
    let resumed = run_mission(&mission, &planner, &world, 4, Some(&path)).unwrap();
    assert_eq!(resumed, uninterrupted);
    assert!(!path.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
