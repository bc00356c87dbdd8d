//! The paper's synthetic world: a sum of Gaussian sources, seeded from a config.
//!
//! A source is isotropic (a round bump, as the paper's synthetic world is usually read) or
//! anisotropic (an elliptical bump with a full 2 x 2 covariance and a random orientation, as the
//! hotspots of the authors' public demo are built).

use rand::Rng;

use crate::error::{Error, ErrorKind};
use crate::field::{Extent, Field};

/// One Gaussian bump: `amplitude * exp(-(p - c)^T S^-1 (p - c) / 2)`.
///
/// The covariance `S` has standard deviations `spread * sqrt(aspect)` along the major axis, at
/// angle `orientation` from +x, and `spread / sqrt(aspect)` across it. So `spread` is the
/// geometric mean of the two (an anisotropic source covers the same area, `det S = spread^4`,
/// as an isotropic one of the same spread), and `aspect = 1` is the isotropic bump
/// `amplitude * exp(-|p - c|^2 / (2 spread^2))`. [`GaussianSource::covariance`] gives `S`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GaussianSource {
    /// Centre x.
    pub centre_x: f64,
    /// Centre y.
    pub centre_y: f64,
    /// Peak value (may be negative for a sink).
    pub amplitude: f64,
    /// Geometric mean of the two standard deviations of the bump, in the extent's units
    /// (metres); positive.
    pub spread: f64,
    /// Ratio of the major to the minor standard deviation, at least 1 (1: isotropic).
    #[cfg_attr(feature = "serde", serde(default = "isotropic_aspect"))]
    pub aspect: f64,
    /// Angle of the major axis from +x, radians (irrelevant when `aspect = 1`).
    #[cfg_attr(feature = "serde", serde(default))]
    pub orientation: f64,
}

#[cfg(feature = "serde")]
fn isotropic_aspect() -> f64 {
    1.0
}

impl GaussianSource {
    /// A round bump of standard deviation `spread`.
    pub fn isotropic(centre_x: f64, centre_y: f64, amplitude: f64, spread: f64) -> Self {
        Self {
            centre_x,
            centre_y,
            amplitude,
            spread,
            aspect: 1.0,
            orientation: 0.0,
        }
    }

    /// The covariance `[[s_xx, s_xy], [s_xy, s_yy]]` of the bump.
    pub fn covariance(&self) -> [[f64; 2]; 2] {
        let major = self.spread * self.spread * self.aspect;
        let minor = self.spread * self.spread / self.aspect;
        let (sin, cos) = self.orientation.sin_cos();
        let xy = (major - minor) * sin * cos;
        [
            [major * cos * cos + minor * sin * sin, xy],
            [xy, major * sin * sin + minor * cos * cos],
        ]
    }

    /// The bump's value at `(x, y)`.
    pub fn value(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.centre_x, y - self.centre_y);
        if self.aspect == 1.0 {
            let squared_distance = dx.powi(2) + dy.powi(2);
            return self.amplitude * (-squared_distance / (2.0 * self.spread * self.spread)).exp();
        }
        let (sin, cos) = self.orientation.sin_cos();
        let along = cos * dx + sin * dy;
        let across = cos * dy - sin * dx;
        let major = self.spread * self.spread * self.aspect;
        let minor = self.spread * self.spread / self.aspect;
        self.amplitude * (-0.5 * (along * along / major + across * across / minor)).exp()
    }
}

/// The shape of the sources a [`GaussianSourcesConfig`] draws.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum SourceShape {
    /// Round bumps (`aspect = 1`).
    #[default]
    Isotropic,
    /// Elliptical bumps: `aspect` drawn uniformly in `aspect_range` and the orientation
    /// uniformly in `[0, pi)`, after the centre, amplitude and spread of the same source.
    Anisotropic {
        /// `(min, max)` of the aspect ratios; finite, `1 <= min <= max`.
        aspect_range: (f64, f64),
    },
}

/// How to draw a synthetic world (paper Sec. V-A: a 10 km x 10 km environment whose hotspots
/// are three Gaussian sources of random placement and parameters).
///
/// The paper gives no numeric ranges; [`GaussianSourcesConfig::default`] uses three sources,
/// amplitudes in `[0.5, 1.0]`, spreads in `[800, 2000]` m and centres at least 1000 m from the
/// border of [`Extent::PAPER`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GaussianSourcesConfig {
    /// Number of sources (at least 1).
    pub n_sources: usize,
    /// The workspace.
    pub extent: Extent,
    /// `(min, max)` of the amplitudes, drawn uniformly; finite, `min <= max`.
    pub amplitude_range: (f64, f64),
    /// `(min, max)` of the spreads, drawn uniformly; finite, `0 < min <= max`.
    pub spread_range: (f64, f64),
    /// Smallest distance of a centre from the border; `0 <= margin` and `2 margin` less than
    /// the extent's width and height.
    pub margin: f64,
    /// Round or elliptical sources.
    pub shape: SourceShape,
}

