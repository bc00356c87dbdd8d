//! Benchmarks of pmcts-sim: one planning decision (1000 iterations, 30 x 30 evaluation grid)
//! with 100, 500 and 1000 samples in the GP, the model updates around it, and one robot's
//! decision alone and with three teammates' announced plans.
//!
//! `cargo bench -p pmcts-benches --bench sim`; figures in `docs/performance.md`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group};
use pmcts_benches::decision::{fixture, mcts_planners};
use pmcts_core::search::Budget;
use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
use pmcts_motion::{Pose2, Workspace};
use pmcts_sim::GridSpec;
use pmcts_sim::config::{ParetoChooser, PlannerConfig, PlanningHorizon, ReturnsKind};
use pmcts_sim::online::{OnlinePlanner, TeamSettings};
use pmcts_sim::planner::Decider;
use pmcts_sim::primitives::PrimitiveTable;
use pmcts_sim::problem::DecisionInputs;
use pmcts_sim::safety::SafeArea;
use pmcts_sim::world::CellMask;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

const SAMPLE_COUNTS: [usize; 3] = [100, 500, 1000];

fn decision(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim/decision_1000_iterations");
    group.sample_size(20);
    let planners = mcts_planners();
    for n_samples in SAMPLE_COUNTS {
        let fixture = fixture(n_samples);
        for planner_config in &planners {
            if n_samples != 1000 && !matches!(planner_config, PlannerConfig::ParetoMcts { .. }) {
                continue;
            }
            let mut planner = Decider::new(
                &planner_config.validate().expect("valid"),
                &fixture.mission.validate().expect("valid"),
                fixture.world.grid(),
            )
            .expect("planner");
            let mut rng = ChaCha8Rng::seed_from_u64(3);
            let inputs = fixture.inputs(n_samples);
            let pose = Pose2::new(5_000.0, 5_000.0, 0.4);
            group.bench_function(
                BenchmarkId::new(planner_config.label(), n_samples),
                |bencher| {
                    bencher.iter(|| {
                        black_box(planner.decide(&inputs, pose, &mut rng).expect("decision"))
                    })
                },
            );
            if n_samples == 1000 {
                // The same decision in a world of 45% land (a western coast and six islands):
                // every check point with its clearance, the loiter-circle lookahead.
                let coast = coastal_area(&fixture.table);
                let inputs = DecisionInputs {
                    area: &coast,
                    ..fixture.inputs(n_samples)
                };
                let label = format!("{}_coastal", planner_config.label());
                group.bench_function(BenchmarkId::new(label, n_samples), |bencher| {
                    bencher.iter(|| {
                        black_box(planner.decide(&inputs, pose, &mut rng).expect("decision"))
                    })
                });
            }
        }
    }
    group.finish();
}

/// The paper's 10 km square with land: the western 10 of 30 columns and six islands of
/// radius 2-3 cells (333 m cells), away from the centre where the decisions start.
fn coastal_area(table: &PrimitiveTable) -> SafeArea {
    let grid = GridSpec::over(30, 30, 10_000.0, 10_000.0);
    let islands = [
        (5, 15, 3),
        (25, 14, 3),
        (6, 25, 2),
        (24, 26, 2),
        (15, 26, 2),
        (12, 20, 2),
    ];
    let allowed: Vec<bool> = (0..grid.len())
        .map(|cell| {
            let (row, col) = ((cell / 30) as i64, (cell % 30) as i64);
            col >= 10
                && islands
                    .iter()
                    .all(|&(r, c, size)| (row - r).abs() + (col - c).abs() > size)
        })
        .collect();
    let mask = CellMask::new(grid, allowed).expect("mask");
    let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).expect("workspace");
    SafeArea::new(table, workspace, Some(&mask)).expect("coastal area")
}

/// The Pareto MCTS decision at 1000 samples under each planning horizon, in one run, so that the
/// fixed horizons can be compared with the old tree-plus-rollout one on the same machine.
fn decision_horizons(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim/decision_horizon_pareto_1000_iterations_n1000");
    group.sample_size(20);
    let fixture = fixture(1000);
    let planner_config = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    // `tree_plus_rollout`: the decision's horizon before the fixed horizons, for comparison.
    let variants = [
        (
            "tree_plus_rollout",
            PlanningHorizon::TreePlusRollout,
            ReturnsKind::Total,
        ),
        (
            "primitives_4",
            PlanningHorizon::Primitives(4),
            ReturnsKind::Total,
        ),
        (
            "primitives_4_per_sample",
            PlanningHorizon::Primitives(4),
            ReturnsKind::PerSample,
        ),
        (
            "samples_20",
            PlanningHorizon::Samples(20),
            ReturnsKind::Total,
        ),
    ];
    for (label, horizon, returns) in variants {
        let mut mission = fixture.mission.clone();
        mission.search.horizon = horizon;
        mission.search.returns = returns;
        let mut planner = Decider::new(
            &planner_config.validate().expect("valid"),
            &mission.validate().expect("valid"),
            fixture.world.grid(),
        )
        .expect("planner");
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let inputs = fixture.inputs(1000);
        let pose = Pose2::new(5_000.0, 5_000.0, 0.4);
        group.bench_function(label, |bencher| {
            bencher.iter(|| black_box(planner.decide(&inputs, pose, &mut rng).expect("decision")))
        });
    }
    // The default decision under the rules before the controls of issue 18: no dead-end
    // lookahead without a mask, so that the cost of the lookahead shows in the same run.
    let mut area = fixture.area.clone();
    area.set_lookahead(false);
    let mut planner = Decider::new(
        &planner_config.validate().expect("valid"),
        &fixture.mission.validate().expect("valid"),
        fixture.world.grid(),
    )
    .expect("planner");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let inputs = DecisionInputs {
        area: &area,
        ..fixture.inputs(1000)
    };
    let pose = Pose2::new(5_000.0, 5_000.0, 0.4);
    group.bench_function("samples_20_without_lookahead", |bencher| {
        bencher.iter(|| black_box(planner.decide(&inputs, pose, &mut rng).expect("decision")))
    });
    group.finish();
}

