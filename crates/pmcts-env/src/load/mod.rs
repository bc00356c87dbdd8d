//! `load_grid` / `load_grid_with`: read a 2-D grid from a `.npy`, `.npz`, `.csv` or NetCDF file.

mod delimited;
#[cfg(feature = "netcdf")]
mod netcdf;
mod numpy;

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::{Error, ErrorKind, LoadError};
use crate::field::Extent;
use crate::grid::{Georeferencing, GridField, RowOrder};

/// The file formats [`load_grid`] reads, chosen by extension (case-insensitive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum GridFormat {
    /// NumPy `.npy`: one array.
    Npy,
    /// NumPy `.npz`: a zip archive of named arrays (stored or deflated).
    Npz,
    /// A numeric matrix in text: `.csv`, `.tsv` or `.txt`.
    Csv,
    /// NetCDF: `.nc`, `.nc4` or `.netcdf`; classic (CDF-1, CDF-2, CDF-5) or netCDF-4 (HDF5,
    /// with deflate and shuffle), read in pure Rust.
    Netcdf,
}

impl GridFormat {
    /// The format a path's extension names.
    ///
    /// # Errors
    /// [`ErrorKind::UnknownExtension`] (naming the path) for any other extension, or none.
    pub fn from_path(path: &Path) -> Result<Self, LoadError> {
        Self::from_extension(path).map_err(|kind| LoadError::with_path(path, kind))
    }

    fn from_extension(path: &Path) -> Result<Self, ErrorKind> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        match extension.to_ascii_lowercase().as_str() {
            "npy" => Ok(Self::Npy),
            "npz" => Ok(Self::Npz),
            "csv" | "tsv" | "txt" => Ok(Self::Csv),
            "nc" | "nc4" | "netcdf" => Ok(Self::Netcdf),
            _ => Err(ErrorKind::UnknownExtension { extension }),
        }
    }

    /// The name used in error messages.
    pub fn name(self) -> &'static str {
        match self {
            Self::Npy => "NumPy .npy",
            Self::Npz => "NumPy .npz",
            Self::Csv => "CSV",
            Self::Netcdf => "NetCDF",
        }
    }
}

/// What to read from a grid file: which array or variable, and which slice of a NetCDF
/// variable's leading dimensions. The default reads the single grid of the file.
///
/// ```
/// use pmcts_env::LoadOptions;
///
/// // Time step 3 of the variable `sst` (over time, lat, lon).
/// let options = LoadOptions::new().array("sst").select("time", 3);
/// assert_eq!(options.array.as_deref(), Some("sst"));
/// assert_eq!(options.select.get("time"), Some(&3));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[non_exhaustive]
pub struct LoadOptions {
    /// The array of an `.npz` or the variable of a NetCDF file; `None` picks the single grid.
    pub array: Option<String>,
    /// One index per leading dimension of a NetCDF variable, by dimension name (e.g.
    /// `time = 3`). Leading dimensions of length 1 need no entry.
    pub select: BTreeMap<String, usize>,
}

impl LoadOptions {
    /// Reads the single grid of the file, no selection.
    pub fn new() -> Self {
        Self::default()
    }

    /// Reads the array (npz) or variable (NetCDF) `name`.
    #[must_use]
    pub fn array(mut self, name: impl Into<String>) -> Self {
        self.array = Some(name.into());
        self
    }

    /// Reads index `index` of the leading dimension `dimension` (a later call for the same
    /// dimension replaces the index).
    #[must_use]
    pub fn select(mut self, dimension: impl Into<String>, index: usize) -> Self {
        self.select.insert(dimension.into(), index);
        self
    }
}

/// Parses a selection as a command line or a config spells it: `"time=3"` gives
/// `("time", 3)`. Spaces around the name and the index are ignored.
///
/// ```
/// assert_eq!(pmcts_env::parse_selection("time=3")?, ("time".to_owned(), 3));
/// assert!(pmcts_env::parse_selection("time").is_err());
/// # Ok::<(), pmcts_env::Error>(())
/// ```
///
/// # Errors
/// [`ErrorKind::InvalidSelection`] (without a path) when there is no `=`, the dimension name is
/// empty, or the index is not a non-negative whole number.
pub fn parse_selection(text: &str) -> Result<(String, usize), Error> {
    let invalid = |problem| ErrorKind::InvalidSelection {
        text: text.to_owned(),
        problem,
    };
    let (dimension, index) = text.split_once('=').ok_or_else(|| invalid("no `=`"))?;
    let (dimension, index) = (dimension.trim(), index.trim());
    if dimension.is_empty() {
        return Err(invalid("the dimension name is empty").into());
    }
    if index.is_empty() {
        return Err(invalid("the index is empty").into());
    }
    let index = if index.bytes().all(|b| b.is_ascii_digit()) {
        index
            .parse::<usize>()
            .map_err(|_| invalid("the index is too large"))?
    } else {
        return Err(invalid("the index is not a non-negative whole number").into());
    };
    Ok((dimension.to_owned(), index))
}

