//! Sparse GP against the exact GP, streaming against batch fits, inducing-point selection,
//! and the configuration-selected `Regressor`.

use pmcts_gp::faer::{Mat, Side};
use pmcts_gp::{
    ExactGp, FitOptions, GpError, HyperparameterSearch, InducingSelection, Kernel, KernelKind,
    Model, ModelConfig, PredictiveVariance, Regressor, SparseConfig, SparseGp,
    select_inducing_points,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{KINDS, field, grid, max_abs_diff, smooth_data};

fn predict(model: &dyn Regressor, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = x.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    model
        .predict(x, &mut mean, &mut variance, PredictiveVariance::Observation)
        .unwrap();
    (mean, variance)
}

#[test]
fn with_all_inputs_as_inducing_points_sparse_equals_exact() {
    for kind in KINDS {
        for normalize_output in [false, true] {
            let options = FitOptions {
                normalize_output,
                ..FitOptions::default()
            };
            let (x, y) = smooth_data(50, 40);
            let kernel = Kernel::isotropic(kind, 0.8, 1.2).unwrap();
            let exact = ExactGp::fit(kernel.clone(), 0.05, &x, 2, &y, options).unwrap();
            let config = SparseConfig {
                n_inducing: 40,
                ..SparseConfig::default()
            };
            let mut rng = ChaCha8Rng::seed_from_u64(0);
            let sparse =
                SparseGp::fit(kernel.clone(), 0.05, &x, 2, &y, &config, options, &mut rng).unwrap();
            assert_eq!(sparse.inducing_points(), &x[..]);
            let test = grid(6);
            let (mean_e, var_e) = predict(&exact, &test);
            let (mean_s, var_s) = predict(&sparse, &test);
            // K(Z, Z) = K(X, X) is only moderately conditioned (smallest eigenvalue 7.6e-3 for
            // the RBF, 2.8e-2 to 0.16 for the Matern kernels, largest 3.6 at most), far from
            // needing jitter: none may be added (a jitter would move the sparse model away from
            // the exact one, and the tolerances would have to grow with it).
            assert!(smallest_eigenvalue(&kernel, &x) > 1e-3, "{kind:?}");
            assert_eq!(
                (exact.jitter(), sparse.jitter()),
                (0.0, 0.0),
                "{kind:?}: jitter"
            );
            // Agreement is to rounding of the two formulations.
            let tolerance = 1e-7;
            assert!(
                max_abs_diff(&mean_e, &mean_s) < tolerance,
                "{kind:?}: mean {}",
                max_abs_diff(&mean_e, &mean_s)
            );
            assert!(
                max_abs_diff(&var_e, &var_s) < tolerance,
                "{kind:?}: variance {}",
                max_abs_diff(&var_e, &var_s)
            );
            let gap = (exact.log_marginal_likelihood() - sparse.log_marginal_likelihood()).abs();
            assert!(gap < 1e-6, "{kind:?}: bound gap {gap}");
        }
    }
}

/// The smallest eigenvalue of the kernel matrix of the 2-D points `x`, by faer's symmetric
/// eigensolver.
fn smallest_eigenvalue(kernel: &Kernel, x: &[f64]) -> f64 {
    let n = x.len() / 2;
    let point = |i: usize| &x[2 * i..2 * i + 2];
    let matrix = Mat::from_fn(n, n, |i, j| kernel.evaluate(point(i), point(j)));
    // Sorted in nondecreasing order.
    matrix.self_adjoint_eigenvalues(Side::Lower).unwrap()[0]
}

fn rmse(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn few_inducing_points_stay_close_to_the_exact_gp_on_a_smooth_field() {
    let (x, y) = smooth_data(51, 800);
    let kernel = Kernel::isotropic(KernelKind::Matern52, 0.5, 2.0).unwrap();
    let exact = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, FitOptions::default()).unwrap();
    let test = grid(25);
    let truth: Vec<f64> = test.chunks(2).map(|p| field(p[0], p[1])).collect();
    let (mean_exact, _) = predict(&exact, &test);
    let exact_rmse = rmse(&mean_exact, &truth);
    for selection in [
        InducingSelection::GreedyVariance,
        InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
        InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 5,
        },
    ] {
        let config = SparseConfig {
            n_inducing: 80,
            selection,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let sparse = SparseGp::fit(
            kernel.clone(),
            0.01,
            &x,
            2,
            &y,
            &config,
            FitOptions::default(),
            &mut rng,
        )
        .unwrap();
        assert_eq!(sparse.n_inducing(), 80);
        let (mean_sparse, _) = predict(&sparse, &test);
        let sparse_rmse = rmse(&mean_sparse, &truth);
        // Stated margin: with M = n / 10 the sparse RMSE is within 0.01 of the exact RMSE.
        assert!(
            sparse_rmse <= exact_rmse + 0.01,
            "{selection:?}: sparse RMSE {sparse_rmse} vs exact {exact_rmse}"
        );
        // The collapsed bound lower-bounds the exact log marginal likelihood.
        assert!(sparse.log_marginal_likelihood() <= exact.log_marginal_likelihood() + 1e-6);
    }
}

#[test]
fn streaming_samples_equals_a_batch_fit_with_the_same_inducing_points() {
    for normalize_output in [false, true] {
        let options = FitOptions {
            normalize_output,
            ..FitOptions::default()
        };
        let (x, y) = smooth_data(52, 120);
        let kernel = Kernel::ard(KernelKind::Rbf, 0.7, &[1.5, 2.5]).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let inducing = select_inducing_points(
            &kernel,
            &x[..120],
            2,
            25,
            InducingSelection::GreedyVariance,
            &mut rng,
        )
        .unwrap();
        let mut streaming = SparseGp::with_inducing(
            kernel.clone(),
            0.02,
            &x[..120],
            2,
            &y[..60],
            &inducing,
            options,
        )
        .unwrap();
        streaming.add_samples(&x[120..130], &y[60..65]).unwrap();
        for i in 65..120 {
            streaming
                .add_samples(&x[2 * i..2 * i + 2], &y[i..i + 1])
                .unwrap();
        }
        let batch = SparseGp::with_inducing(kernel, 0.02, &x, 2, &y, &inducing, options).unwrap();
        let test = grid(7);
        let (mean_s, var_s) = predict(&streaming, &test);
        let (mean_b, var_b) = predict(&batch, &test);
        assert!(
            max_abs_diff(&mean_s, &mean_b) < 1e-9,
            "mean {}",
            max_abs_diff(&mean_s, &mean_b)
        );
        assert!(
            max_abs_diff(&var_s, &var_b) < 1e-9,
            "variance {}",
            max_abs_diff(&var_s, &var_b)
        );
        assert!(
            (streaming.log_marginal_likelihood() - batch.log_marginal_likelihood()).abs() < 1e-8
        );
    }
}

#[test]
fn inducing_selection_is_seeded_and_picks_distinct_inputs() {
    let (x, _) = smooth_data(53, 300);
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
    for selection in [
        InducingSelection::GreedyVariance,
        InducingSelection::KMeansPlusPlus {
            lloyd_iterations: 0,
        },
    ] {
        let pick = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            select_inducing_points(&kernel, &x, 2, 30, selection, &mut rng).unwrap()
        };
        let a = pick(1);
        assert_eq!(a, pick(1));
        assert_ne!(a, pick(2));
        let mut rows: Vec<&[f64]> = a.chunks(2).collect();
        for row in &rows {
            assert!(
                x.chunks(2).any(|p| p == *row),
                "inducing point not an input"
            );
        }
        rows.sort_by(|p, q| p.partial_cmp(q).unwrap());
        rows.dedup();
        assert_eq!(rows.len(), 30);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    assert_eq!(
        select_inducing_points(
            &kernel,
            &x,
            2,
            0,
            InducingSelection::GreedyVariance,
            &mut rng
        ),
        Err(GpError::InvalidConfig {
            setting: "n_inducing",
            value: 0.0
        })
    );
}

#[test]
fn hyperparameter_fits_improve_both_objectives_through_the_trait() {
    let (x, y) = smooth_data(54, 150);
    let kernel = Kernel::isotropic(KernelKind::Matern32, 3.0, 0.3).unwrap();
    let search = HyperparameterSearch {
        restarts: 1,
        max_iterations: 60,
        ..HyperparameterSearch::default()
    };
    for config in [
        ModelConfig::Exact,
        ModelConfig::Sparse(SparseConfig {
            n_inducing: 40,
            selection: InducingSelection::KMeansPlusPlus {
                lloyd_iterations: 2,
            },
        }),
    ] {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut model: Model = config
            .build(
                kernel.clone(),
                0.2,
                &x,
                2,
                &y,
                FitOptions::default(),
                &mut rng,
            )
            .unwrap();
        let before = model.log_marginal_likelihood();
        let report = model.refit_hyperparameters(&mut rng, &search).unwrap();
        assert!(
            report.log_marginal_likelihood > before + 1.0,
            "{config:?}: {before} -> {}",
            report.log_marginal_likelihood
        );
        assert!((report.log_marginal_likelihood - model.log_marginal_likelihood()).abs() < 1e-9);
        assert!(model.noise_variance() < 0.2);
        let boxed: Box<dyn Regressor> = Box::new(model);
        assert_eq!(boxed.n_samples(), 150);
        assert_eq!(boxed.dim(), 2);
    }
}

#[cfg(feature = "serde")]
#[test]
fn configurations_round_trip_through_serde() {
    let configs = [
        ModelConfig::Exact,
        ModelConfig::Sparse(SparseConfig {
            n_inducing: 500,
            selection: InducingSelection::GreedyVariance,
        }),
    ];
    for config in configs {
        let json = serde_json::to_string(&config).unwrap();
        assert_eq!(serde_json::from_str::<ModelConfig>(&json).unwrap(), config);
    }
    let kernel = Kernel::ard(KernelKind::Matern12, 0.5, &[1.0, 3.0]).unwrap();
    let json = serde_json::to_string(&kernel).unwrap();
    assert_eq!(serde_json::from_str::<Kernel>(&json).unwrap(), kernel);
    let options: FitOptions = serde_json::from_str(r#"{"normalize_output": true}"#).unwrap();
    assert!(options.normalize_output);
    assert_eq!(options.initial_jitter, FitOptions::default().initial_jitter);
}
