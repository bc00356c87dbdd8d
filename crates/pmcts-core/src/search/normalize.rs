//! The range of the returns a search has seen, per objective, and the two rules it drives (see
//! the `search` module docs): min-max normalisation of mean returns and the replacement of
//! non-finite returns by the worst one seen.

use crate::search::config::{ConfigError, Normalization};
use alloc::vec;
use alloc::vec::Vec;

/// The smallest and largest return seen per objective, with the floor of the range.
#[derive(Clone, Debug)]
pub(crate) struct ReturnRange {
    min: Vec<f64>,
    max: Vec<f64>,
    /// The smallest range of each objective that min-max normalisation divides by.
    floor: Vec<f64>,
    /// Whether any return has been recorded since the range was last forgotten.
    has_returns: bool,
}

impl ReturnRange {
    /// No returns seen yet and a floor of 0, for `n_objectives` objectives.
    pub(crate) fn new(n_objectives: usize) -> Self {
        Self {
            min: vec![0.0; n_objectives],
            max: vec![0.0; n_objectives],
            floor: vec![0.0; n_objectives],
            has_returns: false,
        }
    }

    /// Forgets the returns seen (the floor stays).
    pub(crate) fn forget(&mut self) {
        self.has_returns = false;
    }

    /// The range floor of each objective.
    pub(crate) fn floor(&self) -> &[f64] {
        &self.floor
    }

    /// Sets the range floor: one finite, non-negative value per objective, or
    /// [`ConfigError::RangeFloor`] leaving the floor as it was.
    pub(crate) fn set_floor(&mut self, floor: &[f64]) -> Result<(), ConfigError> {
        if floor.len() != self.floor.len() || floor.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
            return Err(ConfigError::RangeFloor {
                len: floor.len(),
                n_objectives: self.floor.len(),
            });
        }
        self.floor.copy_from_slice(floor);
        Ok(())
    }

    /// Writes the normalisation `(mean - offset) * scale` of each objective into `offset` and
    /// `scale`: by the range seen for [`Normalization::MinMax`] once there are returns, else
    /// the identity.
    #[inline]
    pub(crate) fn normalization_into(
        &self,
        normalization: Normalization,
        offset: &mut [f64],
        scale: &mut [f64],
    ) {
        match normalization {
            Normalization::MinMax if self.has_returns => {
                for objective in 0..self.min.len() {
                    let range =
                        (self.max[objective] - self.min[objective]).max(self.floor[objective]);
                    offset[objective] = self.min[objective];
                    scale[objective] = if range > 0.0 { 1.0 / range } else { 0.0 };
                }
            }
            _ => {
                offset.fill(0.0);
                scale.fill(1.0);
            }
        }
    }

    /// Replaces the non-finite components of `value` by the smallest return seen for their
    /// objective (0 before any); false if there were any.
    #[inline]
    pub(crate) fn sanitize(&self, value: &mut [f64]) -> bool {
        let mut finite = true;
        for (objective, component) in value.iter_mut().enumerate() {
            if !component.is_finite() {
                finite = false;
                *component = if self.has_returns {
                    self.min[objective]
                } else {
                    0.0
                };
            }
        }
        finite
    }

    /// Widens the range to include the (finite) return `value`.
    #[inline]
    pub(crate) fn record(&mut self, value: &[f64]) {
        if self.has_returns {
            for ((min, max), &v) in self.min.iter_mut().zip(&mut self.max).zip(value) {
                *min = min.min(v);
                *max = max.max(v);
            }
        } else {
            self.min.copy_from_slice(value);
            self.max.copy_from_slice(value);
            self.has_returns = true;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_scales_by_the_range_seen_and_its_floor() {
        let mut range = ReturnRange::new(2);
        let (mut offset, mut scale) = ([9.0; 2], [9.0; 2]);
        range.normalization_into(Normalization::MinMax, &mut offset, &mut scale);
        assert_eq!(
            (offset, scale),
            ([0.0; 2], [1.0; 2]),
            "no returns yet: raw means"
        );
        range.record(&[0.0, 1.0]);
        range.record(&[4.0, 1.0]);
        range.set_floor(&[0.0, 0.5]).unwrap();
        range.normalization_into(Normalization::MinMax, &mut offset, &mut scale);
        assert_eq!((offset, scale), ([0.0, 1.0], [0.25, 2.0]));
        range.normalization_into(Normalization::None, &mut offset, &mut scale);
        assert_eq!((offset, scale), ([0.0; 2], [1.0; 2]));
        assert_eq!(
            range.set_floor(&[1.0]),
            Err(ConfigError::RangeFloor {
                len: 1,
                n_objectives: 2
            })
        );
        assert_eq!(range.floor(), [0.0, 0.5]);
    }

    #[test]
    fn non_finite_components_become_the_worst_return_seen() {
        let mut range = ReturnRange::new(2);
        let mut value = [f64::NAN, 1.0];
        assert!(!range.sanitize(&mut value));
        assert_eq!(value, [0.0, 1.0], "nothing seen yet: 0");
        range.record(&[-3.0, 2.0]);
        let mut value = [2.0, f64::NEG_INFINITY];
        assert!(!range.sanitize(&mut value));
        assert_eq!(value, [2.0, 2.0]);
        let mut value = [1.5, 2.5];
        assert!(range.sanitize(&mut value));
        assert_eq!(value, [1.5, 2.5]);
        range.forget();
        let mut value = [f64::NAN, 0.5];
        range.sanitize(&mut value);
        assert_eq!(value, [0.0, 0.5], "forgotten: 0 again");
    }
}
