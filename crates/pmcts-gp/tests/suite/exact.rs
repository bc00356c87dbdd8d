//! Exact GP: incremental updates against refits, numerical robustness and input errors.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, Hyperparameter, Kernel, KernelKind, PredictiveVariance,
};

use super::{KINDS, fitted, grid, max_abs_diff, smooth_data};

fn predictions(gp: &ExactGp, x_test: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = x_test.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(
        x_test,
        &mut mean,
        &mut variance,
        PredictiveVariance::Observation,
    )
    .unwrap();
    (mean, variance)
}

fn assert_same_model(a: &ExactGp, b: &ExactGp, tolerance: f64) {
    let test = grid(7);
    let (mean_a, var_a) = predictions(a, &test);
    let (mean_b, var_b) = predictions(b, &test);
    assert!(
        max_abs_diff(&mean_a, &mean_b) < tolerance,
        "means differ by {}",
        max_abs_diff(&mean_a, &mean_b)
    );
    assert!(
        max_abs_diff(&var_a, &var_b) < tolerance,
        "variances differ by {}",
        max_abs_diff(&var_a, &var_b)
    );
    let lml = (a.log_marginal_likelihood() - b.log_marginal_likelihood()).abs();
    assert!(
        lml < tolerance * 10.0,
        "log marginal likelihoods differ by {lml}"
    );
}

#[test]
fn adding_samples_equals_refit_for_every_kernel_and_block_size() {
    for (case, kind) in KINDS.into_iter().enumerate() {
        for normalize_output in [false, true] {
            let options = FitOptions {
                normalize_output,
                ..FitOptions::default()
            };
            let (x, y) = smooth_data(10 + case as u64, 60);
            let kernel = Kernel::ard(kind, 0.9, &[1.3, 2.1]).unwrap();
            let mut incremental =
                ExactGp::fit(kernel.clone(), 0.02, &x[..40], 2, &y[..20], options).unwrap();
            // Blocks of 1, 4 and 15 samples.
            let mut at = 20;
            for block in [1, 4, 15] {
                incremental
                    .add_samples(&x[2 * at..2 * (at + block)], &y[at..at + block])
                    .unwrap();
                at += block;
            }
            assert_eq!(incremental.n_samples(), 40);
            let refit = ExactGp::fit(kernel, 0.02, &x[..80], 2, &y[..40], options).unwrap();
            assert_same_model(&incremental, &refit, 1e-9);
        }
    }
}

#[test]
fn predictions_follow_every_change_of_the_model() {
    // `K^-1 y` is made lazily by the first mean prediction after a change; predicting between
    // changes catches a stale copy.
    let (x, y) = smooth_data(31, 40);
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.4).unwrap();
    let options = FitOptions {
        normalize_output: true,
        ..FitOptions::default()
    };
    let test = grid(5);
    let mut gp = ExactGp::fit(kernel.clone(), 0.01, &x[..40], 2, &y[..20], options).unwrap();
    let mut mean = vec![0.0; test.len() / 2];
    let check = |gp: &ExactGp, x: &[f64], y: &[f64], kernel: &Kernel, mean: &mut [f64]| {
        gp.predict_mean(&test, mean).unwrap();
        let refit = ExactGp::fit(kernel.clone(), gp.noise_variance(), x, 2, y, options).unwrap();
        let mut expected = vec![0.0; mean.len()];
        refit.predict_mean(&test, &mut expected).unwrap();
        assert!(max_abs_diff(mean, &expected) < 1e-9);
        assert_same_model(gp, &refit, 1e-9);
    };
    check(&gp, &x[..40], &y[..20], &kernel, &mut mean);
    for at in 20..25 {
        gp.add_samples(&x[2 * at..2 * at + 2], &y[at..=at]).unwrap();
        check(&gp, &x[..2 * at + 2], &y[..=at], &kernel, &mut mean);
    }
    gp.remove_oldest(3).unwrap();
    check(&gp, &x[6..50], &y[3..25], &kernel, &mut mean);
    let wider = Kernel::isotropic(KernelKind::Rbf, 1.0, 2.0).unwrap();
    gp.set_hyperparameters(wider.clone(), 0.02).unwrap();
    check(&gp, &x[6..50], &y[3..25], &wider, &mut mean);
}

