//! How evenly a mission spread its samples: the paper's qualitative claims ("Information MCTS
//! spreads its samples evenly, UCB MCTS concentrates them at a hotspot") as two numbers.
//!
//! The world's extent is cut into `blocks x blocks` equal rectangles (10 x 10 in the report: 1 km
//! squares in the paper's 10 km world). Coverage is the fraction of rectangles holding at least
//! one sample; the spread entropy is the Shannon entropy of the sample counts per rectangle
//! divided by `ln(blocks^2)`, so 1 means perfectly even and 0 means every sample in one
//! rectangle. Rectangles that are wholly masked cannot be sampled, so on a masked real grid
//! neither number reaches 1.

use pmcts_sim::GridSpec;
use pmcts_sim::record::Sample;

/// Rectangles per side used by the report.
pub const REPORT_BLOCKS: usize = 10;

/// Coverage and spread entropy of a mission's samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleSpread {
    /// Fraction of the rectangles holding at least one sample, in `[0, 1]`.
    pub coverage: f64,
    /// Entropy of the samples over the rectangles divided by its maximum, in `[0, 1]`.
    pub entropy: f64,
}

/// The spread of `samples` over `blocks x blocks` rectangles of `grid`'s extent (NaN for no
/// samples or a degenerate grid). Samples outside the extent count in the nearest rectangle.
#[must_use]
pub fn sample_spread(samples: &[Sample], grid: &GridSpec, blocks: usize) -> SampleSpread {
    let width = grid.x_max - grid.x_min;
    let height = grid.y_max - grid.y_min;
    if samples.is_empty() || blocks == 0 || !(width > 0.0 && height > 0.0) {
        return SampleSpread {
            coverage: f64::NAN,
            entropy: f64::NAN,
        };
    }
    let index = |offset: f64, extent: f64| {
        ((offset / extent * blocks as f64).max(0.0) as usize).min(blocks - 1)
    };
    let mut counts = vec![0_usize; blocks * blocks];
    for sample in samples {
        let column = index(sample.x - grid.x_min, width);
        let row = index(sample.y - grid.y_min, height);
        counts[row * blocks + column] += 1;
    }
    let total = samples.len() as f64;
    let occupied = counts.iter().filter(|count| **count > 0).count();
    let entropy: f64 = counts
        .iter()
        .filter(|count| **count > 0)
        .map(|&count| {
            let share = count as f64 / total;
            -share * share.ln()
        })
        .sum();
    let maximum = ((blocks * blocks) as f64).ln();
    SampleSpread {
        coverage: occupied as f64 / counts.len() as f64,
        entropy: if maximum > 0.0 {
            entropy / maximum
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn grid() -> GridSpec {
        GridSpec {
            rows: 30,
            cols: 30,
            x_min: 0.0,
            x_max: 10.0,
            y_min: 0.0,
            y_max: 10.0,
        }
    }

    fn at(x: f64, y: f64) -> Sample {
        Sample { x, y, value: 0.0 }
    }

    #[test]
    fn one_sample_per_rectangle_is_full_coverage_and_entropy() {
        let samples: Vec<Sample> = (0..4)
            .flat_map(|row| {
                (0..4).map(move |col| at(2.5 * col as f64 + 1.0, 2.5 * row as f64 + 1.0))
            })
            .collect();
        let spread = sample_spread(&samples, &grid(), 4);
        assert_relative_eq!(spread.coverage, 1.0);
        assert_relative_eq!(spread.entropy, 1.0, epsilon = 1e-12);
    }

    #[test]
    fn samples_in_one_rectangle_have_zero_entropy() {
        let samples = vec![at(0.1, 0.1), at(0.2, 0.3), at(0.4, 0.2)];
        let spread = sample_spread(&samples, &grid(), 10);
        assert_relative_eq!(spread.coverage, 0.01);
        assert_relative_eq!(spread.entropy, 0.0);
    }

    #[test]
    fn two_equal_halves_have_entropy_ln2_over_ln_n() {
        // Two rectangles of a 2 x 2 partition, two samples each; edges count in the last one.
        let samples = vec![at(1.0, 1.0), at(2.0, 2.0), at(10.0, 10.0), at(12.0, 9.0)];
        let spread = sample_spread(&samples, &grid(), 2);
        assert_relative_eq!(spread.coverage, 0.5);
        assert_relative_eq!(spread.entropy, 2.0_f64.ln() / 4.0_f64.ln(), epsilon = 1e-12);
        assert!(sample_spread(&[], &grid(), 2).coverage.is_nan());
    }
}
