//! Integration tests of pmcts-eval: metric values on small grids against hand and NumPy
//! computations with every error case, and the metrics recorder with the hypervolume wrappers.
//! One test binary for the crate.

mod metrics;
mod recorder;
