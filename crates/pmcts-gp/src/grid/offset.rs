//! A [`GridPosterior`] whose offset is the mean of its conditioning targets
//! ([`PriorMean::SampleMean`] without [`FitOptions::normalize_output`]): every observation
//! moves the offset, as adding the sample to the GP would, and [`SampleMeanOffset`] holds what
//! it takes to move it without a rebuild.
//!
//! The posterior mean is linear in the targets less the offset `m`: on the grid the latent
//! mean is `K(G, X) K_y^-1 (y - m 1)`. Conditioning unit targets alongside the real ones gives
//! `u = K(G, X) K_y^-1 1`, so moving the offset from `m` to `m'` subtracts `(m' - m) u` from
//! the latent mean, and likewise from the back end's whitened targets: `O(m + n)` per
//! observation for the exact back end, `O(m + M)` for the sparse one. The covariance does
//! not depend on the targets.

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

use crate::exact::{ExactGp, FitOptions, PriorMean};
use crate::grid::{Conditioning, GridPosterior};
use crate::linalg::{solve_lower_transpose_vector, solve_lower_vector};
use crate::math;
use crate::sparse::SparseGp;

/// What a [`GridPosterior`] keeps to follow a sample-mean offset (see the module docs).
#[derive(Clone, Debug)]
pub(super) struct SampleMeanOffset {
    /// Sum of the conditioning targets: the GP's samples and the observations since.
    target_sum: f64,
    /// `u = K(G, X) K_y^-1 1`: the latent grid mean that unit targets give (GP units).
    unit_mean: Vec<f64>,
    /// Exact back end: the unit targets' whitened state `L^-1 1`, one value per conditioning
    /// sample. Empty for the sparse back end.
    unit_whitened: Vec<f64>,
    /// Sparse back end: `E_1[v] = B^-1 sum_i a_i / noise_i`, the posterior mean of the
    /// whitened inducing variables that unit targets give, moved by Sherman-Morrison with each
    /// observation. Empty for the exact back end.
    unit_inducing_mean: Vec<f64>,
}

/// True when a posterior built with `options` follows a sample-mean offset. With
/// standardisation the offset and the scale stay as they were when it was built.
fn follows_sample_mean(options: &FitOptions) -> bool {
    options.prior_mean == PriorMean::SampleMean && !options.normalize_output
}

impl SampleMeanOffset {
    /// For the exact back end built from `gp`, with `w = L^-1 K(X, G)` (`n x m`,
    /// column-major); `None` unless `gp`'s offset follows the sample mean.
    pub(super) fn exact(gp: &ExactGp, w: &[f64], m: usize) -> Option<Self> {
        if !follows_sample_mean(gp.options()) {
            return None;
        }
        let unit_whitened = gp.whitened_ones().to_vec();
        let n = unit_whitened.len();
        let unit_mean = (0..m)
            .map(|g| math::dot(&w[g * n..(g + 1) * n], &unit_whitened))
            .collect();
        Some(SampleMeanOffset {
            target_sum: gp.targets().iter().sum(),
            unit_mean,
            unit_whitened,
            unit_inducing_mean: Vec::new(),
        })
    }

    /// For the sparse back end built from `gp`, with its factors `L_uu` and `L_B` and
    /// `A_G = L_uu^-1 K(Z, G)` (`M x m`, column-major); `None` unless `gp`'s offset follows
    /// the sample mean. `O(M^2 + m M)`.
    pub(super) fn sparse(
        gp: &SparseGp,
        kuu_factor: MatRef<'_, f64>,
        b_factor: MatRef<'_, f64>,
        grid_whitened: &[f64],
        m: usize,
        par: Par,
    ) -> Option<Self> {
        if !follows_sample_mean(gp.options()) {
            return None;
        }
        let n_inducing = kuu_factor.nrows();
        // sum_i a_i / noise = L_uu^-1 K(Z, X) 1 / noise.
        let mut unit_whitened = gp.kernel_column_sum().to_vec();
        solve_lower_vector(kuu_factor, &mut unit_whitened, par);
        let inverse_noise = 1.0 / gp.noise_variance();
        for value in unit_whitened.iter_mut() {
            *value *= inverse_noise;
        }
        let unit_inducing_mean = inducing_mean(b_factor, &unit_whitened, par);
        let mut unit_mean = vec![0.0; m];
        matmul(
            MatMut::from_column_major_slice_mut(&mut unit_mean, m, 1),
            Accum::Replace,
            MatRef::from_column_major_slice(grid_whitened, n_inducing, m).transpose(),
            MatRef::from_column_major_slice(&unit_inducing_mean, n_inducing, 1),
            1.0,
            par,
        );
        Some(SampleMeanOffset {
            target_sum: gp.target_sum(),
            unit_mean,
            unit_whitened: Vec::new(),
            unit_inducing_mean,
        })
    }

