//! CF NetCDF loader (classic CDF-1/2/5 and netCDF-4, through the pure-Rust `netcdf-reader`):
//! one 2-D slice of a variable, fill values masked, packing applied, georeferenced from 1-D
//! coordinate variables or recorded as curvilinear from 2-D latitude/longitude.

use std::any::Any;
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use netcdf_reader::{
    NcDimension, NcFile, NcFormat, NcOpenOptions, NcSliceInfo, NcSliceInfoElem, NcType, NcVariable,
};

use super::{LoadOptions, RawGrid, georeference};
use crate::error::ErrorKind;
use crate::field::Extent;
use crate::grid::{Georeferencing, GridField, RowOrder, index_extent};

const NETCDF: &str = "NetCDF";
/// The largest grid (one 2-D slice) read: 2^28 cells, 2 GiB as `f64`. A corrupt header can
/// claim any size; this keeps the loader from trying to allocate it.
const MAX_CELLS: u64 = 1 << 28;
/// The most bytes one read of the reader may decode (a cell is at most 8 bytes).
const MAX_READ_BYTES: u64 = MAX_CELLS * 8;

pub(super) fn load_netcdf(path: &Path, options: &LoadOptions) -> Result<GridField, ErrorKind> {
    let file = open(path)?;
    let variables = in_reader(|| file.variables())?
        .map_err(|error| reader_error("cannot list the variables", error))?;
    let variable = choose_variable(variables, options.array.as_deref())?;
    let numeric = numeric_type(variable.dtype()).ok_or_else(|| ErrorKind::UnsupportedDtype {
        name: variable.name().to_owned(),
        dtype: type_name(variable.dtype()).to_owned(),
    })?;
    let slice = Slice::plan(variable, &options.select)?;
    let values = read_values(&file, variable, &numeric, &slice)?;
    let (georeference, georeferencing) = locate(&file, variables, variable, &slice)?;
    RawGrid {
        rows: slice.rows,
        cols: slice.cols,
        values,
        georeference,
        georeferencing,
    }
    .into_grid()
}

/// How the error of a caught panic of the reader begins, apart from every error it returns.
const READER_PANICKED: &str = "the NetCDF reader panicked";

/// Runs one call into `netcdf-reader` (open, list the variables, read). The reader validates
/// its input and returns errors; should it still panic on some corrupt file, that becomes an
/// error naming the file, not a crash of the caller. Only the reader's parsing and decoding is
/// caught: a panic of this module's own code is a bug and propagates. (The accessors of the
/// parsed metadata, such as names, dimensions and attributes, are field reads of
/// `netcdf-core` types and are not wrapped.) After a caught panic the file is not used again.
fn in_reader<T>(call: impl FnOnce() -> T) -> Result<T, ErrorKind> {
    catch_unwind(AssertUnwindSafe(call)).map_err(|payload| {
        format_error(format!(
            "{READER_PANICKED}: {}",
            panic_message(payload.as_ref())
        ))
    })
}

fn open(path: &Path) -> Result<NcFile, ErrorKind> {
    let options = NcOpenOptions {
        max_read_bytes: usize::try_from(MAX_READ_BYTES).unwrap_or(usize::MAX),
        ..NcOpenOptions::default()
    };
    let opened = in_reader(|| NcFile::open_with_options(path, options))?;
    let file = opened.map_err(|error| match error {
        netcdf_reader::Error::Io(error) if error.kind() != std::io::ErrorKind::UnexpectedEof => {
            ErrorKind::Io { error }
        }
        netcdf_reader::Error::InvalidMagic => format_error(
            "no NetCDF signature (\"CDF\" or HDF5) at the start of the file".to_owned(),
        ),
        other => reader_error("cannot open the file", other),
    })?;
    if matches!(file.format(), NcFormat::Nc4 | NcFormat::Nc4Classic) {
        check_hdf5_length(path)?;
    }
    Ok(file)
}

/// The HDF5 file signature.
const HDF5_SIGNATURE: [u8; 8] = [0x89, b'H', b'D', b'F', b'\r', b'\n', 0x1A, b'\n'];

