//! One interface over both models for programs that use this crate alone: the [`Regressor`]
//! trait, and [`ModelConfig`] / [`Model`], the exact or sparse back end chosen by
//! configuration.
//!
//! Who uses them: external users of pmcts-gp, its own tests, and in this workspace the GP
//! benchmarks (`benches/benches/gp.rs` predicts through a generic `Regressor`). pmcts-sim
//! does not: its online model fits an [`ExactGp`] or a [`SparseGp`] itself and keeps the
//! [`GridPosterior`](crate::GridPosterior) built from it.

use rand_core::RngCore;

use crate::error::GpError;
use crate::exact::{ExactGp, FitOptions, PredictiveVariance};
use crate::kernel::Kernel;
use crate::optimize::{HyperparameterFit, HyperparameterSearch};
use crate::sparse::{SparseConfig, SparseGp};

/// What a caller needs from a field model: add samples, predict, refit hyperparameters.
///
/// Object safe (the RNG is a `&mut dyn RngCore`), so `Box<dyn Regressor>` works as well as
/// the [`Model`] enum.
pub trait Regressor {
    /// Input dimension.
    fn dim(&self) -> usize;
    /// Number of samples the model was conditioned on.
    fn n_samples(&self) -> usize;
    /// The current kernel.
    fn kernel(&self) -> &Kernel;
    /// The current noise variance.
    fn noise_variance(&self) -> f64;
    /// Conditions on new samples (`x` row-major, `y` one value per point) without a full refit
    /// where the back end allows.
    fn add_samples(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError>;
    /// Predictive mean and variance at `x_test` (row-major) into caller buffers.
    fn predict(
        &self,
        x_test: &[f64],
        mean_out: &mut [f64],
        variance_out: &mut [f64],
        variance: PredictiveVariance,
    ) -> Result<(), GpError>;
    /// The model-selection objective: the exact log marginal likelihood or the sparse
    /// collapsed bound.
    fn log_marginal_likelihood(&self) -> f64;
    /// Refits the hyperparameters by maximising [`Regressor::log_marginal_likelihood`].
    fn refit_hyperparameters(
        &mut self,
        rng: &mut dyn RngCore,
        search: &HyperparameterSearch,
    ) -> Result<HyperparameterFit, GpError>;
}

/// Both back ends implement [`Regressor`] by delegating to their inherent methods of the same
/// names.
macro_rules! delegate_regressor {
    ($model:ty) => {
        impl Regressor for $model {
            fn dim(&self) -> usize {
                <$model>::dim(self)
            }
            fn n_samples(&self) -> usize {
                <$model>::n_samples(self)
            }
            fn kernel(&self) -> &Kernel {
                <$model>::kernel(self)
            }
            fn noise_variance(&self) -> f64 {
                <$model>::noise_variance(self)
            }
            fn add_samples(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
                <$model>::add_samples(self, x, y)
            }
            fn predict(
                &self,
                x_test: &[f64],
                mean_out: &mut [f64],
                variance_out: &mut [f64],
                variance: PredictiveVariance,
            ) -> Result<(), GpError> {
                <$model>::predict(self, x_test, mean_out, variance_out, variance)
            }
            fn log_marginal_likelihood(&self) -> f64 {
                <$model>::log_marginal_likelihood(self)
            }
            fn refit_hyperparameters(
                &mut self,
                rng: &mut dyn RngCore,
                search: &HyperparameterSearch,
            ) -> Result<HyperparameterFit, GpError> {
                self.fit_hyperparameters(rng, search)
            }
        }
    };
}

delegate_regressor!(ExactGp);
delegate_regressor!(SparseGp);

/// Which back end to build, as a configuration file of a program that uses this crate could
/// name it (the workspace's experiments choose their model through pmcts-sim instead).
///
/// With `serde`, `{"Exact": null}`-style externally tagged JSON/TOML, e.g.
/// `{"Sparse": {"n_inducing": 500, "selection": {"KMeansPlusPlus": {"lloyd_iterations": 0}}}}`.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ModelConfig {
    /// [`ExactGp`]: exact inference, `O(n^3)` fit, `O(n^2)` per added sample.
    #[default]
    Exact,
    /// [`SparseGp`]: VFE with `n_inducing` inducing points chosen from the first data.
    Sparse(SparseConfig),
}

