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
//!   streaming at `O(M^2)` per sample. [`GridPosterior::from_sparse`] gives the planner's grid
//!   posterior a sparse back end: built from the sparse GP's factors in `O(m M^2 + m^2 M)`, it
//!   absorbs each new sample through the `M` inducing variables in `O(M^2 + M m + m^2)`,
//!   however many samples came before (the exact back end's cost grows with `n`).
//! - [`PointPredictor`] ([`GridPosterior::predictor`]): the posterior mean (and variance) at
//!   arbitrary points for maps, from weights made once; `O(n)` (exact) or `O(M)` (sparse) per
//!   point for the mean, in blocks, and `Sync` so that threads can share it.
//! - [`Regressor`], [`ModelConfig`] and [`Model`]: one interface over both back ends, for
//!   programs that use this crate alone (pmcts-sim chooses between the models itself).
//!
//! The prior mean is a constant `m` ([`FitOptions::prior_mean`], a [`PriorMean`]): zero by
//! default, the mean of the current targets (recomputed as samples come and go, on the
//! growable factor as well as in [`GridPosterior`] observations), or a fixed value. Every back
//! end fits `y - m` and predicts `m + ...`, so far from the samples predictions return to `m`
//! rather than to 0, and the marginal likelihood is that of `y - m`; data with a large offset
//! then need no inflated signal variance. [`FitOptions::normalize_output`] standardises the
//! targets instead (its offset is the sample mean).
//!
//! Dense linear algebra is faer's (re-exported as [`faer`]), single-threaded unless
//! `Parallelism::Threads` is chosen (a variant that exists only with the `rayon` feature). Errors are the small `Copy`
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
//! // A step's cells at once, each with its noise variance: the same bits, fewer row reads.
//! let noise = posterior.noise_variance();
//! let mut gains = [0.0; 2];
//! scratch.add_grid_points(&[(43, noise), (44, noise / 2.0)], &mut gains).unwrap();
//! assert!(gains.iter().all(|&gain| gain > 0.0) && scratch.len() == 4);
//!
//! // After driving: the new samples extend the Cholesky factor, no refit.
//! gp.add_samples(&[3.0, 3.0, 4.0, 3.0], &[0.1, 0.0]).unwrap();
//! assert_eq!(gp.n_samples(), 5);
//! ```
//!
//! # Example: a long mission
//!
//! ```
//! use pmcts_gp::{FitOptions, GridPosterior, Kernel, KernelKind, SparseGp};
//! let kernel = Kernel::isotropic(KernelKind::Matern52, 1.0, 2.0).unwrap();
//! // 200 samples summarised by 30 inducing points on a 6 x 5 lattice.
//! let x: Vec<f64> = (0..200).flat_map(|i| [(i % 20) as f64 * 0.5, (i / 20) as f64]).collect();
//! let y: Vec<f64> = x.chunks(2).map(|p| (0.5 * p[0]).sin() + 0.1 * p[1]).collect();
//! let inducing: Vec<f64> =
//!     (0..30).flat_map(|i| [(i % 6) as f64 * 2.0, (i / 6) as f64 * 2.25]).collect();
//! let gp = SparseGp::with_inducing(kernel, 0.01, &x, 2, &y, &inducing,
//!                                  FitOptions::default()).unwrap();
//! // The planner's grid posterior, with the sparse back end.
//! let grid: Vec<f64> = (0..100).flat_map(|i| [(i % 10) as f64, (i / 10) as f64]).collect();
//! let mut posterior = GridPosterior::from_sparse(&gp, &grid).unwrap();
//! assert_eq!(posterior.n_inducing(), Some(30));
//! // A new sample costs O(M^2 + M m + m^2), however many came before.
//! let before = posterior.total_variance();
//! posterior.observe_point(&[4.2, 9.5], (0.5f64 * 4.2).sin() + 0.95).unwrap();
//! assert!(posterior.total_variance() < before);
//! assert_eq!(posterior.n_conditioning(), 201);
//! // A map: the posterior mean at arbitrary points, O(M) each.
//! let map: Vec<f64> =
//!     (0..36).flat_map(|i| [(i % 6) as f64 * 1.7, (i / 6) as f64 * 1.7]).collect();
//! let mut mean = vec![0.0; 36];
//! posterior.predictor().mean(&map, &mut mean).unwrap();
//! assert!((mean[7] - ((0.5f64 * 1.7).sin() + 0.17)).abs() < 0.05);
//! ```
//!
//! # Features
//!
//! - `std` (default): `std::error::Error` for [`GpError`] and the platform's float functions
//!   (`libm` otherwise).
//! - `serde`: `Serialize`/`Deserialize` for kernels, hyperparameters and configurations.
//! - `rayon`: adds `Parallelism::Threads`, which runs faer's kernels on the rayon thread pool.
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
pub use exact::{ExactGp, FitOptions, Parallelism, PredictiveVariance, PriorMean};
pub use grid::{
    ConditionedCovariance, ConditionerSegment, ConditionerWork, GridPosterior, PointPredictor,
    SequentialConditioner,
};
pub use kernel::{Kernel, KernelKind};
pub use model::{Model, ModelConfig, Regressor};
pub use optimize::{HyperparameterFit, HyperparameterSearch};
pub use sparse::{
    InducingSelection, InducingUpdate, NEIGHBOUR_CORRELATION, SparseConfig, SparseGp,
    select_inducing_points, update_inducing_points,
};
