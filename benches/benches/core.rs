//! Benchmarks of pmcts-core.
fn main() {}
