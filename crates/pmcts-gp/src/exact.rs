//! The exact Gaussian process: fit, predict into caller buffers, growable Cholesky for new
//! samples, sliding-window removal, log marginal likelihood, its gradient, and hyperparameter
//! fitting.

use alloc::vec;
use alloc::vec::Vec;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, MatMut, MatRef, Par};
use rand_core::RngCore;

use crate::error::{GpError, Hyperparameter};
use crate::kernel::Kernel;
use crate::linalg::{
    GrowableLower, cholesky_lower_in_place, solve_lower_transpose_vector, solve_lower_vector,
};
use crate::math;
use crate::optimize::{self, HyperparameterFit, HyperparameterSearch, MarginalLikelihood};

/// How faer's dense kernels run. The default is sequential; `Threads(n)`, which exists only
/// with the crate feature `rayon`, runs them on the rayon thread pool.
///
/// Without the feature there is no way to ask for threads, rather than a request that quietly
/// runs on one: code that names `Threads` does not compile, and a serialised `Threads` is an
/// unknown variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Parallelism {
    /// One thread (`faer::Par::Seq`).
    #[default]
    Sequential,
    /// Up to this many threads (0 = rayon's default).
    #[cfg(feature = "rayon")]
    Threads(usize),
}

impl Parallelism {
    /// The faer setting for this choice.
    pub fn to_par(self) -> Par {
        match self {
            Parallelism::Sequential => Par::Seq,
            #[cfg(feature = "rayon")]
            Parallelism::Threads(n) => Par::rayon(n),
        }
    }
}

/// The GP's prior mean (a constant): what the model predicts far from every sample.
///
/// The model is fitted to the residuals `y - m` and predicts `m + ...`, where `m` is the
/// offset this choice gives ([`ExactGp::output_transform`] reports it): 0 for `Zero`, the mean
/// of the current targets for `SampleMean` (it follows the samples as they are added or
/// removed; 0 while there are none) and `c` for `Constant(c)`. With
/// [`FitOptions::normalize_output`] the offset is always the sample mean, so only `Zero` and
/// `SampleMean` (which then mean the same) are allowed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PriorMean {
    /// A zero prior mean (the default): far from the samples the model predicts 0.
    #[default]
    Zero,
    /// The mean of the current targets, recomputed whenever they change.
    SampleMean,
    /// A fixed value in target units; it must be finite.
    Constant(f64),
}

impl PriorMean {
    /// The offset for `n` targets that sum to `sum`.
    pub(crate) fn offset(self, sum: f64, n: usize) -> f64 {
        match self {
            PriorMean::Zero => 0.0,
            PriorMean::SampleMean if n == 0 => 0.0,
            PriorMean::SampleMean => sum / n as f64,
            PriorMean::Constant(value) => value,
        }
    }
}

/// Numerical options of an exact (or sparse) fit.
///
/// Jitter: the factorisation is first tried without jitter; on a non-positive pivot the
/// diagonal gets `initial_jitter * mean diagonal`, then ten times more per attempt up to
/// `max_jitter * mean diagonal`, after which the fit fails with
/// [`GpError::NotPositiveDefinite`]. The jitter used is reported by [`ExactGp::jitter`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct FitOptions {
    /// Standardise the targets (subtract the mean, divide by the standard deviation) before
    /// fitting, and undo it on prediction. Hyperparameters then refer to standardised
    /// targets, as in scikit-learn's `normalize_y`.
    pub normalize_output: bool,
    /// The prior mean (zero by default). With `normalize_output` it must be
    /// [`PriorMean::Zero`] or [`PriorMean::SampleMean`], which then mean the same.
    pub prior_mean: PriorMean,
    /// First jitter tried, relative to the mean diagonal of the noisy kernel matrix.
    pub initial_jitter: f64,
    /// Largest jitter tried, relative to the mean diagonal.
    pub max_jitter: f64,
    /// Threads for faer's dense kernels.
    pub parallelism: Parallelism,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            normalize_output: false,
            prior_mean: PriorMean::Zero,
            initial_jitter: 1e-10,
            max_jitter: 1e-2,
            parallelism: Parallelism::Sequential,
        }
    }
}

