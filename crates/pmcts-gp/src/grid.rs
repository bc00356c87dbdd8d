//! Posterior over a fixed evaluation grid ([`GridPosterior`]); its submodules hold the cheap
//! sequential conditioning scratch used inside the tree search ([`SequentialConditioner`],
//! `conditioner`), the sparse back end (`inducing`), the sample-mean offset (`offset`) and
//! fast posterior means and variances at arbitrary points for maps ([`PointPredictor`],
//! `predictor`).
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
use faer::{Accum, MatMut, MatRef, Par};

use crate::error::GpError;
use crate::exact::{ExactGp, check_noise, check_points};
use crate::kernel::Kernel;
use crate::linalg::{GrowableLower, solve_lower_vector};

mod conditioner;
mod inducing;
mod offset;
mod planned;
mod predictor;
mod rollback;
mod row_update;

pub use conditioner::{ConditionerSegment, ConditionerWork, SequentialConditioner};
use inducing::InducingConditioning;
use offset::{SampleMeanOffset, SampleMeanStep};
pub use planned::ConditionedCovariance;
pub use predictor::PointPredictor;
use rollback::ExactRollback;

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
/// A decision's samples go in one call, [`GridPosterior::observe_points`]: all or nothing, bit
/// for bit the posterior of observing them one at a time, and for the sparse back end cheaper
/// per sample (the samples share three of its four large streams).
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

/// Observations a [`GridPosterior::new`] has room for before its storage moves: a few
/// decisions' worth. The spare columns are allocated (not just reserved) so that clones keep
/// them.
const SPARE_OBSERVATIONS: usize = 64;

/// What both back ends of a [`GridPosterior`] start from: the kernel, the checked grid and
/// its kernel-scaled coordinates.
struct GridFrame {
    kernel: Kernel,
    dim: usize,
    par: Par,
    grid: Vec<f64>,
    scaled_grid: Vec<f64>,
    m: usize,
}

impl GridFrame {
    /// Checks the grid points `grid` (row-major, `dim` values each) and scales them for
    /// `kernel`.
    fn new(kernel: &Kernel, dim: usize, par: Par, grid: &[f64]) -> Result<Self, GpError> {
        let m = check_points(grid, dim)?;
        let kernel = kernel.clone();
        let scaled_grid = kernel.scaled_columns(grid, dim);
        Ok(GridFrame {
            kernel,
            dim,
            par,
            grid: grid.to_vec(),
            scaled_grid,
            m,
        })
    }

    /// The prior covariance `K(G, G)`, `m x m` column-major, lower triangle only (the upper
    /// one is zero until [`GridPosterior::assemble`] mirrors it).
    fn prior_covariance(&self) -> Vec<f64> {
        let m = self.m;
        let mut covariance = vec![0.0; m * m];
        self.kernel.fill_matrix_scaled(
            &self.scaled_grid,
            m,
            &self.scaled_grid,
            m,
            self.dim,
            &mut covariance,
            m,
            true,
        );
        covariance
    }

    /// `W = L^-1 K(X, G)`, `n x m` column-major, for the samples `X` of the exact GP `gp`.
    fn whitened_cross(&self, gp: &ExactGp) -> Vec<f64> {
        let (n, m, dim) = (gp.n_samples(), self.m, self.dim);
        let scaled_train = self.kernel.scaled_columns(gp.inputs(), dim);
        let mut w = vec![0.0; n * m];
        self.kernel.fill_matrix_scaled(
            &scaled_train,
            n,
            &self.scaled_grid,
            m,
            dim,
            &mut w,
            n,
            false,
        );
        if n > 0 {
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                gp.factor().view(),
                MatMut::from_column_major_slice_mut(&mut w, n, m),
                self.par,
            );
        }
        w
    }
}

impl GridPosterior {
    /// The posterior of `gp` over the grid points `grid` (row-major, `m * gp.dim()` values).
    /// Observations use the GP's noise variance plus its jitter, so that they match a refit.
    pub fn new(gp: &ExactGp, grid: &[f64]) -> Result<Self, GpError> {
        let frame = GridFrame::new(
            gp.kernel(),
            gp.dim(),
            gp.options().parallelism.to_par(),
            grid,
        )?;
        let (n, m) = (gp.n_samples(), frame.m);
        let w = frame.whitened_cross(gp);
        let mut covariance = frame.prior_covariance();
        let mut mean = vec![0.0; m];
        if n > 0 {
            subtract_gram(&mut covariance, &w, n, m, frame.par);
            let z = gp.whitened_targets();
            for (g, out) in mean.iter_mut().enumerate() {
                *out = w[g * n..(g + 1) * n]
                    .iter()
                    .zip(z)
                    .map(|(a, b)| a * b)
                    .sum();
            }
        }
        let cross = transpose_with_spare_columns(&w, n, m);
        let sample_mean = SampleMeanOffset::exact(gp, &w, m);
        let mut factor = gp.factor().clone();
        factor.reserve(n + SPARE_OBSERVATIONS);
        let conditioning = Conditioning::Exact {
            points: gp.inputs().to_vec(),
            factor,
            cross,
            whitened: gp.whitened_targets().to_vec(),
        };
        Ok(Self::assemble(
            frame,
            gp.noise_variance() + gp.jitter(),
            covariance,
            mean,
            gp.output_transform(),
            sample_mean,
            conditioning,
        ))
    }

