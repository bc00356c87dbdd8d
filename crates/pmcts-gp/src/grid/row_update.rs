//! The inner loop of [`SequentialConditioner`](crate::SequentialConditioner): a new row
//! `u_j = (Sigma(G, c_j) - U^T r) / pivot`, computed in one pass over the earlier rows, and the
//! sum of its squares (the candidate's gain) taken in the same pass.
//!
//! A block of grid points stays in registers while it runs down the `j` earlier rows, so that
//! the covariance column is read once, every earlier row once, and the result written once.
//! Every grid point gets the same operations in the same order as a column-major
//! matrix-vector product done one column at a time (`y <- fma(u_k, -r_k, y)` for `k = 0..j`,
//! fused multiply-adds, then `y * (1 / pivot)`), which is what faer's `matmul` does for this
//! shape: the rows are bit for bit the ones it gives, on every instruction set. The squares are
//! added in the order of faer's `squared_norm_l2` at the instruction set's width (see
//! [`condition_row_squared_norm`]), so the gain has its bits too.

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
    let new = [one_row(column, rows, coefficients, inverse, out)];
    let m = out.len();
    pulp::Arch::new().dispatch(Chunk {
        earlier: rows,
        coefficients,
        out,
        m,
        new: &new,
        leaves: None,
    });
}

/// [`condition_row`], returning the sum of the squares of the new row as well, with the bits
/// of faer's `squared_norm_l2` of it: the squares are summed while the row is still in
/// registers instead of in a second pass over it. `scratch`'s values on entry are not read.
///
/// faer sums a column in leaves of [`LEAF`] values (a pairwise recursion whose split points
/// are powers of two, so every leaf but the last starts at a multiple of [`LEAF`] and is full);
/// in a leaf, vector `i` of the instruction set's width goes into accumulator `i mod 4` by a
/// multiply-add of itself, the four accumulators are added as `(a0 + a1) + (a2 + a3)` and the
/// lanes by the instruction set's horizontal sum; the leaves' sums are then added back up the
/// recursion. A block of this kernel is 1, 2, 4 or 8 vectors, which divides a leaf on every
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
    scratch: &mut RowScratch,
) -> f64 {
    let new = [one_row(column, rows, coefficients, inverse, out)];
    let m = out.len();
    let mut norms = [0.0];
    condition_chunk(rows, out, m, &new, &mut norms, scratch);
    norms[0]
}

/// The scratch of the row updates that return squared norms; it only grows, and its values on
/// entry are never read.
#[derive(Clone, Debug, Default)]
pub(crate) struct RowScratch {
    /// The sums of squares of the new rows' leaves.
    leaves: Vec<f64>,
    /// The coefficients of a chunk's new rows on the earlier rows, interleaved: the `B` rows'
    /// coefficients on earlier row `k` at `k B..(k + 1) B`, so that a block's pass over the
    /// earlier rows reads them from one slice, without bounds checks.
    coefficients: Vec<f64>,
}

/// A new row of a batch ([`condition_rows_squared_norms`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NewRow<'a> {
    /// `Sigma(G, c)`, `m` values.
    pub(crate) column: &'a [f64],
    /// `r`: a coefficient per earlier row, the rows before the batch and then the batch's rows
    /// before this one.
    pub(crate) coefficients: &'a [f64],
    /// `1 / pivot`.
    pub(crate) inverse: f64,
}

