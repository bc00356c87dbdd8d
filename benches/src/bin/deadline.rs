//! How far past its wall-time limit `OnlinePlanner::plan` returns, over many decisions while
//! other processes keep every core busy.
//!
//! ```text
//! cargo run --release -p pmcts-benches --bin deadline -- \
//!     [--decisions 10000] [--budget-ms 100] [--burners 2] [--burner-nice N] [--out FILE]
//! ```
//!
//! The robot loop of `pmcts_benches::robot` (Pareto MCTS, default mission, 30 x 30 planning
//! grid, every waypoint observed, the model updated between decisions as a vehicle does while
//! it drives) plans with `Budget::iterations_and_time(10^9, budget)`. `--burners` copies of
//! this program spin on a core each meanwhile (`--burner-nice` starts them under `nice -n N`,
//! as a robot's background jobs would be). The overrun of a decision is the wall time of the
//! `plan` call, measured around it, minus the budget. A call that finds the robot stuck at
//! the area's edge (it returns an error) is timed apart, and the robot is moved to the middle
//! and plans again. Prints its quantiles and the largest
//! ones with the decision's iteration time; writes every decision to `--out` (CSV, default
//! `target/deadline.csv`).

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use pmcts_benches::machine::cpu_model;
use pmcts_benches::robot::{Robot, Step, quantile};
use pmcts_core::search::Budget;
use pmcts_sim::config::MissionConfig;

struct Options {
    decisions: usize,
    budget: Duration,
    burners: usize,
    burner_nice: Option<i32>,
    out: String,
}

