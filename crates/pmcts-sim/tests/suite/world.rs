//! Worlds: seeded synthetic sources, real grids from the shared data, and their errors.

use crate::common;

use std::path::PathBuf;

use pmcts_sim::config::{
    CropConfig, EstimationGrid, FieldConfig, GridConfig, SyntheticConfig, WorldConfig,
};
use pmcts_sim::{SimError, World};

fn grid_world(path: PathBuf, array: Option<&str>) -> WorldConfig {
    WorldConfig {
        field: FieldConfig::Grid(GridConfig {
            path,
            array: array.map(str::to_owned),
            select: Default::default(),
            crop: None,
            normalise: true,
            flip_rows: false,
        }),
        ..WorldConfig::default()
    }
}

#[test]
fn synthetic_worlds_follow_the_seed_and_the_configuration() {
    let config = WorldConfig::default();
    let world = World::build(&config.validate().unwrap(), 4).unwrap();
    let again = World::build(&config.validate().unwrap(), 4).unwrap();
    let other = World::build(&config.validate().unwrap(), 5).unwrap();
    assert_eq!(world.ground_truth(), again.ground_truth());
    assert_ne!(world.ground_truth(), other.ground_truth());

    let sources = world.sources().unwrap();
    assert_eq!(sources.len(), 3);
    let FieldConfig::Synthetic(synthetic) = &config.field else {
        unreachable!()
    };
    for source in sources {
        assert!((synthetic.amplitude[0]..=synthetic.amplitude[1]).contains(&source.amplitude));
        assert!((synthetic.spread[0]..=synthetic.spread[1]).contains(&source.spread));
        for centre in [source.centre_x, source.centre_y] {
            assert!((synthetic.margin..=10_000.0 - synthetic.margin).contains(&centre));
        }
    }

    // The ground truth is the field at the cell centres, row 0 in the south.
    let grid = world.grid();
    assert_eq!((grid.rows, grid.cols), (30, 30));
    for cell in [0, 29, 30, 451, 899] {
        let (x, y) = grid.centre(cell);
        assert_eq!(world.ground_truth()[cell], world.field().value(x, y));
        assert_eq!(grid.cell_of(x, y), cell);
    }
    assert_eq!(grid.centre(30).1, 1.5 * 10_000.0 / 30.0);
    assert_eq!(
        world.hotspots(),
        pmcts_eval::hotspot_mask(world.ground_truth())
    );
    assert_eq!(world.hotspots().iter().filter(|&&h| h).count(), 450);
}

#[test]
fn the_evaluation_grid_and_extent_are_configurable() {
    let config = WorldConfig {
        width: 4_000.0,
        height: 2_000.0,
        planning_rows: 10,
        planning_cols: 20,
        field: FieldConfig::Synthetic(SyntheticConfig {
            n_sources: 1,
            amplitude: [1.0, 1.0],
            spread: [300.0, 300.0],
            margin: 500.0,
            ..SyntheticConfig::default()
        }),
        ..WorldConfig::default()
    };
    let world = World::build(&config.validate().unwrap(), 1).unwrap();
    let grid = world.grid();
    assert_eq!(
        (grid.rows, grid.cols, grid.x_max, grid.y_max),
        (10, 20, 4_000.0, 2_000.0)
    );
    assert_eq!(world.ground_truth().len(), 200);
    assert_eq!(
        grid.cell_of(-10.0, 1e9),
        9 * 20,
        "outside points go to the nearest edge cell"
    );
}

#[test]
fn real_grids_are_downsampled_normalised_and_stretched() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let mut config = grid_world(data.join("topobathy.npz"), Some("topo"));
    config.estimation_grid = EstimationGrid::Cells { rows: 30, cols: 30 };
    let world = World::build(&config.validate().unwrap(), 0).unwrap();
    assert!(world.sources().is_none());
    assert_eq!(world.grid(), world.planning_grid());
    let truth = world.ground_truth();
    assert_eq!(truth.len(), 900);
    let (low, high) = truth
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    // 91 x 120 in blocks of 3 x 4 is exactly 30 x 30: the cell centres are the block means,
    // normalised to [0, 1].
    assert!(
        low.abs() < 1e-12 && (high - 1.0).abs() < 1e-12,
        "{low}..{high}"
    );
    assert_eq!(world.field().extent().x_max, 10_000.0);

    // A crop and a grid that is not a multiple of the estimation grid (100 x 100 -> 33 x 33).
    let mut config = grid_world(data.join("helens.npy"), None);
    config.estimation_grid = EstimationGrid::Cells { rows: 30, cols: 30 };
    if let FieldConfig::Grid(grid) = &mut config.field {
        grid.crop = Some(CropConfig {
            row: 0,
            col: 0,
            rows: 100,
            cols: 100,
        });
    }
    let world = World::build(&config.validate().unwrap(), 0).unwrap();
    assert!(world.ground_truth().iter().all(|v| v.is_finite()));
}