/// Loads a 2-D grid; the format comes from the extension (see [`GridFormat`]). The shorthand
/// of [`load_grid_with`] without a selection: `array` names the array in an `.npz` or the
/// variable in a NetCDF file.
///
/// # Errors
/// As [`load_grid_with`].
pub fn load_grid(path: &Path, array: Option<&str>) -> Result<GridField, LoadError> {
    let options = LoadOptions {
        array: array.map(str::to_owned),
        select: BTreeMap::new(),
    };
    load_grid_with(path, &options)
}

/// Loads a 2-D grid as `options` say; the format comes from the extension (see
/// [`GridFormat`]).
///
/// [`LoadOptions::array`] names the array in an `.npz` or the variable in a NetCDF file;
/// `None` picks the single 2-D array (npz) or the single grid variable (NetCDF) and fails
/// listing the candidates when there are several. A `.npy` or CSV file holds one grid, so the
/// name must be `None` for them. [`LoadOptions::select`] picks a slice of a NetCDF variable's
/// leading dimensions and must be empty for the other formats.
///
/// What each loader does:
/// * **`.npy` / `.npz`**: element types `f4`, `f8`, `i1`-`i8`, `u1`-`u8` and `b1`, either byte
///   order, C or Fortran order; the array must be 2-D. In an npz, 1-D arrays named
///   `lat`/`latitude` and `lon`/`longitude` whose lengths match the rows and columns
///   georeference the grid as in NetCDF below ([`Georeferencing::Coordinates`]).
/// * **CSV**: one grid row per line, delimiter detected from the first data line (`;`, tab, `,`,
///   else runs of whitespace); lines starting with `#` are comments. The first line is taken as
///   a header, and skipped, when one of its fields is neither a number nor a masked marker.
///   Empty fields, `nan`, `na`, `n/a` and `null` (any case) are masked cells.
/// * **NetCDF** (classic CDF-1/2/5 or netCDF-4, CF conventions), read by a pure-Rust reader:
///   the last two dimensions of the variable are the grid (rows, columns). Every leading
///   dimension (such as `time`) longer than 1 needs an index in the selection, and only that
///   slice is read; leading dimensions of length 1 are dropped. `_FillValue` (or, without it,
///   the netCDF default fill of the type, except for 8-bit types), `missing_value`, values
///   outside `valid_min`/`valid_max`/`valid_range`, and NaN become masked cells; then
///   `scale_factor` and `add_offset` are applied. The grid variable chosen by default is the
///   single numeric variable of at least two dimensions that is not a coordinate: not named
///   like its dimension, not named by another variable's `coordinates` or `bounds`, without
///   degree units. When the two grid dimensions have 1-D coordinate variables the extent is
///   set from them ([`Georeferencing::Coordinates`]). Otherwise, when 2-D latitude and
///   longitude variables over the two grid dimensions exist (named by the `coordinates`
///   attribute, or identified by `standard_name`, degree units or a `lat`/`lon` name, like
///   NEMO's `nav_lat(y, x)` and `nav_lon(y, x)`), the grid is curvilinear: it keeps the index
///   extent and records the two variables ([`Georeferencing::Curvilinear`]); its row order is
///   [`RowOrder::BottomToTop`] when the latitude grows from the first row to the last.
///   A grid of more than 2^28 cells is refused.
///
/// Georeferencing from coordinates (npz or NetCDF): the coordinates are cell centres, assumed
/// evenly spaced; the extent reaches half a step beyond the first and last centre. The column
/// coordinate must increase; a decreasing row coordinate (north first) gives
/// [`RowOrder::TopToBottom`], an increasing one [`RowOrder::BottomToTop`]. With fewer than two
/// values on an axis the grid keeps the index extent `[0, cols] x [0, rows]`
/// ([`Georeferencing::Index`], as for every grid without coordinates).
///
/// Every non-finite value is a masked cell, and `get(row, col)` returns the stored array
/// unchanged: row 0 is the first stored row.
///
/// # Errors
/// A [`LoadError`] naming the file, with one of: [`ErrorKind::NotFound`], [`ErrorKind::Io`],
/// [`ErrorKind::UnknownExtension`], [`ErrorKind::Format`] (also for a truncated or corrupt
/// NetCDF file), [`ErrorKind::UnexpectedArrayName`], [`ErrorKind::UnexpectedSelection`],
/// [`ErrorKind::UnknownArray`], [`ErrorKind::AmbiguousArray`], [`ErrorKind::NoGridArray`],
/// [`ErrorKind::Rank`], [`ErrorKind::UnsupportedDtype`], [`ErrorKind::UnknownDimension`],
/// [`ErrorKind::GridDimensionSelected`], [`ErrorKind::SelectionOutOfRange`],
/// [`ErrorKind::UnselectedDimension`], [`ErrorKind::EmptyDimension`],
/// [`ErrorKind::GridTooLarge`], [`ErrorKind::EmptyGrid`], [`ErrorKind::AllMasked`],
/// [`ErrorKind::NonFiniteCoordinates`], [`ErrorKind::NonMonotonicCoordinates`],
/// [`ErrorKind::InvalidExtent`], [`ErrorKind::InvalidNumber`] or [`ErrorKind::RaggedRow`].
pub fn load_grid_with(path: &Path, options: &LoadOptions) -> Result<GridField, LoadError> {
    load(path, options).map_err(|kind| LoadError::with_path(path, kind))
}

