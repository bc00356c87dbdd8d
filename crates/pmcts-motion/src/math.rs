//! Floating-point functions: from `std` when available, else from `libm`; `sincos` and `acos`
//! always from `libm`.

// `sincos` and `acos` come from `libm` in every build: its `sincos` computes both values in one
// call and measured faster than the platform's `sin` plus `cos` here.
pub(crate) use libm::{acos, sincos as sin_cos};

#[cfg(feature = "std")]
mod imp {
    #[inline(always)]
    pub(crate) fn sqrt(x: f64) -> f64 {
        x.sqrt()
    }
    #[inline(always)]
    pub(crate) fn atan2(y: f64, x: f64) -> f64 {
        y.atan2(x)
    }
    #[inline(always)]
    pub(crate) fn floor(x: f64) -> f64 {
        x.floor()
    }
    #[inline(always)]
    pub(crate) fn ceil(x: f64) -> f64 {
        x.ceil()
    }
}

#[cfg(not(feature = "std"))]
mod imp {
    pub(crate) use libm::{atan2, ceil, floor, sqrt};
}

pub(crate) use imp::{atan2, ceil, floor, sqrt};

use core::f64::consts::TAU;

/// Results this close below `2 pi` are rounding noise around a full turn and map to 0, so that a
/// segment never becomes a spurious full loop.
const FULL_TURN_SLACK: f64 = 1e-11;

/// `x` modulo `2 pi`, in `[0, 2 pi)` (Walker's `x - 2 pi floor(x / 2 pi)`); NaN and infinities
/// give NaN. Branch-free for finite input: the signs of the angle differences it receives are
/// unpredictable.
#[inline(always)]
pub(crate) fn mod_two_pi(x: f64) -> f64 {
    if !x.is_finite() {
        return f64::NAN;
    }
    let turns = x * (1.0 / TAU);
    // Truncation then a correction for negative values is floor() without a library call.
    let truncated = turns as i64 as f64;
    let floor = if turns < truncated {
        truncated - 1.0
    } else {
        truncated
    };
    let y = x - TAU * floor;
    // Rounding can leave y just outside [0, 2 pi); both sides are a whole number of turns.
    if (0.0..TAU - FULL_TURN_SLACK).contains(&y) {
        y
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mod_two_pi_maps_into_range() {
        let cases = [
            (0.0, 0.0),
            (1.0, 1.0),
            (-1.0, TAU - 1.0),
            (TAU, 0.0),
            (TAU + 0.5, 0.5),
            (-TAU - 0.5, TAU - 0.5),
            (10.0 * TAU + 0.25, 0.25),
            (-10.0 * TAU + 0.25, 0.25),
            (-1e-18, 0.0),
        ];
        for (input, expected) in cases {
            let got = mod_two_pi(input);
            assert!(
                (got - expected).abs() < 1e-12,
                "mod_two_pi({input}) = {got}, expected {expected}"
            );
            assert!((0.0..TAU).contains(&got));
        }
        assert!(mod_two_pi(f64::NAN).is_nan());
        assert!(mod_two_pi(f64::INFINITY).is_nan());
    }
}
