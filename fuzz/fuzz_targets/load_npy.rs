//! `load_grid` on arbitrary bytes as a .npy file.
#![no_main]

#[path = "grid_file.rs"]
mod grid_file;

libfuzzer_sys::fuzz_target!(|data: &[u8]| grid_file::load(data, "npy"));
