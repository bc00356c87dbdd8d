//! Robot, workspace and motion-primitive library: validation, fan layout and admissibility.

use std::f64::consts::{PI, TAU};

use pmcts_motion::{MotionError, Pose2, PrimitiveLibrary, PrimitiveSet, Robot, Workspace};

fn angle_gap(a: f64, b: f64) -> f64 {
    let gap = (a - b).rem_euclid(TAU);
    gap.min(TAU - gap)
}

fn robot() -> Robot {
    Robot::new(2.0, 100.0, 50.0).unwrap()
}

fn workspace() -> Workspace {
    Workspace::new(0.0, 10_000.0, 0.0, 10_000.0).unwrap()
}

fn paper_library() -> PrimitiveLibrary {
    PrimitiveLibrary::new(robot(), &PrimitiveSet::paper([300.0, 600.0, 900.0])).unwrap()
}

#[test]
fn robot_rejects_bad_parameters() {
    let cases = [
        ((0.0, 1.0, 1.0), "speed", 0.0),
        ((-1.0, 1.0, 1.0), "speed", -1.0),
        ((1.0, 0.0, 1.0), "min_turning_radius", 0.0),
        (
            (1.0, f64::INFINITY, 1.0),
            "min_turning_radius",
            f64::INFINITY,
        ),
        ((1.0, 1.0, -0.5), "sampling_interval", -0.5),
    ];
    for ((speed, radius, interval), name, value) in cases {
        assert_eq!(
            Robot::new(speed, radius, interval),
            Err(MotionError::NotPositive { name, value })
        );
    }
    assert!(matches!(
        Robot::new(1.0, 1.0, f64::NAN),
        Err(MotionError::NotPositive {
            name: "sampling_interval",
            ..
        })
    ));
    let robot = robot();
    assert_eq!(
        (
            robot.speed(),
            robot.min_turning_radius(),
            robot.sampling_interval()
        ),
        (2.0, 100.0, 50.0)
    );
    let message = Robot::new(1.0, -3.0, 1.0).unwrap_err().to_string();
    assert!(
        message.contains("min_turning_radius") && message.contains("-3"),
        "{message}"
    );
}

#[test]
fn workspace_rejects_bad_bounds() {
    let cases = [
        (1.0, 1.0, 0.0, 1.0),
        (2.0, 1.0, 0.0, 1.0),
        (0.0, 1.0, 5.0, -5.0),
        (f64::NAN, 1.0, 0.0, 1.0),
        (0.0, f64::INFINITY, 0.0, 1.0),
    ];
    for (x_min, x_max, y_min, y_max) in cases {
        assert!(
            matches!(
                Workspace::new(x_min, x_max, y_min, y_max),
                Err(MotionError::InvalidWorkspace { .. })
            ),
            "{x_min} {x_max} {y_min} {y_max}"
        );
    }
    let workspace = Workspace::new(-1.0, 2.0, -3.0, 4.0).unwrap();
    assert_eq!(
        (
            workspace.x_min(),
            workspace.x_max(),
            workspace.y_min(),
            workspace.y_max()
        ),
        (-1.0, 2.0, -3.0, 4.0)
    );
    // (x, y, inside): bounds are inclusive, NaN is outside.
    let points = [
        (0.0, 0.0, true),
        (-1.0, 4.0, true),
        (2.0, -3.0, true),
        (2.1, 0.0, false),
        (0.0, -3.1, false),
        (f64::NAN, 0.0, false),
    ];
    for (x, y, inside) in points {
        assert_eq!(workspace.contains(x, y), inside, "({x}, {y})");
    }
}

#[test]
fn primitive_sets_reject_bad_layouts() {
    let fan = |n_headings, lengths: Vec<f64>, max_heading_change| PrimitiveSet::Fan {
        n_headings,
        lengths,
        max_heading_change,
    };
    let cases = [
        (fan(0, vec![1.0], 0.5), MotionError::EmptyPrimitiveSet),
        (fan(3, vec![], 0.5), MotionError::EmptyPrimitiveSet),
        (
            fan(3, vec![1.0, -2.0], 0.5),
            MotionError::NotPositive {
                name: "fan length",
                value: -2.0,
            },
        ),
        (
            fan(3, vec![1.0], 4.0),
            MotionError::HeadingChangeOutOfRange {
                max_heading_change: 4.0,
            },
        ),
        (
            fan(3, vec![1.0], -0.1),
            MotionError::HeadingChangeOutOfRange {
                max_heading_change: -0.1,
            },
        ),
        (PrimitiveSet::Goals(vec![]), MotionError::EmptyPrimitiveSet),
        (
            PrimitiveSet::Goals(vec![Pose2::new(0.0, 0.0, 1.0)]),
            MotionError::NotPositive {
                name: "goal distance",
                value: 0.0,
            },
        ),
    ];
    for (set, expected) in cases {
        assert_eq!(
            PrimitiveLibrary::new(robot(), &set),
            Err(expected),
            "{set:?}"
        );
    }
    assert!(matches!(
        PrimitiveLibrary::new(
            robot(),
            &PrimitiveSet::Goals(vec![Pose2::new(1.0, f64::NAN, 0.0)])
        ),
        Err(MotionError::NonFinitePose { .. })
    ));
    assert!(matches!(
        PrimitiveLibrary::new(robot(), &fan(2, vec![1.0], f64::NAN)),
        Err(MotionError::HeadingChangeOutOfRange { .. })
    ));
}