impl FitOptions {
    /// The `setting` of the [`GpError::InvalidConfig`] that rejects a
    /// [`PriorMean::Constant`] combined with `normalize_output` (whose offset is always the
    /// sample mean).
    pub const CONSTANT_MEAN_WITH_NORMALIZATION: &'static str = "prior_mean (a Constant is not allowed with normalize_output, whose offset is the \
         sample mean)";

    /// Checks the options: positive finite jitters with `max_jitter >= initial_jitter`, and a
    /// finite [`PriorMean::Constant`] that is not combined with `normalize_output` (whose
    /// offset is the sample mean). Every fit calls it.
    ///
    /// # Errors
    /// [`GpError::InvalidConfig`] naming the setting and carrying the rejected value: for a
    /// constant prior mean that is not finite the setting is `"prior_mean"`, for one combined
    /// with `normalize_output` it is [`FitOptions::CONSTANT_MEAN_WITH_NORMALIZATION`], both
    /// with the constant as the value.
    pub fn validate(&self) -> Result<(), GpError> {
        if !(self.initial_jitter.is_finite() && self.initial_jitter > 0.0) {
            return Err(GpError::InvalidConfig {
                setting: "initial_jitter",
                value: self.initial_jitter,
            });
        }
        if !(self.max_jitter.is_finite() && self.max_jitter >= self.initial_jitter) {
            return Err(GpError::InvalidConfig {
                setting: "max_jitter",
                value: self.max_jitter,
            });
        }
        if let PriorMean::Constant(value) = self.prior_mean {
            if !value.is_finite() {
                return Err(GpError::InvalidConfig {
                    setting: "prior_mean",
                    value,
                });
            }
            if self.normalize_output {
                return Err(GpError::InvalidConfig {
                    setting: Self::CONSTANT_MEAN_WITH_NORMALIZATION,
                    value,
                });
            }
        }
        Ok(())
    }

    /// True when the targets get an offset that is not identically zero (a sample-mean or
    /// constant prior mean, or standardisation), so that `L^-1 1` must be kept.
    pub(crate) fn has_offset(&self) -> bool {
        self.normalize_output || self.prior_mean != PriorMean::Zero
    }

    /// `(offset, scale)` for the targets `y`: the standardisation with `normalize_output`,
    /// otherwise the prior mean's offset and scale 1.
    pub(crate) fn output_transform(&self, y: &[f64]) -> (f64, f64) {
        if self.normalize_output {
            normalization(y, true)
        } else {
            (self.prior_mean.offset(y.iter().sum(), y.len()), 1.0)
        }
    }
}

/// Which predictive variance to return.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PredictiveVariance {
    /// Variance of the latent function `f(x)`.
    Latent,
    /// Variance of a new noisy observation `y = f(x) + noise` (latent plus noise variance;
    /// what scikit-learn's `predict(return_std=True)` returns with a `WhiteKernel`).
    Observation,
}

/// Checks a row-major point list and returns the number of points.
pub(crate) fn check_points(x: &[f64], dim: usize) -> Result<usize, GpError> {
    if dim == 0 {
        return Err(GpError::DimensionMismatch {
            expected: 1,
            found: 0,
        });
    }
    if !x.len().is_multiple_of(dim) {
        return Err(GpError::DimensionMismatch {
            expected: x.len().div_ceil(dim) * dim,
            found: x.len(),
        });
    }
    if let Some(position) = x.iter().position(|v| !v.is_finite()) {
        return Err(GpError::NonFiniteInput {
            index: position / dim,
        });
    }
    Ok(x.len() / dim)
}

/// Checks the test points of a prediction and the lengths of its output buffers (one value
/// per point each); returns the number of points.
pub(crate) fn check_prediction(
    x_test: &[f64],
    dim: usize,
    output_lengths: &[usize],
) -> Result<usize, GpError> {
    let t = check_points(x_test, dim)?;
    for &found in output_lengths {
        GpError::check_length(t, found)?;
    }
    Ok(t)
}

/// Checks targets against the number of points.
pub(crate) fn check_targets(y: &[f64], n: usize) -> Result<(), GpError> {
    GpError::check_length(n, y.len())?;
    if let Some(index) = y.iter().position(|v| !v.is_finite()) {
        return Err(GpError::NonFiniteTarget { index });
    }
    Ok(())
}

pub(crate) fn check_noise(noise_variance: f64) -> Result<(), GpError> {
    if noise_variance.is_finite() && noise_variance >= 0.0 {
        Ok(())
    } else {
        Err(GpError::InvalidHyperparameter {
            which: Hyperparameter::NoiseVariance,
            value: noise_variance,
        })
    }
}

