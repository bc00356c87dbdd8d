//! The prior mean ([`PriorMean`]): a constant is a zero-prior fit on shifted targets, the
//! sample mean follows the samples through every incremental path (growable factor, sliding
//! window, streaming sparse fit, grid observations) like a refit, and far from the samples
//! the model returns to the prior mean.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, GridPosterior, HyperparameterSearch, Kernel, KernelKind,
    PredictiveVariance, PriorMean, SparseGp,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{KINDS, grid, max_abs_diff, smooth_data};

/// The targets' offset in these tests: large against the field's spread (about 1).
const OFFSET: f64 = 5.0;

/// `smooth_data` lifted by [`OFFSET`].
fn offset_data(seed: u64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, y) = smooth_data(seed, n);
    (x, y.iter().map(|v| OFFSET + v).collect())
}

fn options(prior_mean: PriorMean) -> FitOptions {
    FitOptions {
        prior_mean,
        ..FitOptions::default()
    }
}

fn mean_of(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// Largest difference relative to the largest reference value.
fn relative_diff(got: &[f64], want: &[f64]) -> f64 {
    let scale = want.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
    max_abs_diff(got, want) / scale.max(1e-300)
}

/// The mean and latent variance of a model at `points`.
fn exact_predictions(gp: &ExactGp, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = points.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(points, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    (mean, variance)
}

fn sparse_predictions(gp: &SparseGp, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = points.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(points, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    (mean, variance)
}

/// The grid means and variances of a posterior, and the predictor's mean and variance at
/// `points`.
fn grid_moments(posterior: &GridPosterior, points: &[f64]) -> [Vec<f64>; 4] {
    let m = posterior.n_points();
    let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
    posterior.means(&mut mean);
    posterior.variances(&mut variance);
    let t = points.len() / 2;
    let (mut point_mean, mut point_variance) = (vec![0.0; t], vec![0.0; t]);
    posterior
        .predictor()
        .mean_and_variance(points, &mut point_mean, &mut point_variance)
        .unwrap();
    [mean, variance, point_mean, point_variance]
}

fn shifted(values: &[f64], shift: f64) -> Vec<f64> {
    values.iter().map(|v| v + shift).collect()
}

/// Off-grid test points inside the data's square.
fn test_points() -> Vec<f64> {
    (0..12)
        .flat_map(|i| [0.4 + 0.83 * i as f64, 9.3 - 0.71 * i as f64])
        .collect()
}

/// Samples observed after the posterior is built: three on grid cells, two off the grid.
const CELLS: [(usize, f64); 3] = [(7, 5.9), (30, 4.2), (7, 6.1)];
const POINTS: [([f64; 2], f64); 2] = [([3.3, 7.1], 6.4), ([8.2, 1.4], 3.9)];

fn observe_all(posterior: &mut GridPosterior, shift: f64) {
    for (cell, value) in CELLS {
        posterior.observe_grid(cell, value + shift).unwrap();
    }
    for (point, value) in POINTS {
        posterior.observe_point(&point, value + shift).unwrap();
    }
}

/// The samples [`observe_all`] adds, appended to `(x, y)`.
fn with_observations(x: &[f64], y: &[f64], grid: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut y) = (x.to_vec(), y.to_vec());
    for (cell, value) in CELLS {
        x.extend_from_slice(&grid[2 * cell..2 * cell + 2]);
        y.push(value);
    }
    for (point, value) in POINTS {
        x.extend_from_slice(&point);
        y.push(value);
    }
    (x, y)
}

/// A posterior with the prior mean `constant` against the zero-prior one on the targets less
/// `constant`, as built and after [`observe_all`]: the means (grid and predictor) differ by the
/// constant, the variances not at all.
fn assert_shifted_posteriors(
    mut posterior: GridPosterior,
    mut posterior_0: GridPosterior,
    constant: f64,
    tolerance: f64,
    context: &str,
) {
    let points = test_points();
    for stage in ["built", "observed"] {
        let [mean, variance, point_mean, point_variance] = grid_moments(&posterior, &points);
        let [mean_0, variance_0, point_mean_0, point_variance_0] =
            grid_moments(&posterior_0, &points);
        let mean_error = relative_diff(&mean, &shifted(&mean_0, constant));
        assert!(
            mean_error < tolerance,
            "{context}, {stage}: grid mean {mean_error:e}"
        );
        let point_error = relative_diff(&point_mean, &shifted(&point_mean_0, constant));
        assert!(
            point_error < tolerance,
            "{context}, {stage}: predictor {point_error:e}"
        );
        assert_eq!(variance, variance_0, "{context}, {stage}: grid variance");
        assert_eq!(point_variance, point_variance_0, "{context}, {stage}");
        observe_all(&mut posterior, 0.0);
        observe_all(&mut posterior_0, -constant);
    }
    assert_eq!(posterior.output_transform(), (constant, 1.0), "{context}");
}

/// The constants of the tests of [`PriorMean::Constant`]: the data's offset and one far off.
const CONSTANTS: [f64; 2] = [OFFSET, -2.5];

#[test]
fn a_constant_prior_mean_is_a_zero_prior_exact_fit_on_shifted_targets() {
    let points = test_points();
    let zero = FitOptions::default();
    for (case, kind) in KINDS.into_iter().enumerate() {
        let (x, y) = offset_data(80 + case as u64, 40);
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let raw = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, zero).unwrap();
        for constant in CONSTANTS {
            let context = format!("{kind:?}, constant {constant}");
            let with_constant = options(PriorMean::Constant(constant));
            let gp = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, with_constant).unwrap();
            let residuals = shifted(&y, -constant);
            let reference = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &residuals, zero).unwrap();
            assert_eq!(gp.output_transform(), (constant, 1.0));
            // The mean shifted by the constant, the same variance, the same likelihood.
            let (mean, variance) = exact_predictions(&gp, &points);
            let (mean_0, variance_0) = exact_predictions(&reference, &points);
            let mean_error = relative_diff(&mean, &shifted(&mean_0, constant));
            assert!(mean_error < 1e-12, "{context}: mean {mean_error:e}");
            assert_eq!(variance, variance_0, "{context}: variance");
            let lml = gp.log_marginal_likelihood();
            let lml_0 = reference.log_marginal_likelihood();
            assert!(
                (lml - lml_0).abs() < 1e-9 * lml_0.abs(),
                "{context}: {lml} {lml_0}"
            );
            let p = gp.n_hyperparameters();
            let (mut gradient, mut gradient_0) = (vec![0.0; p], vec![0.0; p]);
            gp.log_marginal_likelihood_gradient(&mut gradient).unwrap();
            reference
                .log_marginal_likelihood_gradient(&mut gradient_0)
                .unwrap();
            let gradient_error = relative_diff(&gradient, &gradient_0);
            assert!(
                gradient_error < 1e-9,
                "{context}: gradient {gradient_error:e}"
            );
            // The zero prior on the raw targets is a different model.
            assert!(max_abs_diff(&mean, &exact_predictions(&raw, &points).0) > 1e-3);
            // The grid posteriors, on and off the grid.
            let cells = grid(7);
            assert_shifted_posteriors(
                GridPosterior::new(&gp, &cells).unwrap(),
                GridPosterior::new(&reference, &cells).unwrap(),
                constant,
                1e-12,
                &context,
            );
        }
    }
}