    /// What the unit targets predict at a new sample whose row is `row` (exact:
    /// `L^-1 k(X, x)`; sparse: `a_x`), before the sample is absorbed.
    pub(super) fn predicted(&self, row: &[f64], conditioning: &Conditioning) -> f64 {
        match conditioning {
            Conditioning::Exact { .. } => math::dot(row, &self.unit_whitened),
            Conditioning::Sparse(_) => math::dot(row, &self.unit_inducing_mean),
        }
    }
}

/// `B^-1 information` by two triangular solves against `L_B`.
fn inducing_mean(b_factor: MatRef<'_, f64>, information: &[f64], par: Par) -> Vec<f64> {
    let mut mean = information.to_vec();
    solve_lower_vector(b_factor, &mut mean, par);
    solve_lower_transpose_vector(b_factor, &mut mean, par);
    mean
}

/// What [`GridPosterior::follow_sample_mean`] needs of a sample the back end has absorbed.
pub(super) struct SampleMeanStep<'a> {
    /// The grid's `Sigma(G, x) / pivot`.
    pub(super) cross_column: &'a [f64],
    /// The unit target's whitened residual `(1 - predicted) / pivot`.
    pub(super) unit_innovation: f64,
    /// The value observed (target units, which are GP units here).
    pub(super) value: f64,
    /// `pivot^2` is the sample's predictive variance with noise.
    pub(super) pivot: f64,
    /// Sparse back end: the direction `t = B^-1 a` of the sample's factor update (`B` before
    /// it); `None` for the exact one.
    pub(super) direction: Option<&'a [f64]>,
}

impl GridPosterior {
    /// After the back end absorbed the sample of `step`: conditions the unit targets on it
    /// too, then moves the offset to the new sample mean. Does nothing unless the offset
    /// follows the sample mean.
    ///
    /// The sparse back end moves `E_1[v]` by Sherman-Morrison with the direction `t = B^-1 a`
    /// of its factor update: `E_1' = E_1 + t (1 - a^T E_1) / (noise + q)`, `O(M)`.
    pub(super) fn follow_sample_mean(&mut self, step: SampleMeanStep<'_>) {
        let n_samples = self.n_conditioning();
        let Some(offset) = self.sample_mean.as_mut() else {
            return;
        };
        let unit_innovation = step.unit_innovation;
        for (u, &w) in offset.unit_mean.iter_mut().zip(step.cross_column) {
            *u += w * unit_innovation;
        }
        match &self.conditioning {
            Conditioning::Exact { .. } => offset.unit_whitened.push(unit_innovation),
            Conditioning::Sparse(_) => {
                let weight = unit_innovation / step.pivot;
                let direction = step.direction.expect("the sparse back end's direction");
                for (mean, &t) in offset.unit_inducing_mean.iter_mut().zip(direction) {
                    *mean += t * weight;
                }
            }
        }
        offset.target_sum += step.value;
        // The scale is 1 here (no standardisation), so the shift is in GP units too.
        let next = offset.target_sum / n_samples as f64;
        let shift = next - self.y_offset;
        self.y_offset = next;
        for (mean, &u) in self.mean.iter_mut().zip(&offset.unit_mean) {
            *mean -= shift * u;
        }
        match &mut self.conditioning {
            Conditioning::Exact { whitened, .. } => {
                for (z, &unit) in whitened.iter_mut().zip(&offset.unit_whitened) {
                    *z -= shift * unit;
                }
            }
            Conditioning::Sparse(sparse) => sparse.shift_targets(shift, &offset.unit_inducing_mean),
        }
    }
}
