//! Integration tests of pmcts-gp: golden values from scikit-learn, finite-difference gradient
//! checks, incremental updates against refits, grid variance reduction, batched grid
//! observations, sparse models, the sparse grid posterior, point predictions for maps and the
//! prior mean.

mod abuse;
mod batch;
mod exact;
mod golden;
mod gradients;
mod grid;
mod persistent;
mod planned;
mod predictor;
mod prior_mean;
mod sparse;
mod sparse_grid;

use pmcts_gp::{ExactGp, FitOptions, Kernel, KernelKind};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

/// A uniform draw in `[lo, hi)`.
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
}

/// `n` random 2-D points in `[0, 10)^2` (row-major) and a smooth field with a little noise.
pub fn smooth_data(seed: u64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let x: Vec<f64> = (0..2 * n).map(|_| uniform(&mut rng, 0.0, 10.0)).collect();
    let y: Vec<f64> = x
        .chunks(2)
        .map(|p| field(p[0], p[1]) + 0.05 * uniform(&mut rng, -1.0, 1.0))
        .collect();
    (x, y)
}

/// The smooth test field.
pub fn field(x: f64, y: f64) -> f64 {
    (0.6 * x).sin() * (0.4 * y).cos() + 0.5 * (-((x - 6.0).powi(2) + (y - 4.0).powi(2)) / 4.0).exp()
}

/// A `side x side` grid over `[0, 10]^2`, row-major points.
pub fn grid(side: usize) -> Vec<f64> {
    let step = 10.0 / (side - 1) as f64;
    (0..side * side)
        .flat_map(|i| [(i % side) as f64 * step, (i / side) as f64 * step])
        .collect()
}

pub const KINDS: [KernelKind; 4] = [
    KernelKind::Rbf,
    KernelKind::Matern12,
    KernelKind::Matern32,
    KernelKind::Matern52,
];

/// An exact GP on `smooth_data`.
pub fn fitted(kind: KernelKind, seed: u64, n: usize, noise: f64) -> ExactGp {
    let (x, y) = smooth_data(seed, n);
    let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
    ExactGp::fit(kernel, noise, &x, 2, &y, FitOptions::default()).unwrap()
}

/// Largest absolute difference between two slices.
pub fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}