impl Default for GaussianSourcesConfig {
    fn default() -> Self {
        Self {
            n_sources: 3,
            extent: Extent::PAPER,
            amplitude_range: (0.5, 1.0),
            spread_range: (800.0, 2000.0),
            margin: 1000.0,
            shape: SourceShape::Isotropic,
        }
    }
}

impl GaussianSourcesConfig {
    /// Checks every field against its documented domain.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidParameter`] naming the first bad field, or
    /// [`ErrorKind::InvalidExtent`].
    pub fn validate(&self) -> Result<(), Error> {
        self.extent.validate()?;
        let invalid = |name, value, expected| {
            Err(Error::new(ErrorKind::InvalidParameter {
                name,
                value,
                expected,
            }))
        };
        if self.n_sources == 0 {
            return invalid("n_sources", 0.0, "at least 1");
        }
        let (amplitude_min, amplitude_max) = self.amplitude_range;
        if !amplitude_min.is_finite() {
            return invalid("amplitude_range.0", amplitude_min, "a finite number");
        }
        if !(amplitude_max >= amplitude_min && (amplitude_max - amplitude_min).is_finite()) {
            return invalid(
                "amplitude_range.1",
                amplitude_max,
                "a finite number >= amplitude_range.0 (with a finite difference)",
            );
        }
        let (spread_min, spread_max) = self.spread_range;
        if !(spread_min.is_finite() && spread_min > 0.0) {
            return invalid("spread_range.0", spread_min, "a finite number > 0");
        }
        if !(spread_max >= spread_min && (spread_max - spread_min).is_finite()) {
            return invalid(
                "spread_range.1",
                spread_max,
                "a finite number >= spread_range.0 (with a finite difference)",
            );
        }
        if let SourceShape::Anisotropic {
            aspect_range: (aspect_min, aspect_max),
        } = self.shape
        {
            if !(aspect_min.is_finite() && aspect_min >= 1.0) {
                return invalid("aspect_range.0", aspect_min, "a finite number >= 1");
            }
            if !(aspect_max.is_finite() && aspect_max >= aspect_min) {
                return invalid(
                    "aspect_range.1",
                    aspect_max,
                    "a finite number >= aspect_range.0",
                );
            }
        }
        let shortest_side = self.extent.width().min(self.extent.height());
        if !(self.margin.is_finite() && self.margin >= 0.0 && 2.0 * self.margin < shortest_side) {
            return invalid(
                "margin",
                self.margin,
                "a finite number >= 0 and less than half the extent's shorter side",
            );
        }
        Ok(())
    }

    /// Draws a world: each centre uniformly in the extent shrunk by `margin`, each amplitude and
    /// spread uniformly in its range, then (anisotropic sources only) its aspect and
    /// orientation. The same RNG state gives the same world, and isotropic worlds are drawn from
    /// the same numbers whether or not the library knows anisotropic ones.
    ///
    /// # Errors
    /// As [`GaussianSourcesConfig::validate`]; nothing is drawn from `rng` then.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> Result<GaussianSources, Error> {
        self.validate()?;
        let e = &self.extent;
        let sources = (0..self.n_sources)
            .map(|_| {
                let mut source = GaussianSource::isotropic(
                    rng.random_range(e.x_min + self.margin..=e.x_max - self.margin),
                    rng.random_range(e.y_min + self.margin..=e.y_max - self.margin),
                    rng.random_range(self.amplitude_range.0..=self.amplitude_range.1),
                    rng.random_range(self.spread_range.0..=self.spread_range.1),
                );
                if let SourceShape::Anisotropic { aspect_range } = self.shape {
                    source.aspect = rng.random_range(aspect_range.0..=aspect_range.1);
                    source.orientation = rng.random_range(0.0..core::f64::consts::PI);
                }
                source
            })
            .collect();
        Ok(GaussianSources {
            extent: self.extent,
            sources,
        })
    }
}

/// A sum of Gaussian sources over an extent; NaN outside it (see [`Field`]).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "serde_forms::GaussianSourcesForm")
)]
pub struct GaussianSources {
    extent: Extent,
    sources: Vec<GaussianSource>,
}

