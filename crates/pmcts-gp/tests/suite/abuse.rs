//! Numerical abuse: coordinates from 1e-6 to 1e6, duplicated points, constant targets, noise of
//! 1e-12, length scales at the hyperparameter search's bounds. No prediction, variance or
//! variance reduction may be NaN or out of its range; a fit either succeeds (reporting the
//! jitter it needed) or fails with a typed error, never a panic. A well-conditioned case (see
//! [`is_well_conditioned`]) must fit, with no jitter.

use pmcts_gp::{
    ExactGp, FitOptions, GpError, GridPosterior, HyperparameterSearch, Kernel, PredictiveVariance,
    SequentialConditioner,
};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::{KINDS, uniform};

/// The largest condition number of the noisy kernel matrix for which a fit must succeed with
/// no jitter. Cholesky in `f64` runs to completion when about `20 n^1.5 u kappa < 1` (Higham,
/// *Accuracy and Stability of Numerical Algorithms*, 2nd ed., Theorem 10.7), that is for
/// `kappa` below about `1e12` with the at most 40 samples here; 1e8 leaves a margin of 1e4.
const WELL_CONDITIONED: f64 = 1e8;
/// The largest target magnitude that counts as moderate.
const MODERATE_TARGET: f64 = 1e3;

/// An upper bound on the condition number of `K + noise I` over the 2-D points `x`: by
/// Gershgorin's circles and because `K` is positive semi-definite, every eigenvalue lies in
/// `[max(noise, s + noise - r), s + noise + r]`, with `s` the signal variance (the diagonal of
/// `K`) and `r` the largest sum of absolute off-diagonal entries of a row.
fn condition_bound(kernel: &Kernel, noise: f64, x: &[f64]) -> f64 {
    let points: Vec<&[f64]> = x.chunks(2).collect();
    let row_sum = |i: usize| -> f64 {
        let others = points.iter().enumerate().filter(|&(j, _)| j != i);
        others
            .map(|(_, b)| kernel.evaluate(points[i], b).abs())
            .sum()
    };
    let off_diagonal = (0..points.len()).map(row_sum).fold(0.0, f64::max);
    let signal = kernel.signal_variance();
    (signal + noise + off_diagonal) / noise.max(signal + noise - off_diagonal)
}

/// A case is well conditioned when its targets are finite and moderate (`|y| <= 1e3`) and the
/// bound on the condition number of `K + noise I` is at most [`WELL_CONDITIONED`]. Two families
/// of the generator below are: every case with noise 1e-2 (the bound is at most
/// `1 + n s / noise`, 4001 for `s = 1` and `n <= 40`, duplicated points or not), and a case with
/// noise 1e-12 whose inputs are far apart relative to the length scale (off-diagonal row sums
/// below `s`). Such a fit must succeed, with no jitter, and predict finite values; every other
/// case is abuse, which must only not panic.
fn is_well_conditioned(kernel: &Kernel, noise: f64, x: &[f64], y: &[f64]) -> bool {
    y.iter()
        .all(|v| v.is_finite() && v.abs() <= MODERATE_TARGET)
        && condition_bound(kernel, noise, x) <= WELL_CONDITIONED
}

