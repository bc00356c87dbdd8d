//! Stationary covariance functions (RBF and Matern 1/2, 3/2, 5/2; isotropic or ARD), their
//! log-space hyperparameters and analytic gradients, and kernel-matrix builders.

use alloc::vec;
use alloc::vec::Vec;

use crate::error::{GpError, Hyperparameter};
use crate::math;

/// The shape of a stationary kernel as a function of the scaled distance
/// `r = sqrt(sum_d ((x_d - x'_d) / l_d)^2)`.
///
/// Matern kernels use scikit-learn's convention, `sqrt(2 nu) r`:
/// - `Rbf`: `exp(-r^2 / 2)`;
/// - `Matern12`: `exp(-r)`;
/// - `Matern32`: `(1 + sqrt(3) r) exp(-sqrt(3) r)`;
/// - `Matern52`: `(1 + sqrt(5) r + 5 r^2 / 3) exp(-sqrt(5) r)`.
///
/// With `serde`, the names are snake case (`"rbf"`, `"matern12"`, `"matern32"`, `"matern52"`),
/// as configuration files spell them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum KernelKind {
    /// Squared exponential (radial basis function).
    Rbf,
    /// Matern, smoothness 1/2 (exponential kernel).
    Matern12,
    /// Matern, smoothness 3/2.
    Matern32,
    /// Matern, smoothness 5/2.
    Matern52,
}

const SQRT3: f64 = 1.732_050_807_568_877_2;
const SQRT5: f64 = 2.236_067_977_499_79;

impl KernelKind {
    /// The kernel's correlation at squared scaled distance `r2` (1 at `r2 = 0`).
    #[inline]
    pub fn correlation(self, r2: f64) -> f64 {
        match self {
            KernelKind::Rbf => math::exp(-0.5 * r2),
            KernelKind::Matern12 => math::exp(-math::sqrt(r2)),
            KernelKind::Matern32 => {
                let a = SQRT3 * math::sqrt(r2);
                (1.0 + a) * math::exp(-a)
            }
            KernelKind::Matern52 => {
                let a = SQRT5 * math::sqrt(r2);
                (1.0 + a + a * a / 3.0) * math::exp(-a)
            }
        }
    }

    /// `-2 d(correlation)/d(r2)`: the factor `g` with `dk/d(ln l_d) = s g u_d`, where
    /// `u_d = ((x_d - x'_d) / l_d)^2` and `s` the signal variance.
    #[inline]
    fn length_scale_factor(self, r2: f64) -> f64 {
        match self {
            KernelKind::Rbf => math::exp(-0.5 * r2),
            KernelKind::Matern12 => {
                if r2 > 0.0 {
                    let r = math::sqrt(r2);
                    math::exp(-r) / r
                } else {
                    0.0
                }
            }
            KernelKind::Matern32 => 3.0 * math::exp(-SQRT3 * math::sqrt(r2)),
            KernelKind::Matern52 => {
                let a = SQRT5 * math::sqrt(r2);
                (5.0 / 3.0) * (1.0 + a) * math::exp(-a)
            }
        }
    }

    /// `length_scale_factor / correlation` without an exponential: the factor `q` with
    /// `dk/d(ln l_d) = k q u_d` for a kernel value `k` already computed.
    #[inline]
    fn length_factor_over_correlation(self, r2: f64) -> f64 {
        match self {
            KernelKind::Rbf => 1.0,
            KernelKind::Matern12 => {
                if r2 > 0.0 {
                    1.0 / math::sqrt(r2)
                } else {
                    0.0
                }
            }
            KernelKind::Matern32 => 3.0 / (1.0 + SQRT3 * math::sqrt(r2)),
            KernelKind::Matern52 => {
                let a = SQRT5 * math::sqrt(r2);
                (5.0 / 3.0) * (1.0 + a) / (1.0 + a + a * a / 3.0)
            }
        }
    }

    /// Applies [`KernelKind::correlation`] times `scale` to every squared distance in place,
    /// vectorised where the kind allows.
    #[inline(always)]
    fn correlation_in_place(self, r2: &mut [f64], scale: f64) {
        match self {
            KernelKind::Rbf => {
                for v in r2.iter_mut() {
                    *v *= -0.5;
                }
                math::exp_nonpositive_in_place(r2);
                for v in r2.iter_mut() {
                    *v *= scale;
                }
            }
            KernelKind::Matern12 => {
                for v in r2.iter_mut() {
                    *v = -math::sqrt(*v);
                }
                math::exp_nonpositive_in_place(r2);
                for v in r2.iter_mut() {
                    *v *= scale;
                }
            }
            KernelKind::Matern32 | KernelKind::Matern52 => {
                let (rate, quadratic) = if self == KernelKind::Matern32 {
                    (SQRT3, 0.0)
                } else {
                    (SQRT5, 1.0 / 3.0)
                };
                // Chunks keep the polynomial factor in a small stack buffer.
                for chunk in r2.chunks_mut(64) {
                    let mut poly = [0.0f64; 64];
                    for (v, p) in chunk.iter_mut().zip(poly.iter_mut()) {
                        let a = rate * math::sqrt(*v);
                        *p = scale * (1.0 + a + quadratic * a * a);
                        *v = -a;
                    }
                    math::exp_nonpositive_in_place(chunk);
                    for (v, p) in chunk.iter_mut().zip(poly.iter()) {
                        *v *= *p;
                    }
                }
            }
        }
    }
}