impl ModelConfig {
    /// Builds the configured model on the samples `(x, y)`; `rng` seeds the inducing-point
    /// selection of the sparse back end.
    #[allow(clippy::too_many_arguments)]
    pub fn build<R: RngCore + ?Sized>(
        &self,
        kernel: Kernel,
        noise_variance: f64,
        x: &[f64],
        dim: usize,
        y: &[f64],
        options: FitOptions,
        rng: &mut R,
    ) -> Result<Model, GpError> {
        match self {
            ModelConfig::Exact => {
                ExactGp::fit(kernel, noise_variance, x, dim, y, options).map(Model::Exact)
            }
            ModelConfig::Sparse(config) => {
                SparseGp::fit(kernel, noise_variance, x, dim, y, config, options, rng)
                    .map(Model::Sparse)
            }
        }
    }
}

/// A model of either back end; implements [`Regressor`] by delegation.
///
/// ```
/// use pmcts_gp::{FitOptions, Kernel, KernelKind, ModelConfig, PredictiveVariance, Regressor,
///                SparseConfig};
/// use rand_chacha::{ChaCha8Rng, rand_core::SeedableRng};
/// let kernel = Kernel::isotropic(KernelKind::Matern32, 1.0, 1.0).unwrap();
/// let x: Vec<f64> = (0..50).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
/// let y: Vec<f64> = x.chunks(2).map(|p| p[0].sin() * p[1].cos()).collect();
/// let mut rng = ChaCha8Rng::seed_from_u64(1);
/// for config in [ModelConfig::Exact,
///                ModelConfig::Sparse(SparseConfig { n_inducing: 50, ..SparseConfig::default() })] {
///     let mut model = config.build(kernel.clone(), 1e-3, &x, 2, &y, FitOptions::default(),
///                                  &mut rng).unwrap();
///     model.add_samples(&[4.5, 2.5], &[4.5f64.sin() * 2.5f64.cos()]).unwrap();
///     let (mut mean, mut var) = ([0.0], [0.0]);
///     model.predict(&[3.0, 2.0], &mut mean, &mut var, PredictiveVariance::Latent).unwrap();
///     assert!((mean[0] - 3.0f64.sin() * 2.0f64.cos()).abs() < 1e-2);
/// }
/// ```
#[derive(Clone, Debug)]
// One model lives for a whole mission, so the size difference of the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Model {
    /// Exact back end.
    Exact(ExactGp),
    /// Sparse back end.
    Sparse(SparseGp),
}

impl Regressor for Model {
    fn dim(&self) -> usize {
        match self {
            Model::Exact(gp) => gp.dim(),
            Model::Sparse(gp) => gp.dim(),
        }
    }
    fn n_samples(&self) -> usize {
        match self {
            Model::Exact(gp) => gp.n_samples(),
            Model::Sparse(gp) => gp.n_samples(),
        }
    }
    fn kernel(&self) -> &Kernel {
        match self {
            Model::Exact(gp) => gp.kernel(),
            Model::Sparse(gp) => gp.kernel(),
        }
    }
    fn noise_variance(&self) -> f64 {
        match self {
            Model::Exact(gp) => gp.noise_variance(),
            Model::Sparse(gp) => gp.noise_variance(),
        }
    }
    fn add_samples(&mut self, x: &[f64], y: &[f64]) -> Result<(), GpError> {
        match self {
            Model::Exact(gp) => gp.add_samples(x, y),
            Model::Sparse(gp) => gp.add_samples(x, y),
        }
    }
    fn predict(
        &self,
        x_test: &[f64],
        mean_out: &mut [f64],
        variance_out: &mut [f64],
        variance: PredictiveVariance,
    ) -> Result<(), GpError> {
        match self {
            Model::Exact(gp) => gp.predict(x_test, mean_out, variance_out, variance),
            Model::Sparse(gp) => gp.predict(x_test, mean_out, variance_out, variance),
        }
    }
    fn log_marginal_likelihood(&self) -> f64 {
        match self {
            Model::Exact(gp) => gp.log_marginal_likelihood(),
            Model::Sparse(gp) => gp.log_marginal_likelihood(),
        }
    }
    fn refit_hyperparameters(
        &mut self,
        rng: &mut dyn RngCore,
        search: &HyperparameterSearch,
    ) -> Result<HyperparameterFit, GpError> {
        match self {
            Model::Exact(gp) => gp.fit_hyperparameters(rng, search),
            Model::Sparse(gp) => gp.fit_hyperparameters(rng, search),
        }
    }
}
