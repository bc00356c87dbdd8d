//! Sparse variational GP regression (VFE / SGPR, Titsias 2009) with `M` inducing points: the
//! collapsed evidence lower bound and its gradient, predictions and streaming updates at
//! `O(M^2)` per sample. The inducing points are chosen in `selection` (greedy conditional
//! variance or k-means++).

use alloc::vec;
use alloc::vec::Vec;

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self as triangular_matmul, BlockStructure};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatMut, MatRef, Par};
use rand_core::RngCore;

use crate::error::GpError;
use crate::exact::{
    FitOptions, PredictiveVariance, check_noise, check_points, check_prediction, check_targets,
};
use crate::kernel::Kernel;
use crate::linalg::{cholesky_lower_in_place, solve_lower_transpose_vector, solve_lower_vector};
use crate::math;
use crate::optimize::{self, HyperparameterFit, HyperparameterSearch, MarginalLikelihood};

mod persistent;
mod selection;

pub use persistent::{InducingUpdate, NEIGHBOUR_CORRELATION, update_inducing_points};
pub use selection::{InducingSelection, select_inducing_points};

/// Configuration of a sparse model.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SparseConfig {
    /// Number of inducing points `M` (all inputs are used when `M >= n`).
    pub n_inducing: usize,
    /// How the inducing points are chosen.
    pub selection: InducingSelection,
}

impl Default for SparseConfig {
    fn default() -> Self {
        SparseConfig {
            n_inducing: 256,
            selection: InducingSelection::KMeansPlusPlus {
                lloyd_iterations: 0,
            },
        }
    }
}

/// Data are processed in blocks of this many samples to bound scratch memory.
const BLOCK: usize = 2048;

/// Sparse GP regression with fixed inducing points `Z` (VFE / SGPR, Titsias 2009).
///
/// With `L` the Cholesky factor of `K(Z, Z)` and `A = L^-1 K(Z, X)`, the model keeps the
/// sufficient statistics `T = A A^T`, `K(Z, X) y`, `K(Z, X) 1`, `sum y` and `sum y^2`,
/// together with `L` and the Cholesky factor of `B = I + T / noise` (as in GPflow's SGPR,
/// `B` is formed from a Gram matrix, which keeps it positive definite when `K(Z, Z)` is
/// badly conditioned). A new sample updates them in `O(M^2)` (a rank-one Cholesky update of
/// `B`), so streaming needs no refit; the offset of the targets (the prior mean,
/// [`FitOptions::prior_mean`], or the standardisation, when on) is recomputed exactly from
/// the sums, since `K(Z, X) (y - offset) = K(Z, X) y - offset K(Z, X) 1`. With `Z = X` it
/// reproduces the exact GP.
///
/// ```
/// use pmcts_gp::{FitOptions, InducingSelection, Kernel, KernelKind, PredictiveVariance,
///                SparseConfig, SparseGp};
/// use rand_chacha::{ChaCha8Rng, rand_core::SeedableRng};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 1.0).unwrap();
/// let x: Vec<f64> = (0..400).flat_map(|i| [(i % 20) as f64 * 0.5, (i / 20) as f64 * 0.5]).collect();
/// let y: Vec<f64> = x.chunks(2).map(|p| (0.5 * p[0]).sin() + 0.1 * p[1]).collect();
/// let config = SparseConfig { n_inducing: 40,
///                             selection: InducingSelection::KMeansPlusPlus { lloyd_iterations: 2 } };
/// let mut rng = ChaCha8Rng::seed_from_u64(7);
/// let mut gp = SparseGp::fit(kernel, 0.01, &x, 2, &y, &config, FitOptions::default(), &mut rng).unwrap();
/// gp.add_samples(&[2.25, 2.25], &[(0.5f64 * 2.25).sin() + 0.225]).unwrap(); // O(M^2)
/// let (mut mean, mut var) = ([0.0], [0.0]);
/// gp.predict(&[3.0, 3.0], &mut mean, &mut var, PredictiveVariance::Latent).unwrap();
/// assert!((mean[0] - ((1.5f64).sin() + 0.3)).abs() < 0.05);
/// ```
#[derive(Clone, Debug)]
pub struct SparseGp {
    kernel: Kernel,
    noise_variance: f64,
    dim: usize,
    options: FitOptions,
    inducing: Vec<f64>,
    n_inducing: usize,
    x: Vec<f64>,
    y: Vec<f64>,
    /// Cholesky factor of `K(Z, Z) + jitter I`.
    kuu_factor: Mat<f64>,
    jitter: f64,
    /// `T = A A^T` with `A = L^-1 K(Z, X)` (full symmetric), i.e. `L^-1 Phi L^-T` for
    /// `Phi = K(Z, X) K(X, Z)`. Accumulated as a Gram matrix, so it stays positive
    /// semidefinite in floating point even when `K(Z, Z)` is badly conditioned.
    whitened_gram: Mat<f64>,
    /// Cholesky factor of `B = I + L^-1 Phi L^-T / noise`.
    b_factor: Mat<f64>,
    sum_ky: Vec<f64>,
    sum_k: Vec<f64>,
    sum_y: f64,
    sum_y2: f64,
    /// `tr K(X, X)`.
    trace_kff: f64,
    /// `tr(K(Z, Z)^-1 Phi)`.
    trace_q: f64,
    y_offset: f64,
    y_scale: f64,
    /// `c = L_B^-1 L^-1 K(Z, X) y~ / noise`.
    c: Vec<f64>,
    /// Mean weights `L^-T L_B^-T c`: the predictive mean is `K(x, Z) mean_weights`.
    mean_weights: Vec<f64>,
}

