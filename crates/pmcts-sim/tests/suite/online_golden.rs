//! The online planner's closed loop against its committed golden file, so that a change of the
//! planner's behaviour between commits fails here (and, through the same file, in the Python
//! bindings' `python/tests/test_planner.py`).
//!
//! The loop: Pareto MCTS with the default mission but 100 iterations, seed 11, a 30 x 30
//! planning grid over 10 km x 10 km, from (1000, 1000, 0.8), for 12 decisions (so the refit
//! after decision 10 is in it), observing the field below at every waypoint and updating the
//! model after each decision. Each decision is recorded as its primitive, motion, iterations,
//! model update, waypoints `[x, y, theta]`, the root's children (primitive, visits, mean
//! return vector) and the primitives of its Pareto set; at the end, the hyperparameters, the
//! RMSE of the map against the field at the planning cells and the mean posterior standard
//! deviation.
//!
//! **Across CPUs.** faer picks its SIMD kernels at run time (AVX-512, AVX2, ...), which can
//! change the last bits of a factorisation (docs/architecture.md, "Randomness and
//! determinism"). So the comparison is exact for what is discrete (primitives, motions,
//! iterations, visits, Pareto sets, model updates) and within stated tolerances for what is
//! real: [`REAL_TOLERANCE`] relative for returns and metrics, [`METRES`] for waypoints, and
//! [`HYPER_TOLERANCE`] relative for the fitted hyperparameters. Those are 10^4 to 10^7 times
//! the differences last bits make, and far below anything a behaviour change makes: a changed
//! reward, rollout, chooser or refit moves the visits or the returns at once.
//!
//! **Blessing an intended change:** `PMCTS_BLESS=1 cargo test -p pmcts-sim --test suite online_golden`
//! rewrites `crates/pmcts-sim/tests/data/online_loop.json`; commit it with the change that
//! explains it.

use std::path::PathBuf;

use pmcts_motion::Pose2;
use pmcts_sim::GridSpec;
use pmcts_sim::config::{MissionConfig, PlannerConfig};
use pmcts_sim::online::{ModelUpdate, OnlinePlanner};
use serde_json::{Value, json};

const SEED: u64 = 11;
const ITERATIONS: usize = 100;
const DECISIONS: usize = 12;
const START: [f64; 3] = [1_000.0, 1_000.0, 0.8];
/// Relative tolerance of mean returns and metrics (absolute below 1).
const REAL_TOLERANCE: f64 = 1e-9;
/// Tolerance of waypoint coordinates (metres, and radians for the heading).
const METRES: f64 = 1e-6;
/// Relative tolerance of hyperparameters found by the optimiser (its stopping rule turns last
/// bits into larger, still tiny, differences).
const HYPER_TOLERANCE: f64 = 1e-6;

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

fn golden_path() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/online_loop.json"
    ))
}

fn update_label(update: &ModelUpdate) -> &'static str {
    match update {
        ModelUpdate::NotDue => "not_due",
        ModelUpdate::Applied => "applied",
        ModelUpdate::Deferred => "deferred",
        ModelUpdate::RefitFailed(_) => "refit_failed",
        ModelUpdate::Failed(_) => "failed",
        _ => "other",
    }
}

/// The loop's record: the settings, one entry per decision, then the final model.
fn run_loop() -> Value {
    let mut mission = MissionConfig::default();
    mission.search.iterations = ITERATIONS;
    let planner = PlannerConfig::ParetoMcts {
        name: None,
        chooser: Default::default(),
    };
    let area = GridSpec::over(30, 30, 10_000.0, 10_000.0);
    let mut online = OnlinePlanner::new(
        &mission.validate().unwrap(),
        &planner.validate().unwrap(),
        area,
        None,
        SEED,
    )
    .unwrap();
    let mut pose = Pose2::new(START[0], START[1], START[2]);
    let mut decisions = Vec::new();
    for _ in 0..DECISIONS {
        let plan = online.plan(pose).unwrap();
        let points: Vec<[f64; 2]> = plan.waypoints.iter().map(|p| [p.x, p.y]).collect();
        let values: Vec<f64> = points.iter().map(|p| field(p[0], p[1])).collect();
        online.observe(&points, &values).unwrap();
        let update = online.update_model().unwrap();
        pose = plan.path.end();
        let waypoints: Vec<[f64; 3]> = plan.waypoints.iter().map(|p| [p.x, p.y, p.theta]).collect();
        let root: Vec<Value> = plan
            .root
            .iter()
            .map(|child| json!([child.action, child.n_visits, child.mean_return]))
            .collect();
        let front: Vec<usize> = plan
            .pareto_front
            .iter()
            .map(|&index| plan.root[index].action)
            .collect();
        decisions.push(json!({
            "primitive": plan.primitive,
            "motion": plan.motion.label(),
            "iterations": plan.iterations,
            "model_update": update_label(&update),
            "waypoints": waypoints,
            "root": root,
            "pareto_front": front,
        }));
    }
    let estimate = online.estimate(area, true).unwrap();
    let centres = area.centres();
    let squared: f64 = estimate
        .mean
        .iter()
        .zip(centres.chunks_exact(2))
        .map(|(m, c)| (m - field(c[0], c[1])).powi(2))
        .sum();
    let std_dev = estimate.std_dev.unwrap();
    let h = online.state().hyperparameters();
    json!({
        "about": "OnlinePlanner closed loop (crates/pmcts-sim/tests/suite/online_golden.rs); \
                  bless with PMCTS_BLESS=1 cargo test -p pmcts-sim --test suite online_golden",
        "planner": "pareto_mcts",
        "iterations": ITERATIONS,
        "seed": SEED,
        "planning_shape": [30, 30],
        "area": [0.0, 10_000.0, 0.0, 10_000.0],
        "start": START,
        "decisions": decisions,
        "final": {
            "samples": online.samples().len(),
            "hyperparameters": [h.signal_variance, h.length_scale, h.noise_variance],
            "rmse": (squared / area.len() as f64).sqrt(),
            "mean_std_dev": std_dev.iter().sum::<f64>() / std_dev.len() as f64,
        },
    })
}