    /// The posterior from what a back end computed over `frame`: the default noise variance of
    /// observations, the lower triangle of `Sigma` (mirrored here), the latent mean, the GP's
    /// `(offset, scale)`, the sample-mean state and the back end itself.
    fn assemble(
        frame: GridFrame,
        noise_variance: f64,
        mut covariance: Vec<f64>,
        mean: Vec<f64>,
        (y_offset, y_scale): (f64, f64),
        sample_mean: Option<SampleMeanOffset>,
        conditioning: Conditioning,
    ) -> Self {
        mirror_lower(&mut covariance, frame.m);
        GridPosterior {
            kernel: frame.kernel,
            dim: frame.dim,
            noise_variance,
            par: frame.par,
            grid: frame.grid,
            scaled_grid: frame.scaled_grid,
            m: frame.m,
            covariance,
            mean,
            y_offset,
            y_scale,
            sample_mean,
            conditioning,
        }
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
                let mut cross_column = self.column(index).to_vec();
                let sample = PreparedSample {
                    x: &point,
                    row: &whitened_row,
                    variance: self.covariance_entry(index, index),
                    direction: None,
                    value,
                    noise_variance,
                };
                self.absorb(sample, &mut cross_column)?;
                self.downdate_covariance(&cross_column);
                Ok(())
            }
            Conditioning::Sparse(sparse) => {
                let whitened = sparse.grid_column(index).to_vec();
                self.observe_inducing(&point, &whitened, &[value], noise_variance)
            }
        }
    }

    /// Observes `value` at an arbitrary point `x` (`dim` values) with the default noise.
    pub fn observe_point(&mut self, x: &[f64], value: f64) -> Result<(), GpError> {
        self.observe_point_with_noise(x, value, self.noise_variance)
    }

    /// Observes `value` at an arbitrary point with noise variance `noise_variance` (GP
    /// units): `O(n^2 + n m + m^2)` exact, `O(M^2 + M m + m^2)` sparse (which needs
    /// `noise_variance > 0`). [`GridPosterior::observe_points_with_noise`] with one sample.
    pub fn observe_point_with_noise(
        &mut self,
        x: &[f64],
        value: f64,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        self.observe_points_with_noise(x, core::slice::from_ref(&value), noise_variance)
    }

    /// Observes `values[i]` at point `i` of `x` (row-major, `dim` values each), in that order,
    /// with the default noise: [`GridPosterior::observe_points_with_noise`].
    pub fn observe_points(&mut self, x: &[f64], values: &[f64]) -> Result<(), GpError> {
        self.observe_points_with_noise(x, values, self.noise_variance)
    }

    /// Observes `values[i]` at point `i` of `x` (row-major, `dim` values each), in that order,
    /// with noise variance `noise_variance` (GP units; the sparse back end needs it positive):
    /// a decision's samples in one call.
    ///
    /// **Bit for bit the same as one [`GridPosterior::observe_point_with_noise`] per sample in
    /// order**: means, variances, covariances, the offset and everything later calls read
    /// (factors, whitened targets) come out with the same bits, so a caller may replay a batch
    /// one sample at a time, or the other way round.
    ///
    /// **All or nothing**: every sample is checked first (lengths, finite points and values,
    /// the noise, and for the sparse back end the magnitude bound of each factor update, which
    /// depends only on the samples before it); on an error nothing changes. The exact back end
    /// takes back the samples before one whose predictive variance plus noise is not
    /// positive.
    ///
    /// **Cost**: the exact back end absorbs the samples one after the other. The sparse back
    /// end shares the three large streams that do not depend on each other among the `k`
    /// samples: it whitens all `k` points against `L_uu` in one pass over its triangle
    /// (`M^2 / 2` values), updates the factor `L_B` of the inducing variables' precision in
    /// place and solves against it once per sample (in order: each update needs the one
    /// before), forms the `k` cross-covariances `A_G^T t_i` in one pass over the `M x m`
    /// whitened grid, and downdates the `m x m` covariance by all `k` samples in one pass.
    /// In bytes moved that is `O(k M^2 + M^2 + M m + m^2)` (the one-sample update's
    /// `O(M^2 + M m + m^2)` `k` times over for `L_B` alone), with the per-sample scalars and
    /// the `O(M + m)` mean updates in sample order.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] unless `x` holds `dim` values per value,
    /// [`GpError::NonFiniteInput`] / [`GpError::NonFiniteTarget`] naming the first bad sample
    /// of the batch, [`GpError::InvalidHyperparameter`] for the noise, and
    /// [`GpError::NotPositiveDefinite`] (its pivot the sample's place among all conditioning
    /// samples) for a sample the update cannot take.
    pub fn observe_points_with_noise(
        &mut self,
        x: &[f64],
        values: &[f64],
        noise_variance: f64,
    ) -> Result<(), GpError> {
        self.check_samples(x, values, noise_variance)?;
        if values.is_empty() {
            return Ok(());
        }
        match &self.conditioning {
            Conditioning::Exact { .. } => self.observe_exact_points(x, values, noise_variance),
            Conditioning::Sparse(sparse) => {
                let mut whitened = vec![0.0; sparse.n_inducing * values.len()];
                self.whiten_points(sparse, x, &mut whitened);
                self.observe_inducing(x, &whitened, values, noise_variance)
            }
        }
    }

    /// The checks of [`GridPosterior::observe_points_with_noise`] that need no back end.
    fn check_samples(&self, x: &[f64], values: &[f64], noise_variance: f64) -> Result<(), GpError> {
        GpError::check_length(self.dim * values.len(), x.len())?;
        check_points(x, self.dim)?;
        check_noise(noise_variance)?;
        match values.iter().position(|v| !v.is_finite()) {
            Some(index) => Err(GpError::NonFiniteTarget { index }),
            None => Ok(()),
        }
    }

    /// The exact back end's [`GridPosterior::observe_points_with_noise`]: each sample in turn
    /// through [`GridPosterior::posterior_at`] and [`GridPosterior::absorb`], then the
    /// covariance downdates in sample order (nothing in between reads the covariance, so the
    /// bits are those of one call per sample). A sample that fails takes the ones before it
    /// back out ([`ExactRollback`]).
    fn observe_exact_points(
        &mut self,
        x: &[f64],
        values: &[f64],
        noise_variance: f64,
    ) -> Result<(), GpError> {
        let m = self.m;
        let rollback = (values.len() > 1).then(|| ExactRollback::new(self));
        let mut cross_columns = vec![0.0; m * values.len()];
        let samples = x.chunks_exact(self.dim).zip(values);
        for ((point, &value), cross_column) in samples.zip(cross_columns.chunks_exact_mut(m)) {
            let mut row = vec![0.0; self.n_conditioning()];
            let variance = self.posterior_at(point, &mut row, cross_column);
            let sample = PreparedSample {
                x: point,
                row: &row,
                variance,
                direction: None,
                value,
                noise_variance,
            };
            if let Err(error) = self.absorb(sample, cross_column) {
                if let Some(rollback) = rollback {
                    rollback.restore(self);
                }
                return Err(error);
            }
        }
        for cross_column in cross_columns.chunks_exact(m) {
            self.downdate_covariance(cross_column);
        }
        Ok(())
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

    /// Conditions everything but the covariance on `sample` (see [`PreparedSample`]), given
    /// `cross_column = cov(f_G, f(x))` as the back end sees it, which it leaves scaled as the
    /// covariance downdate needs it (`Sigma(G, x) / pivot`, the downdate being the caller's:
    /// nothing here reads the covariance). On error nothing changes. The sparse back end has
    /// updated its factor before this ([`GridPosterior::observe_inducing`]), having checked
    /// what makes this fail.
    fn absorb(
        &mut self,
        sample: PreparedSample<'_>,
        cross_column: &mut [f64],
    ) -> Result<(), GpError> {
        let n = self.n_conditioning();
        let m = self.m;
        let pivot2 = sample.variance + sample.noise_variance;
        if pivot2.is_nan() || pivot2 <= 0.0 {
            return Err(GpError::NotPositiveDefinite { pivot: n });
        }
        let pivot = crate::math::sqrt(pivot2);
        let predicted = self.predicted_latent(sample.row);
        // The unit targets' prediction too, before the back end changes.
        let predicted_unit = (self.sample_mean.as_ref())
            .map(|offset| offset.predicted(sample.row, &self.conditioning));
        let standardised = (sample.value - self.y_offset) / self.y_scale;
        let z = (standardised - predicted) / pivot;
        for c in cross_column.iter_mut() {
            *c /= pivot;
        }
        for (mu, &w) in self.mean.iter_mut().zip(cross_column.iter()) {
            *mu += w * z;
        }
        match &mut self.conditioning {
            Conditioning::Exact {
                points,
                factor,
                cross,
                whitened,
            } => {
                extend_factor(factor, n, sample.row, pivot);
                push_cross_column(cross, cross_column, n, m);
                whitened.push(z);
                points.extend_from_slice(sample.x);
            }
            // (y~ - a^T E[v]) / (noise + q).
            Conditioning::Sparse(sparse) => {
                let direction = sample.direction.expect("the sparse back end's direction");
                sparse.commit_update(z / pivot, direction);
            }
        }
        if let Some(predicted_unit) = predicted_unit {
            let unit_innovation = (1.0 - predicted_unit) / pivot;
            let step = SampleMeanStep {
                cross_column,
                unit_innovation,
                value: sample.value,
                pivot,
                direction: sample.direction,
            };
            self.follow_sample_mean(step);
        }
        Ok(())
    }

    /// The latent prediction (standardised units) at a sample with row `row`, before it is
    /// absorbed.
    fn predicted_latent(&self, row: &[f64]) -> f64 {
        match &self.conditioning {
            Conditioning::Exact { whitened, .. } => {
                row.iter().zip(whitened.iter()).map(|(a, b)| a * b).sum()
            }
            Conditioning::Sparse(sparse) => crate::math::dot(row, &sparse.whitened_mean),
        }
    }

    /// `Sigma -= w w^T` (a rank-one downdate, faer's product) with `w = Sigma(G, x) / pivot`
    /// (`cross_column`): the exact back end's covariance update, after
    /// [`GridPosterior::absorb`].
    fn downdate_covariance(&mut self, cross_column: &[f64]) {
        let m = self.m;
        let w = MatRef::from_column_major_slice(cross_column, m, 1);
        matmul(
            MatMut::from_column_major_slice_mut(&mut self.covariance, m, m),
            Accum::Add,
            w,
            w.transpose(),
            -1.0,
            self.par,
        );
    }
}

