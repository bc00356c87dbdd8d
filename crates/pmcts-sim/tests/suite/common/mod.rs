//! Helpers shared by the sim tests: the shared data directory, the online planner's settings.

// Each test binary that includes this module uses only some of its helpers.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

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

/// The shared data directory (`../shared/data` beside the repository), or `None` (with a
/// printed notice) when it is missing outside CI; in CI (`CI=true`) its absence fails the test.
pub fn shared_data() -> Option<PathBuf> {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")).join("data");
    if data.is_dir() {
        return Some(data);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!(
            "the shared data directory {} is missing in CI",
            data.display()
        );
    }
    // Written to the process's stderr, not the test's captured output, so that the skip
    // shows in the summary of a passing run.
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED (notice): {} is missing; a shared-data test did not run",
        data.display()
    );
    None
}