/// A stationary kernel `k(x, x') = signal_variance * correlation(r)` with one length scale
/// (isotropic) or one per input dimension (ARD).
///
/// Hyperparameters are optimised in log space; [`Kernel::log_parameters`] orders them as
/// `[ln signal_variance, ln l_0, ln l_1, ...]`.
///
/// ```
/// use pmcts_gp::{Kernel, KernelKind};
/// let kernel = Kernel::isotropic(KernelKind::Matern52, 2.0, 0.5).unwrap();
/// assert_eq!(kernel.evaluate(&[0.0, 0.0], &[0.0, 0.0]), 2.0);
/// assert!(kernel.evaluate(&[0.0, 0.0], &[1.0, 0.0]) < 2.0);
/// assert_eq!(kernel.log_parameters(), vec![2.0f64.ln(), 0.5f64.ln()]);
/// ```
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Kernel {
    kind: KernelKind,
    signal_variance: f64,
    length_scales: Vec<f64>,
}

fn check_positive(which: Hyperparameter, value: f64) -> Result<(), GpError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GpError::InvalidHyperparameter { which, value })
    }
}

impl Kernel {
    /// An isotropic kernel: one length scale shared by every input dimension.
    pub fn isotropic(
        kind: KernelKind,
        signal_variance: f64,
        length_scale: f64,
    ) -> Result<Self, GpError> {
        Self::ard(kind, signal_variance, &[length_scale])
    }

    /// An ARD kernel with one length scale per input dimension (a single entry makes it
    /// isotropic).
    pub fn ard(
        kind: KernelKind,
        signal_variance: f64,
        length_scales: &[f64],
    ) -> Result<Self, GpError> {
        let kernel = Kernel {
            kind,
            signal_variance,
            length_scales: length_scales.to_vec(),
        };
        kernel.validate()?;
        Ok(kernel)
    }

    /// Checks that every hyperparameter is finite and positive and that there is at least one
    /// length scale (deserialised kernels are checked again when a model is built).
    pub fn validate(&self) -> Result<(), GpError> {
        check_positive(Hyperparameter::SignalVariance, self.signal_variance)?;
        if self.length_scales.is_empty() {
            return Err(GpError::DimensionMismatch {
                expected: 1,
                found: 0,
            });
        }
        for (index, &l) in self.length_scales.iter().enumerate() {
            check_positive(Hyperparameter::LengthScale { index }, l)?;
        }
        Ok(())
    }

    /// Checks that the kernel accepts inputs of dimension `dim` (an ARD kernel needs one
    /// length scale per dimension).
    pub fn check_dim(&self, dim: usize) -> Result<(), GpError> {
        if dim == 0 {
            return Err(GpError::DimensionMismatch {
                expected: 1,
                found: 0,
            });
        }
        if self.length_scales.len() != 1 && self.length_scales.len() != dim {
            return Err(GpError::DimensionMismatch {
                expected: self.length_scales.len(),
                found: dim,
            });
        }
        Ok(())
    }

    /// The kernel family.
    pub fn kind(&self) -> KernelKind {
        self.kind
    }

    /// The signal variance `k(x, x)`.
    pub fn signal_variance(&self) -> f64 {
        self.signal_variance
    }

    /// The length scales: one (isotropic) or one per input dimension (ARD).
    pub fn length_scales(&self) -> &[f64] {
        &self.length_scales
    }

    /// True when one length scale is shared by every dimension.
    pub fn is_isotropic(&self) -> bool {
        self.length_scales.len() == 1
    }

    /// Number of kernel hyperparameters: `1 + number of length scales`.
    pub fn n_parameters(&self) -> usize {
        1 + self.length_scales.len()
    }

    /// The log-space hyperparameter vector of a model with this kernel and `noise_variance`:
    /// `[kernel log parameters.., ln noise_variance]` (the layout both GP back ends fit in).
    pub fn log_parameters_with_noise(&self, noise_variance: f64) -> Vec<f64> {
        let mut out = self.log_parameters();
        out.push(math::ln(noise_variance));
        out
    }

