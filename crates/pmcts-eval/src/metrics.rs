//! Error metrics against a ground-truth grid: RMSE, MAE, hotspot mask, hotspot RMSE / MAE and
//! the fraction of samples in hotspots.

use core::fmt;

use crate::EvalError;

/// The median of the finite values of `values` (the mean of the middle two for an even count),
/// or `None` when no value is finite.
pub fn finite_median(values: &[f64]) -> Option<f64> {
    let mut finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let n = finite.len();
    if n == 0 {
        return None;
    }
    let (lower, upper_middle, _) = finite.select_nth_unstable_by(n / 2, f64::total_cmp);
    let upper_middle = *upper_middle;
    if n % 2 == 1 {
        return Some(upper_middle);
    }
    let lower_middle = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some(0.5 * (lower_middle + upper_middle))
}

/// `true` where `truth` is strictly above the median of its finite values.
///
/// Masked cells (NaN or infinite) are never hotspots; ties at the median are not hotspots.
/// All `false` when no value is finite.
///
/// ```
/// // Median of 1, 2, 3, 4 (the NaN is masked) is 2.5.
/// let mask = pmcts_eval::hotspot_mask(&[1.0, f64::NAN, 4.0, 2.0, 3.0]);
/// assert_eq!(mask, [false, false, true, false, true]);
/// ```
pub fn hotspot_mask(truth: &[f64]) -> Vec<bool> {
    match finite_median(truth) {
        Some(median) => truth
            .iter()
            .map(|&value| value.is_finite() && value > median)
            .collect(),
        None => vec![false; truth.len()],
    }
}

/// `true` where `truth` is strictly above the midpoint of the range of its finite values,
/// `(min + max) / 2`: the "peaks" of a field, by amplitude rather than by rank.
///
/// Masked cells (NaN or infinite) are never peaks; a constant field has none.
pub fn peak_mask(truth: &[f64]) -> Vec<bool> {
    let (low, high) = truth
        .iter()
        .filter(|value| value.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(low, high), &value| {
            (low.min(value), high.max(value))
        });
    let midpoint = 0.5 * (low + high);
    truth
        .iter()
        .map(|&value| value.is_finite() && value > midpoint)
        .collect()
}

/// Sums of squared and absolute errors over the finite-truth cells where `include` holds.
#[derive(Clone, Copy, Debug, Default)]
struct ErrorSums {
    squared: f64,
    absolute: f64,
    count: usize,
}

impl ErrorSums {
    fn add(&mut self, error: f64) {
        self.squared += error * error;
        self.absolute += error.abs();
        self.count += 1;
    }

    fn rmse(&self) -> f64 {
        (self.squared / self.count as f64).sqrt()
    }

    fn mae(&self) -> f64 {
        self.absolute / self.count as f64
    }
}

fn check_lengths(truth: &[f64], estimate: &[f64]) -> Result<(), EvalError> {
    if truth.len() == estimate.len() {
        Ok(())
    } else {
        Err(EvalError::LengthMismatch {
            truth: truth.len(),
            estimate: estimate.len(),
        })
    }
}

/// Error sums over the cells with finite truth and `include(cell)`.
fn error_sums(
    truth: &[f64],
    estimate: &[f64],
    mut include: impl FnMut(usize) -> bool,
) -> Result<ErrorSums, EvalError> {
    check_lengths(truth, estimate)?;
    let mut sums = ErrorSums::default();
    for (index, (&t, &e)) in truth.iter().zip(estimate).enumerate() {
        if !t.is_finite() || !include(index) {
            continue;
        }
        if !e.is_finite() {
            return Err(EvalError::NonFiniteEstimate { index, value: e });
        }
        sums.add(e - t);
    }
    Ok(sums)
}

fn all_cells(truth: &[f64], estimate: &[f64]) -> Result<ErrorSums, EvalError> {
    let sums = error_sums(truth, estimate, |_| true)?;
    if sums.count == 0 {
        return Err(EvalError::NoValidCells {
            n_cells: truth.len(),
        });
    }
    Ok(sums)
}

