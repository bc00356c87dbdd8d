//! Shared fixtures for the criterion benchmarks in `benches/benches/`.
//!
//! Kept in a library so that benchmark problems can also be checked by unit tests.

#![deny(missing_docs)]

pub mod hotspot;
