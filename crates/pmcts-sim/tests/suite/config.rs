//! Configuration: TOML round trips, unknown keys, defaults, and validation messages that name the key.

use pmcts_sim::SimError;
use pmcts_sim::config::{
    EstimationGrid, FieldConfig, GridConfig, KernelKind, MissionConfig, ParetoChooser,
    PlannerConfig, WorldConfig,
};

fn invalid_key(error: SimError) -> (String, String) {
    match error {
        SimError::InvalidConfig { key, reason } => (key, reason),
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn defaults_follow_the_paper() {
    let world = WorldConfig::default();
    assert_eq!((world.width, world.height), (10_000.0, 10_000.0));
    assert_eq!((world.planning_rows, world.planning_cols), (30, 30));
    assert_eq!(world.estimation_grid, EstimationGrid::Native);
    match &world.field {
        FieldConfig::Synthetic(synthetic) => assert_eq!(synthetic.n_sources, 3),
        other => panic!("default field should be synthetic, got {other:?}"),
    }
    let mission = MissionConfig::default();
    assert_eq!(mission.robot.primitives.count(), 15);
    world.validate().unwrap();
    mission.validate().unwrap();
    for planner in PlannerConfig::paper_planners() {
        planner.validate().unwrap();
    }
}

#[test]
fn kernels_keep_their_snake_case_names() {
    for (name, kind) in [
        ("rbf", KernelKind::Rbf),
        ("matern12", KernelKind::Matern12),
        ("matern32", KernelKind::Matern32),
        ("matern52", KernelKind::Matern52),
    ] {
        let mission: MissionConfig = toml::from_str(&format!("[gp]\nkernel = \"{name}\"")).unwrap();
        assert_eq!(mission.gp.kernel, kind);
        let json = serde_json::to_string(&mission.gp).unwrap();
        assert!(
            json.starts_with(&format!("{{\"kernel\":\"{name}\",")),
            "{json}"
        );
    }
}

#[test]
fn empty_toml_gives_the_defaults() {
    let world: WorldConfig = toml::from_str("").unwrap();
    assert_eq!(world, WorldConfig::default());
    let mission: MissionConfig = toml::from_str("").unwrap();
    assert_eq!(mission, MissionConfig::default());
}

#[test]
fn toml_round_trip_keeps_every_value() {
    let mut mission = MissionConfig {
        sample_budget: 123,
        ..MissionConfig::default()
    };
    mission.robot.primitives.lengths = vec![100.0, 250.5];
    mission.gp.refit_every = 0;
    mission.search.reuse_tree = true;
    let text = toml::to_string(&mission).unwrap();
    let back: MissionConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, mission);

    let world = WorldConfig {
        field: FieldConfig::Grid(GridConfig {
            path: "field.npz".into(),
            array: Some("topo".into()),
            select: Default::default(),
            crop: None,
            normalise: false,
            flip_rows: true,
        }),
        ..WorldConfig::default()
    };
    let text = toml::to_string(&world).unwrap();
    let back: WorldConfig = toml::from_str(&text).unwrap();
    assert_eq!(back, world);
}

#[test]
fn unknown_keys_are_rejected_at_every_level() {
    let cases: &[(&str, &str)] = &[
        ("sample_budgett = 3", "sample_budgett"),
        ("[robot]\nturning_radus = 3.0", "turning_radus"),
        ("[robot.primitives]\nheadings = 3", "headings"),
        ("[gp]\nlengthscale = 3.0", "lengthscale"),
        ("[search]\niteration = 3", "iteration"),
        ("[start]\nz = 1.0\nx = 0.0\ny = 0.0\ntheta = 0.0", "z"),
    ];
    for (text, key) in cases {
        let error = toml::from_str::<MissionConfig>(text)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains(&format!("unknown field `{key}`")),
            "{text}: {error}"
        );
    }
    let world_cases: &[(&str, &str)] = &[
        ("widht = 3.0", "widht"),
        ("[field]\nkind = \"synthetic\"\nsources = 3", "sources"),
        (
            "[field]\nkind = \"grid\"\npath = \"a.npy\"\nscale = 2",
            "scale",
        ),
    ];
    for (text, key) in world_cases {
        let error = toml::from_str::<WorldConfig>(text).unwrap_err().to_string();
        assert!(
            error.contains(&format!("unknown field `{key}`")),
            "{text}: {error}"
        );
    }
    let error = toml::from_str::<PlannerConfig>("kind = \"ucb_mcts\"\nbeta = 3.0")
        .unwrap_err()
        .to_string();
    assert!(error.contains("unknown field `beta`"), "{error}");
    let error = toml::from_str::<PlannerConfig>("kind = \"greedy\"")
        .unwrap_err()
        .to_string();
    assert!(error.contains("unknown variant `greedy`"), "{error}");
}