impl GaussianSources {
    /// A world from given sources (e.g. a hand-made test case).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`], or [`ErrorKind::InvalidParameter`] for a source with a
    /// non-finite field or a spread that is not positive.
    pub fn new(extent: Extent, sources: Vec<GaussianSource>) -> Result<Self, Error> {
        extent.validate()?;
        for source in &sources {
            for (name, value) in [
                ("centre_x", source.centre_x),
                ("centre_y", source.centre_y),
                ("amplitude", source.amplitude),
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
            if !(source.spread.is_finite() && source.spread > 0.0) {
                return Err(ErrorKind::InvalidParameter {
                    name: "spread",
                    value: source.spread,
                    expected: "a finite number > 0",
                }
                .into());
            }
            if !(source.aspect.is_finite() && source.aspect >= 1.0) {
                return Err(ErrorKind::InvalidParameter {
                    name: "aspect",
                    value: source.aspect,
                    expected: "a finite number >= 1",
                }
                .into());
            }
            if !source.orientation.is_finite() {
                return Err(ErrorKind::InvalidParameter {
                    name: "orientation",
                    value: source.orientation,
                    expected: "a finite number",
                }
                .into());
            }
        }
        Ok(Self { extent, sources })
    }

    /// The sources.
    pub fn sources(&self) -> &[GaussianSource] {
        &self.sources
    }

    fn sum_at(&self, x: f64, y: f64) -> f64 {
        self.sources.iter().map(|s| s.value(x, y)).sum()
    }
}

impl Field for GaussianSources {
    fn value(&self, x: f64, y: f64) -> f64 {
        if self.extent.contains(x, y) {
            self.sum_at(x, y)
        } else {
            f64::NAN
        }
    }

    fn extent(&self) -> Extent {
        self.extent
    }
}

/// A point sensor with additive Gaussian noise of standard deviation `noise_std`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "serde_forms::SensorForm")
)]
pub struct Sensor {
    noise_std: f64,
}

impl Sensor {
    /// A sensor; `noise_std = 0` gives exact readings.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidParameter`] unless `noise_std` is finite and `>= 0`.
    pub fn new(noise_std: f64) -> Result<Self, Error> {
        if noise_std.is_finite() && noise_std >= 0.0 {
            Ok(Self { noise_std })
        } else {
            Err(ErrorKind::InvalidParameter {
                name: "noise_std",
                value: noise_std,
                expected: "a finite number >= 0",
            }
            .into())
        }
    }

    /// The noise standard deviation.
    pub fn noise_std(&self) -> f64 {
        self.noise_std
    }

    /// A reading `field.value(x, y) + noise`, noise drawn from `N(0, noise_std^2)`. Where the
    /// field is not observable the reading is NaN; noise is drawn either way, so the RNG stream
    /// does not depend on the mask.
    pub fn measure<F: Field + ?Sized, R: Rng + ?Sized>(
        &self,
        field: &F,
        x: f64,
        y: f64,
        rng: &mut R,
    ) -> f64 {
        let noise: f64 = rng.sample(rand_distr::StandardNormal);
        field.value(x, y) + self.noise_std * noise
    }

    /// Readings at many points (`xy` interleaved as in [`Field::values`]) into `out`.
    ///
    /// # Panics
    /// If `xy.len() != 2 * out.len()`.
    pub fn measure_many<F: Field + ?Sized, R: Rng + ?Sized>(
        &self,
        field: &F,
        xy: &[f64],
        rng: &mut R,
        out: &mut [f64],
    ) {
        field.values(xy, out);
        for value in out.iter_mut() {
            let noise: f64 = rng.sample(rand_distr::StandardNormal);
            *value += self.noise_std * noise;
        }
    }
}

/// Unchecked forms that deserialization validates through the constructors.
#[cfg(feature = "serde")]
mod serde_forms {
    use super::{Extent, GaussianSource, GaussianSources, Sensor};
    use crate::error::Error;

    #[derive(serde::Deserialize)]
    pub(super) struct GaussianSourcesForm {
        extent: Extent,
        sources: Vec<GaussianSource>,
    }

    impl TryFrom<GaussianSourcesForm> for GaussianSources {
        type Error = Error;
        fn try_from(form: GaussianSourcesForm) -> Result<Self, Error> {
            GaussianSources::new(form.extent, form.sources)
        }
    }

    #[derive(serde::Deserialize)]
    pub(super) struct SensorForm {
        noise_std: f64,
    }

    impl TryFrom<SensorForm> for Sensor {
        type Error = Error;
        fn try_from(form: SensorForm) -> Result<Self, Error> {
            Sensor::new(form.noise_std)
        }
    }
}
