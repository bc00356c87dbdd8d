//! The hyperparameter search: its settings ([`HyperparameterSearch`]), its report
//! ([`HyperparameterFit`]), and the one fit by seeded multi-start L-BFGS in log space that
//! both models run ([`fit_hyperparameters`], over [`MarginalLikelihood`]). The box-constrained
//! L-BFGS itself is in `lbfgs`.

use alloc::vec::Vec;

use rand_core::RngCore;

use crate::error::{GpError, Hyperparameter};
use crate::kernel::Kernel;
use crate::math;

mod lbfgs;

use lbfgs::{Objective, lbfgs_box};

/// Settings of a hyperparameter search: bounds (in natural units; the search runs on their
/// logarithms), restarts and stopping rules.
///
/// The defaults follow scikit-learn: every bound is `[1e-5, 1e5]`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct HyperparameterSearch {
    /// Random starts (log-uniform within the bounds) in addition to the current values.
    pub restarts: usize,
    /// `(lower, upper)` bounds of the signal variance.
    pub signal_variance_bounds: (f64, f64),
    /// `(lower, upper)` bounds of every length scale.
    pub length_scale_bounds: (f64, f64),
    /// `(lower, upper)` bounds of the noise variance.
    pub noise_variance_bounds: (f64, f64),
    /// Iterations per start.
    pub max_iterations: usize,
    /// Stop when the largest projected-gradient component is below this.
    pub gradient_tolerance: f64,
    /// Stop when the relative decrease of the objective in one iteration is below this.
    pub relative_tolerance: f64,
}

impl Default for HyperparameterSearch {
    fn default() -> Self {
        HyperparameterSearch {
            restarts: 2,
            signal_variance_bounds: (1e-5, 1e5),
            length_scale_bounds: (1e-5, 1e5),
            noise_variance_bounds: (1e-5, 1e5),
            max_iterations: 200,
            gradient_tolerance: 1e-7,
            relative_tolerance: 1e-12,
        }
    }
}

impl HyperparameterSearch {
    /// Log-space bounds for `[ln s, ln l (n_kernel - 1 times), ln noise]`.
    pub(crate) fn log_bounds(&self, n_kernel: usize) -> Result<(Vec<f64>, Vec<f64>), GpError> {
        let mut lower = Vec::with_capacity(n_kernel + 1);
        let mut upper = Vec::with_capacity(n_kernel + 1);
        for index in 0..=n_kernel {
            let (lo, hi) = if index == 0 {
                self.signal_variance_bounds
            } else if index == n_kernel {
                self.noise_variance_bounds
            } else {
                self.length_scale_bounds
            };
            for value in [lo, hi] {
                if !(value.is_finite() && value > 0.0) {
                    return Err(GpError::InvalidHyperparameter {
                        which: Hyperparameter::Bound { index },
                        value,
                    });
                }
            }
            if lo > hi {
                return Err(GpError::InvalidHyperparameter {
                    which: Hyperparameter::Bound { index },
                    value: lo,
                });
            }
            lower.push(math::ln(lo));
            upper.push(math::ln(hi));
        }
        if self.max_iterations == 0 {
            return Err(GpError::InvalidConfig {
                setting: "max_iterations",
                value: 0.0,
            });
        }
        Ok((lower, upper))
    }
}

/// What a hyperparameter fit achieved.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HyperparameterFit {
    /// The objective at the chosen hyperparameters (log marginal likelihood, or the sparse
    /// model's evidence lower bound).
    pub log_marginal_likelihood: f64,
    /// Objective evaluations over all starts.
    pub n_evaluations: usize,
    /// Number of starts (1 + restarts).
    pub n_starts: usize,
}