#[test]
fn planners_parse_from_toml() {
    let cases: &[(&str, &str)] = &[
        ("kind = \"information_mcts\"", "information_mcts"),
        ("kind = \"ucb_mcts\"\ndelta = 0.05", "ucb_mcts"),
        ("kind = \"pareto_mcts\"", "pareto_mcts"),
        (
            "kind = \"pareto_mcts\"\nname = \"pareto_info400\"\nchooser = { most_informative_first = 400 }",
            "pareto_info400",
        ),
        (
            "kind = \"weighted_sum_mcts\"\nweights = [1.0, 2.0]",
            "weighted_sum_mcts",
        ),
        ("kind = \"lawnmower\"\nspacing = 500.0", "lawnmower"),
    ];
    for (text, label) in cases {
        let planner: PlannerConfig = toml::from_str(text).unwrap();
        assert_eq!(planner.label(), *label, "{text}");
        planner.validate().unwrap();
    }
    let planner: PlannerConfig =
        toml::from_str("kind = \"pareto_mcts\"\nchooser = { most_informative_first = 400 }")
            .unwrap();
    assert_eq!(
        planner,
        PlannerConfig::ParetoMcts {
            name: None,
            chooser: ParetoChooser::MostInformativeFirst(400)
        }
    );
    let planner: PlannerConfig =
        toml::from_str("kind = \"pareto_mcts\"\nchooser = \"uniform\"").unwrap();
    assert_eq!(
        planner,
        PlannerConfig::ParetoMcts {
            name: None,
            chooser: ParetoChooser::Uniform
        }
    );
}

