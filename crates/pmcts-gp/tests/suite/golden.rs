//! scikit-learn's GaussianProcessRegressor on `shared/golden/gp_sklearn.json`.

use pmcts_gp::{ExactGp, FitOptions, HyperparameterSearch, Kernel, KernelKind, PredictiveVariance};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde_json::Value;

struct Case {
    name: String,
    kernel: Kernel,
    noise: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    x_test: Vec<f64>,
    lml: f64,
    mean: Vec<f64>,
    std: Vec<f64>,
    optimized: bool,
}

fn floats(value: &Value) -> Vec<f64> {
    value
        .as_array()
        .expect("array")
        .iter()
        .flat_map(|v| match v {
            Value::Array(row) => row.iter().map(|c| c.as_f64().expect("number")).collect(),
            other => vec![other.as_f64().expect("number")],
        })
        .collect()
}

fn cases() -> Option<Vec<Case>> {
    let path = pmcts_test_support::shared_golden()?.join("gp_sklearn.json");
    let text = std::fs::read_to_string(&path).expect("golden file readable");
    let json: Value = serde_json::from_str(&text).expect("golden file is JSON");
    let cases = json["cases"].as_array().expect("cases").iter().map(|case| {
        let kind = match (case["kernel"].as_str().unwrap(), case["nu"].as_f64()) {
            ("rbf", _) => KernelKind::Rbf,
            ("matern", Some(1.5)) => KernelKind::Matern32,
            ("matern", Some(2.5)) => KernelKind::Matern52,
            ("matern", Some(0.5)) => KernelKind::Matern12,
            other => panic!("unknown kernel {other:?}"),
        };
        let hyper = &case["hyper"];
        Case {
            name: case["name"].as_str().unwrap().to_string(),
            kernel: Kernel::isotropic(
                kind,
                hyper["signal_variance"].as_f64().unwrap(),
                hyper["length_scale"].as_f64().unwrap(),
            )
            .unwrap(),
            noise: hyper["noise_variance"].as_f64().unwrap(),
            x: floats(&case["x"]),
            y: floats(&case["y"]),
            x_test: floats(&case["x_test"]),
            lml: case["log_marginal_likelihood"].as_f64().unwrap(),
            mean: floats(&case["mean"]),
            std: floats(&case["std"]),
            optimized: case["optimized"].as_bool().unwrap(),
        }
    });
    Some(cases.collect())
}

/// scikit-learn adds `alpha = 1e-10` to the diagonal of the training covariance only; the
/// white-noise term of the predictive std is the plain noise variance.
const SKLEARN_ALPHA: f64 = 1e-10;

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn check_predictions(case: &Case, gp: &ExactGp) {
    let t = case.mean.len();
    let (mut mean, mut variance) = (vec![0.0; t], vec![0.0; t]);
    gp.predict(
        &case.x_test,
        &mut mean,
        &mut variance,
        PredictiveVariance::Latent,
    )
    .unwrap();
    for i in 0..t {
        let std = (variance[i] + case.noise).sqrt();
        assert!(
            relative(mean[i], case.mean[i]) < 1e-8,
            "{}: mean[{i}] = {} vs {}",
            case.name,
            mean[i],
            case.mean[i]
        );
        assert!(
            relative(std, case.std[i]) < 1e-8,
            "{}: std[{i}] = {std} vs {}",
            case.name,
            case.std[i]
        );
    }
}

/// The case's data fitted with scikit-learn's (stored) hyperparameters, its `alpha` added to the
/// noise as scikit-learn does.
fn fit_at_scikit_learn_hyperparameters(case: &Case) -> ExactGp {
    ExactGp::fit(
        case.kernel.clone(),
        case.noise + SKLEARN_ALPHA,
        &case.x,
        2,
        &case.y,
        FitOptions::default(),
    )
    .unwrap()
}

#[test]
fn fixed_hyperparameters_match_scikit_learn() {
    let Some(cases) = cases() else { return };
    let mut checked = 0;
    for case in cases.iter().filter(|c| !c.optimized) {
        let gp = fit_at_scikit_learn_hyperparameters(case);
        assert_eq!(gp.jitter(), 0.0);
        let lml = gp.log_marginal_likelihood();
        assert!(
            (lml - case.lml).abs() < 1e-8,
            "{}: lml {lml} vs {}",
            case.name,
            case.lml
        );
        check_predictions(case, &gp);
        checked += 1;
    }
    assert_eq!(checked, 3);
}