/// The rows that a batch's candidates would get from [`condition_row_squared_norm`] one after
/// the other, bit for bit, and their squared norms (`norms`, one per row), with one pass over
/// the earlier rows per [`MAX_CHUNK`] new rows: `rows` holds `earlier` rows of `m` values and then room
/// for `new.len()` more, which are written. A row loaded once serves [`MAX_CHUNK`] new rows,
/// so the loads from the cache (the bound of the decision) fall by as much.
///
/// # Panics
/// When the lengths do not agree.
pub(crate) fn condition_rows_squared_norms(
    rows: &mut [f64],
    m: usize,
    earlier: usize,
    new: &[NewRow<'_>],
    norms: &mut [f64],
    scratch: &mut RowScratch,
) {
    assert_eq!(norms.len(), new.len(), "one norm per new row");
    assert!(
        rows.len() >= (earlier + new.len()) * m,
        "room for the new rows"
    );
    let mut done = 0;
    while done < new.len() {
        let size = (new.len() - done).min(MAX_CHUNK);
        let chunk = &new[done..done + size];
        let before = earlier + done;
        for row in chunk {
            assert_eq!(row.column.len(), m, "one column value per grid point");
        }
        for (t, row) in chunk.iter().enumerate() {
            assert_eq!(
                row.coefficients.len(),
                before + t,
                "one coefficient per earlier row"
            );
        }
        let (previous, rest) = rows.split_at_mut(before * m);
        condition_chunk(
            previous,
            &mut rest[..size * m],
            m,
            chunk,
            &mut norms[done..done + size],
            scratch,
        );
        done += size;
    }
}

/// One chunk of at most [`MAX_CHUNK`] new rows, with their squared norms.
fn condition_chunk(
    earlier: &[f64],
    out: &mut [f64],
    m: usize,
    new: &[NewRow<'_>],
    norms: &mut [f64],
    scratch: &mut RowScratch,
) {
    let RowScratch {
        leaves,
        coefficients,
    } = scratch;
    let n_leaves = m.div_ceil(LEAF);
    // Every leaf's sum is written by the kernel, so the scratch only grows, never refilled.
    let needed = new.len() * n_leaves;
    if leaves.len() < needed {
        leaves.resize(needed, 0.0);
    }
    let leaves = &mut leaves[..needed];
    let before = new.first().map_or(0, |row| row.coefficients.len());
    let coefficients = match new {
        [row] => row.coefficients,
        _ => {
            coefficients.clear();
            for k in 0..before {
                coefficients.extend(new.iter().map(|row| row.coefficients[k]));
            }
            &coefficients[..]
        }
    };
    pulp::Arch::new().dispatch(Chunk {
        earlier,
        coefficients,
        out,
        m,
        new,
        leaves: Some(&mut *leaves),
    });
    for (t, norm) in norms.iter_mut().enumerate() {
        *norm = if m == 0 {
            0.0
        } else {
            pairwise(&mut leaves[t * n_leaves..(t + 1) * n_leaves], m)
        };
    }
}

/// The one new row of [`condition_row`] and [`condition_row_squared_norm`], its lengths checked.
fn one_row<'a>(
    column: &'a [f64],
    rows: &[f64],
    coefficients: &'a [f64],
    inverse: f64,
    out: &[f64],
) -> NewRow<'a> {
    assert_eq!(column.len(), out.len(), "one output per grid point");
    assert_eq!(
        rows.len(),
        coefficients.len() * out.len(),
        "one row per coefficient"
    );
    NewRow {
        column,
        coefficients,
        inverse,
    }
}

/// The length at or below which faer sums a column in one pass (its `LINEAR_IMPL_THRESHOLD`).
pub(crate) const LEAF: usize = 128;

/// New rows computed in one pass over the earlier rows. Two keep their accumulators in
/// registers (see [`Chunk`]'s blocks); four, with 2 vectors a block, spilled them on AVX-512
/// and made the default decision 30% slower than one row at a time, where two made it 15-20%
/// faster (`docs/performance.md`).
pub(crate) const MAX_CHUNK: usize = 2;

