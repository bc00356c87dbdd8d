//! Runs one short mission on the paper's synthetic world and prints the metrics along the way.
//!
//! ```text
//! cargo run --release -p pmcts-sim --example mission [PLANNER] [SAMPLES] [SEED]
//! ```
//!
//! `PLANNER` is one of `information_mcts`, `ucb_mcts`, `pareto_mcts` (default),
//! `weighted_sum_mcts`, `lawnmower`; `SAMPLES` defaults to 200 and `SEED` to 1.

use std::process::ExitCode;
use std::time::Instant;

use pmcts_sim::config::{MissionConfig, PlannerConfig, WorldConfig};
use pmcts_sim::record::MissionOutcome;
use pmcts_sim::{SimError, World, run_mission};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let kind = args.next().unwrap_or_else(|| "pareto_mcts".to_owned());
    let samples = args.next().map_or(Ok(200), |text| text.parse::<usize>());
    let seed = args.next().map_or(Ok(1), |text| text.parse::<u64>());
    let (Ok(samples), Ok(seed)) = (samples, seed) else {
        eprintln!("usage: mission [PLANNER] [SAMPLES] [SEED]  (SAMPLES and SEED are integers)");
        return ExitCode::FAILURE;
    };
    let planner = match toml::from_str::<PlannerConfig>(&format!("kind = {kind:?}")) {
        Ok(planner) => planner,
        Err(error) => {
            eprintln!("unknown planner {kind:?}: {error}");
            return ExitCode::FAILURE;
        }
    };
    let mission = MissionConfig {
        sample_budget: samples,
        ..MissionConfig::default()
    };

    let started = Instant::now();
    let result = mission_on_default_world(&mission, &planner, seed);
    let outcome = match result {
        Ok(outcome) => outcome,
        Err(error) => {
            eprintln!("error: {error}");
            return ExitCode::FAILURE;
        }
    };
    println!(
        "{} on seed {seed}: {} decisions, {} samples in {:.2} s",
        outcome.planner,
        outcome.decisions.len(),
        outcome.samples.len(),
        started.elapsed().as_secs_f64()
    );
    println!("samples    rmse     mae  hot_rmse  hot_mae  hot_fraction");
    let every = (outcome.decisions.len() / 8).max(1);
    for (index, record) in outcome.decisions.iter().enumerate() {
        if index % every == 0 || index + 1 == outcome.decisions.len() {
            println!(
                "{:7}  {:.4}  {:.4}    {:.4}   {:.4}         {:.3}",
                record.samples,
                record.rmse,
                record.mae,
                record.hotspot_rmse,
                record.hotspot_mae,
                record.hotspot_fraction
            );
        }
    }
    ExitCode::SUCCESS
}

/// The mission of `planner` on the paper's synthetic world drawn from `seed`.
fn mission_on_default_world(
    mission: &MissionConfig,
    planner: &PlannerConfig,
    seed: u64,
) -> Result<MissionOutcome, SimError> {
    let world = World::build(&WorldConfig::default().validate()?, seed)?;
    run_mission(
        &mission.validate()?,
        &planner.validate()?,
        &world,
        seed,
        None,
    )
}
