//! The sparse back end of [`GridPosterior`]: the VFE posterior of a [`SparseGp`] over the
//! grid, conditioned on new samples through the `M` inducing variables (the streaming DTC
//! update), so that a sample costs `O(M^2 + M m + m^2)` however many came before.
//!
//! Notation: `L_uu` is the sparse GP's Cholesky factor of `K(Z, Z) + jitter I`, `v = L_uu^-1 u`
//! the whitened inducing variables (prior `N(0, I)`), `a_x = L_uu^-1 k(Z, x)`,
//! `A_G = L_uu^-1 K(Z, G)` (`M x m`, so `C = K(G, Z) L_uu^-T = A_G^T`) and `B` the posterior
//! precision of `v`, `I + sum_i a_i a_i^T / noise_i`, with Cholesky factor `L_B`.
//!
//! **An update** by `k` samples (one, or a decision's batch: [`GridPosterior::
//! observe_points_with_noise`]) streams four large matrices: `L_uu`'s triangle for the `a_i`
//! (one forward solve of all `k`), `L_B`'s for the factor updates (in place, then a backward
//! solve, once per sample: each update needs the factor the one before left), `A_G` for the
//! cross-covariances `A_G^T t_i` (all `k` in one pass) and the `m x m` covariance for the
//! downdates (all `k` in one pass). Between them, in sample order, run each sample's scalars
//! and its `O(M + m)` mean updates (Sherman-Morrison with `t_i = B_{i-1}^-1 a_i`), which read
//! none of the large matrices but `A_G`'s results. The shared passes are `linalg`'s own
//! kernels (`linalg/columns`, `linalg/products`), which give every column of a `k`-column
//! product the bits of a one-column product, so `k` samples together give the posterior of
//! `k` one-sample updates bit for bit: a batch may be replayed one sample at a time (a resumed
//! mission does).

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as triangular_matmul, BlockStructure};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::error::{GpError, Hyperparameter};
use crate::grid::offset::SampleMeanOffset;
use crate::grid::{Conditioning, GridFrame, GridPosterior, PreparedSample};
use crate::linalg::{
    solve_lower_by_columns, solve_lower_transpose_by_columns, solve_lower_transpose_vector,
    solve_lower_vector, subtract_outer_products, transpose_products, update_and_solve,
};
use crate::math;
use crate::sparse::SparseGp;

/// The largest `(1 + |a|^2 + |a|^2 / noise) M max_i B_ii` an update accepts: every value the
/// update and its solves produce is below the square root of that, times a small constant
/// (see [`InducingConditioning::check_updates`]), so far below `f64::MAX`.
const MAGNITUDE_LIMIT: f64 = 1e300;

/// The state of the sparse back end (see the module docs for the notation).
#[derive(Clone, Debug)]
pub(super) struct InducingConditioning {
    /// Number of inducing points `M`.
    pub(super) n_inducing: usize,
    /// The inducing points `Z` in the kernel's scaled coordinates (structure of arrays).
    pub(super) scaled_inducing: Vec<f64>,
    /// `L_uu`, the sparse GP's factor of `K(Z, Z) + jitter I`.
    pub(super) kuu_factor: Mat<f64>,
    /// `L_B`, the Cholesky factor of the precision `B` of `v`, updated in place by each
    /// observation (only its lower triangle is read or written).
    pub(super) b_factor: Mat<f64>,
    /// An upper bound on the largest diagonal entry of `B` (the squared row norms of `L_B`),
    /// for the overflow check of [`InducingConditioning::check_updates`].
    b_diagonal_bound: f64,
    /// `A_G = L_uu^-1 K(Z, G)`, `M x m` column-major: column `g` is `a_g`.
    grid_whitened: Vec<f64>,
    /// `E[v]`, the posterior mean of the whitened inducing variables.
    pub(super) whitened_mean: Vec<f64>,
    /// Scratch of the factor update (`M` values).
    residual: Vec<f64>,
    /// Samples absorbed: the sparse GP's plus the observations since.
    pub(super) n_samples: usize,
}

impl InducingConditioning {
    /// `a_g` of grid point `g` (`M` values).
    pub(super) fn grid_column(&self, g: usize) -> &[f64] {
        &self.grid_whitened[g * self.n_inducing..(g + 1) * self.n_inducing]
    }