fn load(path: &Path, options: &LoadOptions) -> Result<GridField, ErrorKind> {
    let metadata = std::fs::metadata(path).map_err(io_error)?;
    let format = GridFormat::from_extension(path)?;
    if metadata.is_dir() {
        return Err(ErrorKind::Io {
            error: std::io::Error::other("is a directory"),
        });
    }
    let array = options.array.as_deref();
    if let (GridFormat::Npy | GridFormat::Csv, Some(name)) = (format, array) {
        return Err(ErrorKind::UnexpectedArrayName {
            name: name.to_owned(),
            format: format.name(),
        });
    }
    if format != GridFormat::Netcdf && !options.select.is_empty() {
        return Err(ErrorKind::UnexpectedSelection {
            dimensions: options
                .select
                .iter()
                .map(|(dimension, index)| format!("{dimension}={index}"))
                .collect(),
            format: format.name(),
        });
    }
    match format {
        GridFormat::Npy => numpy::load_npy(path, metadata.len()),
        GridFormat::Npz => numpy::load_npz(path, array),
        GridFormat::Csv => delimited::load_csv(path),
        #[cfg(feature = "netcdf")]
        GridFormat::Netcdf => netcdf::load_netcdf(path, options),
        #[cfg(not(feature = "netcdf"))]
        GridFormat::Netcdf => Err(ErrorKind::Format {
            format: format.name(),
            message: "this build of pmcts-env has no NetCDF reader (its feature `netcdf` is off)"
                .to_owned(),
        }),
    }
}

fn io_error(error: std::io::Error) -> ErrorKind {
    if error.kind() == std::io::ErrorKind::NotFound {
        ErrorKind::NotFound
    } else {
        ErrorKind::Io { error }
    }
}

/// A decoded 2-D array: row-major values (non-finite = masked) and its georeferencing.
struct RawGrid {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
    /// The extent and row order; `None` for the index extent with [`RowOrder::TopToBottom`].
    georeference: Option<(Extent, RowOrder)>,
    georeferencing: Georeferencing,
}

impl RawGrid {
    fn into_grid(self) -> Result<GridField, ErrorKind> {
        let (extent, row_order) = self.georeference.unwrap_or((
            crate::grid::index_extent(self.rows, self.cols),
            RowOrder::TopToBottom,
        ));
        GridField::from_parts(self.rows, self.cols, self.values, extent, row_order)
            .map(|grid| grid.with_georeferencing(self.georeferencing))
            .map_err(Error::into_kind)
    }
}

/// The extent and row order described by cell-centre coordinates of the columns (`x`) and the
/// rows (`y`); `None` when an axis has fewer than two values.
fn georeference(
    x_name: &str,
    x: &[f64],
    y_name: &str,
    y: &[f64],
) -> Result<Option<(Extent, RowOrder)>, ErrorKind> {
    for (name, values) in [(x_name, x), (y_name, y)] {
        if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ErrorKind::NonFiniteCoordinates {
                name: name.to_owned(),
                index,
                value,
            });
        }
    }
    if x.len() < 2 || y.len() < 2 {
        return Ok(None);
    }
    if let Some(index) = (1..x.len()).find(|&i| x[i] <= x[i - 1]) {
        return Err(ErrorKind::NonMonotonicCoordinates {
            name: x_name.to_owned(),
            index,
            expected: "increasing",
        });
    }
    let increasing = y[1] > y[0];
    let breaks = |i: usize| {
        if increasing {
            y[i] <= y[i - 1]
        } else {
            y[i] >= y[i - 1]
        }
    };
    if let Some(index) = (1..y.len()).find(|&i| breaks(i)) {
        return Err(ErrorKind::NonMonotonicCoordinates {
            name: y_name.to_owned(),
            index,
            expected: "monotonic",
        });
    }
    let (x_first, x_last) = (x[0], x[x.len() - 1]);
    let x_half_step = (x_last - x_first) / (x.len() - 1) as f64 / 2.0;
    let (y_low, y_high) = if increasing {
        (y[0], y[y.len() - 1])
    } else {
        (y[y.len() - 1], y[0])
    };
    let y_half_step = (y_high - y_low) / (y.len() - 1) as f64 / 2.0;
    let extent = Extent::new(
        x_first - x_half_step,
        x_last + x_half_step,
        y_low - y_half_step,
        y_high + y_half_step,
    )
    .map_err(Error::into_kind)?;
    let row_order = if increasing {
        RowOrder::BottomToTop
    } else {
        RowOrder::TopToBottom
    };
    Ok(Some((extent, row_order)))
}
