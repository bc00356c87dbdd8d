//! The sparse back end of the grid posterior against the exact one (all inputs as inducing
//! points), against batch sparse fits (streaming), and under the sequential conditioner.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, GridPosterior, Hyperparameter, InducingSelection, Kernel,
    KernelKind, PredictiveVariance, PriorMean, SequentialConditioner, SparseGp,
    select_inducing_points,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{KINDS, grid, max_abs_diff, smooth_data, uniform};

/// `n` inputs on a jittered lattice with spacing about 2 over `[0, 10]^2` and the smooth field:
/// well separated against the length scales used here, so `K(X, X)` is well conditioned.
fn lattice_data(seed: u64, side: usize) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let step = 10.0 / side as f64;
    let x: Vec<f64> = (0..side * side)
        .flat_map(|i| [(i % side) as f64, (i / side) as f64])
        .map(|c| (c + 0.5) * step + uniform(&mut rng, -0.2, 0.2))
        .collect();
    let y = x.chunks(2).map(|p| super::field(p[0], p[1])).collect();
    (x, y)
}

/// Mean and full covariance of a grid posterior, target units.
fn moments(posterior: &GridPosterior) -> (Vec<f64>, Vec<f64>) {
    let m = posterior.n_points();
    let mut mean = vec![0.0; m];
    posterior.means(&mut mean);
    let mut covariance = vec![0.0; m * m];
    for (index, column) in covariance.chunks_mut(m).enumerate() {
        posterior.covariance_column(index, column).unwrap();
    }
    (mean, covariance)
}

fn max_abs(values: &[f64]) -> f64 {
    values.iter().fold(0.0, |a, v| a.max(v.abs()))
}

/// Largest difference relative to the largest reference value.
fn relative_diff(got: &[f64], want: &[f64]) -> f64 {
    max_abs_diff(got, want) / max_abs(want).max(1e-300)
}

#[test]
fn with_all_inputs_as_inducing_points_the_sparse_grid_posterior_is_the_exact_one() {
    let points = grid(8);
    for kind in KINDS {
        for normalize_output in [false, true] {
            let options = FitOptions {
                normalize_output,
                ..FitOptions::default()
            };
            let (x, y) = lattice_data(60, 5);
            let kernel = Kernel::isotropic(kind, 0.8, 1.5).unwrap();
            let exact_gp = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
            let sparse_gp = SparseGp::with_inducing(kernel, 0.01, &x, 2, &y, &x, options).unwrap();
            // The comparison is only sharp without jitter on either side.
            assert_eq!((exact_gp.jitter(), sparse_gp.jitter()), (0.0, 0.0));
            let mut exact = GridPosterior::new(&exact_gp, &points).unwrap();
            let mut sparse = GridPosterior::from_sparse(&sparse_gp, &points).unwrap();
            assert!(sparse.is_sparse() && !exact.is_sparse());
            assert_eq!(sparse.n_inducing(), Some(25));
            assert_eq!(exact.n_inducing(), None);
            assert_eq!(sparse.n_conditioning(), 25);
            assert_eq!(sparse.noise_variance(), exact.noise_variance());
            let check = |exact: &GridPosterior, sparse: &GridPosterior, stage: &str| {
                let (mean_e, covariance_e) = moments(exact);
                let (mean_s, covariance_s) = moments(sparse);
                let mean_error = relative_diff(&mean_s, &mean_e);
                let covariance_error = relative_diff(&covariance_s, &covariance_e);
                assert!(
                    mean_error < 1e-8 && covariance_error < 1e-8,
                    "{kind:?}, normalize {normalize_output}, {stage}: mean {mean_error:e}, \
                     covariance {covariance_error:e}"
                );
            };
            check(&exact, &sparse, "built");
            // New samples at inducing points keep the DTC update exact.
            for (i, value) in [(3usize, 0.4), (17, -0.3), (3, 0.5)] {
                let at = &x[2 * i..2 * i + 2];
                exact.observe_point(at, value).unwrap();
                sparse.observe_point(at, value).unwrap();
            }
            assert_eq!(sparse.n_conditioning(), 28);
            check(&exact, &sparse, "after observations");
        }
    }
}

