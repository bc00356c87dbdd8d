//! Triangular solves against a lower-triangular factor by columns, on the widest vectors the
//! processor has (`pulp`'s run-time dispatch, fused multiply-adds), in a fixed order of
//! operations for a given instruction set, like faer's kernels:
//!
//! - the backward solve `L^T x = b` of one vector: it reads rows `>= j` of column `j` once,
//!   as one contiguous stream (a dot product with the part of `x` already solved), and
//!   nothing of the strict upper triangle;
//! - the forward solve `L X = B` of `k` vectors at once, in one pass over the lower triangle:
//!   each block of [`FORWARD_BLOCK`] columns is read from memory once and applied to every
//!   right-hand side while it is in cache. Every entry of every right-hand side goes through
//!   exactly the operations of the one-vector solve (`x_i <- x_i - L[i, j] x_j` as one fused
//!   multiply-add for `j = 0, 1, .., i - 1` in that order, then `x_i / L[i, i]`), whatever `k`
//!   is, so solving `k` vectors together gives the bits of solving each alone.
//!
//! For one vector faer's blocked forward kernel measured faster than a plain column loop
//! (f32f9cb); the blocked column loop here is what the grid's sparse back end uses for the
//! samples of an update, one vector or several (see `docs/performance.md`).

use faer::MatRef;
use pulp::{Simd, WithSimd};

/// Columns of the factor the forward solve applies to a right-hand side per pass over it.
pub(crate) const FORWARD_BLOCK: usize = 8;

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

/// Solves `L X = B` in place for the `k` right-hand sides in `rhs` (`n x k` column-major,
/// `k = rhs.len() / n`), by forward substitution by columns, in one pass over `L`'s lower
/// triangle (see the module docs): every column of `X` gets the bits the solve of that column
/// alone would give. `O(k n^2)` operations, `O(n^2)` bytes of `L` read.
///
/// # Panics
/// When `lower` is not square, `rhs.len()` is not a multiple of its order, or its columns are
/// not contiguous.
pub(crate) fn solve_lower_by_columns(lower: MatRef<'_, f64>, rhs: &mut [f64]) {
    let n = lower.nrows();
    assert!(lower.ncols() == n, "an n x n factor");
    if n == 0 {
        return;
    }
    assert!(rhs.len().is_multiple_of(n), "n values per right-hand side");
    pulp::Arch::new().dispatch(Forward { lower, rhs });
}

/// The arguments of [`solve_lower_by_columns`], run once per instruction set.
struct Forward<'a> {
    lower: MatRef<'a, f64>,
    rhs: &'a mut [f64],
}

impl WithSimd for Forward<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self { lower, rhs } = self;
        let n = lower.nrows();
        let mut start = 0;
        while start < n {
            let end = (start + FORWARD_BLOCK).min(n);
            for x in rhs.chunks_exact_mut(n) {
                solve_block(simd, lower, x, start, end);
            }
            start = end;
        }
    }
}

/// One right-hand side `x` (earlier columns applied) through columns `start..end` of `lower`:
/// solves `x[start..end]` against the block's triangle, one column at a time, then subtracts
/// those columns' contributions from the rows below, in column order.
#[inline(always)]
fn solve_block<S: Simd>(simd: S, lower: MatRef<'_, f64>, x: &mut [f64], start: usize, end: usize) {
    for j in start..end {
        let column = column_from(lower, j, j);
        x[j] /= column[0];
        let (head, rest) = x.split_at_mut(j + 1);
        axpy_short(
            simd,
            &mut rest[..end - j - 1],
            -head[j],
            &column[1..end - j],
        );
    }
    let (solved, below) = x.split_at_mut(end);
    if end - start == FORWARD_BLOCK {
        let coefficients: [f64; FORWARD_BLOCK] = core::array::from_fn(|c| -solved[start + c]);
        let columns: [&[f64]; FORWARD_BLOCK] =
            core::array::from_fn(|c| column_from(lower, start + c, end));
        subtract_columns(simd, below, coefficients, columns);
    } else {
        for (j, &value) in solved.iter().enumerate().skip(start) {
            subtract_columns(simd, below, [-value], [column_from(lower, j, end)]);
        }
    }
}