fn hotspot_cells(truth: &[f64], estimate: &[f64]) -> Result<ErrorSums, EvalError> {
    check_lengths(truth, estimate)?;
    let median = finite_median(truth).ok_or(EvalError::NoValidCells {
        n_cells: truth.len(),
    })?;
    let sums = error_sums(truth, estimate, |index| truth[index] > median)?;
    if sums.count == 0 {
        let n_valid = truth.iter().filter(|v| v.is_finite()).count();
        return Err(EvalError::NoHotspots { median, n_valid });
    }
    Ok(sums)
}

/// Root-mean-square error of `estimate` against `truth` over the unmasked cells, or an error:
/// different lengths, no finite truth cell, or a non-finite estimate at an unmasked cell.
pub fn try_rmse(truth: &[f64], estimate: &[f64]) -> Result<f64, EvalError> {
    Ok(all_cells(truth, estimate)?.rmse())
}

/// Mean absolute error over the unmasked cells; errors as [`try_rmse`].
pub fn try_mae(truth: &[f64], estimate: &[f64]) -> Result<f64, EvalError> {
    Ok(all_cells(truth, estimate)?.mae())
}

/// RMSE over the hotspot cells ([`hotspot_mask`] of `truth`); errors as [`try_rmse`], plus
/// [`EvalError::NoHotspots`] when no cell is above the median.
pub fn try_hotspot_rmse(truth: &[f64], estimate: &[f64]) -> Result<f64, EvalError> {
    Ok(hotspot_cells(truth, estimate)?.rmse())
}

/// MAE over the hotspot cells; errors as [`try_hotspot_rmse`].
pub fn try_hotspot_mae(truth: &[f64], estimate: &[f64]) -> Result<f64, EvalError> {
    Ok(hotspot_cells(truth, estimate)?.mae())
}

/// Root-mean-square error of `estimate` against `truth`, over the cells where `truth` is finite
/// (NaN marks a masked cell; the estimate there is ignored).
///
/// Returns NaN when the lengths differ, no truth cell is finite, or the estimate is NaN or
/// infinite at an unmasked cell; [`try_rmse`] reports which.
///
/// ```
/// let truth = [1.0, 2.0, f64::NAN, 4.0];
/// let estimate = [2.0, 2.0, 99.0, 2.0];
/// assert!((pmcts_eval::rmse(&truth, &estimate) - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
/// assert!(pmcts_eval::rmse(&truth, &estimate[..3]).is_nan());
/// ```
pub fn rmse(truth: &[f64], estimate: &[f64]) -> f64 {
    try_rmse(truth, estimate).unwrap_or(f64::NAN)
}

/// Mean absolute error over the unmasked cells; NaN in the same cases as [`rmse`].
pub fn mae(truth: &[f64], estimate: &[f64]) -> f64 {
    try_mae(truth, estimate).unwrap_or(f64::NAN)
}

/// RMSE over the hotspot cells; NaN in the same cases as [`rmse`] and when there is no hotspot.
pub fn hotspot_rmse(truth: &[f64], estimate: &[f64]) -> f64 {
    try_hotspot_rmse(truth, estimate).unwrap_or(f64::NAN)
}

/// MAE over the hotspot cells; NaN in the same cases as [`hotspot_rmse`].
pub fn hotspot_mae(truth: &[f64], estimate: &[f64]) -> f64 {
    try_hotspot_mae(truth, estimate).unwrap_or(f64::NAN)
}

/// Fraction of samples whose grid cell (an index into `mask`) is a hotspot, or an error when
/// there are no samples or a cell index is out of range. A sample in a masked cell counts as
/// not in a hotspot.
pub fn try_hotspot_fraction(mask: &[bool], sample_cells: &[usize]) -> Result<f64, EvalError> {
    if sample_cells.is_empty() {
        return Err(EvalError::NoSamples);
    }
    let mut in_hotspots = 0usize;
    for (sample, &cell) in sample_cells.iter().enumerate() {
        match mask.get(cell) {
            Some(true) => in_hotspots += 1,
            Some(false) => {}
            None => {
                return Err(EvalError::SampleCellOutOfRange {
                    sample,
                    cell,
                    n_cells: mask.len(),
                });
            }
        }
    }
    Ok(in_hotspots as f64 / sample_cells.len() as f64)
}

/// Fraction of samples whose grid cell is a hotspot; NaN when there are no samples or a cell
/// index is out of range ([`try_hotspot_fraction`] reports which).
pub fn hotspot_fraction(mask: &[bool], sample_cells: &[usize]) -> f64 {
    try_hotspot_fraction(mask, sample_cells).unwrap_or(f64::NAN)
}

