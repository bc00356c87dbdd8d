//! A rank-one update of a Cholesky factor in place, fused with the forward solve it needs:
//! one read and one write of the lower triangle, no copy of the factor.
//!
//! **Derivation.** Let `B = L L^T`, `x = c a` and `p = L^-1 x = c s` with `s = L^-1 a`. Then
//! `B + x x^T = L (I + p p^T) L^T`, so the new factor is `L' = L R` with `R R^T = I + p p^T`.
//! Eliminating `I + alpha_j p_j.. p_j..^T` one column at a time (`alpha_0 = 1`) gives `R` in
//! `O(n)`, lower triangular with a rank-one structure below the diagonal:
//!
//! ```text
//! gamma_j = sqrt(1 + alpha_j p_j^2)           R[j, j] = gamma_j
//! beta_j  = alpha_j p_j / gamma_j             R[i, j] = beta_j p_i        (i > j)
//! alpha_{j+1} = alpha_j / gamma_j^2           (what is left is I + alpha_{j+1} p p^T)
//! ```
//!
//! Column `j` of `L' = L R` is `gamma_j L[:, j] + beta_j w_j` with `w_j = sum_{k > j} p_k
//! L[:, k]`. Since `L p = x`, `w_j = x - sum_{k <= j} p_k L[:, k]`: the residual of the
//! column-oriented forward substitution for `p` after column `j`, whose next entry gives
//! `p_{j+1} = w_j[j + 1] / L[j + 1, j + 1]`. So one forward pass over the columns solves for
//! `p` and rewrites each column once it has been read (Gill, Golub, Murray and Saunders
//! 1974, method C1; faer's `rank_r_update_clobber` for `r = 1`). It also gives `L'^-1 a =
//! R^-1 s` in `O(n)`: `y_j = (s_j - p_j sigma_j) / gamma_j`, `sigma_{j+1} = sigma_j + beta_j
//! y_j`, so that the caller needs only one backward solve, against the new factor, for
//! `B'^-1 a`.
//!
//! **Why it cannot fail.** `gamma_j >= 1` exactly in floating point (`1 + alpha_j p_j^2 >= 1`,
//! and the square root of a number `>= 1` is `>= 1`), so the new pivot `gamma_j L[j, j]` is
//! never smaller than the old one (row `j` of `w_j` is zero: `L` is lower triangular): nothing
//! is divided by a number smaller than an old pivot, and no square root of a negative number
//! is taken. The caller keeps the rest finite (`InducingConditioning::check_updates` in the
//! grid's sparse back end bounds every magnitude up front).

use faer::MatMut;
use faer::reborrow::ReborrowMut;
use pulp::{Simd, WithSimd};

/// Replaces the lower-triangular factor `L` of `B` (`lower`, `n x n`; only rows `>= j` of
/// column `j` are read or written, the strict upper triangle is left as it is) by the factor
/// `L'` of `B + scale^2 a a^T`, writes `L'^-1 a` into `solved` and returns `a^T B^-1 a =
/// |L^-1 a|^2` (with `B` as it was). `residual` is scratch (`n` values, overwritten). `O(n^2)`,
/// one pass over the columns.
///
/// Needs positive pivots, a finite `a` and a positive finite `scale`; see the module docs for
/// why it then cannot fail.
///
/// # Panics
/// When the lengths do not agree, or `lower`'s columns are not contiguous.
pub(crate) fn update_and_solve(
    lower: MatMut<'_, f64>,
    a: &[f64],
    scale: f64,
    solved: &mut [f64],
    residual: &mut [f64],
) -> f64 {
    let n = a.len();
    assert!(lower.nrows() == n && lower.ncols() == n, "an n x n factor");
    assert!(
        solved.len() == n && residual.len() == n,
        "one value per row"
    );
    pulp::Arch::new().dispatch(UpdateAndSolve {
        lower,
        a,
        scale,
        solved,
        residual,
    })
}

/// The arguments of [`update_and_solve`], run once per instruction set by `pulp`.
struct UpdateAndSolve<'a> {
    lower: MatMut<'a, f64>,
    a: &'a [f64],
    scale: f64,
    solved: &'a mut [f64],
    residual: &'a mut [f64],
}

