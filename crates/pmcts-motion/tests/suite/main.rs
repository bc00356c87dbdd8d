//! Integration tests of pmcts-motion: the Dubins solver against Walker's C library, the robot,
//! workspace and primitive library, and invariants of Dubins paths. One test binary for the
//! crate.

mod golden;
mod primitives;
mod properties;
