//! The online planner: a robot's loop of observe and plan, with its own field, mask and budget.

use std::time::Duration;

use pmcts_core::search::Budget;
use pmcts_motion::Pose2;
use pmcts_sim::config::MissionConfig;
use pmcts_sim::online::OnlinePlanner;
use pmcts_sim::planner::Motion;
use pmcts_sim::world::{CellMask, Mask};
use pmcts_sim::{GridSpec, SimError};

use crate::common;
use crate::common::pareto;

fn mission() -> MissionConfig {
    common::quick_mission(120, 8)
}

fn area() -> GridSpec {
    GridSpec::over(30, 30, 10_000.0, 10_000.0)
}

/// A Pareto MCTS online planner over [`area`] with the quick mission, seeded by `seed`.
fn pareto_planner(seed: u64) -> OnlinePlanner {
    pareto_planner_in(None, seed)
}

/// [`pareto_planner`] keeping off what `mask` forbids.
fn pareto_planner_in(mask: Option<&dyn Mask>, seed: u64) -> OnlinePlanner {
    OnlinePlanner::new(
        &mission().validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        mask,
        seed,
    )
    .unwrap()
}

/// The user's field: a bump in the north-east.
fn field(x: f64, y: f64) -> f64 {
    (-((x - 7_000.0).powi(2) + (y - 7_500.0).powi(2)) / (2.0 * 1_500.0_f64.powi(2))).exp()
}

/// Drives `decisions` plans, observing the field at every waypoint; returns the plans' paths
/// and primitives.
fn drive(online: &mut OnlinePlanner, decisions: usize) -> Vec<(Option<usize>, Vec<[f64; 2]>)> {
    let mut pose = Pose2::new(1_000.0, 1_000.0, 0.8);
    let mut driven = Vec::new();
    for _ in 0..decisions {
        let plan = online.plan(pose).unwrap();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        online.observe(&points, &values).unwrap();
        pose = plan.path.end();
        driven.push((plan.primitive, points));
    }
    driven
}

#[test]
fn a_plan_has_waypoints_a_pareto_set_and_a_time() {
    let mut online = pareto_planner(3);
    let pose = Pose2::new(1_000.0, 1_000.0, 0.8);
    let plan = online.plan(pose).unwrap();
    let primitive = plan.primitive.unwrap();
    assert_eq!(plan.iterations, 120);
    assert!(plan.elapsed > Duration::ZERO);
    // Waypoints every 200 m of arc length along the path.
    let interval = mission().robot.sampling_interval;
    assert_eq!(
        plan.waypoints.len(),
        (plan.path.length() / interval).floor() as usize
    );
    for (k, waypoint) in plan.waypoints.iter().enumerate() {
        let expected = plan.path.sample((k + 1) as f64 * interval);
        assert!((waypoint.x - expected.x).abs() < 1e-9 && (waypoint.y - expected.y).abs() < 1e-9);
    }
    // The root's Pareto set: valid, non-dominated indices, the visits add up, the chosen
    // primitive among the root's children.
    assert!(!plan.pareto_front.is_empty());
    let visits: u64 = plan.root.iter().map(|child| child.n_visits).sum();
    assert_eq!(visits, plan.iterations);
    for &i in &plan.pareto_front {
        let a = &plan.root[i].mean_return;
        assert_eq!(a.len(), 2);
        for b in plan.root.iter().map(|child| &child.mean_return) {
            let dominates = b[0] >= a[0] && b[1] >= a[1] && (b[0] > a[0] || b[1] > a[1]);
            assert!(!dominates, "{a:?} in the front is dominated by {b:?}");
        }
    }
    assert!(plan.root.iter().any(|child| child.action == primitive));
}

