//! The world a planning robot samples: scalar fields, their masks, sensors, and grid loaders.
//!
//! `pmcts-env` gives the rest of pmcts one abstraction, the [`Field`] trait (a value at a point,
//! a batch of values into a caller's buffer, an extent, and a mask), and two kinds of field:
//!
//! * [`GaussianSources`], the paper's synthetic world: a 10 km x 10 km workspace with three
//!   Gaussian sources of random placement, spread and amplitude, drawn from a seeded RNG by
//!   [`GaussianSourcesConfig::sample`], optionally on a [`SmoothBackground`] (an offset, a
//!   planar trend and a broad bump, drawn by [`SmoothBackgroundConfig::sample`]);
//! * [`GridField`], a raster over a georeferenced [`Extent`] with bilinear interpolation, read
//!   from real data by [`load_grid`] / [`load_grid_with`] (`.npy`, `.npz`, CSV, and NetCDF
//!   classic or netCDF-4, with a slice of a variable's leading dimensions chosen by
//!   [`LoadOptions`]) and shaped with [`GridField::crop`], [`GridField::crop_to`],
//!   [`GridField::downsample`], [`GridField::normalise_min_max`] / [`GridField::normalise_z_score`]
//!   and [`GridField::flip_rows`]. [`GridField::rasterise`] turns any field into a grid, e.g. the
//!   evaluation grid of an experiment.
//!
//! A [`Sensor`] reads a field with additive Gaussian noise.
//!
//! **Central design decision: a masked point is NaN.** A field returns `f64::NAN` wherever it
//! cannot be observed (land in an ocean product, a fill value, outside the extent), both from
//! [`Field::value`] and in the buffers [`Field::values`] fills; [`Field::is_observable`] says the
//! same as a `bool`. Loaders turn every fill value, missing value and non-finite number into
//! NaN, so there is exactly one representation of "no data" from the file to the metrics.
//!
//! This is the only library crate of pmcts that reads files. Every loader error names the file
//! and the problem ([`LoadError`]); no input makes it panic.
//!
//! NetCDF is read by a pure-Rust reader (CDF-1/2/5 classic and netCDF-4/HDF5 with deflate and
//! shuffle): the crate needs no system library such as libnetcdf or HDF5.
//!
//! Features: `serde` derives `Serialize`/`Deserialize` for extents, configurations, load
//! options, georeferencing, sources and sensors.
//!
//! # Example
//!
//! ```
//! use pmcts_env::{Field, GaussianSourcesConfig, GridField, Sensor};
//! use rand_chacha::ChaCha8Rng;
//! use rand_chacha::rand_core::SeedableRng;
//!
//! // The paper's synthetic world, seeded.
//! let mut rng = ChaCha8Rng::seed_from_u64(7);
//! let world = GaussianSourcesConfig::default().sample(&mut rng)?;
//! let source = world.sources()[0];
//! assert!(world.value(source.centre_x, source.centre_y) >= source.amplitude);
//! assert!(world.value(-1.0, 0.0).is_nan()); // outside the 10 km x 10 km extent
//!
//! // Its 30 x 30 evaluation grid: interpolating at a cell centre gives the field's value there.
//! let grid = GridField::rasterise(&world, 30, 30)?;
//! let (x, y) = grid.cell_centre(4, 17).unwrap();
//! assert!((grid.value(x, y) - world.value(x, y)).abs() < 1e-12);
//!
//! // A noisy reading.
//! let sensor = Sensor::new(0.05)?;
//! let reading = sensor.measure(&world, x, y, &mut rng);
//! assert!((reading - world.value(x, y)).abs() < 0.5);
//!
//! // A real grid would come from a file, e.g. time step 3 of a NetCDF variable:
//! // let grid = pmcts_env::load_grid(Path::new("topobathy.npz"), Some("topo"))?;
//! // let options = pmcts_env::LoadOptions::new().array("sst").select("time", 3);
//! // let grid = pmcts_env::load_grid_with(Path::new("ostia.nc"), &options)?;
//! # Ok::<(), pmcts_env::Error>(())
//! ```
#![deny(missing_docs)]

mod background;
mod error;
mod field;
mod grid;
mod load;
mod sources;

pub use background::{SmoothBackground, SmoothBackgroundConfig};
pub use error::{Error, ErrorKind, LoadError};
pub use field::{Extent, Field};
pub use grid::{AffineMap, Georeferencing, GridField, RowOrder};
pub use load::{GridFormat, LoadOptions, load_grid, load_grid_with, parse_selection};
pub use sources::{GaussianSource, GaussianSources, GaussianSourcesConfig, Sensor, SourceShape};
