//! Scalar float functions: the platform's with `std`, `libm`'s without.

#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    x.exp()
}
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    libm::exp(x)
}

#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn ln(x: f64) -> f64 {
    x.ln()
}
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn ln(x: f64) -> f64 {
    libm::log(x)
}

#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    x.sqrt()
}
#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// `ln(2 pi)`.
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A uniform draw in `[0, 1)` from 53 random bits.
pub(crate) fn uniform01<R: rand_core::RngCore + ?Sized>(rng: &mut R) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `sum_i a_i b_i` over the common length, with eight independent partial sums so that the
/// compiler vectorises it (a plain `sum()` is one sequential chain of additions). The order of
/// operations is fixed, so results do not depend on the instruction set.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    let (a, b) = (&a[..len], &b[..len]);
    let mut partial = [0.0f64; 8];
    let (a_chunks, b_chunks) = (a.chunks_exact(8), b.chunks_exact(8));
    let (a_tail, b_tail) = (a_chunks.remainder(), b_chunks.remainder());
    for (x, y) in a_chunks.zip(b_chunks) {
        for lane in 0..8 {
            partial[lane] += x[lane] * y[lane];
        }
    }
    let mut total = ((partial[0] + partial[4]) + (partial[1] + partial[5]))
        + ((partial[2] + partial[6]) + (partial[3] + partial[7]));
    for (x, y) in a_tail.iter().zip(b_tail) {
        total += x * y;
    }
    total
}

/// Replaces every `x` in `values` (all expected `<= 0`, as in `exp(-distance)`) by `exp(x)`.
///
/// Written branch-free so that the compiler vectorises it: round `x / ln 2` to the nearest
/// integer `k` with the 1.5 * 2^52 trick, reduce `r = x - k ln 2` (`|r| <= ln 2 / 2`, with
/// `ln 2` split in two parts), evaluate the degree-13 Taylor polynomial of `exp(r)` (truncation
/// error below 1e-17 relative), and scale by `2^k` through the exponent bits. Results agree with
/// the platform's `exp` to a few units in the last place; inputs below -708 give 0 (the true
/// value is below 3.3e-308) and inputs above 0 are treated as 0.
#[inline(always)]
pub(crate) fn exp_nonpositive_in_place(values: &mut [f64]) {
    const LOG2_E: f64 = core::f64::consts::LOG2_E;
    // fdlibm's split of ln 2: the high part has 32 trailing zero bits, so k * LN2_HI is exact.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    for value in values.iter_mut() {
        let x = value.clamp(-708.0, 0.0);
        let shifted = x * LOG2_E + ROUND;
        let k = shifted - ROUND;
        let r = (x - k * LN2_HI) - k * LN2_LO;
        let mut p = 1.0 / 6_227_020_800.0;
        p = p * r + 1.0 / 479_001_600.0;
        p = p * r + 1.0 / 39_916_800.0;
        p = p * r + 1.0 / 3_628_800.0;
        p = p * r + 1.0 / 362_880.0;
        p = p * r + 1.0 / 40_320.0;
        p = p * r + 1.0 / 5_040.0;
        p = p * r + 1.0 / 720.0;
        p = p * r + 1.0 / 120.0;
        p = p * r + 1.0 / 24.0;
        p = p * r + 1.0 / 6.0;
        p = p * r + 0.5;
        p = p * r + 1.0;
        p = p * r + 1.0;
        // The low mantissa bits of `shifted` hold k (two's complement, |k| < 2^31).
        let k_bits = shifted.to_bits().wrapping_sub(ROUND.to_bits());
        let scaled = f64::from_bits(p.to_bits().wrapping_add(k_bits << 52));
        *value = if *value < -708.0 { 0.0 } else { scaled };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_platform_exp() {
        let mut worst = 0.0f64;
        let n = 200_000;
        let mut values: alloc::vec::Vec<f64> =
            (0..n).map(|i| -(i as f64) * 708.0 / n as f64).collect();
        values.extend_from_slice(&[0.0, -0.0, -1e-300, -1e-17, -0.5, -0.346_573_590_279_972_6]);
        let expected: alloc::vec::Vec<f64> = values.iter().map(|&x| exp(x)).collect();
        exp_nonpositive_in_place(&mut values);
        for (got, want) in values.iter().zip(&expected) {
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
        let mut tail = [-708.5, -1e4, f64::NEG_INFINITY];
        exp_nonpositive_in_place(&mut tail);
        assert_eq!(tail, [0.0, 0.0, 0.0]);
    }

    #[test]
    fn dot_matches_a_sequential_sum() {
        for len in [0usize, 1, 7, 8, 9, 31, 1000] {
            let a: alloc::vec::Vec<f64> = (0..len).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: alloc::vec::Vec<f64> = (0..len).map(|i| (i as f64 * 0.11).cos()).collect();
            let sequential: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let scale: f64 = a.iter().zip(&b).map(|(x, y)| (x * y).abs()).sum();
            assert!(
                (dot(&a, &b) - sequential).abs() <= 1e-15 * scale.max(1.0),
                "len {len}"
            );
        }
        assert_eq!(dot(&[1.0, 2.0, 3.0], &[4.0, 5.0]), 14.0);
    }
}
