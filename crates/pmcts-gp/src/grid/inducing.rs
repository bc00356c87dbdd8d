//! The sparse back end of [`GridPosterior`]: the VFE posterior of a [`SparseGp`] over the
//! grid, conditioned on new samples through the `M` inducing variables (the streaming DTC
//! update), so that a sample costs `O(M^2 + M m + m^2)` however many came before.
//!
//! Notation: `L_uu` is the sparse GP's Cholesky factor of `K(Z, Z) + jitter I`, `v = L_uu^-1 u`
//! the whitened inducing variables (prior `N(0, I)`), `a_x = L_uu^-1 k(Z, x)`,
//! `A_G = L_uu^-1 K(Z, G)` (`M x m`, so `C = K(G, Z) L_uu^-T = A_G^T`) and `B` the posterior
//! precision of `v`, `I + sum_i a_i a_i^T / noise_i`, with Cholesky factor `L_B`.

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as triangular_matmul, BlockStructure};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::error::{GpError, Hyperparameter};
use crate::grid::offset::SampleMeanOffset;
use crate::grid::{Conditioning, GridFrame, GridPosterior};
use crate::linalg::{
    solve_lower_transpose_by_columns, solve_lower_transpose_vector, solve_lower_vector,
    update_and_solve,
};
use crate::math;
use crate::sparse::SparseGp;