#[test]
fn the_same_seed_and_samples_give_the_same_plans_and_the_map_learns_the_field() {
    let mut first = pareto_planner(5);
    let mut second = pareto_planner(5);
    let a = drive(&mut first, 6);
    let b = drive(&mut second, 6);
    assert_eq!(a, b);
    assert_eq!(
        first.samples().len(),
        a.iter().map(|(_, p)| p.len()).sum::<usize>()
    );

    // The estimate on a finer grid than the planning grid, with its deviation.
    let fine = GridSpec::over(60, 60, 10_000.0, 10_000.0);
    let estimate = first.estimate(fine, true).unwrap();
    let std_dev = estimate.std_dev.unwrap();
    assert_eq!((estimate.mean.len(), std_dev.len()), (3_600, 3_600));
    let sample = first.samples()[first.samples().len() / 2];
    let cell = fine.cell_of(sample.x, sample.y);
    assert!((estimate.mean[cell] - field(sample.x, sample.y)).abs() < 0.1);
    let far = fine.cell_of(9_900.0, 100.0);
    assert!(std_dev[cell] < std_dev[far]);
    // On the planning grid it is the planning posterior's own mean.
    let planning = first.estimate(area(), false).unwrap();
    let mut own = vec![0.0; area().len()];
    first.posterior().means(&mut own);
    assert_eq!(planning.mean, own);
}

#[test]
fn a_restored_state_plans_as_the_original() {
    let mut original = pareto_planner(8);
    drive(&mut original, 5);
    let state = original.state().clone();
    let mut restored = OnlinePlanner::resume(
        &mission().validate().unwrap(),
        &pareto().validate().unwrap(),
        pmcts_sim::world::Surroundings {
            planning: area(),
            mask: None,
        },
        state,
    )
    .unwrap();
    let pose = Pose2::new(5_000.0, 5_000.0, 0.0);
    let (a, b) = (original.plan(pose).unwrap(), restored.plan(pose).unwrap());
    assert_eq!((a.primitive, &a.root), (b.primitive, &b.root));
}

#[test]
fn a_mask_keeps_the_robot_off_forbidden_cells() {
    // The western third is forbidden.
    let grid = GridSpec::over(30, 30, 10_000.0, 10_000.0);
    let allowed: Vec<bool> = (0..grid.len()).map(|cell| cell % 30 >= 10).collect();
    let mask = CellMask::new(grid, allowed).unwrap();
    let mut online = pareto_planner_in(Some(&mask), 2);
    let mut pose = Pose2::new(5_000.0, 1_000.0, 1.2);
    for _ in 0..6 {
        let plan = online.plan(pose).unwrap();
        for waypoint in &plan.waypoints {
            assert!(
                waypoint.x >= 10_000.0 / 3.0 - 1e-9,
                "({}, {})",
                waypoint.x,
                waypoint.y
            );
        }
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        online.observe(&points, &values).unwrap();
        pose = plan.path.end();
    }
    assert!(CellMask::new(grid, vec![true; 3]).is_err());
    assert!(CellMask::new(grid, vec![false; grid.len()]).is_err());
}

#[test]
fn bad_samples_and_budgets_are_errors_that_change_nothing() {
    let mut online = pareto_planner(1);
    let key = |error: SimError| match error {
        SimError::InvalidConfig { key, reason } => (key, reason),
        other => panic!("expected InvalidConfig, got {other:?}"),
    };
    let (k, reason) = key(online.observe(&[[1.0, 2.0]], &[]).unwrap_err());
    assert_eq!(k, "observe");
    assert!(reason.contains("1 points and 0 values"), "{reason}");
    let (_, reason) = key(online
        .observe(&[[1.0, 2.0], [f64::NAN, 3.0]], &[0.1, 0.2])
        .unwrap_err());
    assert!(reason.contains("sample 1"), "{reason}");
    let (_, reason) = key(online.observe(&[[1.0, 2.0]], &[f64::INFINITY]).unwrap_err());
    assert!(reason.contains("sample 0"), "{reason}");
    assert!(online.samples().is_empty(), "nothing was added");

    assert_eq!(
        key(online.set_budget(Budget::iterations(0)).unwrap_err()).0,
        "budget"
    );
    assert!(
        online
            .estimate(GridSpec::over(0, 5, 1.0, 1.0), false)
            .is_err()
    );
    let (k, _) = key(OnlinePlanner::new(
        &mission().validate().unwrap(),
        &pareto().validate().unwrap(),
        GridSpec::over(1, 30, 1.0, 1.0),
        None,
        1,
    )
    .unwrap_err());
    assert_eq!(k, "area");
    let mut bad = mission();
    bad.sample_budget = 0;
    assert_eq!(
        key(bad
            .validate()
            .and_then(|bad| OnlinePlanner::new(&bad, &pareto().validate()?, area(), None, 1))
            .unwrap_err())
        .0,
        "mission.sample_budget"
    );
}

