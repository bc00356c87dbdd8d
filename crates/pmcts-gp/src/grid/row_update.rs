//! The inner loop of [`SequentialConditioner`](crate::SequentialConditioner): a new row
//! `u_j = (Sigma(G, c_j) - U^T r) / pivot`, computed in one pass over the earlier rows.
//!
//! A block of grid points stays in registers while it runs down the `j` earlier rows, so that
//! the covariance column is read once, every earlier row once, and the result written once. Every grid point gets the same operations in the same order as a column-major
//! matrix-vector product done one column at a time (`y <- fma(u_k, -r_k, y)` for `k = 0..j`,
//! fused multiply-adds, then `y * (1 / pivot)`), which is what faer's `matmul` does for this
//! shape: the rows are bit for bit the ones it gives, on every instruction set.

use alloc::vec::Vec;

use pulp::{Simd, WithSimd};

/// Writes `out[i] = (column[i] - sum_k rows[k m + i] r[k]) * inverse` for every `i < m`, the
/// sum taken as fused multiply-adds in the order `k = 0, 1, ..`, where `m = column.len()`,
/// `r = coefficients` and `rows` holds `coefficients.len()` rows of `m` values (`out`'s values
/// on entry are not read).
///
/// # Panics
/// When the lengths do not agree.
pub(crate) fn condition_row(
    column: &[f64],
    rows: &[f64],
    coefficients: &[f64],
    inverse: f64,
    out: &mut [f64],
) {
    check_lengths(column, rows, coefficients, out);
    pulp::Arch::new().dispatch(ConditionRow {
        column,
        rows,
        coefficients,
        inverse,
        out,
        leaves: None,
    });
}

/// [`condition_row`], returning the sum of the squares of the new row as well, with the bits
/// of faer's `squared_norm_l2` of it: the squares are summed while the row is still in
/// registers instead of in a second pass over it. `leaves` is scratch (its values on entry
/// are not read).
///
/// faer sums a column in leaves of [`LEAF`] values (a pairwise recursion whose split points
/// are powers of two, so every leaf but the last starts at a multiple of [`LEAF`] and is full);
/// in a leaf, vector `i` of the instruction set's width goes into accumulator `i mod 4` by a
/// multiply-add of itself, the four accumulators are added as `(a0 + a1) + (a2 + a3)` and the
/// lanes by the instruction set's horizontal sum; the leaves' sums are then added back up the
/// recursion. The row blocks of this kernel are 8 vectors, which divides a leaf on every
/// instruction set, so the same additions happen in the same order.
///
/// # Panics
/// When the lengths do not agree.
pub(crate) fn condition_row_squared_norm(
    column: &[f64],
    rows: &[f64],
    coefficients: &[f64],
    inverse: f64,
    out: &mut [f64],
    leaves: &mut Vec<f64>,
) -> f64 {
    check_lengths(column, rows, coefficients, out);
    leaves.clear();
    pulp::Arch::new().dispatch(ConditionRow {
        column,
        rows,
        coefficients,
        inverse,
        out,
        leaves: Some(&mut *leaves),
    });
    if out.is_empty() {
        0.0
    } else {
        pairwise(leaves, 0, out.len())
    }
}

fn check_lengths(column: &[f64], rows: &[f64], coefficients: &[f64], out: &[f64]) {
    assert_eq!(column.len(), out.len(), "one output per grid point");
    assert_eq!(
        rows.len(),
        coefficients.len() * out.len(),
        "one row per coefficient"
    );
}

/// The length at or below which faer sums a column in one pass (its `LINEAR_IMPL_THRESHOLD`).
pub(crate) const LEAF: usize = 128;

/// The sum of the values `start..start + len` from the sums of their leaves, as faer's
/// pairwise recursion adds them: a range longer than a leaf splits at the power of two at or
/// above half its length, head plus tail.
fn pairwise(leaves: &[f64], start: usize, len: usize) -> f64 {
    if len <= LEAF {
        leaves[start / LEAF]
    } else {
        let split = len.div_ceil(2).next_power_of_two();
        pairwise(leaves, start, split) + pairwise(leaves, start + split, len - split)
    }
}

/// The arguments of [`condition_row`], run once per instruction set by `pulp`; with `leaves`,
/// the sums of squares of the row's leaves are pushed there.
struct ConditionRow<'a> {
    column: &'a [f64],
    rows: &'a [f64],
    coefficients: &'a [f64],
    inverse: f64,
    out: &'a mut [f64],
    leaves: Option<&'a mut Vec<f64>>,
}

/// Vectors of grid points a block keeps in registers while it runs down the earlier rows.
const BLOCK: usize = 8;

