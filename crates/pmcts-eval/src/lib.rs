//! The scorecard of an informative-planning mission: how well the robot's estimate of a field
//! matches the ground truth, and how good a set of objective vectors is.
//!
//! Metrics follow the paper: RMSE and MAE over the grid, the same two over the *hotspots* (cells
//! whose ground truth is strictly above its median), and the fraction of the robot's samples
//! that fall in hotspots. A [`Recorder`] keeps them against the number of samples taken, and
//! [`hypervolume`] scores a Pareto front through `pmcts-core`. [`PredictiveMetrics`] scores a
//! probabilistic map (mean and standard deviation at evaluation points: SMSE, MSLL, NLPD) as the
//! sparse-GP mapping literature reports it.
//!
//! Central design decision: a grid is a flat slice of `f64` in which a non-finite ground-truth
//! value (NaN, the usual marker of land or missing data) marks a masked cell. A masked cell is
//! never a hotspot, is left out of the median and of every metric, and the estimate there is
//! ignored. Each metric comes in two forms: the plain one of the public contract
//! (`rmse(truth, estimate) -> f64`) returns NaN when the metric is undefined (different lengths,
//! no unmasked cell, no hotspot, a non-finite estimate at an unmasked cell, no samples), and a
//! `try_` twin returns an [`EvalError`] saying which. For a whole mission, [`GroundTruth`]
//! computes the median and hotspot mask once and scores each estimate in one pass. No I/O.
//!
//! ```
//! use pmcts_eval::{GroundTruth, Recorder, hotspot_mask, rmse};
//!
//! // A 2 x 3 grid, row-major, with one masked cell. The median of 1, 2, 3, 4, 8 is 3.
//! let truth = [1.0, 4.0, f64::NAN, 2.0, 8.0, 3.0];
//! let estimate = [1.0, 3.0, 0.0, 2.0, 6.0, 3.0];
//! assert_eq!(hotspot_mask(&truth), [false, true, false, false, true, false]);
//! // Errors 0, -1, 0, -2, 0 over the five unmasked cells.
//! assert!((rmse(&truth, &estimate) - 1.0).abs() < 1e-15);
//!
//! let ground_truth = GroundTruth::new(&truth)?;
//! // Three samples so far, in cells 1, 3 and 4: two of them in hotspots.
//! let metrics = ground_truth.metrics(&estimate, &[1, 3, 4])?;
//! assert!((metrics.hotspot_mae - 1.5).abs() < 1e-15);
//! assert!((metrics.hotspot_fraction - 2.0 / 3.0).abs() < 1e-15);
//!
//! let mut recorder = Recorder::new();
//! recorder.record(3, metrics)?;
//! assert_eq!(recorder.n_samples(), [3]);
//! # Ok::<(), pmcts_eval::EvalError>(())
//! ```

#![deny(missing_docs)]

mod error;
mod metrics;
mod predictive;
mod recorder;

pub use error::EvalError;
pub use metrics::{
    GroundTruth, Metric, Metrics, SampleTally, finite_median, hotspot_fraction, hotspot_mae,
    hotspot_mask, hotspot_rmse, mae, peak_mask, rmse, try_hotspot_fraction,
    try_hotspot_fraction_by, try_hotspot_mae, try_hotspot_rmse, try_mae, try_rmse,
};
pub use predictive::PredictiveMetrics;
pub use recorder::Recorder;

/// Hypervolume of row-major objective vectors (`n_objectives` values each; every objective
/// maximised) with respect to `reference`, for 1, 2 or 3 objectives: the volume they dominate
/// above the reference point. Points that do not beat the reference in every objective add
/// nothing. Delegates to [`pmcts_core::pareto::hypervolume`]; its errors (a NaN or infinite
/// coordinate, ragged input, an unsupported dimension) come back as [`EvalError::Pareto`].
///
/// ```
/// // Two boxes 2 x 1 and 1 x 2 overlapping in a unit square.
/// let area = pmcts_eval::hypervolume(&[2.0, 1.0, 1.0, 2.0], 2, &[0.0, 0.0]).unwrap();
/// assert_eq!(area, 3.0);
/// ```
pub fn hypervolume(
    points: &[f64],
    n_objectives: usize,
    reference: &[f64],
) -> Result<f64, EvalError> {
    Ok(pmcts_core::pareto::hypervolume(
        points,
        n_objectives,
        reference,
    )?)
}

/// Hypervolume of a set of objective vectors given one slice per vector, each as long as
/// `reference`; see [`hypervolume`].
pub fn hypervolume_of_vectors<V: AsRef<[f64]>>(
    vectors: &[V],
    reference: &[f64],
) -> Result<f64, EvalError> {
    let n_objectives = reference.len();
    let mut points = Vec::with_capacity(vectors.len() * n_objectives);
    for (index, vector) in vectors.iter().enumerate() {
        let vector = vector.as_ref();
        if vector.len() != n_objectives {
            return Err(EvalError::VectorDimension {
                index,
                len: vector.len(),
                expected: n_objectives,
            });
        }
        points.extend_from_slice(vector);
    }
    hypervolume(&points, n_objectives, reference)
}
