//! A smooth background for synthetic worlds: a constant offset, a planar trend and one broad,
//! low Gaussian bump, drawn from a seeded RNG.
//!
//! The sources of [`crate::GaussianSources`] are exactly 0 away from their centres, which a GP
//! with a zero prior mean predicts for free. Adding a [`SmoothBackground`] gives the field a
//! large-scale structure that must be learnt from the samples too.

use rand::Rng;

use crate::error::{Error, ErrorKind};
use crate::field::{Extent, Field};
use crate::sources::GaussianSource;

/// How to draw a [`SmoothBackground`] over an extent.
///
/// The background is `offset + trend * t(p) + bump * exp(-|p - b|^2 / (2 s^2))`, where
/// `t(p) = ((p - c) . u) / D + 1/2` rises from 0 to 1 across the extent along the unit vector
/// `u = (cos theta, sin theta)`, `c` is the extent's centre and `D = width |cos theta| +
/// height |sin theta|` is the extent's length along `u` (so the trend spans exactly
/// `[0, trend]` over the extent, 0 at one corner and `trend` at the opposite one). The
/// direction `theta`, the bump's centre `b` and its spread `s` are drawn by
/// [`SmoothBackgroundConfig::sample`].
///
/// [`SmoothBackgroundConfig::default`] is no background at all (every amplitude 0) over
/// [`Extent::PAPER`], with spreads of 2.5 to 4 km for when a bump is asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SmoothBackgroundConfig {
    /// The workspace.
    pub extent: Extent,
    /// A constant added everywhere; finite, any sign.
    pub offset: f64,
    /// The rise of the planar trend across the extent; finite and `>= 0`.
    pub trend: f64,
    /// The peak of the broad bump; finite and `>= 0`.
    pub bump: f64,
    /// `(min, max)` of the bump's spread (standard deviation), drawn uniformly; finite,
    /// `0 < min <= max`.
    pub bump_spread_range: (f64, f64),
}

impl Default for SmoothBackgroundConfig {
    fn default() -> Self {
        Self {
            extent: Extent::PAPER,
            offset: 0.0,
            trend: 0.0,
            bump: 0.0,
            bump_spread_range: (2_500.0, 4_000.0),
        }
    }
}

impl SmoothBackgroundConfig {
    /// Whether the background is 0 everywhere (every amplitude is 0), whatever is drawn.
    pub fn is_zero(&self) -> bool {
        self.offset == 0.0 && self.trend == 0.0 && self.bump == 0.0
    }

    /// Checks every field against its documented domain.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`], or [`ErrorKind::InvalidParameter`] naming the first bad
    /// field.
    pub fn validate(&self) -> Result<(), Error> {
        self.extent.validate()?;
        let invalid = |name, value, expected| {
            Err(Error::new(ErrorKind::InvalidParameter {
                name,
                value,
                expected,
            }))
        };
        if !self.offset.is_finite() {
            return invalid("offset", self.offset, "a finite number");
        }
        for (name, value) in [("trend", self.trend), ("bump", self.bump)] {
            if !(value.is_finite() && value >= 0.0) {
                return invalid(name, value, "a finite number >= 0");
            }
        }
        let (spread_min, spread_max) = self.bump_spread_range;
        if !(spread_min.is_finite() && spread_min > 0.0) {
            return invalid("bump_spread_range.0", spread_min, "a finite number > 0");
        }
        if !(spread_max.is_finite() && spread_max >= spread_min) {
            return invalid(
                "bump_spread_range.1",
                spread_max,
                "a finite number >= bump_spread_range.0",
            );
        }
        Ok(())
    }

    /// Draws a background, in this order: the trend's direction `theta` uniformly in
    /// `[0, 2 pi)`, the bump's centre uniformly in the extent (x, then y), and its spread
    /// uniformly in `bump_spread_range`. All four numbers are drawn whatever the amplitudes,
    /// so that the same RNG state places the trend and the bump the same way when only an
    /// amplitude changes.
    ///
    /// # Errors
    /// As [`SmoothBackgroundConfig::validate`]; nothing is drawn from `rng` then.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<SmoothBackground, Error> {
        self.validate()?;
        let e = &self.extent;
        let direction = rng.random_range(0.0..core::f64::consts::TAU);
        let centre_x = rng.random_range(e.x_min..=e.x_max);
        let centre_y = rng.random_range(e.y_min..=e.y_max);
        let spread = rng.random_range(self.bump_spread_range.0..=self.bump_spread_range.1);
        SmoothBackground::new(
            self.extent,
            self.offset,
            self.trend,
            direction,
            GaussianSource::isotropic(centre_x, centre_y, self.bump, spread),
        )
    }
}

