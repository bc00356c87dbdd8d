//! The crate's error type.

use alloc::string::String;
use core::fmt;

/// Why a motion configuration, path or query was rejected.
///
/// Every variant carries the offending value so that the message can name it.
#[derive(Clone, Debug, PartialEq)]
#[non_exhaustive]
pub enum MotionError {
    /// A parameter that must be finite and strictly positive was not.
    NotPositive {
        /// Which parameter (for example `"min_turning_radius"`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be finite and non-negative was not.
    Negative {
        /// Which parameter (for example `"max_heading_change"`).
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A pose had a NaN or infinite component.
    NonFinitePose {
        /// The x coordinate given.
        x: f64,
        /// The y coordinate given.
        y: f64,
        /// The heading given.
        theta: f64,
    },
    /// A workspace rectangle was empty, inverted or not finite.
    InvalidWorkspace {
        /// Lower x bound given.
        x_min: f64,
        /// Upper x bound given.
        x_max: f64,
        /// Lower y bound given.
        y_min: f64,
        /// Upper y bound given.
        y_max: f64,
    },
    /// A primitive set would offer no primitive at all.
    EmptyPrimitiveSet,
    /// A fan's largest heading change is not in `[0, pi]`.
    HeadingChangeOutOfRange {
        /// The value given, in radians.
        max_heading_change: f64,
    },
    /// A caller-provided buffer cannot hold every output.
    BufferTooSmall {
        /// How many elements are needed.
        needed: usize,
        /// How many the buffer holds.
        available: usize,
    },
    /// Two slices that must have equal lengths do not.
    LengthMismatch {
        /// Length of the input slice.
        inputs: usize,
        /// Length of the output slice.
        outputs: usize,
    },
    /// A string is not one of the six Dubins words.
    UnknownWord {
        /// The text given.
        text: String,
    },
}

impl fmt::Display for MotionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NotPositive { name, value } => {
                write!(f, "{name} must be finite and positive, got {value}")
            }
            Self::Negative { name, value } => {
                write!(f, "{name} must be finite and non-negative, got {value}")
            }
            Self::NonFinitePose { x, y, theta } => {
                write!(
                    f,
                    "pose components must be finite, got (x {x}, y {y}, theta {theta})"
                )
            }
            Self::InvalidWorkspace {
                x_min,
                x_max,
                y_min,
                y_max,
            } => write!(
                f,
                "workspace needs finite bounds with x_min < x_max and y_min < y_max, \
                 got x [{x_min}, {x_max}], y [{y_min}, {y_max}]"
            ),
            Self::EmptyPrimitiveSet => write!(f, "the primitive set offers no primitive"),
            Self::HeadingChangeOutOfRange { max_heading_change } => write!(
                f,
                "max_heading_change must be in [0, pi] radians, got {max_heading_change}"
            ),
            Self::BufferTooSmall { needed, available } => {
                write!(
                    f,
                    "output buffer holds {available} elements but {needed} are needed"
                )
            }
            Self::LengthMismatch { inputs, outputs } => {
                write!(f, "{inputs} inputs but an output buffer of {outputs}")
            }
            Self::UnknownWord { text } => write!(
                f,
                "{text:?} is not a Dubins word (expected LSL, LSR, RSL, RSR, RLR or LRL)"
            ),
        }
    }
}

impl core::error::Error for MotionError {}