fn parse() -> Result<Option<Options>, String> {
    let mut options = Options {
        decisions: 10_000,
        budget: Duration::from_millis(100),
        burners: 2,
        burner_nice: None,
        out: "target/deadline.csv".to_owned(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{arg} needs a value"));
        match arg.as_str() {
            "--burn" => return Ok(None),
            "--decisions" => options.decisions = number(&value()?, "--decisions")?,
            "--budget-ms" => {
                options.budget = Duration::from_millis(number(&value()?, "--budget-ms")?)
            }
            "--burners" => options.burners = number(&value()?, "--burners")?,
            "--burner-nice" => options.burner_nice = Some(number(&value()?, "--burner-nice")?),
            "--out" => options.out = value()?,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if options.decisions == 0 || options.budget.is_zero() {
        return Err("--decisions and --budget-ms must be > 0".to_owned());
    }
    Ok(Some(options))
}

fn number<T: std::str::FromStr>(text: &str, name: &str) -> Result<T, String> {
    text.parse()
        .map_err(|_| format!("{name} must be a number, got {text:?}"))
}

/// Spins until killed.
fn burn() -> ! {
    let mut x = 1u64;
    loop {
        x = std::hint::black_box(x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1));
    }
}

fn spawn_burners(count: usize, nice: Option<i32>) -> std::io::Result<Vec<Child>> {
    let exe = std::env::current_exe()?;
    (0..count)
        .map(|_| match nice {
            Some(level) => Command::new("nice")
                .arg("-n")
                .arg(level.to_string())
                .arg(&exe)
                .arg("--burn")
                .spawn(),
            None => Command::new(&exe).arg("--burn").spawn(),
        })
        .collect()
}

fn main() {
    let options = match parse() {
        Ok(Some(options)) => options,
        Ok(None) => burn(),
        Err(message) => {
            eprintln!("deadline: {message}");
            std::process::exit(2);
        }
    };
    if let Err(message) = run(&options) {
        eprintln!("deadline: {message}");
        std::process::exit(1);
    }
}

/// The decisions of a run, in order, and what the summary needs besides.
struct Run {
    rows: Vec<(usize, Step)>,
    wall: Duration,
    /// Plans that found the robot stuck at the area's edge.
    stuck: u64,
}

fn run(options: &Options) -> Result<(), String> {
    let run = drive(options)?;
    let budget_ms = options.budget.as_secs_f64() * 1e3;
    write_csv(&options.out, &run.rows, budget_ms)?;
    report(options, &run, budget_ms);
    Ok(())
}

/// Plans `options.decisions` times while the burners spin.
fn drive(options: &Options) -> Result<Run, String> {
    let mut mission = MissionConfig {
        sample_budget: 10_000_000,
        ..MissionConfig::default()
    };
    // A sparse model early, so that 10,000 decisions (about 50,000 samples) keep a bounded
    // per-sample cost between decisions.
    mission.gp.sparse_above = 1_000;
    mission.gp.inducing_points = 300;
    let mut robot = Robot::new(&mission, 1).map_err(|e| e.to_string())?;
    robot
        .planner()
        .set_budget(Budget::iterations_and_time(1_000_000_000, options.budget))
        .map_err(|e| e.to_string())?;
    let mut burners = spawn_burners(options.burners, options.burner_nice)
        .map_err(|e| format!("cannot start the burners: {e}"))?;
    let started = Instant::now();
    let mut rows = Vec::with_capacity(options.decisions);
    let mut failure = None;
    for decision in 0..options.decisions {
        match robot.step() {
            Ok(step) => rows.push((decision, step)),
            Err(error) => {
                failure = Some(format!("decision {decision}: {error}"));
                break;
            }
        }
    }
    let wall = started.elapsed();
    for burner in &mut burners {
        let _ = burner.kill();
        let _ = burner.wait();
    }
    match failure {
        Some(failure) => Err(failure),
        None => Ok(Run {
            rows,
            wall,
            stuck: robot.stuck,
        }),
    }
}

/// How far past the budget the decision's `plan` call returned (ms).
fn overrun(step: &Step, budget_ms: f64) -> f64 {
    step.plan_time.as_secs_f64() * 1e3 - budget_ms
}

/// The decision's mean iteration time (ms).
fn iteration_ms(step: &Step) -> f64 {
    step.plan.elapsed.as_secs_f64() * 1e3 / step.plan.iterations.max(1) as f64
}

/// Every decision to `out`, as CSV.
fn write_csv(out: &str, rows: &[(usize, Step)], budget_ms: f64) -> Result<(), String> {
    let mut csv = String::from(
        "decision,plan_ms,overrun_ms,iterations,mean_iteration_ms,between_ms,samples\n",
    );
    let mut samples = 0;
    for (decision, step) in rows {
        samples += step.plan.waypoints.len();
        csv.push_str(&format!(
            "{decision},{:.4},{:.4},{},{:.5},{:.3},{samples}\n",
            step.plan_time.as_secs_f64() * 1e3,
            overrun(step, budget_ms),
            step.plan.iterations,
            iteration_ms(step),
            step.between.as_secs_f64() * 1e3,
        ));
    }
    if let Some(parent) = std::path::Path::new(out).parent() {
        std::fs::create_dir_all(parent).map_err(|e| e.to_string())?;
    }
    std::fs::write(out, csv).map_err(|e| format!("{out}: {e}"))
}

/// The summary: the overruns' and iteration times' quantiles, the stuck plans and the largest
/// overruns.
fn report(options: &Options, run: &Run, budget_ms: f64) {
    let rows = &run.rows;
    let samples: usize = rows.iter().map(|(_, step)| step.plan.waypoints.len()).sum();
    let mut overruns: Vec<f64> = rows.iter().map(|(_, s)| overrun(s, budget_ms)).collect();
    overruns.sort_by(f64::total_cmp);
    let mut iterations: Vec<f64> = rows.iter().map(|(_, step)| iteration_ms(step)).collect();
    iterations.sort_by(f64::total_cmp);
    println!("CPU: {}", cpu_model());
    println!(
        "{} decisions at a {budget_ms} ms budget in {:.0} s, {} burners{}, {samples} samples at \
         the end, {} plans found the robot stuck",
        rows.len(),
        run.wall.as_secs_f64(),
        options.burners,
        options
            .burner_nice
            .map_or_else(String::new, |n| format!(" (nice {n})")),
        run.stuck,
    );
    println!(
        "overrun (ms): p50 {:.3}, p99 {:.3}, p99.9 {:.3}, max {:.3}",
        quantile(&overruns, 0.5),
        quantile(&overruns, 0.99),
        quantile(&overruns, 0.999),
        quantile(&overruns, 1.0)
    );
    println!(
        "mean iteration time per decision (ms): p50 {:.4}, p99.9 {:.4}, max {:.4}",
        quantile(&iterations, 0.5),
        quantile(&iterations, 0.999),
        quantile(&iterations, 1.0)
    );
    let stuck: Vec<f64> = rows
        .iter()
        .filter_map(|(_, step)| step.stuck_time)
        .map(|time| time.as_secs_f64() * 1e3)
        .collect();
    if !stuck.is_empty() {
        println!(
            "{} plan calls found the robot stuck (it is moved to the middle and planned again; \
             timed apart): longest {:.3} ms",
            stuck.len(),
            stuck.iter().copied().fold(0.0, f64::max)
        );
    }
    let mut worst: Vec<&(usize, Step)> = rows.iter().collect();
    worst.sort_by(|a, b| overrun(&b.1, budget_ms).total_cmp(&overrun(&a.1, budget_ms)));
    println!("largest overruns: decision, overrun ms, iterations, mean iteration ms");
    for (decision, step) in worst.iter().take(5) {
        println!(
            "  {decision}, {:.3}, {}, {:.4}",
            overrun(step, budget_ms),
            step.plan.iterations,
            iteration_ms(step)
        );
    }
    println!("every decision: {}", options.out);
}
