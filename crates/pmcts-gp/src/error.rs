//! The crate's error type, [`GpError`]: small, `Copy`, and carrying the offending value.

use core::fmt;

/// Which hyperparameter a [`GpError::InvalidHyperparameter`] is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Hyperparameter {
    /// The kernel's signal (output) variance.
    SignalVariance,
    /// A length scale; `index` is the input dimension (0 for an isotropic kernel).
    LengthScale {
        /// Input dimension of the length scale.
        index: usize,
    },
    /// The observation noise variance.
    NoiseVariance,
    /// A bound or other setting of the hyperparameter search; `index` is its position in the
    /// log-space parameter vector.
    Bound {
        /// Position in the log-space parameter vector.
        index: usize,
    },
}

/// Everything that can go wrong in this crate.
///
/// Errors are detected when data or configuration enters the crate (fit, add, construct); the
/// hot paths (prediction, variance-reduction steps) then only fail on a genuinely singular
/// system.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum GpError {
    /// An input coordinate is NaN or infinite; `index` is the sample (row) it belongs to.
    NonFiniteInput {
        /// Sample index (row of the input matrix).
        index: usize,
    },
    /// A target value is NaN or infinite; `index` is the sample it belongs to.
    NonFiniteTarget {
        /// Sample index.
        index: usize,
    },
    /// A length or dimension does not match what the model expects.
    DimensionMismatch {
        /// The expected length or dimension.
        expected: usize,
        /// The length or dimension that was passed.
        found: usize,
    },
    /// A matrix stayed non positive definite after the largest allowed jitter; `pivot` is the
    /// first pivot that was not positive.
    NotPositiveDefinite {
        /// Index of the failing pivot.
        pivot: usize,
    },
    /// A hyperparameter (or search bound) is not finite or not positive.
    InvalidHyperparameter {
        /// Which hyperparameter.
        which: Hyperparameter,
        /// The rejected value.
        value: f64,
    },
    /// An index (for example a grid point) is out of range.
    IndexOutOfRange {
        /// The rejected index.
        index: usize,
        /// The number of valid indices.
        len: usize,
    },
    /// More samples were asked for than the model holds (for example in `remove_oldest`).
    NotEnoughSamples {
        /// How many samples were requested.
        requested: usize,
        /// How many samples are available.
        available: usize,
    },
    /// A configuration value is out of its valid range (for example zero inducing points).
    InvalidConfig {
        /// A short name of the setting.
        setting: &'static str,
        /// The rejected value, as a float.
        value: f64,
    },
}

impl GpError {
    /// `Ok` when a length is the one expected, [`GpError::DimensionMismatch`] otherwise.
    pub(crate) fn check_length(expected: usize, found: usize) -> Result<(), GpError> {
        if found == expected {
            Ok(())
        } else {
            Err(GpError::DimensionMismatch { expected, found })
        }
    }
}

impl fmt::Display for GpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            GpError::NonFiniteInput { index } => {
                write!(f, "input of sample {index} is NaN or infinite")
            }
            GpError::NonFiniteTarget { index } => {
                write!(f, "target of sample {index} is NaN or infinite")
            }
            GpError::DimensionMismatch { expected, found } => {
                write!(f, "dimension mismatch: expected {expected}, found {found}")
            }
            GpError::NotPositiveDefinite { pivot } => write!(
                f,
                "matrix not positive definite at pivot {pivot} even with the largest jitter"
            ),
            GpError::InvalidHyperparameter { which, value } => {
                write!(
                    f,
                    "invalid hyperparameter {which:?}: {value} (must be finite and > 0)"
                )
            }
            GpError::IndexOutOfRange { index, len } => {
                write!(f, "index {index} out of range for length {len}")
            }
            GpError::NotEnoughSamples {
                requested,
                available,
            } => write!(
                f,
                "requested {requested} samples but only {available} are available"
            ),
            GpError::InvalidConfig { setting, value } => {
                write!(f, "invalid configuration: {setting} = {value}")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for GpError {}
