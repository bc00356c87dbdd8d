//! Missions beyond the paper's scale: a planning grid apart from the estimation grid, the sparse
//! GP in the loop, bounded refits, metrics at metric points only, and full-resolution maps.

use crate::common::run_valid;
use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind, PredictiveVariance};
use pmcts_sim::config::{
    EstimationGrid, GpModelKind, MissionConfig, ParetoChooser, PlannerConfig, WorldConfig,
};
use pmcts_sim::map::posterior_map;
use pmcts_sim::{GridSpec, MissionOptions, MissionStatus, SimError, World, run_mission};

/// A synthetic world estimated on a 50 x 50 grid and planned on a 20 x 20 one.
fn two_grid_world(seed: u64) -> World {
    let config = WorldConfig {
        planning_rows: 20,
        planning_cols: 20,
        estimation_grid: EstimationGrid::Cells { rows: 50, cols: 50 },
        ..WorldConfig::default()
    };
    World::build(&config.validate().unwrap(), seed).unwrap()
}

/// 150 samples, sparse above 60 samples with 40 inducing points, refits every 3 decisions.
fn sparse_mission() -> MissionConfig {
    let mut mission = MissionConfig {
        sample_budget: 150,
        checkpoint_every: 3,
        metrics_every: 25,
        ..MissionConfig::default()
    };
    mission.search.iterations = 40;
    mission.gp.model = GpModelKind::Sparse;
    mission.gp.inducing_points = 40;
    mission.gp.refit_every = 3;
    mission.gp.refit_min_samples = 10;
    mission.gp.refit_max_iterations = 10;
    mission.gp.refit_max_samples = 80;
    mission
}

/// Outcomes compared in full, NaN metrics included (NaN != NaN under `PartialEq`): `Debug`
/// prints every float exactly.
fn same(a: &pmcts_sim::record::MissionOutcome, b: &pmcts_sim::record::MissionOutcome) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

fn pareto() -> PlannerConfig {
    PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    }
}

#[test]
fn the_planning_and_estimation_grids_are_apart() {
    let world = two_grid_world(3);
    assert_eq!((world.grid().rows, world.grid().cols), (50, 50));
    let planning = world.planning_grid();
    assert_eq!((planning.rows, planning.cols), (20, 20));
    assert_eq!(world.ground_truth().len(), 2_500);

    let mut mission = sparse_mission();
    mission.gp.model = GpModelKind::Exact;
    // The sources' background is zero: with a zero prior the map must improve over this short
    // mission. (The sample-mean prior, the default, follows the samples, which a Pareto planner
    // takes mostly on the sources, so it can predict the background too high early on.)
    mission.gp.prior_mean = pmcts_sim::config::PriorMeanConfig::Zero;
    let outcome = run_valid(&mission, &pareto(), &world, 3);
    // The outcome and its metrics are on the estimation grid.
    assert_eq!(outcome.grid, world.grid());
    assert_eq!(outcome.final_mean.len(), 2_500);
    assert!(outcome.final_mean.iter().all(|v| v.is_finite()));
    let last = outcome.decisions.last().unwrap();
    let first_scored = outcome
        .decisions
        .iter()
        .find(|record| record.rmse.is_finite())
        .unwrap();
    assert!(last.rmse < first_scored.rmse);
}

#[test]
fn metrics_are_computed_at_the_metric_points_and_at_the_end_only() {
    let world = two_grid_world(4);
    let mission = sparse_mission();
    let outcome = run_valid(&mission, &pareto(), &world, 4);
    let mut previous = 0;
    let mut scored = 0;
    for (index, record) in outcome.decisions.iter().enumerate() {
        let last = index + 1 == outcome.decisions.len();
        let crossed = record.samples / 25 > previous / 25;
        previous = record.samples;
        let values = [
            record.rmse,
            record.mae,
            record.hotspot_rmse,
            record.hotspot_mae,
            record.hotspot_fraction,
        ];
        if crossed || last {
            scored += 1;
            assert!(values.iter().all(|v| v.is_finite()), "{record:?}");
        } else {
            assert!(values.iter().all(|v| v.is_nan()), "{record:?}");
        }
    }
    assert_eq!(scored, 150 / 25, "one metric point per 25 samples");
    // The final metrics score the final map.
    let truth = world.scorer();
    let cells: Vec<usize> = outcome
        .samples
        .iter()
        .map(|s| world.grid().cell_of(s.x, s.y))
        .collect();
    let metrics = truth.metrics(&outcome.final_mean, &cells).unwrap();
    let last = outcome.decisions.last().unwrap();
    assert_eq!(metrics.rmse, last.rmse);
    assert_eq!(metrics.hotspot_fraction, last.hotspot_fraction);
}

