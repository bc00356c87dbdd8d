//! The ocean experiment's world: a NEMO sea-surface temperature grid with land masked.

use std::path::{Path, PathBuf};

use pmcts_sim::config::FieldConfig;
use pmcts_sim::record::MissionEnd;
use pmcts_sim::{SimError, World};

use crate::common;

/// `experiments/ocean.toml`, its field read from the shared data folder `data`.
fn ocean_config(data: &Path) -> pmcts_experiment::ExperimentConfig {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/ocean.toml"
    ));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut config =
        pmcts_experiment::ExperimentConfig::from_toml(&text, "experiments/ocean.toml", false)
            .unwrap();
    // The file names ../shared/data relative to the project root; point it at the one found.
    if let FieldConfig::Grid(grid) = &mut config.world.field {
        grid.path = data.join("nemo_sst_2015_01.nc");
    }
    config
}

#[test]
fn the_ocean_experiment_keeps_the_robot_on_water_and_scores_ocean_cells_only() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let config = ocean_config(&data);
    let world = World::build(&config.world.validate().unwrap(), 0).unwrap();
    assert!(world.has_mask());
    let truth = world.ground_truth();
    assert_eq!(truth.len(), 900);
    let land = truth.iter().filter(|v| !v.is_finite()).count();
    // 359 of the crop's 900 cells are land (netCDF4-python on the same file).
    assert_eq!(land, 359, "land cells on the estimation grid");
    let land_fraction = land as f64 / truth.len() as f64;
    assert!((0.2..=0.5).contains(&land_fraction), "{land_fraction}");
    // Hotspots are ocean cells only, and the robot starts on water.
    assert!(
        world
            .hotspots()
            .iter()
            .zip(truth)
            .all(|(&hot, v)| !hot || v.is_finite())
    );
    let start = &config.mission.start;
    assert!(world.is_observable(start.x, start.y));

    // Short missions of every planner: the driven path (every pose, every half sampling
    // interval), not only the recorded samples, stays on water; nothing is dropped; the budget
    // is spent; every metric is finite.
    let mut mission = config.mission.clone();
    mission.sample_budget = 60;
    mission.search.iterations = 60;
    let interval = mission.robot.sampling_interval;
    for planner in &config.planners {
        let outcome = pmcts_sim::run_mission(
            &mission.validate().unwrap(),
            &planner.validate().unwrap(),
            &world,
            3,
            None,
        )
        .unwrap();
        let label = planner.label();
        assert_eq!(outcome.end, MissionEnd::BudgetSpent, "{label}");
        assert_eq!(outcome.samples.len(), 60, "{label}");
        assert_eq!(outcome.dropped_samples, 0, "{label}");
        assert!(
            outcome.path.len() > 2 * 60,
            "{label}: {} poses",
            outcome.path.len()
        );
        for pose in &outcome.path {
            assert!(
                world.is_observable(pose[0], pose[1]),
                "{label}: the path crosses land at ({}, {})",
                pose[0],
                pose[1]
            );
        }
        for sample in &outcome.samples {
            assert!(world.is_observable(sample.x, sample.y));
            assert!(sample.value.is_finite());
        }
        // The distance driven: at least one interval per sample, and the recorded poses
        // (every half interval) account for it.
        assert!(outcome.distance >= 60.0 * interval - 1e-6, "{label}");
        let chords: f64 = outcome
            .path
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        assert!(chords <= outcome.distance + 1e-6 && chords > 0.95 * outcome.distance);
        let last = outcome.decisions.last().unwrap();
        assert!(last.rmse.is_finite() && last.hotspot_rmse.is_finite());
    }
}

#[test]
fn a_start_on_land_is_an_error_naming_the_start() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let config = ocean_config(&data);
    let world = World::build(&config.world.validate().unwrap(), 0).unwrap();
    let grid = world.grid();
    let land = (0..grid.len())
        .find(|&cell| !world.ground_truth()[cell].is_finite())
        .unwrap();
    let (x, y) = grid.centre(land);
    let mut mission = config.mission.clone();
    mission.start.x = x;
    mission.start.y = y;
    let error = pmcts_sim::run_mission(
        &mission.validate().unwrap(),
        &config.planners[0].validate().unwrap(),
        &world,
        0,
        None,
    )
    .unwrap_err();
    match error {
        SimError::InvalidConfig { key, reason } => {
            assert_eq!(key, "mission.start", "{reason}");
            assert!(reason.contains("masked"), "{reason}");
        }
        other => panic!("expected a configuration error, got {other}"),
    }
}