    /// `A_G^T` as an `m x M` view.
    fn grid_whitened_transpose(&self, m: usize) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.grid_whitened, self.n_inducing, m).transpose()
    }

    /// Checks everything that could make the updates by the `k` samples whose `a_i` are the
    /// columns of `whitened` (`M x k`, column-major) fail or overflow, each against the bound
    /// on `B`'s diagonal that the ones before it leave, so that
    /// [`InducingConditioning::absorb_factor`] can change the factor in place (`O(k M)`).
    ///
    /// Refused: a noise variance that is not positive; a non-finite `a`; and magnitudes
    /// that could overflow (`(1 + |a|^2 + |x|^2) M max_i B_ii` above [`MAGNITUDE_LIMIT`], `x =
    /// a / sqrt(noise)`), as [`GpError::NotPositiveDefinite`] naming the sample's place
    /// (`n_conditioning` is the first one's). Past these checks the update cannot fail: `B >=
    /// I`, so `q = a^T B^-1 a <= |a|^2` and `noise + q` is positive and finite (what
    /// [`GridPosterior::absorb`] checks); every pivot of `L_B` is positive and the in-place
    /// pass only multiplies them by `gamma_j >= 1` (`linalg::rank_one`); and every value it
    /// and the solves form is bounded by about `sqrt((1 + |a|^2 + |x|^2) M max B_ii)` (`|s|
    /// <= |a|`, `|p| <= |x|`, `|L_ij| <= sqrt(B_ii)`, `|beta_j| <= 1`, `|B^-1 a| <= |a|`).
    fn check_updates(
        &self,
        whitened: &[f64],
        noise_variance: f64,
        n_conditioning: usize,
    ) -> Result<(), GpError> {
        if noise_variance.is_nan() || noise_variance <= 0.0 {
            return Err(GpError::InvalidHyperparameter {
                which: Hyperparameter::NoiseVariance,
                value: noise_variance,
            });
        }
        let mut b_diagonal_bound = self.b_diagonal_bound;
        for (i, a) in whitened.chunks_exact(self.n_inducing).enumerate() {
            let a_squared = math::dot(a, a);
            let magnitude = (1.0 + a_squared + a_squared / noise_variance)
                * b_diagonal_bound
                * self.n_inducing as f64;
            // Also false for NaN, so a non-finite `a` is refused here.
            let representable = magnitude <= MAGNITUDE_LIMIT;
            if !representable {
                return Err(GpError::NotPositiveDefinite {
                    pivot: n_conditioning + i,
                });
            }
            b_diagonal_bound = grown_bound(b_diagonal_bound, a, noise_variance);
        }
        Ok(())
    }

    /// Absorbs the sample with `a = whitened` into the factor, which
    /// [`InducingConditioning::check_updates`] has checked: makes `L_B` the factor `L_B'` of
    /// `B' = B + a a^T / noise` in place, fused with the forward solve, and solves `t = B^-1 a
    /// = (1 + q / noise) B'^-1 a` into `direction` by one backward solve against `L_B'`.
    /// Returns `var(a^T v) = q` (GP units). `O(M^2)`: `L_B`'s lower triangle read twice and
    /// written once.
    fn absorb_factor(
        &mut self,
        whitened: &[f64],
        noise_variance: f64,
        direction: &mut [f64],
    ) -> f64 {
        let scale = 1.0 / math::sqrt(noise_variance);
        let variance = update_and_solve(
            self.b_factor.as_mut(),
            whitened,
            scale,
            direction,
            &mut self.residual,
        );
        solve_lower_transpose_by_columns(self.b_factor.as_ref(), direction);
        let inflation = 1.0 + variance / noise_variance;
        for t in direction.iter_mut() {
            *t *= inflation;
        }
        self.b_diagonal_bound = grown_bound(self.b_diagonal_bound, whitened, noise_variance);
        variance
    }

    /// After [`InducingConditioning::absorb_factor`] and the sample's scalars: moves `E[v]`
    /// by Sherman-Morrison, `E'[v] = E[v] + t (y~ - a^T E[v]) / (noise + q)`, given that
    /// weight (`weight`) and the sample's `t = B^-1 a` (`direction`). `O(M)`.
    pub(super) fn commit_update(&mut self, weight: f64, direction: &[f64]) {
        for (mean, &t) in self.whitened_mean.iter_mut().zip(direction) {
            *mean += t * weight;
        }
        self.n_samples += 1;
    }

    /// Raises the offset of the targets by `shift`: `y~ -> y~ - shift` for every sample
    /// absorbed, given the unit targets' `E_1[v]` (`unit_mean`): `E[v] -= shift E_1[v]`.
    /// `O(M)`.
    pub(super) fn shift_targets(&mut self, shift: f64, unit_mean: &[f64]) {
        for (mean, &unit) in self.whitened_mean.iter_mut().zip(unit_mean) {
            *mean -= shift * unit;
        }
    }
}