#[test]
fn a_constant_prior_mean_is_a_zero_prior_sparse_fit_on_shifted_targets() {
    let points = test_points();
    let zero = FitOptions::default();
    for (case, kind) in KINDS.into_iter().enumerate() {
        let (x, y) = offset_data(85 + case as u64, 40);
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        // Half the inputs as inducing points.
        let inducing = &x[..40];
        for constant in CONSTANTS {
            let context = format!("sparse, {kind:?}, constant {constant}");
            let with_constant = options(PriorMean::Constant(constant));
            let gp =
                SparseGp::with_inducing(kernel.clone(), 0.01, &x, 2, &y, inducing, with_constant);
            let gp = gp.unwrap();
            let residuals = shifted(&y, -constant);
            let reference =
                SparseGp::with_inducing(kernel.clone(), 0.01, &x, 2, &residuals, inducing, zero);
            let reference = reference.unwrap();
            assert_eq!(gp.output_transform(), (constant, 1.0));
            let (mean, variance) = sparse_predictions(&gp, &points);
            let (mean_0, variance_0) = sparse_predictions(&reference, &points);
            let mean_error = relative_diff(&mean, &shifted(&mean_0, constant));
            assert!(mean_error < 1e-11, "{context}: mean {mean_error:e}");
            assert_eq!(variance, variance_0, "{context}: variance");
            let bound = gp.log_marginal_likelihood();
            let bound_0 = reference.log_marginal_likelihood();
            assert!(
                (bound - bound_0).abs() < 1e-9 * bound_0.abs(),
                "{context}: bound"
            );
            let cells = grid(7);
            assert_shifted_posteriors(
                GridPosterior::from_sparse(&gp, &cells).unwrap(),
                GridPosterior::from_sparse(&reference, &cells).unwrap(),
                constant,
                1e-11,
                &context,
            );
        }
    }
}