    /// The hyperparameters in log space, `[ln signal_variance, ln l_0, ...]`.
    pub fn log_parameters(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.n_parameters()];
        self.write_log_parameters(&mut out);
        out
    }

    /// Writes the log-space hyperparameters into `out` (length [`Kernel::n_parameters`]).
    pub fn write_log_parameters(&self, out: &mut [f64]) {
        out[0] = math::ln(self.signal_variance);
        for (o, &l) in out[1..].iter_mut().zip(&self.length_scales) {
            *o = math::ln(l);
        }
    }

    /// Sets the hyperparameters from log space (the layout of [`Kernel::log_parameters`]).
    pub fn set_log_parameters(&mut self, log_parameters: &[f64]) -> Result<(), GpError> {
        GpError::check_length(self.n_parameters(), log_parameters.len())?;
        let mut next = self.clone();
        next.signal_variance = math::exp(log_parameters[0]);
        for (l, &p) in next.length_scales.iter_mut().zip(&log_parameters[1..]) {
            *l = math::exp(p);
        }
        next.validate()?;
        *self = next;
        Ok(())
    }

    #[inline]
    fn inverse_length(&self, d: usize) -> f64 {
        let l = if self.length_scales.len() == 1 {
            self.length_scales[0]
        } else {
            self.length_scales[d]
        };
        1.0 / l
    }

    /// Squared scaled distance between two points of equal length.
    #[inline]
    fn scaled_distance2(&self, a: &[f64], b: &[f64]) -> f64 {
        let mut r2 = 0.0;
        for d in 0..a.len() {
            let u = (a[d] - b[d]) * self.inverse_length(d);
            r2 += u * u;
        }
        r2
    }

    /// `k(a, b)` for two points of the same dimension.
    pub fn evaluate(&self, a: &[f64], b: &[f64]) -> f64 {
        debug_assert_eq!(a.len(), b.len());
        self.signal_variance * self.kind.correlation(self.scaled_distance2(a, b))
    }

    /// Writes `d k(a, b) / d(log parameter)` for every log-space hyperparameter into `out`
    /// (length [`Kernel::n_parameters`]) and returns `k(a, b)`.
    pub fn gradient(&self, a: &[f64], b: &[f64], out: &mut [f64]) -> f64 {
        let r2 = self.scaled_distance2(a, b);
        let value = self.signal_variance * self.kind.correlation(r2);
        out[0] = value;
        let factor = self.signal_variance * self.kind.length_scale_factor(r2);
        if self.is_isotropic() {
            out[1] = factor * r2;
        } else {
            for d in 0..a.len() {
                let u = (a[d] - b[d]) * self.inverse_length(d);
                out[1 + d] = factor * u * u;
            }
        }
        value
    }

    /// Adds `sum_i w_i dk(a_i, b) / d(log parameter)` to `out` (length
    /// [`Kernel::n_parameters`]) for one point `b` against the points `a` (scaled columns from
    /// [`Kernel::scaled_columns`], `n_a` of them), given the kernel values `k(a_i, b)` already
    /// computed (`values`) and the weights `w_i`: [`Kernel::gradient`] summed, without
    /// evaluating an exponential again.
    pub(crate) fn add_weighted_gradient(
        &self,
        scaled_a: &[f64],
        n_a: usize,
        b: &[f64],
        values: &[f64],
        weights: &[f64],
        out: &mut [f64],
    ) {
        let dim = b.len();
        let mut scaled_b = [0.0; 8];
        let mut scaled_b_vec = Vec::new();
        let scaled_b: &mut [f64] = if dim <= 8 {
            &mut scaled_b[..dim]
        } else {
            scaled_b_vec.resize(dim, 0.0);
            &mut scaled_b_vec
        };
        for (d, s) in scaled_b.iter_mut().enumerate() {
            *s = b[d] * self.inverse_length(d);
        }
        let isotropic = self.is_isotropic();
        let (mut signal, mut length) = (0.0, 0.0);
        for i in 0..n_a {
            let wk = weights[i] * values[i];
            signal += wk;
            let mut r2 = 0.0;
            for (d, &sb) in scaled_b.iter().enumerate() {
                let u = scaled_a[d * n_a + i] - sb;
                r2 += u * u;
            }
            let q = wk * self.kind.length_factor_over_correlation(r2);
            if isotropic {
                length += q * r2;
            } else {
                for (d, &sb) in scaled_b.iter().enumerate() {
                    let u = scaled_a[d * n_a + i] - sb;
                    out[1 + d] += q * u * u;
                }
            }
        }
        out[0] += signal;
        if isotropic {
            out[1] += length;
        }
    }

    /// Per-dimension scaled coordinates, structure-of-arrays: `out[d * n + i] = x[i][d] / l_d`.
    pub(crate) fn scaled_columns(&self, x: &[f64], dim: usize) -> Vec<f64> {
        let n = x.len().checked_div(dim).unwrap_or(0);
        let mut out = vec![0.0; n * dim];
        for d in 0..dim {
            let inverse = self.inverse_length(d);
            for i in 0..n {
                out[d * n + i] = x[i * dim + d] * inverse;
            }
        }
        out
    }

    /// Fills the column-major `n_a x n_b` block of `out` (entry `(i, j)` at
    /// `out[i + j * col_stride]`) with `k(a_i, b_j)`; `a` and `b` are scaled columns from
    /// [`Kernel::scaled_columns`]. With `lower_only`, only entries with `i >= j` are written
    /// (for a symmetric matrix with `a == b`).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill_matrix_scaled(
        &self,
        a: &[f64],
        n_a: usize,
        b: &[f64],
        n_b: usize,
        dim: usize,
        out: &mut [f64],
        col_stride: usize,
        lower_only: bool,
    ) {
        pulp::Arch::new().dispatch(FillKernelMatrix {
            kernel: self,
            a,
            n_a,
            b,
            n_b,
            dim,
            out,
            col_stride,
            lower_only,
        });
    }

    /// Calls `body(start, count, block)` for consecutive blocks of at most `block_len` of the
    /// points `x` (row-major, `dim` values each), where `block` (`n_a x count`, column-major)
    /// holds `K(a, x[start..start + count])` and `scaled_a` is `a` from
    /// [`Kernel::scaled_columns`]. One buffer serves every block.
    pub(crate) fn for_each_cross_block(
        &self,
        scaled_a: &[f64],
        n_a: usize,
        x: &[f64],
        dim: usize,
        block_len: usize,
        mut body: impl FnMut(usize, usize, &mut [f64]),
    ) {
        let n_x = x.len() / dim;
        let block_len = block_len.clamp(1, n_x.max(1));
        let mut buffer = vec![0.0; n_a * block_len];
        let mut start = 0;
        while start < n_x {
            let count = block_len.min(n_x - start);
            let scaled_x = self.scaled_columns(&x[start * dim..(start + count) * dim], dim);
            let block = &mut buffer[..n_a * count];
            self.fill_matrix_scaled(scaled_a, n_a, &scaled_x, count, dim, block, n_a, false);
            body(start, count, block);
            start += count;
        }
    }

    /// Writes the cross-covariance matrix `K(a, b)` (`n_a x n_b`, column-major: entry `(i, j)`
    /// at `out[i + j * n_a]`) into a caller buffer. `a` and `b` are row-major point lists of
    /// dimension `dim`.
    pub fn cross_covariance(
        &self,
        a: &[f64],
        b: &[f64],
        dim: usize,
        out: &mut [f64],
    ) -> Result<(), GpError> {
        self.check_dim(dim)?;
        let n_a = crate::check_points(a, dim)?;
        let n_b = crate::check_points(b, dim)?;
        GpError::check_length(n_a * n_b, out.len())?;
        let scaled_a = self.scaled_columns(a, dim);
        let scaled_b = self.scaled_columns(b, dim);
        self.fill_matrix_scaled(&scaled_a, n_a, &scaled_b, n_b, dim, out, n_a, false);
        Ok(())
    }
}