#[test]
fn a_wall_time_budget_stops_the_search_early() {
    let mut online = pareto_planner(4);
    online
        .set_budget(Budget::iterations_and_time(
            100_000_000,
            Duration::from_millis(30),
        ))
        .unwrap();
    let plan = online.plan(Pose2::new(1_000.0, 1_000.0, 0.8)).unwrap();
    assert!(plan.iterations > 0 && plan.iterations < 100_000_000);
    assert!(plan.primitive.is_some());
}

/// A pond of `rows x cols` cells of the 30 x 30 area (333 m cells), its south-west cell at
/// (`row`, `col`); everything else is land.
fn pond(row: usize, col: usize, rows: usize, cols: usize) -> CellMask {
    let grid = area();
    let allowed = (0..grid.len())
        .map(|cell| {
            let (r, c) = (cell / 30, cell % 30);
            (row..row + rows).contains(&r) && (col..col + cols).contains(&c)
        })
        .collect();
    CellMask::new(grid, allowed).unwrap()
}

#[test]
fn a_pose_outside_the_area_or_on_land_is_an_error_naming_the_pose() {
    let mask = pond(10, 10, 10, 10);
    let mut online = pareto_planner_in(Some(&mask), 1);
    for (pose, words) in [
        (Pose2::new(1e9, 0.0, 0.0), "outside the area"),
        (Pose2::new(5_000.0, -1.0, 0.0), "outside the area"),
        (Pose2::new(1_000.0, 1_000.0, 0.0), "masked cell"),
        (Pose2::new(5_000.0, 5_000.0, f64::NAN), "not finite"),
    ] {
        match online.plan(pose).unwrap_err() {
            SimError::InvalidConfig { key, reason } => {
                assert_eq!(key, "pose");
                assert!(reason.contains(words), "{reason}");
            }
            other => panic!("expected a pose error, got {other}"),
        }
    }
    assert_eq!(online.state().decisions(), 0, "nothing was planned");
    assert!(online.plan(Pose2::new(5_000.0, 5_000.0, 0.0)).is_ok());
}

#[test]
fn a_robot_in_a_pond_too_small_to_turn_in_is_stuck_and_nothing_changes() {
    // 2 x 2 cells: 667 m across, less than a loiter circle with its clearance needs from the
    // centre (250 m radius on either side of the heading).
    let mask = pond(14, 14, 2, 2);
    let mut online = pareto_planner_in(Some(&mask), 1);
    let centre = Pose2::new(5_000.0, 5_000.0, 0.0);
    for _ in 0..2 {
        match online.plan(centre).unwrap_err() {
            SimError::Stuck { x, y, reason, .. } => {
                assert_eq!((x, y), (5_000.0, 5_000.0));
                assert!(reason.contains("loiter circle"), "{reason}");
            }
            other => panic!("expected Stuck, got {other}"),
        }
    }
    assert_eq!(online.state().decisions(), 0);
}

#[test]
fn a_robot_with_no_admissible_primitive_loiters_on_water() {
    // 4 x 4 cells (1333 m): room for a loiter circle from the centre, and for a primitive only
    // at some headings. Whatever the robot does, it stays in the pond; it loiters, and
    // loitering a whole circle without a primitive ends in Stuck.
    let mask = pond(13, 13, 4, 4);
    let mut online = pareto_planner_in(Some(&mask), 1);
    let mut pose = Pose2::new(5_000.0, 5_000.0, 0.0);
    let (low, high) = (13.0 * 10_000.0 / 30.0, 17.0 * 10_000.0 / 30.0);
    let circle = 2.0 * std::f64::consts::PI * 250.0;
    let (mut loiters, mut primitives, mut loitered) = (0, 0, 0.0_f64);
    for _ in 0..40 {
        let plan = match online.plan(pose) {
            Ok(plan) => plan,
            Err(SimError::Stuck { reason, .. }) => {
                assert!(reason.contains("no escape path"), "{reason}");
                break;
            }
            Err(other) => panic!("{other}"),
        };
        let mut points = Vec::new();
        plan.path.sample_every(5.0, &mut points).unwrap();
        for p in &points {
            assert!(
                (low..=high).contains(&p.x) && (low..=high).contains(&p.y),
                "{p:?}"
            );
        }
        if plan.motion == Motion::Loiter {
            assert!(plan.primitive.is_none());
            loiters += 1;
            loitered += plan.path.length();
            assert!(loitered <= circle + 1e-6, "loitered {loitered} m");
        } else {
            primitives += 1;
            loitered = 0.0;
        }
        pose = plan.path.end();
    }
    assert!(loiters > 0, "{loiters} loiters, {primitives} primitives");
}