/// Mean and standard deviation used to standardise targets (1 when the spread is zero).
pub(crate) fn normalization(y: &[f64], enabled: bool) -> (f64, f64) {
    if !enabled || y.is_empty() {
        return (0.0, 1.0);
    }
    let n = y.len() as f64;
    let mean = y.iter().sum::<f64>() / n;
    let variance = y.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
    let std = math::sqrt(variance);
    (mean, if std > 0.0 { std } else { 1.0 })
}

/// Extends `whitened` (`L^-1 v` over the first `n` samples) by a new block of `k`:
/// `z_new = S_L^-1 (v_new - B^T z)`, with `rhs = v_new`, `cross = B` (`n x k`) and `schur`
/// the factor `S_L` of the block's Schur complement.
fn extend_whitened(
    whitened: &mut Vec<f64>,
    mut rhs: Vec<f64>,
    cross: MatRef<'_, f64>,
    schur: MatRef<'_, f64>,
    par: Par,
) {
    for (j, r) in rhs.iter_mut().enumerate() {
        let column = cross.col(j);
        *r -= column
            .iter()
            .zip(whitened.iter())
            .map(|(a, b)| a * b)
            .sum::<f64>();
    }
    solve_lower_vector(schur, &mut rhs, par);
    whitened.extend_from_slice(&rhs);
}

/// An exact Gaussian-process regressor with a constant prior mean `m` ([`PriorMean`]; zero by
/// default), kernel `k` and Gaussian noise: `y = m + f(x) + e`, `f ~ GP(0, k)`,
/// `e ~ N(0, noise_variance)` (on standardised targets when [`FitOptions::normalize_output`]
/// is set).
///
/// The Cholesky factor of `K + (noise_variance + jitter) I` is stored with spare capacity, so
/// [`ExactGp::add_samples`] appends `k` rows in `O(n^2 k + k^3)` and
/// [`ExactGp::remove_oldest`] drops the oldest samples by a rank-`k` update of the trailing
/// factor; both give the same model as a refit (to rounding).
///
/// ```
/// use pmcts_gp::{ExactGp, FitOptions, Kernel, KernelKind, PredictiveVariance};
/// let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 0.5).unwrap();
/// // Four samples of a 2-D field, row-major (x0, y0, x1, y1, ...).
/// let x = [0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
/// let y = [0.0, 1.0, 1.0, 2.0];
/// let mut gp = ExactGp::fit(kernel, 1e-4, &x, 2, &y, FitOptions::default()).unwrap();
/// let (mut mean, mut variance) = ([0.0; 1], [0.0; 1]);
/// gp.predict(&[1.0, 1.0], &mut mean, &mut variance, PredictiveVariance::Latent).unwrap();
/// assert!((mean[0] - 2.0).abs() < 1e-2 && variance[0] < 1e-3);
/// // A new sample extends the Cholesky factor instead of refitting.
/// gp.add_samples(&[0.5, 0.5], &[1.0]).unwrap();
/// assert_eq!(gp.n_samples(), 5);
/// ```
#[derive(Clone, Debug)]
pub struct ExactGp {
    kernel: Kernel,
    noise_variance: f64,
    dim: usize,
    options: FitOptions,
    x: Vec<f64>,
    y: Vec<f64>,
    factor: GrowableLower,
    jitter: f64,
    y_offset: f64,
    y_scale: f64,
    /// `L^-1 y` (raw targets, whitened).
    whitened_raw: Vec<f64>,
    /// `L^-1 1`, so that `L^-1 y~ = (L^-1 y - offset L^-1 1) / scale` for any offset and
    /// scale (kept only when the offset is not identically zero, [`FitOptions::has_offset`];
    /// empty otherwise).
    whitened_ones: Vec<f64>,
    /// `L^-1 y~` (standardised targets, whitened).
    whitened: Vec<f64>,
    /// `K_y^-1 y~ = L^-T (L^-1 y~)`, made by the first mean prediction (or likelihood
    /// gradient) after the targets change, so that adding samples one after another does not
    /// pay a backward solve each time.
    alpha: MeanWeights,
}

