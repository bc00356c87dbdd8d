//! A decision's samples in one call ([`GridPosterior::observe_points`]): bit for bit the
//! posterior of one [`GridPosterior::observe_point`] per sample in order, for both back ends,
//! both prior means that matter (zero and the followed sample mean), points at grid cells and
//! off the grid, batches of 1 to 20; and all or nothing when any sample of a batch is bad.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, GridPosterior, Kernel, KernelKind, PriorMean, SparseGp,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{field, grid, smooth_data, uniform};

/// Side of the test grid over `[0, 10]^2`.
const SIDE: usize = 7;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Backend {
    Exact,
    Sparse,
}

/// A posterior over the test grid: an exact GP on 30 samples, or a sparse one on 60 with 20
/// inducing points, with the prior mean `prior_mean` (its offset followed when it is the
/// sample mean).
fn posterior(backend: Backend, prior_mean: PriorMean) -> GridPosterior {
    let options = FitOptions {
        prior_mean,
        ..FitOptions::default()
    };
    let kernel = Kernel::ard(KernelKind::Matern52, 0.7, &[1.8, 2.4]).unwrap();
    let points = grid(SIDE);
    match backend {
        Backend::Exact => {
            let (x, y) = smooth_data(71, 30);
            let gp = ExactGp::fit(kernel, 0.02, &x, 2, &y, options).unwrap();
            GridPosterior::new(&gp, &points).unwrap()
        }
        Backend::Sparse => {
            let (x, y) = smooth_data(72, 60);
            let gp = SparseGp::with_inducing(kernel, 0.02, &x, 2, &y, &x[..40], options).unwrap();
            GridPosterior::from_sparse(&gp, &points).unwrap()
        }
    }
}

/// Where the samples of a batch lie.
#[derive(Clone, Copy, Debug)]
enum Placement {
    /// At grid cells (observed by their coordinates).
    GridCells,
    /// Anywhere in the square.
    OffGrid,
}

/// `k` samples of the field (row-major points, values), placed as asked.
fn batch(k: usize, placement: Placement, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cells = grid(SIDE);
    let x: Vec<f64> = match placement {
        Placement::GridCells => (0..k)
            .flat_map(|i| {
                let cell = (5 * i + 3) % (SIDE * SIDE);
                [cells[2 * cell], cells[2 * cell + 1]]
            })
            .collect(),
        Placement::OffGrid => (0..2 * k).map(|_| uniform(&mut rng, 0.0, 10.0)).collect(),
    };
    let y = x
        .chunks(2)
        .map(|p| field(p[0], p[1]) + 0.05 * uniform(&mut rng, -1.0, 1.0))
        .collect();
    (x, y)
}

/// Everything a caller can read of a posterior, as bits: the grid means, variances, the whole
/// covariance, the offset and scale, the number of samples, and the predictor's means and
/// variances at a few points (which read the back end's factors and whitened targets).
fn state_bits(posterior: &GridPosterior) -> Vec<u64> {
    let m = posterior.n_points();
    let mut values = vec![0.0; m];
    posterior.means(&mut values);
    let mut variances = vec![0.0; m];
    posterior.variances(&mut variances);
    values.extend(variances);
    for index in 0..m {
        let mut column = vec![0.0; m];
        posterior.covariance_column(index, &mut column).unwrap();
        values.extend(column);
    }
    let (offset, scale) = posterior.output_transform();
    values.extend([offset, scale, posterior.n_conditioning() as f64]);
    let probes = [0.3, 9.1, 4.4, 4.6, 7.7, 1.2, 5.5, 5.5];
    let (mut point_mean, mut point_variance) = ([0.0; 4], [0.0; 4]);
    posterior
        .predictor()
        .mean_and_variance(&probes, &mut point_mean, &mut point_variance)
        .unwrap();
    values.extend(point_mean);
    values.extend(point_variance);
    values.iter().map(|v| v.to_bits()).collect()
}

