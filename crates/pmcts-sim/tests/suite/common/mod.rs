//! Helpers shared by the sim tests: the shared data directory, the online planner's settings.

// Each test binary that includes this module uses only some of its helpers.
#![allow(dead_code)]

use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig};

/// The default mission with `iterations` search iterations and quick refits: every 2
/// decisions from `refit_min_samples` samples, at most 10 optimiser iterations.
pub fn quick_mission(iterations: usize, refit_min_samples: usize) -> MissionConfig {
    let mut mission = MissionConfig::default();
    mission.search.iterations = iterations;
    mission.gp.refit_every = 2;
    mission.gp.refit_min_samples = refit_min_samples;
    mission.gp.refit_max_iterations = 10;
    mission
}

/// Pareto MCTS choosing uniformly among the root's Pareto set.
pub fn pareto() -> PlannerConfig {
    PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::Uniform,
    }
}

pub use pmcts_test_support::shared_data;