/// A lazily made vector shared by reference: `Sync` with `std`, a plain cell without it.
#[cfg(feature = "std")]
type MeanWeights = std::sync::OnceLock<Vec<f64>>;
#[cfg(not(feature = "std"))]
type MeanWeights = core::cell::OnceCell<Vec<f64>>;

impl ExactGp {
    /// A model with no samples: predictions are the prior.
    pub fn prior(
        kernel: Kernel,
        noise_variance: f64,
        dim: usize,
        options: FitOptions,
    ) -> Result<Self, GpError> {
        Self::fit(kernel, noise_variance, &[], dim, &[], options)
    }

    /// Fits the model to `n` samples: `x` row-major (`n * dim` values), `y` (`n` values).
    ///
    /// Errors: invalid hyperparameters or options, [`GpError::NonFiniteInput`] /
    /// [`GpError::NonFiniteTarget`] naming the first bad sample, mismatched lengths, or
    /// [`GpError::NotPositiveDefinite`] if even the largest jitter does not help.
    pub fn fit(
        kernel: Kernel,
        noise_variance: f64,
        x: &[f64],
        dim: usize,
        y: &[f64],
        options: FitOptions,
    ) -> Result<Self, GpError> {
        kernel.validate()?;
        kernel.check_dim(dim)?;
        check_noise(noise_variance)?;
        options.validate()?;
        let n = check_points(x, dim)?;
        check_targets(y, n)?;
        let mut gp = ExactGp {
            kernel,
            noise_variance,
            dim,
            options,
            x: x.to_vec(),
            y: y.to_vec(),
            factor: GrowableLower::with_capacity(n),
            jitter: 0.0,
            y_offset: 0.0,
            y_scale: 1.0,
            whitened_raw: Vec::new(),
            whitened_ones: Vec::new(),
            whitened: Vec::new(),
            alpha: MeanWeights::new(),
        };
        gp.factorize(0.0)?;
        gp.update_targets();
        Ok(gp)
    }

    fn par(&self) -> Par {
        self.options.parallelism.to_par()
    }

    /// Mean diagonal of the noisy kernel matrix (the jitter's reference scale).
    fn diagonal_scale(&self) -> f64 {
        self.kernel.signal_variance() + self.noise_variance
    }

    fn next_jitter(&self, jitter: f64, pivot: usize) -> Result<f64, GpError> {
        let scale = self.diagonal_scale();
        let next = if jitter <= 0.0 {
            self.options.initial_jitter * scale
        } else {
            jitter * 10.0
        };
        // A scale that overflowed to infinity makes every jitter infinite: stop rather than
        // escalate forever.
        if !next.is_finite() || next > self.options.max_jitter * scale * (1.0 + 1e-12) {
            Err(GpError::NotPositiveDefinite { pivot })
        } else {
            Ok(next)
        }
    }

    /// Factorises `K + (noise + jitter) I` from scratch, escalating the jitter from `jitter`.
    fn factorize(&mut self, mut jitter: f64) -> Result<(), GpError> {
        let n = self.n_samples();
        let dim = self.dim;
        let scaled = self.kernel.scaled_columns(&self.x, dim);
        let par = self.par();
        self.factor.reset(n);
        loop {
            let (data, stride) = self.factor.raw_mut();
            self.kernel
                .fill_matrix_scaled(&scaled, n, &scaled, n, dim, data, stride, true);
            for i in 0..n {
                data[i + i * stride] += self.noise_variance + jitter;
            }
            match cholesky_lower_in_place(self.factor.block_mut(0, 0, n, n), par) {
                Ok(()) => {
                    self.jitter = jitter;
                    return Ok(());
                }
                Err(pivot) => jitter = self.next_jitter(jitter, pivot)?,
            }
        }
    }

    /// Recomputes `L^-1 y` and `L^-1 1` by forward solves, then the rest of the targets'
    /// state (`O(n^2)`).
    fn update_targets(&mut self) {
        let par = self.par();
        self.whitened_raw.clear();
        self.whitened_raw.extend_from_slice(&self.y);
        solve_lower_vector(self.factor.view(), &mut self.whitened_raw, par);
        self.whitened_ones.clear();
        if self.options.has_offset() {
            self.whitened_ones.resize(self.y.len(), 1.0);
            solve_lower_vector(self.factor.view(), &mut self.whitened_ones, par);
        }
        self.finish_targets();
    }

