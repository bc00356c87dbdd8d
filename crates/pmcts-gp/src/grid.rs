//! Posterior over a fixed evaluation grid ([`GridPosterior`]), the cheap sequential
//! conditioning scratch used inside the tree search ([`SequentialConditioner`]), and fast
//! posterior means and variances at arbitrary points for maps ([`PointPredictor`]).
//!
//! A [`GridPosterior`] has two back ends behind one interface. The **exact** one
//! ([`GridPosterior::new`]) keeps the Cholesky factor of every sample it is conditioned on, so
//! an observation off the grid costs `O(n^2 + n m + m^2)` and grows with the number of samples
//! `n`. The **sparse** one ([`GridPosterior::from_sparse`]) is the VFE posterior of a
//! [`SparseGp`](crate::SparseGp) and absorbs each sample through the `M` inducing variables
//! (the streaming DTC update), at `O(M^2 + M m + m^2)` whatever `n` is: the one for long
//! missions. Both keep the full `m x m` grid covariance, which is all the
//! [`SequentialConditioner`] reads, so the planner does not know which one it scores against.
//!
//! [`PointPredictor`] ([`GridPosterior::predictor`]) evaluates the posterior mean (and
//! variance) of either back end at arbitrary points, `O(n)` or `O(M)` per point for the
//! mean, for maps far larger than the grid. The crate docs show the sparse back end, an
//! observation and a map in one example.

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::BlockStructure;
use faer::{Accum, ColRef, MatMut, MatRef, Par};

use crate::error::GpError;
use crate::exact::{ExactGp, check_noise, check_points};
use crate::kernel::Kernel;
use crate::linalg::{GrowableLower, solve_lower_vector};

mod inducing;
mod offset;
mod predictor;

use inducing::InducingConditioning;
use offset::SampleMeanOffset;
pub use predictor::PointPredictor;

/// The posterior mean and full covariance of a GP over `m` fixed evaluation points (a grid),
/// kept current as samples arrive by rank-one downdates instead of refits.
///
/// Two back ends:
/// - **exact**, from an [`ExactGp`] ([`GridPosterior::new`]) in `O(n^2 m + n m^2)`. Each
///   observation then costs `O(m^2 + n)` at a grid point ([`GridPosterior::observe_grid`]) or
///   `O(n^2 + n m + m^2)` at an arbitrary point ([`GridPosterior::observe_point`]); after
///   observing the same samples, the mean and variances equal those of the refitted GP (to
///   rounding). Internally it keeps the Cholesky factor `L` of the conditioning set (training
///   samples plus observations), `W = L^-1 K(X, G)` and `Sigma = K(G, G) - W^T W`.
/// - **sparse**, from a [`SparseGp`](crate::SparseGp) with `M` inducing points
///   ([`GridPosterior::from_sparse`]) in `O(m M^2 + m^2 M)`. Each observation, on or off the
///   grid, costs `O(M^2 + M m + m^2)`, independent of the number of samples; after observing
///   the same samples it equals the sparse GP refitted on them with the same inducing points.
///
/// Rebuild it when the hyperparameters change. Means and variances are reported in target
/// units (the GP's output standardisation, fixed when the posterior is built, is undone; a
/// constant prior mean is added back; a sample-mean prior mean without standardisation
/// follows the observations, so that the posterior stays the refitted GP's);
/// noise variances passed in are in the GP's own units (those of
/// [`ExactGp::noise_variance`]). [`GridPosterior::predictor`] gives the posterior mean and
/// variance at arbitrary points, for maps.
///
/// ```
/// use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
/// let kernel = Kernel::isotropic(KernelKind::Matern52, 1.0, 2.0).unwrap();
/// let gp = ExactGp::fit(kernel, 0.01, &[1.0, 1.0, 3.0, 2.0], 2, &[0.5, -0.2],
///                       FitOptions::default()).unwrap();
/// // A 5 x 5 grid over [0, 4]^2, row-major points.
/// let grid: Vec<f64> = (0..25).flat_map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
/// let mut posterior = GridPosterior::new(&gp, &grid).unwrap();
/// let before = posterior.total_variance();
/// posterior.observe_grid(12, 0.3).unwrap(); // a sample snapped to grid cell 12 = (2, 2)
/// assert!(posterior.total_variance() < before);
/// let mut std = vec![0.0; 25];
/// posterior.std_devs(&mut std);
/// assert!(std[12] < 0.1);
/// ```
#[derive(Clone, Debug)]
pub struct GridPosterior {
    kernel: Kernel,
    dim: usize,
    noise_variance: f64,
    par: Par,
    grid: Vec<f64>,
    scaled_grid: Vec<f64>,
    m: usize,
    /// `Sigma`, `m x m` column-major, both triangles (latent, standardised units).
    covariance: Vec<f64>,
    /// Latent posterior mean on the grid (standardised units).
    mean: Vec<f64>,
    y_offset: f64,
    y_scale: f64,
    /// Present when the offset is the sample mean of the conditioning targets and follows
    /// each observation ([`crate::PriorMean::SampleMean`] without standardisation).
    sample_mean: Option<SampleMeanOffset>,
    /// What the grid is conditioned on, and how new samples enter.
    conditioning: Conditioning,
}