/// Fraction of `samples` for which `in_hotspot` holds (for samples given as positions, with a
/// lookup into a field); [`EvalError::NoSamples`] when there are none.
///
/// ```
/// let positions = [(0.5, 0.5), (2.5, 0.5), (2.5, 2.5), (0.5, 2.5)];
/// let fraction = pmcts_eval::try_hotspot_fraction_by(positions, |(x, _y)| x > 2.0).unwrap();
/// assert_eq!(fraction, 0.5);
/// ```
pub fn try_hotspot_fraction_by<I, F>(samples: I, mut in_hotspot: F) -> Result<f64, EvalError>
where
    I: IntoIterator,
    F: FnMut(I::Item) -> bool,
{
    let (mut n_samples, mut in_hotspots) = (0usize, 0usize);
    for sample in samples {
        n_samples += 1;
        if in_hotspot(sample) {
            in_hotspots += 1;
        }
    }
    if n_samples == 0 {
        return Err(EvalError::NoSamples);
    }
    Ok(in_hotspots as f64 / n_samples as f64)
}

/// One metric of [`Metrics`], named as in the experiment summary's CSV header.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Metric {
    /// Root-mean-square error over the unmasked cells.
    Rmse,
    /// Mean absolute error over the unmasked cells.
    Mae,
    /// RMSE over the hotspot cells.
    HotspotRmse,
    /// MAE over the hotspot cells.
    HotspotMae,
    /// Fraction of the samples taken in hotspot cells.
    HotspotFraction,
    /// RMSE over the peak cells (ground truth above the midpoint of its range, see
    /// [`peak_mask`]).
    PeakRmse,
    /// MAE over the peak cells.
    PeakMae,
    /// Fraction of the samples taken in peak cells.
    PeakFraction,
}

impl Metric {
    /// The eight metrics, in the order of the summary columns.
    pub const ALL: [Metric; 8] = [
        Metric::Rmse,
        Metric::Mae,
        Metric::HotspotRmse,
        Metric::HotspotMae,
        Metric::HotspotFraction,
        Metric::PeakRmse,
        Metric::PeakMae,
        Metric::PeakFraction,
    ];

    /// The four error metrics of the paper (lower is better): global and median-rule hotspot.
    pub const ERRORS: [Metric; 4] = [
        Metric::Rmse,
        Metric::Mae,
        Metric::HotspotRmse,
        Metric::HotspotMae,
    ];

    /// A human-readable name for figure titles and report tables.
    pub const fn title(self) -> &'static str {
        match self {
            Metric::Rmse => "RMSE",
            Metric::Mae => "MAE",
            Metric::HotspotRmse => "hotspot RMSE",
            Metric::HotspotMae => "hotspot MAE",
            Metric::HotspotFraction => "hotspot-sample fraction",
            Metric::PeakRmse => "peak RMSE",
            Metric::PeakMae => "peak MAE",
            Metric::PeakFraction => "peak-sample fraction",
        }
    }

    /// Whether a larger value is better (only the two sample fractions).
    pub const fn higher_is_better(self) -> bool {
        matches!(self, Metric::HotspotFraction | Metric::PeakFraction)
    }

    /// Column name: `rmse`, `mae`, `hotspot_rmse`, `hotspot_mae`, `hotspot_fraction`,
    /// `peak_rmse`, `peak_mae` or `peak_fraction`.
    pub const fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::Mae => "mae",
            Metric::HotspotRmse => "hotspot_rmse",
            Metric::HotspotMae => "hotspot_mae",
            Metric::HotspotFraction => "hotspot_fraction",
            Metric::PeakRmse => "peak_rmse",
            Metric::PeakMae => "peak_mae",
            Metric::PeakFraction => "peak_fraction",
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The metrics of a map after a decision: the paper's five (global errors, and errors and
/// sample share in the hotspot cells, above the median) and the same three on the peak cells
/// (above the midpoint of the field's range).
///
/// Two hotspot rules, because the median rule always marks half of the cells: on a field of a
/// few compact sources over a flat background the "hotspots" are then mostly background, and
/// only the peak rule picks out the sources themselves.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Metrics {
    /// Root-mean-square error over the unmasked cells.
    pub rmse: f64,
    /// Mean absolute error over the unmasked cells.
    pub mae: f64,
    /// RMSE over the hotspot cells.
    pub hotspot_rmse: f64,
    /// MAE over the hotspot cells.
    pub hotspot_mae: f64,
    /// Fraction of the samples taken in hotspot cells, in `[0, 1]`.
    pub hotspot_fraction: f64,
    /// RMSE over the peak cells.
    pub peak_rmse: f64,
    /// MAE over the peak cells.
    pub peak_mae: f64,
    /// Fraction of the samples taken in peak cells, in `[0, 1]`.
    pub peak_fraction: f64,
}