    /// From `L^-1 y` and `L^-1 1`: the offset (prior mean or standardisation), the scale and
    /// `L^-1 y~` (`O(n)`); `K_y^-1 y~` is made again on first use.
    fn finish_targets(&mut self) {
        let (offset, scale) = self.options.output_transform(&self.y);
        self.y_offset = offset;
        self.y_scale = scale;
        self.whitened.clear();
        if self.options.has_offset() {
            self.whitened.extend(
                self.whitened_raw
                    .iter()
                    .zip(&self.whitened_ones)
                    .map(|(r, o)| (r - offset * o) / scale),
            );
        } else {
            self.whitened.extend_from_slice(&self.whitened_raw);
        }
        self.alpha = MeanWeights::new();
    }

    /// `K_y^-1 y~`, by one backward solve (`O(n^2)`) the first time after the targets change.
    fn alpha(&self) -> &[f64] {
        self.alpha.get_or_init(|| {
            let mut alpha = self.whitened.clone();
            solve_lower_transpose_vector(self.factor.view(), &mut alpha, self.par());
            alpha
        })
    }

    /// Number of training samples.
    pub fn n_samples(&self) -> usize {
        self.y.len()
    }

    /// Input dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The kernel.
    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    /// The noise variance (in standardised units when outputs are normalised).
    pub fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// The jitter added to the diagonal (beyond the noise) by the last factorisation; 0 when
    /// none was needed.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// The fit options.
    pub fn options(&self) -> &FitOptions {
        &self.options
    }

    /// Training inputs, row-major.
    pub fn inputs(&self) -> &[f64] {
        &self.x
    }

    /// Training targets, as given.
    pub fn targets(&self) -> &[f64] {
        &self.y
    }

    /// `(offset, scale)` of the targets, as they are now: the model is fitted to
    /// `y~ = (y - offset) / scale`, predictions are `offset + scale * latent mean` and
    /// variances are multiplied by `scale^2`. The offset is the prior mean
    /// ([`FitOptions::prior_mean`]; the sample mean with [`FitOptions::normalize_output`]),
    /// the scale the targets' standard deviation with `normalize_output` and 1 otherwise.
    pub fn output_transform(&self) -> (f64, f64) {
        (self.y_offset, self.y_scale)
    }

    /// Reserves room for `additional` more samples, so that the next additions do not move
    /// the Cholesky factor.
    pub fn reserve(&mut self, additional: usize) {
        self.factor.reserve(self.n_samples() + additional);
        self.x.reserve(additional * self.dim);
        self.y.reserve(additional);
    }

    pub(crate) fn factor(&self) -> &GrowableLower {
        &self.factor
    }

    pub(crate) fn whitened_targets(&self) -> &[f64] {
        &self.whitened
    }

    /// `L^-1 1`; empty unless [`FitOptions::has_offset`].
    pub(crate) fn whitened_ones(&self) -> &[f64] {
        &self.whitened_ones
    }

    /// Replaces the hyperparameters and refits (`O(n^3)`).
    pub fn set_hyperparameters(
        &mut self,
        kernel: Kernel,
        noise_variance: f64,
    ) -> Result<(), GpError> {
        kernel.validate()?;
        kernel.check_dim(self.dim)?;
        check_noise(noise_variance)?;
        let previous = (self.kernel.clone(), self.noise_variance);
        self.kernel = kernel;
        self.noise_variance = noise_variance;
        if let Err(error) = self.factorize(0.0) {
            self.kernel = previous.0;
            self.noise_variance = previous.1;
            self.factorize(0.0)?;
            self.update_targets();
            return Err(error);
        }
        self.update_targets();
        Ok(())
    }

    /// Predictive mean and variance at `x_test` (row-major, `t * dim` values), written into
    /// `mean_out` and `variance_out` (`t` values each), in the units of the targets.
    ///
    /// Cost: `O(n t)` for the mean and `O(n^2 t)` for the variance, processed in blocks of
    /// test points so the scratch memory stays bounded. With no training samples this is the
    /// prior.
    pub fn predict(
        &self,
        x_test: &[f64],
        mean_out: &mut [f64],
        variance_out: &mut [f64],
        variance: PredictiveVariance,
    ) -> Result<(), GpError> {
        let t = check_prediction(x_test, self.dim, &[mean_out.len(), variance_out.len()])?;
        self.predict_unchecked(x_test, t, Some(mean_out), Some(variance_out), variance);
        Ok(())
    }

