//! Test helpers: unique temporary directories and writers for `.npy`, `.npz` and NetCDF files.
#![allow(dead_code)] // Each test binary uses a different subset.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use npyz::{AutoSerialize, DType, Order, Serialize, WriterBuilder};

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

/// A description of a CF NetCDF file for [`write_netcdf`].
#[cfg(feature = "netcdf")]
pub struct NetcdfGrid<'a> {
    pub variable: &'a str,
    /// Dimensions of the variable, outermost first, with their lengths.
    pub dims: &'a [(&'a str, usize)],
    /// 1-D coordinate variables (name = dimension name) and their values.
    pub coordinates: &'a [(&'a str, &'a [f64])],
    pub data: &'a [f32],
    pub fill_value: Option<f32>,
    pub missing_value: Option<f32>,
    pub scale_factor: Option<f32>,
    pub add_offset: Option<f32>,
    pub classic: bool,
}

#[cfg(feature = "netcdf")]
pub fn write_netcdf(path: &Path, grid: &NetcdfGrid<'_>) {
    let mut file = if grid.classic {
        netcdf::create_with(path, netcdf::Options::empty()).expect("create classic nc")
    } else {
        netcdf::create_with(path, netcdf::Options::NETCDF4).expect("create nc4")
    };
    // Define everything first (a classic file cannot take data in define mode), then write.
    for (name, len) in grid.dims {
        file.add_dimension(name, *len).expect("add dimension");
    }
    for (name, _) in grid.coordinates {
        let mut var = file
            .add_variable::<f64>(name, &[name])
            .expect("add coordinate");
        let units = if name.starts_with("lat") {
            "degrees_north"
        } else {
            "degrees_east"
        };
        var.put_attribute("units", units).expect("units");
    }
    let dim_names: Vec<&str> = grid.dims.iter().map(|(name, _)| *name).collect();
    let mut var = file
        .add_variable::<f32>(grid.variable, &dim_names)
        .expect("add variable");
    if let Some(fill) = grid.fill_value {
        var.put_attribute("_FillValue", fill).expect("fill value");
    }
    if let Some(missing) = grid.missing_value {
        var.put_attribute("missing_value", missing)
            .expect("missing value");
    }
    if let Some(scale) = grid.scale_factor {
        var.put_attribute("scale_factor", scale)
            .expect("scale factor");
    }
    if let Some(offset) = grid.add_offset {
        var.put_attribute("add_offset", offset).expect("add offset");
    }
    var.put_attribute("units", "mg m-3").expect("units");
    if grid.classic {
        file.enddef().expect("leave define mode");
    }
    for (name, values) in grid.coordinates {
        let mut var = file.variable_mut(name).expect("coordinate defined");
        var.put_values(values, ..).expect("write coordinate");
    }
    let mut var = file.variable_mut(grid.variable).expect("variable defined");
    var.put_values(grid.data, ..).expect("write data");
    file.close().expect("close nc");
}