/// The bound on `B`'s largest diagonal entry after the sample with `a = whitened`: `B_ii`
/// grows by `a_i^2 / noise`.
fn grown_bound(b_diagonal_bound: f64, whitened: &[f64], noise_variance: f64) -> f64 {
    let largest = whitened
        .iter()
        .fold(0.0f64, |largest, a| largest.max(a * a));
    b_diagonal_bound + largest / noise_variance
}

impl GridPosterior {
    /// The VFE posterior of the sparse GP `gp` over the grid points `grid` (row-major,
    /// `m * gp.dim()` values).
    ///
    /// With `A = L_uu^-1 K(Z, X)` and `C = K(G, Z) L_uu^-T`, the whitened inducing variables
    /// have the posterior precision `B = I + A A^T / noise` and mean `B^-1 A y~ / noise`; the
    /// grid gets the mean `C B^-1 A y~ / noise` and the covariance
    /// `K(G, G) - C C^T + C B^-1 C^T` (latent), which are [`SparseGp::predict`]'s at the grid
    /// points. Built from the sparse GP's stored factors in `O(m M^2 + m^2 M)` (nothing is
    /// recomputed over its `n` samples); afterwards each observation costs
    /// `O(M^2 + M m + m^2)`, independent of the number of samples.
    ///
    /// Conventions, as for [`GridPosterior::new`]: means and variances are reported in
    /// target units with the sparse GP's output standardisation as it is now (observations
    /// are standardised with it, not with a recomputed one), and a sample-mean prior mean
    /// without standardisation follows the observations; observations use the sparse
    /// GP's noise variance (its jitter is on `K(Z, Z)`, inside `L_uu`, not on the noise), and
    /// an explicit noise variance must be positive. The [crate docs](crate) have an example.
    pub fn from_sparse(gp: &SparseGp, grid: &[f64]) -> Result<GridPosterior, GpError> {
        let frame = GridFrame::new(gp.kernel(), gp.dim(), gp.par(), grid)?;
        let (m, n_inducing, par) = (frame.m, gp.n_inducing(), frame.par);
        let scaled_inducing = frame.kernel.scaled_columns(gp.inducing_points(), frame.dim);
        // K(Z, G); the latent mean K(G, Z) L_uu^-T E[v], as SparseGp::predict computes it.
        let mut grid_whitened = vec![0.0; n_inducing * m];
        frame.kernel.fill_matrix_scaled(
            &scaled_inducing,
            n_inducing,
            &frame.scaled_grid,
            m,
            frame.dim,
            &mut grid_whitened,
            n_inducing,
            false,
        );
        let mean: Vec<f64> = grid_whitened
            .chunks_exact(n_inducing)
            .map(|column| math::dot(column, gp.mean_weights()))
            .collect();
        let kuu_factor = gp.kuu_factor().to_owned();
        let b_factor = gp.b_factor().to_owned();
        let restored = whiten_grid(
            &mut grid_whitened,
            kuu_factor.as_ref(),
            b_factor.as_ref(),
            m,
            par,
        );
        // Sigma = K(G, G) - C C^T + C B^-1 C^T.
        let mut covariance = frame.prior_covariance();
        add_inducing_terms(
            &mut covariance,
            m,
            n_inducing,
            &grid_whitened,
            &restored,
            par,
        );
        let whitened_mean = inducing_mean(gp, b_factor.as_ref(), par);
        let b_diagonal_bound = largest_squared_row(b_factor.as_ref());
        let sample_mean = SampleMeanOffset::sparse(
            gp,
            kuu_factor.as_ref(),
            b_factor.as_ref(),
            &grid_whitened,
            m,
            par,
        );
        let conditioning = Conditioning::Sparse(InducingConditioning {
            n_inducing,
            scaled_inducing,
            kuu_factor,
            b_factor,
            b_diagonal_bound,
            grid_whitened,
            whitened_mean,
            residual: vec![0.0; n_inducing],
            n_samples: gp.n_samples(),
        });
        Ok(GridPosterior::assemble(
            frame,
            gp.noise_variance(),
            covariance,
            mean,
            gp.output_transform(),
            sample_mean,
            conditioning,
        ))
    }

