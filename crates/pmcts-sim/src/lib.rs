//! Closed-loop informative planning with Pareto MCTS: the robot, its GP model, the planners, an
//! online planner for a robot's control loop, and missions.
//!
//! A robot explores an unknown scalar field (the paper's Section V): at every decision it plans
//! over its Dubins motion primitives with Monte Carlo tree search on its current Gaussian-process
//! estimate, drives the chosen primitive, takes noisy samples along it, updates the GP, and
//! replans, until its sample budget is spent. This crate is the only one that knows every layer:
//!
//! * [`config`]: every parameter as serde structs read from TOML, validated once with errors
//!   that name the key, into the types the rest takes ([`config::ValidWorld`],
//!   [`config::ValidMission`], [`config::ValidPlanner`]);
//! * [`World`]: the ground truth (random Gaussian sources or a real grid), its planning grid and
//!   its estimation grid;
//! * [`problem::InformativePlanning`]: the pmcts-core `Problem` of one decision, with the exact
//!   variance reduction and the hotspot value as objectives;
//! * [`planner`]: one decision ([`planner::Decider`]) of Information MCTS, UCB MCTS, Pareto
//!   MCTS, weighted-sum MCTS or a lawnmower;
//! * [`safety`]: which motions are admissible (every point of the path on water, a safe
//!   continuation at its end), loitering, and the `Stuck` outcome when nothing is;
//! * [`map`]: full-resolution maps of the GP on any grid, blocked and in parallel;
//! * [`online::OnlinePlanner`]: the planner as a robot's control loop drives it (samples in,
//!   "where next?" out), on which the mission loop is built;
//! * [`run_mission`]: the loop, with checkpoints ([`MissionOptions`]), producing a
//!   [`record::MissionOutcome`];
//!
//! The experiment harness (many missions in parallel, their tables, figures and reports) is the
//! crate `pmcts-experiment`; a robot integration needs only this crate, which draws nothing and,
//! without its default features `parallel` (rayon, for large maps) and `netcdf` (NetCDF grid
//! worlds, whose reader brings rayon), depends on no thread pool.
//!
//! Every fallible function, from a configuration check to a whole mission, returns the one
//! error type [`SimError`], naming the key, file or pose at fault. The experiment harness's
//! failures (trial files, shards, figures, failed trials) are its own error type,
//! `pmcts_experiment::ExperimentError`, which passes a [`SimError`] through unchanged.
//!
//! **Central design decision: the GP is frozen per decision and conditioned, never refitted, in
//! the tree.** Each decision starts from the grid posterior (mean and full covariance over the
//! planning grid, from the exact or the sparse GP), kept current by one rank-one update per real sample; inside the search a
//! trajectory's samples are snapped to grid cells and conditioned on one by one, so the exact
//! variance reduction of a trajectory costs `O(k^2 m)` for `k` samples and `m` cells, with no
//! factorisation of the training data. Hyperparameters are refitted between decisions only.
//!
//! Every random choice flows from the trial seed through ChaCha8 streams, and the search budget
//! is counted in iterations, so the same seed gives the same outcome bit for bit, also across a
//! checkpoint and resume.
//!
//! ```
//! use pmcts_sim::config::{MissionConfig, PlannerConfig, WorldConfig};
//! use pmcts_sim::{World, run_mission};
//!
//! let world = World::build(&WorldConfig::default().validate()?, 1)?;
//! let mut mission = MissionConfig::default();
//! mission.sample_budget = 20;
//! mission.search.iterations = 50;
//! // Validated once, here: the mission takes only validated configurations.
//! let mission = mission.validate()?;
//! let planner = PlannerConfig::ParetoMcts { name: None, chooser: Default::default() }.validate()?;
//! let outcome = run_mission(&mission, &planner, &world, 1, None)?;
//! assert_eq!(outcome.samples.len(), 20);
//! let last = outcome.decisions.last().unwrap();
//! assert_eq!(last.samples, 20);
//! assert!(last.rmse.is_finite() && (0.0..=1.0).contains(&last.hotspot_fraction));
//! // Same seed, same outcome.
//! assert_eq!(run_mission(&mission, &planner, &world, 1, None)?, outcome);
//! # Ok::<(), pmcts_sim::SimError>(())
//! ```

#![deny(missing_docs)]

mod checkpoint;
pub mod config;
mod error;
mod journal;
pub mod map;
pub mod mission;
pub mod online;
pub mod planner;
pub mod primitives;
pub mod problem;
pub mod record;
pub mod safety;
pub mod team;
pub mod world;

pub use error::SimError;
pub use mission::{MissionOptions, MissionStatus, run_mission, run_mission_with};
pub use world::GridSpec;
pub use world::World;
