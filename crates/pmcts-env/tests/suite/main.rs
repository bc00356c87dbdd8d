//! Integration tests of pmcts-env: the smooth background of synthetic worlds, `GridField`, the
//! loaders (a round trip per format and one test per error kind), the NetCDF loader, every real
//! grid of the shared data folder, and the synthetic Gaussian-source world with its sensor. One
//! test binary for the crate.

mod background;
mod grid;
mod loaders;
mod netcdf;
mod shared_data;
mod sources;
mod support;
