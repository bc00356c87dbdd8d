//! The crate's error type: what went wrong, and which file it came from.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The error returned by [`load_grid`](crate::load_grid) and
/// [`load_grid_with`](crate::load_grid_with).
///
/// It is the crate's single error type ([`Error`]); a loader error always carries the path of
/// the file it came from ([`Error::path`] is `Some`).
pub type LoadError = Error;

/// An error of this crate: an optional file path and the [`ErrorKind`] that says what went wrong.
///
/// Errors of the loaders name the file; errors of in-memory operations (a bad crop window, an
/// invalid configuration) have no path. `Display` prints `"<path>: <problem>"`.
///
/// The kind is boxed so that the error stays two words wide however much a variant carries
/// (dimension lists, variable names): callers keep it inside their own error types.
#[derive(Debug)]
pub struct Error {
    path: Option<PathBuf>,
    kind: Box<ErrorKind>,
}

impl Error {
    /// An error with no file attached.
    pub fn new(kind: ErrorKind) -> Self {
        Self {
            path: None,
            kind: Box::new(kind),
        }
    }

    /// An error about the file at `path`.
    pub fn with_path(path: impl Into<PathBuf>, kind: ErrorKind) -> Self {
        Self {
            path: Some(path.into()),
            kind: Box::new(kind),
        }
    }

    /// The file the error is about, if it came from a loader.
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// What went wrong.
    pub fn kind(&self) -> &ErrorKind {
        &self.kind
    }

    /// Consumes the error and returns what went wrong.
    pub fn into_kind(self) -> ErrorKind {
        *self.kind
    }
}

impl From<ErrorKind> for Error {
    fn from(kind: ErrorKind) -> Self {
        Self::new(kind)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.path {
            Some(path) => write!(f, "{}: {}", path.display(), self.kind),
            None => write!(f, "{}", self.kind),
        }
    }
}

impl std::error::Error for Error {}