/// One sample as a back end has prepared it for [`GridPosterior::absorb`].
struct PreparedSample<'a> {
    /// Its coordinates (`dim` values).
    x: &'a [f64],
    /// Its row: exact `L^-1 k(X, x)`; sparse `a = L_uu^-1 k(Z, x)`.
    row: &'a [f64],
    /// The predictive variance of `f(x)` before noise (GP units).
    variance: f64,
    /// Sparse: `t = B^-1 a`, `B` the precision before the sample; `None` exact.
    direction: Option<&'a [f64]>,
    /// The value observed (target units).
    value: f64,
    /// Its noise variance (GP units).
    noise_variance: f64,
}

/// `covariance -= W^T W` on the lower triangle of the `m x m` column-major `covariance`,
/// with `W` the `n x m` column-major `w`: `O(n m^2)`.
fn subtract_gram(covariance: &mut [f64], w: &[f64], n: usize, m: usize, par: Par) {
    let w_view = MatRef::from_column_major_slice(w, n, m);
    faer::linalg::matmul::triangular::matmul(
        MatMut::from_column_major_slice_mut(covariance, m, m),
        BlockStructure::TriangularLower,
        Accum::Add,
        w_view.transpose(),
        BlockStructure::Rectangular,
        w_view,
        BlockStructure::Rectangular,
        -1.0,
        par,
    );
}

