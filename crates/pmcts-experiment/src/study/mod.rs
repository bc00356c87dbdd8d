//! A pre-registered study: one base experiment run under a fixed list of conditions, each a set
//! of overrides, and one report that compares the planners condition by condition.
//!
//! A study file is an experiment file (`[experiment]`, `[world]`, `[mission]`, `[[planners]]`,
//! `[quick]`) plus two more parts:
//!
//! ```toml
//! [study]
//! name = "study"              # output directory <out>/<name>/, one sub-directory per condition
//! description = "..."
//! reference = "default"       # the condition the per-world diagnostics use
//! baseline = "information_mcts"   # the planners compared with `focus`, in order
//! focus = "pareto_mcts"
//!
//! [[conditions]]
//! name = "default"            # the condition's directory <out>/<study>/<name>/
//! factor = "default"          # what it varies (conditions of one factor share it)
//! level = "fixed horizon, broad, isotropic, 200 m, c = 1"
//! registered = true           # false marks a condition added after the study was registered
//! set = {}                    # merged over the base file, like [quick]
//! ```
//!
//! Every condition is a whole experiment (`<out>/<study>/<condition>/` holds its trials,
//! summary, figures and report), so a study resumes where it stopped and shards like any
//! experiment. Every condition re-scores its maps under common hyperparameters
//! (`experiment.rescore` is set whatever the file says; [`crate::rescore`]), so a difference
//! between planners can be read apart from what each planner's own hyperparameter fit learned.
//!
//! A condition is read back from its tables, not its trials: `all_decisions.csv` (every
//! decision record of every trial) and `rescored.csv`; the per-world diagnostics rebuild the
//! reference condition's worlds from their seeds. A condition whose directory holds its whole
//! run's manifest and those tables is finished: a later run of the study neither runs nor
//! rewrites it, even without its trial files. So a study longer than one sitting can go on
//! elsewhere from its finished conditions' tables (about 6 MB for 150 trials of 600 samples,
//! against 43 MB of trials); delete a condition's `manifest.json` to rewrite its outputs from
//! its trials.
//!
//! Once every condition is there, [`write_study_report`] writes `<out>/<study>/`: `report.md`,
//! `conditions.csv` (per condition and planner, each final measure's mean and 95% interval),
//! `comparisons.csv` (per condition, the paired differences of the focus planner against each
//! baseline), `world_diagnostics.csv`, and the figures `figures/differences.png` and
//! `figures/world_diagnostics.png`.
//!
//! The measures compared: the final RMSE, median-rule hotspot RMSE and hotspot-sample fraction,
//! peak-rule RMSE and peak-sample fraction of the planners' own maps, and the final RMSE and
//! peak RMSE under common hyperparameters. `conditions.csv` and `comparisons.csv` name each
//! row's `metric`, `model` (`own_fit`, `common_hyperparameters`, or `none` for a sample
//! fraction) and `hotspot_rule` (`median`, `peak`, or `none` for a global error).
//!
//! The files: [`config`] parses and checks a study file, [`run`] runs its conditions,
//! [`results`] reads a condition back and compares the planners, [`diagnostics`] relates the
//! reference condition's worlds to the planners' results, and [`outputs`] writes the study's
//! tables ([`report`], which also renders `report.md`) and figures ([`figures`]).

mod config;
mod diagnostics;
mod figures;
mod outputs;
mod report;
mod results;
mod run;

pub use config::{Condition, StudyConfig, StudySettings};
pub use diagnostics::WorldDiagnostic;
pub use figures::{DIAGNOSTICS_FIGURE, DIFFERENCES_FIGURE};
pub use outputs::write_study_report;
pub use run::{StudySummary, run_study, run_study_conditions};
