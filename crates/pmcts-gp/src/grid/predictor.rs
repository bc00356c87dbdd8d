//! [`PointPredictor`]: the posterior mean (and variance) of a [`GridPosterior`] at arbitrary
//! points, for maps of many cells: the mean weights are made once, then each block of points
//! costs one kernel fill and one matrix product.

use core::fmt;

use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Accum, MatMut, MatRef, Par};

use crate::error::GpError;
use crate::exact::check_prediction;
use crate::grid::{Conditioning, GridPosterior};
use crate::linalg::solve_lower_transpose_vector;
use crate::math;

/// Points per block: the kernel block (`n_centres x BLOCK` values) stays small while the
/// product against the weights and the triangular solves still run on many columns at once.
const BLOCK: usize = 256;

/// Posterior mean and latent variance of a [`GridPosterior`] at arbitrary points (a map),
/// made by [`GridPosterior::predictor`].
///
/// The mean is `k(x, centres) weights` in the GP's units, mapped back to target units:
/// the centres are the conditioning samples with weights `alpha = L^-T L^-1 y~` (exact back
/// end, `n` centres) or the inducing points with weights `L_uu^-T E[v]` (sparse back end, `M`
/// centres). The weights are made once, when the predictor is made (`O(n^2)` or `O(M^2)`), and
/// reflect every sample the posterior has absorbed, observations included. Then the mean costs
/// `O(n_centres)` per point and the variance `O(n_centres^2)`.
///
/// Points are processed in blocks of a few hundred (one kernel fill and one matrix product
/// per block, one scratch buffer per call, nothing allocated per point), single-threaded. The
/// predictor is `Sync`: for a large map, share `&PointPredictor` between threads and give each
/// a chunk of the points and of the outputs.
///
/// ```
/// use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
/// let gp = ExactGp::fit(kernel, 0.01, &[1.0, 1.0, 4.0, 2.0], 2, &[0.5, -0.2],
///                       FitOptions::default()).unwrap();
/// let grid: Vec<f64> = (0..25).flat_map(|i| [(i % 5) as f64, (i / 5) as f64]).collect();
/// let mut posterior = GridPosterior::new(&gp, &grid).unwrap();
/// posterior.observe_point(&[2.5, 3.5], 0.8).unwrap();
/// let predictor = posterior.predictor();
/// assert_eq!(predictor.n_centres(), 3);
/// let (mut mean, mut variance) = ([0.0; 2], [0.0; 2]);
/// predictor.mean_and_variance(&[2.5, 3.5, 9.0, 9.0], &mut mean, &mut variance).unwrap();
/// assert!((mean[0] - 0.8).abs() < 0.05 && variance[0] < 0.02);
/// assert!(mean[1].abs() < 1e-3 && (variance[1] - 1.0).abs() < 1e-3); // far away: the prior
/// ```
pub struct PointPredictor<'a> {
    posterior: &'a GridPosterior,
    n_centres: usize,
    /// The centres in the kernel's scaled coordinates (structure of arrays).
    scaled_centres: Vec<f64>,
    /// Mean weights, one per centre (GP units).
    weights: Vec<f64>,
}

impl fmt::Debug for PointPredictor<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PointPredictor")
            .field("sparse", &self.posterior.is_sparse())
            .field("n_centres", &self.n_centres)
            .field("dim", &self.posterior.dim)
            .finish_non_exhaustive()
    }
}

impl GridPosterior {
    /// A predictor of the posterior mean and variance at arbitrary points (for maps), with the
    /// mean weights made once: `O(n^2)` (exact back end, `n` conditioning samples) or
    /// `O(M^2)` (sparse back end, `M` inducing points). See [`PointPredictor`].
    pub fn predictor(&self) -> PointPredictor<'_> {
        let (scaled_centres, weights) = match &self.conditioning {
            Conditioning::Exact {
                points,
                factor,
                whitened,
                ..
            } => {
                let mut alpha = whitened.clone();
                if !alpha.is_empty() {
                    solve_lower_transpose_vector(factor.view(), &mut alpha, self.par);
                }
                (self.kernel.scaled_columns(points, self.dim), alpha)
            }
            Conditioning::Sparse(sparse) => {
                let mut weights = sparse.whitened_mean.clone();
                solve_lower_transpose_vector(sparse.kuu_factor.as_ref(), &mut weights, self.par);
                (sparse.scaled_inducing.clone(), weights)
            }
        };
        PointPredictor {
            posterior: self,
            n_centres: weights.len(),
            scaled_centres,
            weights,
        }
    }
}