#[test]
fn a_sparse_mission_is_deterministic_and_resumes_exactly() {
    let world = two_grid_world(5);
    let mission = sparse_mission();
    let planner = pareto();
    let first = run_valid(&mission, &planner, &world, 9);
    let again = run_valid(&mission, &planner, &world, 9);
    assert!(same(&first, &again));
    assert!(first.decisions.iter().any(|record| record.rmse.is_nan()));

    let dir = std::env::temp_dir().join(format!("pmcts-sim-scale-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sparse.ckpt");
    let _ = std::fs::remove_file(&path);
    // Stop late enough that the checkpoint holds a sparse model (more than 40 samples).
    let stop = MissionOptions {
        checkpoint: Some(&path),
        stop_after_decisions: Some(16),
        on_decision: None,
    };
    let status = pmcts_sim::run_mission_with(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        &world,
        9,
        &stop,
    )
    .unwrap();
    assert_eq!(status, MissionStatus::Stopped { decisions: 16 });
    assert!(path.exists());
    let resume = MissionOptions {
        checkpoint: Some(&path),
        ..MissionOptions::default()
    };
    let MissionStatus::Finished(resumed) = pmcts_sim::run_mission_with(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        &world,
        9,
        &resume,
    )
    .unwrap() else {
        panic!("the resumed mission must finish");
    };
    assert!(
        first.decisions[14].samples > 40,
        "the stop is in the sparse part"
    );
    assert!(same(&resumed, &first));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sparse_with_more_inducing_points_than_samples_is_the_exact_mission() {
    // Below M samples VFE with every sample as an inducing point is the exact GP, so the
    // mission keeps the exact one: the outcomes are the same, bit for bit.
    let world = two_grid_world(6);
    let mut mission = sparse_mission();
    mission.gp.inducing_points = mission.sample_budget;
    let sparse = run_valid(&mission, &pareto(), &world, 2);
    mission.gp.model = GpModelKind::Exact;
    let exact = run_valid(&mission, &pareto(), &world, 2);
    assert!(same(&sparse, &exact));
    // With fewer inducing points the model does change.
    mission.gp.model = GpModelKind::Sparse;
    mission.gp.inducing_points = 40;
    let smaller = run_valid(&mission, &pareto(), &world, 2);
    assert_ne!(smaller.final_mean, exact.final_mean);
}

#[test]
fn a_sparse_mission_maps_about_as_well_as_the_exact_one() {
    // Over three seeds, the final RMSE of the sparse loop (100 inducing points for 150
    // samples) stays near the exact loop's; a sparse model that stopped learning between
    // refits, or a broken streaming update, would not.
    let (mut sparse_total, mut exact_total) = (0.0, 0.0);
    for seed in 1..=3 {
        let world = two_grid_world(seed);
        let mut mission = sparse_mission();
        mission.gp.inducing_points = 100;
        let sparse = run_valid(&mission, &pareto(), &world, seed);
        mission.gp.model = GpModelKind::Exact;
        let exact = run_valid(&mission, &pareto(), &world, seed);
        sparse_total += sparse.decisions.last().unwrap().rmse;
        exact_total += exact.decisions.last().unwrap().rmse;
    }
    println!(
        "mean final RMSE: sparse {} exact {}",
        sparse_total / 3.0,
        exact_total / 3.0
    );
    assert!(
        (sparse_total - exact_total).abs() <= 0.2 * exact_total,
        "sparse {sparse_total} vs exact {exact_total} (sums over 3 seeds)"
    );
}

#[test]
fn the_gp_keys_are_checked_before_a_mission_starts() {
    let world = two_grid_world(1);
    type Edit = fn(&mut MissionConfig);
    let cases: &[(Edit, &str, &str)] = &[
        (
            |m| m.gp.inducing_points = 151,
            "mission.gp.inducing_points",
            "must be <= mission.sample_budget (150)",
        ),
        (
            |m| m.gp.inducing_points = 0,
            "mission.gp.inducing_points",
            "got 0",
        ),
        (
            |m| m.gp.refit_growth = 0.9,
            "mission.gp.refit_growth",
            "got 0.9",
        ),
        (
            |m| m.gp.refit_max_samples = 1,
            "mission.gp.refit_max_samples",
            "got 1",
        ),
    ];
    for (edit, key, message) in cases {
        let mut mission = sparse_mission();
        edit(&mut mission);
        let outcome = mission
            .validate()
            .and_then(|mission| run_mission(&mission, &pareto().validate()?, &world, 1, None));
        match outcome.unwrap_err() {
            SimError::InvalidConfig { key: found, reason } => {
                assert_eq!(found, *key);
                assert!(reason.contains(message), "{key}: {reason}");
            }
            other => panic!("{key}: expected InvalidConfig, got {other:?}"),
        }
    }
    // More inducing points than samples is fine for "auto": it never switches.
    let mut mission = sparse_mission();
    mission.gp.model = GpModelKind::Auto;
    mission.gp.inducing_points = 1_000;
    assert!(
        run_mission(
            &mission.validate().unwrap(),
            &pareto().validate().unwrap(),
            &world,
            1,
            None
        )
        .is_ok()
    );
}

#[test]
fn a_posterior_map_equals_the_gp_prediction_at_any_thread_count() {
    let kernel = Kernel::isotropic(KernelKind::Matern52, 0.5, 900.0).unwrap();
    let inputs: Vec<f64> = (0..60)
        .flat_map(|i| {
            let t = i as f64 / 60.0;
            [
                5_000.0 + 3_000.0 * (6.0 * t).cos(),
                5_000.0 + 3_000.0 * (6.0 * t).sin(),
            ]
        })
        .collect();
    let targets: Vec<f64> = inputs
        .chunks(2)
        .map(|p| (p[0] / 1_500.0).sin() * (p[1] / 2_000.0).cos())
        .collect();
    let gp = ExactGp::fit(kernel, 0.01, &inputs, 2, &targets, FitOptions::default()).unwrap();
    let planning = GridSpec::over(10, 10, 10_000.0, 10_000.0);
    let posterior = GridPosterior::new(&gp, &planning.centres()).unwrap();
    // 1,850 cells: several blocks, the last one partial.
    let fine = GridSpec::over(37, 50, 10_000.0, 10_000.0);
    let points = fine.centres();
    let n = fine.len();
    let (mut mean, mut std_dev) = (vec![0.0; n], vec![0.0; n]);
    posterior_map(&posterior, &points, &mut mean, Some(&mut std_dev)).unwrap();
    let (mut expected_mean, mut expected_variance) = (vec![0.0; n], vec![0.0; n]);
    gp.predict(
        &points,
        &mut expected_mean,
        &mut expected_variance,
        PredictiveVariance::Latent,
    )
    .unwrap();
    for cell in 0..n {
        assert!(
            (mean[cell] - expected_mean[cell]).abs() < 1e-9,
            "cell {cell}"
        );
        let expected_std = expected_variance[cell].max(0.0).sqrt();
        assert!((std_dev[cell] - expected_std).abs() < 1e-6, "cell {cell}");
    }
    // The same bits on one thread.
    let single = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut one_thread = vec![0.0; n];
    single
        .install(|| posterior_map(&posterior, &points, &mut one_thread, None))
        .unwrap();
    assert_eq!(
        one_thread.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        mean.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
    // Mismatched lengths are errors.
    assert!(posterior_map(&posterior, &points[..3], &mut mean, None).is_err());
}

/// Drives an online planner with `mission` over a smooth field for `decisions` decisions,
/// applying every model update; returns the state after each update that rebuilt the model:
/// `(samples, hyperparameters, inducing points)`.
fn model_history(
    mission: &MissionConfig,
    decisions: usize,
) -> Vec<(
    Vec<pmcts_sim::record::Sample>,
    pmcts_sim::online::Hyperparameters,
    Vec<[f64; 2]>,
)> {
    use pmcts_sim::online::{ModelUpdate, OnlinePlanner};
    let area = GridSpec::over(20, 20, 10_000.0, 10_000.0);
    let mut online = OnlinePlanner::new(
        &mission.validate().unwrap(),
        &pareto().validate().unwrap(),
        area,
        None,
        11,
    )
    .unwrap();
    let mut pose = pmcts_motion::Pose2::new(1_000.0, 1_000.0, 0.8);
    let mut history = Vec::new();
    for _ in 0..decisions {
        let update = online.update_model().unwrap();
        if matches!(update, ModelUpdate::Applied | ModelUpdate::RefitFailed(_)) {
            let state = online.state();
            history.push((
                state.samples().to_vec(),
                state.hyperparameters(),
                state.inducing_points().to_vec(),
            ));
        }
        let plan = online.plan(pose).unwrap();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points
            .iter()
            .map(|p| (p[0] / 1_700.0).sin() * (p[1] / 2_300.0).cos())
            .collect();
        online.observe(&points, &values).unwrap();
        pose = plan.path.end();
    }
    history
}

/// A sparse mission (40 inducing points above 40 samples) whose refits past 60 samples follow
/// `long_refit`, refitting at every decision.
fn long_refit_mission(long_refit: pmcts_sim::config::LongRefit) -> MissionConfig {
    let mut mission = sparse_mission();
    mission.sample_budget = 400;
    mission.gp.refit_every = 1;
    mission.gp.refit_max_samples = 60;
    mission.gp.refit_growth = 1.0;
    mission.gp.long_refit = long_refit;
    mission
}

/// The exact GP's log marginal likelihood of `samples` under `h`, with the mission's prior mean.
fn exact_likelihood(
    samples: &[pmcts_sim::record::Sample],
    h: pmcts_sim::online::Hyperparameters,
) -> f64 {
    let x: Vec<f64> = samples.iter().flat_map(|s| [s.x, s.y]).collect();
    let y: Vec<f64> = samples.iter().map(|s| s.value).collect();
    let kernel = Kernel::isotropic(KernelKind::Rbf, h.signal_variance, h.length_scale).unwrap();
    let options = FitOptions {
        prior_mean: pmcts_gp::PriorMean::SampleMean,
        ..FitOptions::default()
    };
    ExactGp::fit(kernel, h.noise_variance, &x, 2, &y, options)
        .unwrap()
        .log_marginal_likelihood()
}

#[test]
fn warm_refits_on_a_subset_keep_the_inducing_points_and_climb_the_subsets_likelihood() {
    use pmcts_sim::config::{LongRefit, RefitObjective};
    let mission = long_refit_mission(LongRefit::Warm);
    assert_eq!(mission.gp.long_refit_objective, RefitObjective::Subset);
    let limit = mission.gp.refit_max_samples;
    let history = model_history(&mission, 45);
    let sparse: Vec<_> = history.iter().filter(|h| !h.2.is_empty()).collect();
    let (mut long_refits, mut moved_hyperparameters) = (0, 0);
    for pair in sparse.windows(2) {
        let (samples, old, new) = (&pair[1].0, pair[0].1, pair[1].1);
        if samples.len() <= limit {
            continue;
        }
        long_refits += 1;
        moved_hyperparameters += usize::from(old != new);
        let moved = pair[0]
            .2
            .iter()
            .zip(&pair[1].2)
            .filter(|(a, b)| a != b)
            .count();
        assert!(moved <= 2, "{moved} points moved at one refit");
        // The search climbed the exact likelihood of `limit` evenly spaced samples from the
        // previous values: that likelihood does not fall.
        let n = samples.len();
        let subset: Vec<_> = (0..limit).map(|i| samples[i * n / limit]).collect();
        let (before, after) = (
            exact_likelihood(&subset, old),
            exact_likelihood(&subset, new),
        );
        assert!(
            after >= before - 1e-9 * before.abs(),
            "{old:?} -> {new:?}: {before} -> {after}"
        );
    }
    assert!(
        long_refits >= 10,
        "{long_refits} refits past {limit} samples"
    );
    assert!(
        moved_hyperparameters > 0,
        "no long refit changed the hyperparameters"
    );
}

#[test]
fn warm_refits_on_the_bound_keep_the_inducing_points_and_climb_the_sparse_bound() {
    use pmcts_sim::config::{LongRefit, RefitObjective};
    let mut mission = long_refit_mission(LongRefit::Warm);
    mission.gp.long_refit_objective = RefitObjective::Bound;
    let history = model_history(&mission, 45);
    let sparse: Vec<_> = history.iter().filter(|h| !h.2.is_empty()).collect();
    assert!(sparse.len() >= 10, "{} sparse rebuilds", sparse.len());
    let max_moves = (0.05_f64 * 40.0).ceil() as usize;
    let (mut moved_total, mut long_refits) = (0, 0);
    for pair in sparse.windows(2) {
        let (before, after) = (&pair[0].2, &pair[1].2);
        let moved = before.iter().zip(after).filter(|(a, b)| a != b).count();
        assert!(moved <= max_moves, "{moved} points moved at one refit");
        moved_total += moved;
        if pair[1].0.len() <= 60 {
            // Up to `refit_max_samples` the refit searches the exact likelihood with restarts.
            continue;
        }
        long_refits += 1;
        // Past them the refit maximised the sparse model's own bound over all its samples, from the
        // previous values: the bound with the inducing points it used does not fall.
        let (samples, old, new) = (&pair[1].0, pair[0].1, pair[1].1);
        let bound = |h: pmcts_sim::online::Hyperparameters| {
            let x: Vec<f64> = samples.iter().flat_map(|s| [s.x, s.y]).collect();
            let y: Vec<f64> = samples.iter().map(|s| s.value).collect();
            let z: Vec<f64> = before.iter().flatten().copied().collect();
            let kernel = Kernel::isotropic(KernelKind::Rbf, h.signal_variance, h.length_scale);
            let options = FitOptions {
                prior_mean: pmcts_gp::PriorMean::SampleMean,
                ..FitOptions::default()
            };
            pmcts_gp::SparseGp::with_inducing(
                kernel.unwrap(),
                h.noise_variance,
                &x,
                2,
                &y,
                &z,
                options,
            )
            .unwrap()
            .log_marginal_likelihood()
        };
        assert!(
            bound(new) >= bound(old) - 1e-6 * bound(old).abs(),
            "{old:?} -> {new:?}"
        );
    }
    assert!(long_refits >= 10, "{long_refits} refits past 60 samples");
    assert!(moved_total > 0, "the points never followed the robot");
}

#[test]
fn afresh_refits_choose_new_inducing_points_every_time() {
    use pmcts_sim::config::LongRefit;
    // The default since the registered comparison of experiments/poam-refits.toml.
    assert_eq!(MissionConfig::default().gp.long_refit, LongRefit::Afresh);
    let history = model_history(&long_refit_mission(LongRefit::Afresh), 30);
    let sparse: Vec<_> = history.iter().filter(|h| !h.2.is_empty()).collect();
    assert!(sparse.len() >= 5);
    for pair in sparse.windows(2) {
        let moved = pair[0]
            .2
            .iter()
            .zip(&pair[1].2)
            .filter(|(a, b)| a != b)
            .count();
        assert!(moved > 20, "only {moved} of 40 points changed");
    }
}