/// Observes the batch in one call on one copy of `start` and one sample at a time on another,
/// then a later observation off the grid and one at a grid cell on both; asserts the same bits
/// after each step.
fn assert_batch_is_sequential(start: &GridPosterior, x: &[f64], y: &[f64], context: &str) {
    let (mut batched, mut sequential) = (start.clone(), start.clone());
    batched.observe_points(x, y).unwrap();
    for (point, &value) in x.chunks(2).zip(y) {
        sequential.observe_point(point, value).unwrap();
    }
    assert_eq!(
        batched.n_conditioning(),
        start.n_conditioning() + y.len(),
        "{context}"
    );
    assert!(
        state_bits(&batched) == state_bits(&sequential),
        "{context}: the batch"
    );
    for posterior in [&mut batched, &mut sequential] {
        posterior.observe_point(&[3.3, 6.1], 0.4).unwrap();
        posterior.observe_grid(11, -0.2).unwrap();
    }
    assert!(
        state_bits(&batched) == state_bits(&sequential),
        "{context}: the observations after it"
    );
}

#[test]
fn a_batch_gives_the_bits_of_its_samples_observed_one_by_one() {
    for backend in [Backend::Exact, Backend::Sparse] {
        for prior_mean in [PriorMean::Zero, PriorMean::SampleMean] {
            let start = posterior(backend, prior_mean);
            for (k, placement) in [1, 2, 3, 7, 20]
                .into_iter()
                .flat_map(|k| [(k, Placement::GridCells), (k, Placement::OffGrid)])
            {
                let (x, y) = batch(k, placement, k as u64);
                let context = format!("{backend:?}, {prior_mean:?}, k = {k}, {placement:?}");
                assert_batch_is_sequential(&start, &x, &y, &context);
            }
        }
    }
}

#[test]
fn an_explicit_noise_and_an_empty_batch_are_those_of_single_samples() {
    for backend in [Backend::Exact, Backend::Sparse] {
        let start = posterior(backend, PriorMean::SampleMean);
        let (x, y) = batch(4, Placement::OffGrid, 5);
        let (mut batched, mut sequential) = (start.clone(), start.clone());
        batched.observe_points_with_noise(&x, &y, 0.3).unwrap();
        for (point, &value) in x.chunks(2).zip(&y) {
            sequential
                .observe_point_with_noise(point, value, 0.3)
                .unwrap();
        }
        assert!(
            state_bits(&batched) == state_bits(&sequential),
            "{backend:?}"
        );
        let mut empty = start.clone();
        empty.observe_points(&[], &[]).unwrap();
        assert!(
            state_bits(&empty) == state_bits(&start),
            "{backend:?}: empty"
        );
    }
}

/// Asserts that `result` is `expected` and that `posterior` still has the bits of `before`.
fn assert_refused(
    result: Result<(), GpError>,
    expected: GpError,
    posterior: &GridPosterior,
    before: &GridPosterior,
    context: &str,
) {
    assert_eq!(result, Err(expected), "{context}");
    assert!(
        state_bits(posterior) == state_bits(before),
        "{context}: the posterior changed"
    );
}

#[test]
fn a_bad_sample_anywhere_in_a_batch_changes_nothing() {
    for backend in [Backend::Exact, Backend::Sparse] {
        for prior_mean in [PriorMean::Zero, PriorMean::SampleMean] {
            let before = posterior(backend, prior_mean);
            let mut posterior = before.clone();
            let (x, y) = batch(5, Placement::OffGrid, 9);
            for position in 0..5 {
                let context = format!("{backend:?}, {prior_mean:?}, sample {position}");
                let mut bad_values = y.clone();
                bad_values[position] = f64::NAN;
                let result = posterior.observe_points(&x, &bad_values);
                let expected = GpError::NonFiniteTarget { index: position };
                assert_refused(result, expected, &posterior, &before, &context);
                let mut bad_points = x.clone();
                bad_points[2 * position + 1] = f64::INFINITY;
                let result = posterior.observe_points(&bad_points, &y);
                let expected = GpError::NonFiniteInput { index: position };
                assert_refused(result, expected, &posterior, &before, &context);
            }
            let expected = GpError::DimensionMismatch {
                expected: 10,
                found: 9,
            };
            let result = posterior.observe_points(&x[..9], &y);
            assert_refused(result, expected, &posterior, &before, "a short x");
            let result = posterior.observe_points_with_noise(&x, &y, -1.0);
            assert!(result.is_err() && state_bits(&posterior) == state_bits(&before));
            // And the posterior still observes as one that was never asked.
            assert_batch_is_sequential(&posterior, &x, &y, "after the refusals");
        }
    }
}