/// Refuses a netCDF-4 file shorter than the end-of-file address its HDF5 superblock records, as
/// the HDF5 library does ("truncated file"). The reader reads only what a variable needs, so a
/// cut that spares the variable would otherwise go unnoticed.
fn check_hdf5_length(path: &Path) -> Result<(), ErrorKind> {
    let mut file = File::open(path).map_err(super::io_error)?;
    let len = file.metadata().map_err(super::io_error)?.len();
    let mut read_at = |offset: u64, buffer: &mut [u8]| -> bool {
        file.seek(SeekFrom::Start(offset)).is_ok() && file.read_exact(buffer).is_ok()
    };
    // The superblock is at 0 or, after a user block, at 512, 1024, 2048, ...
    let mut start = 0_u64;
    loop {
        let mut signature = [0_u8; 8];
        if start.saturating_add(8) > len {
            return Ok(());
        }
        if read_at(start, &mut signature) && signature == HDF5_SIGNATURE {
            break;
        }
        start = if start == 0 {
            512
        } else {
            start.saturating_mul(2)
        };
    }
    let mut superblock = [0_u8; 48];
    let available = usize::try_from((len - start).min(48)).unwrap_or(48);
    if !read_at(start, &mut superblock[..available]) {
        return Ok(());
    }
    // (size of offsets, position of the base address), by superblock version; the end-of-file
    // address follows two addresses later (after the free-space or the extension address).
    let (offset_size, base_at) = match superblock[8] {
        0 => (superblock[13], 24),
        1 => (superblock[13], 28),
        2 | 3 => (superblock[9], 12),
        _ => return Ok(()),
    };
    let offset_size = usize::from(offset_size);
    if !matches!(offset_size, 2 | 4 | 8) {
        return Ok(());
    }
    let eof_at = base_at + 2 * offset_size;
    if eof_at + offset_size > available {
        return Err(format_error(
            "the file is truncated inside its HDF5 superblock".to_owned(),
        ));
    }
    let mut eof = [0_u8; 8];
    eof[..offset_size].copy_from_slice(&superblock[eof_at..eof_at + offset_size]);
    if eof[..offset_size].iter().all(|&b| b == 0xFF) {
        return Ok(()); // undefined address
    }
    let stored_eof = u64::from_le_bytes(eof);
    if len < stored_eof {
        return Err(format_error(format!(
            "the file is truncated: it has {len} bytes, its HDF5 superblock records {stored_eof}"
        )));
    }
    Ok(())
}

/// The variable named `wanted`, or else the single grid variable of the file.
fn choose_variable<'a>(
    variables: &'a [NcVariable],
    wanted: Option<&str>,
) -> Result<&'a NcVariable, ErrorKind> {
    let names = || variables.iter().map(|v| v.name().to_owned()).collect();
    if let Some(name) = wanted {
        return variables.iter().find(|v| v.name() == name).ok_or_else(|| {
            ErrorKind::UnknownArray {
                name: name.to_owned(),
                available: names(),
            }
        });
    }
    let auxiliary = auxiliary_names(variables);
    let candidates: Vec<&NcVariable> = variables
        .iter()
        .filter(|v| {
            v.ndim() >= 2
                && numeric_type(v.dtype()).is_some()
                && !v.is_coordinate_variable()
                && !auxiliary.contains(v.name())
                && axis_of(v).is_none()
        })
        .collect();
    match candidates[..] {
        [only] => Ok(only),
        [] => Err(ErrorKind::NoGridArray { available: names() }),
        _ => Err(ErrorKind::AmbiguousArray {
            candidates: candidates.iter().map(|v| v.name().to_owned()).collect(),
        }),
    }
}

/// The 2-D slice of a variable to read: one index per leading dimension, all of the last two.
struct Slice {
    rows: usize,
    cols: usize,
    y_dim: String,
    x_dim: String,
    selection: NcSliceInfo,
}