/// Everything the checks need of one abused fit.
fn check_fit(gp: &ExactGp, grid: &[f64], scale: f64) -> Result<(), TestCaseError> {
    let jitter = gp.jitter();
    prop_assert!(jitter.is_finite() && jitter >= 0.0, "jitter {}", jitter);
    let m = grid.len() / 2;
    let (mut mean, mut variance) = (vec![0.0; m], vec![0.0; m]);
    gp.predict(grid, &mut mean, &mut variance, PredictiveVariance::Latent)
        .unwrap();
    let (offset, output_scale) = gp.output_transform();
    let prior = gp.kernel().signal_variance() * output_scale * output_scale;
    for (cell, (&mu, &var)) in mean.iter().zip(&variance).enumerate() {
        prop_assert!(
            mu.is_finite(),
            "mean {} at cell {} (scale {})",
            mu,
            cell,
            scale
        );
        prop_assert!(
            var.is_finite() && var >= 0.0 && var <= prior * (1.0 + 1e-9),
            "variance {} at cell {} (prior {}, scale {})",
            var,
            cell,
            prior,
            scale
        );
    }
    prop_assert!(offset.is_finite() && output_scale.is_finite() && output_scale > 0.0);
    match GridPosterior::new(gp, grid) {
        Ok(posterior) => {
            let total = posterior.total_variance();
            prop_assert!(
                total.is_finite() && total >= 0.0,
                "total variance {}",
                total
            );
            let mut scratch = SequentialConditioner::with_capacity(&posterior, 8);
            let mut removed = 0.0;
            for cell in [0, m / 3, m / 2, m / 3, m - 1] {
                match scratch.add_grid_point(cell) {
                    Ok(gain) => {
                        prop_assert!(gain.is_finite() && gain >= 0.0, "gain {}", gain);
                        removed += gain;
                    }
                    Err(error) => prop_assert!(
                        matches!(error, GpError::NotPositiveDefinite { .. }),
                        "{:?}",
                        error
                    ),
                }
            }
            prop_assert!(
                removed <= total * (1.0 + 1e-9) + 1e-300,
                "{} > {}",
                removed,
                total
            );
            for cell in 0..m {
                let var = scratch.conditional_variance(cell).unwrap();
                prop_assert!(
                    var.is_finite() && var >= 0.0,
                    "conditional variance {}",
                    var
                );
            }
        }
        Err(error) => prop_assert!(
            matches!(error, GpError::NotPositiveDefinite { .. }),
            "{:?}",
            error
        ),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn abused_inputs_give_finite_predictions_and_valid_variances(
        scale_exponent in -6i32..=6,
        length_at_bound in 0usize..3,
        kind in 0usize..4,
        n in 1usize..30,
        duplicates in 0usize..10,
        constant in any::<bool>(),
        tiny_noise in any::<bool>(),
        normalize_output in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let scale = 10f64.powi(scale_exponent);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut x: Vec<f64> = (0..2 * n).map(|_| scale * uniform(&mut rng, 0.0, 10.0)).collect();
        for copy in 0..duplicates.min(n) {
            let (a, b) = (x[2 * copy], x[2 * copy + 1]);
            x.extend_from_slice(&[a, b]);
        }
        let y: Vec<f64> = x
            .chunks(2)
            .map(|p| if constant { 3.5 } else { (p[0] / scale).sin() + (p[1] / scale).cos() })
            .collect();
        let bounds = HyperparameterSearch::default().length_scale_bounds;
        let length = [bounds.0, 3.0 * scale, bounds.1][length_at_bound];
        let noise = if tiny_noise { 1e-12 } else { 1e-2 };
        let kernel = Kernel::isotropic(KINDS[kind], 1.0, length).unwrap();
        let options = FitOptions { normalize_output, ..FitOptions::default() };
        let grid: Vec<f64> = (0..36)
            .flat_map(|i| [scale * (i % 6) as f64 * 2.0, scale * (i / 6) as f64 * 2.0])
            .collect();
        let well_conditioned = is_well_conditioned(&kernel, noise, &x, &y);
        let mut gp = match ExactGp::fit(kernel.clone(), noise, &x, 2, &y, options) {
            Ok(gp) => gp,
            Err(error) => {
                prop_assert!(
                    !well_conditioned,
                    "a well-conditioned fit failed: {:?} (condition bound {})",
                    error,
                    condition_bound(&kernel, noise, &x)
                );
                prop_assert!(
                    matches!(error, GpError::NotPositiveDefinite { .. }),
                    "{:?}", error
                );
                return Ok(());
            }
        };
        if well_conditioned {
            prop_assert_eq!(gp.jitter(), 0.0, "a well-conditioned fit needed jitter");
        }
        check_fit(&gp, &grid, scale)?;
        // Streaming updates at the same scale, one of them a duplicate.
        let (extra_x, extra_y) = ([x[0], x[1], scale * 5.0, scale * 5.0], [y[0], 0.25]);
        let all_x: Vec<f64> = x.iter().chain(&extra_x).copied().collect();
        let all_y: Vec<f64> = y.iter().chain(&extra_y).copied().collect();
        let still_well_conditioned = is_well_conditioned(&kernel, noise, &all_x, &all_y);
        match gp.add_samples(&extra_x, &extra_y) {
            Ok(()) => {
                if still_well_conditioned {
                    prop_assert_eq!(gp.jitter(), 0.0, "well-conditioned samples needed jitter");
                }
                check_fit(&gp, &grid, scale)?;
            }
            Err(error) => {
                prop_assert!(
                    !still_well_conditioned,
                    "adding well-conditioned samples failed: {:?}",
                    error
                );
                prop_assert!(
                    matches!(error, GpError::NotPositiveDefinite { .. }),
                    "{:?}", error
                );
            }
        }
    }
}

/// Duplicated points: with noise 1e-12 the noisy kernel matrix stays positive definite and no
/// jitter is needed (reported as 0); without noise it is singular, and the fit adds jitter and
/// reports it, within the configured largest jitter.
#[test]
fn duplicated_points_report_the_jitter_they_needed() {
    let kernel = Kernel::isotropic(pmcts_gp::KernelKind::Rbf, 1.0, 2.0).unwrap();
    let x = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 4.0, 2.0];
    let y = [0.3, 0.3, 0.3, -0.1];
    let tiny = ExactGp::fit(kernel.clone(), 1e-12, &x, 2, &y, FitOptions::default()).unwrap();
    assert_eq!(tiny.jitter(), 0.0);
    let exact = ExactGp::fit(kernel, 0.0, &x, 2, &y, FitOptions::default()).unwrap();
    let options = FitOptions::default();
    // The jitter is relative to the mean diagonal (1 here).
    assert!(
        exact.jitter() >= options.initial_jitter && exact.jitter() <= options.max_jitter,
        "jitter {}",
        exact.jitter()
    );
    let (mut mean, mut variance) = ([0.0; 2], [0.0; 2]);
    exact
        .predict(
            &[1.0, 1.0, 4.0, 2.0],
            &mut mean,
            &mut variance,
            PredictiveVariance::Latent,
        )
        .unwrap();
    assert!(
        (mean[0] - 0.3).abs() < 1e-3 && (mean[1] + 0.1).abs() < 1e-3,
        "{mean:?}"
    );
    assert!(
        variance.iter().all(|v| v.is_finite() && *v >= 0.0),
        "{variance:?}"
    );
}

#[test]
fn variances_whose_sum_overflows_are_an_error_not_a_hang() {
    // signal variance + noise variance overflows to infinity: the jitter escalation used to
    // loop forever on an infinite scale.
    let kernel = Kernel::isotropic(pmcts_gp::KernelKind::Rbf, 1e308, 1.0).unwrap();
    let result = ExactGp::fit(
        kernel,
        1e308,
        &[0.0, 0.0, 1.0, 1.0],
        2,
        &[0.1, 0.2],
        FitOptions::default(),
    );
    assert!(result.is_err(), "{result:?}");
}