#[test]
fn paper_fan_has_fifteen_goals_on_a_fan() {
    let library = paper_library();
    assert_eq!(library.len(), 15);
    assert!(!library.is_empty());
    // Headings -60, -30, 0, 30, 60 degrees; for each, lengths 300, 600, 900.
    let deltas = [-PI / 3.0, -PI / 6.0, 0.0, PI / 6.0, PI / 3.0];
    let lengths = [300.0, 600.0, 900.0];
    for (index, goal) in library.relative_goals().iter().enumerate() {
        let (delta, length) = (deltas[index / 3], lengths[index % 3]);
        let expected = Pose2::new(length * delta.cos(), length * delta.sin(), delta);
        assert!(
            (goal.x - expected.x).abs() < 1e-9
                && (goal.y - expected.y).abs() < 1e-9
                && (goal.theta - expected.theta).abs() < 1e-12,
            "goal {index}: {goal:?} vs {expected:?}"
        );
    }
    // One heading: straight ahead only.
    let single = PrimitiveLibrary::new(
        robot(),
        &PrimitiveSet::Fan {
            n_headings: 1,
            lengths: vec![10.0, 20.0],
            max_heading_change: 1.0,
        },
    )
    .unwrap();
    assert_eq!(
        single.relative_goals(),
        &[Pose2::new(10.0, 0.0, 0.0), Pose2::new(20.0, 0.0, 0.0)]
    );
}

#[test]
fn open_water_offers_every_primitive_ending_at_its_goal() {
    let library = paper_library();
    let pose = Pose2::new(5_000.0, 5_000.0, 2.0);
    let mut primitives = Vec::new();
    assert_eq!(
        library.primitives_from(pose, &workspace(), &mut primitives),
        15
    );
    for (expected_index, primitive) in primitives.iter().enumerate() {
        assert_eq!(primitive.index, expected_index);
        let goal = library.goal(pose, primitive.index).unwrap();
        let end = primitive.path.end();
        assert!(
            (end.x - goal.x).abs() < 1e-6
                && (end.y - goal.y).abs() < 1e-6
                && angle_gap(end.theta, goal.theta) < 1e-9
        );
        assert_eq!(primitive.path.start(), pose);
        assert_eq!(primitive.path.radius(), 100.0);
        // A goal at straight-line distance l is at least l away along the path.
        let straight = library.relative_goals()[primitive.index];
        assert!(primitive.path.length() >= straight.x.hypot(straight.y) - 1e-9);
    }
    assert!(library.goal(pose, 15).is_none());
    assert!(library.path(pose, 15).is_none());
    // Appending keeps what was there.
    assert_eq!(
        library.primitives_from(pose, &workspace(), &mut primitives),
        15
    );
    assert_eq!(primitives.len(), 30);
}

#[test]
fn primitives_leaving_the_workspace_are_not_offered() {
    let library = paper_library();
    let workspace = workspace();
    // 450 m from the east edge, heading east.
    let pose = Pose2::new(9_550.0, 5_000.0, 0.0);
    let mut primitives = Vec::new();
    library.primitives_from(pose, &workspace, &mut primitives);
    let offered: Vec<usize> = primitives.iter().map(|primitive| primitive.index).collect();
    // Straight ahead: 300 m fits, 600 m and 900 m do not.
    assert!(
        offered.contains(&6) && !offered.contains(&7) && !offered.contains(&8),
        "{offered:?}"
    );
    let mut samples = Vec::new();
    for index in 0..library.len() {
        let path = library.path(pose, index).unwrap();
        samples.clear();
        path.sample_every(library.robot().sampling_interval(), &mut samples)
            .unwrap();
        let inside = samples
            .iter()
            .all(|sample| workspace.contains(sample.x, sample.y));
        assert_eq!(offered.contains(&index), inside, "primitive {index}");
    }
    // Outside the workspace nothing is offered.
    primitives.clear();
    assert_eq!(
        library.primitives_from(Pose2::new(-10.0, 5_000.0, 0.0), &workspace, &mut primitives),
        0
    );
    // A non-finite pose offers nothing (and does not panic).
    assert_eq!(
        library.primitives_from(
            Pose2::new(f64::NAN, 5_000.0, 0.0),
            &workspace,
            &mut primitives
        ),
        0
    );
}

