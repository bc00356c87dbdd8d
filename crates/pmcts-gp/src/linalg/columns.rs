//! Triangular solves of one vector against a lower-triangular factor, by columns: each reads
//! rows `>= j` of column `j` once, as one contiguous stream, and nothing of the strict upper
//! triangle. For a factor far larger than the caches (the sparse back end's `M x M` factors)
//! that is the least memory traffic a solve can have; the loops are plain so that the compiler
//! vectorises them, in a fixed order of operations.

use faer::MatRef;

/// Rows `from..` of column `j` of `lower` as a slice.
#[inline]
fn column_from(lower: MatRef<'_, f64>, j: usize, from: usize) -> &[f64] {
    &lower
        .col(j)
        .try_as_col_major()
        .expect("contiguous columns")
        .as_slice()[from..]
}

/// Solves `L x = b` in place (`rhs` holds `b`), as forward substitution by columns: `x_j =
/// r_j / L[j, j]`, then `r -= x_j L[j+1.., j]`. `O(n^2)`.
///
/// # Panics
/// When `lower` is not `rhs.len()` square or its columns are not contiguous.
pub(crate) fn solve_lower_by_columns(lower: MatRef<'_, f64>, rhs: &mut [f64]) {
    let n = rhs.len();
    assert!(lower.nrows() == n && lower.ncols() == n, "an n x n factor");
    for j in 0..n {
        let (pivot, below) = column_from(lower, j, j).split_first().expect("row j");
        let x = rhs[j] / pivot;
        rhs[j] = x;
        for (r, &l) in rhs[j + 1..].iter_mut().zip(below) {
            *r -= x * l;
        }
    }
}

/// Solves `L^T x = b` in place (`rhs` holds `b`), as backward substitution by columns: `x_j
/// = (b_j - L[j+1.., j] . x[j+1..]) / L[j, j]`, the dot product as [`crate::math::dot`] sums
/// it. `O(n^2)`.
///
/// # Panics
/// When `lower` is not `rhs.len()` square or its columns are not contiguous.
pub(crate) fn solve_lower_transpose_by_columns(lower: MatRef<'_, f64>, rhs: &mut [f64]) {
    let n = rhs.len();
    assert!(lower.nrows() == n && lower.ncols() == n, "an n x n factor");
    for j in (0..n).rev() {
        let (pivot, below) = column_from(lower, j, j).split_first().expect("row j");
        let (head, later) = rhs.split_at_mut(j + 1);
        head[j] = (head[j] - crate::math::dot(below, later)) / pivot;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use faer::{Mat, Par};
    use proptest::prelude::*;

    use crate::linalg::{solve_lower_transpose_vector, solve_lower_vector};

    proptest! {
        #[test]
        fn column_solves_agree_with_faers(n in 1usize..90, seed in 0u64..1000) {
            let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
            let mut next = move || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            // Diagonal in [1, 2], as the precision factors of the back end have it; NaN above
            // the diagonal, which must not be read.
            let lower = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
                core::cmp::Ordering::Less => f64::NAN,
                core::cmp::Ordering::Equal => 1.5 + next(),
                core::cmp::Ordering::Greater => next(),
            });
            let clean = Mat::from_fn(n, n, |i, j| if i >= j { lower[(i, j)] } else { 0.0 });
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut ours, mut faers) = (b.clone(), b.clone());
            solve_lower_by_columns(lower.as_ref(), &mut ours);
            solve_lower_vector(clean.as_ref(), &mut faers, Par::Seq);
            let close = |x: &[f64], y: &[f64]| {
                let scale = y.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                x.iter().zip(y).all(|(a, b)| (a - b).abs() <= 1e-12 * scale)
            };
            prop_assert!(close(&ours, &faers), "forward");
            let (mut ours, mut faers) = (b.clone(), b);
            solve_lower_transpose_by_columns(lower.as_ref(), &mut ours);
            solve_lower_transpose_vector(clean.as_ref(), &mut faers, Par::Seq);
            prop_assert!(close(&ours, &faers), "backward");
        }
    }
}
