//! Finite-difference checks of every analytic gradient: the kernel, the exact log marginal
//! likelihood and the sparse collapsed bound, over random hyperparameters (proptest).

use pmcts_gp::{ExactGp, FitOptions, Kernel, KernelKind, SparseGp};
use proptest::prelude::*;

use super::smooth_data;

const STEP: f64 = 1e-4;

fn kind_strategy() -> impl Strategy<Value = KernelKind> {
    prop_oneof![
        Just(KernelKind::Rbf),
        Just(KernelKind::Matern12),
        Just(KernelKind::Matern32),
        Just(KernelKind::Matern52),
    ]
}

/// `[ln s, ln l (one or two), ln noise]`.
fn log_parameters(ard: bool) -> impl Strategy<Value = Vec<f64>> {
    let lengths = if ard { 2 } else { 1 };
    (
        -1.0..1.0f64,
        proptest::collection::vec(-0.5..1.5f64, lengths),
        -5.0..-1.0f64,
    )
        .prop_map(|(s, l, noise)| {
            let mut out = vec![s];
            out.extend(l);
            out.push(noise);
            out
        })
}

fn kernel_from(kind: KernelKind, theta: &[f64]) -> Kernel {
    let lengths: Vec<f64> = theta[1..theta.len() - 1].iter().map(|v| v.exp()).collect();
    Kernel::ard(kind, theta[0].exp(), &lengths).unwrap()
}