impl Metrics {
    /// The value of one metric.
    pub fn get(&self, metric: Metric) -> f64 {
        match metric {
            Metric::Rmse => self.rmse,
            Metric::Mae => self.mae,
            Metric::HotspotRmse => self.hotspot_rmse,
            Metric::HotspotMae => self.hotspot_mae,
            Metric::HotspotFraction => self.hotspot_fraction,
            Metric::PeakRmse => self.peak_rmse,
            Metric::PeakMae => self.peak_mae,
            Metric::PeakFraction => self.peak_fraction,
        }
    }

    /// Every metric NaN (a decision without a map to score).
    pub const NAN: Metrics = Metrics {
        rmse: f64::NAN,
        mae: f64::NAN,
        hotspot_rmse: f64::NAN,
        hotspot_mae: f64::NAN,
        hotspot_fraction: f64::NAN,
        peak_rmse: f64::NAN,
        peak_mae: f64::NAN,
        peak_fraction: f64::NAN,
    };
}

/// A ground-truth grid with its median and hotspot mask computed once, for scoring many
/// estimates of the same field (one per decision of a mission).
///
/// Cells are in any fixed order (row-major for a grid); a NaN or infinite value marks a masked
/// cell that every metric leaves out.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    values: Vec<f64>,
    hotspot: Vec<bool>,
    peak: Vec<bool>,
    median: f64,
    n_valid: usize,
    n_hotspots: usize,
}

impl GroundTruth {
    /// Scores against `truth`. Errors when no cell is finite or no cell is above the median
    /// (then the hotspot metrics are undefined).
    pub fn new(truth: &[f64]) -> Result<GroundTruth, EvalError> {
        let median = finite_median(truth).ok_or(EvalError::NoValidCells {
            n_cells: truth.len(),
        })?;
        let hotspot = hotspot_mask(truth);
        let n_valid = truth.iter().filter(|v| v.is_finite()).count();
        let n_hotspots = hotspot.iter().filter(|&&is_hotspot| is_hotspot).count();
        if n_hotspots == 0 {
            return Err(EvalError::NoHotspots { median, n_valid });
        }
        // Some cell is above the median, so the largest value is above the smallest and the
        // peak mask holds at least that cell.
        let peak = peak_mask(truth);
        Ok(GroundTruth {
            values: truth.to_vec(),
            hotspot,
            peak,
            median,
            n_valid,
            n_hotspots,
        })
    }

    /// The ground-truth values as given.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Number of cells, masked ones included.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no cells (never true for a constructed ground truth).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The median of the finite values: the hotspot threshold.
    pub fn median(&self) -> f64 {
        self.median
    }

    /// Number of unmasked cells.
    pub fn n_valid(&self) -> usize {
        self.n_valid
    }

    /// Number of hotspot cells.
    pub fn n_hotspots(&self) -> usize {
        self.n_hotspots
    }

    /// The hotspot mask, as [`hotspot_mask`] computes it.
    pub fn hotspot_mask(&self) -> &[bool] {
        &self.hotspot
    }

    /// The peak mask, as [`peak_mask`] computes it.
    pub fn peak_mask(&self) -> &[bool] {
        &self.peak
    }

    /// Whether `cell` is a hotspot (`false` for an index out of range).
    pub fn is_hotspot(&self, cell: usize) -> bool {
        self.hotspot.get(cell).copied().unwrap_or(false)
    }

    /// The metrics of `estimate` (same cell order as the truth), with the samples given by
    /// their cell indices. Errors as [`try_rmse`] and [`try_hotspot_fraction`].
    pub fn metrics(&self, estimate: &[f64], sample_cells: &[usize]) -> Result<Metrics, EvalError> {
        let fraction = try_hotspot_fraction(&self.hotspot, sample_cells)?;
        let peak_fraction = try_hotspot_fraction(&self.peak, sample_cells)?;
        self.metrics_with_fractions(estimate, fraction, peak_fraction)
    }

