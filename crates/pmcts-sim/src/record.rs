//! What a mission produces: the data shared by the mission loop and the experiment runner.
//!
//! The mission loop fills these types; the experiment runner writes them to disk (per-trial JSON,
//! CSV tables), merges shards, and draws figures and reports from them. Nothing here depends on
//! wall-clock time, so the same seed gives byte-identical serialised records.

use serde::{Deserialize, Serialize};

use crate::world::GridSpec;

/// The metrics recorded after one planning decision (and the execution of its primitive).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionRecord {
    /// Index of the decision within the mission, from 0.
    pub decision: usize,
    /// Total number of samples the robot has taken so far.
    pub samples: usize,
    /// Root mean square error of the GP mean against the ground truth on the estimation grid.
    pub rmse: f64,
    /// Mean absolute error on the estimation grid.
    pub mae: f64,
    /// RMSE restricted to the hotspot cells (ground truth above its median).
    pub hotspot_rmse: f64,
    /// MAE restricted to the hotspot cells.
    pub hotspot_mae: f64,
    /// Fraction of all samples so far that lie in hotspot cells.
    pub hotspot_fraction: f64,
    /// RMSE restricted to the peak cells (ground truth above the midpoint of its range).
    pub peak_rmse: f64,
    /// MAE restricted to the peak cells.
    pub peak_mae: f64,
    /// Fraction of all samples so far that lie in peak cells.
    pub peak_fraction: f64,
    /// Trajectories of the decision's search that ended early, at a pose with no admissible
    /// primitive before the horizon (0 for a decision without a search).
    pub early_ends: u64,
    /// Robot pose after executing the decision: x (metres).
    pub x: f64,
    /// Robot pose after executing the decision: y (metres).
    pub y: f64,
    /// Robot pose after executing the decision: heading (radians).
    pub theta: f64,
}

impl DecisionRecord {
    /// The value of one of the metrics in this record.
    pub fn metric(&self, metric: pmcts_eval::Metric) -> f64 {
        use pmcts_eval::Metric;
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
}

/// The map scored as a probabilistic prediction at the world's evaluation points
/// ([`crate::config::WorldConfig::evaluation_points`]) after one decision, at the metric points
/// of the estimation grid's metrics (see [`pmcts_eval::PredictiveMetrics`] for the definitions).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluationRecord {
    /// Index of the decision within the mission, from 0.
    pub decision: usize,
    /// Total number of samples the robot has taken so far.
    pub samples: usize,
    /// RMSE of the GP mean at the evaluation points.
    pub rmse: f64,
    /// MAE of the GP mean at the evaluation points.
    pub mae: f64,
    /// Standardised mean squared error.
    pub smse: f64,
    /// Mean standardised log loss (against the Gaussian of the samples' values).
    pub msll: f64,
    /// Mean negative log predictive density.
    pub nlpd: f64,
}

/// One noisy measurement taken by the robot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Position x (metres).
    pub x: f64,
    /// Position y (metres).
    pub y: f64,
    /// Measured (noisy) value.
    pub value: f64,
}

/// Everything one mission (one planner on one seed) produced.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissionOutcome {
    /// Planner label as it appears in `summary.csv` (e.g. `pareto_mcts`).
    pub planner: String,
    /// The trial's seed.
    pub seed: u64,
    /// Metrics after every decision, in order.
    pub decisions: Vec<DecisionRecord>,
    /// The predictive scores at the world's evaluation points, one per metric point, in order;
    /// empty for a world without evaluation points.
    pub evaluations: Vec<EvaluationRecord>,
    /// Every sample taken, in order.
    pub samples: Vec<Sample>,
    /// The executed path, densely sampled, as `[x, y, theta]` poses.
    pub path: Vec<[f64; 3]>,
    /// The estimation grid.
    pub grid: GridSpec,
    /// Ground truth on the estimation grid, row-major; NaN marks a masked cell.
    pub ground_truth: Vec<f64>,
    /// The GP predictive mean on the estimation grid at the end of the mission, row-major.
    pub final_mean: Vec<f64>,
    /// How the mission ended.
    pub end: MissionEnd,
    /// Readings that were not finite and so were dropped (0 when the robot stays on water).
    pub dropped_samples: usize,
    /// Arc length driven (metres): about the sample budget times the sampling interval, plus
    /// what each primitive drives past its last sample.
    pub distance: f64,
}

/// How a mission ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum MissionEnd {
    /// The sample budget was spent.
    BudgetSpent,
    /// No motion from the robot's pose stays on water (see [`crate::safety`]); the mission ended
    /// with fewer samples than its budget.
    Stuck {
        /// The decision (from 0) that found no motion.
        decision: usize,
        /// The robot's pose `[x, y, theta]` there.
        pose: [f64; 3],
        /// Why.
        reason: String,
    },
    /// The mission made `10 * sample_budget` decisions without spending its budget (readings
    /// that kept being dropped).
    DecisionCap,
}

impl MissionEnd {
    /// A one-word label: `budget`, `stuck` or `decision_cap`.
    pub fn label(&self) -> &'static str {
        match self {
            MissionEnd::BudgetSpent => "budget",
            MissionEnd::Stuck { .. } => "stuck",
            MissionEnd::DecisionCap => "decision_cap",
        }
    }
}
