//! What a robot's control loop relies on from the online planner: bad input is refused and
//! changes nothing, a failing model update leaves the previous model in use and is reported, a
//! deadline-bound plan leaves refits to a call of their own, and a saved planner comes back bit
//! for bit after a restart.

use std::path::PathBuf;
use std::time::Duration;

use pmcts_core::search::Budget;
use pmcts_motion::Pose2;
use pmcts_sim::config::{GpModelKind, MissionConfig};
use pmcts_sim::online::{Estimate, ModelUpdate, OnlinePlanner, Plan};
use pmcts_sim::world::CellMask;
use pmcts_sim::{GridSpec, SimError};

use crate::common;
use crate::common::pareto;

fn mission() -> MissionConfig {
    common::quick_mission(80, 6)
}

fn area() -> GridSpec {
    GridSpec::over(20, 20, 10_000.0, 10_000.0)
}

fn planner(mission: &MissionConfig, seed: u64) -> OnlinePlanner {
    OnlinePlanner::new(
        &mission.validate().unwrap(),
        &pareto().validate().unwrap(),
        area(),
        None,
        seed,
    )
    .unwrap()
}

fn field(x: f64, y: f64) -> f64 {
    (-((x - 7_000.0).powi(2) + (y - 6_500.0).powi(2)) / (2.0 * 1_500.0_f64.powi(2))).exp()
}

fn start() -> Pose2 {
    Pose2::new(1_500.0, 1_500.0, 0.8)
}

/// One decision of the loop: plan from `pose`, observe the field along the plan, return the
/// plan and the next pose.
fn step(online: &mut OnlinePlanner, pose: Pose2) -> (Plan, Pose2) {
    let plan = online.plan(pose).unwrap();
    let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
    let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
    online.observe(&points, &values).unwrap();
    online.update_model().unwrap();
    let next = plan.path.end();
    (plan, next)
}

fn drive(online: &mut OnlinePlanner, mut pose: Pose2, decisions: usize) -> (Vec<Plan>, Pose2) {
    let mut plans = Vec::new();
    for _ in 0..decisions {
        let (plan, next) = step(online, pose);
        plans.push(timeless(plan));
        pose = next;
    }
    (plans, pose)
}

/// The plan without its wall time, the one field that may differ between equal plans.
fn timeless(mut plan: Plan) -> Plan {
    plan.elapsed = Duration::ZERO;
    plan
}

fn map(online: &OnlinePlanner) -> Estimate {
    online.estimate(online.planning_grid(), true).unwrap()
}