impl SparseGp {
    /// Chooses inducing points with `config` and `rng`, then fits.
    #[allow(clippy::too_many_arguments)]
    pub fn fit<R: RngCore + ?Sized>(
        kernel: Kernel,
        noise_variance: f64,
        x: &[f64],
        dim: usize,
        y: &[f64],
        config: &SparseConfig,
        options: FitOptions,
        rng: &mut R,
    ) -> Result<Self, GpError> {
        let inducing =
            select_inducing_points(&kernel, x, dim, config.n_inducing, config.selection, rng)?;
        Self::with_inducing(kernel, noise_variance, x, dim, y, &inducing, options)
    }

    /// Fits with the given inducing points (row-major, dimension `dim`).
    pub fn with_inducing(
        kernel: Kernel,
        noise_variance: f64,
        x: &[f64],
        dim: usize,
        y: &[f64],
        inducing: &[f64],
        options: FitOptions,
    ) -> Result<Self, GpError> {
        kernel.validate()?;
        kernel.check_dim(dim)?;
        check_noise(noise_variance)?;
        options.validate()?;
        if noise_variance <= 0.0 {
            return Err(GpError::InvalidHyperparameter {
                which: crate::error::Hyperparameter::NoiseVariance,
                value: noise_variance,
            });
        }
        let n = check_points(x, dim)?;
        check_targets(y, n)?;
        let n_inducing = check_points(inducing, dim)?;
        if n_inducing == 0 {
            return Err(GpError::InvalidConfig {
                setting: "n_inducing",
                value: 0.0,
            });
        }
        let mut gp = SparseGp {
            kernel,
            noise_variance,
            dim,
            options,
            inducing: inducing.to_vec(),
            n_inducing,
            x: x.to_vec(),
            y: y.to_vec(),
            kuu_factor: Mat::zeros(n_inducing, n_inducing),
            jitter: 0.0,
            whitened_gram: Mat::zeros(n_inducing, n_inducing),
            b_factor: Mat::zeros(n_inducing, n_inducing),
            sum_ky: vec![0.0; n_inducing],
            sum_k: vec![0.0; n_inducing],
            sum_y: 0.0,
            sum_y2: 0.0,
            trace_kff: 0.0,
            trace_q: 0.0,
            y_offset: 0.0,
            y_scale: 1.0,
            c: vec![0.0; n_inducing],
            mean_weights: vec![0.0; n_inducing],
        };
        gp.refit()?;
        Ok(gp)
    }

    pub(crate) fn par(&self) -> Par {
        self.options.parallelism.to_par()
    }