/// The running sums of squares of one leaf: vector `i` of the leaf into accumulator `i mod 4`.
struct Squares<S: Simd> {
    acc: [S::f64s; 4],
    /// Vectors added to the current leaf.
    in_leaf: usize,
    /// Vectors in a full leaf.
    per_leaf: usize,
}

impl<S: Simd> Squares<S> {
    #[inline(always)]
    fn new(simd: S, lanes: usize) -> Self {
        Self {
            acc: [simd.splat_f64s(0.0); 4],
            in_leaf: 0,
            per_leaf: LEAF / lanes,
        }
    }

    #[inline(always)]
    fn add(&mut self, simd: S, vector: S::f64s, leaves: &mut Vec<f64>) {
        let slot = self.in_leaf % 4;
        self.acc[slot] = simd.mul_add_e_f64s(vector, vector, self.acc[slot]);
        self.in_leaf += 1;
        if self.in_leaf == self.per_leaf {
            self.end_leaf(simd, leaves);
        }
    }

    #[inline(always)]
    fn end_leaf(&mut self, simd: S, leaves: &mut Vec<f64>) {
        let [a0, a1, a2, a3] = self.acc;
        let sum = simd.add_f64s(simd.add_f64s(a0, a1), simd.add_f64s(a2, a3));
        leaves.push(simd.reduce_sum_f64s(sum));
        self.acc = [simd.splat_f64s(0.0); 4];
        self.in_leaf = 0;
    }
}

