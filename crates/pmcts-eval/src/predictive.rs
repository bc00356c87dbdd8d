//! Scores of a probabilistic map: the predictive mean *and* standard deviation at evaluation
//! points, as the sparse-GP mapping literature reports them (SMSE, MSLL, NLPD).
//!
//! Definitions (Rasmussen & Williams 2006, Section 2.5; the evaluator of the POAM repository,
//! `Weizhe-Chen/POAM`, `src/utils/evaluator.py`, computes the same): with the truth `y_i`, the
//! predictive mean `mu_i` and standard deviation `s_i` at `N` points, and the log loss
//! `l(e, s) = ln(2 pi) / 2 + ln s + e^2 / (2 s^2)` of an error `e` under `N(0, s^2)`,
//!
//! - `RMSE = sqrt(mean (mu_i - y_i)^2)`, `MAE = mean |mu_i - y_i|`;
//! - `SMSE = mean (mu_i - y_i)^2 / var(y)`: the squared error over that of predicting the
//!   truth's own mean everywhere (`var` with divisor `N`), so 1 is a constant map;
//! - `NLPD = mean l(mu_i - y_i, s_i)`, the mean negative log predictive density;
//! - `MSLL = mean [l(mu_i - y_i, s_i) - l(m - y_i, s)]` with `m`, `s` the mean and standard
//!   deviation (divisor `n`) of the `n` training targets (the samples taken so far): the log
//!   loss against that of the trivial model `N(m, s^2)`, so negative is better than the
//!   trivial model.
//!
//! `s_i` is the standard deviation of a *noisy* reading (latent variance plus noise), as POAM
//! evaluates its models' likelihood-predictive distributions against the noise-free truth.
//! Points whose truth is not finite (masked) are left out, as the grid metrics leave out
//! masked cells.
//!
//! ```
//! use pmcts_eval::PredictiveMetrics;
//!
//! let truth = [0.0, 1.0, 2.0, 3.0];
//! let mean = [0.0, 1.0, 2.0, 4.0];
//! let std = [1.0; 4];
//! // Training targets with mean 1.5 and standard deviation 1.
//! let metrics = PredictiveMetrics::new(&truth, &mean, &std, &[0.5, 2.5])?;
//! assert!((metrics.rmse - 0.5).abs() < 1e-15);
//! assert!((metrics.smse - 0.25 / 1.25).abs() < 1e-15);
//! # Ok::<(), pmcts_eval::EvalError>(())
//! ```

use crate::EvalError;

/// `ln(2 pi) / 2`.
const HALF_LN_TWO_PI: f64 = 0.918_938_533_204_672_8;

/// The negative log density of the error `error` under `N(0, std^2)`.
fn log_loss(error: f64, std: f64) -> f64 {
    let z = error / std;
    HALF_LN_TWO_PI + std.ln() + 0.5 * z * z
}

/// The scores of one probabilistic map (see the module docs for the definitions).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PredictiveMetrics {
    /// Root mean square error of the mean.
    pub rmse: f64,
    /// Mean absolute error of the mean.
    pub mae: f64,
    /// Standardised mean squared error: the MSE over the truth's variance.
    pub smse: f64,
    /// Mean standardised log loss: the log loss minus that of the training targets' Gaussian.
    pub msll: f64,
    /// Mean negative log predictive density.
    pub nlpd: f64,
}

impl PredictiveMetrics {
    /// The scores of the predictive means `mean` and standard deviations `std` (of a noisy
    /// reading) against `truth`, all one value per evaluation point, given the training
    /// targets `targets` (for the MSLL's trivial model).
    ///
    /// # Errors
    /// [`EvalError::LengthMismatch`] when `mean` or `std` is not as long as `truth`;
    /// [`EvalError::NoValidCells`] when no truth value is finite, or the finite ones do not vary
    /// (the SMSE is then undefined); [`EvalError::NonFiniteEstimate`] for a non-finite mean or a
    /// standard deviation that is not positive and finite at a point with finite truth;
    /// [`EvalError::NoSamples`] for fewer than two training targets, and
    /// [`EvalError::NonFiniteEstimate`] (index = the target's) when the targets are not finite
    /// or do not vary (the trivial model needs a positive standard deviation).
    pub fn new(
        truth: &[f64],
        mean: &[f64],
        std: &[f64],
        targets: &[f64],
    ) -> Result<PredictiveMetrics, EvalError> {
        for estimate in [mean, std] {
            if estimate.len() != truth.len() {
                return Err(EvalError::LengthMismatch {
                    truth: truth.len(),
                    estimate: estimate.len(),
                });
            }
        }
        let (target_mean, target_std) = trivial_model(targets)?;
        let valid = || truth.iter().enumerate().filter(|(_, t)| t.is_finite());
        let count = valid().count();
        let no_cells = EvalError::NoValidCells {
            n_cells: truth.len(),
        };
        if count == 0 {
            return Err(no_cells);
        }
        let truth_mean = valid().map(|(_, t)| t).sum::<f64>() / count as f64;
        let truth_variance =
            valid().map(|(_, t)| (t - truth_mean).powi(2)).sum::<f64>() / count as f64;
        if truth_variance <= 0.0 {
            return Err(no_cells);
        }
        let (mut squared, mut absolute, mut loss, mut baseline) = (0.0, 0.0, 0.0, 0.0);
        for (index, &t) in valid() {
            let (m, s) = (mean[index], std[index]);
            if !m.is_finite() {
                return Err(EvalError::NonFiniteEstimate { index, value: m });
            }
            if !(s.is_finite() && s > 0.0) {
                return Err(EvalError::NonFiniteEstimate { index, value: s });
            }
            let error = m - t;
            squared += error * error;
            absolute += error.abs();
            loss += log_loss(error, s);
            baseline += log_loss(target_mean - t, target_std);
        }
        let n = count as f64;
        Ok(PredictiveMetrics {
            rmse: (squared / n).sqrt(),
            mae: absolute / n,
            smse: squared / n / truth_variance,
            msll: (loss - baseline) / n,
            nlpd: loss / n,
        })
    }
}

