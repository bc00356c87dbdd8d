//! CF NetCDF loader (feature `netcdf`): a 2-D variable over (lat, lon), fill values masked.

use std::collections::BTreeSet;
use std::path::Path;

use netcdf::types::{FloatType, IntType, NcVariableType};
use netcdf::{AttributeValue, Variable};

use super::{RawGrid, georeference};
use crate::error::ErrorKind;
use crate::grid::GridField;

const NETCDF: &str = "NetCDF";
/// Larger variables (16 GiB as `f64`) are refused rather than allocated.
const MAX_CELLS: usize = 1 << 31;

pub(super) fn load_netcdf(path: &Path, wanted: Option<&str>) -> Result<GridField, ErrorKind> {
    let file = netcdf::open(path).map_err(|error| ErrorKind::Format {
        format: NETCDF,
        message: error.to_string(),
    })?;
    let variables: Vec<Variable<'_>> = file.variables().collect();
    let names = || variables.iter().map(Variable::name).collect::<Vec<_>>();
    let variable =
        match wanted {
            Some(name) => variables.iter().find(|v| v.name() == name).ok_or_else(|| {
                ErrorKind::UnknownArray {
                    name: name.to_owned(),
                    available: names(),
                }
            })?,
            None => {
                let auxiliary = auxiliary_names(&variables);
                let candidates: Vec<&Variable<'_>> = variables
                    .iter()
                    .filter(|v| {
                        grid_dims(v).is_some()
                            && is_numeric(v)
                            && !is_coordinate_variable(v)
                            && !auxiliary.contains(&v.name())
                            && !has_coordinate_units(v)
                    })
                    .collect();
                match candidates[..] {
                    [only] => only,
                    [] => {
                        return Err(ErrorKind::NoGridArray { available: names() });
                    }
                    _ => {
                        return Err(ErrorKind::AmbiguousArray {
                            candidates: candidates.iter().map(|v| v.name()).collect(),
                        });
                    }
                }
            }
        };
    let name = variable.name();
    let shape: Vec<usize> = variable.dimensions().iter().map(|d| d.len()).collect();
    let Some((rows, cols)) = grid_dims(variable) else {
        return Err(ErrorKind::Rank { name, shape });
    };
    let vartype = variable.vartype();
    let is_f32 = matches!(vartype, NcVariableType::Float(FloatType::F32));
    let default_fill = match vartype {
        NcVariableType::Float(float) => default_float_fill(float),
        NcVariableType::Int(int) => default_int_fill(int),
        other => {
            return Err(ErrorKind::UnsupportedDtype {
                name,
                dtype: type_name(&other),
            });
        }
    };
    if rows == 0 || cols == 0 {
        return Err(ErrorKind::EmptyGrid { rows, cols });
    }
    if rows.checked_mul(cols).is_none_or(|n| n > MAX_CELLS) {
        return Err(ErrorKind::Format {
            format: NETCDF,
            message: format!("variable {name:?} is too large ({rows} x {cols})"),
        });
    }
    let mut values: Vec<f64> = variable.get_values(..).map_err(|error| ErrorKind::Format {
        format: NETCDF,
        message: format!("cannot read variable {name:?}: {error}"),
    })?;
    if values.len() != rows * cols {
        return Err(ErrorKind::Format {
            format: NETCDF,
            message: format!(
                "variable {name:?} returned {} values for {rows} x {cols}",
                values.len()
            ),
        });
    }
    let mut masked_values = numbers(variable, "missing_value");
    match numbers(variable, "_FillValue").first() {
        Some(&fill) => masked_values.push(fill),
        None => masked_values.extend(default_fill),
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
    let is_masked = |value: f64| {
        masked_values
            .iter()
            .any(|&m| value == m || (is_f32 && value as f32 == m as f32))
            || value < valid_min
            || value > valid_max
    };
    for value in &mut values {
        *value = if !value.is_finite() || is_masked(*value) {
            f64::NAN
        } else {
            *value * scale + offset
        };
    }
    let dims = variable.dimensions();
    let (y_dim, x_dim) = (dims[dims.len() - 2].name(), dims[dims.len() - 1].name());
    let georeference = match (
        coordinate(&variables, &x_dim)?,
        coordinate(&variables, &y_dim)?,
    ) {
        (Some(x), Some(y)) => georeference(&x_dim, &x, &y_dim, &y)?,
        _ => None,
    };
    RawGrid {
        rows,
        cols,
        values,
        georeference,
    }
    .into_grid()
}

/// `(rows, cols)` when the variable is 2-D after dropping leading dimensions of length 1.
fn grid_dims(variable: &Variable<'_>) -> Option<(usize, usize)> {
    let lens: Vec<usize> = variable.dimensions().iter().map(|d| d.len()).collect();
    let first_kept = lens.iter().position(|&n| n != 1).unwrap_or(lens.len());
    let kept = &lens[first_kept.min(lens.len().saturating_sub(2))..];
    match *kept {
        [rows, cols] => Some((rows, cols)),
        _ => None,
    }
}

fn is_numeric(variable: &Variable<'_>) -> bool {
    matches!(
        variable.vartype(),
        NcVariableType::Float(_) | NcVariableType::Int(_)
    )
}

/// A CF coordinate variable: 1-D, named like its dimension.
fn is_coordinate_variable(variable: &Variable<'_>) -> bool {
    matches!(variable.dimensions(), [dim] if dim.name() == variable.name())
}

/// Latitude/longitude given as 2-D arrays carry degree units; they are coordinates, not data.
fn has_coordinate_units(variable: &Variable<'_>) -> bool {
    let units = variable
        .attribute_value("units")
        .and_then(Result::ok)
        .and_then(|value| String::try_from(value).ok())
        .unwrap_or_default()
        .to_ascii_lowercase();
    units.starts_with("degree") && (units.ends_with("north") || units.ends_with("east"))
        || units.starts_with("degrees_n")
        || units.starts_with("degrees_e")
}

/// Variables that other variables name in `coordinates` or `bounds` attributes.
fn auxiliary_names(variables: &[Variable<'_>]) -> BTreeSet<String> {
    let mut names = BTreeSet::new();
    for variable in variables {
        for attribute in ["coordinates", "bounds"] {
            if let Some(Ok(AttributeValue::Str(text))) = variable.attribute_value(attribute) {
                names.extend(text.split_whitespace().map(str::to_owned));
            }
        }
    }
    names
}

/// The values of the coordinate variable of dimension `dim`, if there is one.
fn coordinate(variables: &[Variable<'_>], dim: &str) -> Result<Option<Vec<f64>>, ErrorKind> {
    let Some(variable) = variables
        .iter()
        .find(|v| v.name() == dim && is_coordinate_variable(v))
    else {
        return Ok(None);
    };
    if !is_numeric(variable) {
        return Ok(None);
    }
    variable
        .get_values(..)
        .map(Some)
        .map_err(|error| ErrorKind::Format {
            format: NETCDF,
            message: format!("cannot read coordinate {dim:?}: {error}"),
        })
}

/// A numeric attribute as a list of `f64` (empty when absent or not numeric).
fn numbers(variable: &Variable<'_>, attribute: &str) -> Vec<f64> {
    let Some(Ok(value)) = variable.attribute_value(attribute) else {
        return Vec::new();
    };
    match value {
        AttributeValue::Uchars(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Schars(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Ushorts(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Shorts(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Uints(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Ints(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Ulonglongs(v) => v.into_iter().map(|x| x as f64).collect(),
        AttributeValue::Longlongs(v) => v.into_iter().map(|x| x as f64).collect(),
        AttributeValue::Floats(v) => v.into_iter().map(f64::from).collect(),
        AttributeValue::Doubles(v) => v,
        scalar => f64::try_from(scalar).map(|x| vec![x]).unwrap_or_default(),
    }
}

/// The CF valid range in the stored (packed) units; infinite where not given.
fn valid_bounds(variable: &Variable<'_>) -> (f64, f64) {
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

/// The netCDF default fill of a float type (`NC_FILL_FLOAT`, `NC_FILL_DOUBLE`).
fn default_float_fill(float: FloatType) -> Option<f64> {
    Some(match float {
        FloatType::F32 => f64::from(9.969_21e36_f32),
        FloatType::F64 => 9.969_209_968_386_869e36,
    })
}

/// The netCDF default fill of an integer type; none for 8-bit types, whose default fill is too
/// likely to be a real value (the rule netCDF4-python follows as well).
fn default_int_fill(int: IntType) -> Option<f64> {
    match int {
        IntType::I8 | IntType::U8 => None,
        IntType::I16 => Some(-32767.0),
        IntType::U16 => Some(65535.0),
        IntType::I32 => Some(-2_147_483_647.0),
        IntType::U32 => Some(4_294_967_295.0),
        IntType::I64 => Some(-9_223_372_036_854_775_806_i64 as f64),
        IntType::U64 => Some(18_446_744_073_709_551_614_u64 as f64),
    }
}

fn type_name(vartype: &NcVariableType) -> String {
    match vartype {
        NcVariableType::Compound(_) => "compound".to_owned(),
        NcVariableType::Opaque(_) => "opaque".to_owned(),
        NcVariableType::Enum(_) => "enum".to_owned(),
        NcVariableType::Vlen(_) => "vlen".to_owned(),
        NcVariableType::String => "string".to_owned(),
        NcVariableType::Char => "char".to_owned(),
        NcVariableType::Int(int) => format!("{int:?}"),
        NcVariableType::Float(float) => format!("{float:?}"),
    }
}