#[test]
fn optimized_hyperparameters_reach_scikit_learn_likelihood() {
    let Some(cases) = cases() else { return };
    let case = cases
        .iter()
        .find(|c| c.optimized)
        .expect("rbf_optimized case");
    // The documented starting point: signal 0.8, length scale 1.7, noise 0.01.
    let start = Kernel::isotropic(KernelKind::Rbf, 0.8, 1.7).unwrap();
    let mut gp = ExactGp::fit(start, 0.01, &case.x, 2, &case.y, FitOptions::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let search = HyperparameterSearch {
        restarts: 3,
        ..HyperparameterSearch::default()
    };
    let report = gp.fit_hyperparameters(&mut rng, &search).unwrap();
    assert_eq!(report.n_starts, 4);
    // The likelihood of the fitted hyperparameters, recomputed here rather than trusted: the
    // recomputation reproduces scikit-learn's value at scikit-learn's optimum, ...
    let at_scikit_learn = rbf_log_marginal_likelihood(
        case.kernel.signal_variance(),
        case.kernel.length_scales()[0],
        case.noise + SKLEARN_ALPHA,
        &case.x,
        &case.y,
    );
    assert!(
        (at_scikit_learn - case.lml).abs() < 1e-8,
        "recomputed {at_scikit_learn} vs scikit-learn {}",
        case.lml
    );
    // ... and at ours matches what the fit reports and what a fresh model of the fitted
    // hyperparameters computes, and is at least scikit-learn's.
    let fitted = gp.kernel().clone();
    assert_eq!(
        (fitted.kind(), fitted.is_isotropic(), gp.jitter()),
        (KernelKind::Rbf, true, 0.0)
    );
    let recomputed = rbf_log_marginal_likelihood(
        fitted.signal_variance(),
        fitted.length_scales()[0],
        gp.noise_variance(),
        &case.x,
        &case.y,
    );
    let fresh = ExactGp::fit(
        fitted,
        gp.noise_variance(),
        &case.x,
        2,
        &case.y,
        FitOptions::default(),
    )
    .unwrap();
    for (what, value) in [
        ("reported by the fit", report.log_marginal_likelihood),
        ("of the fitted model", gp.log_marginal_likelihood()),
        ("of a fresh model", fresh.log_marginal_likelihood()),
    ] {
        assert!(
            (value - recomputed).abs() < 1e-8,
            "likelihood {what} {value} vs recomputed {recomputed}"
        );
    }
    assert!(
        recomputed >= case.lml - 1e-4,
        "reached {recomputed} < scikit-learn {}",
        case.lml
    );
    // The stored scikit-learn optimum also reproduces its predictions.
    let gp = fit_at_scikit_learn_hyperparameters(case);
    assert!((gp.log_marginal_likelihood() - case.lml).abs() < 1e-8);
    check_predictions(case, &gp);
}

/// `log N(y | 0, K + noise I)` for the RBF kernel `signal exp(-|a - b|^2 / (2 length^2))` on the
/// 2-D points `x`, that is `-y^T K^-1 y / 2 - log |K| / 2 - n log(2 pi) / 2`, by a plain
/// Cholesky written here: independent of pmcts-gp's kernels, faer and the model's own value.
fn rbf_log_marginal_likelihood(signal: f64, length: f64, noise: f64, x: &[f64], y: &[f64]) -> f64 {
    let n = y.len();
    // The lower triangle of K + noise I, row-major, overwritten by its Cholesky factor L.
    let mut lower = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let (dx, dy) = (x[2 * i] - x[2 * j], x[2 * i + 1] - x[2 * j + 1]);
            let covariance = signal * (-(dx * dx + dy * dy) / (2.0 * length * length)).exp();
            lower[i * n + j] = covariance + if i == j { noise } else { 0.0 };
        }
    }
    for i in 0..n {
        for j in 0..=i {
            let dot: f64 = (0..j).map(|k| lower[i * n + k] * lower[j * n + k]).sum();
            if i == j {
                let pivot = lower[i * n + i] - dot;
                assert!(pivot > 0.0, "not positive definite at {i}");
                lower[i * n + i] = pivot.sqrt();
            } else {
                lower[i * n + j] = (lower[i * n + j] - dot) / lower[j * n + j];
            }
        }
    }
    // z = L^-1 y, so that y^T K^-1 y = |z|^2; log |K| = 2 sum log L_ii.
    let mut z = vec![0.0; n];
    for i in 0..n {
        let dot: f64 = (0..i).map(|k| lower[i * n + k] * z[k]).sum();
        z[i] = (y[i] - dot) / lower[i * n + i];
    }
    let log_determinant: f64 = (0..n).map(|i| 2.0 * lower[i * n + i].ln()).sum();
    let quadratic: f64 = z.iter().map(|v| v * v).sum();
    -0.5 * quadratic - 0.5 * log_determinant - 0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln()
}
