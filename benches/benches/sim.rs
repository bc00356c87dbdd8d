//! Benchmarks of pmcts-sim: one planning decision (1000 iterations, 30 x 30 evaluation grid)
//! with 100, 500 and 1000 samples in the GP, and the model updates around it.
//!
//! `cargo bench -p pmcts-benches --bench sim`; figures in `docs/performance.md`.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
use pmcts_motion::{Pose2, Workspace};
use pmcts_sim::config::{
    MissionConfig, ParetoChooser, PlannerConfig, PlanningHorizon, ReturnsKind, WorldConfig,
};
use pmcts_sim::planner::Decider;
use pmcts_sim::primitives::PrimitiveTable;
use pmcts_sim::problem::DecisionInputs;
use pmcts_sim::safety::SafeArea;
use pmcts_sim::world::CellMask;
use pmcts_sim::{GridSpec, World};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

const SAMPLE_COUNTS: [usize; 3] = [100, 500, 1000];

/// The paper's synthetic world (seed 7), `n` noisy samples at seeded random positions, the GP
/// on them (RBF, the mission's default hyperparameters) and its posterior over the grid.
struct Fixture {
    world: World,
    table: PrimitiveTable,
    area: SafeArea,
    mission: MissionConfig,
    posterior: GridPosterior,
    mean: Vec<f64>,
    std_dev: Vec<f64>,
    inputs: Vec<f64>,
    targets: Vec<f64>,
}

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

fn fixture(n_samples: usize) -> Fixture {
    let world =
        World::build(&WorldConfig::default().validate().expect("valid"), 7).expect("default world");
    let mut mission = MissionConfig::default();
    mission.search.iterations = 1000;
    mission.sample_budget = n_samples + 1000;
    let table = PrimitiveTable::new(&mission).expect("default primitives");
    let workspace = Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).expect("workspace");
    let area = SafeArea::new(&table, workspace, None).expect("area");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut inputs = Vec::with_capacity(2 * n_samples);
    let mut targets = Vec::with_capacity(n_samples);
    for _ in 0..n_samples {
        let (x, y) = (10_000.0 * uniform(&mut rng), 10_000.0 * uniform(&mut rng));
        inputs.extend([x, y]);
        targets.push(world.field().value(x, y) + 0.05 * (uniform(&mut rng) - 0.5));
    }
    let gp_config = &mission.gp;
    let kernel = Kernel::isotropic(
        KernelKind::Rbf,
        gp_config.signal_variance,
        gp_config.length_scale,
    )
    .expect("valid kernel");
    let gp = ExactGp::fit(
        kernel,
        gp_config.noise_variance,
        &inputs,
        2,
        &targets,
        FitOptions::default(),
    )
    .expect("GP fit");
    let posterior =
        GridPosterior::new(&gp, &world.planning_grid().centres()).expect("grid posterior");
    let mut mean = vec![0.0; posterior.n_points()];
    let mut std_dev = vec![0.0; posterior.n_points()];
    posterior.means(&mut mean);
    posterior.std_devs(&mut std_dev);
    Fixture {
        world,
        table,
        area,
        mission,
        posterior,
        mean,
        std_dev,
        inputs,
        targets,
    }
}

impl Fixture {
    /// The inputs of a decision at `n_samples` samples (the decision number a mission taking 7
    /// samples per primitive would be at).
    fn inputs(&self, n_samples: usize) -> DecisionInputs<'_> {
        DecisionInputs {
            table: &self.table,
            planning: self.world.planning_grid(),
            area: &self.area,
            loitered: 0.0,
            posterior: &self.posterior,
            mean: &self.mean,
            std_dev: &self.std_dev,
            samples_taken: n_samples,
            sample_budget: self.mission.sample_budget,
            decision: n_samples / 7,
            // An iteration budget never reads the clock.
            started: Instant::now(),
        }
    }
}

fn decision(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim/decision_1000_iterations");
    group.sample_size(20);
    let planners = [
        PlannerConfig::ParetoMcts {
            name: None,
            chooser: ParetoChooser::Uniform,
        },
        PlannerConfig::InformationMcts { name: None },
        PlannerConfig::UcbMcts {
            name: None,
            delta: 0.1,
            beta_scale: 1.0,
        },
    ];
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
    // `_uncached`: the tree-path cache off, as every decision ran before it existed.
    let variants = [
        (
            "tree_plus_rollout_uncached",
            PlanningHorizon::TreePlusRollout,
            ReturnsKind::Total,
        ),
        (
            "samples_20_uncached",
            PlanningHorizon::Samples(20),
            ReturnsKind::Total,
        ),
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
        if label.ends_with("_uncached") {
            planner.set_path_cache_budget(0);
        }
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

criterion_group!(benches, decision, decision_horizons, model_updates);
criterion_main!(benches);