fn model_updates(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim/model");
    group.sample_size(10);
    for n_samples in SAMPLE_COUNTS {
        let fixture = fixture(n_samples);
        let grid = fixture.world.planning_grid().centres();
        let gp_config = &fixture.mission.gp;
        // The rebuild after a refit: fit the GP and compute the grid posterior.
        group.bench_function(
            BenchmarkId::new("rebuild_posterior", n_samples),
            |bencher| {
                bencher.iter(|| {
                    let kernel = Kernel::isotropic(
                        KernelKind::Rbf,
                        gp_config.signal_variance,
                        gp_config.length_scale,
                    )
                    .expect("kernel");
                    let gp = ExactGp::fit(
                        kernel,
                        gp_config.noise_variance,
                        &fixture.inputs,
                        2,
                        &fixture.targets,
                        FitOptions::default(),
                    )
                    .expect("fit");
                    black_box(GridPosterior::new(&gp, &grid).expect("posterior"))
                })
            },
        );
        // One real sample between refits: a rank-one update of the grid posterior. A fresh
        // clone has no spare capacity, so each batch first observes one sample untimed (during
        // a mission the buffers grow geometrically and copying them is amortised), then times
        // a run of observations.
        let points: Vec<[f64; 2]> = (0..32)
            .map(|i| [300.0 * i as f64 + 150.0, 9_000.0 - 250.0 * i as f64])
            .collect();
        group.bench_function(BenchmarkId::new("observe_point", n_samples), |bencher| {
            bencher.iter_custom(|iterations| {
                let mut total = Duration::ZERO;
                let mut done = 0;
                while done < iterations {
                    let mut posterior = fixture.posterior.clone();
                    posterior
                        .observe_point(&[1_234.0, 8_765.0], 0.1)
                        .expect("observe");
                    let chunk = (iterations - done).min(points.len() as u64);
                    let started = Instant::now();
                    for point in &points[..chunk as usize] {
                        posterior.observe_point(point, 0.2).expect("observe");
                    }
                    total += started.elapsed();
                    black_box(&posterior);
                    done += chunk;
                }
                total
            })
        });
    }
    group.finish();
}

/// One robot's decision (Pareto MCTS, default mission, 1000 iterations, 30 x 30, 300 samples)
/// alone and holding three teammates' announced plans: issue's target is at most 20% slower.
fn team_decision(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim/team_decision");
    group.sample_size(20);
    let mission = pmcts_sim::config::MissionConfig::default()
        .validate()
        .expect("valid");
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    }
    .validate()
    .expect("valid");
    let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
    let settings = TeamSettings {
        plan_lifetime: usize::MAX,
        ..TeamSettings::default()
    };
    let field = |p: &[f64; 2]| (p[0] / 1_500.0).sin() * (p[1] / 2_300.0).cos();
    let make = |seed: u64| {
        let mut online = OnlinePlanner::new(&mission, &planner, area, None, seed).expect("planner");
        // A deadline-bound budget keeps refits out of the timed plans.
        let budget = Budget::iterations_and_time(1000, Duration::from_secs(3600));
        online.set_budget(budget).expect("budget");
        online.join_team(seed as u32, settings).expect("team");
        online
    };
    let points: Vec<[f64; 2]> = (0..300)
        .map(|i| {
            let t = i as f64 * 0.37;
            [
                5_000.0 + 3_500.0 * t.sin(),
                5_000.0 + 3_500.0 * (1.3 * t).cos(),
            ]
        })
        .collect();
    let values: Vec<f64> = points.iter().map(field).collect();
    let mut lone = make(0);
    lone.observe(&points, &values).expect("observe");
    let mut teamed = make(0);
    teamed.observe(&points, &values).expect("observe");
    for (robot, start) in [
        (1, [2_500.0, 2_500.0]),
        (2, [7_500.0, 2_500.0]),
        (3, [5_000.0, 7_500.0]),
    ] {
        let mut mate = make(robot);
        let plan = mate
            .plan(Pose2::new(start[0], start[1], 0.5))
            .expect("plan");
        teamed
            .teammate_plan(&mate.announce(&plan).expect("announce"))
            .expect("held");
    }
    let held: usize = teamed.teammate_plans().map(|p| p.points.len()).sum();
    println!("team decision: 3 teammates' plans hold {held} points");
    let pose = Pose2::new(5_000.0, 5_000.0, 0.4);
    group.bench_function("alone", |bencher| {
        bencher.iter(|| black_box(lone.plan(pose).expect("decision")))
    });
    group.bench_function("with_3_teammates_plans", |bencher| {
        bencher.iter(|| black_box(teamed.plan(pose).expect("decision")))
    });
    group.finish();
}

criterion_group!(
    benches,
    decision,
    decision_horizons,
    model_updates,
    team_decision
);
/// Names the machine first, then runs the benchmarks as `criterion_main!` would.
fn main() {
    pmcts_benches::machine::print_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