/// The largest `(1 + |a|^2 + |a|^2 / noise) M max_i B_ii` an update accepts: every value the
/// update and its solves produce is below the square root of that, times a small constant
/// (see [`InducingConditioning::check_update`]), so far below `f64::MAX`.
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
    /// for the overflow check of [`InducingConditioning::check_update`].
    b_diagonal_bound: f64,
    /// `A_G = L_uu^-1 K(Z, G)`, `M x m` column-major: column `g` is `a_g`.
    grid_whitened: Vec<f64>,
    /// `E[v]`, the posterior mean of the whitened inducing variables.
    pub(super) whitened_mean: Vec<f64>,
    /// `t = B^-1 a` of the last sample absorbed, `B` as it was before it: written with the
    /// factor update, read by the mean updates that follow it (Sherman-Morrison).
    pub(super) direction: Vec<f64>,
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

    /// Checks everything that could make the update by the sample with `a = whitened` fail
    /// or overflow, so that [`InducingConditioning::absorb_factor`] can change the factor in
    /// place (`O(M)`).
    ///
    /// Refused: a noise variance that is not positive; a non-finite `a`; and magnitudes
    /// that could overflow (`(1 + |a|^2 + |x|^2) M max_i B_ii` above [`MAGNITUDE_LIMIT`], `x =
    /// a / sqrt(noise)`). Past these checks the update cannot fail: `B >= I`, so `q = a^T
    /// B^-1 a <= |a|^2` and `noise + q` is positive and finite (what
    /// [`GridPosterior::append`] checks); every pivot of `L_B` is positive and the in-place
    /// pass only multiplies them by `gamma_j >= 1` (`linalg::rank_one`); and every value it
    /// and the solves form is bounded by about `sqrt((1 + |a|^2 + |x|^2) M max B_ii)` (`|s|
    /// <= |a|`, `|p| <= |x|`, `|L_ij| <= sqrt(B_ii)`, `|beta_j| <= 1`, `|B^-1 a| <= |a|`).
    fn check_update(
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
        let a_squared = math::dot(whitened, whitened);
        let magnitude = (1.0 + a_squared + a_squared / noise_variance)
            * self.b_diagonal_bound
            * self.n_inducing as f64;
        // Also false for NaN, so a non-finite `a` is refused here.
        if magnitude <= MAGNITUDE_LIMIT {
            Ok(())
        } else {
            Err(GpError::NotPositiveDefinite {
                pivot: n_conditioning,
            })
        }
    }

    /// Absorbs the sample with `a = whitened` into the factor: checks it
    /// ([`InducingConditioning::check_update`]; on error nothing changes), then makes `L_B`
    /// the factor `L_B'` of `B' = B + a a^T / noise` in place, fused with the forward solve,
    /// and solves `t = B^-1 a = (1 + q / noise) B'^-1 a` (into `direction`) by one backward
    /// solve against `L_B'`. Returns `cov(f_G, a^T v) = C t = A_G^T t` and `var(a^T v) = q`
    /// (GP units): what the sample tells the grid in the DTC model. `O(M^2 + M m)`: `L_B`'s
    /// lower triangle read twice and written once, `A_G` read once.
    fn absorb_factor(
        &mut self,
        whitened: &[f64],
        noise_variance: f64,
        n_conditioning: usize,
        m: usize,
        par: Par,
    ) -> Result<(Vec<f64>, f64), GpError> {
        self.check_update(whitened, noise_variance, n_conditioning)?;
        let scale = 1.0 / math::sqrt(noise_variance);
        let variance = update_and_solve(
            self.b_factor.as_mut(),
            whitened,
            scale,
            &mut self.direction,
            &mut self.residual,
        );
        solve_lower_transpose_by_columns(self.b_factor.as_ref(), &mut self.direction);
        let inflation = 1.0 + variance / noise_variance;
        for t in &mut self.direction {
            *t *= inflation;
        }
        // B_ii grows by x_i^2.
        let largest = whitened
            .iter()
            .fold(0.0f64, |largest, a| largest.max(a * a));
        self.b_diagonal_bound += largest / noise_variance;
        let mut cross_column = vec![0.0; m];
        matmul(
            MatMut::from_column_major_slice_mut(&mut cross_column, m, 1),
            Accum::Replace,
            self.grid_whitened_transpose(m),
            MatRef::from_column_major_slice(&self.direction, self.n_inducing, 1),
            1.0,
            par,
        );
        Ok((cross_column, variance))
    }

    /// After [`InducingConditioning::absorb_factor`]: moves `E[v]` by Sherman-Morrison,
    /// `E'[v] = E[v] + t (y~ - a^T E[v]) / (noise + q)`, given that weight (`weight`).
    /// `O(M)`.
    pub(super) fn commit_update(&mut self, weight: f64) {
        for (mean, &t) in self.whitened_mean.iter_mut().zip(&self.direction) {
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
            direction: vec![0.0; n_inducing],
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

    /// `a_x = L_uu^-1 k(Z, x)` into `out` (`M` values), `O(M^2)`.
    pub(super) fn whiten_inducing(
        &self,
        sparse: &InducingConditioning,
        x: &[f64],
        out: &mut [f64],
    ) {
        let scaled_x = self.kernel.scaled_columns(x, self.dim);
        self.kernel.fill_matrix_scaled(
            &sparse.scaled_inducing,
            sparse.n_inducing,
            &scaled_x,
            1,
            self.dim,
            out,
            sparse.n_inducing,
            false,
        );
        solve_lower_vector(sparse.kuu_factor.as_ref(), out, self.par);
    }

    /// Observes `value` (target units) at `x`, whose `a_x = L_uu^-1 k(Z, x)` is `whitened`,
    /// with noise variance `noise_variance` (GP units, positive): the factor update of
    /// [`InducingConditioning::absorb_factor`], then the grid's downdate and the
    /// Sherman-Morrison updates of the means ([`GridPosterior::append`]). On error nothing
    /// changes: every check is made before the factor is touched, and nothing after it can
    /// fail. `O(M^2 + M m + m^2)`.
    pub(super) fn observe_inducing(
        &mut self,
        x: &[f64],
        whitened: &[f64],
        value: f64,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        let n = self.n_conditioning();
        let (m, par) = (self.m, self.par);
        let (cross_column, variance) = match &mut self.conditioning {
            Conditioning::Sparse(sparse) => {
                sparse.absorb_factor(whitened, noise_variance, n, m, par)?
            }
            Conditioning::Exact { .. } => unreachable!("the exact back end has no inducing points"),
        };
        self.append(x, whitened, cross_column, variance, value, noise_variance)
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
        self.whiten_inducing(sparse, x, whitened);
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