fn config_error(error: SimError) -> (String, String) {
    match error {
        SimError::InvalidConfig { key, reason } => (key, reason),
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

/// Points, values, and words the error must contain.
type BadBatch<'a> = (&'a [[f64; 2]], &'a [f64], &'a str);

#[test]
fn bad_samples_are_refused_whole_and_change_nothing() {
    let mut online = planner(&mission(), 1);
    let (_, pose) = drive(&mut online, start(), 2);
    let samples = online.samples().to_vec();
    let before = map(&online);
    let good = [2_000.0, 2_000.0];
    let cases: [BadBatch<'_>; 6] = [
        (
            &[good, [1e9, 0.0]],
            &[0.1, 0.2],
            "sample 1, (1000000000, 0)",
        ),
        (&[good, [-0.5, 10.0]], &[0.1, 0.2], "outside the area"),
        (&[good, [f64::NAN, 3.0]], &[0.1, 0.2], "sample 1"),
        (&[good], &[f64::INFINITY], "not finite"),
        (&[good, good], &[0.1], "2 points and 1 values"),
        (
            &[good, [3_000.0, 10_000.5]],
            &[0.1, 0.2],
            "outside the area",
        ),
    ];
    for (points, values, words) in cases {
        let (key, reason) = config_error(online.observe(points, values).unwrap_err());
        assert_eq!(key, "observe");
        assert!(reason.contains(words), "{words:?} not in {reason:?}");
        assert_eq!(online.samples(), &samples[..], "{reason}");
        assert_eq!(map(&online), before, "{reason}");
    }
    // The planner works on as if nothing had been offered: a twin that was never offered the
    // bad samples plans the same.
    let mut twin = planner(&mission(), 1);
    drive(&mut twin, start(), 2);
    assert_eq!(drive(&mut online, pose, 2).0, drive(&mut twin, pose, 2).0);
}

#[test]
fn a_batch_whose_values_overflow_the_model_is_refused_and_the_model_restored() {
    let mut online = planner(&mission(), 2);
    let mut twin = planner(&mission(), 2);
    let (_, pose) = drive(&mut online, start(), 2);
    drive(&mut twin, start(), 2);
    let before = map(&online);
    // Finite values, but their differences overflow the conditioning.
    let points: Vec<[f64; 2]> = (0..6)
        .map(|i| [3_000.0 + 150.0 * f64::from(i), 4_000.0])
        .collect();
    let values: Vec<f64> = (0..6)
        .map(|i| if i % 2 == 0 { 7e307 } else { -7e307 })
        .collect();
    let (key, reason) = config_error(online.observe(&points, &values).unwrap_err());
    assert_eq!(key, "observe");
    assert!(reason.contains("overflow"), "{reason}");
    assert_eq!(online.samples(), twin.samples());
    assert_eq!(map(&online), before);
    assert!(before.mean.iter().all(|m| m.is_finite()));
    assert_eq!(drive(&mut online, pose, 3).0, drive(&mut twin, pose, 3).0);
}

#[test]
fn a_refit_that_fails_is_reported_and_the_previous_hyperparameters_stay() {
    let mut mission = mission();
    mission.gp.refit_every = 1;
    let mut online = planner(&mission, 3);
    // Finite values so large that every start of the hyperparameter search fails, while
    // the model itself takes them.
    let points: Vec<[f64; 2]> = (0..8)
        .map(|i| {
            [
                1_000.0 + 900.0 * f64::from(i),
                2_000.0 + 500.0 * f64::from(i),
            ]
        })
        .collect();
    let values: Vec<f64> = (0..8)
        .map(|i| if i % 2 == 0 { 1e200 } else { -1e200 })
        .collect();
    online.observe(&points, &values).unwrap();
    let hyperparameters = online.state().hyperparameters();
    let first = online.plan(start()).unwrap();
    assert_eq!(first.model_update, ModelUpdate::NotDue);
    // The update after the first decision is due: update_model reports the failure ...
    match online.update_model().unwrap() {
        ModelUpdate::RefitFailed(reason) => {
            assert!(reason.contains("hyperparameter search failed"), "{reason}")
        }
        other => panic!("expected RefitFailed, got {other:?}"),
    }
    assert_eq!(online.state().hyperparameters(), hyperparameters);
    assert_eq!(online.update_model().unwrap(), ModelUpdate::NotDue);
    // ... and the next plans work, reporting the next failure themselves.
    let second = online.plan(first.path.end()).unwrap();
    assert!(second.primitive.is_some());
    let third = online.plan(second.path.end()).unwrap();
    assert!(
        matches!(third.model_update, ModelUpdate::RefitFailed(_)),
        "{:?}",
        third.model_update
    );
    assert_eq!(online.state().hyperparameters(), hyperparameters);
    assert!(third.primitive.is_some());
}

#[test]
fn a_deadline_bound_plan_defers_a_due_refit_to_update_model() {
    let mission = mission();
    let mut online = planner(&mission, 4);
    let mut pose = start();
    for _ in 0..2 {
        let plan = online.plan(pose).unwrap();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        online.observe(&points, &values).unwrap();
        pose = plan.path.end();
    }
    // A refit is due after decision 2 (refit_every = 2, enough samples).
    online
        .set_budget(Budget::iterations_and_time(
            1_000_000,
            Duration::from_millis(20),
        ))
        .unwrap();
    let hyperparameters = online.state().hyperparameters();
    let plan = online.plan(pose).unwrap();
    assert_eq!(plan.model_update, ModelUpdate::Deferred);
    assert_eq!(online.state().hyperparameters(), hyperparameters);
    assert!(plan.iterations > 0);
    // Still owed after another decision (decision 3 is not on the schedule itself).
    let plan = online.plan(plan.path.end()).unwrap();
    assert_eq!(plan.model_update, ModelUpdate::Deferred);
    assert_eq!(online.state().hyperparameters(), hyperparameters);
    // Applied by the call of its own, between decisions.
    assert_eq!(online.update_model().unwrap(), ModelUpdate::Applied);
    assert_ne!(online.state().hyperparameters(), hyperparameters);
    assert_eq!(online.update_model().unwrap(), ModelUpdate::NotDue);
    let plan = online.plan(plan.path.end()).unwrap();
    assert_eq!(plan.model_update, ModelUpdate::NotDue);
    // With an iteration budget, plan applies a due update itself, as before: after decision 6
    // (decision 5 is not on the schedule).
    online.set_budget(Budget::iterations(50)).unwrap();
    let plan = online.plan(plan.path.end()).unwrap();
    assert_eq!(plan.model_update, ModelUpdate::NotDue);
    let plan = online.plan(plan.path.end()).unwrap();
    assert_eq!(plan.model_update, ModelUpdate::Applied);
}

fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("robot-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A coast: the western quarter and a block in the middle are land.
fn coast() -> CellMask {
    let grid = GridSpec::over(40, 40, 10_000.0, 10_000.0);
    let allowed = (0..grid.len())
        .map(|cell| {
            let (row, col) = (cell / 40, cell % 40);
            col >= 10 && !((18..24).contains(&row) && (20..26).contains(&col))
        })
        .collect();
    CellMask::new(grid, allowed).unwrap()
}

/// A planner saved after `before` decisions and restored plans the next `after` decisions,
/// its map and its state exactly as the one that never stopped.
fn restores_bit_for_bit(mission: &MissionConfig, mask: Option<&CellMask>, before: usize) {
    let new = || {
        OnlinePlanner::new(
            &mission.validate().unwrap(),
            &pareto().validate().unwrap(),
            area(),
            mask.map(|m| m as &dyn pmcts_sim::world::Mask),
            5,
        )
        .unwrap()
    };
    let start = Pose2::new(4_000.0, 1_500.0, 1.2);
    let mut original = new();
    let (_, pose) = drive(&mut original, start, before);
    let sparse = mission.gp.model == GpModelKind::Sparse;
    assert_eq!(original.posterior().is_sparse(), sparse);
    let path = scratch(&format!("save-{before}-{}", mask.is_some())).join("planner.bin");
    original.save(&path).unwrap();
    let mut restored = OnlinePlanner::load(&path).unwrap();
    let mut from_bytes = OnlinePlanner::from_bytes(&original.to_bytes().unwrap()).unwrap();
    assert_eq!(restored.state(), original.state());
    assert_eq!(map(&restored), map(&original));
    let (expected, _) = drive(&mut original, pose, 6);
    assert_eq!(drive(&mut restored, pose, 6).0, expected);
    assert_eq!(drive(&mut from_bytes, pose, 6).0, expected);
    assert_eq!(restored.state(), original.state());
    assert_eq!(map(&restored), map(&original));
    for plan in &expected {
        for waypoint in &plan.waypoints {
            assert!(
                restored.safe_area().allows(waypoint.x, waypoint.y),
                "{waypoint:?}"
            );
        }
    }
}

#[test]
fn a_saved_planner_restores_bit_for_bit() {
    restores_bit_for_bit(&mission(), None, 5);
    restores_bit_for_bit(&mission(), Some(&coast()), 4);
    // Saved with a refit owed by a deadline-bound plan.
    let mut online = planner(&mission(), 6);
    let (_, pose) = drive(&mut online, start(), 1);
    let plan = online.plan(pose).unwrap();
    let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
    let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
    online.observe(&points, &values).unwrap();
    online
        .set_budget(Budget::iterations_and_time(
            1_000_000,
            Duration::from_millis(10),
        ))
        .unwrap();
    let deferred = online.plan(plan.path.end()).unwrap();
    assert_eq!(deferred.model_update, ModelUpdate::Deferred);
    let mut restored = OnlinePlanner::from_bytes(&online.to_bytes().unwrap()).unwrap();
    assert_eq!(
        restored.update_model().unwrap(),
        online.update_model().unwrap()
    );
    assert_eq!(restored.state(), online.state());
    // And the sparse model: saved after the switch to inducing points.
    let mut sparse = mission();
    sparse.gp.model = GpModelKind::Sparse;
    sparse.gp.inducing_points = 12;
    restores_bit_for_bit(&sparse, None, 5);
}

#[test]
fn a_damaged_or_foreign_save_is_an_error_naming_the_file() {
    let mut online = planner(&mission(), 7);
    drive(&mut online, start(), 2);
    let dir = scratch("damaged");
    let path = dir.join("planner.bin");
    online.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    let check = |bytes: &[u8], what: &str| {
        std::fs::write(&path, bytes).unwrap();
        let error = OnlinePlanner::load(&path).expect_err(what).to_string();
        assert!(error.contains("planner.bin"), "{what}: {error}");
    };
    for cut in (0..good.len()).step_by(13) {
        check(&good[..cut], &format!("truncated to {cut}"));
    }
    for bit in (0..good.len() * 8).step_by(11) {
        let mut flipped = good.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        check(&flipped, &format!("bit {bit} flipped"));
    }
    let missing = OnlinePlanner::load(&dir.join("none.bin")).unwrap_err();
    assert!(matches!(missing, SimError::Io { .. }), "{missing:?}");
    // The search tree is not saved, so a planner that keeps it cannot be.
    let mut reuse = mission();
    reuse.search.reuse_tree = true;
    let (key, _) = config_error(planner(&reuse, 1).save(&path).unwrap_err());
    assert_eq!(key, "mission.search.reuse_tree");
}