/// Central differences of `f` at `theta` with steps `h` and `h / 2`, checked against
/// `analytic`. The tolerance is relative (1e-5) plus ten times the disagreement of the two
/// steps: ill-conditioned hyperparameters make `f` itself noisy at the 1e-9 level, which the
/// differences amplify; a wrong derivative shows up as a discrepancy far above both.
fn check(
    name: &str,
    theta: &[f64],
    analytic: &[f64],
    mut f: impl FnMut(&[f64]) -> f64,
) -> Result<(), TestCaseError> {
    for p in 0..theta.len() {
        let mut difference = |h: f64| {
            let mut plus = theta.to_vec();
            let mut minus = theta.to_vec();
            plus[p] += h;
            minus[p] -= h;
            (f(&plus) - f(&minus)) / (2.0 * h)
        };
        let numeric = difference(STEP);
        let half_step = difference(0.5 * STEP);
        let tolerance =
            1e-5 * numeric.abs().max(analytic[p].abs()) + 1e-7 + 10.0 * (numeric - half_step).abs();
        prop_assert!(
            (half_step - analytic[p]).abs() < tolerance,
            "{name}: parameter {p}: analytic {} vs numeric {half_step} (theta {theta:?})",
            analytic[p]
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn kernel_gradient_matches_finite_differences(
        kind in kind_strategy(),
        ard in any::<bool>(),
        theta in log_parameters(true),
        a in proptest::collection::vec(-3.0..3.0f64, 2),
        b in proptest::collection::vec(-3.0..3.0f64, 2),
    ) {
        let theta = if ard { theta[..3].to_vec() } else { theta[..2].to_vec() };
        let kernel = Kernel::ard(kind, theta[0].exp(), &theta[1..].iter().map(|v| v.exp()).collect::<Vec<_>>()).unwrap();
        let mut analytic = vec![0.0; theta.len()];
        let value = kernel.gradient(&a, &b, &mut analytic);
        prop_assert!((value - kernel.evaluate(&a, &b)).abs() < 1e-15);
        check("kernel", &theta, &analytic, |t| {
            let mut k = kernel.clone();
            k.set_log_parameters(t).unwrap();
            k.evaluate(&a, &b)
        })?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn log_marginal_likelihood_gradient_matches_finite_differences(
        kind in kind_strategy(),
        ard in any::<bool>(),
        theta in log_parameters(true),
        seed in 0u64..1000,
        normalize_output in any::<bool>(),
    ) {
        let theta = if ard { theta } else { vec![theta[0], theta[1], theta[3]] };
        let (x, y) = smooth_data(seed, 15);
        let options = FitOptions { normalize_output, ..FitOptions::default() };
        let fit = |t: &[f64]| {
            ExactGp::fit(kernel_from(kind, t), t[t.len() - 1].exp(), &x, 2, &y, options).unwrap()
        };
        let gp = fit(&theta);
        let mut analytic = vec![0.0; theta.len()];
        gp.log_marginal_likelihood_gradient(&mut analytic).unwrap();
        check("log marginal likelihood", &theta, &analytic, |t| fit(t).log_marginal_likelihood())?;
    }

    #[test]
    fn sparse_bound_gradient_matches_finite_differences(
        kind in kind_strategy(),
        ard in any::<bool>(),
        theta in log_parameters(true),
        seed in 0u64..1000,
        normalize_output in any::<bool>(),
    ) {
        let theta = if ard { theta } else { vec![theta[0], theta[1], theta[3]] };
        let (x, y) = smooth_data(seed, 30);
        // Eight inducing points spread over the data (fixed while differentiating).
        let inducing: Vec<f64> = x.chunks(2).step_by(4).take(8).flatten().copied().collect();
        let options = FitOptions { normalize_output, ..FitOptions::default() };
        let fit = |t: &[f64]| {
            SparseGp::with_inducing(kernel_from(kind, t), t[t.len() - 1].exp(), &x, 2, &y, &inducing, options)
                .unwrap()
        };
        let gp = fit(&theta);
        prop_assert_eq!(gp.jitter(), 0.0);
        let mut analytic = vec![0.0; theta.len()];
        gp.log_marginal_likelihood_gradient(&mut analytic).unwrap();
        check("collapsed bound", &theta, &analytic, |t| fit(t).log_marginal_likelihood())?;
    }
}

/// The bound's gradient where a long mission meets it: many samples along a track, inducing
/// points closer than the length scale (so `K(Z, Z)` is ill-conditioned and needs jitter) and
/// little noise. Forming `K(Z, Z)^-1` and the posterior precision's inverse explicitly and
/// subtracting them lost every digit here (the signal variance's derivative came out as -1e6
/// for a true value of about 30); the whitened form keeps them.
#[test]
fn sparse_bound_gradient_holds_with_dense_inducing_points_and_little_noise() {
    // A track of 800 samples 200 m apart over 8 km x 8 km, and 200 inducing points on it.
    let mut x = Vec::new();
    let (mut px, mut py, mut heading) = (500.0_f64, 500.0_f64, 0.6_f64);
    for i in 0..800 {
        heading += 0.35 * ((i as f64 * 0.37).sin());
        px += 200.0 * heading.cos();
        py += 200.0 * heading.sin();
        if !(0.0..8_000.0).contains(&px) || !(0.0..8_000.0).contains(&py) {
            heading += std::f64::consts::PI;
            px = px.clamp(0.0, 7_999.0);
            py = py.clamp(0.0, 7_999.0);
        }
        x.extend([px, py]);
    }
    let y: Vec<f64> = x
        .chunks(2)
        .map(|p| (p[0] / 2_300.0).sin() * (p[1] / 3_100.0).cos())
        .collect();
    let inducing: Vec<f64> = x.chunks(2).step_by(4).flatten().copied().collect();
    let theta = [0.035_f64.ln(), 1_100.0_f64.ln(), 2e-4_f64.ln()];
    let fit = |t: &[f64]| {
        let kernel = Kernel::isotropic(KernelKind::Rbf, t[0].exp(), t[1].exp()).unwrap();
        SparseGp::with_inducing(
            kernel,
            t[2].exp(),
            &x,
            2,
            &y,
            &inducing,
            FitOptions::default(),
        )
        .unwrap()
    };
    let gp = fit(&theta);
    assert!(gp.jitter() > 0.0, "the case must need jitter");
    let mut analytic = [0.0; 3];
    gp.log_marginal_likelihood_gradient(&mut analytic).unwrap();
    for p in 0..3 {
        let h = 1e-4;
        let (mut plus, mut minus) = (theta, theta);
        plus[p] += h;
        minus[p] -= h;
        let numeric = (fit(&plus).log_marginal_likelihood()
            - fit(&minus).log_marginal_likelihood())
            / (2.0 * h);
        assert!(
            (numeric - analytic[p]).abs() < 1e-3 * numeric.abs().max(1.0),
            "parameter {p}: analytic {} vs numeric {numeric}",
            analytic[p]
        );
    }
}