    /// Cholesky factor `L` of `K(Z, Z) + jitter I`.
    pub(crate) fn kuu_factor(&self) -> MatRef<'_, f64> {
        self.kuu_factor.as_ref()
    }

    /// Cholesky factor of `B = I + A A^T / noise`, `A = L^-1 K(Z, X)`.
    pub(crate) fn b_factor(&self) -> MatRef<'_, f64> {
        self.b_factor.as_ref()
    }

    /// `c = L_B^-1 A y~ / noise`: the posterior mean of the whitened inducing variables
    /// `v = L^-1 u` is `L_B^-T c`.
    pub(crate) fn whitened_data(&self) -> &[f64] {
        &self.c
    }

    /// Mean weights `L^-T L_B^-T c`: the latent mean at `x` is `K(x, Z)` times them.
    pub(crate) fn mean_weights(&self) -> &[f64] {
        &self.mean_weights
    }

    /// `(offset, scale)` of the targets, as they are now: the model is fitted to
    /// `y~ = (y - offset) / scale` and predicts `offset + scale * latent mean` (as
    /// [`crate::ExactGp::output_transform`]). The offset is the prior mean
    /// ([`FitOptions::prior_mean`]; the sample mean with [`FitOptions::normalize_output`]).
    pub fn output_transform(&self) -> (f64, f64) {
        (self.y_offset, self.y_scale)
    }

    /// The fit options.
    pub fn options(&self) -> &FitOptions {
        &self.options
    }

    /// `K(Z, X) 1`, the sum of the kernel columns of the samples (`M` values).
    pub(crate) fn kernel_column_sum(&self) -> &[f64] {
        &self.sum_k
    }

    /// The sum of the targets.
    pub(crate) fn target_sum(&self) -> f64 {
        self.sum_y
    }

    /// Recomputes everything from the stored data (after a hyperparameter change).
    fn refit(&mut self) -> Result<(), GpError> {
        let n = self.y.len();
        let scaled_z = self.kernel.scaled_columns(&self.inducing, self.dim);
        self.factor_kuu(&scaled_z)?;
        self.accumulate_statistics(&scaled_z);
        self.sum_y = self.y.iter().sum();
        self.sum_y2 = self.y.iter().map(|v| v * v).sum();
        self.trace_kff = n as f64 * self.kernel.signal_variance();
        self.refactor_b()?;
        self.update_weights();
        Ok(())
    }

    /// `L` and the jitter: the Cholesky factor of `K(Z, Z) + jitter I` (`scaled_z` are the
    /// inducing points' scaled coordinates), first without jitter, then with
    /// `initial_jitter` times the signal variance and ten times more per attempt up to
    /// `max_jitter` times it. On error nothing changes.
    fn factor_kuu(&mut self, scaled_z: &[f64]) -> Result<(), GpError> {
        let m = self.n_inducing;
        let par = self.par();
        let mut kuu = vec![0.0; m * m];
        self.kernel
            .fill_matrix_scaled(scaled_z, m, scaled_z, m, self.dim, &mut kuu, m, true);
        let scale = self.kernel.signal_variance();
        let mut jitter = 0.0;
        loop {
            let mut factor = Mat::from_fn(m, m, |i, j| {
                if i >= j {
                    kuu[i + j * m] + if i == j { jitter } else { 0.0 }
                } else {
                    0.0
                }
            });
            match cholesky_lower_in_place(factor.as_mut(), par) {
                Ok(()) => {
                    self.kuu_factor = factor;
                    self.jitter = jitter;
                    return Ok(());
                }
                Err(pivot) => {
                    jitter = if jitter == 0.0 {
                        self.options.initial_jitter * scale
                    } else {
                        jitter * 10.0
                    };
                    if jitter > self.options.max_jitter * scale * (1.0 + 1e-12) {
                        return Err(GpError::NotPositiveDefinite { pivot });
                    }
                }
            }
        }
    }

    /// The sufficient statistics of the samples over blocks of them: `T = A A^T` (both
    /// triangles), `K(Z, X) y` and `K(Z, X) 1`, with `L` already factored.
    fn accumulate_statistics(&mut self, scaled_z: &[f64]) {
        let m = self.n_inducing;
        let par = self.par();
        self.whitened_gram = Mat::zeros(m, m);
        self.sum_ky.fill(0.0);
        self.sum_k.fill(0.0);
        self.kernel.for_each_cross_block(
            scaled_z,
            m,
            &self.x,
            self.dim,
            BLOCK,
            |start, count, block| {
                for (j, &yj) in self.y[start..start + count].iter().enumerate() {
                    let column = &block[j * m..(j + 1) * m];
                    accumulate(&mut self.sum_ky, &mut self.sum_k, column, yj);
                }
                // A_b = L^-1 K(Z, X_b); T += A_b A_b^T.
                solve_lower_triangular_in_place(
                    self.kuu_factor.as_ref(),
                    MatMut::from_column_major_slice_mut(block, m, count),
                    par,
                );
                let kub = MatRef::from_column_major_slice(block, m, count);
                triangular_matmul::matmul(
                    self.whitened_gram.as_mut(),
                    BlockStructure::TriangularLower,
                    Accum::Add,
                    kub,
                    BlockStructure::Rectangular,
                    kub.transpose(),
                    BlockStructure::Rectangular,
                    1.0,
                    par,
                );
            },
        );
        for j in 0..m {
            for i in 0..j {
                self.whitened_gram[(i, j)] = self.whitened_gram[(j, i)];
            }
        }
    }

    /// `B = I + T / noise`, its factor, and `tr(K^-1 Phi) = tr(T)`.
    fn refactor_b(&mut self) -> Result<(), GpError> {
        let m = self.n_inducing;
        let par = self.par();
        let t = &self.whitened_gram;
        self.trace_q = (0..m).map(|i| t[(i, i)]).sum();
        let inverse_noise = 1.0 / self.noise_variance;
        let mut b = Mat::from_fn(m, m, |i, j| {
            if i >= j {
                let v = 0.5 * (t[(i, j)] + t[(j, i)]) * inverse_noise;
                if i == j { v + 1.0 } else { v }
            } else {
                0.0
            }
        });
        cholesky_lower_in_place(b.as_mut(), par)
            .map_err(|pivot| GpError::NotPositiveDefinite { pivot })?;
        self.b_factor = b;
        Ok(())
    }

    /// Offset (prior mean or standardisation), scale, `c` and the mean weights from the sums
    /// (`O(M^2)`).
    fn update_weights(&mut self) {
        let n = self.y.len();
        let (offset, scale) = if self.options.normalize_output && n > 0 {
            let mean = self.sum_y / n as f64;
            let variance = (self.sum_y2 / n as f64 - mean * mean).max(0.0);
            let std = math::sqrt(variance);
            (mean, if std > 0.0 { std } else { 1.0 })
        } else {
            // Without samples a normalising model has offset 0, as `PriorMean::SampleMean`.
            (self.options.prior_mean.offset(self.sum_y, n), 1.0)
        };
        self.y_offset = offset;
        self.y_scale = scale;
        let par = self.par();
        let factor = 1.0 / (scale * self.noise_variance);
        for u in 0..self.n_inducing {
            self.c[u] = (self.sum_ky[u] - offset * self.sum_k[u]) * factor;
        }
        solve_lower_vector(self.kuu_factor.as_ref(), &mut self.c, par);
        solve_lower_vector(self.b_factor.as_ref(), &mut self.c, par);
        self.mean_weights.copy_from_slice(&self.c);
        solve_lower_transpose_vector(self.b_factor.as_ref(), &mut self.mean_weights, par);
        solve_lower_transpose_vector(self.kuu_factor.as_ref(), &mut self.mean_weights, par);
    }

    /// `y~^T y~` of the targets less the offset, over the scale.
    fn standardised_norm2(&self) -> f64 {
        let n = self.y.len() as f64;
        let (mu, s) = (self.y_offset, self.y_scale);
        ((self.sum_y2 - 2.0 * mu * self.sum_y + n * mu * mu) / (s * s)).max(0.0)
    }

    /// Number of samples.
    pub fn n_samples(&self) -> usize {
        self.y.len()
    }

    /// Number of inducing points `M`.
    pub fn n_inducing(&self) -> usize {
        self.n_inducing
    }

    /// The inducing points, row-major.
    pub fn inducing_points(&self) -> &[f64] {
        &self.inducing
    }

    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The kernel.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// The noise variance.
    pub fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// Jitter added to `K(Z, Z)`.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Streams `k` new samples into the model: `O(M^2)` each (rank-one updates of `Phi` and
    /// of the factor of `B`), then `O(M^2)` to refresh the mean weights.
    pub fn add_samples(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
        let k = check_points(x, self.dim)?;
        check_targets(y, k)?;
        let m = self.n_inducing;
        let dim = self.dim;
        let par = self.par();
        let mut column = vec![0.0; m];
        let mut whitened = vec![0.0; m];
        let inverse_noise_sqrt = 1.0 / math::sqrt(self.noise_variance);
        let mut broken = false;
        for (i, &yi) in y.iter().enumerate() {
            let xi = &x[i * dim..(i + 1) * dim];
            for (u, c) in column.iter_mut().enumerate() {
                *c = self
                    .kernel
                    .evaluate(&self.inducing[u * dim..(u + 1) * dim], xi);
            }
            whitened.copy_from_slice(&column);
            solve_lower_vector(self.kuu_factor.as_ref(), &mut whitened, par);
            let a = MatRef::from_column_major_slice(&whitened, m, 1);
            matmul(
                self.whitened_gram.as_mut(),
                Accum::Add,
                a,
                a.transpose(),
                1.0,
                par,
            );
            self.trace_q += whitened.iter().map(|v| v * v).sum::<f64>();
            for v in whitened.iter_mut() {
                *v *= inverse_noise_sqrt;
            }
            let mut weight = [1.0];
            let update = faer::linalg::cholesky::llt::update::rank_r_update_clobber(
                self.b_factor.as_mut(),
                MatMut::from_column_major_slice_mut(&mut whitened, m, 1),
                faer::diag::DiagMut::from_slice_mut(&mut weight),
            );
            accumulate(&mut self.sum_ky, &mut self.sum_k, &column, yi);
            self.sum_y += yi;
            self.sum_y2 += yi * yi;
            self.trace_kff += self.kernel.signal_variance();
            if update.is_err() {
                // Rounding broke the rank-one update; rebuild from the stored samples.
                broken = true;
            }
        }
        self.x.extend_from_slice(x);
        self.y.extend_from_slice(y);
        if broken {
            return self.refit();
        }
        self.update_weights();
        Ok(())
    }

    /// Predictive mean and variance at `x_test` (row-major), into caller buffers:
    /// `O(M)` per point for the mean and `O(M^2)` for the variance.
    pub fn predict(
        &self,
        x_test: &[f64],
        mean_out: &mut [f64],
        variance_out: &mut [f64],
        variance: PredictiveVariance,
    ) -> Result<(), GpError> {
        let t = check_prediction(x_test, self.dim, &[mean_out.len(), variance_out.len()])?;
        let m = self.n_inducing;
        let dim = self.dim;
        let par = self.par();
        let scaled_z = self.kernel.scaled_columns(&self.inducing, dim);
        let noise = match variance {
            PredictiveVariance::Latent => 0.0,
            PredictiveVariance::Observation => self.noise_variance,
        };
        let scale2 = self.y_scale * self.y_scale;
        let prior = self.kernel.signal_variance();
        self.kernel.for_each_cross_block(
            &scaled_z,
            m,
            &x_test[..t * dim],
            dim,
            BLOCK,
            |start, count, block| {
                for j in 0..count {
                    let column = &block[j * m..(j + 1) * m];
                    mean_out[start + j] =
                        self.y_offset + self.y_scale * math::dot(column, &self.mean_weights);
                }
                let mut view = MatMut::from_column_major_slice_mut(block, m, count);
                solve_lower_triangular_in_place(self.kuu_factor.as_ref(), view.as_mut(), par);
                let mut explained = vec![0.0; count];
                for (j, e) in explained.iter_mut().enumerate() {
                    let column = &block[j * m..(j + 1) * m];
                    *e = math::dot(column, column);
                }
                let mut view = MatMut::from_column_major_slice_mut(block, m, count);
                solve_lower_triangular_in_place(self.b_factor.as_ref(), view.as_mut(), par);
                for (j, e) in explained.iter().enumerate() {
                    let column = &block[j * m..(j + 1) * m];
                    let restored = math::dot(column, column);
                    variance_out[start + j] = ((prior - e + restored).max(0.0) + noise) * scale2;
                }
            },
        );
        Ok(())
    }

    /// The collapsed evidence lower bound (Titsias 2009) of the targets less the prior mean
    /// (and standardised, with [`FitOptions::normalize_output`]), `y~`:
    /// `log N(y~ | 0, Q + noise I) - tr(K - Q) / (2 noise)`, `Q = K(X, Z) K(Z, Z)^-1 K(Z, X)`.
    /// It equals the exact log marginal likelihood when `Z = X`.
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.y.len() as f64;
        let m = self.n_inducing;
        let noise = self.noise_variance;
        let log_det_b: f64 = (0..m).map(|i| math::ln(self.b_factor[(i, i)])).sum();
        let c2: f64 = self.c.iter().map(|v| v * v).sum();
        -0.5 * n * math::LN_2PI
            - log_det_b
            - 0.5 * n * math::ln(noise)
            - 0.5 * self.standardised_norm2() / noise
            + 0.5 * c2
            - 0.5 * (self.trace_kff - self.trace_q) / noise
    }

    /// Number of hyperparameters `[kernel log parameters.., ln noise]`.
    pub fn n_hyperparameters(&self) -> usize {
        self.kernel.n_parameters() + 1
    }

    /// The log-space hyperparameter vector `[ln s, ln l.., ln noise]`.
    pub fn log_hyperparameters(&self) -> Vec<f64> {
        self.kernel.log_parameters_with_noise(self.noise_variance)
    }

    /// Gradient of the collapsed bound [`SparseGp::log_marginal_likelihood`] with respect to
    /// the log-space hyperparameters (inducing points fixed), into `out`.
    /// Cost `O(n M^2 + M^3)` plus `O(n M p)` sums over kernel values.
    ///
    /// With `Q = K_fu K_uu^-1 K_uf` and `alpha = (Q + noise I)^-1 y~`, a kernel parameter moves
    /// the bound by `sum G_uf dK_uf - sum G_uu dK_uu / 2 - tr(dK_ff) / (2 noise)`, where
    /// `G_uf = K_uu^-1 K_uf W` and `G_uu = G_uf K_fu K_uu^-1` for
    /// `W = alpha alpha^T - (Q + noise I)^-1 + I / noise`. In whitened form (`L` the factor of
    /// `K_uu`, `B` the bound's `I + L^-1 K_uf K_fu L^-T / noise`, `w` the mean weights and `mu`
    /// the latent means at the samples): `alpha = (y~ - mu) / noise`,
    /// `G_uf = w alpha^T + L^-T (I - B^-1) L^-1 K_uf / noise` and
    /// `G_uu = w w^T + L^-T (B - 2 I + B^-1) L^-1`. Every matrix there is formed from `B^-1`
    /// (between 0 and I) by the same triangular solves on both sides, so nothing cancels
    /// between two inverses of an ill-conditioned `K_uu`, as it would with `K_uu^-1` and
    /// `(K_uu + K_uf K_fu / noise)^-1` formed explicitly. The jitter on `K_uu` scales with the
    /// signal variance, so it takes part in that parameter's derivative. The noise:
    /// `d/d noise = |alpha|^2 / 2 - (n - M + tr B^-1) / (2 noise) + tr(K_ff - Q) / (2 noise^2)`.
    pub fn log_marginal_likelihood_gradient(&self, out: &mut [f64]) -> Result<(), GpError> {
        let p = self.n_hyperparameters();
        GpError::check_length(p, out.len())?;
        out.fill(0.0);
        let (m, n) = (self.n_inducing, self.y.len());
        let par = self.par();
        let noise = self.noise_variance;
        // B^-1 = L_B^-T L_B^-1, then I - B^-1 and B - 2 I + B^-1 = T / noise - (I - B^-1).
        let mut b_inverse_factor = Mat::<f64>::zeros(m, m);
        faer::linalg::triangular_inverse::invert_lower_triangular(
            b_inverse_factor.as_mut(),
            self.b_factor.as_ref(),
            par,
        );
        for j in 0..m {
            for i in 0..j {
                b_inverse_factor[(i, j)] = 0.0;
            }
        }
        let b_inverse = product(b_inverse_factor.transpose(), b_inverse_factor.as_ref(), par);
        let trace_b_inverse: f64 = (0..m).map(|i| b_inverse[(i, i)]).sum();
        let shrink = Mat::from_fn(m, m, |i, j| {
            let identity = if i == j { 1.0 } else { 0.0 };
            identity - 0.5 * (b_inverse[(i, j)] + b_inverse[(j, i)])
        });
        let t = &self.whitened_gram;
        let curvature = Mat::from_fn(m, m, |i, j| {
            0.5 * (t[(i, j)] + t[(j, i)]) / noise - shrink[(i, j)]
        });
        let mut h = whitened_sandwich(self.kuu_factor.as_ref(), shrink.as_ref(), par);
        for j in 0..m {
            for i in 0..m {
                h[(i, j)] /= noise;
            }
        }
        let w = &self.mean_weights;
        let mut g_uu = whitened_sandwich(self.kuu_factor.as_ref(), curvature.as_ref(), par);
        for j in 0..m {
            for i in 0..m {
                g_uu[(i, j)] = -0.5 * (g_uu[(i, j)] + w[i] * w[j]);
            }
        }
        self.add_inducing_term(g_uu.as_ref(), out);
        let alpha2 = self.add_cross_term(h.as_ref(), out);
        // tr K(X, X) = n s depends on ln s only.
        out[0] -= 0.5 * self.trace_kff / noise;
        let noise_derivative = 0.5 * alpha2 - 0.5 * (n as f64 - m as f64 + trace_b_inverse) / noise
            + 0.5 * (self.trace_kff - self.trace_q) / (noise * noise);
        out[p - 1] = noise * noise_derivative;
        Ok(())
    }

    /// The `K(Z, Z)` term of the kernel parameters' gradient: `sum G dK(Z, Z)` for the weights
    /// `g_uu` (already scaled by -1/2), into `out`, from the kernel values of `K(Z, Z)`
    /// (`O(M^2)`, no second exponential); the jitter, proportional to the signal variance, adds
    /// `jitter tr(G)` to that parameter's term.
    fn add_inducing_term(&self, g_uu: MatRef<'_, f64>, out: &mut [f64]) {
        let (m, dim) = (self.n_inducing, self.dim);
        let scaled_z = self.kernel.scaled_columns(&self.inducing, dim);
        let mut kuu = vec![0.0; m * m];
        self.kernel
            .fill_matrix_scaled(&scaled_z, m, &scaled_z, m, dim, &mut kuu, m, false);
        let mut weights = vec![0.0; m];
        for c in 0..m {
            for (a, w) in weights.iter_mut().enumerate() {
                *w = g_uu[(a, c)];
            }
            self.kernel.add_weighted_gradient(
                &scaled_z,
                m,
                &self.inducing[c * dim..(c + 1) * dim],
                &kuu[c * m..(c + 1) * m],
                &weights,
                out,
            );
        }
        out[0] += self.jitter * (0..m).map(|i| g_uu[(i, i)]).sum::<f64>();
    }

    /// The `K(Z, X)` term of the kernel parameters' gradient, by blocks of samples:
    /// `sum G_uf dK(Z, X)` with `G_uf = w alpha^T + H K_uf` (`w` the mean weights,
    /// `alpha_j = (y~_j - mu_j) / noise` from the latent mean `mu_j = k_j . w`), into `out`;
    /// returns `|alpha|^2`. `O(n M^2)` for `H K_uf` and `O(n M)` for the sums (from the
    /// kernel values of the block).
    fn add_cross_term(&self, h: MatRef<'_, f64>, out: &mut [f64]) -> f64 {
        let (m, n, dim) = (self.n_inducing, self.y.len(), self.dim);
        let par = self.par();
        let (mu, s) = (self.y_offset, self.y_scale);
        let noise = self.noise_variance;
        let w = &self.mean_weights;
        let scaled_z = self.kernel.scaled_columns(&self.inducing, dim);
        let mut g_block = Mat::<f64>::zeros(m, BLOCK.min(n.max(1)));
        let mut weights = vec![0.0; m];
        let mut alpha2 = 0.0;
        self.kernel.for_each_cross_block(
            &scaled_z,
            m,
            &self.x,
            dim,
            BLOCK,
            |start, count, block| {
                let kub = MatRef::from_column_major_slice(block, m, count);
                let mut g = g_block.as_mut().submatrix_mut(0, 0, m, count);
                matmul(g.as_mut(), Accum::Replace, h, kub, 1.0, par);
                for j in 0..count {
                    let index = start + j;
                    let column = &block[j * m..(j + 1) * m];
                    let alpha = ((self.y[index] - mu) / s - math::dot(column, w)) / noise;
                    alpha2 += alpha * alpha;
                    for (u, weight) in weights.iter_mut().enumerate() {
                        *weight = g[(u, j)] + w[u] * alpha;
                    }
                    self.kernel.add_weighted_gradient(
                        &scaled_z,
                        m,
                        &self.x[index * dim..(index + 1) * dim],
                        column,
                        &weights,
                        out,
                    );
                }
            },
        );
        alpha2
    }

    /// Replaces the hyperparameters (inducing points unchanged) and refits from the stored
    /// samples.
    pub fn set_hyperparameters(
        &mut self,
        kernel: Kernel,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        kernel.validate()?;
        kernel.check_dim(self.dim)?;
        check_noise(noise_variance)?;
        let mut next = self.clone();
        next.kernel = kernel;
        next.noise_variance = noise_variance;
        next.refit()?;
        *self = next;
        Ok(())
    }

    /// Maximises the collapsed bound over the hyperparameters (inducing points fixed) with
    /// the same L-BFGS and restarts as [`crate::ExactGp::fit_hyperparameters`].
    pub fn fit_hyperparameters<R: RngCore + ?Sized>(
        &mut self,
        rng: &mut R,
        search: &HyperparameterSearch,
    ) -> Result<HyperparameterFit, GpError> {
        optimize::fit_hyperparameters(self, rng, search)
    }
}

