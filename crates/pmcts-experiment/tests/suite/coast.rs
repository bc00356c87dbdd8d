//! Near coasts, every planner keeps the robot on water: random coastal crops of the NEMO and
//! OSTIA fields (20-50% land), random starts on water, the four planners of a masked world in
//! the mission loop and the online planner's `plan`.

use pmcts_experiment::coast::{coastal_crops, coastal_planners, off_water, start_on_water};
use pmcts_motion::Pose2;
use pmcts_sim::config::{MissionConfig, StartPose};
use pmcts_sim::online::OnlinePlanner;
use pmcts_sim::record::MissionEnd;
use pmcts_sim::{SimError, World, run_mission};
use proptest::prelude::*;
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;

use crate::common;

fn mission(start: (f64, f64, f64)) -> MissionConfig {
    let mut mission = MissionConfig {
        sample_budget: 40,
        start: StartPose {
            x: start.0,
            y: start.1,
            theta: start.2,
        },
        ..MissionConfig::default()
    };
    mission.search.iterations = 40;
    mission
}

/// Every point of `path`, every 5 m, that is not on water.
fn path_off_water(world: &World, path: &pmcts_motion::DubinsPath) -> usize {
    let mut points = Vec::new();
    path.sample_every(5.0, &mut points).unwrap();
    off_water(world, points.iter().map(|p| (p.x, p.y)))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    #[test]
    fn no_planner_drives_onto_land(seed in any::<u64>()) {
        let Some(data) = common::shared_data() else {
            return Ok(());
        };
        // Two crops per case: one of each file.
        for crop in coastal_crops(&data, 2, seed, 0.2..=0.5).unwrap() {
            prop_assert!((0.2..=0.5).contains(&crop.land_fraction));
            let world = World::build(&crop.world.validate().unwrap(), 0).unwrap();
            prop_assert!(world.has_mask());
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let start = start_on_water(&world, &mut rng);
            prop_assert!(world.is_observable(start.0, start.1));
            let mission = mission(start);
            for planner in coastal_planners(20) {
                let label = format!("{} on {} from {start:?}", planner.label(), crop.name);
                let outcome = run_mission(&mission.validate().unwrap(), &planner.validate().unwrap(), &world, seed, None).unwrap();
                let poses = outcome.path.iter().map(|p| (p[0], p[1]));
                prop_assert_eq!(off_water(&world, poses), 0, "{}: path on land", label);
                let samples = outcome.samples.iter().map(|s| (s.x, s.y));
                prop_assert_eq!(off_water(&world, samples), 0, "{}", label);
                prop_assert_eq!(outcome.dropped_samples, 0, "{}", label);
                match &outcome.end {
                    MissionEnd::BudgetSpent => prop_assert_eq!(outcome.samples.len(), 40),
                    MissionEnd::Stuck { .. } => prop_assert!(outcome.samples.len() < 40),
                    MissionEnd::DecisionCap => prop_assert!(false, "{}: decision cap", label),
                }
            }

            // The online planner: every point of every planned path is on water.
            let mut online = OnlinePlanner::new(
                &mission.validate().unwrap(),
                &coastal_planners(20)[2].validate().unwrap(),
                world.planning_grid(),
                Some(&world),
                seed,
            )
            .unwrap();
            let mut pose = Pose2::new(start.0, start.1, start.2);
            for _ in 0..8 {
                let plan = match online.plan(pose) {
                    Ok(plan) => plan,
                    Err(SimError::Stuck { .. }) => break,
                    Err(other) => return Err(TestCaseError::fail(other.to_string())),
                };
                prop_assert_eq!(path_off_water(&world, &plan.path), 0, "{}", crop.name);
                let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
                let values: Vec<f64> = points
                    .iter()
                    .map(|p| world.field().value(p[0], p[1]))
                    .collect();
                online.observe(&points, &values).unwrap();
                pose = plan.path.end();
            }
        }
    }
}
