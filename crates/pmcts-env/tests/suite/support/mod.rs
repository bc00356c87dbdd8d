//! Test helpers: unique temporary directories and writers for `.npy`, `.npz` and NetCDF files.
#![allow(dead_code)] // Each test binary uses a different subset.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use npyz::{AutoSerialize, DType, Order, Serialize, WriterBuilder};
use pmcts_env::{Error, ErrorKind, LoadOptions, load_grid_with};

/// A directory under `std::env::temp_dir()` with a unique name, removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    pub fn new(label: &str) -> Self {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "pmcts-env-{label}-{}-{}-{nanos}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).expect("create a temporary directory");
        Self(dir)
    }

    pub fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Writes one `.npy` array: `data` in storage order (row-major for `Order::C`, column-major for
/// `Order::Fortran`), with the native dtype of `T` unless `dtype` is given (e.g. `">f8"`).
pub fn write_npy_to<W: Write, T: Serialize + AutoSerialize + Clone>(
    writer: W,
    shape: &[u64],
    data: &[T],
    order: Order,
    dtype: Option<&str>,
) {
    let dtype = match dtype {
        Some(text) => DType::parse(&format!("'{text}'")).expect("valid dtype"),
        None => T::default_dtype(),
    };
    let mut npy = npyz::WriteOptions::<T>::new()
        .dtype(dtype)
        .shape(shape)
        .order(order)
        .writer(writer)
        .begin_nd()
        .expect("begin npy");
    npy.extend(data.iter().cloned()).expect("write npy data");
    npy.finish().expect("finish npy");
}

pub fn write_npy<T: Serialize + AutoSerialize + Clone>(
    path: &Path,
    shape: &[u64],
    data: &[T],
    order: Order,
    dtype: Option<&str>,
) {
    let file = BufWriter::new(File::create(path).expect("create npy"));
    write_npy_to(file, shape, data, order, dtype);
}

/// One array of an `.npz` archive, already encoded as `.npy` bytes.
pub struct NpzEntry {
    pub name: String,
    pub bytes: Vec<u8>,
}

pub fn npz_entry<T: Serialize + AutoSerialize + Clone>(
    name: &str,
    shape: &[u64],
    data: &[T],
) -> NpzEntry {
    let mut bytes = Vec::new();
    write_npy_to(&mut bytes, shape, data, Order::C, None);
    NpzEntry {
        name: name.to_owned(),
        bytes,
    }
}

/// Writes an `.npz` archive (deflated like `np.savez_compressed`, or stored like `np.savez`).
pub fn write_npz(path: &Path, entries: &[NpzEntry], deflated: bool) {
    let file = BufWriter::new(File::create(path).expect("create npz"));
    let mut zip = zip::ZipWriter::new(file);
    let method = if deflated {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let options = zip::write::SimpleFileOptions::default().compression_method(method);
    for entry in entries {
        zip.start_file(npyz::npz::file_name_from_array_name(&entry.name), options)
            .expect("start npz entry");
        zip.write_all(&entry.bytes).expect("write npz entry");
    }
    zip.finish().expect("finish npz");
}

pub use pmcts_test_support::shared_data;

/// A committed test fixture under `tests/fixtures/`.
pub fn fixture(name: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures")).join(name)
}

// ---------------------------------------------------------------- classic NetCDF writer

/// Values of a classic NetCDF variable or attribute, by external type.
#[derive(Debug, Clone, PartialEq)]
pub enum NcValues {
    /// `NC_BYTE` (signed 8-bit).
    Bytes(Vec<i8>),
    /// `NC_CHAR` (text).
    Chars(String),
    /// `NC_SHORT`.
    Shorts(Vec<i16>),
    /// `NC_INT`.
    Ints(Vec<i32>),
    /// `NC_FLOAT`.
    Floats(Vec<f32>),
    /// `NC_DOUBLE`.
    Doubles(Vec<f64>),
}

impl NcValues {
    fn type_code(&self) -> u32 {
        match self {
            Self::Bytes(_) => 1,
            Self::Chars(_) => 2,
            Self::Shorts(_) => 3,
            Self::Ints(_) => 4,
            Self::Floats(_) => 5,
            Self::Doubles(_) => 6,
        }
    }

    fn element_size(&self) -> usize {
        match self {
            Self::Bytes(_) | Self::Chars(_) => 1,
            Self::Shorts(_) => 2,
            Self::Ints(_) | Self::Floats(_) => 4,
            Self::Doubles(_) => 8,
        }
    }

    pub fn len(&self) -> usize {
        match self {
            Self::Bytes(v) => v.len(),
            Self::Chars(v) => v.len(),
            Self::Shorts(v) => v.len(),
            Self::Ints(v) => v.len(),
            Self::Floats(v) => v.len(),
            Self::Doubles(v) => v.len(),
        }
    }

    /// Big-endian bytes of elements `range` (unpadded).
    fn be_bytes(&self, range: std::ops::Range<usize>) -> Vec<u8> {
        let mut out = Vec::with_capacity(range.len() * self.element_size());
        match self {
            Self::Bytes(v) => out.extend(v[range].iter().map(|&b| b as u8)),
            Self::Chars(v) => out.extend_from_slice(&v.as_bytes()[range]),
            Self::Shorts(v) => v[range].iter().for_each(|x| out.extend(x.to_be_bytes())),
            Self::Ints(v) => v[range].iter().for_each(|x| out.extend(x.to_be_bytes())),
            Self::Floats(v) => v[range].iter().for_each(|x| out.extend(x.to_be_bytes())),
            Self::Doubles(v) => v[range].iter().for_each(|x| out.extend(x.to_be_bytes())),
        }
        out
    }
}

/// A variable of a classic file: name, dimension names (outermost first), attributes, data in
/// row-major order.
#[derive(Debug, Clone)]
pub struct NcVar {
    pub name: String,
    pub dims: Vec<String>,
    pub attributes: Vec<(String, NcValues)>,
    pub data: NcValues,
}

impl NcVar {
    pub fn new(name: &str, dims: &[&str], data: NcValues) -> Self {
        Self {
            name: name.to_owned(),
            dims: dims.iter().map(|d| (*d).to_owned()).collect(),
            attributes: Vec::new(),
            data,
        }
    }

    /// Adds an attribute.
    pub fn attr(mut self, name: &str, value: NcValues) -> Self {
        self.attributes.push((name.to_owned(), value));
        self
    }

    /// Adds a text attribute.
    pub fn text(self, name: &str, value: &str) -> Self {
        self.attr(name, NcValues::Chars(value.to_owned()))
    }
}

/// A classic-format NetCDF file (CDF-1, or CDF-2 with 64-bit offsets), written by hand from the
/// format specification (netCDF "Classic Format Specification"): big-endian header of
/// dimensions, global attributes and variables, then the data of the fixed-size variables and
/// the interleaved records of the variables over the unlimited (record) dimension.
#[derive(Debug, Clone)]
pub struct ClassicNc {
    /// 1 (CDF-1, 32-bit offsets) or 2 (CDF-2, 64-bit offsets).
    pub version: u8,
    /// Dimensions and lengths; the record dimension, if any, must come first and be marked.
    pub dims: Vec<(String, usize)>,
    /// The name of the unlimited (record) dimension, if any.
    pub record_dim: Option<String>,
    pub attributes: Vec<(String, NcValues)>,
    pub variables: Vec<NcVar>,
}

const NC_DIMENSION: u32 = 0x0A;
const NC_VARIABLE: u32 = 0x0B;
const NC_ATTRIBUTE: u32 = 0x0C;

impl ClassicNc {
    pub fn new(version: u8) -> Self {
        assert!(version == 1 || version == 2, "CDF-1 or CDF-2");
        Self {
            version,
            dims: Vec::new(),
            record_dim: None,
            attributes: Vec::new(),
            variables: Vec::new(),
        }
    }

    pub fn dim(mut self, name: &str, len: usize) -> Self {
        self.dims.push((name.to_owned(), len));
        self
    }

    /// Declares the unlimited dimension with `len` records.
    pub fn record_dim(mut self, name: &str, len: usize) -> Self {
        self.record_dim = Some(name.to_owned());
        self.dims.push((name.to_owned(), len));
        self
    }

    pub fn global(mut self, name: &str, value: NcValues) -> Self {
        self.attributes.push((name.to_owned(), value));
        self
    }

    pub fn var(mut self, variable: NcVar) -> Self {
        self.variables.push(variable);
        self
    }

    fn dim_len(&self, name: &str) -> usize {
        self.dims
            .iter()
            .find(|(n, _)| n == name)
            .unwrap_or_else(|| panic!("undefined dimension {name}"))
            .1
    }

    fn dim_id(&self, name: &str) -> u32 {
        self.dims
            .iter()
            .position(|(n, _)| n == name)
            .expect("defined") as u32
    }

    fn is_record(&self, variable: &NcVar) -> bool {
        self.record_dim.is_some() && variable.dims.first() == self.record_dim.as_ref()
    }

    /// Elements of one record of `variable` (all of it for a fixed-size variable).
    fn slab_len(&self, variable: &NcVar) -> usize {
        let skip = usize::from(self.is_record(variable));
        variable.dims[skip..]
            .iter()
            .map(|d| self.dim_len(d))
            .product()
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        for variable in &self.variables {
            let expected: usize = variable.dims.iter().map(|d| self.dim_len(d)).product();
            assert_eq!(variable.data.len(), expected, "data of {}", variable.name);
        }
        // The header's length does not depend on the offsets written in it.
        let header_len = self.header(&vec![0; self.variables.len()]).len();
        let record_vars: Vec<usize> = (0..self.variables.len())
            .filter(|&i| self.is_record(&self.variables[i]))
            .collect();
        let vsize = |i: usize| {
            let variable = &self.variables[i];
            let bytes = self.slab_len(variable) * variable.data.element_size();
            // A single record variable is not padded between records (spec: "vsize").
            if record_vars.len() == 1 && record_vars[0] == i {
                bytes
            } else {
                pad4(bytes)
            }
        };
        let mut begins = vec![0_u64; self.variables.len()];
        let mut offset = header_len as u64;
        for (i, variable) in self.variables.iter().enumerate() {
            if !self.is_record(variable) {
                begins[i] = offset;
                offset += vsize(i) as u64;
            }
        }
        for &i in &record_vars {
            begins[i] = offset;
            offset += vsize(i) as u64;
        }
        let mut bytes = self.header(&begins);
        assert_eq!(bytes.len(), header_len);
        for (i, variable) in self.variables.iter().enumerate() {
            if !self.is_record(variable) {
                let mut data = variable.data.be_bytes(0..variable.data.len());
                data.resize(vsize(i), 0);
                bytes.extend(data);
            }
        }
        let n_records = self.record_dim.as_ref().map_or(0, |d| self.dim_len(d));
        for record in 0..n_records {
            for &i in &record_vars {
                let variable = &self.variables[i];
                let slab = self.slab_len(variable);
                let mut data = variable.data.be_bytes(record * slab..(record + 1) * slab);
                data.resize(vsize(i), 0);
                bytes.extend(data);
            }
        }
        bytes
    }

    pub fn write(&self, path: &Path) {
        std::fs::write(path, self.to_bytes()).expect("write classic nc");
    }

    fn header(&self, begins: &[u64]) -> Vec<u8> {
        let mut out = b"CDF".to_vec();
        out.push(self.version);
        let n_records = self.record_dim.as_ref().map_or(0, |d| self.dim_len(d));
        put_u32(&mut out, n_records as u32);
        if self.dims.is_empty() {
            put_u32(&mut out, 0);
            put_u32(&mut out, 0);
        } else {
            put_u32(&mut out, NC_DIMENSION);
            put_u32(&mut out, self.dims.len() as u32);
            for (name, len) in &self.dims {
                put_name(&mut out, name);
                let is_record = self.record_dim.as_deref() == Some(name.as_str());
                put_u32(&mut out, if is_record { 0 } else { *len as u32 });
            }
        }
        put_attributes(&mut out, &self.attributes);
        if self.variables.is_empty() {
            put_u32(&mut out, 0);
            put_u32(&mut out, 0);
        } else {
            put_u32(&mut out, NC_VARIABLE);
            put_u32(&mut out, self.variables.len() as u32);
            for (variable, &begin) in self.variables.iter().zip(begins) {
                put_name(&mut out, &variable.name);
                put_u32(&mut out, variable.dims.len() as u32);
                for dim in &variable.dims {
                    put_u32(&mut out, self.dim_id(dim));
                }
                put_attributes(&mut out, &variable.attributes);
                put_u32(&mut out, variable.data.type_code());
                let bytes = self.slab_len(variable) * variable.data.element_size();
                put_u32(&mut out, pad4(bytes) as u32);
                if self.version == 1 {
                    put_u32(&mut out, begin as u32);
                } else {
                    out.extend(begin.to_be_bytes());
                }
            }
        }
        out
    }
}

fn pad4(len: usize) -> usize {
    len.div_ceil(4) * 4
}

fn put_u32(out: &mut Vec<u8>, value: u32) {
    out.extend(value.to_be_bytes());
}

fn put_name(out: &mut Vec<u8>, name: &str) {
    put_u32(out, name.len() as u32);
    out.extend(name.as_bytes());
    out.resize(pad4(out.len()), 0);
}

fn put_attributes(out: &mut Vec<u8>, attributes: &[(String, NcValues)]) {
    if attributes.is_empty() {
        put_u32(out, 0);
        put_u32(out, 0);
        return;
    }
    put_u32(out, NC_ATTRIBUTE);
    put_u32(out, attributes.len() as u32);
    for (name, value) in attributes {
        put_name(out, name);
        put_u32(out, value.type_code());
        put_u32(out, value.len() as u32);
        out.extend(value.be_bytes(0..value.len()));
        out.resize(pad4(out.len()), 0);
    }
}

/// Loads a file that must fail as `options` say, and checks that the error names the file and
/// is one a reader returned, not a panic of a reader that the loader caught.
pub fn load_error(path: &Path, options: &LoadOptions) -> Error {
    match load_grid_with(path, options) {
        Ok(grid) => panic!("{} loaded as {grid:?}, expected an error", path.display()),
        Err(error) => {
            assert_eq!(error.path(), Some(path), "{error}");
            assert!(
                error.to_string().contains(&path.display().to_string()),
                "message does not name the file: {error}"
            );
            assert_not_a_reader_panic(&error);
            error
        }
    }
}

/// Fails if `error` is the loader's report of a reader that panicked.
pub fn assert_not_a_reader_panic(error: &Error) {
    assert!(
        !matches!(
            error.kind(),
            ErrorKind::Format { message, .. } if message.starts_with("the NetCDF reader panicked")
        ),
        "the input reached the caught-panic path: {error}"
    );
}