impl Slice {
    fn plan(variable: &NcVariable, select: &BTreeMap<String, usize>) -> Result<Self, ErrorKind> {
        let name = variable.name();
        let dims = variable.dimensions();
        if dims.len() < 2 {
            return Err(ErrorKind::Rank {
                name: name.to_owned(),
                shape: dims.iter().map(|d| to_usize(d.size)).collect(),
            });
        }
        let (leading, grid) = dims.split_at(dims.len() - 2);
        check_selected_dimensions(variable, select)?;
        let mut selections = leading_indices(name, leading, select)?;
        let (rows, cols) = (grid[0].size, grid[1].size);
        if rows == 0 || cols == 0 {
            return Err(ErrorKind::EmptyGrid {
                rows: to_usize(rows),
                cols: to_usize(cols),
            });
        }
        if rows.checked_mul(cols).is_none_or(|n| n > MAX_CELLS) {
            return Err(ErrorKind::GridTooLarge {
                name: name.to_owned(),
                rows,
                cols,
                limit: MAX_CELLS,
            });
        }
        for len in [rows, cols] {
            selections.push(NcSliceInfoElem::Slice {
                start: 0,
                end: len,
                step: 1,
            });
        }
        Ok(Self {
            // Both are at most MAX_CELLS, which fits any usize of 32 bits or more.
            rows: to_usize(rows),
            cols: to_usize(cols),
            y_dim: grid[0].name.clone(),
            x_dim: grid[1].name.clone(),
            selection: NcSliceInfo { selections },
        })
    }
}

/// Every selected dimension must be a leading dimension of the variable (of two or more
/// dimensions).
fn check_selected_dimensions(
    variable: &NcVariable,
    select: &BTreeMap<String, usize>,
) -> Result<(), ErrorKind> {
    let name = variable.name();
    let dims = variable.dimensions();
    let (leading, grid) = dims.split_at(dims.len().saturating_sub(2));
    for dimension in select.keys() {
        if leading.iter().any(|d| d.name == *dimension) {
            continue;
        }
        return Err(if grid.iter().any(|d| d.name == *dimension) {
            ErrorKind::GridDimensionSelected {
                variable: name.to_owned(),
                dimension: dimension.clone(),
            }
        } else {
            ErrorKind::UnknownDimension {
                variable: name.to_owned(),
                dimension: dimension.clone(),
                available: dims.iter().map(|d| d.name.clone()).collect(),
            }
        });
    }
    Ok(())
}

/// One index per leading dimension: the selected one, or 0 for a dimension of length 1.
fn leading_indices(
    name: &str,
    leading: &[NcDimension],
    select: &BTreeMap<String, usize>,
) -> Result<Vec<NcSliceInfoElem>, ErrorKind> {
    let mut selections = Vec::with_capacity(leading.len() + 2);
    let mut unselected = Vec::new();
    for dim in leading {
        match select.get(&dim.name) {
            Some(&index) => {
                if u64::try_from(index).is_ok_and(|i| i < dim.size) {
                    selections.push(NcSliceInfoElem::Index(index as u64));
                } else {
                    return Err(ErrorKind::SelectionOutOfRange {
                        dimension: dim.name.clone(),
                        index,
                        len: to_usize(dim.size),
                    });
                }
            }
            None if dim.size == 1 => selections.push(NcSliceInfoElem::Index(0)),
            None if dim.size == 0 => {
                return Err(ErrorKind::EmptyDimension {
                    variable: name.to_owned(),
                    dimension: dim.name.clone(),
                });
            }
            None => unselected.push((dim.name.clone(), to_usize(dim.size))),
        }
    }
    if unselected.is_empty() {
        Ok(selections)
    } else {
        Err(ErrorKind::UnselectedDimension {
            variable: name.to_owned(),
            dimensions: unselected,
        })
    }
}

