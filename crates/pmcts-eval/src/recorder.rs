//! A time series of [`Metrics`] against the number of samples taken.

use crate::{EvalError, Metric, Metrics};

/// Metrics recorded against the number of samples, stored column by column.
///
/// Sample counts must not decrease from one record to the next. With the `serde` feature the
/// recorder serializes as one array per column (`n_samples`, `rmse`, `mae`, `hotspot_rmse`,
/// `hotspot_mae`, `hotspot_fraction`, `peak_rmse`, `peak_mae`, `peak_fraction`); deserializing checks that the columns have equal lengths
/// and that the counts do not decrease.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Recorder {
    n_samples: Vec<usize>,
    rmse: Vec<f64>,
    mae: Vec<f64>,
    hotspot_rmse: Vec<f64>,
    hotspot_mae: Vec<f64>,
    hotspot_fraction: Vec<f64>,
    peak_rmse: Vec<f64>,
    peak_mae: Vec<f64>,
    peak_fraction: Vec<f64>,
}

impl Recorder {
    /// An empty recorder.
    pub fn new() -> Recorder {
        Recorder::default()
    }

    /// An empty recorder with room for `capacity` records.
    pub fn with_capacity(capacity: usize) -> Recorder {
        Recorder {
            n_samples: Vec::with_capacity(capacity),
            rmse: Vec::with_capacity(capacity),
            mae: Vec::with_capacity(capacity),
            hotspot_rmse: Vec::with_capacity(capacity),
            hotspot_mae: Vec::with_capacity(capacity),
            hotspot_fraction: Vec::with_capacity(capacity),
            peak_rmse: Vec::with_capacity(capacity),
            peak_mae: Vec::with_capacity(capacity),
            peak_fraction: Vec::with_capacity(capacity),
        }
    }

    /// Appends `metrics` measured after `n_samples` samples. Errors (and records nothing) when
    /// `n_samples` is smaller than the previous record's.
    pub fn record(&mut self, n_samples: usize, metrics: Metrics) -> Result<(), EvalError> {
        if let Some(&previous) = self.n_samples.last()
            && n_samples < previous
        {
            return Err(EvalError::SamplesDecreased {
                previous,
                given: n_samples,
            });
        }
        self.n_samples.push(n_samples);
        self.rmse.push(metrics.rmse);
        self.mae.push(metrics.mae);
        self.hotspot_rmse.push(metrics.hotspot_rmse);
        self.hotspot_mae.push(metrics.hotspot_mae);
        self.hotspot_fraction.push(metrics.hotspot_fraction);
        self.peak_rmse.push(metrics.peak_rmse);
        self.peak_mae.push(metrics.peak_mae);
        self.peak_fraction.push(metrics.peak_fraction);
        Ok(())
    }

    /// Number of records.
    pub fn len(&self) -> usize {
        self.n_samples.len()
    }

    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.n_samples.is_empty()
    }

    /// Removes every record.
    pub fn clear(&mut self) {
        self.n_samples.clear();
        self.rmse.clear();
        self.mae.clear();
        self.hotspot_rmse.clear();
        self.hotspot_mae.clear();
        self.hotspot_fraction.clear();
        self.peak_rmse.clear();
        self.peak_mae.clear();
        self.peak_fraction.clear();
    }

    /// The sample count of every record.
    pub fn n_samples(&self) -> &[usize] {
        &self.n_samples
    }

    /// The column of one metric, aligned with [`n_samples`](Self::n_samples).
    pub fn column(&self, metric: Metric) -> &[f64] {
        match metric {
            Metric::Rmse => &self.rmse,
            Metric::Mae => &self.mae,
            Metric::HotspotRmse => &self.hotspot_rmse,
            Metric::HotspotMae => &self.hotspot_mae,
            Metric::HotspotFraction => &self.hotspot_fraction,
            Metric::PeakRmse => &self.peak_rmse,
            Metric::PeakMae => &self.peak_mae,
            Metric::PeakFraction => &self.peak_fraction,
        }
    }

    /// The RMSE column.
    pub fn rmse(&self) -> &[f64] {
        &self.rmse
    }

    /// The MAE column.
    pub fn mae(&self) -> &[f64] {
        &self.mae
    }

    /// The hotspot RMSE column.
    pub fn hotspot_rmse(&self) -> &[f64] {
        &self.hotspot_rmse
    }

    /// The hotspot MAE column.
    pub fn hotspot_mae(&self) -> &[f64] {
        &self.hotspot_mae
    }

    /// The hotspot fraction column.
    pub fn hotspot_fraction(&self) -> &[f64] {
        &self.hotspot_fraction
    }

    /// Record `index`: its sample count and metrics.
    pub fn get(&self, index: usize) -> Option<(usize, Metrics)> {
        Some((
            *self.n_samples.get(index)?,
            Metrics {
                rmse: self.rmse[index],
                mae: self.mae[index],
                hotspot_rmse: self.hotspot_rmse[index],
                hotspot_mae: self.hotspot_mae[index],
                hotspot_fraction: self.hotspot_fraction[index],
                peak_rmse: self.peak_rmse[index],
                peak_mae: self.peak_mae[index],
                peak_fraction: self.peak_fraction[index],
            },
        ))
    }

    /// The latest record.
    pub fn last(&self) -> Option<(usize, Metrics)> {
        self.get(self.len().checked_sub(1)?)
    }

    /// Every record in order.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = (usize, Metrics)> + '_ {
        (0..self.len()).map(|index| self.get(index).expect("index in range"))
    }

    /// The latest record taken with at most `n_samples` samples (the state of the mission
    /// after `n_samples` samples), or `None` when every record has more.
    pub fn at_samples(&self, n_samples: usize) -> Option<(usize, Metrics)> {
        let after = self.n_samples.partition_point(|&count| count <= n_samples);
        self.get(after.checked_sub(1)?)
    }

    /// Checks the invariants of deserialized columns.
    #[cfg(feature = "serde")]
    fn validated(self) -> Result<Recorder, EvalError> {
        let expected = self.n_samples.len();
        for metric in Metric::ALL {
            let len = self.column(metric).len();
            if len != expected {
                return Err(EvalError::ColumnLength {
                    column: metric.name(),
                    len,
                    expected,
                });
            }
        }
        if let Some(pair) = self.n_samples.windows(2).find(|pair| pair[1] < pair[0]) {
            return Err(EvalError::SamplesDecreased {
                previous: pair[0],
                given: pair[1],
            });
        }
        Ok(self)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Recorder {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Columns {
            n_samples: Vec<usize>,
            rmse: Vec<f64>,
            mae: Vec<f64>,
            hotspot_rmse: Vec<f64>,
            hotspot_mae: Vec<f64>,
            hotspot_fraction: Vec<f64>,
            peak_rmse: Vec<f64>,
            peak_mae: Vec<f64>,
            peak_fraction: Vec<f64>,
        }
        let columns = Columns::deserialize(deserializer)?;
        Recorder {
            n_samples: columns.n_samples,
            rmse: columns.rmse,
            mae: columns.mae,
            hotspot_rmse: columns.hotspot_rmse,
            hotspot_mae: columns.hotspot_mae,
            hotspot_fraction: columns.hotspot_fraction,
            peak_rmse: columns.peak_rmse,
            peak_mae: columns.peak_mae,
            peak_fraction: columns.peak_fraction,
        }
        .validated()
        .map_err(serde::de::Error::custom)
    }
}
