//! Gaussian processes fast enough for online informative planning and long missions.
//!
//! A robot that samples a scalar field keeps a Gaussian-process (GP) model of it and, at
//! every planning decision, asks two questions of that model thousands of times: *what is the
//! predicted value and uncertainty here?* and *how much uncertainty over the map would these
//! samples remove?* This crate answers both without refitting inside the planner:
//!
//! - [`ExactGp`]: exact GP regression with [`Kernel`]s (RBF, Matern 1/2, 3/2, 5/2; isotropic
//!   or ARD) whose hyperparameters live in log space with analytic gradients; prediction
//!   into caller buffers; log marginal likelihood, its gradient and seeded multi-start
//!   L-BFGS fitting in box bounds.
//! - **Growable Cholesky** (the central design decision): the factor of the noisy kernel
//!   matrix is stored with spare capacity, so new samples are appended in `O(n^2 k + k^3)`
//!   ([`ExactGp::add_samples`]) and the oldest removed by a rank-`k` update
//!   ([`ExactGp::remove_oldest`]); the same idea carries over to [`GridPosterior`], which
//!   keeps the posterior covariance over a fixed evaluation grid current by rank-one
//!   downdates, and to [`SequentialConditioner`], which scores candidate trajectories one
//!   sample at a time in `O(j m)` per step.
//! - [`SparseGp`]: VFE / SGPR (Titsias 2009) for missions with tens of thousands of samples,
//!   streaming at `O(M^2)` per sample.
//! - [`Regressor`], [`ModelConfig`] and [`Model`]: one interface over both back ends.
//!
//! Dense linear algebra is faer's (re-exported as [`faer`]), single-threaded unless
//! [`Parallelism::Threads`] is chosen with the `rayon` feature. Errors are the small `Copy`
//! enum [`GpError`]; NaN or infinite inputs are rejected with the offending sample's index.
//!
//! # Example: a planning decision
//!
//! ```
//! use pmcts_gp::{ExactGp, FitOptions, GridPosterior, Kernel, KernelKind, PredictiveVariance,
//!                SequentialConditioner};
//!
//! // The GP: kernel kind, signal variance, length scale, noise variance; 2-D inputs.
//! let kernel = Kernel::isotropic(KernelKind::Rbf, 1.0, 2.0).unwrap();
//! let x = [1.0, 1.0, 2.0, 5.0, 6.0, 3.0];           // three samples (row-major)
//! let y = [0.2, 0.9, -0.4];
//! let mut gp = ExactGp::fit(kernel, 0.01, &x, 2, &y, FitOptions::default()).unwrap();
//!
//! // Predictive mean and variance (latent, or including noise as scikit-learn reports it).
//! let (mut mean, mut variance) = ([0.0; 2], [0.0; 2]);
//! gp.predict(&[1.0, 1.5, 8.0, 8.0], &mut mean, &mut variance,
//!            PredictiveVariance::Observation).unwrap();
//! assert!(variance[0] < variance[1]);
//!
//! // Per decision: the posterior over a 10 x 10 evaluation grid ...
//! let grid: Vec<f64> = (0..100).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
//! let posterior = GridPosterior::new(&gp, &grid).unwrap();
//! // ... and a scratch that scores a candidate trajectory sample by sample.
//! let mut scratch = SequentialConditioner::with_capacity(&posterior, 16);
//! scratch.reset();
//! let first = scratch.add_grid_point(33).unwrap();
//! let second = scratch.add_grid_point(34).unwrap();
//! assert!(first > 0.0 && second > 0.0 && second < first);
//!
//! // After driving: the new samples extend the Cholesky factor, no refit.
//! gp.add_samples(&[3.0, 3.0, 4.0, 3.0], &[0.1, 0.0]).unwrap();
//! assert_eq!(gp.n_samples(), 5);
//! ```
//!
//! # Features
//!
//! - `std` (default): `std::error::Error` for [`GpError`] and the platform's float functions
//!   (`libm` otherwise).
//! - `serde`: `Serialize`/`Deserialize` for kernels, hyperparameters and configurations.
//! - `rayon`: lets [`Parallelism::Threads`] use faer's rayon back end.
#![no_std]
#![deny(missing_docs)]

extern crate alloc;
#[cfg(feature = "std")]
extern crate std;

pub use faer;

mod error;
mod exact;
mod grid;
mod kernel;
mod linalg;
mod math;
mod model;
mod optimize;
mod sparse;

pub use error::{GpError, Hyperparameter};
pub(crate) use exact::check_points;
pub use exact::{ExactGp, FitOptions, Parallelism, PredictiveVariance};
pub use grid::{ConditionerSegment, GridPosterior, SequentialConditioner};
pub use kernel::{Kernel, KernelKind};
pub use model::{Model, ModelConfig, Regressor};
pub use optimize::{HyperparameterFit, HyperparameterSearch};
pub use sparse::{InducingSelection, SparseConfig, SparseGp, select_inducing_points};
