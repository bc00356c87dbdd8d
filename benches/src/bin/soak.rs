//! A long-running robot process: many observe / plan cycles in one planner, with its resident
//! memory and decision time at the start and at the end.
//!
//! ```text
//! cargo run --release -p pmcts-benches --bin soak -- [--cycles 20000] [--iterations 100]
//! ```
//!
//! The robot loop of `pmcts_benches::robot` (Pareto MCTS, default mission but `--iterations`
//! per decision and the sparse model with 300 inducing points above 1,000 samples, 30 x 30
//! planning grid, every waypoint observed, the model updated between decisions). Prints, for
//! the first and the last 1,000 cycles (or a tenth of them, if fewer), the median, p99 and
//! largest decision time, and the resident memory after the first window and at every fifth
//! of the run, with the memory the samples themselves take (24 bytes each). Then the restart
//! after a reboot: the planner saved to `target/soak-planner.bin` and loaded back, with the
//! file's size and both times, and a check that the restored planner's next plan is the
//! original's, bit for bit.

use std::time::{Duration, Instant};

use pmcts_benches::machine::cpu_model;
use pmcts_benches::robot::{Robot, quantile, resident_bytes};
use pmcts_motion::Pose2;
use pmcts_sim::config::MissionConfig;
use pmcts_sim::online::OnlinePlanner;

fn main() {
    let mut cycles = 20_000usize;
    let mut iterations = 100usize;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let value = args.next().and_then(|v| v.parse().ok());
        match (arg.as_str(), value) {
            ("--cycles", Some(v)) if v > 0 => cycles = v,
            ("--iterations", Some(v)) if v > 0 => iterations = v,
            _ => {
                eprintln!("soak: usage: soak [--cycles N] [--iterations N] (N > 0)");
                std::process::exit(2);
            }
        }
    }
    let mut mission = MissionConfig::default();
    mission.search.iterations = iterations;
    mission.sample_budget = 10_000_000;
    mission.gp.sparse_above = 1_000;
    mission.gp.inducing_points = 300;
    let mut robot = match Robot::new(&mission, 2) {
        Ok(robot) => robot,
        Err(error) => {
            eprintln!("soak: {error}");
            std::process::exit(1);
        }
    };
    let window = 1_000.min(cycles.div_ceil(10));
    let started = Instant::now();
    let mut times = Vec::with_capacity(cycles);
    let mut memory = Vec::new();
    for cycle in 0..cycles {
        match robot.step() {
            Ok(step) => times.push(step.plan_time.as_secs_f64() * 1e3),
            Err(error) => {
                eprintln!("soak: cycle {cycle}: {error}");
                std::process::exit(1);
            }
        }
        let done = cycle + 1;
        if done == window || done == cycles || (done % (cycles / 5).max(1) == 0) {
            memory.push((done, resident_bytes(), robot.planner().samples().len()));
        }
    }
    println!("CPU: {}", cpu_model());
    println!(
        "{cycles} cycles of {iterations} iterations in {:.0} s, {} plans found the robot stuck",
        started.elapsed().as_secs_f64(),
        robot.stuck
    );
    if let Some(stuck) = &robot.last_stuck {
        println!("last stuck: {stuck}");
    }
    let mib = |bytes: Option<u64>| bytes.map_or(f64::NAN, |b| b as f64 / (1 << 20) as f64);
    for (range, label) in [(0..window, "first"), (cycles - window..cycles, "last")] {
        let mut slice = times[range.clone()].to_vec();
        slice.sort_by(f64::total_cmp);
        println!(
            "{label} {window} cycles ({}-{}): decision median {:.3} ms, p99 {:.3} ms, max {:.3} ms",
            range.start + 1,
            range.end,
            quantile(&slice, 0.5),
            quantile(&slice, 0.99),
            quantile(&slice, 1.0),
        );
    }
    restart(&mut robot);
    println!("cycle, resident MiB, samples, MiB the samples take (24 bytes each)");
    for (cycle, rss, samples) in memory {
        println!(
            "{cycle}, {:.1}, {samples}, {:.2}",
            mib(rss),
            (samples * 24) as f64 / (1 << 20) as f64
        );
    }
}

/// Saves the planner, loads it back, and checks that both plan the same from the same pose.
fn restart(robot: &mut Robot) {
    let path = std::path::Path::new("target/soak-planner.bin");
    let original = robot.planner();
    original
        .set_budget(pmcts_core::search::Budget::iterations(100))
        .ok();
    let started = Instant::now();
    if let Err(error) = original.save(path) {
        println!("restart: cannot save: {error}");
        return;
    }
    let saved = started.elapsed();
    let bytes = std::fs::metadata(path).map_or(0, |m| m.len());
    let started = Instant::now();
    let mut restored = match OnlinePlanner::load(path) {
        Ok(restored) => restored,
        Err(error) => {
            println!("restart: cannot load: {error}");
            return;
        }
    };
    let loaded = started.elapsed();
    let pose = Pose2::new(5_000.0, 5_000.0, 0.3);
    let same = match (original.plan(pose), restored.plan(pose)) {
        (Ok(mut a), Ok(mut b)) => {
            (a.elapsed, b.elapsed) = (Duration::ZERO, Duration::ZERO);
            a == b
        }
        _ => false,
    };
    println!(
        "restart: saved {} samples in {:.3} MiB in {:.1} ms, loaded (model rebuilt) in {:.1} ms; \
         the next plan is {}",
        restored.samples().len(),
        bytes as f64 / (1 << 20) as f64,
        saved.as_secs_f64() * 1e3,
        loaded.as_secs_f64() * 1e3,
        if same {
            "the same, bit for bit"
        } else {
            "DIFFERENT"
        }
    );
}
