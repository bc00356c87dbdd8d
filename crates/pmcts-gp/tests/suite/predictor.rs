//! `PointPredictor` against the GPs' own predictions, before and after observations, on both
//! back ends; blocked evaluation, sharing between threads, and input errors.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, GridPosterior, Kernel, KernelKind, PointPredictor,
    PredictiveVariance, Regressor, SparseGp,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{KINDS, grid, max_abs_diff, smooth_data, uniform};

/// `t` random points over `[-1, 11)^2`, a little past the data: more than two blocks.
fn random_points(seed: u64, t: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2 * t).map(|_| uniform(&mut rng, -1.0, 11.0)).collect()
}

fn reference(model: &dyn Regressor, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = points.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    model
        .predict(points, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    (mean, variance)
}

fn predicted(predictor: &PointPredictor<'_>, points: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let t = points.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    predictor
        .mean_and_variance(points, &mut mean, &mut variance)
        .unwrap();
    // The mean alone is the same computation.
    let mut mean_only = vec![0.0; t];
    predictor.mean(points, &mut mean_only).unwrap();
    assert_eq!(mean_only, mean);
    (mean, variance)
}

fn assert_close(got: &(Vec<f64>, Vec<f64>), want: &(Vec<f64>, Vec<f64>), tolerance: f64) {
    let (mean_error, variance_error) =
        (max_abs_diff(&got.0, &want.0), max_abs_diff(&got.1, &want.1));
    assert!(
        mean_error < tolerance && variance_error < tolerance,
        "mean {mean_error:e}, variance {variance_error:e}"
    );
}

/// Extra samples observed after the posterior is built.
const EXTRA: [([f64; 2], f64); 5] = [
    ([1.5, 8.5], 0.3),
    ([9.0, 0.5], -0.6),
    ([5.0, 5.0], 0.2),
    ([1.5, 8.5], 0.35),
    ([12.0, 3.0], 0.0),
];

fn with_extra(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let mut x = x.to_vec();
    let mut y = y.to_vec();
    for (point, value) in EXTRA {
        x.extend_from_slice(&point);
        y.push(value);
    }
    (x, y)
}

#[test]
fn the_exact_predictor_is_the_exact_gp() {
    let points = random_points(70, 600);
    let grid_points = grid(5);
    for kind in KINDS {
        let (x, y) = smooth_data(71, 40);
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let options = FitOptions::default();
        let gp = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
        let mut posterior = GridPosterior::new(&gp, &grid_points).unwrap();
        let predictor = posterior.predictor();
        assert_eq!(predictor.n_centres(), 40);
        assert_close(
            &predicted(&predictor, &points),
            &reference(&gp, &points),
            1e-10,
        );
        for (point, value) in EXTRA {
            posterior.observe_point(&point, value).unwrap();
        }
        let (x_all, y_all) = with_extra(&x, &y);
        let refit = ExactGp::fit(kernel, 0.01, &x_all, 2, &y_all, options).unwrap();
        let predictor = posterior.predictor();
        assert_eq!(predictor.n_centres(), 45);
        assert_close(
            &predicted(&predictor, &points),
            &reference(&refit, &points),
            1e-9,
        );
        // At the grid points it is the grid posterior.
        let m = posterior.n_points();
        let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
        posterior.means(&mut mean);
        posterior.variances(&mut variance);
        assert_close(
            &predicted(&predictor, &grid_points),
            &(mean, variance),
            1e-9,
        );
    }
}

#[test]
fn the_sparse_predictor_is_the_sparse_gp() {
    let points = random_points(72, 700);
    let grid_points = grid(5);
    for kind in KINDS {
        let (x, y) = smooth_data(73, 80);
        let inducing = &x[..2 * 25];
        let kernel = Kernel::isotropic(kind, 0.8, 1.7).unwrap();
        let options = FitOptions::default();
        let gp =
            SparseGp::with_inducing(kernel.clone(), 0.02, &x, 2, &y, inducing, options).unwrap();
        let mut posterior = GridPosterior::from_sparse(&gp, &grid_points).unwrap();
        let predictor = posterior.predictor();
        assert_eq!(predictor.n_centres(), 25);
        assert_close(
            &predicted(&predictor, &points),
            &reference(&gp, &points),
            1e-10,
        );
        for (point, value) in EXTRA {
            posterior.observe_point(&point, value).unwrap();
        }
        let (x_all, y_all) = with_extra(&x, &y);
        let refit =
            SparseGp::with_inducing(kernel, 0.02, &x_all, 2, &y_all, inducing, options).unwrap();
        let predictor = posterior.predictor();
        assert_eq!(predictor.n_centres(), 25);
        assert_close(
            &predicted(&predictor, &points),
            &reference(&refit, &points),
            1e-9,
        );
    }
}

#[test]
fn predictors_report_target_units_under_normalisation() {
    let points = random_points(74, 300);
    let grid_points = grid(4);
    let options = FitOptions {
        normalize_output: true,
        ..FitOptions::default()
    };
    let (x, y) = smooth_data(75, 50);
    let y: Vec<f64> = y.iter().map(|v| 10.0 + 3.0 * v).collect();
    let kernel = Kernel::isotropic(KernelKind::Matern32, 0.9, 2.0).unwrap();
    let exact = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, options).unwrap();
    let sparse = SparseGp::with_inducing(kernel, 0.01, &x, 2, &y, &x[..2 * 30], options).unwrap();
    let exact_posterior = GridPosterior::new(&exact, &grid_points).unwrap();
    let sparse_posterior = GridPosterior::from_sparse(&sparse, &grid_points).unwrap();
    assert_close(
        &predicted(&exact_posterior.predictor(), &points),
        &reference(&exact, &points),
        1e-9,
    );
    assert_close(
        &predicted(&sparse_posterior.predictor(), &points),
        &reference(&sparse, &points),
        1e-9,
    );
}