/// A model whose log-space hyperparameters `[kernel log parameters.., ln noise_variance]`
/// [`fit_hyperparameters`] fits by maximising its model-selection objective: the exact GP's
/// log marginal likelihood or the sparse GP's collapsed bound. Each model implements it next
/// to its inherent methods of the same meaning.
pub(crate) trait MarginalLikelihood: Clone {
    /// The current kernel.
    fn kernel(&self) -> &Kernel;
    /// The current log-space hyperparameters.
    fn log_hyperparameters(&self) -> Vec<f64>;
    /// The objective at the current hyperparameters.
    fn log_marginal_likelihood(&self) -> f64;
    /// The objective's gradient with respect to the log-space hyperparameters, into `out`.
    fn log_marginal_likelihood_gradient(&self, out: &mut [f64]) -> Result<(), GpError>;
    /// The model on the same data with `kernel` and `noise_variance`, as one evaluation of
    /// the search sees it; `None` where it cannot be made.
    fn refitted(&self, kernel: Kernel, noise_variance: f64) -> Option<Self>;
    /// Replaces the hyperparameters and refits.
    fn set_hyperparameters(&mut self, kernel: Kernel, noise_variance: f64) -> Result<(), GpError>;
}

/// Fits the hyperparameters of `model` by maximising its objective with L-BFGS in log space,
/// within the box bounds of `search`, from the current hyperparameters and from
/// `search.restarts` further log-uniform random starts drawn with `rng`. The best result is
/// kept (the model is refitted with it) and reported.
pub(crate) fn fit_hyperparameters<M: MarginalLikelihood, R: RngCore + ?Sized>(
    model: &mut M,
    rng: &mut R,
    search: &HyperparameterSearch,
) -> Result<HyperparameterFit, GpError> {
    let n_kernel = model.kernel().n_parameters();
    let (lower, upper) = search.log_bounds(n_kernel)?;
    let start = model.log_hyperparameters();
    let template = model.clone();
    let mut objective = |theta: &[f64], gradient: &mut [f64]| -> Option<f64> {
        let mut kernel = template.kernel().clone();
        kernel.set_log_parameters(&theta[..n_kernel]).ok()?;
        let noise = math::exp(theta[n_kernel]);
        let refitted = template.refitted(kernel, noise)?;
        refitted.log_marginal_likelihood_gradient(gradient).ok()?;
        for g in gradient.iter_mut() {
            *g = -*g;
        }
        Some(-refitted.log_marginal_likelihood())
    };
    let result = minimize_with_restarts(&mut objective, &start, &lower, &upper, search, rng)?;
    let mut kernel = model.kernel().clone();
    kernel.set_log_parameters(&result.best[..n_kernel])?;
    model.set_hyperparameters(kernel, math::exp(result.best[n_kernel]))?;
    Ok(HyperparameterFit {
        log_marginal_likelihood: model.log_marginal_likelihood(),
        n_evaluations: result.n_evaluations,
        n_starts: result.n_starts,
    })
}

/// Result of a minimisation with restarts.
struct MinimizeResult {
    best: Vec<f64>,
    n_evaluations: usize,
    n_starts: usize,
}

/// Minimises from `start` (clamped into the box) and from `search.restarts` log-uniform
/// random points; returns the best point found.
fn minimize_with_restarts<R: RngCore + ?Sized>(
    objective: &mut Objective<'_>,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    search: &HyperparameterSearch,
    rng: &mut R,
) -> Result<MinimizeResult, GpError> {
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut n_evaluations = 0;
    let n_starts = 1 + search.restarts;
    for start_index in 0..n_starts {
        let x0: Vec<f64> = if start_index == 0 {
            start
                .iter()
                .zip(lower.iter().zip(upper))
                .map(|(&x, (&lo, &hi))| x.clamp(lo, hi))
                .collect()
        } else {
            lower
                .iter()
                .zip(upper)
                .map(|(&lo, &hi)| lo + (hi - lo) * math::uniform01(rng))
                .collect()
        };
        let (x, f, evaluations) = lbfgs_box(objective, x0, lower, upper, search);
        n_evaluations += evaluations;
        if f.is_finite() && best.as_ref().is_none_or(|(best_f, _)| f < *best_f) {
            best = Some((f, x));
        }
    }
    match best {
        Some((_, best)) => Ok(MinimizeResult {
            best,
            n_evaluations,
            n_starts,
        }),
        None => Err(GpError::NotPositiveDefinite { pivot: 0 }),
    }
}