#[test]
fn adding_to_an_empty_model_equals_fit() {
    let (x, y) = smooth_data(3, 12);
    let kernel = Kernel::isotropic(KernelKind::Matern32, 1.0, 1.5).unwrap();
    let mut gp = ExactGp::prior(kernel.clone(), 0.01, 2, FitOptions::default()).unwrap();
    gp.add_samples(&x, &y).unwrap();
    let refit = ExactGp::fit(kernel, 0.01, &x, 2, &y, FitOptions::default()).unwrap();
    assert_same_model(&gp, &refit, 1e-12);
}

#[test]
fn removing_oldest_equals_refit_on_the_window() {
    for kind in KINDS {
        let (x, y) = smooth_data(21, 70);
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let mut window =
            ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, FitOptions::default()).unwrap();
        window.remove_oldest(1).unwrap();
        window.remove_oldest(9).unwrap();
        // Slide further: add 5, drop 5.
        let (x_new, y_new) = smooth_data(22, 5);
        window.add_samples(&x_new, &y_new).unwrap();
        window.remove_oldest(5).unwrap();
        let mut x_ref = x[2 * 15..].to_vec();
        x_ref.extend_from_slice(&x_new);
        let mut y_ref = y[15..].to_vec();
        y_ref.extend_from_slice(&y_new);
        let refit = ExactGp::fit(kernel, 0.01, &x_ref, 2, &y_ref, FitOptions::default()).unwrap();
        assert_eq!(window.inputs(), refit.inputs());
        assert_same_model(&window, &refit, 1e-9);
    }
}

#[test]
fn removing_everything_gives_the_prior_and_too_many_is_an_error() {
    let mut gp = fitted(KernelKind::Rbf, 4, 10, 0.01);
    assert_eq!(
        gp.remove_oldest(11),
        Err(GpError::NotEnoughSamples {
            requested: 11,
            available: 10
        })
    );
    gp.remove_oldest(10).unwrap();
    assert_eq!(gp.n_samples(), 0);
    let (mean, variance) = predictions(&gp, &[3.0, 3.0]);
    assert_eq!(mean, vec![0.0]);
    assert!((variance[0] - (0.8 + 0.01)).abs() < 1e-15);
}

#[test]
fn empty_training_set_gives_the_prior() {
    for kind in KINDS {
        let kernel = Kernel::isotropic(kind, 2.5, 1.0).unwrap();
        for options in [
            FitOptions::default(),
            FitOptions {
                normalize_output: true,
                ..FitOptions::default()
            },
        ] {
            let gp = ExactGp::fit(kernel.clone(), 0.1, &[], 2, &[], options).unwrap();
            let (mut mean, mut variance) = ([1.0; 2], [0.0; 2]);
            gp.predict(
                &[0.0, 0.0, 5.0, -3.0],
                &mut mean,
                &mut variance,
                PredictiveVariance::Latent,
            )
            .unwrap();
            assert_eq!(mean, [0.0, 0.0]);
            assert_eq!(variance, [2.5, 2.5]);
            assert_eq!(gp.log_marginal_likelihood(), 0.0);
        }
    }
}

#[test]
fn duplicate_inputs_with_noise_need_no_jitter_and_without_noise_get_reported_jitter() {
    let x = [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 1.0, 1.0];
    let y = [0.5, 0.7, 0.1, 0.6];
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
    let noisy = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, FitOptions::default()).unwrap();
    assert_eq!(noisy.jitter(), 0.0);
    let (mean, _) = predictions(&noisy, &[1.0, 1.0]);
    // Three noisy looks at the same point average out.
    assert!((mean[0] - 0.6).abs() < 0.02, "mean {}", mean[0]);
    let noiseless = ExactGp::fit(kernel.clone(), 0.0, &x, 2, &y, FitOptions::default()).unwrap();
    assert!(
        noiseless.jitter() > 0.0,
        "escalating jitter must be reported"
    );
    assert!(noiseless.jitter() <= 1e-2);
    // Adding a duplicate to a noiseless model escalates again instead of failing.
    let mut growing =
        ExactGp::fit(kernel, 0.0, &x[..4], 2, &y[..2], FitOptions::default()).unwrap();
    let jitter_before = growing.jitter();
    growing.add_samples(&[1.0, 1.0], &[0.6]).unwrap();
    assert!(growing.jitter() >= jitter_before);
    assert!(growing.log_marginal_likelihood().is_finite());
}

