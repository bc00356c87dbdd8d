//! The two products of the grid's sparse back end that a batch of `k` samples shares, each in
//! one pass over its large matrix: the cross-covariances `A^T T` (`A` the `n x m` whitened grid,
//! `T` the samples' `n x k` directions) and the covariance downdate `S -= W W^T` (`S` the
//! `m x m` grid covariance, `W` the samples' `m x k` scaled cross-covariances).
//!
//! Both run on the widest vectors the processor has (`pulp`'s run-time dispatch, fused
//! multiply-adds) with a fixed order of operations per entry that does not depend on `k`: an
//! entry of `A^T T` is one vector accumulator over the rows in order, reduced at the end; an
//! entry of `S` goes through `s <- s - w_r[b] w_r[a]` (one fused multiply-add) for `r = 0, 1,
//! .., k - 1` in that order. So a product of `k` columns gives the bits of `k` products of one
//! column each, applied one after the other, and the grid's batch update the bits of its
//! one-sample updates.

use pulp::{Simd, WithSimd};

/// Columns of `A` (rows of `A^T T`) that one tile of [`transpose_products`] reads together.
const TILE_COLUMNS: usize = 4;

/// Columns of `W` one pass of [`subtract_outer_products`] applies to a column of `S` (their
/// coefficients stay in registers).
const DOWNDATE_GROUP: usize = 8;

/// `out = A^T T`: `a` holds `A` (`n x m` column-major, `m = a.len() / n`), `t` holds `T`
/// (`n x k`), `out` gets `m x k` (column-major). `A` is read from memory once, its columns kept
/// in cache while every column of `T` meets them. `O(k n m)` operations.
///
/// # Panics
/// When the lengths are not multiples of `n` or `out` is not `m x k`.
pub(crate) fn transpose_products(a: &[f64], n: usize, t: &[f64], out: &mut [f64]) {
    assert!(n > 0, "at least one row");
    assert!(
        a.len().is_multiple_of(n) && t.len().is_multiple_of(n),
        "n rows in A and T"
    );
    assert_eq!(out.len(), a.len() / n * (t.len() / n), "an m x k output");
    pulp::Arch::new().dispatch(TransposeProducts { a, n, t, out });
}

/// The arguments of [`transpose_products`], run once per instruction set.
struct TransposeProducts<'a> {
    a: &'a [f64],
    n: usize,
    t: &'a [f64],
    out: &'a mut [f64],
}

impl WithSimd for TransposeProducts<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self { a, n, t, out } = self;
        let (m, k) = (a.len() / n, t.len() / n);
        let mut first = 0;
        while first < m {
            let count = TILE_COLUMNS.min(m - first);
            let mut r = 0;
            if count == TILE_COLUMNS {
                while r + 2 <= k {
                    tile::<S, TILE_COLUMNS, 2>(simd, a, n, t, out, first, r);
                    r += 2;
                }
                if r < k {
                    tile::<S, TILE_COLUMNS, 1>(simd, a, n, t, out, first, r);
                }
            } else {
                for g in first..first + count {
                    for r in 0..k {
                        tile::<S, 1, 1>(simd, a, n, t, out, g, r);
                    }
                }
            }
            first += count;
        }
    }
}

/// Entries `(first.., r..)` of `A^T T` (`COLUMNS x RHS` of them), each one vector accumulator
/// of fused multiply-adds over the rows in order (the tail by a partial load), then reduced.
#[inline(always)]
fn tile<S: Simd, const COLUMNS: usize, const RHS: usize>(
    simd: S,
    a: &[f64],
    n: usize,
    t: &[f64],
    out: &mut [f64],
    first: usize,
    r: usize,
) {
    let m = a.len() / n;
    let columns: [&[f64]; COLUMNS] = core::array::from_fn(|c| &a[(first + c) * n..][..n]);
    let sides: [&[f64]; RHS] = core::array::from_fn(|s| &t[(r + s) * n..][..n]);
    let column_heads = columns.map(|column| S::as_simd_f64s(column).0);
    let side_heads = sides.map(|side| S::as_simd_f64s(side).0);
    let length = side_heads[0].len();
    for head in column_heads.iter().chain(&side_heads) {
        assert_eq!(head.len(), length, "n rows");
    }
    let mut sums = [[simd.splat_f64s(0.0); RHS]; COLUMNS];
    for i in 0..length {
        let values = side_heads.map(|head| head[i]);
        for c in 0..COLUMNS {
            let column = column_heads[c][i];
            for s in 0..RHS {
                sums[c][s] = simd.mul_add_f64s(column, values[s], sums[c][s]);
            }
        }
    }
    let column_tails = columns.map(|column| S::as_simd_f64s(column).1);
    let side_tails = sides.map(|side| S::as_simd_f64s(side).1);
    if !side_tails[0].is_empty() {
        let values = side_tails.map(|tail| simd.partial_load_f64s(tail));
        for c in 0..COLUMNS {
            let column = simd.partial_load_f64s(column_tails[c]);
            for s in 0..RHS {
                sums[c][s] = simd.mul_add_f64s(column, values[s], sums[c][s]);
            }
        }
    }
    for c in 0..COLUMNS {
        for s in 0..RHS {
            out[first + c + (r + s) * m] = simd.reduce_sum_f64s(sums[c][s]);
        }
    }
}