#[test]
fn primitives_entering_a_masked_cell_are_not_offered() {
    let library = paper_library();
    let pose = Pose2::new(5_000.0, 5_000.0, 0.0);
    // Everything north of the robot's track is land.
    let land = |_x: f64, y: f64| y > 5_001.0;
    let mut primitives = Vec::new();
    library.primitives_from_masked(pose, &workspace(), &land, &mut primitives);
    let offered: Vec<usize> = primitives.iter().map(|primitive| primitive.index).collect();
    // Right turns and straight ahead stay south; left turns (heading change > 0) go north.
    assert_eq!(offered, (0..9).collect::<Vec<_>>());
    // A grid mask as a closure over cells: 100 m cells, one blocked cell straight ahead.
    let blocked = |x: f64, y: f64| (x / 100.0).floor() == 52.0 && (y / 100.0).floor() == 50.0;
    primitives.clear();
    library.primitives_from_masked(pose, &workspace(), &blocked, &mut primitives);
    let offered: Vec<usize> = primitives.iter().map(|primitive| primitive.index).collect();
    assert!(!offered.contains(&6) && !offered.contains(&7) && !offered.contains(&8));
    assert!(offered.contains(&0) && offered.contains(&14));
}

#[test]
fn robot_samples_along_an_executed_primitive() {
    let robot = Robot::new(2.0, 10.0, 3.0).unwrap();
    // (path length, expected sample arc lengths): the start is not sampled again.
    let cases: [(f64, &[f64]); 3] = [
        (10.0, &[3.0, 6.0, 9.0]),
        (9.0, &[3.0, 6.0, 9.0]),
        (2.0, &[]),
    ];
    for (length, expected) in cases {
        let path = pmcts_motion::DubinsPath::new(
            Pose2::new(0.0, 0.0, 0.0),
            10.0,
            pmcts_motion::Word::LSL,
            [0.0, length, 0.0],
        )
        .unwrap();
        let mut samples = Vec::new();
        assert_eq!(robot.sample_along(&path, &mut samples), expected.len());
        for (sample, s) in samples.iter().zip(expected) {
            assert!((sample.x - s).abs() < 1e-12 && sample.y.abs() < 1e-12);
        }
        assert!((robot.travel_time(&path) - length / 2.0).abs() < 1e-12);
    }
}

#[test]
fn compose_moves_relative_poses_into_the_world() {
    let pose = Pose2::new(1.0, 2.0, PI / 2.0);
    let goal = pose.compose(Pose2::new(3.0, 1.0, 0.5));
    assert!(
        (goal.x - 0.0).abs() < 1e-12
            && (goal.y - 5.0).abs() < 1e-12
            && (goal.theta - (PI / 2.0 + 0.5)).abs() < 1e-12
    );
}

#[cfg(feature = "serde")]
#[test]
fn configurations_round_trip_through_json() {
    let robot = robot();
    let json = serde_json::to_string(&robot).unwrap();
    assert_eq!(serde_json::from_str::<Robot>(&json).unwrap(), robot);
    let error = serde_json::from_str::<Robot>(
        r#"{"speed":1.0,"min_turning_radius":-2.0,"sampling_interval":1.0}"#,
    )
    .unwrap_err();
    assert!(error.to_string().contains("min_turning_radius"), "{error}");
    assert!(
        serde_json::from_str::<Robot>(
            r#"{"speed":1.0,"min_turning_radius":2.0,"sampling_interval":1.0,"extra":0}"#
        )
        .is_err()
    );
    let workspace = workspace();
    let json = serde_json::to_string(&workspace).unwrap();
    assert_eq!(serde_json::from_str::<Workspace>(&json).unwrap(), workspace);
    assert!(
        serde_json::from_str::<Workspace>(r#"{"x_min":1.0,"x_max":0.0,"y_min":0.0,"y_max":1.0}"#)
            .is_err()
    );
    let set = PrimitiveSet::paper([1.0, 2.0, 3.0]);
    let json = serde_json::to_string(&set).unwrap();
    assert_eq!(serde_json::from_str::<PrimitiveSet>(&json).unwrap(), set);
    let word: pmcts_motion::Word = serde_json::from_str("\"RLR\"").unwrap();
    assert_eq!(word, pmcts_motion::Word::RLR);
}
