//! The ocean experiment's world: a NEMO sea-surface temperature grid with land masked.

use std::path::PathBuf;

use pmcts_sim::World;
use pmcts_sim::config::FieldConfig;

mod common;

#[test]
fn the_ocean_experiment_keeps_the_robot_on_water_and_scores_ocean_cells_only() {
    let Some(data) = common::shared_data() else {
        return;
    };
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
    let world = World::build(&config.world, 0).unwrap();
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

    // A short mission: every sample is on water and every metric is finite.
    let mut mission = config.mission.clone();
    mission.sample_budget = 60;
    mission.search.iterations = 60;
    let outcome = pmcts_sim::run_mission(&mission, &config.planners[2], &world, 3, None).unwrap();
    assert_eq!(outcome.samples.len(), 60);
    for sample in &outcome.samples {
        assert!(
            world.is_observable(sample.x, sample.y),
            "sample on land at ({}, {})",
            sample.x,
            sample.y
        );
        assert!(sample.value.is_finite());
    }
    let last = outcome.decisions.last().unwrap();
    assert!(last.rmse.is_finite() && last.hotspot_rmse.is_finite());
}