    /// The metrics of `estimate`, with the hotspot and peak fractions of the samples counted
    /// by `tally` (`O(cells)`, nothing per sample): the same numbers as
    /// [`GroundTruth::metrics`] over the same samples' cells. Errors as [`GroundTruth::metrics`]
    /// ([`EvalError::NoSamples`] for an empty tally).
    pub fn metrics_from_tally(
        &self,
        estimate: &[f64],
        tally: &SampleTally,
    ) -> Result<Metrics, EvalError> {
        if tally.samples == 0 {
            return Err(EvalError::NoSamples);
        }
        let n = tally.samples as f64;
        self.metrics_with_fractions(estimate, tally.hotspot as f64 / n, tally.peak as f64 / n)
    }

    /// The metrics of `estimate`, with the hotspot and peak fractions the caller computed
    /// (for example with [`try_hotspot_fraction_by`]). Errors as [`try_rmse`], and when a
    /// fraction is not in `[0, 1]`.
    pub fn metrics_with_fractions(
        &self,
        estimate: &[f64],
        hotspot_fraction: f64,
        peak_fraction: f64,
    ) -> Result<Metrics, EvalError> {
        for value in [hotspot_fraction, peak_fraction] {
            if !(0.0..=1.0).contains(&value) {
                return Err(EvalError::FractionOutOfRange { value });
            }
        }
        check_lengths(&self.values, estimate)?;
        let mut all = ErrorSums::default();
        let mut hot = ErrorSums::default();
        let mut peak = ErrorSums::default();
        for (index, (((&t, &e), &is_hotspot), &is_peak)) in self
            .values
            .iter()
            .zip(estimate)
            .zip(&self.hotspot)
            .zip(&self.peak)
            .enumerate()
        {
            if !t.is_finite() {
                continue;
            }
            if !e.is_finite() {
                return Err(EvalError::NonFiniteEstimate { index, value: e });
            }
            all.add(e - t);
            if is_hotspot {
                hot.add(e - t);
            }
            if is_peak {
                peak.add(e - t);
            }
        }
        Ok(Metrics {
            rmse: all.rmse(),
            mae: all.mae(),
            hotspot_rmse: hot.rmse(),
            hotspot_mae: hot.mae(),
            hotspot_fraction,
            peak_rmse: peak.rmse(),
            peak_mae: peak.mae(),
            peak_fraction,
        })
    }
}

/// Running counts of the samples in hotspot and in peak cells of a [`GroundTruth`], so that
/// the fractions at a metric point cost `O(samples since the last one)`, not `O(all samples)`
/// ([`GroundTruth::metrics_from_tally`]).
///
/// ```
/// use pmcts_eval::{GroundTruth, SampleTally};
/// let truth = GroundTruth::new(&[0.0, 1.0, 2.0, 3.0]).unwrap();
/// let mut tally = SampleTally::default();
/// for cell in [3, 0, 2] {
///     tally.add(&truth, cell).unwrap();
/// }
/// let estimate = [0.0, 1.0, 2.0, 3.0];
/// assert_eq!(truth.metrics_from_tally(&estimate, &tally).unwrap(),
///            truth.metrics(&estimate, &[3, 0, 2]).unwrap());
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SampleTally {
    samples: usize,
    hotspot: usize,
    peak: usize,
}

impl SampleTally {
    /// Counts one more sample, in cell `cell` of `truth`.
    ///
    /// # Errors
    /// [`EvalError::SampleCellOutOfRange`] for a cell outside the grid (nothing is counted).
    pub fn add(&mut self, truth: &GroundTruth, cell: usize) -> Result<(), EvalError> {
        if cell >= truth.len() {
            return Err(EvalError::SampleCellOutOfRange {
                sample: self.samples,
                cell,
                n_cells: truth.len(),
            });
        }
        self.samples += 1;
        self.hotspot += usize::from(truth.hotspot[cell]);
        self.peak += usize::from(truth.peak[cell]);
        Ok(())
    }

    /// Samples counted.
    pub fn samples(&self) -> usize {
        self.samples
    }
}