/// The sum of `len` values from the sums of their leaves (`leaves`, overwritten), as faer's
/// pairwise recursion adds them: a range longer than a leaf splits at the power of two at or
/// above half its length, head plus tail. So the head is a power of two of leaves, added in
/// balanced pairs, and the tail splits again: the sum is `h_1 + (h_2 + (.. + last))`. Done
/// without recursion, since it runs once per candidate.
///
/// Each head is at most half the one before it (the tail left after a head of `2^p` values
/// is at most `2^p`, and it splits at most at half of that), so the heads' sizes in leaves are
/// distinct powers of two and are held as the bits of one integer, `heads`: the first leaf of
/// a head is the sum of the larger heads, the bits above its own, and the last leaf is
/// `heads` itself. No array of heads is built (a zeroed one cost a `memset` per candidate).
fn pairwise(leaves: &mut [f64], len: usize) -> f64 {
    let (mut heads, mut remaining) = (0usize, len);
    while remaining > LEAF {
        let split = remaining.div_ceil(2).next_power_of_two();
        debug_assert_eq!(heads & (split / LEAF), 0, "heads of distinct sizes");
        heads |= split / LEAF;
        remaining -= split;
    }
    let mut total = leaves[heads];
    // The heads from the last (the smallest) to the first.
    let mut larger = heads;
    while larger != 0 {
        let count = larger & larger.wrapping_neg();
        larger ^= count;
        let head = &mut leaves[larger..larger + count];
        let mut width = 1;
        while width < count {
            for i in (0..count).step_by(2 * width) {
                head[i] += head[i + width];
            }
            width *= 2;
        }
        total += head[0];
    }
    total
}

/// The arguments of a chunk's kernel, run once per instruction set by `pulp`: `new.len()` rows
/// into `out` (`m` values each) from the `earlier` rows; with `leaves`, the sums of squares of
/// new row `t`'s leaves are written at `leaves[t n_leaves..]`.
struct Chunk<'a> {
    earlier: &'a [f64],
    /// The new rows' coefficients on the `earlier` rows, interleaved as in [`RowScratch`].
    coefficients: &'a [f64],
    out: &'a mut [f64],
    m: usize,
    new: &'a [NewRow<'a>],
    leaves: Option<&'a mut [f64]>,
}

/// The running sums of squares of the last leaf of a row when it is not full (the full ones are
/// summed block by block in [`chunk`]): vector `i` of the leaf into accumulator `i mod 4`.
#[derive(Clone, Copy)]
struct Squares<S: Simd> {
    acc: [S::f64s; 4],
    /// Vectors added so far.
    added: usize,
}

impl<S: Simd> Squares<S> {
    #[inline(always)]
    fn new(simd: S) -> Self {
        Self {
            acc: [simd.splat_f64s(0.0); 4],
            added: 0,
        }
    }

    /// Adds the leaf's next vector. Its accumulator is picked by a `match`, not an index, so
    /// that the four stay in registers.
    #[inline(always)]
    fn add(&mut self, simd: S, vector: S::f64s) {
        let acc = match self.added % 4 {
            0 => &mut self.acc[0],
            1 => &mut self.acc[1],
            2 => &mut self.acc[2],
            _ => &mut self.acc[3],
        };
        *acc = simd.mul_add_e_f64s(vector, vector, *acc);
        self.added += 1;
    }
}

impl WithSimd for Chunk<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        // Vectors per block: 8 for one row; for two, 8 where there are 32 vector registers
        // (AVX-512: 16 accumulators and 8 loaded vectors) and 4 elsewhere (AVX2 has 16).
        match self.new.len() {
            0 => {}
            1 => chunk::<S, 1, 8>(simd, self),
            2 if size_of::<S::f64s>() >= 64 => chunk::<S, 2, 8>(simd, self),
            2 => chunk::<S, 2, 4>(simd, self),
            _ => unreachable!("a chunk has at most {MAX_CHUNK} new rows"),
        }
    }
}

