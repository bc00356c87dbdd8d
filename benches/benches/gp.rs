//! Benchmarks of pmcts-gp: exact fit + predict (peer: `benches/gp_sklearn.py`), the two dense
//! kernels inside it against this core's floating-point peak, adding one sample versus a
//! refit, variance-reduction queries on a 30 x 30 grid, and the sparse GP at n = 20,000.
//!
//! Data come from a deterministic formula shared with the Python peer script (see its
//! docstring): R2 low-discrepancy inputs on [0, 10)^2, a smooth field plus a deterministic
//! "noise" term, and the 30 x 30 grid of cell centres as test points.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BatchSize, BenchmarkId, Criterion, Throughput, criterion_group};
use pmcts_benches::machine::{PEAK_CHAINS, fma_chains};
use pmcts_gp::faer::{self, Mat, Par};
use pmcts_gp::{
    ExactGp, FitOptions, GridPosterior, InducingSelection, Kernel, KernelKind, PredictiveVariance,
    Regressor, SequentialConditioner, SparseConfig, SparseGp,
};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

const PLASTIC: f64 = 1.324_717_957_244_746;
const SIGNAL_VARIANCE: f64 = 1.0;
const LENGTH_SCALE: f64 = 1.5;
const NOISE_VARIANCE: f64 = 0.01;
const GRID_SIDE: usize = 30;

/// Training inputs (row-major) and targets, identical to `training_data` in the peer script.
fn training_data(n: usize) -> (Vec<f64>, Vec<f64>) {
    let a1 = 1.0 / PLASTIC;
    let a2 = 1.0 / (PLASTIC * PLASTIC);
    let mut x = Vec::with_capacity(2 * n);
    let mut y = Vec::with_capacity(n);
    for i in 0..n {
        let k = (i + 1) as f64;
        let px = 10.0 * ((0.5 + a1 * k) % 1.0);
        let py = 10.0 * ((0.5 + a2 * k) % 1.0);
        x.extend_from_slice(&[px, py]);
        y.push(
            (0.7 * px).sin() * (0.5 * py).cos()
                + 0.5 * (-((px - 6.0).powi(2) + (py - 4.0).powi(2)) / 4.0).exp()
                + 0.05 * (97.0 * k).sin(),
        );
    }
    (x, y)
}

/// The 30 x 30 grid of cell centres over [0, 10)^2, row-major points.
fn grid_points() -> Vec<f64> {
    (0..GRID_SIDE * GRID_SIDE)
        .flat_map(|i| {
            [
                ((i % GRID_SIDE) as f64 + 0.5) / 3.0,
                ((i / GRID_SIDE) as f64 + 0.5) / 3.0,
            ]
        })
        .collect()
}

fn kernel() -> Kernel {
    Kernel::isotropic(KernelKind::Rbf, SIGNAL_VARIANCE, LENGTH_SCALE).expect("valid kernel")
}

fn fit(x: &[f64], y: &[f64]) -> ExactGp {
    ExactGp::fit(kernel(), NOISE_VARIANCE, x, 2, y, FitOptions::default()).expect("fit")
}

/// Predictive mean and observation variance at `test`, as scikit-learn's
/// `predict(return_std=True)` reports them.
fn predict_with_variance<R: Regressor>(
    model: &R,
    test: &[f64],
    mean: &mut [f64],
    variance: &mut [f64],
) {
    model
        .predict(test, mean, variance, PredictiveVariance::Observation)
        .expect("predict");
    black_box((mean, variance));
}

/// With `PMCTS_SKLEARN_PEER=1` (or the path of a Python interpreter), runs the scikit-learn
/// peer script on the same sizes first, so both figures come from the same run.
fn run_sklearn_peer() {
    let Ok(setting) = std::env::var("PMCTS_SKLEARN_PEER") else {
        return;
    };
    let python = if setting == "1" {
        "python3".to_string()
    } else {
        setting
    };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/gp_sklearn.py");
    match std::process::Command::new(&python)
        .arg(script)
        .env("OMP_NUM_THREADS", "1")
        .env("OPENBLAS_NUM_THREADS", "1")
        .env("MKL_NUM_THREADS", "1")
        .status()
    {
        Ok(status) if status.success() => {}
        Ok(status) => eprintln!("scikit-learn peer exited with {status}"),
        Err(error) => eprintln!("could not run {python} {script}: {error}"),
    }
}