/// Reads the slice and decodes it by the CF conventions: fill, missing and out-of-range values
/// become NaN, then `scale_factor` and `add_offset` apply.
fn read_values(
    file: &NcFile,
    variable: &NcVariable,
    numeric: &NumericType,
    slice: &Slice,
) -> Result<Vec<f64>, ErrorKind> {
    let name = variable.name();
    let data = in_reader(|| file.read_variable_slice_as_f64(name, &slice.selection))?
        .map_err(|error| reader_error(&format!("cannot read variable {name:?}"), error))?;
    if data.len() != slice.rows * slice.cols {
        return Err(format_error(format!(
            "variable {name:?} returned {} values for a {} x {} slice",
            data.len(),
            slice.rows,
            slice.cols
        )));
    }
    let mut masked_values = numbers(variable, "missing_value");
    match numbers(variable, "_FillValue").first() {
        Some(&fill) => masked_values.push(fill),
        None => masked_values.extend(numeric.default_fill),
    }
    let (valid_min, valid_max) = valid_bounds(variable);
    let scale = numbers(variable, "scale_factor")
        .first()
        .copied()
        .unwrap_or(1.0);
    let offset = numbers(variable, "add_offset")
        .first()
        .copied()
        .unwrap_or(0.0);
    let is_f32 = numeric.is_f32;
    let is_masked = |value: f64| {
        masked_values
            .iter()
            .any(|&m| value == m || (is_f32 && value as f32 == m as f32))
            || value < valid_min
            || value > valid_max
    };
    Ok(data
        .iter()
        .map(|&value| {
            if !value.is_finite() || is_masked(value) {
                f64::NAN
            } else {
                value * scale + offset
            }
        })
        .collect())
}

/// The grid's extent, row order and georeferencing: from 1-D coordinate variables of the two
/// grid dimensions, else curvilinear from 2-D latitude/longitude, else the index grid.
fn locate(
    file: &NcFile,
    variables: &[NcVariable],
    variable: &NcVariable,
    slice: &Slice,
) -> Result<(Option<(Extent, RowOrder)>, Georeferencing), ErrorKind> {
    let x = coordinate(file, variables, &slice.x_dim)?;
    let y = coordinate(file, variables, &slice.y_dim)?;
    if let (Some(x), Some(y)) = (x, y) {
        let placed = georeference(&slice.x_dim, &x, &slice.y_dim, &y)?;
        let georeferencing = match placed {
            Some(_) => Georeferencing::Coordinates {
                x: slice.x_dim.clone(),
                y: slice.y_dim.clone(),
            },
            None => Georeferencing::Index,
        };
        return Ok((placed, georeferencing));
    }
    if let Some((lat, lon)) = curvilinear_coordinates(variables, variable, slice) {
        let row_order = latitude_row_order(file, lat, slice)?;
        return Ok((
            Some((index_extent(slice.rows, slice.cols), row_order)),
            Georeferencing::Curvilinear {
                lat: lat.name().to_owned(),
                lon: lon.name().to_owned(),
            },
        ));
    }
    Ok((None, Georeferencing::Index))
}

/// The values of the numeric coordinate variable of dimension `dim`, if there is one.
fn coordinate(
    file: &NcFile,
    variables: &[NcVariable],
    dim: &str,
) -> Result<Option<Vec<f64>>, ErrorKind> {
    let Some(variable) = variables
        .iter()
        .find(|v| v.is_coordinate_variable_for(dim) && numeric_type(v.dtype()).is_some())
    else {
        return Ok(None);
    };
    let values = in_reader(|| file.read_variable_as_f64(variable.name()))?
        .map_err(|error| reader_error(&format!("cannot read coordinate {dim:?}"), error))?;
    let expected = variable.dimensions()[0].size;
    if values.len() as u64 != expected {
        return Err(format_error(format!(
            "coordinate {dim:?} returned {} values for a dimension of length {expected}",
            values.len()
        )));
    }
    Ok(Some(values.iter().copied().collect()))
}

/// The axis a latitude or longitude variable describes.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Axis {
    Latitude,
    Longitude,
}

