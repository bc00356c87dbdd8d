//! How the mission's costs grow: per sample update and per decision against the number of
//! samples `n` (exact and sparse GP), per decision against the planning grid, the
//! full-resolution map, and one whole 10,000-sample mission.
//!
//! Not a criterion benchmark: its fixtures (an exact GP of 20,000 samples takes minutes to
//! factorise) are built once and each quantity is timed over repeated runs with
//! `std::time::Instant`; the output is a Markdown table with the fitted growth exponents.
//!
//! ```text
//! cargo bench -p pmcts-benches --bench scale                 # the cost tables (~10 min)
//! cargo bench -p pmcts-benches --bench scale -- mission      # one 10,000-sample mission
//! cargo bench -p pmcts-benches --bench scale -- quick        # n up to 2,000 only
//! cargo bench -p pmcts-benches --bench scale -- update       # the per-sample update, alone
//!                                                            # and in batches of 3, 5 and 7
//! cargo bench -p pmcts-benches --bench scale -- refit        # the sparse model's refit
//! cargo bench -p pmcts-benches --bench scale -- checkpoint   # what checkpoints cost
//! cargo bench -p pmcts-benches --bench scale -- accuracy DIR # exact and sparse maps from
//!                                                            # the samples of DIR's trials
//! ```
//!
//! Figures in `docs/performance.md`.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use pmcts_experiment::ExperimentConfig;
use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind, SparseGp};
use pmcts_motion::{Pose2, Workspace};
use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig, WorldConfig};
use pmcts_sim::map::posterior_map;
use pmcts_sim::planner::Decider;
use pmcts_sim::primitives::PrimitiveTable;
use pmcts_sim::problem::DecisionInputs;
use pmcts_sim::safety::SafeArea;
use pmcts_sim::{GridSpec, World, run_mission};
use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

const EXTENT: f64 = 20_000.0;
const INDUCING: usize = 1_000;

fn uniform(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// `n` noisy samples of a smooth field along a seeded random walk over the 20 km world (a
/// robot's track rather than scattered points, as in a mission).
fn samples(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let (mut x, mut y, mut heading) = (1_000.0, 1_000.0, 0.7_f64);
    let mut inputs = Vec::with_capacity(2 * n);
    let mut targets = Vec::with_capacity(n);
    for _ in 0..n {
        heading += 0.6 * (uniform(&mut rng) - 0.5);
        x += 200.0 * heading.cos();
        y += 200.0 * heading.sin();
        if !(0.0..EXTENT).contains(&x) || !(0.0..EXTENT).contains(&y) {
            heading += std::f64::consts::PI;
            x = x.clamp(0.0, EXTENT - 1.0);
            y = y.clamp(0.0, EXTENT - 1.0);
        }
        inputs.extend([x, y]);
        let value = (x / 2_300.0).sin() * (y / 3_100.0).cos() + 0.3 * (x * y / 4e7).sin();
        targets.push(value + 0.05 * (uniform(&mut rng) - 0.5));
    }
    (inputs, targets)
}

fn kernel() -> Kernel {
    let gp = MissionConfig::default().gp;
    Kernel::isotropic(KernelKind::Rbf, gp.signal_variance, gp.length_scale).expect("kernel")
}

fn noise() -> f64 {
    MissionConfig::default().gp.noise_variance
}

fn inducing_of(inputs: &[f64]) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    pmcts_gp::select_inducing_points(
        &kernel(),
        inputs,
        2,
        INDUCING,
        pmcts_gp::InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
        &mut rng,
    )
    .expect("inducing points")
}

fn posterior(inputs: &[f64], targets: &[f64], sparse: bool, grid: &GridSpec) -> GridPosterior {
    let centres = grid.centres();
    if sparse {
        let gp = SparseGp::with_inducing(
            kernel(),
            noise(),
            inputs,
            2,
            targets,
            &inducing_of(inputs),
            FitOptions::default(),
        )
        .expect("sparse GP");
        GridPosterior::from_sparse(&gp, &centres).expect("sparse posterior")
    } else {
        let gp = ExactGp::fit(kernel(), noise(), inputs, 2, targets, FitOptions::default())
            .expect("exact GP");
        GridPosterior::new(&gp, &centres).expect("exact posterior")
    }
}