#[test]
fn the_sample_mean_is_the_constant_prior_of_the_current_mean() {
    let points = test_points();
    let (x, y) = offset_data(90, 40);
    let kernel = Kernel::isotropic(KernelKind::Matern52, 0.8, 1.7).unwrap();
    let mean = mean_of(&y);
    let sample = ExactGp::fit(
        kernel.clone(),
        0.01,
        &x,
        2,
        &y,
        options(PriorMean::SampleMean),
    );
    let sample = sample.unwrap();
    let constant = ExactGp::fit(
        kernel.clone(),
        0.01,
        &x,
        2,
        &y,
        options(PriorMean::Constant(mean)),
    )
    .unwrap();
    assert_eq!(sample.output_transform(), (mean, 1.0));
    let (mean_s, variance_s) = exact_predictions(&sample, &points);
    let (mean_c, variance_c) = exact_predictions(&constant, &points);
    assert!(relative_diff(&mean_s, &mean_c) < 1e-14);
    assert_eq!(variance_s, variance_c);
    assert_eq!(
        sample.log_marginal_likelihood(),
        constant.log_marginal_likelihood()
    );
    let inducing = &x[..30];
    let sparse = |prior_mean| {
        SparseGp::with_inducing(
            kernel.clone(),
            0.01,
            &x,
            2,
            &y,
            inducing,
            options(prior_mean),
        )
        .unwrap()
    };
    let (sparse_s, sparse_c) = (
        sparse(PriorMean::SampleMean),
        sparse(PriorMean::Constant(mean)),
    );
    assert!((sparse_s.output_transform().0 - mean).abs() < 1e-14 * mean);
    let (mean_s, _) = sparse_predictions(&sparse_s, &points);
    let (mean_c, _) = sparse_predictions(&sparse_c, &points);
    assert!(relative_diff(&mean_s, &mean_c) < 1e-13);
    // With standardisation the offset is the sample mean anyway: the same model as Zero.
    let normalized = |prior_mean| {
        let options = FitOptions {
            normalize_output: true,
            prior_mean,
            ..FitOptions::default()
        };
        ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap()
    };
    assert_eq!(
        exact_predictions(&normalized(PriorMean::SampleMean), &points),
        exact_predictions(&normalized(PriorMean::Zero), &points)
    );
}

/// `offset_data` whose later samples (from the 31st) sit 2 higher, so that the mean moves as
/// they are added.
fn rising_data(seed: u64, n: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, mut y) = offset_data(seed, n);
    for value in &mut y[30..] {
        *value += 2.0;
    }
    (x, y)
}

/// `offset` is the mean of `targets` (to 1e-10 relative), and so is that of a model `fresh`
/// fitted on them.
fn assert_sample_mean(offset: f64, fresh: f64, targets: &[f64], context: &str) {
    assert!(
        (offset - mean_of(targets)).abs() < 1e-10 * offset.abs(),
        "{context}: {offset}"
    );
    assert!(
        (offset - fresh).abs() < 1e-10 * offset.abs(),
        "{context}: {offset} {fresh}"
    );
}