#[test]
fn a_sparse_batch_whose_later_sample_could_overflow_changes_nothing() {
    // With a noise of 1e-150 one sample near the inducing points passes the magnitude bound,
    // but raises the bound on B's diagonal by about 1e150, so that the next one near them
    // fails it: one sample at a time the first would have been absorbed. Samples far from
    // every inducing point (a = 0) leave the bound as it is, which puts the failure anywhere.
    let before = posterior(Backend::Sparse, PriorMean::Zero);
    let noise = 1e-150;
    let n = before.n_conditioning();
    let mut single = before.clone();
    single
        .observe_point_with_noise(&[4.0, 5.0], 0.3, noise)
        .unwrap();
    assert_eq!(
        single.observe_point_with_noise(&[6.0, 2.0], 0.1, noise),
        Err(GpError::NotPositiveDefinite { pivot: n + 1 })
    );
    for far in 0..5 {
        let mut x: Vec<f64> = (0..far).flat_map(|i| [1e4 + i as f64, -1e4]).collect();
        x.extend([4.0, 5.0, 6.0, 2.0]);
        let y = vec![0.2; far + 2];
        let mut posterior = before.clone();
        let result = posterior.observe_points_with_noise(&x, &y, noise);
        let expected = GpError::NotPositiveDefinite { pivot: n + far + 1 };
        let context = format!("{far} samples far away first");
        assert_refused(result, expected, &posterior, &before, &context);
    }
}

#[test]
fn an_exact_batch_whose_later_sample_fails_takes_the_earlier_ones_back() {
    // Without noise, a point observed again has a predictive variance of zero up to rounding:
    // some repetition's variance rounds to zero or below, and that sample fails after the
    // earlier ones (repetitions of the same point) were absorbed.
    for prior_mean in [PriorMean::Zero, PriorMean::SampleMean] {
        let before = posterior(Backend::Exact, prior_mean);
        let n = before.n_conditioning();
        let mut failures = 0;
        for candidate in 0..12 {
            let point = [0.4 + 0.8 * candidate as f64, 9.3 - 0.7 * candidate as f64];
            let x: Vec<f64> = (0..20).flat_map(|_| point).collect();
            let y: Vec<f64> = (0..20).map(|i| 0.1 * i as f64).collect();
            let mut sequential = before.clone();
            let failed_at = x
                .chunks(2)
                .zip(&y)
                .position(|(p, &v)| sequential.observe_point_with_noise(p, v, 0.0).is_err());
            let Some(failed_at) = failed_at.filter(|&i| i > 0) else {
                continue;
            };
            failures += 1;
            let mut posterior = before.clone();
            let result = posterior.observe_points_with_noise(&x, &y, 0.0);
            let expected = GpError::NotPositiveDefinite {
                pivot: n + failed_at,
            };
            let context = format!("{prior_mean:?}, candidate {candidate}, sample {failed_at}");
            assert_refused(result, expected, &posterior, &before, &context);
            // The taken-back posterior absorbs a batch as the untouched one does.
            let (x, y) = batch(3, Placement::OffGrid, 4);
            let mut fresh = before.clone();
            posterior.observe_points(&x, &y).unwrap();
            fresh.observe_points(&x, &y).unwrap();
            assert!(
                state_bits(&posterior) == state_bits(&fresh),
                "{context}: after"
            );
        }
        assert!(failures > 0, "{prior_mean:?}: no repeated point failed");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_batches_give_the_bits_of_their_samples_one_by_one(
        sparse in any::<bool>(),
        sample_mean in any::<bool>(),
        points in proptest::collection::vec((-2.0..12.0f64, -2.0..12.0f64, -3.0..3.0f64), 1..12),
    ) {
        let backend = if sparse { Backend::Sparse } else { Backend::Exact };
        let prior_mean = if sample_mean { PriorMean::SampleMean } else { PriorMean::Zero };
        let start = posterior(backend, prior_mean);
        let x: Vec<f64> = points.iter().flat_map(|&(a, b, _)| [a, b]).collect();
        let y: Vec<f64> = points.iter().map(|&(_, _, v)| v).collect();
        assert_batch_is_sequential(&start, &x, &y, &format!("{backend:?}, {prior_mean:?}"));
    }
}
