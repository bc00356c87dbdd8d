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
//! of the run, with the memory the samples themselves take (24 bytes each).

use std::time::Instant;

use pmcts_benches::robot::{Robot, cpu_model, quantile, resident_bytes};
use pmcts_sim::config::MissionConfig;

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
    println!("cycle, resident MiB, samples, MiB the samples take (24 bytes each)");
    for (cycle, rss, samples) in memory {
        println!(
            "{cycle}, {:.1}, {samples}, {:.2}",
            mib(rss),
            (samples * 24) as f64 / (1 << 20) as f64
        );
    }
}