#[test]
fn mission_validation_names_the_key_and_value() {
    type Edit = fn(&mut MissionConfig);
    let cases: &[(Edit, &str, &str)] = &[
        (
            |m| m.sample_budget = 0,
            "mission.sample_budget",
            "must be > 0, got 0",
        ),
        (
            |m| m.checkpoint_every = 0,
            "mission.checkpoint_every",
            "got 0",
        ),
        (|m| m.start.x = f64::NAN, "mission.start.x", "got NaN"),
        (
            |m| m.robot.turning_radius = -1.0,
            "mission.robot.turning_radius",
            "got -1",
        ),
        (
            |m| m.robot.sampling_interval = 0.0,
            "mission.robot.sampling_interval",
            "got 0",
        ),
        (
            |m| m.robot.primitives.n_headings = 0,
            "mission.robot.primitives.n_headings",
            "got 0",
        ),
        (
            |m| m.robot.primitives.max_heading_change = 4.0,
            "mission.robot.primitives.max_heading_change",
            "got 4",
        ),
        (
            |m| m.robot.primitives.lengths = vec![],
            "mission.robot.primitives.lengths",
            "[]",
        ),
        (
            |m| m.robot.primitives.lengths = vec![1.0, -2.0],
            "mission.robot.primitives.lengths[1]",
            "got -2",
        ),
        (
            |m| m.sensor.noise_std = -0.1,
            "mission.sensor.noise_std",
            "got -0.1",
        ),
        (
            |m| m.gp.length_scale = 0.0,
            "mission.gp.length_scale",
            "got 0",
        ),
        (
            |m| m.gp.noise_variance = f64::INFINITY,
            "mission.gp.noise_variance",
            "got inf",
        ),
        (
            |m| m.gp.length_scale_bounds = [5.0, 1.0],
            "mission.gp.length_scale_bounds",
            "got [5, 1]",
        ),
        (
            |m| m.search.iterations = 0,
            "mission.search.iterations",
            "got 0",
        ),
        (
            |m| m.search.max_depth = 0,
            "mission.search.max_depth",
            "got 0",
        ),
        (
            |m| m.search.exploration = -1.0,
            "mission.search.exploration",
            "got -1",
        ),
    ];
    for (edit, key, value) in cases {
        let mut mission = MissionConfig::default();
        edit(&mut mission);
        let (got_key, reason) = invalid_key(mission.validate().unwrap_err());
        assert_eq!(&got_key, key);
        assert!(reason.contains(value), "{key}: {reason}");
    }
    let error = MissionConfig {
        sample_budget: 0,
        ..MissionConfig::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(
        error.to_string(),
        "mission.sample_budget must be > 0, got 0"
    );
}

#[test]
fn world_validation_names_the_key_and_value() {
    type Edit = fn(&mut WorldConfig);
    let cases: &[(Edit, &str, &str)] = &[
        (|w| w.width = 0.0, "world.width", "got 0"),
        (|w| w.height = f64::NAN, "world.height", "got NaN"),
        (|w| w.planning_rows = 1, "world.planning_rows", "got 1"),
        (|w| w.planning_cols = 0, "world.planning_cols", "got 0"),
        (
            |w| (w.planning_rows, w.planning_cols) = (120, 120),
            "world.planning_rows",
            "1583 MiB (120 x 120 cells",
        ),
        (
            |w| {
                (w.planning_rows, w.planning_cols) = (80, 80);
                w.planning_memory_limit_mb = 300;
            },
            "world.planning_rows",
            "over world.planning_memory_limit_mb = 300",
        ),
        (
            |w| w.estimation_grid = EstimationGrid::Cells { rows: 1, cols: 5 },
            "world.estimation_grid.rows",
            "got 1",
        ),
        (
            |w| {
                w.estimation_grid = EstimationGrid::Cells {
                    rows: 5000,
                    cols: 5000,
                }
            },
            "world.estimation_grid",
            "5000 x 5000",
        ),
        (
            |w| {
                if let FieldConfig::Synthetic(s) = &mut w.field {
                    s.n_sources = 0;
                }
            },
            "world.field.n_sources",
            "got 0",
        ),
        (
            |w| {
                if let FieldConfig::Synthetic(s) = &mut w.field {
                    s.spread = [0.0, 1.0];
                }
            },
            "world.field.spread",
            "got [0, 1]",
        ),
        (
            |w| {
                if let FieldConfig::Synthetic(s) = &mut w.field {
                    s.margin = 6_000.0;
                }
            },
            "world.field.margin",
            "got 6000",
        ),
        (
            |w| {
                w.field = FieldConfig::Grid(GridConfig {
                    path: "".into(),
                    array: None,
                    select: Default::default(),
                    crop: None,
                    normalise: true,
                    flip_rows: false,
                })
            },
            "world.field.path",
            "empty",
        ),
    ];
    for (edit, key, value) in cases {
        let mut world = WorldConfig::default();
        edit(&mut world);
        let (got_key, reason) = invalid_key(world.validate().unwrap_err());
        assert_eq!(&got_key, key);
        assert!(reason.contains(value), "{key}: {reason}");
    }
}

#[test]
fn planner_validation_names_the_key_and_value() {
    let cases: &[(PlannerConfig, &str, &str)] = &[
        (
            PlannerConfig::UcbMcts {
                name: None,
                delta: 1.5,
                beta_scale: 1.0,
            },
            "planners[0].delta",
            "got 1.5",
        ),
        (
            PlannerConfig::UcbMcts {
                name: None,
                delta: 0.1,
                beta_scale: -1.0,
            },
            "planners[0].beta_scale",
            "got -1",
        ),
        (
            PlannerConfig::ParetoMcts {
                name: None,
                chooser: ParetoChooser::MostInformativeFirst(0),
            },
            "planners[0].chooser.most_informative_first",
            "got 0",
        ),
        (
            PlannerConfig::WeightedSumMcts {
                name: None,
                weights: [0.0, 0.0],
            },
            "planners[0].weights",
            "all zero",
        ),
        (
            PlannerConfig::WeightedSumMcts {
                name: None,
                weights: [1.0, -1.0],
            },
            "planners[0].weights[1]",
            "got -1",
        ),
        (
            PlannerConfig::Lawnmower {
                name: None,
                spacing: 0.0,
            },
            "planners[0].spacing",
            "got 0",
        ),
        (
            PlannerConfig::InformationMcts {
                name: Some("has space".into()),
            },
            "planners[0].name",
            "\"has space\"",
        ),
    ];
    for (planner, key, value) in cases {
        let (got_key, reason) = invalid_key(planner.validate_at("planners[0]").unwrap_err());
        assert_eq!(&got_key, key);
        assert!(reason.contains(value), "{key}: {reason}");
    }
}
