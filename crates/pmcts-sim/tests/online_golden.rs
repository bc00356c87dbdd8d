//! The online planner's closed loop, written for the Python bindings' test to replay: the same
//! seed and the same samples give the same plans through `pmcts.Planner`.
//!
//! Pareto MCTS with the default mission but 100 iterations, seed 11, a 30 x 30 planning grid
//! over 10 km x 10 km, from (1000, 1000, 0.8), for 5 decisions, observing the field below at
//! every waypoint. Each decision is recorded as its primitive, its waypoints `[x, y, theta]`
//! rounded to 1e-9 (`(v * 1e9).round() / 1e9`, half away from zero) and the primitives of the
//! root's Pareto set, and written to `target/tmp/online_loop.json`, which
//! `python/tests/test_planner.py` compares the Python loop with (`.ci/run` runs this test
//! before the Python suite, on the same machine). Without that file the Python test falls back
//! to the committed `python/tests/data/online_loop.json`, which `PMCTS_BLESS=1` rewrites.
//!
//! The loop is compared on one machine only: faer picks its SIMD kernels at run time, which can
//! change the last bits of a factorisation on another instruction set (docs/architecture.md,
//! "Randomness and determinism"), so the committed file holds the bits of the machine that
//! blessed it.

use std::path::PathBuf;

use pmcts_motion::Pose2;
use pmcts_sim::GridSpec;
use pmcts_sim::config::{MissionConfig, PlannerConfig};
use pmcts_sim::online::OnlinePlanner;
use serde_json::{Value, json};

const SEED: u64 = 11;
const ITERATIONS: usize = 100;
const DECISIONS: usize = 5;
const START: [f64; 3] = [1_000.0, 1_000.0, 0.8];

/// The field, written identically in `python/tests/test_planner.py` (same operations in the
/// same order, `exp` from the C library on both sides): two Gaussian bumps.
fn field(x: f64, y: f64) -> f64 {
    let bump = |centre_x: f64, centre_y: f64, spread: f64, amplitude: f64| {
        let dx = x - centre_x;
        let dy = y - centre_y;
        amplitude * (-(dx * dx + dy * dy) / (2.0 * spread * spread)).exp()
    };
    bump(7_000.0, 7_500.0, 1_500.0, 1.0) + bump(2_500.0, 6_000.0, 1_000.0, 0.6)
}

/// `value` rounded to 1e-9, half away from zero.
fn rounded(value: f64) -> f64 {
    (value * 1e9).round() / 1e9
}

fn golden_path() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../python/tests/data/online_loop.json"
    ))
}

/// The loop's record: the settings, then one entry per decision.
fn run_loop() -> Value {
    let mut mission = MissionConfig::default();
    mission.search.iterations = ITERATIONS;
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: Default::default(),
    };
    let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
    let mut online = OnlinePlanner::new(&mission, &planner, area, None, SEED).unwrap();
    let mut pose = Pose2::new(START[0], START[1], START[2]);
    let mut decisions = Vec::new();
    for _ in 0..DECISIONS {
        let plan = online.plan(pose).unwrap();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        online.observe(&points, &values).unwrap();
        pose = plan.path.end();
        let waypoints: Vec<[f64; 3]> = plan
            .waypoints
            .iter()
            .map(|p| [rounded(p.x), rounded(p.y), rounded(p.theta)])
            .collect();
        let front: Vec<usize> = plan
            .pareto_front
            .iter()
            .map(|&index| plan.root[index].action)
            .collect();
        decisions.push(json!({
            "primitive": plan.primitive,
            "iterations": plan.iterations,
            "waypoints": waypoints,
            "pareto_front": front,
        }));
    }
    json!({
        "about": "OnlinePlanner closed loop (crates/pmcts-sim/tests/online_golden.rs); \
                  regenerate with PMCTS_BLESS=1",
        "planner": "pareto_mcts",
        "iterations": ITERATIONS,
        "seed": SEED,
        "planning_shape": [30, 30],
        "area": [0.0, 10_000.0, 0.0, 10_000.0],
        "start": START,
        "decisions": decisions,
    })
}

/// Where this run writes its loop for the Python test of the same checkout and machine.
fn fresh_path() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("online_loop.json")
}

#[test]
fn the_online_loop_is_written_for_the_python_test() {
    let record = run_loop();
    let text = serde_json::to_string_pretty(&record).unwrap() + "\n";
    // Same seed, same samples, same plans: a second loop gives the same record.
    assert_eq!(run_loop(), record);
    let decisions = record["decisions"].as_array().unwrap();
    assert_eq!(decisions.len(), DECISIONS);
    for decision in decisions {
        assert!(!decision["pareto_front"].as_array().unwrap().is_empty());
        assert!(!decision["waypoints"].as_array().unwrap().is_empty());
    }
    let fresh = fresh_path();
    std::fs::create_dir_all(fresh.parent().unwrap()).unwrap();
    std::fs::write(&fresh, &text).unwrap();
    if std::env::var("PMCTS_BLESS").as_deref() == Ok("1") {
        let path = golden_path();
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &text).unwrap();
        eprintln!("wrote {}", path.display());
    }
}

#[test]
fn the_field_and_the_rounding_are_the_documented_ones() {
    // Pins both so that a change on one side only is caught here as well as in Python.
    let second = 0.6 * (-(4_500.0_f64 * 4_500.0 + 1_500.0 * 1_500.0) / 2e6).exp();
    assert_eq!(field(7_000.0, 7_500.0), 1.0 + second);
    assert!((field(2_500.0, 6_000.0) - 0.6).abs() < 0.01);
    assert_eq!(rounded(1_234.567_890_123_4), 1_234.567_890_123);
    assert_eq!(rounded(-0.123_456_789_6), -0.123_456_79);
}