#[test]
fn the_sample_mean_follows_added_and_removed_samples_like_a_refit() {
    let points = test_points();
    let (x, y) = rising_data(91, 50);
    let sample_mean = options(PriorMean::SampleMean);
    for kind in KINDS {
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let refit = |from: usize, to: usize| {
            let (x, y) = (&x[2 * from..2 * to], &y[from..to]);
            ExactGp::fit(kernel.clone(), 0.01, x, 2, y, sample_mean).unwrap()
        };
        let mut gp = refit(0, 30);
        let before = gp.output_transform().0;
        for (from, to) in [(30, 31), (31, 38), (38, 50)] {
            gp.add_samples(&x[2 * from..2 * to], &y[from..to]).unwrap();
        }
        let fresh = refit(0, 50);
        let after = gp.output_transform().0;
        assert!(
            after - before > 0.5,
            "{kind:?}: the mean moved from {before} to {after}"
        );
        assert_sample_mean(after, fresh.output_transform().0, &y, &format!("{kind:?}"));
        let (mean, variance) = exact_predictions(&gp, &points);
        let (mean_f, variance_f) = exact_predictions(&fresh, &points);
        assert!(
            relative_diff(&mean, &mean_f) < 1e-10,
            "{kind:?}: added, mean"
        );
        assert!(
            relative_diff(&variance, &variance_f) < 1e-10,
            "{kind:?}: added"
        );
        let lml = (
            gp.log_marginal_likelihood(),
            fresh.log_marginal_likelihood(),
        );
        assert!(
            (lml.0 - lml.1).abs() < 1e-10 * lml.1.abs(),
            "{kind:?}: {lml:?}"
        );
        // The sliding window: the offset is the mean of the samples that remain.
        gp.remove_oldest(20).unwrap();
        let window = refit(20, 50);
        let context = format!("{kind:?}, window");
        assert_sample_mean(
            gp.output_transform().0,
            window.output_transform().0,
            &y[20..],
            &context,
        );
        let (mean, _) = exact_predictions(&gp, &points);
        let (mean_w, _) = exact_predictions(&window, &points);
        assert!(relative_diff(&mean, &mean_w) < 1e-10, "{context}: mean");
    }
}

#[test]
fn the_sample_mean_follows_streamed_samples_like_a_batch_sparse_fit() {
    let points = test_points();
    let (x, y) = rising_data(91, 50);
    let sample_mean = options(PriorMean::SampleMean);
    let kernel = Kernel::ard(KernelKind::Matern52, 0.7, &[1.8, 2.4]).unwrap();
    let inducing = &x[..40];
    let batch = |n: usize| {
        let (x, y) = (&x[..2 * n], &y[..n]);
        SparseGp::with_inducing(kernel.clone(), 0.02, x, 2, y, inducing, sample_mean).unwrap()
    };
    let mut streamed = batch(30);
    let before = streamed.output_transform().0;
    streamed.add_samples(&x[60..], &y[30..]).unwrap();
    let fresh = batch(50);
    let offset = streamed.output_transform().0;
    assert!(
        offset - before > 0.5,
        "the mean moved from {before} to {offset}"
    );
    assert_sample_mean(offset, fresh.output_transform().0, &y, "streamed");
    let (mean, variance) = sparse_predictions(&streamed, &points);
    let (mean_f, variance_f) = sparse_predictions(&fresh, &points);
    assert!(relative_diff(&mean, &mean_f) < 1e-10, "sparse mean");
    assert!(
        relative_diff(&variance, &variance_f) < 1e-10,
        "sparse variance"
    );
}

/// A posterior that observed the samples after its build against one `rebuilt` from a model
/// that holds them all (`targets`): the same offset, means and variances (grid and predictor)
/// to 1e-10 relative.
fn assert_rebuilt(
    observed: &GridPosterior,
    rebuilt: &GridPosterior,
    targets: &[f64],
    context: &str,
) {
    let offset = observed.output_transform().0;
    assert_sample_mean(offset, rebuilt.output_transform().0, targets, context);
    let points = test_points();
    let got = grid_moments(observed, &points);
    let want = grid_moments(rebuilt, &points);
    let names = ["mean", "variance", "point mean", "point variance"];
    for (what, (got, want)) in names.iter().zip(got.iter().zip(&want)) {
        let error = relative_diff(got, want);
        assert!(error < 1e-10, "{context}: {what} {error:e}");
    }
}