/// A drawn smooth background over an extent; NaN outside it (see [`Field`]).
///
/// Its value is `offset + trend * (((p - c) . u) / D + 1/2) + bump(p)` with `u = (cos
/// direction, sin direction)`, `c` the extent's centre, `D` the extent's length along `u`
/// ([`SmoothBackground::trend_length`]) and `bump` an isotropic [`GaussianSource`]; see
/// [`SmoothBackgroundConfig`].
///
/// ```
/// use pmcts_env::{Extent, Field, GaussianSource, SmoothBackground};
///
/// // A trend of 0.3 rising towards +x, on top of an offset of 0.2, and no bump.
/// let flat_bump = GaussianSource::isotropic(5_000.0, 5_000.0, 0.0, 3_000.0);
/// let background = SmoothBackground::new(Extent::PAPER, 0.2, 0.3, 0.0, flat_bump)?;
/// assert!((background.value(0.0, 1_234.0) - 0.2).abs() < 1e-12);
/// assert!((background.value(10_000.0, 1_234.0) - 0.5).abs() < 1e-12);
/// assert!(background.value(-1.0, 0.0).is_nan());
/// # Ok::<(), pmcts_env::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(
        into = "serde_forms::SmoothBackgroundForm",
        try_from = "serde_forms::SmoothBackgroundForm"
    )
)]
pub struct SmoothBackground {
    extent: Extent,
    offset: f64,
    trend: f64,
    direction: f64,
    trend_length: f64,
    bump: GaussianSource,
}

impl SmoothBackground {
    /// A background from given parameters (e.g. a hand-made test case); `direction` in
    /// radians from +x.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`], or [`ErrorKind::InvalidParameter`] for a non-finite
    /// offset, direction or bump centre, a negative or non-finite trend or bump amplitude, or a
    /// bump spread that is not positive.
    pub fn new(
        extent: Extent,
        offset: f64,
        trend: f64,
        direction: f64,
        bump: GaussianSource,
    ) -> Result<Self, Error> {
        SmoothBackgroundConfig {
            extent,
            offset,
            trend,
            bump: bump.amplitude,
            bump_spread_range: (bump.spread, bump.spread),
        }
        .validate()?;
        for (name, value) in [
            ("direction", direction),
            ("centre_x", bump.centre_x),
            ("centre_y", bump.centre_y),
        ] {
            if !value.is_finite() {
                return Err(ErrorKind::InvalidParameter {
                    name,
                    value,
                    expected: "a finite number",
                }
                .into());
            }
        }
        let (sin, cos) = direction.sin_cos();
        let trend_length = extent.width() * cos.abs() + extent.height() * sin.abs();
        let bump =
            GaussianSource::isotropic(bump.centre_x, bump.centre_y, bump.amplitude, bump.spread);
        Ok(Self {
            extent,
            offset,
            trend,
            direction,
            trend_length,
            bump,
        })
    }

    /// The constant offset.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// The rise of the trend across the extent.
    pub fn trend(&self) -> f64 {
        self.trend
    }

    /// The direction the trend rises along, radians from +x, in `[0, 2 pi)` when drawn.
    pub fn direction(&self) -> f64 {
        self.direction
    }

    /// `D`, the extent's length along the trend's direction: `width |cos direction| + height
    /// |sin direction|`.
    pub fn trend_length(&self) -> f64 {
        self.trend_length
    }

    /// The broad bump (isotropic; amplitude 0 for none).
    pub fn bump(&self) -> GaussianSource {
        self.bump
    }

    /// The background at `(x, y)`, without the extent check of [`Field::value`].
    pub fn value_anywhere(&self, x: f64, y: f64) -> f64 {
        let e = &self.extent;
        let (sin, cos) = self.direction.sin_cos();
        let along = (x - 0.5 * (e.x_min + e.x_max)) * cos + (y - 0.5 * (e.y_min + e.y_max)) * sin;
        self.offset + self.trend * (along / self.trend_length + 0.5) + self.bump.value(x, y)
    }
}

impl Field for SmoothBackground {
    fn value(&self, x: f64, y: f64) -> f64 {
        if self.extent.contains(x, y) {
            self.value_anywhere(x, y)
        } else {
            f64::NAN
        }
    }

    fn extent(&self) -> Extent {
        self.extent
    }
}

/// The stored form (without the derived length) that deserialization validates through
/// [`SmoothBackground::new`].
#[cfg(feature = "serde")]
mod serde_forms {
    use super::{Extent, GaussianSource, SmoothBackground};
    use crate::error::Error;

    #[derive(serde::Serialize, serde::Deserialize)]
    pub(super) struct SmoothBackgroundForm {
        extent: Extent,
        offset: f64,
        trend: f64,
        direction: f64,
        bump: GaussianSource,
    }

    impl From<SmoothBackground> for SmoothBackgroundForm {
        fn from(background: SmoothBackground) -> Self {
            Self {
                extent: background.extent,
                offset: background.offset,
                trend: background.trend,
                direction: background.direction,
                bump: background.bump,
            }
        }
    }

    impl TryFrom<SmoothBackgroundForm> for SmoothBackground {
        type Error = Error;
        fn try_from(form: SmoothBackgroundForm) -> Result<Self, Error> {
            SmoothBackground::new(
                form.extent,
                form.offset,
                form.trend,
                form.direction,
                form.bump,
            )
        }
    }
}
