//! Helpers shared by the sim tests: the shared data directory, the online planner's settings.

// Each test binary that includes this module uses only some of its helpers.
#![allow(dead_code)]

use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig};
use pmcts_sim::record::MissionOutcome;
use pmcts_sim::{World, run_mission};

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

/// [`run_mission`] without checkpoints, for configurations the test knows to be valid (a test
/// of invalid ones calls `validate` itself): panics on an invalid configuration or a failed
/// mission.
pub fn run_valid(
    mission: &MissionConfig,
    planner: &PlannerConfig,
    world: &World,
    seed: u64,
) -> MissionOutcome {
    run_mission(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        world,
        seed,
        None,
    )
    .unwrap()
}

pub use pmcts_test_support::shared_data;