/// The land of a 30 x 30 crop of the NEMO field (`#`, north up: the first row is row 29) on
/// which a Pareto MCTS mission of the `ocean-worlds` experiment (world 5) ended stuck after
/// 376 samples, in the pocket at rows 22-23, columns 23-27 (x 7667-9333 m, y 7333-8000 m),
/// whose ways out are a channel one cell wide to the west (row 23, columns 21-22) and a gap to
/// the north-east: after a whole loiter circle with no admissible primitive, the pose where the
/// robot finished it had no escape path either, and the mission ended there.
const POCKET: [&str; 30] = [
    "...................#########..",
    "...................#########..",
    "...................#########..",
    "...................#########..",
    "...................########...",
    ".....................#####....",
    "............................##",
    "......................#....###",
    "......................########",
    ".....................#########",
    "...................###########",
    "...................###########",
    "..................############",
    "..................############",
    "..................############",
    ".................#############",
    "...............###############",
    "...............###############",
    "..............################",
    ".............#################",
    ".............#################",
    "............##################",
    "............##################",
    "............##################",
    "............##################",
    "............##################",
    "............##################",
    "............##################",
    "............##################",
    "...........###################",
];

/// Another `ocean-worlds` crop (world 14), where Pareto MCTS ended stuck after 531 samples in
/// the pocket at rows 1-2, columns 21-24 (x 7000-8333 m, y 333-1000 m): its only way out is
/// the strip of row 0 to the west, 333 m between a coast and the workspace's edge, too narrow
/// for a loiter circle for 1.3 km. No Dubins path to a goal of the coarse escape lattice (cell
/// centres 250 m from the edge) stays in the strip, and only from a few poses of the loiter
/// circle does one to a goal of the finer lattice (125 m from the edge).
const STRIP: [&str; 30] = [
    "........................##..##",
    ".......................#######",
    "......................########",
    "......................########",
    ".....................#########",
    "....................##########",
    "....................##########",
    "....................##########",
    "....................##########",
    "....................##########",
    "....................#######..#",
    "....................#######..#",
    "....................#######..#",
    "....................#######..#",
    "....................#######..#",
    "....................#######..#",
    "....................#######..#",
    "...................#######....",
    "...................#######....",
    "...................########...",
    "..................#########...",
    "..................##########..",
    ".................############.",
    ".................############.",
    "......#..........############.",
    "..................##########..",
    "..................##########..",
    "...................###..#####.",
    "...................##....####.",
    ".........................####.",
];

/// The motions of 30 decisions from `pose` on the 30 x 30 `land` map (`#`, north up), and the
/// robot's position after each; every point of every plan (each 5 m) is checked to be on water,
/// and none may end in `Stuck`.
fn drive_on(land: &[&str; 30], mut pose: Pose2) -> (Vec<Motion>, Vec<(i64, i64)>) {
    let grid = area();
    let allowed: Vec<bool> = (0..grid.len())
        .map(|cell| land[29 - cell / 30].as_bytes()[cell % 30] == b'.')
        .collect();
    let mask = CellMask::new(grid, allowed.clone()).unwrap();
    let on_water = |x: f64, y: f64| {
        let per_metre = 30.0 / 10_000.0;
        let (row, col) = ((y * per_metre) as usize, (x * per_metre) as usize);
        row < 30 && col < 30 && allowed[row * 30 + col]
    };
    let mut online = pareto_planner_in(Some(&mask), 1);
    let mut motions = Vec::new();
    let mut ends = Vec::new();
    for _ in 0..30 {
        let plan = match online.plan(pose) {
            Ok(plan) => plan,
            Err(error) => panic!("after {motions:?}: {error}"),
        };
        let mut points = Vec::new();
        plan.path.sample_every(5.0, &mut points).unwrap();
        for p in &points {
            assert!(
                on_water(p.x, p.y),
                "{:?} at {p:?} is not on water",
                plan.motion
            );
        }
        motions.push(plan.motion);
        pose = plan.path.end();
        ends.push((pose.x.round() as i64, pose.y.round() as i64));
    }
    (motions, ends)
}

