//! The crate's error type.

use pmcts_core::pareto::ParetoError;

/// Why a metric could not be computed or a record not be kept.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// The ground truth and the estimate have different lengths.
    #[error("ground truth has {truth} cells but the estimate has {estimate}")]
    LengthMismatch {
        /// Number of ground-truth cells.
        truth: usize,
        /// Number of estimate cells.
        estimate: usize,
    },
    /// Every ground-truth cell is masked (NaN or infinite), or there are no cells.
    #[error("no finite ground-truth cell among {n_cells}")]
    NoValidCells {
        /// Number of cells given.
        n_cells: usize,
    },
    /// No ground-truth cell lies strictly above the median (for example a constant field).
    #[error("no ground-truth cell lies above the median {median} of the {n_valid} finite cells")]
    NoHotspots {
        /// The median of the finite cells.
        median: f64,
        /// Number of finite cells.
        n_valid: usize,
    },
    /// The estimate is NaN or infinite at a cell where the ground truth is finite.
    #[error("estimate at cell {index} is {value}, but the ground truth there is finite")]
    NonFiniteEstimate {
        /// Index of the cell.
        index: usize,
        /// The estimate there.
        value: f64,
    },
    /// A fraction of samples was asked for with no samples.
    #[error("no samples given, so the fraction of samples in hotspots is undefined")]
    NoSamples,
    /// A sample's cell index is not a cell of the grid.
    #[error("sample {sample} is in cell {cell}, but the grid has {n_cells} cells")]
    SampleCellOutOfRange {
        /// Position of the sample in the given list.
        sample: usize,
        /// Its cell index.
        cell: usize,
        /// Number of cells of the grid.
        n_cells: usize,
    },
    /// A fraction given by the caller is not in `[0, 1]`.
    #[error("hotspot fraction must be in [0, 1], got {value}")]
    FractionOutOfRange {
        /// The value given.
        value: f64,
    },
    /// A record's sample count is smaller than the previous record's.
    #[error("sample count {given} recorded after {previous}; counts must not decrease")]
    SamplesDecreased {
        /// The previous record's sample count.
        previous: usize,
        /// The sample count given.
        given: usize,
    },
    /// A recorder's columns have different lengths (from deserialized data).
    #[error("recorder column {column} has {len} entries but n_samples has {expected}")]
    ColumnLength {
        /// Name of the column.
        column: &'static str,
        /// Its length.
        len: usize,
        /// Length of the `n_samples` column.
        expected: usize,
    },
    /// An objective vector's length differs from the reference point's.
    #[error("objective vector {index} has {len} objectives, the reference point has {expected}")]
    VectorDimension {
        /// Index of the vector.
        index: usize,
        /// Its length.
        len: usize,
        /// Length of the reference point.
        expected: usize,
    },
    /// The hypervolume computation in `pmcts-core` rejected its input.
    #[error("hypervolume: {0}")]
    Pareto(#[from] ParetoError),
}