#[test]
fn a_prior_predictor_predicts_the_prior() {
    let kernel = Kernel::isotropic(KernelKind::Rbf, 2.0, 1.0).unwrap();
    let gp = ExactGp::prior(kernel, 0.1, 2, FitOptions::default()).unwrap();
    let posterior = GridPosterior::new(&gp, &grid(3)).unwrap();
    let predictor = posterior.predictor();
    assert_eq!(predictor.n_centres(), 0);
    let (mean, variance) = predicted(&predictor, &random_points(76, 10));
    assert!(mean.iter().all(|&v| v == 0.0));
    assert!(variance.iter().all(|&v| v == 2.0));
    // No points at all is fine too.
    predictor.mean(&[], &mut []).unwrap();
}

const _: () = {
    const fn assert_sync<T: Sync>() {}
    assert_sync::<PointPredictor<'static>>();
};

#[test]
fn threads_share_one_predictor() {
    let (x, y) = smooth_data(77, 60);
    let kernel = Kernel::isotropic(KernelKind::Matern52, 0.8, 1.5).unwrap();
    let gp =
        SparseGp::with_inducing(kernel, 0.01, &x, 2, &y, &x[..40], FitOptions::default()).unwrap();
    let posterior = GridPosterior::from_sparse(&gp, &grid(4)).unwrap();
    let predictor = posterior.predictor();
    let points = random_points(78, 1000);
    let mut whole = vec![0.0; 1000];
    predictor.mean(&points, &mut whole).unwrap();
    let mut chunked = vec![0.0; 1000];
    std::thread::scope(|scope| {
        for (points, out) in points.chunks(2 * 300).zip(chunked.chunks_mut(300)) {
            let predictor = &predictor;
            scope.spawn(move || predictor.mean(points, out).unwrap());
        }
    });
    // Blocks start at other points, but every point's value is computed the same way.
    assert!(max_abs_diff(&whole, &chunked) < 1e-14);
    assert!(format!("{predictor:?}").contains("n_centres: 20"));
}

#[test]
fn predictor_inputs_are_checked() {
    let (x, y) = smooth_data(79, 20);
    let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
    let exact = ExactGp::fit(kernel.clone(), 0.01, &x, 2, &y, FitOptions::default()).unwrap();
    let sparse =
        SparseGp::with_inducing(kernel, 0.01, &x, 2, &y, &x[..20], FitOptions::default()).unwrap();
    let posteriors = [
        GridPosterior::new(&exact, &grid(3)).unwrap(),
        GridPosterior::from_sparse(&sparse, &grid(3)).unwrap(),
    ];
    for posterior in &posteriors {
        let predictor = posterior.predictor();
        let (mut two, mut three) = ([7.0; 2], [7.0; 3]);
        assert_eq!(
            predictor.mean(&[1.0, 2.0, 3.0], &mut two),
            Err(GpError::DimensionMismatch {
                expected: 4,
                found: 3
            })
        );
        assert_eq!(
            predictor.mean(&[1.0, 2.0, 3.0, 4.0], &mut three),
            Err(GpError::DimensionMismatch {
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            predictor.mean_and_variance(&[1.0, 2.0, 3.0, 4.0], &mut two, &mut three),
            Err(GpError::DimensionMismatch {
                expected: 2,
                found: 3
            })
        );
        assert_eq!(
            predictor.mean(&[1.0, 2.0, f64::NAN, 4.0], &mut two),
            Err(GpError::NonFiniteInput { index: 1 })
        );
        assert_eq!(
            predictor.mean_and_variance(&[f64::INFINITY, 2.0, 3.0, 4.0], &mut two, &mut [0.0; 2]),
            Err(GpError::NonFiniteInput { index: 0 })
        );
        assert_eq!(
            (two, three),
            ([7.0; 2], [7.0; 3]),
            "nothing written on error"
        );
    }
}