#[test]
fn jitter_limit_gives_a_typed_error() {
    let x = [0.0, 0.0, 0.0, 0.0];
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
    let options = FitOptions {
        initial_jitter: 1e-300,
        max_jitter: 1e-299,
        ..FitOptions::default()
    };
    let result = ExactGp::fit(kernel, 0.0, &x, 2, &[1.0, 1.0], options);
    assert!(
        matches!(result, Err(GpError::NotPositiveDefinite { .. })),
        "{result:?}"
    );
}

#[test]
fn bad_inputs_are_rejected_with_the_offending_index() {
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
    let options = FitOptions::default();
    let table: [(&[f64], &[f64], usize, GpError); 6] = [
        (
            &[0.0, 0.0, f64::NAN, 1.0],
            &[1.0, 2.0],
            2,
            GpError::NonFiniteInput { index: 1 },
        ),
        (
            &[0.0, f64::INFINITY, 1.0, 1.0],
            &[1.0, 2.0],
            2,
            GpError::NonFiniteInput { index: 0 },
        ),
        (
            &[0.0, 0.0, 1.0, 1.0],
            &[1.0, f64::NAN],
            2,
            GpError::NonFiniteTarget { index: 1 },
        ),
        (
            &[0.0, 0.0, 1.0],
            &[1.0, 2.0],
            2,
            GpError::DimensionMismatch {
                expected: 4,
                found: 3,
            },
        ),
        (
            &[0.0, 0.0, 1.0, 1.0],
            &[1.0],
            2,
            GpError::DimensionMismatch {
                expected: 2,
                found: 1,
            },
        ),
        (
            &[0.0, 0.0],
            &[1.0],
            0,
            GpError::DimensionMismatch {
                expected: 1,
                found: 0,
            },
        ),
    ];
    for (x, y, dim, expected) in table {
        let result = ExactGp::fit(kernel.clone(), 0.01, x, dim, y, options);
        assert_eq!(result.err(), Some(expected), "x = {x:?}, y = {y:?}");
    }
    assert_eq!(
        ExactGp::fit(kernel.clone(), -1.0, &[], 2, &[], options).err(),
        Some(GpError::InvalidHyperparameter {
            which: Hyperparameter::NoiseVariance,
            value: -1.0
        })
    );
    assert_eq!(
        Kernel::isotropic(KernelKind::Rbf, 0.0, 1.0).err(),
        Some(GpError::InvalidHyperparameter {
            which: Hyperparameter::SignalVariance,
            value: 0.0
        })
    );
    assert!(matches!(
        Kernel::ard(KernelKind::Rbf, 1.0, &[1.0, f64::NAN]),
        Err(GpError::InvalidHyperparameter {
            which: Hyperparameter::LengthScale { index: 1 },
            ..
        })
    ));
    // An ARD kernel needs one length scale per dimension.
    let ard = Kernel::ard(KernelKind::Rbf, 1.0, &[1.0, 2.0]).unwrap();
    assert_eq!(
        ExactGp::fit(ard, 0.01, &[0.0, 0.0, 0.0], 3, &[1.0], options).err(),
        Some(GpError::DimensionMismatch {
            expected: 2,
            found: 3
        })
    );
    // Adding and predicting check too, and a failed add leaves the model unchanged.
    let mut gp = fitted(KernelKind::Matern52, 1, 8, 0.01);
    assert_eq!(
        gp.add_samples(&[1.0, f64::NAN], &[0.0]),
        Err(GpError::NonFiniteInput { index: 0 })
    );
    assert_eq!(
        gp.add_samples(&[1.0, 1.0], &[f64::INFINITY]),
        Err(GpError::NonFiniteTarget { index: 0 })
    );
    assert_eq!(gp.n_samples(), 8);
    let (mut mean, mut variance) = ([0.0; 2], [0.0; 1]);
    assert_eq!(
        gp.predict(
            &[0.0, 0.0, 1.0, 1.0],
            &mut mean,
            &mut variance,
            PredictiveVariance::Latent
        ),
        Err(GpError::DimensionMismatch {
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        gp.predict(
            &[0.0, 0.0, f64::NAN, 1.0],
            &mut mean,
            &mut [0.0; 2],
            PredictiveVariance::Latent
        ),
        Err(GpError::NonFiniteInput { index: 1 })
    );
    assert_eq!(
        gp.predict_mean(&[0.0, 0.0, 1.0, 1.0], &mut [0.0; 3]),
        Err(GpError::DimensionMismatch {
            expected: 2,
            found: 3
        })
    );
    let message = GpError::NonFiniteInput { index: 7 }.to_string();
    assert!(message.contains('7'), "{message}");
}

#[test]
fn normalisation_is_undone_on_prediction() {
    let (x, y) = smooth_data(5, 40);
    let shifted: Vec<f64> = y.iter().map(|v| 100.0 + 20.0 * v).collect();
    let kernel = Kernel::isotropic(KernelKind::Matern52, 1.0, 2.0).unwrap();
    let options = FitOptions {
        normalize_output: true,
        ..FitOptions::default()
    };
    let plain = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
    let scaled = ExactGp::fit(kernel, 0.01, &x, 2, &shifted, options).unwrap();
    let (mean_plain, var_plain) = predictions(&plain, &grid(5));
    let (mean_scaled, var_scaled) = predictions(&scaled, &grid(5));
    for i in 0..mean_plain.len() {
        assert!((mean_scaled[i] - (100.0 + 20.0 * mean_plain[i])).abs() < 1e-9);
        assert!((var_scaled[i] - 400.0 * var_plain[i]).abs() < 1e-9);
    }
    // Standardised targets: identical likelihoods.
    assert!((plain.log_marginal_likelihood() - scaled.log_marginal_likelihood()).abs() < 1e-9);
}

#[test]
fn predictions_interpolate_and_latent_variance_excludes_noise() {
    let gp = fitted(KernelKind::Matern32, 6, 50, 1e-6);
    let x = gp.inputs()[..20].to_vec();
    let (mut mean, mut latent, mut observed) = (vec![0.0; 10], vec![0.0; 10], vec![0.0; 10]);
    gp.predict(&x, &mut mean, &mut latent, PredictiveVariance::Latent)
        .unwrap();
    gp.predict(
        &x,
        &mut mean,
        &mut observed,
        PredictiveVariance::Observation,
    )
    .unwrap();
    for i in 0..10 {
        assert!((mean[i] - gp.targets()[i]).abs() < 1e-3);
        assert!((observed[i] - latent[i] - 1e-6).abs() < 1e-15);
        assert!(latent[i] >= 0.0 && latent[i] < 1e-5);
    }
    let mut mean_only = vec![0.0; 10];
    gp.predict_mean(&x, &mut mean_only).unwrap();
    assert_eq!(mean_only, mean);
}

/// `Parallelism::Threads` (the `rayon` feature, on in the workspace's test build through
/// pmcts-experiment's dev-dependency) runs faer's kernels on the rayon pool: the model is the
/// same as the sequential one, to rounding.
#[cfg(feature = "rayon")]
#[test]
fn threaded_fits_equal_sequential_ones() {
    use pmcts_gp::Parallelism;
    let (x, y) = smooth_data(60, 600);
    let kernel = Kernel::isotropic(KernelKind::Matern32, 0.8, 1.5).unwrap();
    let fit = |parallelism| {
        let options = FitOptions {
            parallelism,
            ..FitOptions::default()
        };
        let mut gp = ExactGp::fit(kernel.clone(), 0.01, &x[..1000], 2, &y[..500], options).unwrap();
        gp.add_samples(&x[1000..], &y[500..]).unwrap();
        gp
    };
    let sequential = fit(Parallelism::Sequential);
    for threads in [0, 2] {
        let threaded = fit(Parallelism::Threads(threads));
        assert_eq!(
            threaded.options().parallelism,
            Parallelism::Threads(threads)
        );
        assert_same_model(&sequential, &threaded, 1e-9);
    }
}