fn fit_predict(c: &mut Criterion) {
    run_sklearn_peer();
    let test = grid_points();
    let m = test.len() / 2;
    let mut group = c.benchmark_group("gp_fit_predict");
    group.sample_size(10);
    for n in [500usize, 1000, 2000, 5000] {
        let (x, y) = training_data(n);
        group.measurement_time(Duration::from_secs(if n >= 5000 { 30 } else { 8 }));
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
            b.iter(|| {
                let gp = fit(black_box(&x), black_box(&y));
                predict_with_variance(&gp, &test, &mut mean, &mut variance);
            });
        });
    }
    group.finish();
    // The two halves at n = 2000, to see where the time goes.
    let (x, y) = training_data(2000);
    let mut group = c.benchmark_group("gp_parts");
    group.sample_size(10);
    group.bench_function("fit_2000", |b| b.iter(|| fit(black_box(&x), black_box(&y))));
    let gp = fit(&x, &y);
    group.bench_function("predict_900_at_2000", |b| {
        let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
        b.iter(|| {
            predict_with_variance(&gp, &test, &mut mean, &mut variance);
        });
    });
    group.bench_function("predict_mean_900_at_2000", |b| {
        let mut mean = vec![0.0; m];
        b.iter(|| {
            gp.predict_mean(&test, &mut mean).expect("predict");
            black_box(&mean);
        });
    });
    group.finish();
    dense_kernels(c, &x, &test);
}

/// The two `O(n^3)` operations of fit + predict at n = 2000, alone, in GFlop/s (criterion's
/// "elements" are floating-point operations): faer's Cholesky factorisation (`n^3 / 3`) and
/// its triangular solve with the 900 test points' cross-covariances (`n^2 t`). Next to them,
/// this core's peak: independent chains of fused multiply-adds. Together they bound what any
/// exact f64 implementation can reach here.
fn dense_kernels(c: &mut Criterion, x: &[f64], test: &[f64]) {
    let n = x.len() / 2;
    let t = test.len() / 2;
    let kernel = kernel();
    let mut covariance = vec![0.0; n * n];
    kernel
        .cross_covariance(x, x, 2, &mut covariance)
        .expect("covariance");
    let mut noisy = Mat::from_fn(n, n, |i, j| covariance[i + j * n]);
    for i in 0..n {
        noisy[(i, i)] += NOISE_VARIANCE;
    }
    let mut cross = vec![0.0; n * t];
    kernel
        .cross_covariance(x, test, 2, &mut cross)
        .expect("cross-covariance");
    let cross = Mat::from_fn(n, t, |i, j| cross[i + j * n]);
    let cholesky_scratch = faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
        n,
        Par::Seq,
        Default::default(),
    );
    let factorize = |matrix: &mut Mat<f64>| {
        let mut buffer = faer::dyn_stack::MemBuffer::new(cholesky_scratch);
        faer::linalg::cholesky::llt::factor::cholesky_in_place(
            matrix.as_mut(),
            Default::default(),
            Par::Seq,
            faer::dyn_stack::MemStack::new(&mut buffer),
            Default::default(),
        )
        .expect("positive definite");
    };
    let mut factor = noisy.clone();
    factorize(&mut factor);

    let mut group = c.benchmark_group("gp_dense");
    group.sample_size(10);
    group.throughput(Throughput::Elements((n * n * n / 3) as u64));
    group.bench_function("cholesky_2000", |b| {
        b.iter_batched_ref(
            || noisy.clone(),
            |matrix| factorize(matrix),
            BatchSize::LargeInput,
        );
    });
    group.throughput(Throughput::Elements((n * n * t) as u64));
    group.bench_function("triangular_solve_2000x900", |b| {
        b.iter_batched_ref(
            || cross.clone(),
            |rhs| {
                faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                    factor.as_ref(),
                    rhs.as_mut(),
                    Par::Seq,
                );
            },
            BatchSize::LargeInput,
        );
    });
    const CHAIN_ROUNDS: usize = 1 << 20;
    group.throughput(Throughput::Elements(
        (2 * PEAK_CHAINS * CHAIN_ROUNDS) as u64,
    ));
    group.bench_function("fma_peak", |b| {
        b.iter(|| fma_chains(black_box(CHAIN_ROUNDS)));
    });
    group.finish();
}