/// Differences of `got` from `expected`, each as a dotted path and what differs: exact for
/// strings, integers, booleans and nulls, within `tolerance(path)` for other numbers.
fn compare(got: &Value, expected: &Value, path: &str, out: &mut Vec<String>) {
    match (got, expected) {
        (Value::Object(a), Value::Object(b)) => {
            let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
            for key in keys {
                match (a.get(key), b.get(key)) {
                    (Some(x), Some(y)) => compare(x, y, &format!("{path}.{key}"), out),
                    _ => out.push(format!("{path}.{key}: present on one side only")),
                }
            }
        }
        (Value::Array(a), Value::Array(b)) => {
            if a.len() != b.len() {
                out.push(format!("{path}: length {} != {}", a.len(), b.len()));
                return;
            }
            for (index, (x, y)) in a.iter().zip(b).enumerate() {
                compare(x, y, &format!("{path}[{index}]"), out);
            }
        }
        (Value::Number(a), Value::Number(b)) if a.is_f64() || b.is_f64() => {
            let (x, y) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            let allowed = tolerance(path, y);
            let gap = (x - y).abs();
            if gap.is_nan() || gap > allowed {
                out.push(format!("{path}: {x} != {y} (allowed {allowed:e})"));
            }
        }
        _ if got != expected => out.push(format!("{path}: {got} != {expected}")),
        _ => {}
    }
}

/// The allowed difference from `expected` at `path`: absolute for waypoints, relative (and
/// absolute below 1) for everything else.
fn tolerance(path: &str, expected: f64) -> f64 {
    if path.contains(".waypoints") {
        METRES
    } else if path.contains(".hyperparameters") {
        HYPER_TOLERANCE * expected.abs().max(1.0)
    } else {
        REAL_TOLERANCE * expected.abs().max(1.0)
    }
}

#[test]
fn the_online_loop_matches_the_committed_golden_file() {
    let record = run_loop();
    // Same seed, same samples, same plans: on one machine, bit for bit.
    assert_eq!(run_loop(), record);
    let decisions = record["decisions"].as_array().unwrap();
    assert_eq!(decisions.len(), DECISIONS);
    let updates: Vec<&str> = decisions
        .iter()
        .map(|d| d["model_update"].as_str().unwrap())
        .collect();
    assert!(updates.contains(&"applied"), "the loop covers a refit");
    if std::env::var("PMCTS_BLESS").as_deref() == Ok("1") {
        let text = serde_json::to_string_pretty(&record).unwrap() + "\n";
        std::fs::write(golden_path(), text).unwrap();
        eprintln!("wrote {}", golden_path().display());
        return;
    }
    let text = std::fs::read_to_string(golden_path()).unwrap();
    let golden: Value = serde_json::from_str(&text).unwrap();
    let mut differences = Vec::new();
    compare(&record, &golden, "loop", &mut differences);
    assert!(
        differences.is_empty(),
        "the online loop differs from {} in {} places (first ones below); if the change is \
         intended, bless it with PMCTS_BLESS=1 cargo test -p pmcts-sim --test suite online_golden:\n{}",
        golden_path().display(),
        differences.len(),
        differences[..differences.len().min(12)].join("\n")
    );
}

#[test]
fn the_comparison_catches_a_change_and_allows_last_bits() {
    let golden = json!({"a": [1, {"b": 2.5e3, "c": "x"}], "waypoints": [1000.0]});
    let mut out = Vec::new();
    // Last bits of reals pass.
    compare(
        &json!({"a": [1, {"b": 2.5e3 * (1.0 + 1e-14), "c": "x"}], "waypoints": [1000.0 + 1e-9]}),
        &golden,
        "loop",
        &mut out,
    );
    assert!(out.is_empty(), "{out:?}");
    // A changed integer, string, length or real beyond its tolerance does not.
    for changed in [
        json!({"a": [2, {"b": 2.5e3, "c": "x"}], "waypoints": [1000.0]}),
        json!({"a": [1, {"b": 2.5e3, "c": "y"}], "waypoints": [1000.0]}),
        json!({"a": [1, {"b": 2.5e3 * (1.0 + 1e-7), "c": "x"}], "waypoints": [1000.0]}),
        json!({"a": [1, {"b": 2.5e3, "c": "x"}], "waypoints": [1000.001]}),
        json!({"a": [1], "waypoints": [1000.0]}),
        json!({"a": [1, {"b": 2.5e3}], "waypoints": [1000.0]}),
    ] {
        let mut out = Vec::new();
        compare(&changed, &golden, "loop", &mut out);
        assert_eq!(out.len(), 1, "{changed}: {out:?}");
    }
}

#[test]
fn the_field_is_the_documented_one() {
    // Pins it so that a change on one side only is caught here as well as in Python.
    let second = 0.6 * (-(4_500.0_f64 * 4_500.0 + 1_500.0 * 1_500.0) / 2e6).exp();
    assert_eq!(field(7_000.0, 7_500.0), 1.0 + second);
    assert!((field(2_500.0, 6_000.0) - 0.6).abs() < 0.01);
}
