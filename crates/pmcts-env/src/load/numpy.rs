//! NumPy `.npy` and `.npz` loaders (npyz for the arrays, zip for the archive).

use std::fs::File;
use std::io::{BufReader, Read, Seek};
use std::path::Path;

use npyz::{DType, NpyFile, Order, TypeChar};

use super::{RawGrid, georeference, io_error};
use crate::error::ErrorKind;
use crate::grid::{Georeferencing, GridField};

const NPY: &str = "NumPy .npy";
/// At most this many values are reserved up front; larger arrays grow as their data arrive.
const MAX_RESERVED_VALUES: usize = 1 << 24;
const NPZ: &str = "NumPy .npz";

/// Coordinate arrays an npz may carry next to its grid: (column axis names, row axis names).
const X_NAMES: [&str; 2] = ["lon", "longitude"];
const Y_NAMES: [&str; 2] = ["lat", "latitude"];

pub(super) fn load_npy(path: &Path, file_len: u64) -> Result<GridField, ErrorKind> {
    let file = File::open(path).map_err(io_error)?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let array = Array::open(guarded(BufReader::new(file), NPY)?, &name, NPY)?;
    let shape = array.grid_shape()?;
    let values = array.read(file_len, shape)?;
    RawGrid {
        rows: shape.0,
        cols: shape.1,
        values,
        georeference: None,
        georeferencing: Georeferencing::Index,
    }
    .into_grid()
}

pub(super) fn load_npz(path: &Path, wanted: Option<&str>) -> Result<GridField, ErrorKind> {
    let file = File::open(path).map_err(io_error)?;
    let mut archive = zip::ZipArchive::new(BufReader::new(file)).map_err(zip_error)?;
    // (array name, entry name in the zip), in archive order.
    let mut entries: Vec<(String, String)> = Vec::new();
    for entry in archive.file_names() {
        let entry = entry.map_err(zip_error)?;
        if let Some(array) = npyz::npz::array_name_from_file_name(&entry) {
            entries.push((array.to_owned(), entry.clone().into_owned()));
        }
    }
    let available = || entries.iter().map(|(array, _)| array.clone()).collect();
    let chosen = match wanted {
        Some(name) => entries
            .iter()
            .find(|(array, _)| array == name)
            .ok_or_else(|| ErrorKind::UnknownArray {
                name: name.to_owned(),
                available: available(),
            })?
            .clone(),
        None => {
            let mut candidates = Vec::new();
            for (array, entry) in &entries {
                let shape = entry_shape(&mut archive, array, entry)?;
                if shape.len() == 2 {
                    candidates.push((array.clone(), entry.clone()));
                }
            }
            match candidates.len() {
                1 => candidates.remove(0),
                0 => {
                    return Err(ErrorKind::NoGridArray {
                        available: available(),
                    });
                }
                _ => {
                    return Err(ErrorKind::AmbiguousArray {
                        candidates: candidates.into_iter().map(|(array, _)| array).collect(),
                    });
                }
            }
        }
    };
    let (rows, cols, values) = {
        let zip_entry = archive.by_name(&chosen.1).map_err(zip_error)?;
        let size = zip_entry.size();
        let array = Array::open(guarded(zip_entry, NPZ)?, &chosen.0, NPZ)?;
        let shape = array.grid_shape()?;
        let values = array.read(size, shape)?;
        (shape.0, shape.1, values)
    };
    let x = find_coordinate(&mut archive, &entries, &X_NAMES, cols)?;
    let y = find_coordinate(&mut archive, &entries, &Y_NAMES, rows)?;
    let (georeference, georeferencing) = match (x, y) {
        (Some((x_name, x)), Some((y_name, y))) => match georeference(&x_name, &x, &y_name, &y)? {
            Some(placed) => (
                Some(placed),
                Georeferencing::Coordinates {
                    x: x_name,
                    y: y_name,
                },
            ),
            None => (None, Georeferencing::Index),
        },
        _ => (None, Georeferencing::Index),
    };
    RawGrid {
        rows,
        cols,
        values,
        georeference,
        georeferencing,
    }
    .into_grid()
}

fn entry_shape<R: Read + Seek>(
    archive: &mut zip::ZipArchive<R>,
    array: &str,
    entry: &str,
) -> Result<Vec<usize>, ErrorKind> {
    let zip_entry = archive.by_name(entry).map_err(zip_error)?;
    Ok(Array::open(guarded(zip_entry, NPZ)?, array, NPZ)?.shape)
}

