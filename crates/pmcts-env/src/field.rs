//! The `Field` trait (a scalar field over a rectangle) and its `Extent`.

use crate::error::{Error, ErrorKind};

/// An axis-aligned rectangle `[x_min, x_max] x [y_min, y_max]` in world coordinates (metres for
/// the synthetic world, degrees for a geographic grid).
///
/// The fields are public for convenience; every function that takes an extent checks it with
/// [`Extent::validate`] (finite bounds, `min < max`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Extent {
    /// Lower x bound (west).
    pub x_min: f64,
    /// Upper x bound (east).
    pub x_max: f64,
    /// Lower y bound (south).
    pub y_min: f64,
    /// Upper y bound (north).
    pub y_max: f64,
}

impl Extent {
    /// The paper's workspace: 10 km x 10 km in metres, `[0, 10000] x [0, 10000]`.
    pub const PAPER: Extent = Extent {
        x_min: 0.0,
        x_max: 10_000.0,
        y_min: 0.0,
        y_max: 10_000.0,
    };

    /// A checked extent.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`] when a bound is not finite or a span is empty or negative.
    pub fn new(x_min: f64, x_max: f64, y_min: f64, y_max: f64) -> Result<Self, Error> {
        let extent = Self {
            x_min,
            x_max,
            y_min,
            y_max,
        };
        extent.validate()?;
        Ok(extent)
    }

    /// Checks that every bound is finite, `x_min < x_max` and `y_min < y_max`, and that the
    /// spans themselves are finite.
    ///
    /// # Errors
    /// [`ErrorKind::InvalidExtent`] carrying the four bounds.
    pub fn validate(&self) -> Result<(), Error> {
        let finite = [self.x_min, self.x_max, self.y_min, self.y_max]
            .iter()
            .all(|v| v.is_finite());
        let ordered = self.x_min < self.x_max && self.y_min < self.y_max;
        if finite && ordered && self.width().is_finite() && self.height().is_finite() {
            Ok(())
        } else {
            Err(Error::new(ErrorKind::InvalidExtent {
                x_min: self.x_min,
                x_max: self.x_max,
                y_min: self.y_min,
                y_max: self.y_max,
            }))
        }
    }

    /// `x_max - x_min`.
    pub fn width(&self) -> f64 {
        self.x_max - self.x_min
    }

    /// `y_max - y_min`.
    pub fn height(&self) -> f64 {
        self.y_max - self.y_min
    }

    /// Whether `(x, y)` lies in the closed rectangle (false for NaN coordinates).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x_min && x <= self.x_max && y >= self.y_min && y <= self.y_max
    }
}

/// A scalar field over a rectangular extent.
///
/// **Masked points are NaN.** [`Field::value`] returns `f64::NAN` where the field cannot be
/// observed: a masked cell of a grid (land in an ocean product, a fill value) or any point
/// outside [`Field::extent`]. A finite value means the point is observable, so
/// [`Field::is_observable`] defaults to `value(x, y).is_finite()`. NaN was chosen over `Option`
/// so that batch queries fill a plain `&mut [f64]` and so that the metrics downstream, which
/// skip NaN cells, need no conversion.
///
/// The trait is object safe: a simulator can hold a `Box<dyn Field>`.
pub trait Field {
    /// The value at `(x, y)`, or NaN where the field is not observable.
    fn value(&self, x: f64, y: f64) -> f64;

    /// Values at many points: `xy` holds `x0, y0, x1, y1, ...` and `out[i]` receives the value
    /// at `(xy[2 i], xy[2 i + 1])`.
    ///
    /// # Panics
    /// If `xy.len() != 2 * out.len()` (a programming error, like a slice copy of the wrong size).
    fn values(&self, xy: &[f64], out: &mut [f64]) {
        assert_eq!(
            xy.len(),
            2 * out.len(),
            "Field::values: xy must hold two coordinates per output value"
        );
        for (point, value) in xy.chunks_exact(2).zip(out.iter_mut()) {
            *value = self.value(point[0], point[1]);
        }
    }

    /// The rectangle the field is defined over.
    fn extent(&self) -> Extent;

    /// Whether a sensor at `(x, y)` gets a reading (inside the extent and not masked).
    fn is_observable(&self, x: f64, y: f64) -> bool {
        self.value(x, y).is_finite()
    }
}

impl<F: Field + ?Sized> Field for &F {
    fn value(&self, x: f64, y: f64) -> f64 {
        (**self).value(x, y)
    }

    fn values(&self, xy: &[f64], out: &mut [f64]) {
        (**self).values(xy, out);
    }

    fn extent(&self) -> Extent {
        (**self).extent()
    }

    fn is_observable(&self, x: f64, y: f64) -> bool {
        (**self).is_observable(x, y)
    }
}

impl<F: Field + ?Sized> Field for Box<F> {
    fn value(&self, x: f64, y: f64) -> f64 {
        (**self).value(x, y)
    }

    fn values(&self, xy: &[f64], out: &mut [f64]) {
        (**self).values(xy, out);
    }

    fn extent(&self) -> Extent {
        (**self).extent()
    }

    fn is_observable(&self, x: f64, y: f64) -> bool {
        (**self).is_observable(x, y)
    }
}