/// `B` new rows, `V` vectors of grid points at a time: the accumulators of a block start at
/// the rows' columns, run down the earlier rows (each loaded once for the `B` rows), then down
/// the chunk's rows before theirs (still in registers), and are scaled, stored and squared.
/// Every grid point of row `t` gets its multiply-adds in the order of its coefficients.
///
/// Written without closures: a closure does not inherit the instruction set `pulp` compiles
/// this function for, and its vector operations would become calls.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // Index loops over the const sizes, as in `block`.
fn chunk<S: Simd, const B: usize, const V: usize>(simd: S, chunk: Chunk<'_>) {
    let Chunk {
        earlier,
        coefficients,
        out,
        m,
        new,
        mut leaves,
    } = chunk;
    if m == 0 {
        return;
    }
    let new: &[NewRow<'_>; B] = new.try_into().expect("B new rows");
    let kernel = Kernel::new(simd, earlier, coefficients, m, new);
    let lanes = kernel.lanes;
    let mut rows = out.chunks_exact_mut(m);
    let mut targets: [&mut [f64]; B] = core::array::from_fn(|_| rows.next().expect("B rows"));
    let n_vectors = m / lanes;
    let n_leaves = m.div_ceil(LEAF);
    // The full leaves first: a leaf's blocks have fixed places in it, so its slices need no
    // bounds checks and its squares no counters, and its sums are written when it ends.
    let full_leaves = n_vectors / (LEAF / lanes);
    let summing = leaves.is_some();
    for leaf in 0..full_leaves {
        let base = leaf * LEAF;
        let columns: [&[f64; LEAF]; B] =
            core::array::from_fn(|t| new[t].column[base..base + LEAF].try_into().expect("a leaf"));
        let mut outs: [&mut [f64; LEAF]; B] = targets
            .each_mut()
            .map(|row| (&mut row[base..base + LEAF]).try_into().expect("a leaf"));
        let mut sums = [[simd.splat_f64s(0.0); 4]; B];
        for block in 0..LEAF / (V * lanes) {
            let at = block * V * lanes;
            let done = kernel.block::<V>(
                base + at,
                0,
                core::array::from_fn(|t| &columns[t][at..at + V * lanes]),
                outs.each_mut().map(|row| &mut row[at..at + V * lanes]),
            );
            // A block starts at a multiple of `V` vectors of its leaf, and 4 divides `V`: its
            // vector `v` is the leaf's vector `i` with `i mod 4 = v mod 4`, whose accumulator
            // that is.
            const { assert!(V.is_multiple_of(4), "blocks of a multiple of 4 vectors") };
            if !summing {
                continue;
            }
            for t in 0..B {
                for (v, &vector) in done[t].iter().enumerate() {
                    sums[t][v % 4] = simd.mul_add_e_f64s(vector, vector, sums[t][v % 4]);
                }
            }
        }
        if let Some(leaves) = leaves.as_deref_mut() {
            for t in 0..B {
                leaves[t * n_leaves + leaf] = leaf_sum(simd, sums[t]);
            }
        }
    }
    // The last leaf, when it is not full (at most one per row), one vector at a time.
    kernel.last_leaf(full_leaves, &mut targets, leaves);
}

/// A leaf's sum from its four accumulators: `(a0 + a1) + (a2 + a3)`, then the instruction set's
/// horizontal sum, as faer adds them.
#[inline(always)]
fn leaf_sum<S: Simd>(simd: S, [a0, a1, a2, a3]: [S::f64s; 4]) -> f64 {
    simd.reduce_sum_f64s(simd.add_f64s(simd.add_f64s(a0, a1), simd.add_f64s(a2, a3)))
}

/// What every block of a chunk shares.
struct Kernel<'a, S: Simd, const B: usize> {
    simd: S,
    earlier: &'a [f64],
    /// The coefficients on the earlier rows, `B` per row ([`RowScratch`]).
    coefficients: &'a [f64],
    m: usize,
    new: &'a [NewRow<'a>; B],
    lanes: usize,
    inverses: [S::f64s; B],
    /// `within[t][s]`: the negated coefficient of new row `t` on the chunk's row `s < t`.
    within: [[S::f64s; B]; B],
}