/// The first 1-D array among `names` whose length is `len`, read as `f64`.
fn find_coordinate<R: Read + Seek>(
    archive: &mut zip::ZipArchive<R>,
    entries: &[(String, String)],
    names: &[&str],
    len: usize,
) -> Result<Option<(String, Vec<f64>)>, ErrorKind> {
    for name in names {
        let Some((array, entry)) = entries.iter().find(|(array, _)| array == name) else {
            continue;
        };
        let zip_entry = archive.by_name(entry).map_err(zip_error)?;
        let size = zip_entry.size();
        let coordinate = Array::open(guarded(zip_entry, NPZ)?, array, NPZ)?;
        if coordinate.shape != [len] || coordinate.element.is_none() {
            continue;
        }
        let values = coordinate.read(size, (1, len))?;
        return Ok(Some((array.clone(), values)));
    }
    Ok(None)
}

fn zip_error(error: zip::result::ZipError) -> ErrorKind {
    match error {
        zip::result::ZipError::Io(error) => ErrorKind::Io { error },
        other => ErrorKind::Format {
            format: NPZ,
            message: other.to_string(),
        },
    }
}

/// The element types read, with their size in bytes.
#[derive(Debug, Clone, Copy)]
enum Element {
    F32,
    F64,
    I8,
    I16,
    I32,
    I64,
    U8,
    U16,
    U32,
    U64,
    Bool,
}

impl Element {
    fn of(dtype: &DType) -> Option<Self> {
        let DType::Plain(type_str) = dtype else {
            return None;
        };
        let element = match (type_str.type_char(), type_str.size_field()) {
            (TypeChar::Float, 4) => Self::F32,
            (TypeChar::Float, 8) => Self::F64,
            (TypeChar::Int, 1) => Self::I8,
            (TypeChar::Int, 2) => Self::I16,
            (TypeChar::Int, 4) => Self::I32,
            (TypeChar::Int, 8) => Self::I64,
            (TypeChar::Uint, 1) => Self::U8,
            (TypeChar::Uint, 2) => Self::U16,
            (TypeChar::Uint, 4) => Self::U32,
            (TypeChar::Uint, 8) => Self::U64,
            (TypeChar::Bool, 1) => Self::Bool,
            _ => return None,
        };
        Some(element)
    }

    fn size(self) -> u64 {
        match self {
            Self::I8 | Self::U8 | Self::Bool => 1,
            Self::I16 | Self::U16 => 2,
            Self::F32 | Self::I32 | Self::U32 => 4,
            Self::F64 | Self::I64 | Self::U64 => 8,
        }
    }
}

/// An opened array: header parsed, data not yet read.
struct Array<R: Read> {
    file: NpyFile<R>,
    name: String,
    format: &'static str,
    shape: Vec<usize>,
    element: Option<Element>,
}

/// The largest `.npy` header read (64 KiB; NumPy itself writes headers of a few hundred bytes
/// and refuses to read more than 10,000 by default).
const MAX_HEADER_BYTES: u64 = 1 << 16;

/// The deepest nesting of brackets accepted in a header: the dictionary, a list of fields and a
/// field's tuple. Plain arrays, the only ones read, nest two deep (`{... 'shape': (3, 4)}`).
const MAX_HEADER_NESTING: usize = 3;

/// Reads the preamble and header of an `.npy` stream and checks them before npyz parses them:
/// a header length above [`MAX_HEADER_BYTES`] would make npyz allocate that much, and brackets
/// nested deeper than [`MAX_HEADER_NESTING`] make its parser backtrack for minutes (both found by
/// fuzzing). Returns a reader that yields the whole stream again.
fn guarded<R: Read>(
    mut reader: R,
    format: &'static str,
) -> Result<std::io::Chain<std::io::Cursor<Vec<u8>>, R>, ErrorKind> {
    let mut head = Vec::with_capacity(128);
    (&mut reader)
        .take(12)
        .read_to_end(&mut head)
        .map_err(|error| format_error(format, &error))?;
    if head.len() >= 10 && head.starts_with(b"\x93NUMPY") {
        let (header_len, start) = match head[6] {
            1 => (Some(u64::from(u16::from_le_bytes([head[8], head[9]]))), 10),
            _ if head.len() >= 12 => (
                Some(u64::from(u32::from_le_bytes([
                    head[8], head[9], head[10], head[11],
                ]))),
                12,
            ),
            _ => (None, head.len()),
        };
        if let Some(header_len) = header_len {
            if header_len > MAX_HEADER_BYTES {
                return Err(ErrorKind::Format {
                    format,
                    message: format!(
                        "the array header claims {header_len} bytes, more than the \
                         {MAX_HEADER_BYTES} read"
                    ),
                });
            }
            let end = start as u64 + header_len;
            (&mut reader)
                .take(end.saturating_sub(head.len() as u64))
                .read_to_end(&mut head)
                .map_err(|error| format_error(format, &error))?;
            let end = usize::try_from(end).unwrap_or(usize::MAX).min(head.len());
            let header = head.get(start..end).unwrap_or_default();
            let mut depth = 0usize;
            let mut deepest = 0usize;
            for &byte in header {
                match byte {
                    b'{' | b'(' | b'[' => {
                        depth += 1;
                        deepest = deepest.max(depth);
                    }
                    b'}' | b')' | b']' => depth = depth.saturating_sub(1),
                    _ => {}
                }
            }
            if deepest > MAX_HEADER_NESTING {
                return Err(ErrorKind::Format {
                    format,
                    message: format!(
                        "the array header nests brackets {deepest} deep, more than the \
                         {MAX_HEADER_NESTING} of any array NumPy writes"
                    ),
                });
            }
        }
    }
    Ok(std::io::Cursor::new(head).chain(reader))
}

