//! Dense linear-algebra helpers on top of faer: a growable lower-triangular Cholesky factor,
//! factorisation with escalating jitter, and triangular solves on plain slices.

use alloc::vec;
use alloc::vec::Vec;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{
    LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::ReborrowMut;
use faer::{MatMut, MatRef, Par};

mod columns;
mod products;
mod rank_one;

/// The states of a fixed xorshift sequence from `seed`, each with its value in `[0, 1)`, for
/// the tests of the linear algebra and of the kernels built on it.
#[cfg(test)]
pub(crate) fn test_states(seed: u64) -> impl Iterator<Item = (u64, f64)> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    core::iter::from_fn(move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        Some((state, (state >> 11) as f64 / (1u64 << 53) as f64))
    })
}

/// A fixed pseudo-random sequence in `[-0.5, 0.5)` ([`test_states`]), for the linear algebra's
/// tests.
#[cfg(test)]
pub(crate) fn test_values(len: usize, seed: u64) -> Vec<f64> {
    test_states(seed)
        .take(len)
        .map(|(_, unit)| unit - 0.5)
        .collect()
}

pub(crate) use columns::{solve_lower_by_columns, solve_lower_transpose_by_columns};
pub(crate) use products::{subtract_outer_products, transpose_products};
pub(crate) use rank_one::update_and_solve;

/// Cholesky factorisation of the lower triangle of `matrix` in place; on failure returns the
/// index of the first non-positive pivot. The strict upper triangle is set to zero.
pub(crate) fn cholesky_lower_in_place(mut matrix: MatMut<'_, f64>, par: Par) -> Result<(), usize> {
    let n = matrix.nrows();
    let mut buffer = MemBuffer::new(cholesky_in_place_scratch::<f64>(n, par, Default::default()));
    let result = cholesky_in_place(
        matrix.rb_mut(),
        LltRegularization::default(),
        par,
        MemStack::new(&mut buffer),
        Default::default(),
    );
    match result {
        Ok(_) => {
            for j in 1..n {
                matrix.rb_mut().col_mut(j).subrows_mut(0, j).fill(0.0);
            }
            Ok(())
        }
        Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
            Err(index)
        }
    }
}

/// Solves `L x = b` in place for a vector `b`.
pub(crate) fn solve_lower_vector(lower: MatRef<'_, f64>, rhs: &mut [f64], par: Par) {
    let n = rhs.len();
    solve_lower_triangular_in_place(lower, MatMut::from_column_major_slice_mut(rhs, n, 1), par);
}

/// Solves `L^T x = b` in place for a vector `b`.
pub(crate) fn solve_lower_transpose_vector(lower: MatRef<'_, f64>, rhs: &mut [f64], par: Par) {
    let n = rhs.len();
    solve_upper_triangular_in_place(
        lower.transpose(),
        MatMut::from_column_major_slice_mut(rhs, n, 1),
        par,
    );
}

/// A lower-triangular `n x n` factor stored column-major with a column stride (`capacity`)
/// larger than `n`, so that rows and columns can be appended without moving the existing
/// entries. The strict upper triangle is kept at zero.
#[derive(Clone, Debug, Default)]
pub(crate) struct GrowableLower {
    data: Vec<f64>,
    capacity: usize,
    n: usize,
}

impl GrowableLower {
    /// An empty factor with room for `capacity` rows and columns.
    pub(crate) fn with_capacity(capacity: usize) -> Self {
        GrowableLower {
            data: vec![0.0; capacity * capacity],
            capacity,
            n: 0,
        }
    }

    /// Makes room for an order of `n_total` without moving entries again before it is reached.
    /// Grows by at least one eighth, so that adding samples one at a time copies the factor
    /// only every `n / 8` additions.
    pub(crate) fn reserve(&mut self, n_total: usize) {
        if n_total <= self.capacity {
            return;
        }
        let new_capacity = n_total.max(self.capacity + self.capacity / 8 + 16);
        let mut data = vec![0.0; new_capacity * new_capacity];
        for j in 0..self.n {
            data[j * new_capacity..j * new_capacity + self.n]
                .copy_from_slice(&self.data[j * self.capacity..j * self.capacity + self.n]);
        }
        self.data = data;
        self.capacity = new_capacity;
    }