impl WithSimd for UpdateAndSolve<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> f64 {
        let Self {
            mut lower,
            a,
            scale,
            solved,
            residual,
        } = self;
        // The residual of L p = x, x = scale a.
        for (w, &value) in residual.iter_mut().zip(a) {
            *w = scale * value;
        }
        let (mut alpha, mut sigma, mut variance) = (1.0, 0.0, 0.0);
        for j in 0..a.len() {
            let column = lower
                .rb_mut()
                .col_mut(j)
                .try_as_col_major_mut()
                .expect("contiguous columns")
                .as_slice_mut();
            let (pivot, below) = column[j..].split_first_mut().expect("row j");
            let p = residual[j] / *pivot;
            let squared = 1.0 + alpha * p * p;
            let gamma = crate::math::sqrt(squared);
            let beta = alpha * p / gamma;
            alpha /= squared;
            update_column(simd, below, &mut residual[j + 1..], gamma, beta, p);
            *pivot *= gamma;
            let s = p / scale;
            variance += s * s;
            let y = (s - p * sigma) / gamma;
            sigma += beta * y;
            solved[j] = y;
        }
        variance
    }
}

/// One column below its pivot (`below = L[j+1.., j]`, `w` the residual's matching rows):
/// `w -= p below`, then `below = gamma below + beta w` (the new `w`).
#[inline(always)]
fn update_column<S: Simd>(
    simd: S,
    below: &mut [f64],
    residual: &mut [f64],
    gamma: f64,
    beta: f64,
    p: f64,
) {
    let (values, values_tail) = S::as_mut_simd_f64s(below);
    let (sums, sums_tail) = S::as_mut_simd_f64s(residual);
    let (minus_p, gamma, beta) = (
        simd.splat_f64s(-p),
        simd.splat_f64s(gamma),
        simd.splat_f64s(beta),
    );
    for (value, w) in values.iter_mut().zip(sums.iter_mut()) {
        *w = simd.mul_add_f64s(minus_p, *value, *w);
        *value = simd.mul_add_f64s(gamma, *value, simd.mul_f64s(beta, *w));
    }
    if !values_tail.is_empty() {
        let value = simd.partial_load_f64s(values_tail);
        let w = simd.mul_add_f64s(minus_p, value, simd.partial_load_f64s(sums_tail));
        simd.partial_store_f64s(sums_tail, w);
        let value = simd.mul_add_f64s(gamma, value, simd.mul_f64s(beta, w));
        simd.partial_store_f64s(values_tail, value);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;
    use alloc::vec::Vec;
    use faer::linalg::matmul::matmul;
    use faer::{Accum, Mat, MatRef, Par};
    use proptest::prelude::*;

    use crate::linalg::{
        cholesky_lower_in_place, solve_lower_transpose_vector, solve_lower_vector,
    };

    use crate::linalg::test_values as values;

    /// How the test matrix `B` is made.
    #[derive(Clone, Copy, Debug)]
    enum Shape {
        /// `I + G G^T / noise` with `G` `n x 2n`, as the grid's sparse back end has it.
        Precision,
        /// `I + G G^T / 1e-8` with `G` `n x n/3`: `B >= I` as in the back end, but with
        /// eigenvalues from 1 to about `1e9`, as a small noise and many close samples give.
        StiffPrecision,
        /// `G G^T + 1e-9 I` with `G` `n x n/3`: rank-deficient up to the shift, condition
        /// number about `1e9` and more.
        NearlySingular,
        /// `D^T (G G^T / n + I) D` with `D` diagonal over eight decades.
        Graded,
    }

    fn matrix(n: usize, shape: Shape, seed: u64) -> Mat<f64> {
        let columns = match shape {
            Shape::Precision => 2 * n,
            Shape::NearlySingular | Shape::StiffPrecision => n.div_ceil(3),
            Shape::Graded => n,
        };
        let g = Mat::from_fn(n, columns, {
            let v = values(n * columns, seed);
            move |i, j| v[i + j * n]
        });
        let mut b = Mat::<f64>::zeros(n, n);
        matmul(
            b.as_mut(),
            Accum::Replace,
            g.as_ref(),
            g.transpose(),
            1.0,
            Par::Seq,
        );
        match shape {
            Shape::Precision => Mat::from_fn(n, n, |i, j| {
                b[(i, j)] / 0.05 + if i == j { 1.0 } else { 0.0 }
            }),
            Shape::StiffPrecision => Mat::from_fn(n, n, |i, j| {
                b[(i, j)] / 1e-8 + if i == j { 1.0 } else { 0.0 }
            }),
            Shape::NearlySingular => {
                Mat::from_fn(n, n, |i, j| b[(i, j)] + if i == j { 1e-9 } else { 0.0 })
            }
            Shape::Graded => {
                let d = |i: usize| 10f64.powf(8.0 * i as f64 / n.max(2) as f64 - 4.0);
                Mat::from_fn(n, n, |i, j| {
                    d(i) * d(j) * (b[(i, j)] / n as f64 + if i == j { 1.0 } else { 0.0 })
                })
            }
        }
    }

    fn factor(matrix: &Mat<f64>) -> Mat<f64> {
        let mut lower = matrix.clone();
        cholesky_lower_in_place(lower.as_mut(), Par::Seq).expect("positive definite");
        lower
    }

    fn max_abs(m: MatRef<'_, f64>) -> f64 {
        let mut largest = 0.0f64;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                largest = largest.max(m[(i, j)].abs());
            }
        }
        largest
    }

    /// `max |L L^T - target| / max |target|`.
    fn reconstruction_error(lower: &Mat<f64>, target: &Mat<f64>) -> f64 {
        let n = lower.nrows();
        let mut product = Mat::<f64>::zeros(n, n);
        let lower = Mat::from_fn(n, n, |i, j| if i >= j { lower[(i, j)] } else { 0.0 });
        matmul(
            product.as_mut(),
            Accum::Replace,
            lower.as_ref(),
            lower.transpose(),
            1.0,
            Par::Seq,
        );
        max_abs((&product - target).as_ref()) / max_abs(target.as_ref())
    }

    /// The update as the grid's back end runs it: the fused pass, then `B^-1 a = (1 + scale^2
    /// q) B'^-1 a` by one backward solve against the new factor. Returns the new factor, `B^-1
    /// a` and `q = a^T B^-1 a`. The strict upper triangle holds NaN, which must survive and
    /// must not leak.
    fn fused(lower: &Mat<f64>, a: &[f64], scale: f64) -> (Mat<f64>, Vec<f64>, f64) {
        let n = a.len();
        let mut updated = Mat::from_fn(n, n, |i, j| if i >= j { lower[(i, j)] } else { f64::NAN });
        let mut direction = vec![f64::NAN; n];
        let mut residual = vec![f64::NAN; n];
        let variance = update_and_solve(updated.as_mut(), a, scale, &mut direction, &mut residual);
        for j in 0..n {
            for i in 0..n {
                assert_eq!(updated[(i, j)].is_nan(), i < j, "({i}, {j})");
            }
        }
        solve_lower_transpose_vector(updated.as_ref(), &mut direction, Par::Seq);
        let inflation = 1.0 + scale * scale * variance;
        for t in &mut direction {
            *t *= inflation;
        }
        (updated, direction, variance)
    }

    fn check(n: usize, shape: Shape, seed: u64, scale: f64) -> Result<(), TestCaseError> {
        let b = matrix(n, shape, seed);
        let lower = factor(&b);
        let a: Vec<f64> = values(n, seed + 1).iter().map(|v| 4.0 * v).collect();
        let (updated, direction, variance) = fused(&lower, &a, scale);
        let mut solved = a.clone();
        solve_lower_vector(lower.as_ref(), &mut solved, Par::Seq);
        let expected_variance: f64 = solved.iter().map(|s| s * s).sum();
        // Two orders of the same forward solve: they agree to rounding amplified by the
        // conditioning of L (about 3e4 and more for the shapes without B >= I).
        let variance_tolerance = match shape {
            Shape::Precision | Shape::StiffPrecision => 1e-13,
            Shape::NearlySingular | Shape::Graded => 1e-9,
        };
        prop_assert!(
            (variance - expected_variance).abs() <= variance_tolerance * expected_variance,
            "{shape:?}, n = {n}: variance {variance} against {expected_variance}"
        );
        let x = Mat::from_fn(n, 1, |i, _| scale * a[i]);
        let mut target = b.clone();
        matmul(
            target.as_mut(),
            Accum::Add,
            x.as_ref(),
            x.transpose(),
            1.0,
            Par::Seq,
        );
        // faer's rank-one update and a fresh factorisation of the updated matrix.
        let mut by_faer = lower.clone();
        let mut update = x.clone();
        let mut weight = [1.0];
        faer::linalg::cholesky::llt::update::rank_r_update_clobber(
            by_faer.as_mut(),
            update.as_mut(),
            faer::diag::DiagMut::from_slice_mut(&mut weight),
        )
        .expect("faer's update");
        let fresh = factor(&target);
        // A factor of B + x x^T, to rounding: a backward error of a few n eps (as a
        // factorisation's), or at most twice faer's where the grading of B makes that larger.
        let error = reconstruction_error(&updated, &target);
        let faers_error = reconstruction_error(&by_faer, &target);
        let rounding = 32.0 * n as f64 * f64::EPSILON;
        prop_assert!(
            error <= rounding.max(2.0 * faers_error),
            "{shape:?}, n = {n}: reconstruction {error:e}, faer's {faers_error:e}"
        );
        // Pivots never decrease.
        for j in 0..n {
            prop_assert!(updated[(j, j)] >= lower[(j, j)]);
        }
        // Entrywise against faer's update and the fresh factor: to 1e-12 where B is well
        // conditioned; elsewhere the factor's entries are as sensitive as B is ill-conditioned,
        // so within 1e-6 or four times faer's own distance from the fresh factor.
        let lower_part =
            |m: &Mat<f64>| Mat::from_fn(n, n, |i, j| if i >= j { m[(i, j)] } else { 0.0 });
        let distance = |a: &Mat<f64>, b: &Mat<f64>| {
            max_abs((&lower_part(a) - &lower_part(b)).as_ref()) / max_abs(b.as_ref())
        };
        let tolerance = match shape {
            Shape::Precision => 1e-12,
            Shape::StiffPrecision | Shape::NearlySingular | Shape::Graded => {
                1e-6f64.max(4.0 * distance(&by_faer, &fresh))
            }
        };
        for reference in [&by_faer, &fresh] {
            let difference = distance(&updated, reference);
            prop_assert!(
                difference < tolerance,
                "{shape:?}, n = {n}: factor {difference:e} (tolerance {tolerance:e})"
            );
        }
        // B^-1 a, for B >= I as in the back end (otherwise q, and the inflation 1 + scale^2
        // q that turns B'^-1 a into B^-1 a, is unbounded): a small residual, and the
        // two-solve result where B is well conditioned.
        if let Shape::NearlySingular | Shape::Graded = shape {
            return Ok(());
        }
        let t = Mat::from_fn(n, 1, |i, _| direction[i]);
        let mut residual = Mat::from_fn(n, 1, |i, _| -a[i]);
        matmul(
            residual.as_mut(),
            Accum::Add,
            b.as_ref(),
            t.as_ref(),
            1.0,
            Par::Seq,
        );
        let backward = max_abs(residual.as_ref())
            / (max_abs(b.as_ref()) * max_abs(t.as_ref()) * n as f64).max(1e-300);
        prop_assert!(
            backward < 1e-13,
            "{shape:?}, n = {n}: residual {backward:e}"
        );
        if let Shape::Precision = shape {
            let mut expected = a.clone();
            solve_lower_vector(lower.as_ref(), &mut expected, Par::Seq);
            solve_lower_transpose_vector(lower.as_ref(), &mut expected, Par::Seq);
            let expected = Mat::from_fn(n, 1, |i, _| expected[i]);
            let difference = max_abs((&expected - &t).as_ref()) / max_abs(expected.as_ref());
            prop_assert!(difference < 1e-12, "n = {n}: direction {difference:e}");
        }
        Ok(())
    }

    proptest! {
        #[test]
        fn the_fused_update_is_faers_and_a_fresh_factorisation(
            n in 1usize..70,
            shape in prop_oneof![
                Just(Shape::Precision),
                Just(Shape::StiffPrecision),
                Just(Shape::NearlySingular),
                Just(Shape::Graded),
            ],
            seed in 0u64..10_000,
            scale in prop_oneof![Just(1.0), Just(0.01), Just(30.0)],
        ) {
            check(n, shape, seed, scale)?;
        }
    }

    #[test]
    fn the_same_inputs_give_the_same_bits() {
        let b = matrix(37, Shape::Precision, 3);
        let lower = factor(&b);
        let a = values(37, 4);
        let (first, first_direction, _) = fused(&lower, &a, 2.0);
        let (second, second_direction, _) = fused(&lower, &a, 2.0);
        let bits = |m: &Mat<f64>| {
            (0..37)
                .flat_map(|j| (j..37).map(move |i| (i, j)))
                .map(|(i, j)| m[(i, j)].to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&first), bits(&second));
        let direction_bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            direction_bits(&first_direction),
            direction_bits(&second_direction)
        );
    }

    #[test]
    fn a_zero_update_leaves_the_factor_and_solves() {
        let b = matrix(9, Shape::Graded, 8);
        let lower = factor(&b);
        let (updated, direction, variance) = fused(&lower, &[0.0; 9], 1.0);
        assert_eq!(variance, 0.0);
        for j in 0..9 {
            for i in j..9 {
                assert_eq!(updated[(i, j)].to_bits(), lower[(i, j)].to_bits());
            }
        }
        assert!(direction.iter().all(|&d| d == 0.0));
    }
}