#[test]
fn exact_grid_observations_move_a_sample_mean_offset_like_a_rebuild() {
    let cells = grid(7);
    let (x, y) = offset_data(92, 40);
    let (x_all, y_all) = with_observations(&x, &y, &cells);
    let sample_mean = options(PriorMean::SampleMean);
    for kind in KINDS {
        let context = format!("{kind:?}");
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let gp = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, sample_mean).unwrap();
        let mut observed = GridPosterior::new(&gp, &cells).unwrap();
        let before = observed.output_transform().0;
        observe_all(&mut observed, 0.0);
        assert_ne!(observed.output_transform().0, before);
        // A checkpoint: the GP with the samples added, and the posterior rebuilt from it.
        let mut added = gp.clone();
        added.add_samples(&x_all[80..], &y_all[40..]).unwrap();
        let rebuilt = GridPosterior::new(&added, &cells).unwrap();
        assert_rebuilt(&observed, &rebuilt, &y_all, &context);
        let refit = ExactGp::fit(kernel.clone(), 0.01, &x_all, 2, &y_all, sample_mean).unwrap();
        let rebuilt = GridPosterior::new(&refit, &cells).unwrap();
        assert_rebuilt(&observed, &rebuilt, &y_all, &context);
        // Observing from an empty model: the first sample sets the offset.
        let prior = ExactGp::prior(kernel.clone(), 0.01, 2, sample_mean).unwrap();
        let mut from_prior = GridPosterior::new(&prior, &cells).unwrap();
        assert_eq!(from_prior.output_transform().0, 0.0);
        for (point, &value) in x.chunks(2).zip(&y) {
            from_prior.observe_point(point, value).unwrap();
        }
        observe_all(&mut from_prior, 0.0);
        assert_rebuilt(
            &from_prior,
            &rebuilt,
            &y_all,
            &format!("{context}, from the prior"),
        );
    }
}

#[test]
fn sparse_grid_observations_move_a_sample_mean_offset_like_a_rebuild() {
    let cells = grid(7);
    let (x, y) = offset_data(92, 40);
    let (x_all, y_all) = with_observations(&x, &y, &cells);
    let sample_mean = options(PriorMean::SampleMean);
    let kernel = Kernel::isotropic(KernelKind::Matern32, 0.8, 1.7).unwrap();
    // Observations at the inducing points keep the DTC update exact, so the rebuild is a
    // batch fit with the same inducing points.
    let inducing: Vec<f64> = x.iter().chain(&x_all[80..]).copied().collect();
    let fit = |x: &[f64], y: &[f64]| {
        SparseGp::with_inducing(kernel.clone(), 0.01, x, 2, y, &inducing, sample_mean).unwrap()
    };
    let gp = fit(&x, &y);
    let mut observed = GridPosterior::from_sparse(&gp, &cells).unwrap();
    let before = observed.output_transform().0;
    observe_all(&mut observed, 0.0);
    assert_ne!(observed.output_transform().0, before);
    let batch = GridPosterior::from_sparse(&fit(&x_all, &y_all), &cells).unwrap();
    assert_rebuilt(&observed, &batch, &y_all, "sparse, batch");
    let mut streamed = gp.clone();
    streamed.add_samples(&x_all[80..], &y_all[40..]).unwrap();
    let rebuilt = GridPosterior::from_sparse(&streamed, &cells).unwrap();
    assert_rebuilt(&observed, &rebuilt, &y_all, "sparse, streamed");
}

#[test]
fn far_from_every_sample_the_mean_is_the_prior_mean() {
    let (x, y) = offset_data(93, 30);
    let far = [1e3, -1e3, 2e3, 5e2];
    let cells = grid(5);
    let kernel = Kernel::isotropic(KernelKind::Rbf, 0.8, 1.7).unwrap();
    for (prior_mean, expected) in [
        (PriorMean::Zero, 0.0),
        (PriorMean::SampleMean, mean_of(&y)),
        (PriorMean::Constant(-1.25), -1.25),
    ] {
        let options = options(prior_mean);
        let exact = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
        let sparse =
            SparseGp::with_inducing(kernel.clone(), 0.01, &x, 2, &y, &x[..20], options).unwrap();
        let mut means = vec![
            exact_predictions(&exact, &far).0,
            sparse_predictions(&sparse, &far).0,
        ];
        for mut posterior in [
            GridPosterior::new(&exact, &cells).unwrap(),
            GridPosterior::from_sparse(&sparse, &cells).unwrap(),
        ] {
            posterior.observe_point(&[4.0, 4.0], expected).unwrap();
            let mut mean = vec![0.0; 2];
            posterior.predictor().mean(&far, &mut mean).unwrap();
            means.push(mean);
        }
        for mean in means {
            for value in mean {
                assert!((value - expected).abs() < 1e-12, "{prior_mean:?}: {value}");
            }
        }
    }
}