    /// Predictive mean only (`O(n t)`, plus one `O(n^2)` solve for `K^-1 y` on the first mean
    /// prediction after the model changed), into `mean_out`.
    pub fn predict_mean(&self, x_test: &[f64], mean_out: &mut [f64]) -> Result<(), GpError> {
        let t = check_prediction(x_test, self.dim, &[mean_out.len()])?;
        self.predict_unchecked(x_test, t, Some(mean_out), None, PredictiveVariance::Latent);
        Ok(())
    }

    fn predict_unchecked(
        &self,
        x_test: &[f64],
        t: usize,
        mut mean_out: Option<&mut [f64]>,
        mut variance_out: Option<&mut [f64]>,
        variance: PredictiveVariance,
    ) {
        // Test points per block: the variances need a triangular solve with many right-hand
        // sides to run at full speed (at n = 2000, one block of 900 is 12% faster than blocks
        // of 256); the mean alone only needs the block to stay in cache.
        let block_len: usize = if variance_out.is_some() { 1024 } else { 64 };
        let n = self.n_samples();
        let dim = self.dim;
        let par = self.par();
        let prior = self.kernel.signal_variance();
        let noise = match variance {
            PredictiveVariance::Latent => 0.0,
            PredictiveVariance::Observation => self.noise_variance,
        };
        let scale2 = self.y_scale * self.y_scale;
        let alpha = if mean_out.is_some() {
            self.alpha()
        } else {
            &[]
        };
        let scaled_train = self.kernel.scaled_columns(&self.x, dim);
        let x_test = &x_test[..t * dim];
        let factor = self.factor.view();
        self.kernel.for_each_cross_block(
            &scaled_train,
            n,
            x_test,
            dim,
            block_len,
            |start, count, cross| {
                if let Some(mean_out) = mean_out.as_deref_mut() {
                    for (j, out) in mean_out[start..start + count].iter_mut().enumerate() {
                        let column = &cross[j * n..(j + 1) * n];
                        *out = self.y_offset + self.y_scale * math::dot(column, alpha);
                    }
                }
                if let Some(variance_out) = variance_out.as_deref_mut() {
                    if n > 0 {
                        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                            factor,
                            MatMut::from_column_major_slice_mut(cross, n, count),
                            par,
                        );
                    }
                    for (j, out) in variance_out[start..start + count].iter_mut().enumerate() {
                        let column = &cross[j * n..(j + 1) * n];
                        let explained = math::dot(column, column);
                        *out = ((prior - explained).max(0.0) + noise) * scale2;
                    }
                }
            },
        );
    }

    /// Appends `k` samples (`x` row-major, `k * dim` values; `y`, `k` values), extending the
    /// Cholesky factor in `O(n^2 k + k^3)` (one pass over the factor) and `L^-1 y` in `O(n k)`;
    /// `K^-1 y` is made again by the next prediction that needs the mean (one more
    /// `O(n^2)` solve), so successive additions do not pay for it. If the new block is not
    /// positive definite at the current jitter, the model is refactorised with escalated
    /// jitter (reported by [`ExactGp::jitter`]). On error the model is unchanged.
    pub fn add_samples(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
        let k = check_points(x, self.dim)?;
        check_targets(y, k)?;
        if k == 0 {
            return Ok(());
        }
        let n = self.n_samples();
        let par = self.par();
        self.factor.reserve(n + k);
        let scaled_new = self.kernel.scaled_columns(x, self.dim);
        let cross = self.whitened_cross(&scaled_new, k);
        let cross = MatRef::from_column_major_slice(&cross, n, k);
        let mut schur = self.schur_complement(&scaled_new, k, cross);
        let x_len = self.x.len();
        self.x.extend_from_slice(x);
        self.y.extend_from_slice(y);
        if cholesky_lower_in_place(schur.as_mut(), par).is_err() {
            return self.refactorize_or_restore(x_len, n);
        }
        self.factor
            .block_mut(n, 0, k, n)
            .copy_from(cross.transpose());
        self.factor.block_mut(n, n, k, k).copy_from(schur.as_ref());
        self.factor.block_mut(0, n, n, k).fill(0.0);
        self.factor.set_order(n + k);
        // Extend L^-1 y (and L^-1 1) by the new block.
        extend_whitened(
            &mut self.whitened_raw,
            y.to_vec(),
            cross,
            schur.as_ref(),
            par,
        );
        if self.options.has_offset() {
            extend_whitened(
                &mut self.whitened_ones,
                vec![1.0; k],
                cross,
                schur.as_ref(),
                par,
            );
        }
        self.finish_targets();
        Ok(())
    }

    /// `B = L^-1 K(X, X_new)` (`n x k`, column-major) for `k` new points with scaled
    /// coordinates `scaled_new`.
    fn whitened_cross(&self, scaled_new: &[f64], k: usize) -> Vec<f64> {
        let n = self.n_samples();
        let dim = self.dim;
        let scaled_old = self.kernel.scaled_columns(&self.x, dim);
        let mut cross = vec![0.0; n * k];
        self.kernel
            .fill_matrix_scaled(&scaled_old, n, scaled_new, k, dim, &mut cross, n, false);
        if n > 0 {
            faer::linalg::triangular_solve::solve_lower_triangular_in_place(
                self.factor.view(),
                MatMut::from_column_major_slice_mut(&mut cross, n, k),
                self.par(),
            );
        }
        cross
    }

    /// The lower triangle of the Schur complement
    /// `S = K(X_new, X_new) + (noise + jitter) I - B^T B` of `k` new points (scaled
    /// coordinates `scaled_new`) given `B` ([`ExactGp::whitened_cross`]).
    fn schur_complement(&self, scaled_new: &[f64], k: usize, cross: MatRef<'_, f64>) -> Mat<f64> {
        let mut schur = vec![0.0; k * k];
        self.kernel
            .fill_matrix_scaled(scaled_new, k, scaled_new, k, self.dim, &mut schur, k, true);
        let mut schur = Mat::from_fn(k, k, |i, j| if i >= j { schur[i + j * k] } else { 0.0 });
        for i in 0..k {
            schur[(i, i)] += self.noise_variance + self.jitter;
        }
        if cross.nrows() > 0 {
            faer::linalg::matmul::triangular::matmul(
                schur.as_mut(),
                faer::linalg::matmul::triangular::BlockStructure::TriangularLower,
                faer::Accum::Add,
                cross.transpose(),
                faer::linalg::matmul::triangular::BlockStructure::Rectangular,
                cross,
                faer::linalg::matmul::triangular::BlockStructure::Rectangular,
                -1.0,
                self.par(),
            );
        }
        schur
    }

    /// After samples appended to the first `n` (whose inputs were `x_len` values) made a block
    /// that is not positive definite at the current jitter: refactorises them all with
    /// escalated jitter, or, when that fails too, drops the new samples, restores the
    /// previous factor and returns the error.
    fn refactorize_or_restore(&mut self, x_len: usize, n: usize) -> Result<(), GpError> {
        let jitter = self.jitter;
        let escalated = self.next_jitter(jitter, n).and_then(|j| self.factorize(j));
        if let Err(error) = escalated {
            self.x.truncate(x_len);
            self.y.truncate(n);
            self.factorize(jitter)?;
            self.update_targets();
            return Err(error);
        }
        self.update_targets();
        Ok(())
    }

    /// Removes the `count` oldest samples (a sliding window for long missions). The factor of
    /// the remaining samples is the trailing block of the current factor after a rank-`count`
    /// update (`O((n - count)^2 count)`) plus a move, instead of a refit.
    pub fn remove_oldest(&mut self, count: usize) -> Result<(), GpError> {
        let n = self.n_samples();
        if count > n {
            return Err(GpError::NotEnoughSamples {
                requested: count,
                available: n,
            });
        }
        if count == 0 {
            return Ok(());
        }
        self.x.drain(..count * self.dim);
        self.y.drain(..count);
        if self.factor.remove_leading(count).is_err() {
            self.factorize(self.jitter)?;
        }
        self.update_targets();
        Ok(())
    }

    /// Log marginal likelihood `log p(y~ | X, theta)` of the targets less the prior mean
    /// (and standardised, with [`FitOptions::normalize_output`]), `y~ = (y - offset) / scale`
    /// ([`ExactGp::output_transform`]). A sample-mean offset is data, not a hyperparameter:
    /// it is held fixed here and in the gradient.
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.n_samples();
        let fit: f64 = self.whitened.iter().map(|v| v * v).sum();
        let log_det: f64 = (0..n).map(|i| math::ln(self.factor.get(i, i))).sum();
        -0.5 * fit - log_det - 0.5 * n as f64 * math::LN_2PI
    }

    /// Number of hyperparameters in the log-space vector `[kernel log parameters.., ln noise]`.
    pub fn n_hyperparameters(&self) -> usize {
        self.kernel.n_parameters() + 1
    }

    /// The log-space hyperparameter vector `[ln signal_variance, ln l_0, .., ln noise_variance]`.
    pub fn log_hyperparameters(&self) -> Vec<f64> {
        self.kernel.log_parameters_with_noise(self.noise_variance)
    }

    /// Gradient of [`ExactGp::log_marginal_likelihood`] with respect to the log-space
    /// hyperparameters (layout of [`ExactGp::log_hyperparameters`]), written into `out`:
    /// `0.5 tr((alpha alpha^T - K^-1) dK/dtheta)`, `O(n^3)` for `K^-1` plus `O(n^2 p)`.
    pub fn log_marginal_likelihood_gradient(&self, out: &mut [f64]) -> Result<(), GpError> {
        let p = self.n_hyperparameters();
        GpError::check_length(p, out.len())?;
        out.fill(0.0);
        let n = self.n_samples();
        if n == 0 {
            return Ok(());
        }
        let par = self.par();
        let alpha = self.alpha();
        let mut inverse = Mat::<f64>::zeros(n, n);
        let mut buffer =
            MemBuffer::new(faer::linalg::cholesky::llt::inverse::inverse_scratch::<f64>(n, par));
        faer::linalg::cholesky::llt::inverse::inverse(
            inverse.as_mut(),
            self.factor.view(),
            par,
            MemStack::new(&mut buffer),
        );
        let dim = self.dim;
        let mut gradient = vec![0.0; p - 1];
        for j in 0..n {
            let x_j = &self.x[j * dim..(j + 1) * dim];
            for i in j..n {
                let weight = alpha[i] * alpha[j] - inverse[(i, j)];
                let weight = if i == j { 0.5 * weight } else { weight };
                self.kernel
                    .gradient(&self.x[i * dim..(i + 1) * dim], x_j, &mut gradient);
                for (o, g) in out.iter_mut().zip(&gradient) {
                    *o += weight * g;
                }
            }
        }
        let alpha_norm2 = math::dot(alpha, alpha);
        let trace: f64 = (0..n).map(|i| inverse[(i, i)]).sum();
        out[p - 1] = 0.5 * self.noise_variance * (alpha_norm2 - trace);
        Ok(())
    }

    /// Fits the hyperparameters by maximising the log marginal likelihood with L-BFGS in log
    /// space, within the box bounds of `search`, from the current hyperparameters and from
    /// `search.restarts` further log-uniform random starts drawn with `rng`. The best result
    /// is kept (the model is refitted with it) and reported.
    pub fn fit_hyperparameters<R: RngCore + ?Sized>(
        &mut self,
        rng: &mut R,
        search: &HyperparameterSearch,
    ) -> Result<HyperparameterFit, GpError> {
        optimize::fit_hyperparameters(self, rng, search)
    }
}

/// The hyperparameter search of [`optimize::fit_hyperparameters`], by the inherent methods of
/// the same names; one evaluation fits a new model to the same samples.
impl MarginalLikelihood for ExactGp {
    fn kernel(&self) -> &Kernel {
        ExactGp::kernel(self)
    }
    fn log_hyperparameters(&self) -> Vec<f64> {
        ExactGp::log_hyperparameters(self)
    }
    fn log_marginal_likelihood(&self) -> f64 {
        ExactGp::log_marginal_likelihood(self)
    }
    fn log_marginal_likelihood_gradient(&self, out: &mut [f64]) -> Result<(), GpError> {
        ExactGp::log_marginal_likelihood_gradient(self, out)
    }
    fn refitted(&self, kernel: Kernel, noise_variance: f64) -> Option<Self> {
        ExactGp::fit(
            kernel,
            noise_variance,
            &self.x,
            self.dim,
            &self.y,
            self.options,
        )
        .ok()
    }
    fn set_hyperparameters(&mut self, kernel: Kernel, noise_variance: f64) -> Result<(), GpError> {
        ExactGp::set_hyperparameters(self, kernel, noise_variance)
    }
}