/// `x += coefficient * column` for the few rows (fewer than a block) inside a column block,
/// by the same fused multiply-add as the rows below it.
#[inline(always)]
fn axpy_short<S: Simd>(simd: S, x: &mut [f64], coefficient: f64, column: &[f64]) {
    subtract_columns(simd, x, [coefficient], [column]);
}

/// `x = fma(coefficients[c], columns[c], x)` for `c = 0, 1, ..` in that order, entry by entry,
/// with `x` loaded and stored once per vector (`coefficients` hold the negated solved values).
#[inline(always)]
pub(crate) fn subtract_columns<S: Simd, const COLUMNS: usize>(
    simd: S,
    x: &mut [f64],
    coefficients: [f64; COLUMNS],
    columns: [&[f64]; COLUMNS],
) {
    let (x_head, x_tail) = S::as_mut_simd_f64s(x);
    let splat = coefficients.map(|c| simd.splat_f64s(c));
    let heads = columns.map(|column| S::as_simd_f64s(column).0);
    let tails = columns.map(|column| S::as_simd_f64s(column).1);
    for head in &heads {
        assert_eq!(head.len(), x_head.len(), "columns as long as x");
    }
    for (i, value) in x_head.iter_mut().enumerate() {
        let mut sum = *value;
        for c in 0..COLUMNS {
            sum = simd.mul_add_f64s(splat[c], heads[c][i], sum);
        }
        *value = sum;
    }
    if !x_tail.is_empty() {
        let mut sum = simd.partial_load_f64s(x_tail);
        for c in 0..COLUMNS {
            sum = simd.mul_add_f64s(splat[c], simd.partial_load_f64s(tails[c]), sum);
        }
        simd.partial_store_f64s(x_tail, sum);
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

    use crate::linalg::{solve_lower_transpose_vector, solve_lower_vector};

    use crate::linalg::test_values as values;

    /// A lower factor with its diagonal in `[1, 2]` and NaN above it (which must not be read),
    /// and the same factor with zeros there, for faer.
    fn factors(n: usize, seed: u64) -> (Mat<f64>, Mat<f64>) {
        let v = values(n * n, seed);
        let lower = Mat::from_fn(n, n, |i, j| match i.cmp(&j) {
            core::cmp::Ordering::Less => f64::NAN,
            core::cmp::Ordering::Equal => 1.5 + v[i + j * n],
            core::cmp::Ordering::Greater => v[i + j * n],
        });
        let clean = Mat::from_fn(n, n, |i, j| if i >= j { lower[(i, j)] } else { 0.0 });
        (lower, clean)
    }

    proptest! {
        #[test]
        fn the_forward_solve_of_k_vectors_is_faers_and_each_vectors_alone(
            n in 1usize..90,
            k in 1usize..9,
            seed in 0u64..1000,
        ) {
            let (lower, clean) = factors(n, seed);
            let b: Vec<f64> = values(n * k, seed + 1).iter().map(|v| 4.0 * v).collect();
            let mut together = b.clone();
            solve_lower_by_columns(lower.as_ref(), &mut together);
            for (r, solved) in together.chunks_exact(n).enumerate() {
                let mut alone = b[r * n..(r + 1) * n].to_vec();
                solve_lower_by_columns(lower.as_ref(), &mut alone);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(solved), bits(&alone), "column {} of {}", r, k);
                let mut faers = b[r * n..(r + 1) * n].to_vec();
                solve_lower_vector(clean.as_ref(), &mut faers, Par::Seq);
                let scale = faers.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                let error = solved
                    .iter()
                    .zip(&faers)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
                prop_assert!(error <= 1e-12 * scale, "column {}: {:e} of {:e}", r, error, scale);
            }
        }
    }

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