    /// `a_i = L_uu^-1 k(Z, x_i)` of the `k` points `x` (row-major) into the columns of `out`
    /// (`M x k`, column-major): their kernel columns, then one forward solve of all `k`
    /// against `L_uu` in one pass over its triangle, each column with the bits it would have
    /// alone (so one point, as [`GridPosterior::posterior_at`] whitens it, gets the bits of an
    /// observation's). `O(k M^2)` operations, `O(M^2)` bytes of `L_uu`.
    pub(super) fn whiten_points(&self, sparse: &InducingConditioning, x: &[f64], out: &mut [f64]) {
        let scaled_x = self.kernel.scaled_columns(x, self.dim);
        self.kernel.fill_matrix_scaled(
            &sparse.scaled_inducing,
            sparse.n_inducing,
            &scaled_x,
            x.len() / self.dim,
            self.dim,
            out,
            sparse.n_inducing,
            false,
        );
        solve_lower_by_columns(sparse.kuu_factor.as_ref(), out);
    }

    /// Observes `values[i]` (target units) at point `i` of `x`, whose `a_i = L_uu^-1 k(Z,
    /// x_i)` is column `i` of `whitened` (`M x k`), with noise variance `noise_variance` (GP
    /// units, positive), as `k` one-sample updates in order would, bit for bit:
    /// [`InducingConditioning::check_updates`] for all of them (on error nothing changes, and
    /// nothing after it can fail); the `k` factor updates, in order, keeping each sample's `t_i
    /// = B_{i-1}^-1 a_i` and `q_i`; the cross-covariances `A_G^T [t_1 .. t_k]` in one pass over
    /// `A_G`; each sample's scalars and `O(M + m)` mean updates ([`GridPosterior::absorb`]),
    /// in order; and the downdates of the covariance by all `k` in one pass. `O(k M^2 + k M m +
    /// k m^2)` operations, `O(k M^2 + M^2 + M m + m^2)` bytes.
    pub(super) fn observe_inducing(
        &mut self,
        x: &[f64],
        whitened: &[f64],
        values: &[f64],
        noise_variance: f64,
    ) -> Result<(), GpError> {
        let (n, m, dim) = (self.n_conditioning(), self.m, self.dim);
        let Conditioning::Sparse(sparse) = &mut self.conditioning else {
            unreachable!("the exact back end has no inducing points");
        };
        sparse.check_updates(whitened, noise_variance, n)?;
        let n_inducing = sparse.n_inducing;
        let mut directions = vec![0.0; whitened.len()];
        let variances: Vec<f64> = whitened
            .chunks_exact(n_inducing)
            .zip(directions.chunks_exact_mut(n_inducing))
            .map(|(a, direction)| sparse.absorb_factor(a, noise_variance, direction))
            .collect();
        let mut cross_columns = vec![0.0; m * values.len()];
        transpose_products(
            &sparse.grid_whitened,
            n_inducing,
            &directions,
            &mut cross_columns,
        );
        for (i, cross_column) in cross_columns.chunks_exact_mut(m).enumerate() {
            let sample = PreparedSample {
                x: &x[i * dim..(i + 1) * dim],
                row: &whitened[i * n_inducing..(i + 1) * n_inducing],
                variance: variances[i],
                direction: Some(&directions[i * n_inducing..(i + 1) * n_inducing]),
                value: values[i],
                noise_variance,
            };
            self.absorb(sample, cross_column)?;
        }
        subtract_outer_products(&mut self.covariance, &cross_columns, m);
        Ok(())
    }