/// The back end of a [`GridPosterior`].
#[derive(Clone, Debug)]
enum Conditioning {
    /// Exact GP: every sample is kept.
    Exact {
        /// The conditioning inputs `X` (training samples plus observations), row-major.
        points: Vec<f64>,
        /// `L`, the Cholesky factor of the noisy kernel matrix of `X`.
        factor: GrowableLower,
        /// `W^T`, `m x n` column-major: column `i` is row `i` of `W = L^-1 K(X, G)`; the
        /// storage holds spare zero columns past `n`.
        cross: Vec<f64>,
        /// `L^-1 y~`.
        whitened: Vec<f64>,
    },
    /// Sparse GP (VFE): samples enter through the inducing variables.
    Sparse(InducingConditioning),
}

impl GridPosterior {
    /// The posterior of `gp` over the grid points `grid` (row-major, `m * gp.dim()` values).
    /// Observations use the GP's noise variance plus its jitter, so that they match a refit.
    pub fn new(gp: &ExactGp, grid: &[f64]) -> Result<Self, GpError> {
        let dim = gp.dim();
        let m = check_points(grid, dim)?;
        let kernel = gp.kernel().clone();
        let n = gp.n_samples();
        let par = gp.options().parallelism.to_par();
        let scaled_grid = kernel.scaled_columns(grid, dim);
        let scaled_train = kernel.scaled_columns(gp.inputs(), dim);
        // W = L^-1 K(X, G), n x m.
        let mut w = vec![0.0; n * m];
        kernel.fill_matrix_scaled(&scaled_train, n, &scaled_grid, m, dim, &mut w, n, false);
        let mut covariance = vec![0.0; m * m];
        kernel.fill_matrix_scaled(
            &scaled_grid,
            m,
            &scaled_grid,
            m,
            dim,
            &mut covariance,
            m,
            true,
        );
        let mut mean = vec![0.0; m];
        if n > 0 {
            let lower = gp.factor().view();
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                lower,
                MatMut::from_column_major_slice_mut(&mut w, n, m),
                par,
            );
            let w_view = MatRef::from_column_major_slice(&w, n, m);
            faer::linalg::matmul::triangular::matmul(
                MatMut::from_column_major_slice_mut(&mut covariance, m, m),
                BlockStructure::TriangularLower,
                Accum::Add,
                w_view.transpose(),
                BlockStructure::Rectangular,
                w_view,
                BlockStructure::Rectangular,
                -1.0,
                par,
            );
            let z = gp.whitened_targets();
            for (g, out) in mean.iter_mut().enumerate() {
                *out = w[g * n..(g + 1) * n]
                    .iter()
                    .zip(z)
                    .map(|(a, b)| a * b)
                    .sum();
            }
        }
        mirror_lower(&mut covariance, m);
        // Room for a few decisions' worth of observations before anything is moved; the
        // spare columns are allocated (not just reserved) so that clones keep them.
        const SPARE: usize = 64;
        let mut cross = vec![0.0; m * (n + SPARE)];
        for g in 0..m {
            for i in 0..n {
                cross[g + i * m] = w[i + g * n];
            }
        }
        let (y_offset, y_scale) = gp.output_transform();
        let sample_mean = SampleMeanOffset::exact(gp, &w, m);
        let mut factor = gp.factor().clone();
        factor.reserve(n + SPARE);
        Ok(GridPosterior {
            noise_variance: gp.noise_variance() + gp.jitter(),
            kernel,
            dim,
            par,
            grid: grid.to_vec(),
            scaled_grid,
            m,
            covariance,
            mean,
            y_offset,
            y_scale,
            sample_mean,
            conditioning: Conditioning::Exact {
                points: gp.inputs().to_vec(),
                factor,
                cross,
                whitened: gp.whitened_targets().to_vec(),
            },
        })
    }

    /// Number of evaluation points `m`.
    pub fn n_points(&self) -> usize {
        self.m
    }

    /// Number of samples the posterior is conditioned on: the GP's samples plus the
    /// observations since (for both back ends).
    pub fn n_conditioning(&self) -> usize {
        match &self.conditioning {
            Conditioning::Exact { whitened, .. } => whitened.len(),
            Conditioning::Sparse(sparse) => sparse.n_samples,
        }
    }

    /// Number of inducing points `M` of the sparse back end; `None` for the exact one.
    pub fn n_inducing(&self) -> Option<usize> {
        match &self.conditioning {
            Conditioning::Exact { .. } => None,
            Conditioning::Sparse(sparse) => Some(sparse.n_inducing),
        }
    }

    /// True for the sparse back end ([`GridPosterior::from_sparse`]).
    pub fn is_sparse(&self) -> bool {
        matches!(self.conditioning, Conditioning::Sparse(_))
    }

    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The evaluation points, row-major.
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// The default noise variance of observations (GP units): the exact GP's noise plus its
    /// jitter, or the sparse GP's noise (whose jitter is on `K(Z, Z)` instead).
    pub fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// `(offset, scale)` of the targets, as for [`ExactGp::output_transform`]: means are
    /// `offset + scale * latent mean`. Both are the GP's when the posterior was built; with a
    /// sample-mean prior mean ([`crate::PriorMean::SampleMean`], no standardisation) the
    /// offset then follows the observations, the mean of every conditioning target.
    pub fn output_transform(&self) -> (f64, f64) {
        (self.y_offset, self.y_scale)
    }

    fn scale2(&self) -> f64 {
        self.y_scale * self.y_scale
    }

    /// Posterior variance of the latent field at evaluation point `index`, target units.
    /// Panics if `index >= n_points()` (use [`GridPosterior::try_variance`] otherwise).
    pub fn variance(&self, index: usize) -> f64 {
        self.covariance[index * (self.m + 1)].max(0.0) * self.scale2()
    }

    /// Like [`GridPosterior::variance`], with a typed error for a bad index.
    pub fn try_variance(&self, index: usize) -> Result<f64, GpError> {
        self.check_index(index)?;
        Ok(self.variance(index))
    }

    /// Posterior variances at every evaluation point, into `out` (`m` values).
    pub fn variances(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.m) {
            *o = self.variance(i);
        }
    }

    /// Posterior standard deviations at every evaluation point, into `out` (`m` values).
    pub fn std_devs(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.m) {
            *o = crate::math::sqrt(self.variance(i));
        }
    }

    /// Posterior means at every evaluation point, into `out` (`m` values).
    pub fn means(&self, out: &mut [f64]) {
        for (o, &v) in out.iter_mut().zip(&self.mean) {
            *o = self.y_offset + self.y_scale * v;
        }
    }

    /// Sum of the posterior variances over the evaluation points.
    pub fn total_variance(&self) -> f64 {
        (0..self.m).map(|i| self.variance(i)).sum()
    }

    /// Column `index` of the posterior covariance (covariances of every evaluation point with
    /// point `index`), target units, into `out` (`m` values).
    pub fn covariance_column(&self, index: usize, out: &mut [f64]) -> Result<(), GpError> {
        self.check_index(index)?;
        GpError::check_length(self.m, out.len())?;
        let scale2 = self.scale2();
        for (o, &c) in out.iter_mut().zip(self.column(index)) {
            *o = c * scale2;
        }
        Ok(())
    }

    #[inline]
    pub(crate) fn column(&self, index: usize) -> &[f64] {
        &self.covariance[index * self.m..(index + 1) * self.m]
    }

    #[inline]
    pub(crate) fn covariance_entry(&self, i: usize, j: usize) -> f64 {
        self.covariance[i + j * self.m]
    }

    fn check_index(&self, index: usize) -> Result<(), GpError> {
        if index < self.m {
            Ok(())
        } else {
            Err(GpError::IndexOutOfRange { index, len: self.m })
        }
    }

    /// Observes `value` (target units) at evaluation point `index` with the default noise.
    pub fn observe_grid(&mut self, index: usize, value: f64) -> Result<(), GpError> {
        self.observe_grid_with_noise(index, value, self.noise_variance)
    }

    /// Observes `value` at evaluation point `index` with noise variance `noise_variance`
    /// (GP units): a rank-one downdate of the grid covariance, `O(m^2 + n)` exact or
    /// `O(M^2 + M m + m^2)` sparse (the sparse back end observes at the point's coordinates,
    /// as [`GridPosterior::observe_point`] does, and needs `noise_variance > 0`).
    pub fn observe_grid_with_noise(
        &mut self,
        index: usize,
        value: f64,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        self.check_index(index)?;
        check_noise(noise_variance)?;
        if !value.is_finite() {
            return Err(GpError::NonFiniteTarget { index: 0 });
        }
        let point = self.grid[index * self.dim..(index + 1) * self.dim].to_vec();
        match &self.conditioning {
            Conditioning::Exact { cross, .. } => {
                let n = self.n_conditioning();
                let m = self.m;
                let whitened_row: Vec<f64> = (0..n).map(|i| cross[index + i * m]).collect();
                let cross_column = self.column(index).to_vec();
                let prior_variance = self.covariance_entry(index, index);
                self.append(
                    &point,
                    &whitened_row,
                    cross_column,
                    prior_variance,
                    value,
                    noise_variance,
                )
            }
            Conditioning::Sparse(sparse) => {
                let whitened = sparse.grid_column(index).to_vec();
                let (cross_column, variance) = self.inducing_observation(sparse, &whitened);
                self.append(
                    &point,
                    &whitened,
                    cross_column,
                    variance,
                    value,
                    noise_variance,
                )
            }
        }
    }

    /// Observes `value` at an arbitrary point `x` (`dim` values) with the default noise.
    pub fn observe_point(&mut self, x: &[f64], value: f64) -> Result<(), GpError> {
        self.observe_point_with_noise(x, value, self.noise_variance)
    }

    /// Observes `value` at an arbitrary point with noise variance `noise_variance` (GP
    /// units): `O(n^2 + n m + m^2)` exact, `O(M^2 + M m + m^2)` sparse (which needs
    /// `noise_variance > 0`).
    pub fn observe_point_with_noise(
        &mut self,
        x: &[f64],
        value: f64,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        GpError::check_length(self.dim, x.len())?;
        check_points(x, self.dim)?;
        check_noise(noise_variance)?;
        if !value.is_finite() {
            return Err(GpError::NonFiniteTarget { index: 0 });
        }
        match &self.conditioning {
            Conditioning::Exact { .. } => {
                let mut whitened_row = vec![0.0; self.n_conditioning()];
                let mut cross_column = vec![0.0; self.m];
                let variance = self.posterior_at(x, &mut whitened_row, &mut cross_column);
                self.append(
                    x,
                    &whitened_row,
                    cross_column,
                    variance,
                    value,
                    noise_variance,
                )
            }
            Conditioning::Sparse(sparse) => {
                let mut whitened = vec![0.0; sparse.n_inducing];
                self.whiten_inducing(sparse, x, &mut whitened);
                let (cross_column, variance) = self.inducing_observation(sparse, &whitened);
                self.append(x, &whitened, cross_column, variance, value, noise_variance)
            }
        }
    }

    /// Length of the row [`GridPosterior::posterior_at`] writes: `n` (exact) or `2 M`
    /// (sparse).
    pub(crate) fn point_row_len(&self) -> usize {
        match &self.conditioning {
            Conditioning::Exact { .. } => self.n_conditioning(),
            Conditioning::Sparse(sparse) => 2 * sparse.n_inducing,
        }
    }

    /// For an arbitrary point `x`: writes its row (`point_row_len()` values: `L^-1 k(X, x)`
    /// exact, `[a, L_B^-1 a]` with `a = L_uu^-1 k(Z, x)` sparse) and `Sigma(G, x)`, returns
    /// the posterior variance at `x` (GP units). Exact `O(n^2 + n m)`, sparse `O(M^2 + M m)`.
    pub(crate) fn posterior_at(&self, x: &[f64], row: &mut [f64], cross_column: &mut [f64]) -> f64 {
        let (points, factor, cross) = match &self.conditioning {
            Conditioning::Exact {
                points,
                factor,
                cross,
                ..
            } => (points, factor, cross),
            Conditioning::Sparse(sparse) => {
                return self.inducing_posterior_at(sparse, x, row, cross_column);
            }
        };
        let whitened_row = row;
        let n = self.n_conditioning();
        let dim = self.dim;
        for (i, v) in whitened_row.iter_mut().enumerate() {
            *v = self.kernel.evaluate(&points[i * dim..(i + 1) * dim], x);
        }
        if n > 0 {
            solve_lower_vector(factor.view(), whitened_row, self.par);
        }
        let scaled_x = self.kernel.scaled_columns(x, dim);
        self.kernel.fill_matrix_scaled(
            &self.scaled_grid,
            self.m,
            &scaled_x,
            1,
            dim,
            cross_column,
            self.m,
            false,
        );
        if n > 0 {
            // Sigma(G, x) = k(G, x) - W^T v.
            matmul(
                MatMut::from_column_major_slice_mut(cross_column, self.m, 1),
                Accum::Add,
                MatRef::from_column_major_slice(&cross[..self.m * n], self.m, n),
                MatRef::from_column_major_slice(whitened_row, n, 1),
                -1.0,
                self.par,
            );
        }
        let explained = crate::math::dot(whitened_row, whitened_row);
        self.kernel.signal_variance() - explained
    }

    /// Posterior covariance (GP units) of two arbitrary points from their coordinates and
    /// the rows [`GridPosterior::posterior_at`] wrote for them.
    pub(crate) fn point_covariance(
        &self,
        x_a: &[f64],
        row_a: &[f64],
        x_b: &[f64],
        row_b: &[f64],
    ) -> f64 {
        let prior = self.kernel.evaluate(x_a, x_b);
        match &self.conditioning {
            Conditioning::Exact { .. } => prior - crate::math::dot(row_a, row_b),
            Conditioning::Sparse(sparse) => {
                let (whitened_a, restored_a) = row_a.split_at(sparse.n_inducing);
                let (whitened_b, restored_b) = row_b.split_at(sparse.n_inducing);
                prior - crate::math::dot(whitened_a, whitened_b)
                    + crate::math::dot(restored_a, restored_b)
            }
        }
    }

    pub(crate) fn output_scale2(&self) -> f64 {
        self.scale2()
    }

    /// Conditions on `value` at `x`, given the sample's `row` (exact: `L^-1 k(X, x)`; sparse:
    /// `a = L_uu^-1 k(Z, x)`), `cross_column = cov(f_G, f(x))` as the back end sees it and
    /// `variance` (the predictive variance of `f(x)` before noise). On error the posterior
    /// is unchanged.
    fn append(
        &mut self,
        x: &[f64],
        row: &[f64],
        mut cross_column: Vec<f64>,
        variance: f64,
        value: f64,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        let n = self.n_conditioning();
        let m = self.m;
        let pivot2 = variance + noise_variance;
        if pivot2.is_nan() || pivot2 <= 0.0 {
            return Err(GpError::NotPositiveDefinite { pivot: n });
        }
        let pivot = crate::math::sqrt(pivot2);
        let predicted: f64 = match &mut self.conditioning {
            Conditioning::Exact { whitened, .. } => {
                row.iter().zip(whitened.iter()).map(|(a, b)| a * b).sum()
            }
            Conditioning::Sparse(sparse) => {
                // Factor B + a a^T / noise aside first, so that a failure changes nothing.
                sparse.prepare_update(row, noise_variance)?;
                crate::math::dot(row, &sparse.whitened_mean)
            }
        };
        // The unit targets' prediction too, before the back end changes.
        let predicted_unit =
            (self.sample_mean.as_ref()).map(|offset| offset.predicted(row, &self.conditioning));
        let standardised = (value - self.y_offset) / self.y_scale;
        let z = (standardised - predicted) / pivot;
        for c in cross_column.iter_mut() {
            *c /= pivot;
        }
        // Sigma -= w w^T (rank-one downdate).
        let w = MatRef::from_column_major_slice(&cross_column, m, 1);
        matmul(
            MatMut::from_column_major_slice_mut(&mut self.covariance, m, m),
            Accum::Add,
            w,
            w.transpose(),
            -1.0,
            self.par,
        );
        for (mu, &w) in self.mean.iter_mut().zip(&cross_column) {
            *mu += w * z;
        }
        match &mut self.conditioning {
            Conditioning::Exact {
                points,
                factor,
                cross,
                whitened,
            } => {
                factor.reserve(n + 1);
                let (data, stride) = factor.raw_mut();
                for (i, &v) in row.iter().enumerate() {
                    data[n + i * stride] = v;
                }
                data[n + n * stride] = pivot;
                for i in 0..n {
                    data[i + n * stride] = 0.0;
                }
                factor.set_order(n + 1);
                if cross.len() < (n + 1) * m {
                    let columns = (n + 1).max(n + n / 8 + 16);
                    cross.resize(columns * m, 0.0);
                }
                cross[n * m..(n + 1) * m].copy_from_slice(&cross_column);
                whitened.push(z);
                points.extend_from_slice(x);
            }
            Conditioning::Sparse(sparse) => {
                sparse.commit_update(row, standardised, noise_variance, self.par);
            }
        }
        if let Some(predicted_unit) = predicted_unit {
            let unit_innovation = (1.0 - predicted_unit) / pivot;
            self.follow_sample_mean(row, &cross_column, unit_innovation, value, noise_variance);
        }
        Ok(())
    }
}