impl<'a, S: Simd, const B: usize> Kernel<'a, S, B> {
    /// The kernel of `new` over the `earlier` rows, their lengths checked.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // Loops over the const size `B`, as in `block`.
    fn new(
        simd: S,
        earlier: &'a [f64],
        coefficients: &'a [f64],
        m: usize,
        new: &'a [NewRow<'a>; B],
    ) -> Self {
        let before = new[0].coefficients.len();
        assert_eq!(
            coefficients.len(),
            before * B,
            "B coefficients per earlier row"
        );
        assert_eq!(
            earlier.len(),
            before * m,
            "the earlier rows, `m` values each"
        );
        let mut kernel = Self {
            simd,
            earlier,
            coefficients,
            m,
            new,
            lanes: size_of::<S::f64s>() / size_of::<f64>(),
            inverses: [simd.splat_f64s(0.0); B],
            within: [[simd.splat_f64s(0.0); B]; B],
        };
        for t in 0..B {
            kernel.inverses[t] = simd.splat_f64s(new[t].inverse);
            for s in 0..t {
                kernel.within[t][s] = simd.splat_f64s(-new[t].coefficients[before + s]);
            }
        }
        kernel
    }

    /// The vector at `values[0..]`: a full load, or (`partial` > 0) the first `partial` values
    /// and zeros.
    #[inline(always)]
    fn load(&self, values: &[f64], partial: usize) -> S::f64s {
        if partial == 0 {
            S::as_simd_f64s(&values[..self.lanes]).0[0]
        } else {
            self.simd.partial_load_f64s(&values[..partial])
        }
    }

    /// The last leaf of every new row when it is not full (after `full_leaves` full ones; it has
    /// at most a leaf's vectors, the partial one included), one vector at a time, and (with
    /// `leaves`) the sums of its squares.
    #[inline(always)]
    fn last_leaf(
        &self,
        full_leaves: usize,
        targets: &mut [&mut [f64]; B],
        leaves: Option<&mut [f64]>,
    ) {
        let (simd, lanes, m) = (self.simd, self.lanes, self.m);
        let summing = leaves.is_some();
        let mut squares = [Squares::new(simd); B];
        let n_vectors = m / lanes;
        for vector in full_leaves * (LEAF / lanes)..n_vectors {
            // A partial vector of `lanes` values pads nothing: the same bits as a full one.
            self.single(vector, lanes, targets, &mut squares, summing);
        }
        let tail = m % lanes;
        if tail > 0 {
            self.single(n_vectors, tail, targets, &mut squares, summing);
        }
        if let Some(leaves) = leaves {
            let n_leaves = m.div_ceil(LEAF);
            for (t, square) in squares.iter().enumerate() {
                if square.added > 0 {
                    leaves[t * n_leaves + full_leaves] = leaf_sum(simd, square.acc);
                }
            }
        }
    }

    /// [`block`](Self::block) of the one vector `vector` (`partial` values of it), its squares
    /// added to the rows' running sums when `summing`.
    #[inline(always)]
    fn single(
        &self,
        vector: usize,
        partial: usize,
        targets: &mut [&mut [f64]; B],
        squares: &mut [Squares<S>; B],
        summing: bool,
    ) {
        let start = vector * self.lanes;
        let done = self.block::<1>(
            start,
            partial,
            core::array::from_fn(|t| &self.new[t].column[start..start + partial]),
            targets
                .each_mut()
                .map(|row| &mut row[start..start + partial]),
        );
        if summing {
            for t in 0..B {
                squares[t].add(self.simd, done[t][0]);
            }
        }
    }

    /// The block of `W` vectors of grid points at value `start` of every new row (`W = 1` and
    /// `partial` values when `partial > 0`), from the rows' columns and into their targets,
    /// each from the block's first value: returns the values stored (a partial vector with
    /// zeros past its end, as faer reads a column's tail), for their squares.
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // Loops over the const sizes `B` and `W`, unrolled.
    fn block<const W: usize>(
        &self,
        start: usize,
        partial: usize,
        columns: [&[f64]; B],
        targets: [&mut [f64]; B],
    ) -> [[S::f64s; W]; B] {
        let simd = self.simd;
        let (m, lanes) = (self.m, self.lanes);
        let mut acc = [[simd.splat_f64s(0.0); W]; B];
        for (t, column) in columns.into_iter().enumerate() {
            if partial == 0 {
                // One slice for the block's vectors: one bounds check, not one per vector.
                acc[t].copy_from_slice(S::as_simd_f64s(&column[..W * lanes]).0);
            } else {
                acc[t][0] = self.load(column, partial);
            }
        }
        // Both iterators index by one counter (no `take`, which would stop that).
        let earlier = self.earlier.chunks_exact(m);
        for (row, coefficients) in earlier.zip(self.coefficients.chunks_exact(B)) {
            let mut values = [simd.splat_f64s(0.0); W];
            if partial == 0 {
                values.copy_from_slice(S::as_simd_f64s(&row[start..start + W * lanes]).0);
            } else {
                values[0] = self.load(&row[start..], partial);
            }
            for t in 0..B {
                let negated = simd.splat_f64s(-coefficients[t]);
                for v in 0..W {
                    acc[t][v] = simd.mul_add_f64s(values[v], negated, acc[t][v]);
                }
            }
        }
        let mut done = [[simd.splat_f64s(0.0); W]; B];
        for (t, target) in targets.into_iter().enumerate() {
            for s in 0..t {
                for v in 0..W {
                    acc[t][v] = simd.mul_add_f64s(done[s][v], self.within[t][s], acc[t][v]);
                }
            }
            for v in 0..W {
                done[t][v] = simd.mul_f64s(acc[t][v], self.inverses[t]);
            }
            if partial == 0 {
                S::as_mut_simd_f64s(&mut target[..W * lanes])
                    .0
                    .copy_from_slice(&done[t]);
            } else {
                simd.partial_store_f64s(&mut target[..partial], done[t][0]);
                // Read back as faer reads a column's tail: the lanes past the end are zero.
                done[t][0] = simd.partial_load_f64s(&target[..partial]);
            }
        }
        done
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
            let mut scratch = RowScratch::default();
            let norm = condition_row_squared_norm(
                &column, &rows, &coefficients, inverse, &mut out, &mut scratch,
            );
            condition_row(&column, &rows, &coefficients, inverse, &mut expected);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&out), bits(&expected));
            let faer = faer::ColRef::from_slice(&expected).squared_norm_l2();
            prop_assert_eq!(norm.to_bits(), faer.to_bits(), "{} against {}", norm, faer);
        }
    }

    proptest! {
        /// A batch's rows and norms against the same rows added one at a time, for batches
        /// of one to nine rows (chunks of two, and one left over) after up to five earlier rows.
        #[test]
        fn batches_are_bit_for_bit_rows_added_one_at_a_time(
            m in 1usize..300,
            earlier in 0usize..6,
            size in 1usize..10,
            seed in 0u64..1000,
        ) {
            let total = earlier + size;
            let mut sequential = values(earlier * m, seed);
            sequential.resize(total * m, f64::NAN);
            let columns = values(size * m, seed + 1);
            let coefficients: Vec<Vec<f64>> = (0..size)
                .map(|t| values(earlier + t, seed + 2 + t as u64))
                .collect();
            let inverses: Vec<f64> =
                (0..size).map(|t| 1.0 / (0.5 + values(1, seed + 20 + t as u64)[0].abs())).collect();
            let mut batch = sequential.clone();
            let mut scratch = RowScratch::default();
            let mut expected_norms = Vec::new();
            for t in 0..size {
                let j = earlier + t;
                let (previous, rest) = sequential.split_at_mut(j * m);
                expected_norms.push(condition_row_squared_norm(
                    &columns[t * m..(t + 1) * m],
                    previous,
                    &coefficients[t],
                    inverses[t],
                    &mut rest[..m],
                    &mut scratch,
                ));
            }
            let new: Vec<NewRow<'_>> = (0..size)
                .map(|t| NewRow {
                    column: &columns[t * m..(t + 1) * m],
                    coefficients: &coefficients[t],
                    inverse: inverses[t],
                })
                .collect();
            let mut norms = alloc::vec![f64::NAN; size];
            condition_rows_squared_norms(&mut batch, m, earlier, &new, &mut norms, &mut scratch);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&batch), bits(&sequential));
            prop_assert_eq!(bits(&norms), bits(&expected_norms));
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
            let mut scratch = RowScratch::default();
            let norm = condition_row_squared_norm(
                &column,
                &rows,
                &coefficients,
                0.61,
                &mut out,
                &mut scratch,
            );
            let faer = faer::ColRef::from_slice(&out).squared_norm_l2();
            assert_eq!(
                norm.to_bits(),
                faer.to_bits(),
                "m = {m}: {norm} against {faer}"
            );
        }
    }

    /// faer's `squared_norm_l2` of `values` as if its vectors were `lanes` wide, written out
    /// in scalars: per leaf, vector `i` into accumulator `i mod 4` by multiply-adds lane by
    /// lane, `(a0 + a1) + (a2 + a3)`, then the lanes as x86's horizontal sums add them
    /// (halves first: `(l0 + l2) + (l1 + l3)` for 4 lanes, and the 256-bit halves before that
    /// for 8), then the leaves up faer's recursion.
    fn emulated(values: &[f64], lanes: usize) -> f64 {
        fn lanes_sum(lanes: &[f64]) -> f64 {
            match lanes.len() {
                1 => lanes[0],
                2 => lanes[0] + lanes[1],
                n => {
                    let half: Vec<f64> = (0..n / 2).map(|k| lanes[k] + lanes[k + n / 2]).collect();
                    lanes_sum(&half)
                }
            }
        }
        fn recurse(values: &[f64], lanes: usize) -> f64 {
            if values.len() > LEAF {
                let split = values.len().div_ceil(2).next_power_of_two();
                return recurse(&values[..split], lanes) + recurse(&values[split..], lanes);
            }
            let mut acc = alloc::vec![0.0; 4 * lanes];
            for (i, vector) in values.chunks(lanes).enumerate() {
                for (lane, &x) in vector.iter().enumerate() {
                    let a = &mut acc[(i % 4) * lanes + lane];
                    // pulp's scalar fallback multiplies and adds apart; its vectors fuse.
                    *a = if lanes == 1 {
                        x * x + *a
                    } else {
                        x.mul_add(x, *a)
                    };
                }
            }
            let sum: Vec<f64> = (0..lanes)
                .map(|l| (acc[l] + acc[lanes + l]) + (acc[2 * lanes + l] + acc[3 * lanes + l]))
                .collect();
            lanes_sum(&sum)
        }
        if values.is_empty() {
            0.0
        } else {
            recurse(values, lanes)
        }
    }

    /// The kernel on each x86 instruction set this machine has (not only the one `pulp` picks),
    /// against the emulation of faer's order at that width; and the emulation against faer
    /// itself at the width faer picks. So a machine with AVX-512 checks the AVX2 path too.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn squared_norms_keep_faers_order_on_every_x86_instruction_set() {
        let best = if pulp::x86::V4::try_new().is_some() {
            8
        } else {
            4
        };
        for m in [1, 5, 8, 37, 128, 130, 900, 1025, 4099] {
            let (column, rows, coefficients) = (values(m, 11), values(2 * m, 12), values(2, 13));
            let mut out = alloc::vec![f64::NAN; m];
            condition_row(&column, &rows, &coefficients, 0.83, &mut out);
            if pulp::x86::V3::try_new().is_some() {
                let faer = faer::ColRef::from_slice(&out).squared_norm_l2();
                assert_eq!(emulated(&out, best).to_bits(), faer.to_bits(), "m = {m}");
            }
            let check = |simd_lanes: usize, norm: Option<f64>| {
                if let Some(norm) = norm {
                    assert_eq!(
                        norm.to_bits(),
                        emulated(&out, simd_lanes).to_bits(),
                        "m = {m}"
                    );
                }
            };
            let kernel = |arch: &dyn Fn(Chunk<'_>)| {
                let mut row = alloc::vec![f64::NAN; m];
                let mut leaves = alloc::vec![0.0; m.div_ceil(LEAF)];
                let new = [NewRow {
                    column: &column,
                    coefficients: &coefficients,
                    inverse: 0.83,
                }];
                arch(Chunk {
                    earlier: &rows,
                    coefficients: &coefficients,
                    out: &mut row,
                    m,
                    new: &new,
                    leaves: Some(&mut leaves),
                });
                assert!(
                    row.iter()
                        .zip(&out)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
                pairwise(&mut leaves, m)
            };
            check(
                4,
                pulp::x86::V3::try_new().map(|simd| kernel(&|op| Simd::vectorize(simd, op))),
            );
            check(
                8,
                pulp::x86::V4::try_new().map(|simd| kernel(&|op| Simd::vectorize(simd, op))),
            );
            check(
                1,
                Some(kernel(&|op| Simd::vectorize(pulp::Scalar::new(), op))),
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