#[test]
fn a_sample_mean_prior_fits_an_offset_field_without_an_inflated_signal_variance() {
    let (x, y) = smooth_data(94, 60);
    let y: Vec<f64> = y.iter().map(|v| OFFSET + 0.3 * v).collect();
    let search = HyperparameterSearch::default();
    let fitted = |prior_mean| {
        let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
        let mut gp = ExactGp::fit(kernel, 0.01, &x, 2, &y, options(prior_mean)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        gp.fit_hyperparameters(&mut rng, &search).unwrap();
        gp
    };
    let (zero, sample) = (fitted(PriorMean::Zero), fitted(PriorMean::SampleMean));
    let length = sample.kernel().length_scales()[0];
    assert!((0.5..5.0).contains(&length), "length scale {length}");
    let (signal_zero, signal_sample) = (
        zero.kernel().signal_variance(),
        sample.kernel().signal_variance(),
    );
    assert!(
        signal_zero > 100.0 * signal_sample,
        "signal variances: zero prior {signal_zero}, sample mean {signal_sample}"
    );
    // The sample-mean model explains the data better, not just differently.
    assert!(sample.log_marginal_likelihood() > zero.log_marginal_likelihood());
}

#[test]
fn validate_rejects_a_non_finite_constant_and_a_constant_with_normalisation() {
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let error = options(PriorMean::Constant(value)).validate().unwrap_err();
        let GpError::InvalidConfig {
            setting,
            value: got,
        } = error
        else {
            panic!("{error:?}");
        };
        assert_eq!(setting, "prior_mean");
        assert!(got.is_nan() == value.is_nan() && (got.is_nan() || got == value));
    }
    let normalized = |prior_mean| FitOptions {
        normalize_output: true,
        prior_mean,
        ..FitOptions::default()
    };
    let with_constant = normalized(PriorMean::Constant(2.0));
    let expected = GpError::InvalidConfig {
        setting: FitOptions::CONSTANT_MEAN_WITH_NORMALIZATION,
        value: 2.0,
    };
    assert_eq!(with_constant.validate(), Err(expected));
    assert!(expected.to_string().contains("normalize_output"));
    // Every constructor validates.
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
    let (x, y) = ([0.0, 0.0, 1.0, 1.0], [1.0, 2.0]);
    let exact = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, with_constant);
    assert_eq!(exact.unwrap_err(), expected);
    let sparse = SparseGp::with_inducing(kernel.clone(), 0.01, &x, 2, &y, &x, with_constant);
    assert_eq!(sparse.unwrap_err(), expected);
    // What is allowed.
    for valid in [
        normalized(PriorMean::Zero),
        normalized(PriorMean::SampleMean),
        options(PriorMean::Constant(-3.0)),
        options(PriorMean::SampleMean),
        FitOptions::default(),
    ] {
        assert_eq!(valid.validate(), Ok(()), "{valid:?}");
    }
}

#[cfg(feature = "serde")]
#[test]
fn prior_means_round_trip_through_serde() {
    for prior_mean in [
        PriorMean::Zero,
        PriorMean::SampleMean,
        PriorMean::Constant(2.5),
    ] {
        let options = options(prior_mean);
        let json = serde_json::to_string(&options).unwrap();
        assert_eq!(serde_json::from_str::<FitOptions>(&json).unwrap(), options);
        let json = serde_json::to_string(&prior_mean).unwrap();
        assert_eq!(
            serde_json::from_str::<PriorMean>(&json).unwrap(),
            prior_mean
        );
    }
    assert_eq!(
        serde_json::from_str::<PriorMean>(r#"{"Constant": -1.5}"#).unwrap(),
        PriorMean::Constant(-1.5)
    );
    // Configurations written before the prior mean existed keep the zero prior.
    let old: FitOptions = serde_json::from_str(r#"{"normalize_output": false}"#).unwrap();
    assert_eq!(old.prior_mean, PriorMean::Zero);
}