/// A whole loiter circle without a primitive, then an escape (from the robot's pose, or from
/// the pose of the circle it loiters on to), and out of the pocket.
fn assert_escapes(motions: &[Motion], ends: &[(i64, i64)], out: impl Fn(i64, i64) -> bool) {
    assert!(
        motions[..5].iter().all(|m| *m == Motion::Loiter),
        "{motions:?}"
    );
    let escape = motions
        .iter()
        .position(|m| *m == Motion::Escape)
        .unwrap_or_else(|| panic!("no escape: {motions:?}"));
    assert!(escape <= 6, "{motions:?}");
    assert!(
        motions[..escape].iter().all(|m| *m == Motion::Loiter),
        "{motions:?}"
    );
    assert_eq!(motions[escape + 1], Motion::Primitive, "{motions:?}");
    assert!(
        ends[escape..].iter().any(|&(x, y)| out(x, y)),
        "never left the pocket: {motions:?} {ends:?}"
    );
}

#[test]
fn a_robot_in_a_pocket_escapes_instead_of_ending_stuck() {
    // Where the mission ended stuck, after its loiter circle.
    let start = Pose2::new(
        8_211.508_818_881_14,
        7_866.610_529_182_976,
        0.392_699_081_698_733_5,
    );
    let (motions, ends) = drive_on(&POCKET, start);
    assert_escapes(&motions, &ends, |x, y| {
        !(7_667..=9_333).contains(&x) || !(7_333..=8_000).contains(&y)
    });
}

#[test]
fn a_robot_in_a_pocket_off_a_narrow_strip_loiters_to_the_pose_that_faces_it_and_escapes() {
    // Where the mission ended stuck.
    for start in [
        Pose2::new(
            7_879.272_432_710_397,
            505.559_087_559_095_25,
            1.439_896_632_895_327_3,
        ),
        Pose2::new(
            7_872.892_673_939_212,
            602.895_396_889_738_3,
            1.832_595_714_594_052,
        ),
    ] {
        let (motions, ends) = drive_on(&STRIP, start);
        // Out along the strip, west of the coast at columns 19-20.
        assert_escapes(&motions, &ends, |x, y| x < 6_333 && y < 1_000);
    }
}

#[test]
fn a_whole_loiter_circle_without_a_primitive_ends_in_stuck() {
    // Primitives 3 km long never fit a 1333 m pond; the loiter circle does.
    let mask = pond(13, 13, 4, 4);
    let mut mission = mission();
    mission.robot.primitives.lengths = vec![3_000.0];
    let mut online = OnlinePlanner::new(
        &mission.validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        Some(&mask),
        1,
    )
    .unwrap();
    let start = Pose2::new(5_000.0, 5_000.0, 0.0);
    let mut pose = start;
    let mut loitered = 0.0;
    let error = loop {
        match online.plan(pose) {
            Ok(plan) => {
                assert_eq!(plan.motion, Motion::Loiter);
                assert_eq!(plan.waypoints.len(), 1, "one sample per 294.5 m step");
                loitered += plan.path.length();
                pose = plan.path.end();
            }
            Err(error) => break error,
        }
    };
    // The circle (1571 m) is checked every 98.2 m (16 points); a step is the fewest of those
    // that make a sampling interval, 3 (294.5 m): 5 steps fit, the 6th would not.
    let unit = 2.0 * std::f64::consts::PI * 250.0 / 16.0;
    assert_eq!(online.state().decisions(), 5);
    assert!((loitered - 15.0 * unit).abs() < 1e-6, "{loitered}");
    match error {
        SimError::Stuck { reason, .. } => {
            assert!(reason.contains("whole loiter circle"), "{reason}")
        }
        other => panic!("expected Stuck, got {other}"),
    }
    // The robot went round its circle: it is back within one check interval of its start.
    assert!(pose.distance(start) < unit + 1e-6);
}

