//! [`ConditionedCovariance`]: a [`GridPosterior`]'s covariance further conditioned on
//! observations whose places are known but whose values are not (yet): the samples a teammate
//! has announced it will take.
//!
//! A GP's posterior covariance depends on where it was observed, never on what was read there,
//! so conditioning on a planned sample is exact for the variance while it leaves the mean
//! alone: `Sigma' = Sigma - Sigma(G, P) (Sigma(P, P) + N)^-1 Sigma(P, G)` for the planned grid
//! points `P`. A [`SequentialConditioner`] made over it
//! ([`SequentialConditioner::over_planned`]) then scores a trajectory's variance reduction
//! given both the samples taken and the ones planned.

use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::error::GpError;
use crate::exact::check_noise;
use crate::grid::{GridPosterior, SequentialConditioner};

/// The covariance of a [`GridPosterior`] over its `m` grid points, conditioned on planned
/// observations at some of them, built by [`GridPosterior::condition_covariance`]: places known,
/// values not (a teammate's announced samples). A GP's posterior covariance depends only on
/// where it was observed, so this is exact for the variance and leaves the mean alone.
///
/// It keeps its `m x m` storage between builds, so a planner that rebuilds it every decision
/// allocates once.
///
/// ```
/// use pmcts_gp::{ConditionedCovariance, ExactGp, FitOptions, GridPosterior, Kernel, KernelKind};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.5).unwrap();
/// let gp = ExactGp::fit(kernel, 0.01, &[0.0, 0.0], 2, &[0.1], FitOptions::default()).unwrap();
/// let grid: Vec<f64> = (0..100).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
/// let posterior = GridPosterior::new(&gp, &grid).unwrap();
/// let mut planned = ConditionedCovariance::default();
/// // A teammate will sample cells 44 and 45.
/// posterior.condition_covariance(&[44, 45], posterior.noise_variance(), &mut planned).unwrap();
/// assert!(planned.variance(44) < posterior.variance(44));
/// assert!(planned.total_variance() < posterior.total_variance());
/// ```
#[derive(Clone, Debug, Default)]
pub struct ConditionedCovariance {
    m: usize,
    /// `Sigma'`, `m x m` column-major, both triangles (latent, standardised units).
    covariance: Vec<f64>,
    /// The output scale squared of the posterior it was built from.
    scale2: f64,
    /// The planned grid points, in the order conditioned on.
    cells: Vec<usize>,
}

impl ConditionedCovariance {
    /// Number of grid points (0 before the first build).
    pub fn n_points(&self) -> usize {
        self.m
    }

    /// The planned grid points it is conditioned on.
    pub fn cells(&self) -> &[usize] {
        &self.cells
    }

    /// Conditioned variance of the latent field at grid point `index`, target units.
    ///
    /// # Panics
    /// If `index >= n_points()`.
    pub fn variance(&self, index: usize) -> f64 {
        self.covariance[index * (self.m + 1)].max(0.0) * self.scale2
    }

    /// Conditioned standard deviations at every grid point, into `out` (`m` values).
    pub fn std_devs(&self, out: &mut [f64]) {
        for (i, o) in out.iter_mut().enumerate().take(self.m) {
            *o = crate::math::sqrt(self.variance(i));
        }
    }

    /// Sum of the conditioned variances over the grid points.
    pub fn total_variance(&self) -> f64 {
        (0..self.m).map(|i| self.variance(i)).sum()
    }

    /// The conditioned covariance, column-major (standardised units).
    pub(crate) fn values(&self) -> &[f64] {
        &self.covariance
    }
}

impl GridPosterior {
    /// Writes into `out` this posterior's covariance conditioned on noisy observations (noise
    /// variance `noise_variance`, GP units as [`GridPosterior::noise_variance`]) at the grid
    /// points `cells`, whose values are unknown: exact for the variance (see
    /// [`ConditionedCovariance`]). A cell may repeat (two planned samples in one cell). Costs
    /// `O(k^2 m + k m^2)` for `k` cells over `m` grid points; with no cell it is a copy of the
    /// covariance.
    ///
    /// # Errors
    /// [`GpError::IndexOutOfRange`] for a cell outside the grid,
    /// [`GpError::InvalidHyperparameter`] for a noise variance that is negative or not finite,
    /// and
    /// [`GpError::NotPositiveDefinite`] if the planned block cannot be factorised; `out` is
    /// then unchanged.
    pub fn condition_covariance(
        &self,
        cells: &[usize],
        noise_variance: f64,
        out: &mut ConditionedCovariance,
    ) -> Result<(), GpError> {
        check_noise(noise_variance)?;
        let m = self.m;
        let mut conditioner = SequentialConditioner::with_capacity(self, cells.len());
        conditioner.set_noise_variance(noise_variance)?;
        for &cell in cells {
            conditioner.add_grid_point(cell)?;
        }
        out.m = m;
        out.scale2 = self.scale2();
        out.cells.clear();
        out.cells.extend_from_slice(cells);
        out.covariance.clear();
        out.covariance.extend_from_slice(&self.covariance);
        let k = cells.len();
        if k > 0 {
            // Sigma' = Sigma - U^T U, with the rows u_j of U as the columns of an m x k matrix.
            let rows = MatRef::from_column_major_slice(&conditioner.rows()[..k * m], m, k);
            matmul(
                MatMut::from_column_major_slice_mut(&mut out.covariance, m, m),
                Accum::Add,
                rows,
                rows.transpose(),
                -1.0,
                Par::Seq,
            );
        }
        Ok(())
    }
}
