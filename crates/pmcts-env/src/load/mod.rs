//! `load_grid`: read a 2-D grid from a `.npy`, `.npz`, `.csv` or NetCDF file.

mod delimited;
#[cfg(feature = "netcdf")]
mod netcdf;
mod numpy;

use std::path::Path;

use crate::error::{ErrorKind, LoadError};
use crate::field::Extent;
use crate::grid::{GridField, RowOrder};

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
    /// NetCDF (classic or netCDF-4): `.nc`, `.nc4` or `.netcdf`. Needs the `netcdf` feature.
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

/// Loads a 2-D grid; the format comes from the extension (see [`GridFormat`]).
///
/// `array` names the array in an `.npz` or the variable in a NetCDF file; `None` picks the
/// single 2-D array (npz) or the single 2-D data variable (NetCDF) and fails listing the
/// candidates when there are several. A `.npy` or CSV file holds one grid, so `array` must be
/// `None` for them.
///
/// What each loader does:
/// * **`.npy` / `.npz`**: element types `f4`, `f8`, `i1`-`i8`, `u1`-`u8` and `b1`, either byte
///   order, C or Fortran order; the array must be 2-D. In an npz, 1-D arrays named
///   `lat`/`latitude` and `lon`/`longitude` whose lengths match the rows and columns
///   georeference the grid as in NetCDF below.
/// * **CSV**: one grid row per line, delimiter detected from the first data line (`;`, tab, `,`,
///   else runs of whitespace); lines starting with `#` are comments. The first line is taken as
///   a header, and skipped, when one of its fields is neither a number nor a masked marker.
///   Empty fields, `nan`, `na`, `n/a` and `null` (any case) are masked cells.
/// * **NetCDF** (feature `netcdf`, CF conventions): a variable over `(lat, lon)` (leading
///   dimensions of length 1, such as a single time step, are dropped); `_FillValue` (or, without
///   it, the netCDF default fill of the type, except for 8-bit types), `missing_value`, values
///   outside `valid_min`/`valid_max`/`valid_range`, and NaN become masked cells; then
///   `scale_factor` and `add_offset` are applied. When the two dimensions have coordinate
///   variables the extent is set from them.
///
/// Georeferencing from coordinates (npz or NetCDF): the coordinates are cell centres, assumed
/// evenly spaced; the extent reaches half a step beyond the first and last centre. The column
/// coordinate must increase; a decreasing row coordinate (north first) gives
/// [`RowOrder::TopToBottom`], an increasing one [`RowOrder::BottomToTop`]. With fewer than two
/// values on an axis the grid keeps the index extent `[0, cols] x [0, rows]`.
///
/// Every non-finite value is a masked cell, and `get(row, col)` returns the stored array
/// unchanged: row 0 is the first stored row.
///
/// # Errors
/// A [`LoadError`] naming the file, with one of: [`ErrorKind::NotFound`], [`ErrorKind::Io`],
/// [`ErrorKind::UnknownExtension`], [`ErrorKind::Format`], [`ErrorKind::UnexpectedArrayName`],
/// [`ErrorKind::UnknownArray`], [`ErrorKind::AmbiguousArray`], [`ErrorKind::NoGridArray`],
/// [`ErrorKind::Rank`], [`ErrorKind::UnsupportedDtype`], [`ErrorKind::EmptyGrid`],
/// [`ErrorKind::AllMasked`], [`ErrorKind::NonFiniteCoordinates`],
/// [`ErrorKind::NonMonotonicCoordinates`], [`ErrorKind::InvalidExtent`],
/// [`ErrorKind::InvalidNumber`], [`ErrorKind::RaggedRow`] or [`ErrorKind::NetcdfDisabled`].
pub fn load_grid(path: &Path, array: Option<&str>) -> Result<GridField, LoadError> {
    load(path, array).map_err(|kind| LoadError::with_path(path, kind))
}

fn load(path: &Path, array: Option<&str>) -> Result<GridField, ErrorKind> {
    let metadata = std::fs::metadata(path).map_err(io_error)?;
    let format = GridFormat::from_extension(path)?;
    if metadata.is_dir() {
        return Err(ErrorKind::Io {
            error: std::io::Error::other("is a directory"),
        });
    }
    match (format, array) {
        (GridFormat::Npy | GridFormat::Csv, Some(name)) => Err(ErrorKind::UnexpectedArrayName {
            name: name.to_owned(),
            format: format.name(),
        }),
        (GridFormat::Npy, None) => numpy::load_npy(path, metadata.len()),
        (GridFormat::Npz, _) => numpy::load_npz(path, array),
        (GridFormat::Csv, None) => delimited::load_csv(path),
        (GridFormat::Netcdf, _) => load_netcdf(path, array),
    }
}

#[cfg(feature = "netcdf")]
fn load_netcdf(path: &Path, array: Option<&str>) -> Result<GridField, ErrorKind> {
    netcdf::load_netcdf(path, array)
}

#[cfg(not(feature = "netcdf"))]
fn load_netcdf(_path: &Path, _array: Option<&str>) -> Result<GridField, ErrorKind> {
    Err(ErrorKind::NetcdfDisabled)
}

fn io_error(error: std::io::Error) -> ErrorKind {
    if error.kind() == std::io::ErrorKind::NotFound {
        ErrorKind::NotFound
    } else {
        ErrorKind::Io { error }
    }
}

/// A decoded 2-D array: row-major values (non-finite = masked) and optional georeferencing.
struct RawGrid {
    rows: usize,
    cols: usize,
    values: Vec<f64>,
    georeference: Option<(Extent, RowOrder)>,
}

impl RawGrid {
    fn into_grid(self) -> Result<GridField, ErrorKind> {
        let (extent, row_order) = self.georeference.unwrap_or((
            crate::grid::index_extent(self.rows, self.cols),
            RowOrder::TopToBottom,
        ));
        GridField::from_parts(self.rows, self.cols, self.values, extent, row_order)
            .map_err(crate::Error::into_kind)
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
    .map_err(crate::Error::into_kind)?;
    let row_order = if increasing {
        RowOrder::BottomToTop
    } else {
        RowOrder::TopToBottom
    };
    Ok(Some((extent, row_order)))
}
