//! Two robots share one synthetic world: each plans with its own Pareto MCTS, and they send
//! each other their samples and announced plans over a link that loses 30% of its messages
//! and delays them by two decisions. Prints each robot's samples, distance and overlap with
//! its teammate, and the team map's RMSE against mission time.
//!
//! `cargo run --release -p pmcts-sim --example team [-- SEED]`

use pmcts_sim::config::{MissionConfig, ParetoChooser, PlannerConfig, StartPose, WorldConfig};
use pmcts_sim::team::{CommunicationConfig, Sharing, TeamConfig, TeamRobot, run_team_mission};
use pmcts_sim::{SimError, World};

fn main() -> Result<(), SimError> {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|arg| arg.parse().ok())
        .unwrap_or(7);
    let world = World::build(&WorldConfig::default().validate()?, seed)?;
    let mission = MissionConfig {
        sample_budget: 300,
        ..MissionConfig::default()
    };
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: ParetoChooser::default(),
    };
    let robot = |id, x, y, theta| TeamRobot {
        id,
        start: StartPose { x, y, theta },
    };
    let team = TeamConfig {
        robots: vec![
            robot(0, 1_000.0, 1_000.0, 0.8),
            robot(1, 9_000.0, 1_000.0, 2.3),
        ],
        communication: CommunicationConfig {
            share: Sharing::PlansAndSamples,
            delay: 2,
            loss: 0.3,
        },
        ..TeamConfig::default()
    };
    let started = std::time::Instant::now();
    let outcome = run_team_mission(
        &mission.validate()?,
        &team,
        &planner.validate()?,
        &world,
        seed,
    )?;
    println!("mission of {:.1} s", started.elapsed().as_secs_f64());
    for robot in &outcome.robots {
        println!(
            "robot {}: {} samples, {:.0} m driven, {} decisions, {} messages received, {} lost, \
             {:.0}% of its samples in a cell its teammate sampled",
            robot.id,
            robot.samples.len(),
            robot.distance,
            robot.decisions,
            robot.received,
            robot.lost,
            100.0 * robot.overlap
        );
    }
    for record in &outcome.records {
        println!(
            "{:>4} samples by {:>6.0} m: RMSE {:.4}",
            record.metrics.samples, record.time, record.metrics.rmse
        );
    }
    Ok(())
}