/// What went wrong; every variant carries the offending value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file does not exist.
    #[error("file not found")]
    NotFound,
    /// The file exists but could not be read.
    #[error("cannot read the file: {error}")]
    Io {
        /// The operating system's error.
        error: std::io::Error,
    },
    /// The extension does not name a supported format.
    #[error(
        "unknown file extension {extension:?}; expected .npy, .npz, .csv (.tsv, .txt) or .nc (.nc4, .netcdf)"
    )]
    UnknownExtension {
        /// The extension found (empty when the file name has none).
        extension: String,
    },
    /// The file is not a valid file of its format (corrupt, truncated, or another format).
    #[error("not a valid {format} file: {message}")]
    Format {
        /// The format the extension promised.
        format: &'static str,
        /// What the parser reported.
        message: String,
    },
    /// An array (npz) or variable (NetCDF) name was given for a format that holds a single grid.
    #[error("an array name ({name:?}) was given, but a {format} file holds a single grid")]
    UnexpectedArrayName {
        /// The name given.
        name: String,
        /// The format of the file.
        format: &'static str,
    },
    /// No array or variable has the requested name.
    #[error("no array or variable named {name:?}; available: {}", list(available))]
    UnknownArray {
        /// The name requested.
        name: String,
        /// The names the file holds.
        available: Vec<String>,
    },
    /// No name was given and the file holds several 2-D arrays or data variables.
    #[error("several 2-D grids, choose one by name: {}", list(candidates))]
    AmbiguousArray {
        /// The 2-D arrays or data variables found.
        candidates: Vec<String>,
    },
    /// No name was given and the file holds no 2-D array or data variable.
    #[error("no 2-D array or data variable; available: {}", list(available))]
    NoGridArray {
        /// The names the file holds.
        available: Vec<String>,
    },
    /// The array is not 2-D.
    #[error("array {name:?} has shape {shape:?} ({} dimensions); a grid must be 2-D", shape.len())]
    Rank {
        /// The array or variable name (the file stem for `.npy`).
        name: String,
        /// Its shape.
        shape: Vec<usize>,
    },
    /// The element type cannot be read as numbers.
    #[error("array {name:?} has unsupported element type {dtype}")]
    UnsupportedDtype {
        /// The array or variable name.
        name: String,
        /// The type as the format spells it (e.g. `<U5`, `string`).
        dtype: String,
    },
    /// The grid has no cells.
    #[error("the grid is empty ({rows} x {cols})")]
    EmptyGrid {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// Every cell of the grid is masked (fill value, NaN or infinite).
    #[error("every cell of the {rows} x {cols} grid is masked")]
    AllMasked {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
    },
    /// A coordinate value is NaN or infinite.
    #[error("coordinate {name:?} has the non-finite value {value} at index {index}")]
    NonFiniteCoordinates {
        /// The coordinate array or variable.
        name: String,
        /// Position of the bad value.
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// A coordinate does not run strictly one way (or a longitude runs backwards).
    #[error("coordinate {name:?} is not strictly {expected} at index {index}")]
    NonMonotonicCoordinates {
        /// The coordinate array or variable.
        name: String,
        /// Position where the order breaks.
        index: usize,
        /// The order required: `"increasing"` or `"monotonic"`.
        expected: &'static str,
    },
    /// An extent has a non-finite bound or an empty span.
    #[error(
        "invalid extent x {x_min}..{x_max}, y {y_min}..{y_max}: bounds must be finite with min < max"
    )]
    InvalidExtent {
        /// Lower x bound.
        x_min: f64,
        /// Upper x bound.
        x_max: f64,
        /// Lower y bound.
        y_min: f64,
        /// Upper y bound.
        y_max: f64,
    },
    /// A CSV field is neither a number nor a masked-cell marker.
    #[error("line {line}, column {column}: {text:?} is not a number")]
    InvalidNumber {
        /// 1-based line in the file.
        line: u64,
        /// 1-based column.
        column: usize,
        /// The field's text.
        text: String,
    },
    /// A CSV row has a different number of fields than the first data row.
    #[error("line {line} has {found} fields, expected {expected} like the first data row")]
    RaggedRow {
        /// 1-based line in the file.
        line: u64,
        /// Number of fields of the first data row.
        expected: usize,
        /// Number of fields on this line.
        found: usize,
    },
    /// A dimension selection was given for a format that has no dimensions to select.
    #[error(
        "a dimension selection ({}) was given, but a {format} file holds 2-D arrays without leading dimensions",
        list(dimensions)
    )]
    UnexpectedSelection {
        /// The dimensions named by the selection.
        dimensions: Vec<String>,
        /// The format of the file.
        format: &'static str,
    },
    /// A selection names a dimension the variable does not have.
    #[error(
        "variable {variable:?} has no dimension {dimension:?}; its dimensions: {}",
        list(available)
    )]
    UnknownDimension {
        /// The variable.
        variable: String,
        /// The dimension named by the selection.
        dimension: String,
        /// The variable's dimensions, outermost first.
        available: Vec<String>,
    },
    /// A selection names one of the two grid dimensions (the last two) of the variable.
    #[error(
        "dimension {dimension:?} is a grid dimension of variable {variable:?} (its last two dimensions are the grid); only leading dimensions can be selected"
    )]
    GridDimensionSelected {
        /// The variable.
        variable: String,
        /// The grid dimension named by the selection.
        dimension: String,
    },
    /// A selected index is past the end of its dimension.
    #[error("index {index} is out of range for dimension {dimension:?} of length {len}")]
    SelectionOutOfRange {
        /// The dimension.
        dimension: String,
        /// The index requested.
        index: usize,
        /// The dimension's length.
        len: usize,
    },
    /// The variable has leading dimensions longer than 1 and no index was selected for them.
    #[error(
        "variable {variable} has leading {} {}; select one index{}, e.g. {}",
        if dimensions.len() == 1 { "dimension" } else { "dimensions" },
        dimensions.iter().map(|(name, len)| format!("{name} ({len})")).collect::<Vec<_>>().join(", "),
        if dimensions.len() == 1 { "" } else { " of each" },
        dimensions.iter().map(|(name, _)| format!("{name}=0")).collect::<Vec<_>>().join(" "),
    )]
    UnselectedDimension {
        /// The variable.
        variable: String,
        /// The unselected leading dimensions and their lengths, outermost first.
        dimensions: Vec<(String, usize)>,
    },
    /// A leading dimension of the variable has length 0: there is no slice to read.
    #[error("variable {variable:?} holds no data: its dimension {dimension:?} has length 0")]
    EmptyDimension {
        /// The variable.
        variable: String,
        /// The dimension of length 0.
        dimension: String,
    },
    /// The grid to read has more cells than the loader accepts (a corrupt header, or a grid
    /// too large to hold in memory).
    #[error("variable {name:?} has a {rows} x {cols} grid, more than the limit of {limit} cells")]
    GridTooLarge {
        /// The variable.
        name: String,
        /// Number of rows.
        rows: u64,
        /// Number of columns.
        cols: u64,
        /// The largest number of cells accepted.
        limit: u64,
    },
    /// A selection text is not of the form `DIM=INDEX`.
    #[error("invalid selection {text:?}: {problem}; expected DIM=INDEX, e.g. time=0")]
    InvalidSelection {
        /// The text given.
        text: String,
        /// What is wrong with it.
        problem: &'static str,
    },
    /// The number of values does not match `rows * cols`.
    #[error("{len} values cannot fill a {rows} x {cols} grid")]
    ShapeMismatch {
        /// Number of rows.
        rows: usize,
        /// Number of columns.
        cols: usize,
        /// Number of values given.
        len: usize,
    },
    /// An index window is empty or reaches outside the grid.
    #[error(
        "window rows {row_range:?}, cols {col_range:?} is empty or outside the {rows} x {cols} grid"
    )]
    InvalidWindow {
        /// Rows requested.
        row_range: Range<usize>,
        /// Columns requested.
        col_range: Range<usize>,
        /// Rows of the grid.
        rows: usize,
        /// Columns of the grid.
        cols: usize,
    },
    /// A coordinate window contains no cell centre of the grid.
    #[error("window x {x_min}..{x_max}, y {y_min}..{y_max} contains no cell centre of the grid")]
    EmptyWindow {
        /// Lower x bound of the window.
        x_min: f64,
        /// Upper x bound of the window.
        x_max: f64,
        /// Lower y bound of the window.
        y_min: f64,
        /// Upper y bound of the window.
        y_max: f64,
    },
    /// A down-sampling block is zero or larger than the grid.
    #[error("block {block_rows} x {block_cols} does not fit the {rows} x {cols} grid")]
    InvalidBlock {
        /// Rows per block.
        block_rows: usize,
        /// Columns per block.
        block_cols: usize,
        /// Rows of the grid.
        rows: usize,
        /// Columns of the grid.
        cols: usize,
    },
    /// A configuration value is out of its domain.
    #[error("invalid {name} = {value}: expected {expected}")]
    InvalidParameter {
        /// The parameter.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The domain it must lie in.
        expected: &'static str,
    },
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "(none)".to_owned()
    } else {
        names.join(", ")
    }
}
