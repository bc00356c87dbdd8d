//! Rust errors as Python exceptions: `pmcts.PmctsError` and the [`IntoPyResult`] conversion.
//!
//! Bad input (a shape, a NaN, a negative variance, an unknown name) raises the built-in
//! `ValueError` (or `TypeError` for a wrong dtype); every other failure, such as a kernel matrix
//! that stays singular after the largest jitter, raises `pmcts.PmctsError`. The message is always
//! the Rust error's `Display` text, so Python users read the same words as Rust users. A planner
//! with no motion that stays on water raises `pmcts.StuckError`, a `PmctsError`.
//!
//! To bind a new crate's error type, add one `impl IntoPyResult` below that sorts its variants
//! into "bad input" and "failure".

use pmcts_core::pareto::ParetoError;
use pmcts_experiment::ExperimentError;
use pmcts_gp::GpError;
use pmcts_sim::SimError;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    pmcts,
    PmctsError,
    PyException,
    "Base class of the failures of pmcts that are not bad input.\n\n\
     Bad input (wrong shapes, NaN, negative variances, unknown names) raises ``ValueError`` or\n\
     ``TypeError`` instead. A ``PmctsError`` is raised, for example, when a kernel matrix stays\n\
     non positive definite even with the largest jitter, or when a model is used before it was\n\
     fitted. The message is the Rust error's text."
);

pyo3::create_exception!(
    pmcts,
    StuckError,
    PmctsError,
    "No motion from the robot's pose stays on water (or in the area).\n\n\
     Raised by ``Planner.plan`` when every primitive would leave the allowed cells and the\n\
     robot cannot loiter there, or has loitered a whole circle without finding one and no\n\
     pose of that circle has an escape path. The\n\
     planner never returns a motion that leaves water instead; nothing changed, so the robot\n\
     may be moved (by hand, or by its own recovery behaviour) and ``plan`` called again."
);

/// A `ValueError` with this message.
pub(crate) fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// A `pmcts.PmctsError` with this message.
pub(crate) fn pmcts_error(message: impl Into<String>) -> PyErr {
    PmctsError::new_err(message.into())
}

/// Turns a Rust `Result` into a `PyResult`, choosing the Python exception class from the error.
pub(crate) trait IntoPyResult<T> {
    /// The value, or the error as the matching Python exception.
    fn into_py_result(self) -> PyResult<T>;
}

impl<T> IntoPyResult<T> for Result<T, GpError> {
    fn into_py_result(self) -> PyResult<T> {
        self.map_err(|error| match error {
            GpError::NonFiniteInput { .. }
            | GpError::NonFiniteTarget { .. }
            | GpError::DimensionMismatch { .. }
            | GpError::InvalidHyperparameter { .. }
            | GpError::IndexOutOfRange { .. }
            | GpError::NotEnoughSamples { .. }
            | GpError::InvalidConfig { .. } => value_error(error.to_string()),
            // NotPositiveDefinite, and any variant added later: a failure, not bad input.
            _ => pmcts_error(error.to_string()),
        })
    }
}

impl<T> IntoPyResult<T> for Result<T, ParetoError> {
    fn into_py_result(self) -> PyResult<T> {
        // Every Pareto error is about the input: the shape, the reference point, a NaN.
        self.map_err(|error| value_error(error.to_string()))
    }
}

/// A simulator error as the matching Python exception.
fn sim_error(error: SimError) -> PyErr {
    match error {
        // A setting, a sample, a grid file: input.
        SimError::InvalidConfig { .. } | SimError::LoadGrid { .. } | SimError::Field { .. } => {
            value_error(error.to_string())
        }
        SimError::Stuck { .. } => StuckError::new_err(error.to_string()),
        // A model that cannot be factorised, files that cannot be written, a pose with no path,
        // and any variant added later.
        _ => pmcts_error(error.to_string()),
    }
}

impl<T> IntoPyResult<T> for Result<T, SimError> {
    fn into_py_result(self) -> PyResult<T> {
        self.map_err(sim_error)
    }
}

impl<T> IntoPyResult<T> for Result<T, ExperimentError> {
    fn into_py_result(self) -> PyResult<T> {
        self.map_err(|error| match error {
            // An experiment file or name, an option: input.
            ExperimentError::ConfigSyntax { .. }
            | ExperimentError::ConfigValue { .. }
            | ExperimentError::UnknownExperiment { .. }
            | ExperimentError::Option { .. } => value_error(error.to_string()),
            // The simulator's own error, outside any trial: by the simulator's rules.
            ExperimentError::Sim(error) => sim_error(error),
            // Failed trials (whatever their cause), files that cannot be read or written, stored
            // results of another configuration, and any variant added later.
            _ => pmcts_error(error.to_string()),
        })
    }
}
