//! The experiment harness of pmcts: many missions (planners x seeds) of `pmcts-sim` run in
//! parallel, stored trial by trial, and summarised into CSV tables, PNG figures and a Markdown
//! report; and pre-registered studies (one experiment under a list of conditions).
//!
//! An experiment is a checked-in TOML file (see `experiments/` and `docs/experiments.md`). Its
//! trials are every planner on every seed index `k` in `0..seeds`; trial `t = k * n_planners + p`
//! draws its random stream from [`seeding::trial_seed`]`(base_seed, t)` and its world from
//! [`seeding::world_seed`]`(base_seed, k)`, so a trial's result depends on nothing but the
//! configuration and its index: the same seed gives the same bytes at any `--jobs`, in any shard.
//!
//! Output layout of `<out>/<name>/`:
//!
//! | file | what |
//! |---|---|
//! | `trials/<planner>-seed<k>.json` | one finished trial: identity, seeds, config hash, the whole mission outcome |
//! | `summary.csv` | `planner,seed,samples,rmse,mae,hotspot_rmse,hotspot_mae,hotspot_fraction` |
//! | `decisions/<planner>-seed<k>.csv` | the metrics and pose after every decision of one trial |
//! | `all_decisions.csv` | every field of every decision record of every trial in one table (the eight metrics, early ends, pose); a study reads its conditions from it |
//! | `rescored.csv`, `common_hyperparameters.csv` | with `[experiment] rescore = true` (always in a study): every metric point re-scored under hyperparameters common to the planners of a seed ([`rescore`]) |
//! | `figures/*.png` | paths and estimates per planner, error curves, hotspot-sample fraction |
//! | `report.md` | final metrics (mean ± std), metrics along the mission, paired comparisons, figures |
//! | `manifest.json` | git revision and dirty flag, config and its hash, seeds, host, timestamp, wall time |
//!
//! Only the manifest differs between two runs of the same configuration.
//!
//! Every fallible function returns the crate's one error type, [`ExperimentError`], naming the
//! key, option, file or trial at fault. An error of the simulator passes through as
//! [`ExperimentError::Sim`] with its own message, and a failed trial
//! ([`ExperimentError::Mission`]) keeps the mission's [`pmcts_sim::SimError`] as its
//! [`source`](std::error::Error::source).
//!
//! ```
//! use pmcts_experiment::{ExperimentPlan, seeding};
//!
//! let plan = ExperimentPlan {
//!     name: "demo".to_owned(),
//!     description: String::new(),
//!     config_hash: "0".to_owned(),
//!     config: serde_json::Value::Null,
//!     planners: vec!["information_mcts".to_owned(), "pareto_mcts".to_owned()],
//!     seeds: 3,
//!     base_seed: 7,
//!     summary_samples: vec![100, 200],
//!     figure_seed: 0,
//!     sample_budget: 200,
//! };
//! let trials = plan.trials();
//! assert_eq!(trials.len(), 6);
//! // Trial 3 is the second planner on seed index 1; both planners of a seed share the world.
//! assert_eq!((trials[3].planner.as_str(), trials[3].seed_index), ("pareto_mcts", 1));
//! assert_eq!(trials[3].world_seed, trials[2].world_seed);
//! assert_eq!(trials[3].trial_seed, seeding::trial_seed(7, 3));
//! ```

#![deny(missing_docs)]

pub mod coast;
mod config;
mod curves;
mod error;
pub mod evaluation;
mod experiment;
mod figures;
pub mod manifest;
mod markdown;
mod progress;
mod report;
pub mod rescore;
mod runner;
pub mod seeding;
pub mod spread;
pub mod stability;
pub mod stats;
mod study;
mod tables;
pub mod team;
#[cfg(test)]
mod test_support;
mod trials;

pub use config::{ExperimentConfig, ExperimentSettings, Overrides};
pub use curves::{CurvePoint, Metric, curve_grid, interpolate, mean_curve};
pub use error::ExperimentError;
pub use experiment::{MissionTrials, run_experiment};
pub use figures::{
    ERRORS_FIGURE, HOTSPOT_FIGURE, draw_all as draw_figures, field_colour, paths_figure,
};
pub use manifest::Manifest;
pub use progress::TrialProgress;
pub use report::{ReportContext, render as render_report, significant};
pub use runner::{
    ExperimentPlan, RunOptions, RunSummary, Shard, TrialRunner, checkpoint_path, merge, redraw,
    run_plan,
};
pub use study::{
    Condition, DIAGNOSTICS_FIGURE, DIFFERENCES_FIGURE, StudyConfig, StudySettings, StudySummary,
    WorldDiagnostic, run_study, run_study_conditions, write_study_report,
};
pub use tables::{
    DECISIONS_HEADER, RESCORED_HEADER, SUMMARY_HEADER, decisions_csv, record_at,
    recorded_sample_counts, summary_csv,
};
pub use trials::{
    TRIAL_FORMAT, TrialRecord, TrialSpec, read_all as read_trials, trial_path, write_atomically,
};
