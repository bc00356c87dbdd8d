//! Box-constrained L-BFGS (projected, with a backtracking Armijo line search): the minimiser
//! under the hyperparameter search of [`crate::optimize`].
//!
//! Why our own: the problem is small (a handful of log-space parameters), every evaluation
//! costs an `O(n^3)` factorisation, and the bounds matter (a length scale running off to
//! infinity is common). argmin's L-BFGS has no box constraints and would add its math
//! backend to the dependency tree; a projected L-BFGS is about a hundred lines.

use alloc::vec;
use alloc::vec::Vec;

use crate::math;
use crate::optimize::HyperparameterSearch;

/// An objective: returns `f(x)` and writes the gradient, or `None` where it is undefined
/// (treated as `+inf`, so the line search backs off).
pub(crate) type Objective<'a> = dyn FnMut(&[f64], &mut [f64]) -> Option<f64> + 'a;

/// Steps the L-BFGS memory keeps.
const MEMORY: usize = 10;

/// Step halvings (objective evaluations) one line search tries before it gives up.
const LINE_SEARCH_TRIES: usize = 40;

/// The box `[lower, upper]`, per variable.
#[derive(Clone, Copy)]
struct Bounds<'a> {
    lower: &'a [f64],
    upper: &'a [f64],
}

/// A point of the search with its gradient and objective value.
struct Iterate {
    x: Vec<f64>,
    gradient: Vec<f64>,
    value: f64,
}

/// The last [`MEMORY`] steps `s = x' - x` and gradient changes `y = g' - g` that passed the
/// curvature check, oldest first.
#[derive(Default)]
struct History {
    s: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
}

impl History {
    fn is_empty(&self) -> bool {
        self.s.is_empty()
    }

    fn clear(&mut self) {
        self.s.clear();
        self.y.clear();
    }

    /// Records the step from `from` to `to` when its curvature `s^T y` is clearly positive,
    /// dropping the oldest step past [`MEMORY`]; returns `s^T s`.
    fn record(&mut self, from: &Iterate, to: &Iterate) -> f64 {
        let p = from.x.len();
        let s: Vec<f64> = (0..p).map(|i| to.x[i] - from.x[i]).collect();
        let y: Vec<f64> = (0..p).map(|i| to.gradient[i] - from.gradient[i]).collect();
        let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
        let ss: f64 = s.iter().map(|a| a * a).sum();
        let yy: f64 = y.iter().map(|a| a * a).sum();
        if sy > 1e-12 * math::sqrt(ss * yy) {
            if self.s.len() == MEMORY {
                self.s.remove(0);
                self.y.remove(0);
            }
            self.s.push(s);
            self.y.push(y);
        }
        ss
    }
}

/// Projected L-BFGS on the box `[lower, upper]`. Returns `(x, f(x), evaluations)`.
pub(crate) fn lbfgs_box(
    objective: &mut Objective<'_>,
    x: Vec<f64>,
    lower: &[f64],
    upper: &[f64],
    search: &HyperparameterSearch,
) -> (Vec<f64>, f64, usize) {
    let bounds = Bounds { lower, upper };
    let p = x.len();
    let mut current = Iterate {
        x,
        gradient: vec![0.0; p],
        value: 0.0,
    };
    let mut evaluations = 1;
    current.value = objective(&current.x, &mut current.gradient).unwrap_or(f64::INFINITY);
    if !current.value.is_finite() {
        return (current.x, current.value, evaluations);
    }
    let mut history = History::default();
    let mut direction = vec![0.0; p];
    let mut trial = Iterate {
        x: vec![0.0; p],
        gradient: vec![0.0; p],
        value: 0.0,
    };
    for _ in 0..search.max_iterations {
        let free = free_variables(&current, bounds);
        let projected_norm = projected_gradient_norm(&current.gradient, &free);
        if projected_norm < search.gradient_tolerance {
            break;
        }
        descent_direction(&current.gradient, &free, &mut history, &mut direction);
        let step = if history.is_empty() {
            (1.0 / projected_norm).min(1.0)
        } else {
            1.0
        };
        let (accepted, tries) =
            line_search(objective, &current, &direction, step, bounds, &mut trial);
        evaluations += tries;
        if !accepted {
            if history.is_empty() {
                break;
            }
            history.clear();
            continue;
        }
        let ss = history.record(&current, &trial);
        let previous = current.value;
        current.x.copy_from_slice(&trial.x);
        current.gradient.copy_from_slice(&trial.gradient);
        current.value = trial.value;
        let f = current.value;
        if ss == 0.0
            || (previous - f) <= search.relative_tolerance * previous.abs().max(f.abs()).max(1.0)
        {
            break;
        }
    }
    (current.x, current.value, evaluations)
}

/// Which variables move: those at a bound with the gradient pushing outwards are held fixed.
fn free_variables(current: &Iterate, bounds: Bounds<'_>) -> Vec<bool> {
    let (x, gradient) = (&current.x, &current.gradient);
    (0..x.len())
        .map(|i| {
            !((x[i] <= bounds.lower[i] && gradient[i] > 0.0)
                || (x[i] >= bounds.upper[i] && gradient[i] < 0.0))
        })
        .collect()
}

/// The largest gradient component over the free variables.
fn projected_gradient_norm(gradient: &[f64], free: &[bool]) -> f64 {
    (0..gradient.len())
        .filter(|&i| free[i])
        .map(|i| gradient[i].abs())
        .fold(0.0, f64::max)
}

/// The search direction into `direction`: L-BFGS's `-H gradient` on the free variables, or
/// steepest descent on them (and a cleared history) when that is not a descent direction.
fn descent_direction(
    gradient: &[f64],
    free: &[bool],
    history: &mut History,
    direction: &mut [f64],
) {
    two_loop(gradient, free, history, direction);
    let slope: f64 = direction.iter().zip(gradient).map(|(d, g)| d * g).sum();
    if slope >= 0.0 {
        history.clear();
        for i in 0..gradient.len() {
            direction[i] = if free[i] { -gradient[i] } else { 0.0 };
        }
    }
}

/// Backtracking Armijo line search from `current` along `direction`, projected into the box:
/// halves the step from `step` until the decrease is sufficient, for at most
/// [`LINE_SEARCH_TRIES`] evaluations. Leaves the last point tried in `trial`; returns whether
/// it was accepted and the evaluations made.
fn line_search(
    objective: &mut Objective<'_>,
    current: &Iterate,
    direction: &[f64],
    mut step: f64,
    bounds: Bounds<'_>,
    trial: &mut Iterate,
) -> (bool, usize) {
    let p = current.x.len();
    let (x, gradient) = (&current.x, &current.gradient);
    let mut evaluations = 0;
    for _ in 0..LINE_SEARCH_TRIES {
        for i in 0..p {
            trial.x[i] = (x[i] + step * direction[i]).clamp(bounds.lower[i], bounds.upper[i]);
        }
        evaluations += 1;
        trial.value = objective(&trial.x, &mut trial.gradient).unwrap_or(f64::INFINITY);
        let decrease: f64 = (0..p).map(|i| gradient[i] * (trial.x[i] - x[i])).sum();
        if trial.value.is_finite() && trial.value <= current.value + 1e-4 * decrease.min(0.0) {
            return (true, evaluations);
        }
        step *= 0.5;
    }
    (false, evaluations)
}

/// L-BFGS two-loop recursion restricted to the free variables: `direction = -H gradient`.
fn two_loop(gradient: &[f64], free: &[bool], history: &History, direction: &mut [f64]) {
    let (s_history, y_history) = (&history.s, &history.y);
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