/// The mean and standard deviation (divisor `n`) of the training targets.
fn trivial_model(targets: &[f64]) -> Result<(f64, f64), EvalError> {
    if targets.len() < 2 {
        return Err(EvalError::NoSamples);
    }
    if let Some(index) = targets.iter().position(|t| !t.is_finite()) {
        return Err(EvalError::NonFiniteEstimate {
            index,
            value: targets[index],
        });
    }
    let n = targets.len() as f64;
    let mean = targets.iter().sum::<f64>() / n;
    let std = (targets.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / n).sqrt();
    if std > 0.0 {
        Ok((mean, std))
    } else {
        Err(EvalError::NonFiniteEstimate {
            index: 0,
            value: std,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The log density of `N(mu, s^2)` at `y`, written out independently of `log_loss`.
    fn log_density(y: f64, mu: f64, s: f64) -> f64 {
        (-(y - mu).powi(2) / (2.0 * s * s)).exp().ln()
            - (2.0 * std::f64::consts::PI * s * s).sqrt().ln()
    }

    #[test]
    fn scores_match_their_definitions_on_a_small_case() {
        let truth = [1.0, 2.0, f64::NAN, 4.0, 0.5];
        let mean = [1.5, 1.0, 99.0, 4.0, 0.0];
        let std = [0.5, 2.0, -1.0, 1.0, 0.25];
        let targets = [1.0, 3.0, 2.0];
        let metrics = PredictiveMetrics::new(&truth, &mean, &std, &targets).unwrap();
        let kept = [0usize, 1, 3, 4];
        let errors: Vec<f64> = kept.iter().map(|&i| mean[i] - truth[i]).collect();
        let mse = errors.iter().map(|e| e * e).sum::<f64>() / 4.0;
        let truth_mean = (1.0 + 2.0 + 4.0 + 0.5) / 4.0;
        let truth_var = kept
            .iter()
            .map(|&i| (truth[i] - truth_mean) * (truth[i] - truth_mean))
            .sum::<f64>()
            / 4.0;
        let (m, s) = (2.0, (2.0f64 / 3.0).sqrt());
        let nlpd = -kept
            .iter()
            .map(|&i| log_density(truth[i], mean[i], std[i]))
            .sum::<f64>()
            / 4.0;
        let baseline = -kept
            .iter()
            .map(|&i| log_density(truth[i], m, s))
            .sum::<f64>()
            / 4.0;
        assert!((metrics.rmse - mse.sqrt()).abs() < 1e-14);
        assert!((metrics.mae - errors.iter().map(|e| e.abs()).sum::<f64>() / 4.0).abs() < 1e-14);
        assert!((metrics.smse - mse / truth_var).abs() < 1e-14);
        assert!(
            (metrics.nlpd - nlpd).abs() < 1e-12,
            "{} {nlpd}",
            metrics.nlpd
        );
        assert!((metrics.msll - (nlpd - baseline)).abs() < 1e-12);
    }

    #[test]
    fn the_trivial_model_scores_zero_msll_and_a_constant_map_unit_smse() {
        let truth = [0.0, 1.0, 2.0, 3.0];
        // Targets whose Gaussian is N(1.5, 1.25): the truth's own mean and variance.
        let targets = truth;
        let s = 1.25f64.sqrt();
        let metrics = PredictiveMetrics::new(&truth, &[1.5; 4], &[s; 4], &targets).unwrap();
        assert!(metrics.msll.abs() < 1e-15);
        assert!((metrics.smse - 1.0).abs() < 1e-15);
        // A sharper, better map beats it.
        let better = PredictiveMetrics::new(&truth, &truth, &[0.1; 4], &targets).unwrap();
        assert!(better.msll < -1.0 && better.smse == 0.0);
    }

    #[test]
    fn bad_input_is_an_error_naming_what() {
        let truth = [0.0, 1.0];
        let ok = [1.0, 1.0];
        let targets = [0.0, 1.0];
        assert_eq!(
            PredictiveMetrics::new(&truth, &[0.0], &ok, &targets),
            Err(EvalError::LengthMismatch {
                truth: 2,
                estimate: 1
            })
        );
        assert_eq!(
            PredictiveMetrics::new(&truth, &ok, &[1.0, 0.0], &targets),
            Err(EvalError::NonFiniteEstimate {
                index: 1,
                value: 0.0
            })
        );
        assert!(matches!(
            PredictiveMetrics::new(&truth, &[f64::NAN, 0.0], &ok, &targets),
            Err(EvalError::NonFiniteEstimate { index: 0, .. })
        ));
        assert_eq!(
            PredictiveMetrics::new(&truth, &ok, &ok, &[1.0]),
            Err(EvalError::NoSamples)
        );
        assert!(PredictiveMetrics::new(&truth, &ok, &ok, &[1.0, 1.0]).is_err());
        assert_eq!(
            PredictiveMetrics::new(&[2.0, 2.0], &ok, &ok, &targets),
            Err(EvalError::NoValidCells { n_cells: 2 })
        );
        assert_eq!(
            PredictiveMetrics::new(&[f64::NAN; 2], &ok, &ok, &targets),
            Err(EvalError::NoValidCells { n_cells: 2 })
        );
    }
}