#[test]
fn predictions_at_points_match_the_map_and_add_the_noise_when_asked() {
    let mut online = pareto_planner(3);
    let points: Vec<[f64; 2]> = (0..40)
        .map(|i| [500.0 + 230.0 * i as f64, 9_000.0 - 200.0 * i as f64])
        .collect();
    let values: Vec<f64> = points.iter().map(|p| (p[0] / 2_000.0).sin()).collect();
    online.observe(&points, &values).unwrap();
    // At the cell centres of a grid, the map's numbers.
    let grid = GridSpec::over(7, 9, 10_000.0, 10_000.0);
    let centres: Vec<[f64; 2]> = grid.centres().chunks(2).map(|c| [c[0], c[1]]).collect();
    let map = online.estimate(grid, true).unwrap();
    let (mean, std) = online.predict(&centres, true, false).unwrap();
    assert_eq!(mean, map.mean);
    assert_eq!(std.as_ref(), map.std_dev.as_ref());
    // The noise of a reading added: larger everywhere, by the model's noise.
    let (_, noisy) = online.predict(&centres, false, true).unwrap();
    let (std, noisy) = (std.unwrap(), noisy.unwrap());
    assert!(std.iter().zip(&noisy).all(|(s, n)| n > s));
    let gap = noisy[0] * noisy[0] - std[0] * std[0];
    assert!(
        noisy
            .iter()
            .zip(&std)
            .all(|(n, s)| ((n * n - s * s) - gap).abs() < 1e-9 * gap.max(1.0))
    );
    let (_, none) = online.predict(&centres, false, false).unwrap();
    assert!(none.is_none());
    assert!(matches!(
        online.predict(&[[f64::NAN, 1.0]], false, false),
        Err(SimError::InvalidConfig { key, .. }) if key == "points"
    ));
}

/// A planner over [`area`] whose GP standardises the readings (`normalize_output`).
fn standardising_planner() -> OnlinePlanner {
    let mut mission = mission();
    mission.gp.normalize_output = true;
    OnlinePlanner::new(
        &mission.validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        None,
        5,
    )
    .unwrap()
}

#[test]
fn a_standardising_model_maps_readings_in_any_units_from_the_first_sample() {
    // With `normalize_output` the hyperparameters refer to standardised readings, so the map
    // of readings `c y + b` must be `c` times the map of `y`, plus `b`, and its standard
    // deviations `c` times as large, before any refit too: grey levels (0-255) and a field
    // in [0, 1] give the same picture.
    let points: Vec<[f64; 2]> = (0..12)
        .map(|i| [800.0 + 700.0 * i as f64, 1_200.0 + 500.0 * i as f64])
        .collect();
    let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
    let (c, b) = (255.0, 40.0);
    let scaled: Vec<f64> = values.iter().map(|v| c * v + b).collect();
    let probe: Vec<[f64; 2]> = vec![[500.0, 9_500.0], [5_000.0, 5_000.0], [9_000.0, 1_000.0]];
    let mut unit = standardising_planner();
    let mut grey = standardising_planner();
    // In two batches: the second one too must see the standardisation of all samples so far.
    for (lo, hi) in [(0, 5), (5, 12)] {
        unit.observe(&points[lo..hi], &values[lo..hi]).unwrap();
        grey.observe(&points[lo..hi], &scaled[lo..hi]).unwrap();
        let (m1, s1) = unit.predict(&probe, true, true).unwrap();
        let (m2, s2) = grey.predict(&probe, true, true).unwrap();
        for ((m1, m2), (s1, s2)) in m1.iter().zip(&m2).zip(s1.unwrap().iter().zip(&s2.unwrap())) {
            assert!(
                (c * m1 + b - m2).abs() < 1e-6 * c,
                "mean {m2} is not {c} x {m1} + {b}"
            );
            assert!(
                (c * s1 - s2).abs() < 1e-6 * c * s1,
                "std {s2} is not {c} x {s1}"
            );
        }
    }
    // A restored state rebuilds the same model.
    let restored = OnlinePlanner::resume(
        grey.mission(),
        &pareto().validate().unwrap(),
        pmcts_sim::world::Surroundings {
            planning: area(),
            mask: None,
        },
        grey.state().clone(),
    )
    .unwrap();
    assert_eq!(
        restored.predict(&probe, true, true).unwrap(),
        grey.predict(&probe, true, true).unwrap()
    );
}