    /// [`GridPosterior::posterior_at`] of the sparse back end: `row = [a_x, L_B^-1 a_x]`,
    /// `Sigma(G, x) = k(G, x) - C a_x + C B^-1 a_x`, and returns the variance
    /// `k(x, x) - a_x^T a_x + a_x^T B^-1 a_x`. `O(M^2 + M m)`.
    pub(super) fn inducing_posterior_at(
        &self,
        sparse: &InducingConditioning,
        x: &[f64],
        row: &mut [f64],
        cross_column: &mut [f64],
    ) -> f64 {
        let (whitened, restored) = row.split_at_mut(sparse.n_inducing);
        self.whiten_points(sparse, x, whitened);
        restored.copy_from_slice(whitened);
        solve_lower_vector(sparse.b_factor.as_ref(), restored, self.par);
        // B^-1 a_x - a_x.
        let mut difference = restored.to_vec();
        solve_lower_transpose_vector(sparse.b_factor.as_ref(), &mut difference, self.par);
        for (d, &a) in difference.iter_mut().zip(whitened.iter()) {
            *d -= a;
        }
        let scaled_x = self.kernel.scaled_columns(x, self.dim);
        self.kernel.fill_matrix_scaled(
            &self.scaled_grid,
            self.m,
            &scaled_x,
            1,
            self.dim,
            cross_column,
            self.m,
            false,
        );
        matmul(
            MatMut::from_column_major_slice_mut(cross_column, self.m, 1),
            Accum::Add,
            sparse.grid_whitened_transpose(self.m),
            MatRef::from_column_major_slice(&difference, sparse.n_inducing, 1),
            1.0,
            self.par,
        );
        let explained = math::dot(whitened, whitened);
        let restored_variance = math::dot(restored, restored);
        self.kernel.signal_variance() - explained + restored_variance
    }
}

/// Turns `K(Z, G)` (`grid_whitened`, `M x m` column-major) into `A_G = L_uu^-1 K(Z, G)` in
/// place and returns `D = L_B^-1 A_G`, given the factors `L_uu` and `L_B`: `O(m M^2)`.
fn whiten_grid(
    grid_whitened: &mut [f64],
    kuu_factor: MatRef<'_, f64>,
    b_factor: MatRef<'_, f64>,
    m: usize,
    par: Par,
) -> Vec<f64> {
    let n_inducing = kuu_factor.nrows();
    solve_lower_triangular_in_place(
        kuu_factor,
        MatMut::from_column_major_slice_mut(grid_whitened, n_inducing, m),
        par,
    );
    let mut restored = grid_whitened.to_vec();
    solve_lower_triangular_in_place(
        b_factor,
        MatMut::from_column_major_slice_mut(&mut restored, n_inducing, m),
        par,
    );
    restored
}

/// The posterior mean `E[v] = L_B^-T c` of the whitened inducing variables `v` that the
/// sparse GP `gp` holds, with `c = L_B^-1 A y~ / noise` from the sparse GP and `b_factor` its
/// `L_B`. `O(M^2)`.
fn inducing_mean(gp: &SparseGp, b_factor: MatRef<'_, f64>, par: Par) -> Vec<f64> {
    let mut whitened_mean = gp.whitened_data().to_vec();
    solve_lower_transpose_vector(b_factor, &mut whitened_mean, par);
    whitened_mean
}

/// `max_i sum_j L[i, j]^2`, the largest diagonal entry of `L L^T`, from the lower triangle
/// of `lower`. `O(M^2)`.
fn largest_squared_row(lower: MatRef<'_, f64>) -> f64 {
    let n = lower.nrows();
    let mut rows = vec![0.0; n];
    for j in 0..n {
        for (i, row) in rows.iter_mut().enumerate().skip(j) {
            *row += lower[(i, j)] * lower[(i, j)];
        }
    }
    rows.into_iter().fold(0.0, f64::max)
}

/// `covariance += D^T D - A_G^T A_G` on the lower triangle of the `m x m` column-major
/// `covariance`, with `D = L_B^-1 A_G` (`restored`), by two rank-`M` products: `O(m^2 M)`.
fn add_inducing_terms(
    covariance: &mut [f64],
    m: usize,
    n_inducing: usize,
    grid_whitened: &[f64],
    restored: &[f64],
    par: Par,
) {
    for (factor, alpha) in [(grid_whitened, -1.0), (restored, 1.0)] {
        let view = MatRef::from_column_major_slice(factor, n_inducing, m);
        triangular_matmul::matmul(
            MatMut::from_column_major_slice_mut(covariance, m, m),
            BlockStructure::TriangularLower,
            Accum::Add,
            view.transpose(),
            BlockStructure::Rectangular,
            view,
            BlockStructure::Rectangular,
            alpha,
            par,
        );
    }
}