/// The hyperparameter search of [`optimize::fit_hyperparameters`], by the inherent methods of
/// the same names; one evaluation refits a copy with the same inducing points.
impl MarginalLikelihood for SparseGp {
    fn kernel(&self) -> &Kernel {
        SparseGp::kernel(self)
    }
    fn log_hyperparameters(&self) -> Vec<f64> {
        SparseGp::log_hyperparameters(self)
    }
    fn log_marginal_likelihood(&self) -> f64 {
        SparseGp::log_marginal_likelihood(self)
    }
    fn log_marginal_likelihood_gradient(&self, out: &mut [f64]) -> Result<(), GpError> {
        SparseGp::log_marginal_likelihood_gradient(self, out)
    }
    fn refitted(&self, kernel: Kernel, noise_variance: f64) -> Option<Self> {
        let mut gp = self.clone();
        SparseGp::set_hyperparameters(&mut gp, kernel, noise_variance).ok()?;
        Some(gp)
    }
    fn set_hyperparameters(&mut self, kernel: Kernel, noise_variance: f64) -> Result<(), GpError> {
        SparseGp::set_hyperparameters(self, kernel, noise_variance)
    }
}

/// `sum_ky += column * y`, `sum_k += column`.
fn accumulate(sum_ky: &mut [f64], sum_k: &mut [f64], column: &[f64], y: f64) {
    for ((ky, k), &c) in sum_ky.iter_mut().zip(sum_k.iter_mut()).zip(column) {
        *ky += c * y;
        *k += c;
    }
}

/// `L^-T X L^-1` for a lower factor `L` and a symmetric `X` (`O(M^3)`), symmetrised: two
/// triangular solves, `Y = L^-T X` and `L^-T Y^T`.
fn whitened_sandwich(factor: MatRef<'_, f64>, x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let m = factor.nrows();
    let mut y = x.to_owned();
    solve_upper_triangular_in_place(factor.transpose(), y.as_mut(), par);
    let mut z = y.transpose().to_owned();
    solve_upper_triangular_in_place(factor.transpose(), z.as_mut(), par);
    Mat::from_fn(m, m, |i, j| 0.5 * (z[(i, j)] + z[(j, i)]))
}

fn product(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut out = Mat::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, par);
    out
}