impl PointPredictor<'_> {
    /// Number of centres the predictions sum over: the conditioning samples `n` (exact back
    /// end) or the inducing points `M` (sparse back end).
    pub fn n_centres(&self) -> usize {
        self.n_centres
    }

    /// Posterior mean (target units) at `points` (row-major, `t * dim` values) into `out`
    /// (`t` values): `O(n_centres)` per point.
    ///
    /// # Errors
    /// [`GpError::DimensionMismatch`] when `points` is not a whole number of points or `out`
    /// does not hold one value per point, [`GpError::NonFiniteInput`] naming the first point
    /// with a NaN or infinite coordinate. Nothing is written on error.
    pub fn mean(&self, points: &[f64], out: &mut [f64]) -> Result<(), GpError> {
        check_prediction(points, self.posterior.dim, &[out.len()])?;
        self.predict(points, out, None);
        Ok(())
    }

    /// Posterior mean and latent variance (both target units) at `points` (row-major,
    /// `t * dim` values) into `mean_out` and `variance_out` (`t` values each): the mean as
    /// [`PointPredictor::mean`], the variance `O(n^2)` per point (a triangular solve of each
    /// block against the exact factor) or `O(M^2)` (two against the sparse factors). Variances
    /// are clamped at zero.
    ///
    /// # Errors
    /// As [`PointPredictor::mean`], for either output buffer.
    pub fn mean_and_variance(
        &self,
        points: &[f64],
        mean_out: &mut [f64],
        variance_out: &mut [f64],
    ) -> Result<(), GpError> {
        check_prediction(
            points,
            self.posterior.dim,
            &[mean_out.len(), variance_out.len()],
        )?;
        self.predict(points, mean_out, Some(variance_out));
        Ok(())
    }

    /// Blocked evaluation of checked inputs.
    fn predict(&self, points: &[f64], mean_out: &mut [f64], mut variance_out: Option<&mut [f64]>) {
        let posterior = self.posterior;
        let n_centres = self.n_centres;
        let (offset, scale) = (posterior.y_offset, posterior.y_scale);
        let weights = MatRef::from_column_major_slice(&self.weights, n_centres, 1);
        posterior.kernel.for_each_cross_block(
            &self.scaled_centres,
            n_centres,
            points,
            posterior.dim,
            BLOCK,
            |start, count, block| {
                let means = &mut mean_out[start..start + count];
                if n_centres == 0 {
                    means.fill(0.0);
                } else {
                    matmul(
                        MatMut::from_column_major_slice_mut(means, count, 1),
                        Accum::Replace,
                        MatRef::from_column_major_slice(block, n_centres, count).transpose(),
                        weights,
                        1.0,
                        Par::Seq,
                    );
                }
                for mean in means.iter_mut() {
                    *mean = offset + scale * *mean;
                }
                if let Some(variance_out) = variance_out.as_deref_mut() {
                    self.variances(block, count, &mut variance_out[start..start + count]);
                }
            },
        );
    }

    /// Latent variances (target units) of a block of points from their kernel block
    /// `K(centres, points)` (`n_centres x count`, overwritten).
    fn variances(&self, block: &mut [f64], count: usize, out: &mut [f64]) {
        let posterior = self.posterior;
        let n_centres = self.n_centres;
        let prior = posterior.kernel.signal_variance();
        let scale2 = posterior.scale2();
        let squared_norm = |block: &[f64], j: usize| {
            let column = &block[j * n_centres..(j + 1) * n_centres];
            math::dot(column, column)
        };
        match &posterior.conditioning {
            Conditioning::Exact { factor, .. } => {
                if n_centres > 0 {
                    solve_lower_triangular_in_place(
                        factor.view(),
                        MatMut::from_column_major_slice_mut(block, n_centres, count),
                        Par::Seq,
                    );
                }
                for (j, out) in out.iter_mut().enumerate() {
                    *out = (prior - squared_norm(block, j)).max(0.0) * scale2;
                }
            }
            Conditioning::Sparse(sparse) => {
                // k(x, x) - a_x^T a_x + a_x^T B^-1 a_x, with a_x = L_uu^-1 k(Z, x); `out`
                // holds the first two terms between the two solves.
                solve_lower_triangular_in_place(
                    sparse.kuu_factor.as_ref(),
                    MatMut::from_column_major_slice_mut(block, n_centres, count),
                    Par::Seq,
                );
                for (j, out) in out.iter_mut().enumerate() {
                    *out = prior - squared_norm(block, j);
                }
                solve_lower_triangular_in_place(
                    sparse.b_factor.as_ref(),
                    MatMut::from_column_major_slice_mut(block, n_centres, count),
                    Par::Seq,
                );
                for (j, out) in out.iter_mut().enumerate() {
                    *out = (*out + squared_norm(block, j)).max(0.0) * scale2;
                }
            }
        }
    }
}