/// A batch sparse fit with fixed inducing points, on the first `n` samples.
fn sparse_fit(x: &[f64], y: &[f64], inducing: &[f64], options: FitOptions) -> SparseGp {
    let kernel = Kernel::ard(KernelKind::Matern52, 0.7, &[1.8, 2.4]).unwrap();
    SparseGp::with_inducing(kernel, 0.02, x, 2, y, inducing, options).unwrap()
}

fn latent_predictions(gp: &SparseGp, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = points.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(points, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    (mean, variance)
}

/// Streaming data: 60 samples from the field, then 30 more of which every third is snapped to
/// a grid cell (observed with `observe_grid`), in both cases with the default noise.
struct Stream {
    x: Vec<f64>,
    y: Vec<f64>,
    inducing: Vec<f64>,
    /// For each streamed sample: the grid cell it was snapped to, if any.
    cells: Vec<Option<usize>>,
}

const FIRST: usize = 60;

fn stream(points: &[f64]) -> Stream {
    let (mut x, mut y) = smooth_data(61, 90);
    let mut cells = Vec::new();
    for i in FIRST..90 {
        if i % 3 == 0 {
            let cell = (i * 7) % (points.len() / 2);
            x[2 * i..2 * i + 2].copy_from_slice(&points[2 * cell..2 * cell + 2]);
            y[i] = super::field(x[2 * i], x[2 * i + 1]);
            cells.push(Some(cell));
        } else {
            cells.push(None);
        }
    }
    let kernel = Kernel::ard(KernelKind::Matern52, 0.7, &[1.8, 2.4]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let inducing = select_inducing_points(
        &kernel,
        &x[..2 * FIRST],
        2,
        20,
        InducingSelection::GreedyVariance,
        &mut rng,
    )
    .unwrap();
    Stream {
        x,
        y,
        inducing,
        cells,
    }
}

fn observe_stream(posterior: &mut GridPosterior, data: &Stream) {
    for (k, cell) in data.cells.iter().enumerate() {
        let i = FIRST + k;
        match cell {
            Some(cell) => posterior.observe_grid(*cell, data.y[i]).unwrap(),
            None => posterior
                .observe_point(&data.x[2 * i..2 * i + 2], data.y[i])
                .unwrap(),
        }
    }
}

#[test]
fn streaming_observations_equal_a_sparse_fit_on_all_samples() {
    let points = grid(7);
    let data = stream(&points);
    let options = FitOptions::default();
    let first = sparse_fit(
        &data.x[..2 * FIRST],
        &data.y[..FIRST],
        &data.inducing,
        options,
    );
    let mut streamed = GridPosterior::from_sparse(&first, &points).unwrap();
    observe_stream(&mut streamed, &data);
    assert_eq!(streamed.n_conditioning(), 90);
    let all = sparse_fit(&data.x, &data.y, &data.inducing, options);
    let batch = GridPosterior::from_sparse(&all, &points).unwrap();
    let (mean_s, covariance_s) = moments(&streamed);
    let (mean_b, covariance_b) = moments(&batch);
    assert!(
        max_abs_diff(&mean_s, &mean_b) < 1e-9,
        "mean {:e}",
        max_abs_diff(&mean_s, &mean_b)
    );
    assert!(
        max_abs_diff(&covariance_s, &covariance_b) < 1e-9,
        "covariance {:e}",
        max_abs_diff(&covariance_s, &covariance_b)
    );
    // Both are SparseGp::predict at the grid points.
    let (mean_p, variance_p) = latent_predictions(&all, &points);
    let mut variance_s = vec![0.0; points.len() / 2];
    streamed.variances(&mut variance_s);
    assert!(max_abs_diff(&mean_s, &mean_p) < 1e-9);
    assert!(max_abs_diff(&variance_s, &variance_p) < 1e-9);
    // The observations did remove variance.
    let before = GridPosterior::from_sparse(&first, &points).unwrap();
    assert!(streamed.total_variance() < before.total_variance());
}

#[test]
fn streaming_keeps_the_standardisation_of_the_first_fit() {
    let points = grid(6);
    let data = stream(&points);
    let options = FitOptions {
        normalize_output: true,
        ..FitOptions::default()
    };
    let first = sparse_fit(
        &data.x[..2 * FIRST],
        &data.y[..FIRST],
        &data.inducing,
        options,
    );
    let mut streamed = GridPosterior::from_sparse(&first, &points).unwrap();
    observe_stream(&mut streamed, &data);
    // The reference: every target standardised with the first fit's transform (the mean and
    // population standard deviation of its targets), no further normalisation, mapped back.
    let n = FIRST as f64;
    let offset = data.y[..FIRST].iter().sum::<f64>() / n;
    let scale = (data.y[..FIRST]
        .iter()
        .map(|v| (v - offset) * (v - offset))
        .sum::<f64>()
        / n)
        .sqrt();
    let standardised: Vec<f64> = data.y.iter().map(|v| (v - offset) / scale).collect();
    let reference = sparse_fit(
        &data.x,
        &standardised,
        &data.inducing,
        FitOptions::default(),
    );
    let (mean_r, variance_r) = latent_predictions(&reference, &points);
    let mean_r: Vec<f64> = mean_r.iter().map(|v| offset + scale * v).collect();
    let variance_r: Vec<f64> = variance_r.iter().map(|v| v * scale * scale).collect();
    let m = points.len() / 2;
    let (mut mean_s, mut variance_s) = (vec![0.0; m], vec![0.0; m]);
    streamed.means(&mut mean_s);
    streamed.variances(&mut variance_s);
    assert!(
        max_abs_diff(&mean_s, &mean_r) < 1e-9,
        "mean {:e}",
        max_abs_diff(&mean_s, &mean_r)
    );
    assert!(
        max_abs_diff(&variance_s, &variance_r) < 1e-9,
        "variance {:e}",
        max_abs_diff(&variance_s, &variance_r)
    );
    // A sparse GP streamed the same samples standardises them again, so it differs.
    let mut restandardised = first.clone();
    restandardised
        .add_samples(&data.x[2 * FIRST..], &data.y[FIRST..])
        .unwrap();
    let (mean_again, _) = latent_predictions(&restandardised, &points);
    assert!(max_abs_diff(&mean_again, &mean_s) > 1e-6);
}

#[test]
fn explicit_noise_matches_the_default_and_a_larger_one_removes_less() {
    let points = grid(5);
    let (x, y) = smooth_data(62, 40);
    let gp = sparse_fit(&x, &y, &x[..30], FitOptions::default());
    let start = GridPosterior::from_sparse(&gp, &points).unwrap();
    let (mut a, mut b, mut c) = (start.clone(), start.clone(), start.clone());
    a.observe_point(&[4.1, 6.2], 0.3).unwrap();
    b.observe_point_with_noise(&[4.1, 6.2], 0.3, gp.noise_variance())
        .unwrap();
    c.observe_point_with_noise(&[4.1, 6.2], 0.3, 10.0 * gp.noise_variance())
        .unwrap();
    assert_eq!(moments(&a), moments(&b));
    assert!(a.total_variance() < c.total_variance());
    assert!(c.total_variance() < start.total_variance());
    a.observe_grid(12, 0.1).unwrap();
    b.observe_grid_with_noise(12, 0.1, gp.noise_variance())
        .unwrap();
    assert_eq!(moments(&a), moments(&b));
}

/// Total grid variance removed by noisy observations at grid cells `cells`, by brute force on
/// the posterior's covariance: `tr(Sigma(G, C) (Sigma(C, C) + noise I)^-1 Sigma(C, G))`.
fn brute_force_reduction(posterior: &GridPosterior, cells: &[usize], noise: f64) -> f64 {
    let (_, covariance) = moments(posterior);
    let m = posterior.n_points();
    let k = cells.len();
    // Cholesky of the k x k block.
    let mut lower = vec![0.0; k * k];
    for i in 0..k {
        for j in 0..=i {
            let mut value = covariance[cells[i] + cells[j] * m] + if i == j { noise } else { 0.0 };
            for l in 0..j {
                value -= lower[i * k + l] * lower[j * k + l];
            }
            lower[i * k + j] = if i == j {
                value.sqrt()
            } else {
                value / lower[j * k + j]
            };
        }
    }
    let mut total = 0.0;
    for g in 0..m {
        // Forward solve R r = Sigma(C, g); the reduction at g is |r|^2.
        let mut r = vec![0.0; k];
        for i in 0..k {
            let mut value = covariance[g + cells[i] * m];
            for l in 0..i {
                value -= lower[i * k + l] * r[l];
            }
            r[i] = value / lower[i * k + i];
        }
        total += r.iter().map(|v| v * v).sum::<f64>();
    }
    total
}

fn sparse_posterior(points: &[f64]) -> GridPosterior {
    let (x, y) = smooth_data(63, 120);
    let gp = sparse_fit(&x, &y, &x[..40], FitOptions::default());
    let mut posterior = GridPosterior::from_sparse(&gp, points).unwrap();
    posterior.observe_point(&[2.0, 2.0], 0.1).unwrap();
    posterior
}

#[test]
fn the_conditioner_scores_a_sparse_posterior() {
    let points = grid(9);
    let posterior = sparse_posterior(&points);
    let noise = posterior.noise_variance();
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 4);
    // The same cell again and again: positive gains, each smaller than the last.
    let gains: Vec<f64> = (0..5)
        .map(|_| scratch.add_grid_point(40).unwrap())
        .collect();
    assert!(gains[0] > 0.0);
    for pair in gains.windows(2) {
        assert!(pair[1] > 0.0 && pair[1] < pair[0], "{gains:?}");
    }
    // A path of cells: the running total is the brute-force reduction.
    let path = [10, 11, 20, 29, 11, 38];
    scratch.reset();
    for (step, &cell) in path.iter().enumerate() {
        assert!(scratch.add_grid_point(cell).unwrap() > 0.0);
        let expected = brute_force_reduction(&posterior, &path[..=step], noise);
        assert!(
            (scratch.total_reduction() - expected).abs() < 1e-9 * expected.max(1.0),
            "after {step}: {} vs {expected}",
            scratch.total_reduction()
        );
    }
    let variance = scratch.conditional_variance(20).unwrap();
    assert!(variance >= 0.0 && variance < posterior.variance(20));
}

#[test]
fn on_a_sparse_posterior_a_point_at_a_cell_scores_as_the_cell() {
    let points = grid(9);
    let posterior = sparse_posterior(&points);
    let at = |cell: usize| [points[2 * cell], points[2 * cell + 1]];
    // Alone, after a grid prefix, and after a prefix with an arbitrary point (so that the
    // point-point covariances are used too).
    for prefix in [
        &[][..],
        &[Some(12), Some(13)][..],
        &[Some(30), None, Some(31)][..],
    ] {
        for cell in [0usize, 22, 40, 41, 80] {
            let mut by_cell = SequentialConditioner::with_capacity(&posterior, 4);
            let mut by_point = SequentialConditioner::with_capacity(&posterior, 4);
            for step in prefix {
                for scratch in [&mut by_cell, &mut by_point] {
                    match step {
                        Some(c) => scratch.add_grid_point(*c).unwrap(),
                        None => scratch.add_point(&[5.3, 4.4]).unwrap(),
                    };
                }
            }
            let from_cell = by_cell.add_grid_point(cell).unwrap();
            let from_point = by_point.add_point(&at(cell)).unwrap();
            assert!(from_cell > 0.0);
            assert!(
                (from_cell - from_point).abs() < 1e-9,
                "cell {cell}: {from_cell} vs {from_point}"
            );
            // And a second point at the same place, against the cell again.
            let again_cell = by_cell.add_grid_point(cell).unwrap();
            let again_point = by_point.add_point(&at(cell)).unwrap();
            assert!((again_cell - again_point).abs() < 1e-9);
            assert!(again_point < from_point);
        }
    }
}

#[test]
fn sparse_conditioner_segments_replay_bit_for_bit() {
    let points = grid(6);
    let posterior = sparse_posterior(&points);
    let mut reference = SequentialConditioner::with_capacity(&posterior, 2);
    reference.add_grid_point(3).unwrap();
    reference.add_point(&[1.5, 7.5]).unwrap();
    reference.add_grid_point(20).unwrap();
    reference.add_point(&[8.0, 2.0]).unwrap();
    let segment = reference.segment_from(2);
    let mut replayed = reference.clone();
    replayed.truncate(2);
    replayed.extend_from_segment(&segment).unwrap();
    assert_eq!(
        replayed.total_reduction().to_bits(),
        reference.total_reduction().to_bits()
    );
    let (mut a, mut b) = (reference.clone(), replayed);
    assert_eq!(
        a.add_point(&[4.0, 4.0]).unwrap().to_bits(),
        b.add_point(&[4.0, 4.0]).unwrap().to_bits()
    );
}

#[test]
fn sparse_grid_errors_are_typed_and_leave_the_posterior_unchanged() {
    let points = grid(4);
    let (x, y) = smooth_data(64, 30);
    let gp = sparse_fit(&x, &y, &x[..12], FitOptions::default());
    assert_eq!(
        GridPosterior::from_sparse(&gp, &[0.0, 1.0, 2.0]).unwrap_err(),
        GpError::DimensionMismatch {
            expected: 4,
            found: 3
        }
    );
    assert_eq!(
        GridPosterior::from_sparse(&gp, &[0.0, 1.0, f64::NAN, 2.0]).unwrap_err(),
        GpError::NonFiniteInput { index: 1 }
    );
    let mut posterior = GridPosterior::from_sparse(&gp, &points).unwrap();
    let before = moments(&posterior);
    let n = posterior.n_conditioning();
    assert_eq!(
        posterior.observe_point(&[1.0], 0.0),
        Err(GpError::DimensionMismatch {
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        posterior.observe_point(&[1.0, f64::NAN], 0.0),
        Err(GpError::NonFiniteInput { index: 0 })
    );
    assert_eq!(
        posterior.observe_point(&[1.0, 2.0], f64::NAN),
        Err(GpError::NonFiniteTarget { index: 0 })
    );
    assert_eq!(
        posterior.observe_grid(3, f64::INFINITY),
        Err(GpError::NonFiniteTarget { index: 0 })
    );
    assert_eq!(
        posterior.observe_grid(16, 0.0),
        Err(GpError::IndexOutOfRange { index: 16, len: 16 })
    );
    // Observations through the inducing variables need a positive noise.
    assert_eq!(
        posterior.observe_point_with_noise(&[1.0, 2.0], 0.5, 0.0),
        Err(GpError::InvalidHyperparameter {
            which: Hyperparameter::NoiseVariance,
            value: 0.0
        })
    );
    assert!(posterior.observe_grid_with_noise(2, 0.5, f64::NAN).is_err());
    assert_eq!(moments(&posterior), before);
    assert_eq!(posterior.n_conditioning(), n);
    let mut scratch = SequentialConditioner::with_capacity(&posterior, 2);
    assert_eq!(
        scratch.add_point(&[f64::NAN, 0.0]),
        Err(GpError::NonFiniteInput { index: 0 })
    );
    assert!(scratch.add_point(&[0.0, 0.0, 0.0]).is_err());
    assert!(scratch.is_empty());
}

/// 40 samples to fit on, then `extra` more streamed one by one, all from the smooth field, with
/// 25 inducing points chosen from the first ones.
fn long_stream(extra: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (x, y) = smooth_data(65, 40 + extra);
    let kernel = Kernel::ard(KernelKind::Matern52, 0.7, &[1.8, 2.4]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let inducing = select_inducing_points(
        &kernel,
        &x[..80],
        2,
        25,
        InducingSelection::GreedyVariance,
        &mut rng,
    )
    .unwrap();
    (x, y, inducing)
}

#[test]
fn a_long_stream_of_in_place_updates_stays_on_the_batch_fit() {
    // The factor is updated in place and E[v] (and, with a sample-mean prior, the unit
    // targets' E_1[v]) by Sherman-Morrison, never re-solved: 400 samples must not drift.
    let points = grid(6);
    let (x, y, inducing) = long_stream(400);
    for prior_mean in [PriorMean::Zero, PriorMean::SampleMean] {
        let options = FitOptions {
            prior_mean,
            ..FitOptions::default()
        };
        let first = sparse_fit(&x[..80], &y[..40], &inducing, options);
        let mut streamed = GridPosterior::from_sparse(&first, &points).unwrap();
        for (point, &value) in x[80..].chunks(2).zip(&y[40..]) {
            streamed.observe_point(point, value).unwrap();
        }
        let batch =
            GridPosterior::from_sparse(&sparse_fit(&x, &y, &inducing, options), &points).unwrap();
        assert_eq!(streamed.n_conditioning(), 440);
        let (mean_s, covariance_s) = moments(&streamed);
        let (mean_b, covariance_b) = moments(&batch);
        let mean_error = max_abs_diff(&mean_s, &mean_b);
        let covariance_error = max_abs_diff(&covariance_s, &covariance_b);
        assert!(
            mean_error < 1e-9 && covariance_error < 1e-9,
            "{prior_mean:?}: mean {mean_error:e}, covariance {covariance_error:e}"
        );
        let (offset_s, offset_b) = (streamed.output_transform().0, batch.output_transform().0);
        assert!(
            (offset_s - offset_b).abs() < 1e-12,
            "{prior_mean:?}: offset"
        );
        // The predictor reads E[v] and L_B.
        let probes = [0.3, 9.1, 4.4, 4.6, 7.7, 1.2];
        let (mut mean_a, mut variance_a) = ([0.0; 3], [0.0; 3]);
        let (mut mean_c, mut variance_c) = ([0.0; 3], [0.0; 3]);
        streamed
            .predictor()
            .mean_and_variance(&probes, &mut mean_a, &mut variance_a)
            .unwrap();
        batch
            .predictor()
            .mean_and_variance(&probes, &mut mean_c, &mut variance_c)
            .unwrap();
        assert!(max_abs_diff(&mean_a, &mean_c) < 1e-9);
        assert!(max_abs_diff(&variance_a, &variance_c) < 1e-9);
    }
}

#[test]
fn the_same_observations_give_the_same_bits() {
    let points = grid(5);
    let (x, y, inducing) = long_stream(30);
    let first = sparse_fit(&x[..80], &y[..40], &inducing, FitOptions::default());
    let run = || {
        let mut posterior = GridPosterior::from_sparse(&first, &points).unwrap();
        for (point, &value) in x[80..].chunks(2).zip(&y[40..]) {
            posterior.observe_point(point, value).unwrap();
        }
        let (mean, covariance) = moments(&posterior);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        (bits(&mean), bits(&covariance))
    };
    assert_eq!(run(), run());
}

#[test]
fn an_update_that_could_overflow_is_refused_and_changes_nothing() {
    // A noise variance of 1e-300 would put entries of 1e300 and more into the precision of
    // the inducing variables; the check before the in-place factor update refuses it.
    let points = grid(4);
    let (x, y) = smooth_data(66, 30);
    let gp = sparse_fit(&x, &y, &x[..12], FitOptions::default());
    let mut posterior = GridPosterior::from_sparse(&gp, &points).unwrap();
    let before = moments(&posterior);
    let n = posterior.n_conditioning();
    assert_eq!(
        posterior.observe_point_with_noise(&[2.0, 3.0], 0.4, 1e-300),
        Err(GpError::NotPositiveDefinite { pivot: n })
    );
    assert_eq!(
        posterior.observe_grid_with_noise(5, 0.4, 1e-300),
        Err(GpError::NotPositiveDefinite { pivot: n })
    );
    assert_eq!(moments(&posterior), before);
    assert_eq!(posterior.n_conditioning(), n);
    // And the posterior still observes as one that was never asked.
    let mut fresh = GridPosterior::from_sparse(&gp, &points).unwrap();
    posterior.observe_point(&[2.0, 3.0], 0.4).unwrap();
    fresh.observe_point(&[2.0, 3.0], 0.4).unwrap();
    assert_eq!(moments(&posterior), moments(&fresh));
    // A small noise that keeps the magnitudes representable is absorbed.
    posterior
        .observe_point_with_noise(&[6.0, 1.0], 0.2, 1e-12)
        .unwrap();
    assert!(posterior.variance(0).is_finite());
}