/// 2-D latitude and longitude variables over the grid's two dimensions: those the variable's
/// `coordinates` attribute names first, then any other in the file.
fn curvilinear_coordinates<'a>(
    variables: &'a [NcVariable],
    variable: &NcVariable,
    slice: &Slice,
) -> Option<(&'a NcVariable, &'a NcVariable)> {
    let listed = text(variable, "coordinates").unwrap_or_default();
    let over_grid = |v: &NcVariable| {
        numeric_type(v.dtype()).is_some()
            && matches!(v.dimensions(), [y, x] if y.name == slice.y_dim && x.name == slice.x_dim)
    };
    let find = |axis: Axis| {
        listed
            .split_whitespace()
            .filter_map(|name| variables.iter().find(|v| v.name() == name))
            .chain(variables)
            .find(|v| over_grid(v) && axis_of(v) == Some(axis))
    };
    Some((find(Axis::Latitude)?, find(Axis::Longitude)?))
}

/// Which axis a variable's `standard_name`, units or name say it describes. Such variables
/// (2-D latitude and longitude, say) are coordinates, not data.
fn axis_of(variable: &NcVariable) -> Option<Axis> {
    let standard_name = text(variable, "standard_name").unwrap_or_default();
    match standard_name.as_str() {
        "latitude" => return Some(Axis::Latitude),
        "longitude" => return Some(Axis::Longitude),
        _ => {}
    }
    match degree_units(variable) {
        Some(axis) => Some(axis),
        None => match variable.name().to_ascii_lowercase().as_str() {
            "lat" | "latitude" | "nav_lat" => Some(Axis::Latitude),
            "lon" | "longitude" | "nav_lon" => Some(Axis::Longitude),
            _ => None,
        },
    }
}

/// [`RowOrder::BottomToTop`] when the mean latitude of the last row exceeds that of the first
/// (the first row is the southernmost), else [`RowOrder::TopToBottom`].
fn latitude_row_order(
    file: &NcFile,
    lat: &NcVariable,
    slice: &Slice,
) -> Result<RowOrder, ErrorKind> {
    if slice.rows < 2 {
        return Ok(RowOrder::TopToBottom);
    }
    let row_mean = |row: usize| -> Result<Option<f64>, ErrorKind> {
        let selection = NcSliceInfo {
            selections: vec![
                NcSliceInfoElem::Index(row as u64),
                NcSliceInfoElem::Slice {
                    start: 0,
                    end: slice.cols as u64,
                    step: 1,
                },
            ],
        };
        let values = in_reader(|| file.read_variable_slice_as_f64(lat.name(), &selection))?
            .map_err(|error| {
                reader_error(&format!("cannot read coordinate {:?}", lat.name()), error)
            })?;
        let valid: Vec<f64> = values
            .iter()
            .copied()
            .filter(|v| v.is_finite() && v.abs() <= 90.0)
            .collect();
        Ok((!valid.is_empty()).then(|| valid.iter().sum::<f64>() / valid.len() as f64))
    };
    Ok(match (row_mean(0)?, row_mean(slice.rows - 1)?) {
        (Some(first), Some(last)) if last > first => RowOrder::BottomToTop,
        _ => RowOrder::TopToBottom,
    })
}

/// How a numeric NetCDF type is decoded.
struct NumericType {
    /// Compare fill values at `f32` precision.
    is_f32: bool,
    /// The netCDF default fill, masked when the variable has no `_FillValue`.
    default_fill: Option<f64>,
}

/// The decoding of a numeric type; `None` for text and user-defined types. Integer types have
/// the netCDF default fills, except 8-bit types, whose default fill is too likely to be a real
/// value (the rule netCDF4-python follows as well).
fn numeric_type(dtype: &NcType) -> Option<NumericType> {
    let default_fill = match dtype {
        NcType::Byte | NcType::UByte => None,
        NcType::Short => Some(-32767.0),
        NcType::UShort => Some(65535.0),
        NcType::Int => Some(-2_147_483_647.0),
        NcType::UInt => Some(4_294_967_295.0),
        NcType::Int64 => Some(-9_223_372_036_854_775_806_i64 as f64),
        NcType::UInt64 => Some(18_446_744_073_709_551_614_u64 as f64),
        // NC_FILL_FLOAT and NC_FILL_DOUBLE.
        NcType::Float => Some(f64::from(9.969_21e36_f32)),
        NcType::Double => Some(9.969_209_968_386_869e36),
        _ => return None,
    };
    Some(NumericType {
        is_f32: *dtype == NcType::Float,
        default_fill,
    })
}