fn add_sample(c: &mut Criterion) {
    let n = 2000;
    let (x, y) = training_data(n + 1);
    let mut group = c.benchmark_group("gp_add_sample");
    group.sample_size(20);
    let mut base = fit(&x[..2 * n], &y[..n]);
    // Capacity for the new row, as a model kept for a mission would have.
    base.reserve(64);
    group.bench_function("add_one_at_2000", |b| {
        b.iter_batched(
            || base.clone(),
            |mut gp| {
                gp.add_samples(&x[2 * n..], &y[n..]).expect("add");
                gp
            },
            BatchSize::LargeInput,
        );
    });
    // The addition leaves `K^-1 y` to the next mean prediction (one backward solve, O(n^2));
    // this is the addition with that solve paid.
    group.bench_function("add_one_then_predict_mean_at_2000", |b| {
        let mut mean = [0.0];
        b.iter_batched(
            || base.clone(),
            |mut gp| {
                gp.add_samples(&x[2 * n..], &y[n..]).expect("add");
                gp.predict_mean(&[5.0, 5.0], &mut mean).expect("predict");
                (gp, mean[0])
            },
            BatchSize::LargeInput,
        );
    });
    group.bench_function("refit_at_2001", |b| {
        b.iter(|| fit(black_box(&x), black_box(&y)));
    });
    group.finish();
}

fn variance_reduction(c: &mut Criterion) {
    let n = 1000;
    let (x, y) = training_data(n);
    let gp = fit(&x, &y);
    let grid = grid_points();
    let mut group = c.benchmark_group("gp_variance_reduction");
    group.bench_function("grid_posterior_build_n1000_m900", |b| {
        b.iter(|| GridPosterior::new(black_box(&gp), &grid).expect("posterior"));
    });
    let posterior = GridPosterior::new(&gp, &grid).expect("posterior");
    // A trajectory of 10 grid cells: a diagonal-ish path through the grid.
    let path: Vec<usize> = (0..10).map(|j| (3 + j) * GRID_SIDE + 5 + 2 * j).collect();
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 64);
    group.bench_function("k10_grid_points_m900_n1000", |b| {
        b.iter(|| {
            scratch
                .reduction_of_grid_points(black_box(&path))
                .expect("query")
        });
    });
    let off_grid: Vec<[f64; 2]> = (0..10)
        .map(|j| [1.1 + 0.7 * j as f64, 2.3 + 0.45 * j as f64])
        .collect();
    group.bench_function("k10_arbitrary_points_m900_n1000", |b| {
        b.iter(|| {
            scratch.reset();
            let mut total = 0.0;
            for p in &off_grid {
                total += scratch.add_point(black_box(p)).expect("query");
            }
            total
        });
    });
    // One real sample snapped to a grid cell: a rank-one downdate of the 900 x 900 covariance.
    group.bench_function("observe_grid_m900", |b| {
        b.iter_batched(
            || posterior.clone(),
            |mut observed| {
                observed.observe_grid(black_box(455), 0.1).expect("observe");
                observed
            },
            BatchSize::LargeInput,
        );
    });
    group.finish();
}

fn sparse(c: &mut Criterion) {
    let n = 20_000;
    let (x, y) = training_data(n);
    let test = grid_points();
    let m = test.len() / 2;
    let config = SparseConfig {
        n_inducing: 500,
        selection: InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
    };
    // k-means++ inducing points from a fixed seed, then the fit.
    let sparse_fit = || {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        SparseGp::fit(
            kernel(),
            NOISE_VARIANCE,
            &x,
            2,
            &y,
            &config,
            FitOptions::default(),
            &mut rng,
        )
        .expect("sparse fit")
    };
    let mut group = c.benchmark_group("gp_sparse");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("fit_predict_n20000_m500", |b| {
        let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
        b.iter(|| {
            let gp = sparse_fit();
            predict_with_variance(&gp, &test, &mut mean, &mut variance);
        });
    });
    let base = sparse_fit();
    group.bench_function("stream_one_sample_m500", |b| {
        b.iter_batched(
            || base.clone(),
            |mut gp| {
                gp.add_samples(&[4.2, 6.1], &[0.3]).expect("add");
                gp
            },
            BatchSize::LargeInput,
        );
    });
    group.finish();
}

criterion_group!(benches, fit_predict, add_sample, variance_reduction, sparse);
/// Names the machine first, then runs the benchmarks as `criterion_main!` would.
fn main() {
    pmcts_benches::machine::print_machine();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