/// `W^T` (`m x n` column-major) of the `n x m` column-major `w`, followed by
/// [`SPARE_OBSERVATIONS`] zero columns.
fn transpose_with_spare_columns(w: &[f64], n: usize, m: usize) -> Vec<f64> {
    let mut cross = vec![0.0; m * (n + SPARE_OBSERVATIONS)];
    for g in 0..m {
        for i in 0..n {
            cross[g + i * m] = w[i + g * n];
        }
    }
    cross
}

/// Extends the exact back end's factor `L` of order `n` by the row `[row, pivot]` (`row`
/// holds `n` values), with zeros above the new diagonal entry.
fn extend_factor(factor: &mut GrowableLower, n: usize, row: &[f64], pivot: f64) {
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
}

/// Writes `column` (`m` values) as column `n` of the exact back end's `W^T`, growing its
/// storage by an eighth (at least 16 columns) when it is full.
fn push_cross_column(cross: &mut Vec<f64>, column: &[f64], n: usize, m: usize) {
    if cross.len() < (n + 1) * m {
        let columns = (n + 1).max(n + n / 8 + 16);
        cross.resize(columns * m, 0.0);
    }
    cross[n * m..(n + 1) * m].copy_from_slice(column);
}

/// Copies the lower triangle of the `m x m` column-major `matrix` into its upper triangle.
fn mirror_lower(matrix: &mut [f64], m: usize) {
    for j in 0..m {
        for i in 0..j {
            matrix[i + j * m] = matrix[j + i * m];
        }
    }
}
