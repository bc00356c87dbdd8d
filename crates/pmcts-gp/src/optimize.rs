//! Box-constrained L-BFGS (projected, with a backtracking Armijo line search) and the
//! hyperparameter search with seeded restarts built on it.
//!
//! Why our own: the problem is small (a handful of log-space parameters), every evaluation
//! costs an `O(n^3)` factorisation, and the bounds matter (a length scale running off to
//! infinity is common). argmin's L-BFGS has no box constraints and would add its math
//! backend to the dependency tree; a projected L-BFGS is about a hundred lines.

use alloc::vec;
use alloc::vec::Vec;

use rand_core::RngCore;

use crate::error::{GpError, Hyperparameter};
use crate::math;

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

/// Result of a minimisation with restarts.
pub(crate) struct MinimizeResult {
    pub(crate) best: Vec<f64>,
    pub(crate) n_evaluations: usize,
    pub(crate) n_starts: usize,
}

/// An objective: returns `f(x)` and writes the gradient, or `None` where it is undefined
/// (treated as `+inf`, so the line search backs off).
pub(crate) type Objective<'a> = dyn FnMut(&[f64], &mut [f64]) -> Option<f64> + 'a;

/// Minimises from `start` (clamped into the box) and from `search.restarts` log-uniform
/// random points; returns the best point found.
pub(crate) fn minimize_with_restarts<R: RngCore + ?Sized>(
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

const MEMORY: usize = 10;

/// Projected L-BFGS on the box `[lower, upper]`. Returns `(x, f(x), evaluations)`.
pub(crate) fn lbfgs_box(
    objective: &mut Objective<'_>,
    mut x: Vec<f64>,
    lower: &[f64],
    upper: &[f64],
    search: &HyperparameterSearch,
) -> (Vec<f64>, f64, usize) {
    let p = x.len();
    let mut gradient = vec![0.0; p];
    let mut evaluations = 1;
    let mut f = objective(&x, &mut gradient).unwrap_or(f64::INFINITY);
    if !f.is_finite() {
        return (x, f, evaluations);
    }
    let mut s_history: Vec<Vec<f64>> = Vec::new();
    let mut y_history: Vec<Vec<f64>> = Vec::new();
    let mut direction = vec![0.0; p];
    let mut trial = vec![0.0; p];
    let mut trial_gradient = vec![0.0; p];
    for _ in 0..search.max_iterations {
        // Variables at a bound with the gradient pushing outwards are held fixed.
        let free: Vec<bool> = (0..p)
            .map(|i| {
                !((x[i] <= lower[i] && gradient[i] > 0.0)
                    || (x[i] >= upper[i] && gradient[i] < 0.0))
            })
            .collect();
        let projected_norm = (0..p)
            .filter(|&i| free[i])
            .map(|i| gradient[i].abs())
            .fold(0.0, f64::max);
        if projected_norm < search.gradient_tolerance {
            break;
        }
        two_loop(&gradient, &free, &s_history, &y_history, &mut direction);
        let mut slope: f64 = direction.iter().zip(&gradient).map(|(d, g)| d * g).sum();
        if slope >= 0.0 {
            s_history.clear();
            y_history.clear();
            for i in 0..p {
                direction[i] = if free[i] { -gradient[i] } else { 0.0 };
            }
            slope = direction.iter().zip(&gradient).map(|(d, g)| d * g).sum();
        }
        let mut step = if s_history.is_empty() {
            (1.0 / projected_norm).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..40 {
            for i in 0..p {
                trial[i] = (x[i] + step * direction[i]).clamp(lower[i], upper[i]);
            }
            evaluations += 1;
            let trial_f = objective(&trial, &mut trial_gradient).unwrap_or(f64::INFINITY);
            let decrease: f64 = (0..p).map(|i| gradient[i] * (trial[i] - x[i])).sum();
            if trial_f.is_finite() && trial_f <= f + 1e-4 * decrease.min(0.0) {
                accepted = Some(trial_f);
                break;
            }
            step *= 0.5;
        }
        let Some(trial_f) = accepted else {
            if s_history.is_empty() {
                break;
            }
            s_history.clear();
            y_history.clear();
            continue;
        };
        let s: Vec<f64> = (0..p).map(|i| trial[i] - x[i]).collect();
        let y: Vec<f64> = (0..p).map(|i| trial_gradient[i] - gradient[i]).collect();
        let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
        let ss: f64 = s.iter().map(|a| a * a).sum();
        let yy: f64 = y.iter().map(|a| a * a).sum();
        if sy > 1e-12 * math::sqrt(ss * yy) {
            if s_history.len() == MEMORY {
                s_history.remove(0);
                y_history.remove(0);
            }
            s_history.push(s);
            y_history.push(y);
        }
        let previous = f;
        x.copy_from_slice(&trial);
        gradient.copy_from_slice(&trial_gradient);
        f = trial_f;
        if ss == 0.0
            || (previous - f) <= search.relative_tolerance * previous.abs().max(f.abs()).max(1.0)
        {
            break;
        }
    }
    (x, f, evaluations)
}

/// L-BFGS two-loop recursion restricted to the free variables: `direction = -H gradient`.
fn two_loop(
    gradient: &[f64],
    free: &[bool],
    s_history: &[Vec<f64>],
    y_history: &[Vec<f64>],
    direction: &mut [f64],
) {
    let p = gradient.len();
    let dot =
        |a: &[f64], b: &[f64]| -> f64 { (0..p).filter(|&i| free[i]).map(|i| a[i] * b[i]).sum() };
    let mut q: Vec<f64> = (0..p)
        .map(|i| if free[i] { gradient[i] } else { 0.0 })
        .collect();
    let m = s_history.len();
    let mut alphas = vec![0.0; m];
    let mut rhos = vec![0.0; m];
    for k in (0..m).rev() {
        let sy = dot(&s_history[k], &y_history[k]);
        rhos[k] = if sy > 0.0 { 1.0 / sy } else { 0.0 };
        alphas[k] = rhos[k] * dot(&s_history[k], &q);
        for i in 0..p {
            if free[i] {
                q[i] -= alphas[k] * y_history[k][i];
            }
        }
    }
    if m > 0 {
        let sy = dot(&s_history[m - 1], &y_history[m - 1]);
        let yy = dot(&y_history[m - 1], &y_history[m - 1]);
        if sy > 0.0 && yy > 0.0 {
            let gamma = sy / yy;
            for v in q.iter_mut() {
                *v *= gamma;
            }
        }
    }
    for k in 0..m {
        let beta = rhos[k] * dot(&y_history[k], &q);
        for i in 0..p {
            if free[i] {
                q[i] += (alphas[k] - beta) * s_history[k][i];
            }
        }
    }
    for i in 0..p {
        direction[i] = -q[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lbfgs_finds_rosenbrock_minimum_and_respects_bounds() {
        let mut rosenbrock = |x: &[f64], g: &mut [f64]| -> Option<f64> {
            let (a, b) = (x[0], x[1]);
            g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
            g[1] = 200.0 * (b - a * a);
            Some((1.0 - a) * (1.0 - a) + 100.0 * (b - a * a) * (b - a * a))
        };
        let search = HyperparameterSearch {
            max_iterations: 500,
            gradient_tolerance: 1e-9,
            relative_tolerance: 0.0,
            ..HyperparameterSearch::default()
        };
        let (x, f, _) = lbfgs_box(
            &mut rosenbrock,
            vec![-1.2, 1.0],
            &[-5.0, -5.0],
            &[5.0, 5.0],
            &search,
        );
        assert!(f < 1e-12, "f = {f}, x = {x:?}");
        // With the upper bound of x[0] at 0.5 the constrained minimum is (0.5, 0.25).
        let (x, _, _) = lbfgs_box(
            &mut rosenbrock,
            vec![-1.2, 1.0],
            &[-5.0, -5.0],
            &[0.5, 5.0],
            &search,
        );
        assert!(
            (x[0] - 0.5).abs() < 1e-9 && (x[1] - 0.25).abs() < 1e-6,
            "x = {x:?}"
        );
    }
}
