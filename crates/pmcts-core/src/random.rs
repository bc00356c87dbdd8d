//! Small random helpers on top of `rand_core`, so the core needs no `rand` dependency.

use rand_core::RngCore;

/// A uniformly distributed index in `0..n` (`n > 0`), by Lemire's multiply-shift on 64 bits.
///
/// The bias is below `n / 2^64`, far below anything a search could detect, and the mapping from
/// the generator's output to the index is fixed, so a seeded generator gives the same indices on
/// every platform.
#[inline]
pub fn uniform_index<R: RngCore + ?Sized>(rng: &mut R, n: usize) -> usize {
    debug_assert!(n > 0, "uniform_index needs a non-empty range");
    ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize
}

/// A uniformly distributed `f64` in `[0, 1)` with 53 random bits.
#[inline]
pub fn unit_f64<R: RngCore + ?Sized>(rng: &mut R) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}