/// Copies the lower triangle of the `m x m` column-major `matrix` into its upper triangle.
fn mirror_lower(matrix: &mut [f64], m: usize) {
    for j in 0..m {
        for i in 0..j {
            matrix[i + j * m] = matrix[j + i * m];
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Candidate {
    Grid(usize),
    Point(usize),
}

/// Scratch for "how much grid variance would these candidate samples remove?", conditioned
/// one candidate at a time on a frozen [`GridPosterior`].
///
/// After candidates `c_1..c_j`, the grid covariance is
/// `Sigma - Sigma(G, C) (Sigma(C, C) + N)^-1 Sigma(C, G)`. The scratch keeps the Cholesky
/// factor `R` of the noisy `j x j` block and `U = R^-1 Sigma(C, G)` row by row, so adding
/// candidate `j` costs `O(j m)` for a grid index and `O(n^2 + n m + j m)` for an arbitrary
/// point (`O(M^2 + M m + j m)` on a sparse posterior), and returns `||u_j||^2`: the variance
/// it removes, summed over the `m` grid points (target units). The returns of one sequence add
/// up to the total reduction of the set. [`SequentialConditioner::reset`] empties it without
/// freeing memory; repeated candidates are fine while the noise is positive.
///
/// On a sparse posterior the candidates condition the VFE posterior process itself
/// (`Sigma(G, x)` includes the part of `k` the inducing points do not explain), whereas
/// [`GridPosterior::observe_point`] later absorbs the real sample through the inducing
/// variables only; the two agree when the inducing points cover the candidates well.
///
/// ```
/// use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind, SequentialConditioner};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
/// let gp = ExactGp::fit(kernel, 0.01, &[0.0, 0.0], 2, &[0.1], FitOptions::default()).unwrap();
/// let grid: Vec<f64> = (0..100).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
/// let posterior = GridPosterior::new(&gp, &grid).unwrap();
/// let mut scratch = SequentialConditioner::with_capacity(&posterior, 32);
/// for _iteration in 0..3 {
///     scratch.reset();
///     let mut gain = 0.0;
///     for cell in [44, 45, 55, 45] {              // grid cells along a trajectory
///         gain += scratch.add_grid_point(cell).unwrap();
///     }
///     gain += scratch.add_point(&[7.5, 2.5]).unwrap(); // a sample between cells
///     assert!((gain - scratch.total_reduction()).abs() < 1e-12);
/// }
/// ```
#[derive(Clone, Debug)]
pub struct SequentialConditioner<'a> {
    posterior: &'a GridPosterior,
    noise_variance: f64,
    candidates: Vec<Candidate>,
    /// Packed lower-triangular `R`: row `j` at `j (j + 1) / 2`.
    factor: Vec<f64>,
    /// Rows `u_j` of `U`, `m` values each.
    rows: Vec<f64>,
    /// Per arbitrary point: the row [`GridPosterior::posterior_at`] writes, `L^-1 k(X, x)`
    /// (`n` values, exact) or `[a, L_B^-1 a]` with `a = L_uu^-1 k(Z, x)` (`2 M`, sparse).
    point_whitened: Vec<f64>,
    /// Per arbitrary point: `Sigma(G, x)` (`m` values).
    point_cross: Vec<f64>,
    /// Per arbitrary point: coordinates.
    point_coords: Vec<f64>,
    n_points: usize,
    solve: Vec<f64>,
    total: f64,
    /// `totals[k]`: the total reduction after candidate `k` (so that a truncation restores the
    /// running total bit for bit).
    totals: Vec<f64>,
    /// The grid points whose variance reductions count (`None`: all of them).
    gain_points: Option<&'a [bool]>,
}

/// The candidates a [`SequentialConditioner`] added after a given prefix, saved so that the same
/// prefix can later be extended by them again without recomputing them
/// ([`SequentialConditioner::segment_from`], [`SequentialConditioner::extend_from_segment`]).
///
/// Replaying a segment gives bit for bit the state that adding its candidates again would give:
/// a tree search can keep one segment per tree edge, truncate the conditioner to the common
/// prefix of two paths ([`SequentialConditioner::truncate`]) and replay the rest. Memory: `k m`
/// values for `k` candidates over `m` grid points (plus `n + m` per arbitrary point, or
/// `2 M + m` on a sparse posterior).
#[derive(Clone, Debug, PartialEq)]
pub struct ConditionerSegment {
    /// Candidates before the segment.
    start: usize,
    /// Arbitrary points before the segment.
    points_before: usize,
    /// The running total before the segment.
    total_before: f64,
    m: usize,
    candidates: Vec<Candidate>,
    factor: Vec<f64>,
    rows: Vec<f64>,
    point_whitened: Vec<f64>,
    point_cross: Vec<f64>,
    point_coords: Vec<f64>,
    totals: Vec<f64>,
}

impl ConditionerSegment {
    /// Number of candidates in the segment.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// True when the segment holds no candidate.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }

    /// Number of candidates of the prefix the segment extends.
    pub fn start(&self) -> usize {
        self.start
    }

    /// The variance the segment's candidates remove given the prefix (target units).
    pub fn reduction(&self) -> f64 {
        self.totals
            .last()
            .map_or(0.0, |total| total - self.total_before)
    }

    /// Bytes the segment holds (its values; not counting the struct itself).
    pub fn heap_bytes(&self) -> usize {
        let values = self.factor.len()
            + self.rows.len()
            + self.point_whitened.len()
            + self.point_cross.len()
            + self.point_coords.len()
            + self.totals.len();
        values * size_of::<f64>() + self.candidates.len() * size_of::<Candidate>()
    }
}

impl<'a> SequentialConditioner<'a> {
    /// A scratch for `posterior` with room for `capacity` candidates before it allocates.
    /// Candidates use the posterior's default noise variance.
    pub fn with_capacity(posterior: &'a GridPosterior, capacity: usize) -> Self {
        let m = posterior.n_points();
        SequentialConditioner {
            posterior,
            noise_variance: posterior.noise_variance(),
            candidates: Vec::with_capacity(capacity),
            factor: Vec::with_capacity(capacity * (capacity + 1) / 2),
            rows: Vec::with_capacity(capacity * m),
            point_whitened: Vec::new(),
            point_cross: Vec::new(),
            point_coords: Vec::new(),
            n_points: 0,
            solve: Vec::with_capacity(capacity),
            total: 0.0,
            totals: Vec::with_capacity(capacity),
            gain_points: None,
        }
    }

    /// Counts the variance reduction of the grid points where `points` is true only (`None`:
    /// all points, the default), e.g. the cells of a planning grid a robot may enter, so that
    /// variance removed on land adds nothing. Conditioning itself is unchanged: every grid
    /// point's posterior is still updated, only the sum that a gain reports is restricted.
    /// Empties the scratch, whose totals were counted under the previous rule.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when `points` does not hold
    /// one entry per grid point; the scratch is then unchanged.
    pub fn set_gain_points(&mut self, points: Option<&'a [bool]>) -> Result<(), GpError> {
        if let Some(points) = points {
            GpError::check_length(self.posterior.n_points(), points.len())?;
        }
        self.reset();
        self.gain_points = points;
        Ok(())
    }

    /// Sets the noise variance of the candidates that follow (GP units).
    pub fn set_noise_variance(&mut self, noise_variance: f64) -> Result<(), GpError> {
        check_noise(noise_variance)?;
        self.noise_variance = noise_variance;
        Ok(())
    }

    /// Empties the scratch (keeps its memory).
    pub fn reset(&mut self) {
        self.candidates.clear();
        self.factor.clear();
        self.rows.clear();
        self.point_whitened.clear();
        self.point_cross.clear();
        self.point_coords.clear();
        self.n_points = 0;
        self.total = 0.0;
        self.totals.clear();
    }

    /// Keeps the first `len` candidates and drops the rest (no-op when `len >= self.len()`):
    /// the state is then bit for bit the one after those `len` candidates. `O(1)` work. The
    /// noise variance set for the next candidates ([`set_noise_variance`](Self::set_noise_variance))
    /// is a setting, not part of that state, and stays as it is.
    pub fn truncate(&mut self, len: usize) {
        if len >= self.len() {
            return;
        }
        if len == 0 {
            self.reset();
            return;
        }
        let points = self.candidates[..len]
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        let (n, m, dim) = (
            self.posterior.point_row_len(),
            self.posterior.n_points(),
            self.posterior.dim(),
        );
        self.candidates.truncate(len);
        self.factor.truncate(len * (len + 1) / 2);
        self.rows.truncate(len * m);
        self.point_whitened.truncate(points * n);
        self.point_cross.truncate(points * m);
        self.point_coords.truncate(points * dim);
        self.n_points = points;
        self.totals.truncate(len);
        self.total = self.totals[len - 1];
    }

    /// Saves the candidates from `start` on (`start <= self.len()`, else the segment is empty)
    /// so that [`extend_from_segment`](Self::extend_from_segment) can replay them on the same
    /// first `start` candidates. Copies `O((len - start) m)` values.
    pub fn segment_from(&self, start: usize) -> ConditionerSegment {
        let (n, m, dim) = (
            self.posterior.point_row_len(),
            self.posterior.n_points(),
            self.posterior.dim(),
        );
        let start = start.min(self.len());
        let points_before = self.candidates[..start]
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        ConditionerSegment {
            start,
            points_before,
            total_before: if start == 0 {
                0.0
            } else {
                self.totals[start - 1]
            },
            m,
            candidates: self.candidates[start..].to_vec(),
            factor: self.factor[start * (start + 1) / 2..].to_vec(),
            rows: self.rows[start * m..].to_vec(),
            point_whitened: self.point_whitened[points_before * n..].to_vec(),
            point_cross: self.point_cross[points_before * m..].to_vec(),
            point_coords: self.point_coords[points_before * dim..].to_vec(),
            totals: self.totals[start..].to_vec(),
        }
    }

    /// Appends the candidates of `segment`, saved by [`segment_from`](Self::segment_from) on a
    /// conditioner of the same posterior after the same first `segment.start()` candidates;
    /// the state is then bit for bit the one adding those candidates again would give.
    /// Copies `O(len m)` values instead of the `O(len j m)` work of adding them.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when this conditioner does not hold exactly
    /// `segment.start()` candidates (and as many arbitrary points as the segment's prefix), or
    /// when the segment was saved over a grid of another size. Whether the prefix holds the
    /// same candidates is the caller's to keep; a running total that differs from the
    /// segment's prefix total is reported as a mismatch too.
    pub fn extend_from_segment(&mut self, segment: &ConditionerSegment) -> Result<(), GpError> {
        GpError::check_length(segment.start, self.len())?;
        GpError::check_length(segment.points_before, self.n_points)?;
        GpError::check_length(segment.m, self.posterior.n_points())?;
        if segment.total_before.to_bits() != self.total.to_bits() {
            return Err(GpError::DimensionMismatch {
                expected: segment.start,
                found: self.len(),
            });
        }
        self.candidates.extend_from_slice(&segment.candidates);
        self.factor.extend_from_slice(&segment.factor);
        self.rows.extend_from_slice(&segment.rows);
        self.point_whitened
            .extend_from_slice(&segment.point_whitened);
        self.point_cross.extend_from_slice(&segment.point_cross);
        self.point_coords.extend_from_slice(&segment.point_coords);
        self.n_points += segment
            .candidates
            .iter()
            .filter(|candidate| matches!(candidate, Candidate::Point(_)))
            .count();
        self.totals.extend_from_slice(&segment.totals);
        if let Some(&total) = segment.totals.last() {
            self.total = total;
        }
        Ok(())
    }

    /// Number of candidates added since the last reset.
    pub fn len(&self) -> usize {
        self.candidates.len()
    }

    /// True when no candidate was added since the last reset.
    pub fn is_empty(&self) -> bool {
        self.candidates.is_empty()
    }

    /// Sum of the variance reductions of the candidates added so far (target units).
    pub fn total_reduction(&self) -> f64 {
        self.total
    }

    /// Variance at grid point `index` given the frozen posterior and the candidates so far
    /// (target units), `O(j)`.
    pub fn conditional_variance(&self, index: usize) -> Result<f64, GpError> {
        let prior = self.posterior.try_variance(index)?;
        let m = self.posterior.n_points();
        let removed: f64 = (0..self.len())
            .map(|j| self.rows[j * m + index] * self.rows[j * m + index])
            .sum();
        Ok((prior - removed * self.posterior.output_scale2()).max(0.0))
    }

    /// Adds evaluation point `index` as a candidate; returns the grid variance it removes.
    pub fn add_grid_point(&mut self, index: usize) -> Result<f64, GpError> {
        let posterior = self.posterior;
        posterior.check_index(index)?;
        let j = self.len();
        self.solve.clear();
        for candidate in &self.candidates {
            let s = match *candidate {
                Candidate::Grid(g) => posterior.covariance_entry(g, index),
                Candidate::Point(slot) => self.point_cross[slot * posterior.n_points() + index],
            };
            self.solve.push(s);
        }
        let variance = posterior.covariance_entry(index, index);
        self.push(j, variance, Candidate::Grid(index), None)
    }

    /// Adds an arbitrary point `x` (`dim` values) as a candidate; returns the grid variance it
    /// removes. Costs `O(n^2 + n m + j (n + m))` (exact) or `O(M^2 + M m + j (M + m))`
    /// (sparse posterior).
    pub fn add_point(&mut self, x: &[f64]) -> Result<f64, GpError> {
        let posterior = self.posterior;
        let dim = posterior.dim();
        GpError::check_length(dim, x.len())?;
        check_points(x, dim)?;
        // Row length: `n` exact, `2 M` sparse.
        let n = posterior.point_row_len();
        let m = posterior.n_points();
        let slot = self.n_points;
        self.point_whitened.resize((slot + 1) * n, 0.0);
        self.point_cross.resize((slot + 1) * m, 0.0);
        let variance = {
            let (whitened, cross) = (
                &mut self.point_whitened[slot * n..(slot + 1) * n],
                &mut self.point_cross[slot * m..(slot + 1) * m],
            );
            posterior.posterior_at(x, whitened, cross)
        };
        let j = self.len();
        self.solve.clear();
        for candidate in &self.candidates {
            let s = match *candidate {
                Candidate::Grid(g) => self.point_cross[slot * m + g],
                Candidate::Point(other) => posterior.point_covariance(
                    &self.point_coords[other * dim..(other + 1) * dim],
                    &self.point_whitened[other * n..(other + 1) * n],
                    x,
                    &self.point_whitened[slot * n..(slot + 1) * n],
                ),
            };
            self.solve.push(s);
        }
        self.point_coords.extend_from_slice(x);
        let result = self.push(j, variance, Candidate::Point(slot), Some(slot));
        if result.is_err() {
            self.point_coords.truncate(slot * dim);
            self.point_whitened.truncate(slot * n);
            self.point_cross.truncate(slot * m);
        }
        result
    }

    /// Shared tail of the two adds: `self.solve` holds `Sigma(C, c_j)`.
    fn push(
        &mut self,
        j: usize,
        variance: f64,
        candidate: Candidate,
        slot: Option<usize>,
    ) -> Result<f64, GpError> {
        let posterior = self.posterior;
        let m = posterior.n_points();
        // r = R^-1 s by forward substitution on the packed rows.
        for i in 0..j {
            let row = &self.factor[i * (i + 1) / 2..i * (i + 1) / 2 + i + 1];
            let mut value = self.solve[i];
            for (k, &r) in row[..i].iter().enumerate() {
                value -= r * self.solve[k];
            }
            self.solve[i] = value / row[i];
        }
        let explained: f64 = self.solve.iter().map(|r| r * r).sum();
        let pivot2 = variance + self.noise_variance - explained;
        if pivot2.is_nan() || pivot2 <= 0.0 {
            return Err(GpError::NotPositiveDefinite { pivot: j });
        }
        let pivot = crate::math::sqrt(pivot2);
        let start = self.rows.len();
        match candidate {
            Candidate::Grid(g) => self.rows.extend_from_slice(posterior.column(g)),
            Candidate::Point(_) => {
                let slot = slot.unwrap_or(0);
                let (rows, cross) = (&mut self.rows, &self.point_cross);
                rows.extend_from_slice(&cross[slot * m..(slot + 1) * m]);
            }
        }
        let (previous, new_row) = self.rows.split_at_mut(start);
        if j > 0 {
            // u_j = (Sigma(G, c_j) - U^T r) / pivot, with U^T the m x j matrix of earlier rows.
            matmul(
                MatMut::from_column_major_slice_mut(new_row, m, 1),
                Accum::Add,
                MatRef::from_column_major_slice(previous, m, j),
                MatRef::from_column_major_slice(&self.solve, j, 1),
                -1.0,
                Par::Seq,
            );
        }
        let inverse = 1.0 / pivot;
        for out in new_row.iter_mut() {
            *out *= inverse;
        }
        let norm2 = match self.gain_points {
            None => ColRef::from_slice(new_row).squared_norm_l2(),
            Some(points) => new_row
                .iter()
                .zip(points)
                .filter(|&(_, &counted)| counted)
                .map(|(u, _)| u * u)
                .sum(),
        };
        self.factor.extend_from_slice(&self.solve);
        self.factor.push(pivot);
        self.candidates.push(candidate);
        if let Candidate::Point(_) = candidate {
            self.n_points += 1;
        }
        let gain = norm2 * posterior.output_scale2();
        self.total += gain;
        self.totals.push(self.total);
        Ok(gain)
    }

    /// Resets, adds the grid points `indices` in order and returns their total variance
    /// reduction (`O(k^2 m)` for `k` indices).
    pub fn reduction_of_grid_points(&mut self, indices: &[usize]) -> Result<f64, GpError> {
        self.reset();
        for &index in indices {
            self.add_grid_point(index)?;
        }
        Ok(self.total)
    }
}