/// The body of [`Kernel::fill_matrix_scaled`], compiled once per instruction set (AVX-512,
/// AVX2 + FMA, baseline) by `pulp` and chosen at run time, so the distance and `exp` loops
/// vectorise as wide as the machine allows. The loops use separate multiplies and adds, never
/// fused ones, so every instruction set gives bit-identical kernel matrices.
struct FillKernelMatrix<'a> {
    kernel: &'a Kernel,
    a: &'a [f64],
    n_a: usize,
    b: &'a [f64],
    n_b: usize,
    dim: usize,
    out: &'a mut [f64],
    col_stride: usize,
    lower_only: bool,
}

impl pulp::WithSimd for FillKernelMatrix<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        let (a, n_a, b, n_b, dim, stride) = (
            self.a,
            self.n_a,
            self.b,
            self.n_b,
            self.dim,
            self.col_stride,
        );
        let out = self.out;
        for j in 0..n_b {
            let start = if self.lower_only { j.min(n_a) } else { 0 };
            let column = &mut out[j * stride + start..j * stride + n_a];
            column.fill(0.0);
            for d in 0..dim {
                let b_jd = b[d * n_b + j];
                let a_d = &a[d * n_a + start..d * n_a + n_a];
                for (c, &a_id) in column.iter_mut().zip(a_d) {
                    let u = a_id - b_jd;
                    *c += u * u;
                }
            }
            let kernel = self.kernel;
            kernel
                .kind
                .correlation_in_place(column, kernel.signal_variance);
        }
    }
}