    /// Sets the order to `n`, growing the storage if needed. Entries are left as they are: a
    /// full factorisation rewrites the lower triangle and zeroes the strict upper one.
    pub(crate) fn reset(&mut self, n: usize) {
        self.reserve(n);
        self.n = n;
    }

    /// Sets the order to `n` (within capacity) without touching entries.
    pub(crate) fn set_order(&mut self, n: usize) {
        debug_assert!(n <= self.capacity);
        self.n = n;
    }

    /// Cuts the order back to `n` (at most the current one), zeroing the rows and columns
    /// past it: the factor of the first `n` samples again, as before the others were added.
    pub(crate) fn truncate(&mut self, n: usize) {
        debug_assert!(n <= self.n);
        let stride = self.capacity;
        for j in 0..self.n {
            let from = if j < n { n } else { 0 };
            self.data[j * stride + from..j * stride + self.n].fill(0.0);
        }
        self.n = n;
    }

    /// The raw column-major storage and its column stride.
    pub(crate) fn raw_mut(&mut self) -> (&mut [f64], usize) {
        (&mut self.data, self.capacity)
    }

    /// The factor as a faer view.
    pub(crate) fn view(&self) -> MatRef<'_, f64> {
        self.block(0, 0, self.n, self.n)
    }

    /// A block of the storage (may extend past the current order, within capacity).
    pub(crate) fn block(
        &self,
        row: usize,
        col: usize,
        nrows: usize,
        ncols: usize,
    ) -> MatRef<'_, f64> {
        let start = row + col * self.capacity;
        let end = if ncols == 0 {
            start
        } else {
            start + (ncols - 1) * self.capacity + nrows
        };
        MatRef::from_column_major_slice_with_stride(
            &self.data[start..end.max(start)],
            nrows,
            ncols,
            self.capacity,
        )
    }

    /// A mutable block of the storage (may extend past the current order, within capacity).
    pub(crate) fn block_mut(
        &mut self,
        row: usize,
        col: usize,
        nrows: usize,
        ncols: usize,
    ) -> MatMut<'_, f64> {
        let start = row + col * self.capacity;
        let end = if ncols == 0 {
            start
        } else {
            start + (ncols - 1) * self.capacity + nrows
        };
        MatMut::from_column_major_slice_with_stride_mut(
            &mut self.data[start..end.max(start)],
            nrows,
            ncols,
            self.capacity,
        )
    }

    /// Entry `(i, j)`.
    #[inline]
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.capacity]
    }

    /// Drops the first `count` rows and columns: the trailing factor `L22` becomes the
    /// Cholesky factor of `L21 L21^T + L22 L22^T` (a rank-`count` update, done by faer), and
    /// is moved to the top-left corner. Returns `Err` if the update lost positive definiteness.
    pub(crate) fn remove_leading(&mut self, count: usize) -> Result<(), ()> {
        let n = self.n;
        debug_assert!(count <= n);
        let rest = n - count;
        if rest > 0 && count > 0 {
            let mut update = faer::Mat::<f64>::zeros(rest, count);
            update.copy_from(self.block(count, 0, rest, count));
            let mut weights = vec![1.0; count];
            let trailing = self.block_mut(count, count, rest, rest);
            faer::linalg::cholesky::llt::update::rank_r_update_clobber(
                trailing,
                update.as_mut(),
                faer::diag::DiagMut::from_slice_mut(&mut weights),
            )
            .map_err(|_| ())?;
        }
        let cap = self.capacity;
        for j in 0..rest {
            let source = (count + j) * cap + count;
            self.data.copy_within(source..source + rest, j * cap);
            // Keep the strict upper triangle, and everything past the new order, at zero.
            self.data[j * cap..j * cap + j].fill(0.0);
            self.data[j * cap + rest..j * cap + n].fill(0.0);
        }
        for j in rest..n {
            self.data[j * cap..j * cap + n].fill(0.0);
        }
        self.n = rest;
        Ok(())
    }
}