fn type_name(dtype: &NcType) -> &'static str {
    match dtype {
        NcType::Byte => "byte",
        NcType::Char => "char",
        NcType::Short => "short",
        NcType::Int => "int",
        NcType::Float => "float",
        NcType::Double => "double",
        NcType::UByte => "ubyte",
        NcType::UShort => "ushort",
        NcType::UInt => "uint",
        NcType::Int64 => "int64",
        NcType::UInt64 => "uint64",
        NcType::String => "string",
        NcType::Enum { .. } => "enum",
        NcType::Compound { .. } => "compound",
        NcType::Opaque { .. } => "opaque",
        NcType::Array { .. } => "array",
        NcType::VLen { .. } => "vlen",
    }
}

/// Variables that other variables name in `coordinates` or `bounds` attributes.
fn auxiliary_names(variables: &[NcVariable]) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    for variable in variables {
        for attribute in ["coordinates", "bounds"] {
            if let Some(value) = text(variable, attribute) {
                names.extend(value.split_whitespace().map(str::to_owned));
            }
        }
    }
    names
}

/// The axis CF degree units (`degrees_north`, `degree_E`, ...) name.
fn degree_units(variable: &NcVariable) -> Option<Axis> {
    let units = text(variable, "units")?.to_ascii_lowercase();
    if units.starts_with("degree") && units.ends_with("north") || units.starts_with("degrees_n") {
        Some(Axis::Latitude)
    } else if units.starts_with("degree") && units.ends_with("east")
        || units.starts_with("degrees_e")
    {
        Some(Axis::Longitude)
    } else {
        None
    }
}

/// A text attribute (trailing NULs of classic char attributes removed).
fn text(variable: &NcVariable, attribute: &str) -> Option<String> {
    let value = variable.attribute(attribute)?.value.as_string()?;
    Some(value.trim_end_matches('\0').to_owned())
}

/// A numeric attribute as a list of `f64` (empty when absent or not numeric).
fn numbers(variable: &NcVariable, attribute: &str) -> Vec<f64> {
    variable
        .attribute(attribute)
        .and_then(|a| a.value.as_f64_vec())
        .unwrap_or_default()
}

/// The CF valid range in the stored (packed) units; infinite where not given.
fn valid_bounds(variable: &NcVariable) -> (f64, f64) {
    let range = numbers(variable, "valid_range");
    let (mut low, mut high) = match range[..] {
        [low, high] => (low, high),
        _ => (f64::NEG_INFINITY, f64::INFINITY),
    };
    if let Some(&min) = numbers(variable, "valid_min").first() {
        low = min;
    }
    if let Some(&max) = numbers(variable, "valid_max").first() {
        high = max;
    }
    (low, high)
}

fn to_usize(size: u64) -> usize {
    usize::try_from(size).unwrap_or(usize::MAX)
}

fn format_error(message: String) -> ErrorKind {
    ErrorKind::Format {
        format: NETCDF,
        message,
    }
}

/// A reader error as a format error (a truncated or corrupt file), with what was being done.
fn reader_error(doing: &str, error: netcdf_reader::Error) -> ErrorKind {
    format_error(format!("{doing}: {error}"))
}

fn panic_message(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown panic")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_of_the_reader_is_an_error_that_says_so() {
        let caught = in_reader(|| -> u8 { panic!("corrupt chunk") });
        assert!(
            matches!(
                &caught,
                Err(ErrorKind::Format { format: NETCDF, message })
                    if message == "the NetCDF reader panicked: corrupt chunk"
            ),
            "{caught:?}"
        );
        assert!(matches!(in_reader(|| 7_u8), Ok(7)));
    }
}