/// `S -= W W^T` on all of the `m x m` column-major `matrix`, with `W` the `m x k`
/// column-major `w` (`k = w.len() / m`): entry `(a, b)` becomes, for `r = 0, 1, ..` in that
/// order, `s <- fma(-w_r[b], w_r[a], s)`. The matrix is read and written once (each column
/// stays in cache while groups of [`DOWNDATE_GROUP`] columns of `W` are applied to it); a
/// symmetric `S` stays symmetric bit for bit (`w_r[b] w_r[a]` is exact inside the fused
/// multiply-add). `O(k m^2)` operations.
///
/// # Panics
/// When `matrix` is not `m x m` for the `m` rows of `w`.
pub(crate) fn subtract_outer_products(matrix: &mut [f64], w: &[f64], m: usize) {
    assert_eq!(matrix.len(), m * m, "an m x m matrix");
    if m == 0 {
        return;
    }
    assert!(w.len().is_multiple_of(m), "m rows in W");
    pulp::Arch::new().dispatch(SubtractOuterProducts { matrix, w, m });
}

/// The arguments of [`subtract_outer_products`], run once per instruction set.
struct SubtractOuterProducts<'a> {
    matrix: &'a mut [f64],
    w: &'a [f64],
    m: usize,
}

impl WithSimd for SubtractOuterProducts<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self { matrix, w, m } = self;
        let k = w.len() / m;
        for (b, column) in matrix.chunks_exact_mut(m).enumerate() {
            let mut r = 0;
            while r < k {
                let group = (k - r).min(DOWNDATE_GROUP);
                match group {
                    8 => downdate_column::<S, 8>(simd, column, w, m, b, r),
                    7 => downdate_column::<S, 7>(simd, column, w, m, b, r),
                    6 => downdate_column::<S, 6>(simd, column, w, m, b, r),
                    5 => downdate_column::<S, 5>(simd, column, w, m, b, r),
                    4 => downdate_column::<S, 4>(simd, column, w, m, b, r),
                    3 => downdate_column::<S, 3>(simd, column, w, m, b, r),
                    2 => downdate_column::<S, 2>(simd, column, w, m, b, r),
                    _ => downdate_column::<S, 1>(simd, column, w, m, b, r),
                }
                r += group;
            }
        }
    }
}

/// Column `b` of `S` through the outer products of columns `r..r + GROUP` of `W`, in order:
/// `column = fma(-w_s[b], w_s, column)` for each of them, with `column` loaded and stored once.
#[inline(always)]
fn downdate_column<S: Simd, const GROUP: usize>(
    simd: S,
    column: &mut [f64],
    w: &[f64],
    m: usize,
    b: usize,
    r: usize,
) {
    let sides: [&[f64]; GROUP] = core::array::from_fn(|s| &w[(r + s) * m..][..m]);
    // The same fused multiply-adds, in the same order, as the forward solve's column updates.
    crate::linalg::columns::subtract_columns(simd, column, sides.map(|side| -side[b]), sides);
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec;
    use alloc::vec::Vec;
    use faer::linalg::matmul::matmul;
    use faer::{Accum, MatMut, MatRef, Par};
    use proptest::prelude::*;

    use crate::linalg::test_values as values;

    fn bits(values: &[f64]) -> Vec<u64> {
        values.iter().map(|v| v.to_bits()).collect()
    }

    /// `max |got - want|` over `max(1, max |want|)`.
    fn relative_error(got: &[f64], want: &[f64]) -> f64 {
        let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let error = got
            .iter()
            .zip(want)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        error / scale
    }

    proptest! {
        #[test]
        fn the_transpose_products_are_faers_and_each_columns_alone(
            n in 1usize..70,
            m in 1usize..23,
            k in 1usize..9,
            seed in 0u64..1000,
        ) {
            let a = values(n * m, seed);
            let t = values(n * k, seed + 1);
            let mut together = vec![0.0; m * k];
            transpose_products(&a, n, &t, &mut together);
            let mut faers = vec![0.0; m * k];
            matmul(
                MatMut::from_column_major_slice_mut(&mut faers, m, k),
                Accum::Replace,
                MatRef::from_column_major_slice(&a, n, m).transpose(),
                MatRef::from_column_major_slice(&t, n, k),
                1.0,
                Par::Seq,
            );
            prop_assert!(relative_error(&together, &faers) <= 1e-12);
            for r in 0..k {
                let mut alone = vec![0.0; m];
                transpose_products(&a, n, &t[r * n..(r + 1) * n], &mut alone);
                prop_assert_eq!(bits(&together[r * m..(r + 1) * m]), bits(&alone), "column {}", r);
            }
        }

        #[test]
        fn the_downdate_by_k_columns_is_faers_and_k_downdates_in_order(
            m in 1usize..40,
            k in 1usize..12,
            seed in 0u64..1000,
        ) {
            // A symmetric matrix, both triangles stored.
            let g = values(m * m, seed);
            let start: Vec<f64> = (0..m * m)
                .map(|index| {
                    let (i, j) = (index % m, index / m);
                    g[i + j * m] + g[j + i * m] + if i == j { 4.0 } else { 0.0 }
                })
                .collect();
            let w = values(m * k, seed + 1);
            let mut together = start.clone();
            subtract_outer_products(&mut together, &w, m);
            let mut one_by_one = start.clone();
            for column in w.chunks_exact(m) {
                subtract_outer_products(&mut one_by_one, column, m);
            }
            prop_assert_eq!(bits(&together), bits(&one_by_one));
            for i in 0..m {
                for j in 0..m {
                    prop_assert_eq!(together[i + j * m].to_bits(), together[j + i * m].to_bits());
                }
            }
            let mut faers = start;
            let w_view = MatRef::from_column_major_slice(&w, m, k);
            matmul(
                MatMut::from_column_major_slice_mut(&mut faers, m, m),
                Accum::Add,
                w_view,
                w_view.transpose(),
                -1.0,
                Par::Seq,
            );
            prop_assert!(relative_error(&together, &faers) <= 1e-12);
        }
    }
}