#[test]
fn the_native_estimation_grid_is_the_fields_own_and_the_planning_grid_stays_small() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let config = grid_world(data.join("topobathy.npz"), Some("topo"));
    let world = World::build(&config.validate().unwrap(), 0).unwrap();
    let (grid, planning) = (world.grid(), world.planning_grid());
    assert_eq!((grid.rows, grid.cols), (91, 120));
    assert_eq!((planning.rows, planning.cols), (30, 30));
    for spec in [grid, planning] {
        assert_eq!((spec.x_max, spec.y_max), (10_000.0, 10_000.0));
    }
    // Each estimation cell holds the stored value (normalised): the field at its centre.
    let truth = world.ground_truth();
    assert_eq!(truth.len(), 91 * 120);
    for cell in [0, 119, 120, 5_000, 91 * 120 - 1] {
        let (x, y) = grid.centre(cell);
        assert!((truth[cell] - world.field().value(x, y)).abs() < 1e-12);
    }
    let (low, high) = truth
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    assert!(low.abs() < 1e-12 && (high - 1.0).abs() < 1e-12);

    // An estimation grid finer than the field is a configuration error naming the key.
    let mut config = grid_world(data.join("topobathy.npz"), Some("topo"));
    config.estimation_grid = EstimationGrid::Cells {
        rows: 100,
        cols: 100,
    };
    match World::build(&config.validate().unwrap(), 0).unwrap_err() {
        SimError::InvalidConfig { key, reason } => {
            assert_eq!(key, "world.estimation_grid");
            assert!(
                reason.contains("91 x 120") && reason.contains("100 x 100"),
                "{reason}"
            );
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn grid_errors_name_the_file_or_key() {
    let missing = PathBuf::from("/nonexistent/field.npz");
    let error = World::build(
        &grid_world(missing.clone(), Some("topo"))
            .validate()
            .unwrap(),
        0,
    )
    .unwrap_err();
    assert!(
        matches!(&error, SimError::LoadGrid { path, .. } if *path == missing),
        "{error:?}"
    );
    assert!(
        error.to_string().contains("/nonexistent/field.npz"),
        "{error}"
    );

    let Some(data) = common::shared_data() else {
        return;
    };
    let error = World::build(
        &grid_world(data.join("topobathy.npz"), Some("depth"))
            .validate()
            .unwrap(),
        0,
    )
    .unwrap_err();
    assert!(error.to_string().contains("depth"), "{error}");

    let mut config = grid_world(data.join("topobathy.npz"), Some("topo"));
    if let FieldConfig::Grid(grid) = &mut config.field {
        grid.crop = Some(CropConfig {
            row: 80,
            col: 0,
            rows: 50,
            cols: 50,
        });
    }
    let error = World::build(&config.validate().unwrap(), 0).unwrap_err();
    assert!(
        matches!(&error, SimError::Field { key, .. } if key == "world.field.crop"),
        "{error:?}"
    );
}

#[test]
fn missions_on_a_masked_grid_never_sample_masked_cells() {
    // A 30 x 30 CSV grid whose western fifth is land (masked), a smooth field elsewhere.
    let dir = std::env::temp_dir().join(format!("pmcts-sim-masked-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("coast.csv");
    let mut text = String::new();
    for row in 0..30 {
        let line: Vec<String> = (0..30)
            .map(|col| {
                if col < 6 {
                    "nan".to_owned()
                } else {
                    let (x, y) = (col as f64 / 29.0, row as f64 / 29.0);
                    format!("{}", (3.0 * x).sin() * (2.0 * y).cos() + x * y)
                }
            })
            .collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    std::fs::write(&path, text).unwrap();
    let world = World::build(&grid_world(path, None).validate().unwrap(), 0).unwrap();
    assert_eq!(
        world.ground_truth().iter().filter(|v| v.is_nan()).count(),
        180
    );

    let mut mission = pmcts_sim::config::MissionConfig {
        sample_budget: 80,
        ..Default::default()
    };
    mission.start.x = 7_000.0;
    mission.start.y = 5_000.0;
    mission.search.iterations = 80;
    let grid = world.grid();
    for planner in pmcts_sim::config::PlannerConfig::paper_planners() {
        let outcome = common::run_valid(&mission, &planner, &world, 3);
        assert_eq!(outcome.samples.len(), 80);
        for sample in &outcome.samples {
            let cell = grid.cell_of(sample.x, sample.y);
            assert!(
                world.ground_truth()[cell].is_finite(),
                "{}: sample at ({}, {}) in a masked cell",
                planner.label(),
                sample.x,
                sample.y
            );
            assert!(sample.x >= 2_000.0);
        }
        let last = outcome.decisions.last().unwrap();
        assert!(last.rmse.is_finite() && last.hotspot_mae.is_finite());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_short_mission_runs_on_the_real_grid() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let world = World::build(
        &grid_world(data.join("topobathy.npz"), Some("topo"))
            .validate()
            .unwrap(),
        0,
    )
    .unwrap();
    let mut mission = pmcts_sim::config::MissionConfig {
        sample_budget: 40,
        ..Default::default()
    };
    mission.search.iterations = 60;
    let planner = pmcts_sim::config::PlannerConfig::ParetoMcts {
        name: None,
        chooser: pmcts_sim::config::ParetoChooser::MostInformativeFirst(20),
    };
    let outcome = common::run_valid(&mission, &planner, &world, 1);
    assert_eq!(outcome.samples.len(), 40);
    let last = outcome.decisions.last().unwrap();
    assert!(last.rmse < outcome.decisions[0].rmse);
}