impl WithSimd for ConditionRow<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Self {
            column,
            rows,
            coefficients,
            inverse,
            out,
            mut leaves,
        } = self;
        let m = out.len();
        if m == 0 {
            return;
        }
        let lanes = size_of::<S::f64s>() / size_of::<f64>();
        let mut squares = Squares::<S>::new(simd, lanes);
        let inverse = simd.splat_f64s(inverse);
        let (column_head, column_tail) = S::as_simd_f64s(column);
        let (head, tail) = S::as_mut_simd_f64s(out);
        let n_vectors = head.len();
        let n_blocks = n_vectors / BLOCK;
        let (blocks, rest) = head.split_at_mut(n_blocks * BLOCK);
        for (index, block) in blocks.chunks_exact_mut(BLOCK).enumerate() {
            let block: &mut [S::f64s; BLOCK] = block.try_into().expect("a full block");
            let mut acc: [S::f64s; BLOCK] = column_head[index * BLOCK..(index + 1) * BLOCK]
                .try_into()
                .expect("a full block");
            let span = index * BLOCK * lanes..(index + 1) * BLOCK * lanes;
            for (row, &coefficient) in rows.chunks_exact(m).zip(coefficients) {
                let negated = simd.splat_f64s(-coefficient);
                let values: &[S::f64s; BLOCK] = S::as_simd_f64s(&row[span.clone()])
                    .0
                    .try_into()
                    .expect("a full block");
                for b in 0..BLOCK {
                    acc[b] = simd.mul_add_f64s(values[b], negated, acc[b]);
                }
            }
            for b in 0..BLOCK {
                block[b] = simd.mul_f64s(acc[b], inverse);
            }
            if let Some(leaves) = leaves.as_deref_mut() {
                for &vector in block.iter() {
                    squares.add(simd, vector, leaves);
                }
            }
        }
        for (offset, vector) in rest.iter_mut().enumerate() {
            let start = (n_blocks * BLOCK + offset) * lanes;
            let mut acc = column_head[n_blocks * BLOCK + offset];
            for (row, &coefficient) in rows.chunks_exact(m).zip(coefficients) {
                let value = S::as_simd_f64s(&row[start..start + lanes]).0[0];
                acc = simd.mul_add_f64s(value, simd.splat_f64s(-coefficient), acc);
            }
            *vector = simd.mul_f64s(acc, inverse);
            if let Some(leaves) = leaves.as_deref_mut() {
                squares.add(simd, *vector, leaves);
            }
        }
        if !tail.is_empty() {
            let head_len = n_vectors * lanes;
            let mut acc = simd.partial_load_f64s(column_tail);
            for (row, &coefficient) in rows.chunks_exact(m).zip(coefficients) {
                let values = simd.partial_load_f64s(&row[head_len..]);
                acc = simd.mul_add_f64s(values, simd.splat_f64s(-coefficient), acc);
            }
            simd.partial_store_f64s(tail, simd.mul_f64s(acc, inverse));
            if let Some(leaves) = leaves.as_deref_mut() {
                // Read back as faer reads a column's tail: the lanes past the end are zero.
                squares.add(simd, simd.partial_load_f64s(tail), leaves);
            }
        }
        if let Some(leaves) = leaves
            && squares.in_leaf > 0
        {
            squares.end_leaf(simd, leaves);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::vec::Vec;
    use faer::linalg::matmul::matmul;
    use faer::{Accum, MatMut, MatRef, Par};
    use proptest::prelude::*;

    /// The row as the conditioner computed it before this kernel: faer's matrix-vector product
    /// into a copy of the column, then the scaling.
    fn by_faer(column: &[f64], rows: &[f64], coefficients: &[f64], inverse: f64) -> Vec<f64> {
        let (m, j) = (column.len(), coefficients.len());
        let mut out = column.to_vec();
        if j > 0 {
            matmul(
                MatMut::from_column_major_slice_mut(&mut out, m, 1),
                Accum::Add,
                MatRef::from_column_major_slice(rows, m, j),
                MatRef::from_column_major_slice(coefficients, j, 1),
                -1.0,
                Par::Seq,
            );
        }
        for value in &mut out {
            *value *= inverse;
        }
        out
    }

    fn values(len: usize, seed: u64) -> Vec<f64> {
        // A fixed pseudo-random sequence with mixed signs and magnitudes.
        crate::linalg::test_states(seed)
            .take(len)
            .map(|(state, unit)| (unit - 0.5) * (1.0 + (state % 7) as f64))
            .collect()
    }

    proptest! {
        #[test]
        fn rows_are_bit_for_bit_faers(m in 1usize..80, j in 0usize..24, seed in 0u64..1000) {
            let column = values(m, seed);
            let rows = values(j * m, seed + 1);
            let coefficients = values(j, seed + 2);
            let inverse = 1.0 / (0.5 + values(1, seed + 3)[0].abs());
            let mut out = alloc::vec![f64::NAN; m];
            condition_row(&column, &rows, &coefficients, inverse, &mut out);
            let expected = by_faer(&column, &rows, &coefficients, inverse);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&out), bits(&expected));
        }
    }

    #[test]
    fn the_planning_grids_size_is_bit_for_bit_faers() {
        // 900 = 30 x 30 cells, the default planning grid, with as many rows as a deep trajectory.
        for j in [0, 1, 2, 7, 20, 41] {
            let m = 900;
            let (column, rows, coefficients) = (values(m, 5), values(j * m, 6), values(j, 7));
            let mut out = alloc::vec![f64::NAN; m];
            condition_row(&column, &rows, &coefficients, 0.37, &mut out);
            let expected = by_faer(&column, &rows, &coefficients, 0.37);
            assert!(
                out.iter()
                    .zip(&expected)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
                "j = {j}"
            );
        }
    }

    proptest! {
        #[test]
        fn squared_norms_are_bit_for_bit_faers(
            m in 0usize..1200,
            j in 0usize..6,
            seed in 0u64..1000,
        ) {
            let column = values(m, seed);
            let rows = values(j * m, seed + 1);
            let coefficients = values(j, seed + 2);
            let inverse = 1.0 / (0.5 + values(1, seed + 3)[0].abs());
            let (mut out, mut expected) = (alloc::vec![f64::NAN; m], alloc::vec![f64::NAN; m]);
            let mut leaves = Vec::new();
            let norm = condition_row_squared_norm(
                &column, &rows, &coefficients, inverse, &mut out, &mut leaves,
            );
            condition_row(&column, &rows, &coefficients, inverse, &mut expected);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&out), bits(&expected));
            let faer = faer::ColRef::from_slice(&expected).squared_norm_l2();
            prop_assert_eq!(norm.to_bits(), faer.to_bits(), "{} against {}", norm, faer);
        }
    }

    #[test]
    fn squared_norms_of_long_rows_are_bit_for_bit_faers() {
        // The default grid, the sizes around leaf and split boundaries, and a 100 x 100 grid.
        for m in [
            900, 127, 128, 129, 255, 256, 257, 511, 512, 513, 1023, 1025, 3000, 10_000,
        ] {
            let (column, rows, coefficients) = (values(m, 8), values(3 * m, 9), values(3, 10));
            let mut out = alloc::vec![f64::NAN; m];
            let mut leaves = Vec::new();
            let norm = condition_row_squared_norm(
                &column,
                &rows,
                &coefficients,
                0.61,
                &mut out,
                &mut leaves,
            );
            let faer = faer::ColRef::from_slice(&out).squared_norm_l2();
            assert_eq!(
                norm.to_bits(),
                faer.to_bits(),
                "m = {m}: {norm} against {faer}"
            );
        }
    }

    #[test]
    #[should_panic(expected = "one row per coefficient")]
    fn mismatched_rows_are_refused() {
        let mut out = [0.0; 3];
        condition_row(&[1.0; 3], &[1.0; 5], &[1.0, 2.0], 1.0, &mut out);
    }
}