/// Seconds per call of `f`, the median of `runs` runs.
fn seconds(runs: usize, mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let started = Instant::now();
            f();
            started.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

/// Seconds per sample update: `count` observations along the track's continuation, after one
/// untimed observation (which grows the buffers).
fn update_seconds(posterior: &GridPosterior, count: usize) -> f64 {
    let mut posterior = posterior.clone();
    posterior
        .observe_point(&[EXTENT / 2.0, EXTENT / 2.0], 0.1)
        .expect("observe");
    let started = Instant::now();
    for i in 0..count {
        let t = i as f64 / count as f64;
        let point = [5_000.0 + 8_000.0 * t, 15_000.0 - 6_000.0 * t];
        posterior.observe_point(&point, 0.2).expect("observe");
    }
    black_box(&posterior);
    started.elapsed().as_secs_f64() / count as f64
}

/// Seconds per Pareto MCTS decision (500 iterations) on `posterior` over `world`'s planning
/// grid, the median of 7.
fn decision_seconds(world: &World, posterior: &GridPosterior, n: usize) -> f64 {
    let mut mission = MissionConfig {
        sample_budget: n + 1_000,
        ..MissionConfig::default()
    };
    mission.search.iterations = 500;
    let table = PrimitiveTable::new(&mission).expect("primitives");
    let planner_config = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    let mut planner = Decider::new(
        &planner_config.validate().expect("valid"),
        &mission.validate().expect("valid"),
        world.grid(),
    )
    .expect("planner");
    let mut mean = vec![0.0; posterior.n_points()];
    let mut std_dev = vec![0.0; posterior.n_points()];
    let workspace = Workspace::new(0.0, EXTENT, 0.0, EXTENT).expect("workspace");
    let area = SafeArea::new(&table, workspace, world.surroundings().mask).expect("area");
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let pose = Pose2::new(EXTENT / 2.0, EXTENT / 2.0, 0.4);
    seconds(7, || {
        // What a mission does per decision: the planning grid's mean and deviation, then the
        // search.
        posterior.means(&mut mean);
        posterior.std_devs(&mut std_dev);
        let inputs = DecisionInputs {
            table: &table,
            planning: world.planning_grid(),
            area: &area,
            loitered: 0.0,
            posterior,
            mean: &mean,
            std_dev: &std_dev,
            planned: None,
            samples_taken: n,
            sample_budget: mission.sample_budget,
            decision: n / 5,
            started: Instant::now(),
        };
        black_box(planner.decide(&inputs, pose, &mut rng).expect("decision"));
    })
}

fn world(planning: usize) -> World {
    World::build(
        &WorldConfig {
            width: EXTENT,
            height: EXTENT,
            planning_rows: planning,
            planning_cols: planning,
            ..WorldConfig::default()
        }
        .validate()
        .expect("valid"),
        7,
    )
    .expect("world")
}

/// The least-squares slope of `ln y` against `ln x`.
fn exponent(points: &[(f64, f64)]) -> f64 {
    let logs: Vec<(f64, f64)> = points.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let count = logs.len() as f64;
    let (mx, my) = (
        logs.iter().map(|p| p.0).sum::<f64>() / count,
        logs.iter().map(|p| p.1).sum::<f64>() / count,
    );
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

fn cost_tables(sample_counts: &[usize]) {
    let planning = world(30);
    let grid = planning.planning_grid();
    println!("## Cost against the number of samples n (30 x 30 planning grid, M = {INDUCING})\n");
    println!("| n | model | build (s) | update per sample (ms) | decision (ms) |");
    println!("|---:|---|---:|---:|---:|");
    let mut series: [Vec<(f64, f64, f64)>; 2] = [Vec::new(), Vec::new()];
    for &n in sample_counts {
        let (inputs, targets) = samples(n);
        for (index, sparse) in [false, true].into_iter().enumerate() {
            let started = Instant::now();
            let posterior = posterior(&inputs, &targets, sparse, &grid);
            let build = started.elapsed().as_secs_f64();
            let updates = if sparse { 50 } else { 20 };
            let update = update_seconds(&posterior, updates);
            let decision = decision_seconds(&planning, &posterior, n);
            let label = if sparse { "sparse" } else { "exact" };
            println!(
                "| {n} | {label} | {build:.2} | {:.3} | {:.1} |",
                1e3 * update,
                1e3 * decision
            );
            series[index].push((n as f64, update, decision));
        }
    }
    println!();
    for (index, label) in ["exact", "sparse"].into_iter().enumerate() {
        let update: Vec<(f64, f64)> = series[index].iter().map(|p| (p.0, p.1)).collect();
        let decision: Vec<(f64, f64)> = series[index].iter().map(|p| (p.0, p.2)).collect();
        println!(
            "{label}: update ~ n^{:.2}, decision ~ n^{:.2}",
            exponent(&update),
            exponent(&decision)
        );
    }

    println!("\n## Decision against the planning grid (n = 1000, exact)\n");
    println!("| planning grid | cells m | decision (ms) | update per sample (ms) |");
    println!("|---|---:|---:|---:|");
    let (inputs, targets) = samples(1_000);
    let mut by_grid = Vec::new();
    for side in [30, 50, 80] {
        let planning = world(side);
        let posterior = posterior(&inputs, &targets, false, &planning.planning_grid());
        let decision = decision_seconds(&planning, &posterior, 1_000);
        let update = update_seconds(&posterior, 20);
        println!(
            "| {side} x {side} | {} | {:.1} | {:.3} |",
            side * side,
            1e3 * decision,
            1e3 * update
        );
        by_grid.push(((side * side) as f64, decision, update));
    }
    let decision: Vec<(f64, f64)> = by_grid.iter().map(|p| (p.0, p.1)).collect();
    let update: Vec<(f64, f64)> = by_grid.iter().map(|p| (p.0, p.2)).collect();
    println!(
        "\ndecision ~ m^{:.2}, update ~ m^{:.2}",
        exponent(&decision),
        exponent(&update)
    );
}

/// Seconds per sample when the samples come in batches of `batch` (`GridPosterior::
/// observe_points`, a decision's samples in one call): `batches` batches along the track's
/// continuation, after one untimed observation.
fn batch_update_seconds(posterior: &GridPosterior, batches: usize, batch: usize) -> f64 {
    let mut posterior = posterior.clone();
    posterior
        .observe_point(&[EXTENT / 2.0, EXTENT / 2.0], 0.1)
        .expect("observe");
    let count = batches * batch;
    let points: Vec<f64> = (0..count)
        .flat_map(|i| {
            let t = i as f64 / count as f64;
            [5_000.0 + 8_000.0 * t, 15_000.0 - 6_000.0 * t]
        })
        .collect();
    let values = vec![0.2; batch];
    let started = Instant::now();
    for chunk in points.chunks_exact(2 * batch) {
        posterior.observe_points(chunk, &values).expect("observe");
    }
    black_box(&posterior);
    started.elapsed().as_secs_f64() / count as f64
}

/// The per-sample update alone on the 30 x 30 planning grid: sparse at n = 10,000 (M =
/// 1,000) and exact at n = 1,000 and 2,000 one sample at a time (`GridPosterior::
/// observe_point`, [`update_seconds`]), then sparse with the samples in batches of 3, 5 and 7
/// (a decision's 600 to 1,400 m at 200 m, [`batch_update_seconds`]); each the median of
/// [`UPDATE_RUNS`] runs (the spread of the runs alongside).
fn updates() {
    println!("## Update per sample (30 x 30 planning grid, median of {UPDATE_RUNS} runs)\n");
    println!("| model | n | M | samples per run | median (ms) | fastest (ms) | slowest (ms) |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let grid = world(30).planning_grid();
    let mut sparse_posterior = None;
    for (n, sparse) in [(10_000, true), (1_000, false), (2_000, false)] {
        let (inputs, targets) = samples(n);
        let posterior = posterior(&inputs, &targets, sparse, &grid);
        let count = if sparse { 50 } else { 20 };
        let times = update_runs(|| update_seconds(&posterior, count));
        let (label, inducing) = if sparse {
            ("sparse", INDUCING.to_string())
        } else {
            ("exact", "-".to_owned())
        };
        print_update_row(label, n, &inducing, count, &times);
        if sparse {
            sparse_posterior = Some(posterior);
        }
    }
    let posterior = sparse_posterior.expect("the sparse posterior");
    for batch in BATCHES {
        // About 50 samples per run, as one at a time.
        let batches = 50usize.div_ceil(batch);
        let times = update_runs(|| batch_update_seconds(&posterior, batches, batch));
        let label = format!("sparse, batches of {batch}");
        print_update_row(
            &label,
            10_000,
            &INDUCING.to_string(),
            batches * batch,
            &times,
        );
    }
    update_bound(INDUCING, grid.len());
}

/// Runs of the per-sample update timed by [`updates`].
const UPDATE_RUNS: usize = 9;

/// The batch sizes [`updates`] times: a decision's 3 to 7 samples.
const BATCHES: [usize; 3] = [3, 5, 7];

/// [`UPDATE_RUNS`] runs of `seconds_per_sample`, in milliseconds, sorted.
fn update_runs(mut seconds_per_sample: impl FnMut() -> f64) -> Vec<f64> {
    let mut times: Vec<f64> = (0..UPDATE_RUNS)
        .map(|_| 1e3 * seconds_per_sample())
        .collect();
    times.sort_by(f64::total_cmp);
    times
}

/// One row of the table of [`updates`]: the median, fastest and slowest of the sorted `times`.
fn print_update_row(label: &str, n: usize, inducing: &str, count: usize, times: &[f64]) {
    println!(
        "| {label} | {n} | {inducing} | {count} | {:.3} | {:.3} | {:.3} |",
        times[times.len() / 2],
        times[0],
        times[times.len() - 1]
    );
}

/// The memory-traffic bound of the sparse update with `n_inducing` inducing points on `m` grid
/// cells: the bytes one sample reads and writes (`L_uu`'s lower triangle read by the solve for
/// `a`; `L_B`'s read and written by the in-place update and read again by the backward
/// solve; `A_G` read for the grid's cross-covariance; the `m x m` covariance read and
/// written by the downdate) over this machine's read bandwidth from a buffer of the working
/// set's size (the four matrices once each) and from one of a sixteenth of it. Then the same
/// per sample for batches of [`BATCHES`] samples, which share every stream but `L_B`'s:
/// `L_B`'s three triangles per sample, the other streams once per batch.
fn update_bound(n_inducing: usize, m: usize) {
    let triangle = n_inducing * (n_inducing + 1) / 2 * 8;
    let (cross, covariance) = (n_inducing * m * 8, m * m * 8);
    let per_sample = 3 * triangle;
    let shared = triangle + cross + 2 * covariance;
    let bytes = |batch: usize| per_sample as f64 + shared as f64 / batch as f64;
    let working_set = 2 * triangle + cross + covariance;
    let megabytes = |b: f64| b / 1e6;
    println!(
        "\nsparse update: {:.1} MB read or written per sample, working set {:.1} MB",
        megabytes(bytes(1)),
        megabytes(working_set as f64)
    );
    let mut bandwidths = Vec::new();
    for size in [working_set, working_set / 16] {
        let bandwidth = pmcts_benches::machine::read_bandwidth_gbs(size);
        println!(
            "read bandwidth from {:.1} MB: {bandwidth:.1} GB/s, bound {:.2} ms per sample",
            megabytes(size as f64),
            1e3 * bytes(1) / (bandwidth * 1e9)
        );
        bandwidths.push(bandwidth);
    }
    let bandwidth = bandwidths[0];
    for batch in BATCHES {
        println!(
            "batches of {batch}: {:.1} MB per sample ({:.1} MB of L_B, {:.1} MB shared / {batch}), \
             bound {:.2} ms per sample at {bandwidth:.1} GB/s",
            megabytes(bytes(batch)),
            megabytes(per_sample as f64),
            megabytes(shared as f64),
            1e3 * bytes(batch) / (bandwidth * 1e9)
        );
    }
}

/// The sparse model's refit (`scale -- refit`): one evaluation of its evidence bound (the
/// model rebuilt with new hyperparameters, `O(n M^2)`) and of the bound's gradient at
/// n = 2,000, 5,000 and 10,000 with M = 1,000, then a warm refit as a mission makes it past
/// `refit_max_samples` (from the hyperparameters fitted on 10/11 of the samples, at most 5
/// L-BFGS steps, scipy's stopping rules) on all n.
fn refits() {
    use pmcts_gp::HyperparameterSearch;
    println!("## The sparse model's refit (M = {INDUCING})\n");
    println!("| n | bound (s) | gradient (s) | warm refit (s) | evaluations |");
    println!("|---:|---:|---:|---:|---:|");
    for n in [2_000, 5_000, 10_000] {
        let (inputs, targets) = samples(n);
        let inducing = inducing_of(&inputs);
        let build = |kernel: Kernel, noise: f64, count: usize| {
            SparseGp::with_inducing(
                kernel,
                noise,
                &inputs[..2 * count],
                2,
                &targets[..count],
                &inducing,
                FitOptions::default(),
            )
            .expect("sparse GP")
        };
        let bound = seconds(3, || {
            black_box(build(kernel(), noise(), n).log_marginal_likelihood());
        });
        let gp = build(kernel(), noise(), n);
        let mut gradient = [0.0; 3];
        let gradient_time = seconds(3, || {
            gp.log_marginal_likelihood_gradient(&mut gradient)
                .expect("gradient");
        });
        let search = HyperparameterSearch {
            restarts: 0,
            max_iterations: 5,
            relative_tolerance: 2.2e-9,
            gradient_tolerance: 1e-5,
            length_scale_bounds: (200.0, 5_000.0),
            signal_variance_bounds: (1e-3, 10.0),
            noise_variance_bounds: (1e-5, 0.1),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut earlier = build(kernel(), noise(), n * 10 / 11);
        earlier.fit_hyperparameters(&mut rng, &search).expect("fit");
        let mut warm = build(earlier.kernel().clone(), earlier.noise_variance(), n);
        let started = Instant::now();
        let fit = warm.fit_hyperparameters(&mut rng, &search).expect("fit");
        let refit = started.elapsed().as_secs_f64();
        println!(
            "| {n} | {bound:.2} | {gradient_time:.2} | {refit:.1} | {} |",
            fit.n_evaluations
        );
    }
}

fn maps() {
    println!("\n## Full-resolution map (360 x 360 = 129,600 cells)\n");
    println!("| model | centres | mean (s) | mean and std (s) |");
    println!("|---|---:|---:|---:|");
    let planning = world(30).planning_grid();
    let fine = GridSpec::over(360, 360, EXTENT, EXTENT);
    let points = fine.centres();
    let mut mean = vec![0.0; fine.len()];
    let mut std_dev = vec![0.0; fine.len()];
    for (n, sparse) in [(10_000, true), (2_000, false)] {
        let (inputs, targets) = samples(n);
        let posterior = posterior(&inputs, &targets, sparse, &planning);
        let mean_only = seconds(3, || {
            posterior_map(&posterior, &points, &mut mean, None).expect("map");
        });
        let with_std = seconds(1, || {
            posterior_map(&posterior, &points, &mut mean, Some(&mut std_dev)).expect("map");
        });
        let label = if sparse {
            format!("sparse, n = {n}")
        } else {
            format!("exact, n = {n}")
        };
        let centres = if sparse { INDUCING } else { n };
        println!("| {label} | {centres} | {mean_only:.3} | {with_std:.2} |");
    }
}

/// For every trial of the experiment directory `dir` (e.g. the exact condition of
/// `experiment sparse`): the hyperparameters fitted as a mission's refit does (on at most 1,000
/// evenly spaced samples), then the final map of the exact GP and of the sparse GP with 1,000
/// and 500 k-means++ inducing points on the same samples, and each map's RMSE against the
/// ground truth: the sparse model's error on the same data, without the closed loop.
fn accuracy(dir: &Path) {
    let trials = pmcts_experiment::read_trials(dir).expect("the trials of the directory");
    println!(
        "## Exact and sparse maps from the same samples ({})
",
        dir.display()
    );
    println!("| trial | n | exact RMSE | sparse M = 1000 | sparse M = 500 |");
    println!("|---|---:|---:|---:|---:|");
    let mut totals = [0.0; 3];
    for trial in &trials {
        let outcome = &trial.outcome;
        let inputs: Vec<f64> = outcome.samples.iter().flat_map(|s| [s.x, s.y]).collect();
        let targets: Vec<f64> = outcome.samples.iter().map(|s| s.value).collect();
        let n = targets.len();
        let (kernel, noise) = refit(&inputs, &targets, trial.spec.trial_seed);
        let truth = pmcts_eval::GroundTruth::new(&outcome.ground_truth).expect("ground truth");
        let points = outcome.grid.centres();
        let planning = GridSpec::over(30, 30, outcome.grid.x_max, outcome.grid.y_max).centres();
        let model = Model {
            kernel: &kernel,
            noise,
            inputs: &inputs,
            targets: &targets,
        };
        let mut rmse = [0.0; 3];
        for (slot, inducing) in [(0, 0), (1, 1_000), (2, 500)] {
            let posterior = model.posterior(inducing, trial.spec.trial_seed, &planning);
            let mut mean = vec![0.0; outcome.grid.len()];
            posterior_map(&posterior, &points, &mut mean, None).expect("map");
            rmse[slot] = truth
                .metrics_with_fractions(&mean, 0.0, 0.0)
                .expect("metrics")
                .rmse;
            totals[slot] += rmse[slot];
        }
        println!(
            "| {} | {n} | {:.4} | {:.4} | {:.4} |",
            trial.spec.file_stem(),
            rmse[0],
            rmse[1],
            rmse[2]
        );
    }
    let count = trials.len() as f64;
    println!(
        "| mean | | {:.4} | {:.4} ({:+.1}%) | {:.4} ({:+.1}%) |",
        totals[0] / count,
        totals[1] / count,
        100.0 * (totals[1] / totals[0] - 1.0),
        totals[2] / count,
        100.0 * (totals[2] / totals[0] - 1.0)
    );
}

/// The kernel and noise variance a mission's refit would fit to `inputs` and `targets` (on at
/// most 1,000 evenly spaced samples, the mission's hyperparameter search, seeded by `seed`).
fn refit(inputs: &[f64], targets: &[f64], seed: u64) -> (Kernel, f64) {
    let gp = MissionConfig::default().gp;
    let n = targets.len();
    let subset: Vec<usize> = (0..n.min(1_000)).map(|i| i * n / n.min(1_000)).collect();
    let sub_inputs: Vec<f64> = subset
        .iter()
        .flat_map(|&i| [inputs[2 * i], inputs[2 * i + 1]])
        .collect();
    let sub_targets: Vec<f64> = subset.iter().map(|&i| targets[i]).collect();
    let mut fitted = ExactGp::fit(
        kernel(),
        noise(),
        &sub_inputs,
        2,
        &sub_targets,
        FitOptions::default(),
    )
    .expect("exact GP");
    let search = pmcts_gp::HyperparameterSearch {
        restarts: gp.refit_restarts,
        signal_variance_bounds: (gp.signal_variance_bounds[0], gp.signal_variance_bounds[1]),
        length_scale_bounds: (gp.length_scale_bounds[0], gp.length_scale_bounds[1]),
        noise_variance_bounds: (gp.noise_variance_bounds[0], gp.noise_variance_bounds[1]),
        max_iterations: gp.refit_max_iterations,
        ..pmcts_gp::HyperparameterSearch::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let _ = fitted.fit_hyperparameters(&mut rng, &search);
    (fitted.kernel().clone(), fitted.noise_variance())
}

/// A GP's hyperparameters and samples, to fit exactly or sparsely.
struct Model<'a> {
    kernel: &'a Kernel,
    noise: f64,
    inputs: &'a [f64],
    targets: &'a [f64],
}

impl Model<'_> {
    /// The posterior over `planning` of the exact GP (`inducing` = 0) or of the sparse GP with
    /// `inducing` k-means++ inducing points (chosen from `seed`).
    fn posterior(&self, inducing: usize, seed: u64, planning: &[f64]) -> GridPosterior {
        let (kernel, noise, inputs, targets) =
            (self.kernel.clone(), self.noise, self.inputs, self.targets);
        if inducing == 0 {
            let exact = ExactGp::fit(kernel, noise, inputs, 2, targets, FitOptions::default())
                .expect("exact GP");
            return GridPosterior::new(&exact, planning).expect("exact posterior");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let chosen = pmcts_gp::select_inducing_points(
            &kernel,
            inputs,
            2,
            inducing,
            pmcts_gp::InducingSelection::KMeansPlusPlus {
                lloyd_iterations: 0,
            },
            &mut rng,
        )
        .expect("inducing points");
        let sparse = SparseGp::with_inducing(
            kernel,
            noise,
            inputs,
            2,
            targets,
            &chosen,
            FitOptions::default(),
        )
        .expect("sparse GP");
        GridPosterior::from_sparse(&sparse, planning).expect("sparse posterior")
    }
}

/// One 10,000-sample Pareto MCTS mission on the `large` experiment's world.
fn mission() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let path = root.join("experiments/large.toml");
    let text = std::fs::read_to_string(&path).expect("experiments/large.toml");
    let mut config =
        ExperimentConfig::from_toml(&text, "experiments/large.toml", false).expect("config");
    config.resolve_paths(&root);
    let world = World::build(&config.world.validate().expect("valid"), 0)
        .expect("the large world (needs ../shared/data)");
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    };
    let started = Instant::now();
    let outcome = run_mission(
        &config.mission.validate().expect("valid"),
        &planner.validate().expect("valid"),
        &world,
        2019,
        None,
    )
    .expect("mission");
    let wall = started.elapsed().as_secs_f64();
    let last = outcome.decisions.last().expect("decisions");
    let peak = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|status| {
            status
                .lines()
                .find(|line| line.starts_with("VmHWM:"))
                .map(|line| line.trim_start_matches("VmHWM:").trim().to_owned())
        })
        .unwrap_or_else(|| "unknown".to_owned());
    println!(
        "one mission: {} samples, {} decisions, {} estimation cells, final RMSE {:.4}, wall \
         {wall:.1} s, peak resident memory {peak}",
        last.samples,
        outcome.decisions.len(),
        outcome.ground_truth.len(),
        last.rmse
    );
}

/// What checkpoints cost a mission (`scale -- checkpoint`): a lawnmower mission of `n` samples
/// on the default synthetic world with a cheap model (sparse, 50 inducing points, no refits, one
/// metric point), run alternately with a checkpoint after every decision and with none, three
/// times each; the cost per checkpoint is the difference of the medians over the decisions.
/// Then the bytes on disk when the mission stops one decision before its end (the checkpoint
/// file and its append-only log).
fn checkpoints() {
    println!("## Checkpoints (lawnmower, checkpoint after every decision, median of 3 runs)\n");
    println!(
        "| n | decisions | without (s) | with (s) | per checkpoint (ms) | files on disk (kB) |"
    );
    println!("|---:|---:|---:|---:|---:|---:|");
    let world = World::build(&WorldConfig::default().validate().expect("valid"), 0).expect("world");
    let planner = PlannerConfig::Lawnmower {
        name: None,
        spacing: 1_000.0,
    };
    let planner = planner.validate().expect("valid");
    let dir = std::env::temp_dir().join(format!("pmcts-scale-checkpoint-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch directory");
    let checkpoint = dir.join("mission.bin");
    for n in [2_000, 5_000, 10_000] {
        let mut mission = MissionConfig {
            sample_budget: n,
            checkpoint_every: 1,
            metrics_every: n,
            ..MissionConfig::default()
        };
        mission.gp.model = pmcts_sim::config::GpModelKind::Sparse;
        mission.gp.inducing_points = 50;
        mission.gp.refit_every = 0;
        let mission = mission.validate().expect("valid");
        let run = |path: Option<&Path>, stop: Option<usize>| {
            let options = pmcts_sim::MissionOptions {
                checkpoint: path,
                stop_after_decisions: stop,
                on_decision: None,
            };
            let started = Instant::now();
            let status = pmcts_sim::run_mission_with(&mission, &planner, &world, 7, &options)
                .expect("mission");
            (started.elapsed().as_secs_f64(), status)
        };
        let (mut with, mut without) = (Vec::new(), Vec::new());
        let mut decisions = 0;
        for _ in 0..3 {
            let (seconds, status) = run(None, None);
            without.push(seconds);
            if let pmcts_sim::MissionStatus::Finished(outcome) = status {
                decisions = outcome.decisions.len();
            }
            with.push(run(Some(&checkpoint), None).0);
        }
        run(Some(&checkpoint), Some(decisions - 1));
        let bytes: u64 = std::fs::read_dir(&dir)
            .expect("scratch directory")
            .map(|entry| entry.expect("entry").metadata().expect("metadata").len())
            .sum();
        for entry in std::fs::read_dir(&dir).expect("scratch directory") {
            std::fs::remove_file(entry.expect("entry").path()).expect("removable");
        }
        let median = |values: &mut Vec<f64>| {
            values.sort_by(f64::total_cmp);
            values[values.len() / 2]
        };
        let (with, without) = (median(&mut with), median(&mut without));
        println!(
            "| {n} | {decisions} | {without:.2} | {with:.2} | {:.3} | {:.0} |",
            1e3 * (with - without) / decisions as f64,
            bytes as f64 / 1e3
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    pmcts_benches::machine::print_machine();
    // `cargo bench` passes `--bench`; the first other argument picks the part.
    let part = std::env::args()
        .skip(1)
        .find(|argument| !argument.starts_with('-'))
        .unwrap_or_default();
    match part.as_str() {
        "mission" => mission(),
        "quick" => cost_tables(&[1_000, 2_000]),
        "map" => maps(),
        "update" => updates(),
        "refit" => refits(),
        "checkpoint" => checkpoints(),
        "accuracy" => {
            let dir = std::env::args()
                .skip(1)
                .filter(|argument| !argument.starts_with('-'))
                .nth(1)
                .expect("accuracy DIR");
            accuracy(Path::new(&dir));
        }
        "" => {
            cost_tables(&[1_000, 2_000, 5_000, 10_000, 20_000]);
            maps();
        }
        // A filter for the other benchmarks (`cargo bench -p pmcts-benches -- FILTER`).
        other => println!(
            "scale: no part named {other:?} (mission, quick, map, update, refit, checkpoint, accuracy DIR): nothing run"
        ),
    }
}
