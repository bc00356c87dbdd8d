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

use faer::linalg::cholesky::llt::factor::LltError;
use faer::linalg::cholesky::llt::update::rank_r_update_clobber;
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as triangular_matmul, BlockStructure};
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, Mat, MatMut, MatRef, Par};

use crate::error::{GpError, Hyperparameter};
use crate::grid::offset::SampleMeanOffset;
use crate::grid::{Conditioning, GridFrame, GridPosterior};
use crate::linalg::{solve_lower_transpose_vector, solve_lower_vector};
use crate::math;
use crate::sparse::SparseGp;

/// The state of the sparse back end (see the module docs for the notation).
#[derive(Clone, Debug)]
pub(super) struct InducingConditioning {
    /// Number of inducing points `M`.
    pub(super) n_inducing: usize,
    /// The inducing points `Z` in the kernel's scaled coordinates (structure of arrays).
    pub(super) scaled_inducing: Vec<f64>,
    /// `L_uu`, the sparse GP's factor of `K(Z, Z) + jitter I`.
    pub(super) kuu_factor: Mat<f64>,
    /// `L_B`, the Cholesky factor of the precision `B` of `v`.
    pub(super) b_factor: Mat<f64>,
    /// The next `L_B`, made by [`InducingConditioning::prepare_update`] before anything else
    /// changes (so that a failed update leaves the posterior as it was).
    next_b_factor: Mat<f64>,
    /// `A_G = L_uu^-1 K(Z, G)`, `M x m` column-major: column `g` is `a_g`.
    grid_whitened: Vec<f64>,
    /// `B E[v] = sum_i a_i y~_i / noise_i`.
    information: Vec<f64>,
    /// `E[v] = B^-1 information`, the posterior mean of the whitened inducing variables.
    pub(super) whitened_mean: Vec<f64>,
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

    /// Factors `B + a a^T / noise` into `next_b_factor` by a rank-one Cholesky update
    /// (`O(M^2)`); `self` is otherwise unchanged.
    pub(super) fn prepare_update(
        &mut self,
        whitened: &[f64],
        noise_variance: f64,
    ) -> Result<(), GpError> {
        if noise_variance.is_nan() || noise_variance <= 0.0 {
            return Err(GpError::InvalidHyperparameter {
                which: Hyperparameter::NoiseVariance,
                value: noise_variance,
            });
        }
        self.next_b_factor.copy_from(&self.b_factor);
        let scale = 1.0 / math::sqrt(noise_variance);
        let mut update: Vec<f64> = whitened.iter().map(|a| a * scale).collect();
        let mut weight = [1.0];
        rank_r_update_clobber(
            self.next_b_factor.as_mut(),
            MatMut::from_column_major_slice_mut(&mut update, self.n_inducing, 1),
            faer::diag::DiagMut::from_slice_mut(&mut weight),
        )
        .map_err(|error| match error {
            LltError::NonPositivePivot { index } => GpError::NotPositiveDefinite { pivot: index },
        })
    }

    /// Makes the factor from [`InducingConditioning::prepare_update`] current and absorbs
    /// the standardised target into the posterior of `v` (`O(M^2)`).
    pub(super) fn commit_update(
        &mut self,
        whitened: &[f64],
        standardised: f64,
        noise_variance: f64,
        par: Par,
    ) {
        core::mem::swap(&mut self.b_factor, &mut self.next_b_factor);
        let weight = standardised / noise_variance;
        for (info, &a) in self.information.iter_mut().zip(whitened) {
            *info += a * weight;
        }
        // E[v] = L_B^-T L_B^-1 (B E[v]), solved again rather than updated, so that it never
        // drifts from the current factor.
        self.whitened_mean.copy_from_slice(&self.information);
        solve_lower_vector(self.b_factor.as_ref(), &mut self.whitened_mean, par);
        solve_lower_transpose_vector(self.b_factor.as_ref(), &mut self.whitened_mean, par);
        self.n_samples += 1;
    }

    /// Raises the offset of the targets by `shift`: `y~ -> y~ - shift` for every sample
    /// absorbed, given the unit targets' `B E_1[v]` (`unit_information`) and `E_1[v]`
    /// (`unit_mean`). `O(M)`.
    pub(super) fn shift_targets(
        &mut self,
        shift: f64,
        unit_information: &[f64],
        unit_mean: &[f64],
    ) {
        for (info, &unit) in self.information.iter_mut().zip(unit_information) {
            *info -= shift * unit;
        }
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
        let (whitened_mean, information) = inducing_posterior(gp, b_factor.as_ref(), par);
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
            next_b_factor: b_factor.clone(),
            b_factor,
            grid_whitened,
            information,
            whitened_mean,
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

    /// What a sample at a point with `a_x = whitened` tells the grid in the DTC model, where
    /// it sees the field through the inducing variables only: returns `cov(f_G, a_x^T v) =
    /// C B^-1 a_x` and `var(a_x^T v) = a_x^T B^-1 a_x` (GP units), `O(M^2 + M m)`.
    pub(super) fn inducing_observation(
        &self,
        sparse: &InducingConditioning,
        whitened: &[f64],
    ) -> (Vec<f64>, f64) {
        let mut solved = whitened.to_vec();
        solve_lower_vector(sparse.b_factor.as_ref(), &mut solved, self.par);
        let variance = math::dot(&solved, &solved);
        solve_lower_transpose_vector(sparse.b_factor.as_ref(), &mut solved, self.par);
        let mut cross_column = vec![0.0; self.m];
        matmul(
            MatMut::from_column_major_slice_mut(&mut cross_column, self.m, 1),
            Accum::Replace,
            sparse.grid_whitened_transpose(self.m),
            MatRef::from_column_major_slice(&solved, sparse.n_inducing, 1),
            1.0,
            self.par,
        );
        (cross_column, variance)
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

/// The posterior of the whitened inducing variables `v` that the sparse GP `gp` holds, as
/// `(E[v], B E[v])`: `E[v] = L_B^-T c` and `B E[v] = L_B c`, with `c = L_B^-1 A y~ / noise`
/// from the sparse GP and `b_factor` its `L_B`. `O(M^2)`.
fn inducing_posterior(gp: &SparseGp, b_factor: MatRef<'_, f64>, par: Par) -> (Vec<f64>, Vec<f64>) {
    let whitened_data = gp.whitened_data();
    let n_inducing = whitened_data.len();
    let mut whitened_mean = whitened_data.to_vec();
    solve_lower_transpose_vector(b_factor, &mut whitened_mean, par);
    let mut information = vec![0.0; n_inducing];
    matmul(
        MatMut::from_column_major_slice_mut(&mut information, n_inducing, 1),
        Accum::Replace,
        b_factor,
        MatRef::from_column_major_slice(whitened_data, n_inducing, 1),
        1.0,
        par,
    );
    (whitened_mean, information)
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
