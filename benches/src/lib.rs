//! Shared fixtures for the criterion benchmarks in `benches/benches/`, and the robot loop of
//! the `deadline` and `soak` binaries in `src/bin/`.
//!
//! Kept in a library so that benchmark problems can also be checked by unit tests.

#![deny(missing_docs)]

pub mod decision;
pub mod hotspot;
pub mod machine;
pub mod robot;