impl<R: Read> Array<R> {
    fn open(reader: R, name: &str, format: &'static str) -> Result<Self, ErrorKind> {
        let file = NpyFile::new(reader).map_err(|error| format_error(format, &error))?;
        let shape = file
            .shape()
            .iter()
            .map(|&n| usize::try_from(n))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| ErrorKind::Format {
                format,
                message: format!("shape {:?} does not fit this machine", file.shape()),
            })?;
        let element = Element::of(&file.dtype());
        Ok(Self {
            file,
            name: name.to_owned(),
            format,
            shape,
            element,
        })
    }

    fn grid_shape(&self) -> Result<(usize, usize), ErrorKind> {
        match self.shape[..] {
            [rows, cols] => Ok((rows, cols)),
            _ => Err(ErrorKind::Rank {
                name: self.name.clone(),
                shape: self.shape.clone(),
            }),
        }
    }

    /// Reads every element as `f64`, row-major. `available_bytes` bounds the allocation made
    /// up front, so a corrupt header cannot request more memory than the file could fill.
    fn read(
        self,
        available_bytes: u64,
        (rows, cols): (usize, usize),
    ) -> Result<Vec<f64>, ErrorKind> {
        let Some(element) = self.element else {
            let dtype = match self.file.dtype() {
                DType::Plain(type_str) => type_str.to_string(),
                other => other.descr(),
            };
            return Err(ErrorKind::UnsupportedDtype {
                name: self.name,
                dtype,
            });
        };
        if rows == 0 || cols == 0 {
            return Err(ErrorKind::EmptyGrid { rows, cols });
        }
        let len = rows.checked_mul(cols).ok_or_else(|| ErrorKind::Format {
            format: self.format,
            message: format!("shape {rows} x {cols} overflows"),
        })?;
        // Sizes in zip headers are claims, not facts: cap what is reserved before reading.
        let capacity = len
            .min(usize::try_from(available_bytes / element.size()).unwrap_or(len))
            .min(MAX_RESERVED_VALUES);
        let order = self.file.order();
        let format = self.format;
        let values = match element {
            Element::F32 => collect::<f32, R>(self.file, format, capacity, f64::from),
            Element::F64 => collect::<f64, R>(self.file, format, capacity, |v| v),
            Element::I8 => collect::<i8, R>(self.file, format, capacity, f64::from),
            Element::I16 => collect::<i16, R>(self.file, format, capacity, f64::from),
            Element::I32 => collect::<i32, R>(self.file, format, capacity, f64::from),
            Element::I64 => collect::<i64, R>(self.file, format, capacity, |v| v as f64),
            Element::U8 => collect::<u8, R>(self.file, format, capacity, f64::from),
            Element::U16 => collect::<u16, R>(self.file, format, capacity, f64::from),
            Element::U32 => collect::<u32, R>(self.file, format, capacity, f64::from),
            Element::U64 => collect::<u64, R>(self.file, format, capacity, |v| v as f64),
            Element::Bool => {
                collect::<bool, R>(self.file, format, capacity, |v| if v { 1.0 } else { 0.0 })
            }
        }?;
        if values.len() != len {
            return Err(ErrorKind::Format {
                format,
                message: format!("expected {len} values, found {}", values.len()),
            });
        }
        Ok(match order {
            Order::C => values,
            Order::Fortran => {
                // Column-major: element (row, col) is at col * rows + row.
                let mut row_major = vec![0.0; len];
                for (index, value) in values.into_iter().enumerate() {
                    let (col, row) = (index / rows, index % rows);
                    row_major[row * cols + col] = value;
                }
                row_major
            }
        })
    }
}

fn collect<T: npyz::Deserialize, R: Read>(
    file: NpyFile<R>,
    format: &'static str,
    capacity: usize,
    to_f64: impl Fn(T) -> f64,
) -> Result<Vec<f64>, ErrorKind> {
    let reader = file.data::<T>().map_err(|error| ErrorKind::Format {
        format,
        message: error.to_string(),
    })?;
    let mut values = Vec::with_capacity(capacity);
    for item in reader {
        values.push(to_f64(item.map_err(|error| format_error(format, &error))?));
    }
    Ok(values)
}

fn format_error(format: &'static str, error: &std::io::Error) -> ErrorKind {
    let message = if error.kind() == std::io::ErrorKind::UnexpectedEof {
        format!("the data end early ({error})")
    } else {
        error.to_string()
    };
    ErrorKind::Format { format, message }
}
