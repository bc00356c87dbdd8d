//! The backward solve `L^T x = b` of one vector against a lower-triangular factor, by
//! columns: it reads rows `>= j` of column `j` once, as one contiguous stream (a dot product
//! with the part of `x` already solved), and nothing of the strict upper triangle. The loop
//! runs on the widest vectors the processor has (`pulp`'s run-time dispatch, fused
//! multiply-adds where it has them), in a fixed order of operations for a given instruction
//! set, like faer's kernels. (For the forward solve faer's blocked kernel measured faster on
//! the sparse back end's factor, so there is none here.)

use faer::MatRef;
use pulp::{Simd, WithSimd};

/// Rows `from..` of column `j` of `lower` as a slice.
#[inline]
fn column_from(lower: MatRef<'_, f64>, j: usize, from: usize) -> &[f64] {
    &lower
        .col(j)
        .try_as_col_major()
        .expect("contiguous columns")
        .as_slice()[from..]
}

/// Solves `L^T x = b` in place (`rhs` holds `b`), as backward substitution by columns: `x_j
/// = (b_j - L[j+1.., j] . x[j+1..]) / L[j, j]`. `O(n^2)`.
///
/// # Panics
/// When `lower` is not `rhs.len()` square or its columns are not contiguous.
pub(crate) fn solve_lower_transpose_by_columns(lower: MatRef<'_, f64>, rhs: &mut [f64]) {
    let n = rhs.len();
    assert!(lower.nrows() == n && lower.ncols() == n, "an n x n factor");
    pulp::Arch::new().dispatch(Backward { lower, rhs });
}

/// The arguments of [`solve_lower_transpose_by_columns`], run once per instruction set.
struct Backward<'a> {
    lower: MatRef<'a, f64>,
    rhs: &'a mut [f64],
}

impl WithSimd for Backward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self { lower, rhs } = self;
        for j in (0..rhs.len()).rev() {
            let (pivot, below) = column_from(lower, j, j).split_first().expect("row j");
            let (head, later) = rhs.split_at_mut(j + 1);
            head[j] = (head[j] - dot(simd, below, later)) / pivot;
        }
    }
}

/// `a . b` (equal lengths) in four vector partial sums, in a fixed order.
#[inline(always)]
fn dot<S: Simd>(simd: S, a: &[f64], b: &[f64]) -> f64 {
    let (a_head, a_tail) = S::as_simd_f64s(a);
    let (b_head, b_tail) = S::as_simd_f64s(b);
    let zero = simd.splat_f64s(0.0);
    let mut partial = [zero; 4];
    let blocks = a_head.len() / 4 * 4;
    for (x, y) in a_head[..blocks]
        .chunks_exact(4)
        .zip(b_head[..blocks].chunks_exact(4))
    {
        for lane in 0..4 {
            partial[lane] = simd.mul_add_f64s(x[lane], y[lane], partial[lane]);
        }
    }
    for (lane, (&x, &y)) in a_head[blocks..].iter().zip(&b_head[blocks..]).enumerate() {
        partial[lane] = simd.mul_add_f64s(x, y, partial[lane]);
    }
    if !a_tail.is_empty() {
        let (x, y) = (
            simd.partial_load_f64s(a_tail),
            simd.partial_load_f64s(b_tail),
        );
        partial[3] = simd.mul_add_f64s(x, y, partial[3]);
    }
    let sum = simd.add_f64s(
        simd.add_f64s(partial[0], partial[1]),
        simd.add_f64s(partial[2], partial[3]),
    );
    simd.reduce_sum_f64s(sum)
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use faer::{Mat, Par};
    use proptest::prelude::*;

    use crate::linalg::solve_lower_transpose_vector;

    proptest! {
        #[test]
        fn the_column_solve_agrees_with_faers(n in 1usize..90, seed in 0u64..1000) {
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
            let close = |x: &[f64], y: &[f64]| {
                let scale = y.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                x.iter().zip(y).all(|(a, b)| (a - b).abs() <= 1e-12 * scale)
            };
            let (mut ours, mut faers) = (b.clone(), b);
            solve_lower_transpose_by_columns(lower.as_ref(), &mut ours);
            solve_lower_transpose_vector(clean.as_ref(), &mut faers, Par::Seq);
            prop_assert!(close(&ours, &faers), "backward");
        }
    }
}
