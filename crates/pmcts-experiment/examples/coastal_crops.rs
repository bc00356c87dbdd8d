//! How planners fare near coasts: missions on many random coastal crops of the NEMO and OSTIA
//! sea-surface temperature fields (20-50% land), from random starts on water, with the four
//! planners of a masked world (Information, UCB and Pareto MCTS, and the lawnmower).
//!
//! ```sh
//! cargo run --release -p pmcts-experiment --example coastal_crops -- \
//!     [--crops 100] [--budget 300] [--iterations 200] [--seed 25] [--data ../shared/data]
//! ```
//!
//! It prints, per planner, how the missions ended, the share of the driven path (its poses
//! every half sampling interval) that is on land, the readings dropped and the distance
//! driven, and writes one CSV row per mission to `target/coastal_crops.csv`.

use std::fmt::Write as _;
use std::path::PathBuf;

use pmcts_experiment::coast::{coastal_crops, coastal_planners, off_water, start_on_water};
use pmcts_sim::config::{MissionConfig, PlannerConfig, StartPose};
use pmcts_sim::record::MissionOutcome;
use pmcts_sim::{SimError, World, run_mission};
use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rayon::prelude::*;

struct Options {
    crops: usize,
    budget: usize,
    iterations: usize,
    seed: u64,
    data: PathBuf,
}

fn options() -> Result<Options, String> {
    let mut options = Options {
        crops: 100,
        budget: 300,
        iterations: 200,
        seed: 25,
        data: PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data")),
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().ok_or_else(|| format!("{flag} needs a value"))?;
        let number = || {
            value
                .parse::<usize>()
                .map_err(|error| format!("{flag} {value}: {error}"))
        };
        match flag.as_str() {
            "--crops" => options.crops = number()?,
            "--budget" => options.budget = number()?,
            "--iterations" => options.iterations = number()?,
            "--seed" => options.seed = number()? as u64,
            "--data" => options.data = PathBuf::from(&value),
            _ => return Err(format!("unknown option {flag}")),
        }
    }
    Ok(options)
}

/// One mission's figures.
struct Row {
    crop: String,
    land_fraction: f64,
    planner: String,
    end: String,
    samples: usize,
    decisions: usize,
    poses: usize,
    poses_on_land: usize,
    samples_on_land: usize,
    dropped: usize,
    distance_km: f64,
    start: (f64, f64, f64),
    coast_m: f64,
}

/// Distance from `(x, y)` to the nearest land cell of the world's estimation grid.
fn distance_to_land(world: &World, x: f64, y: f64) -> f64 {
    let grid = world.grid();
    let (dx, dy) = grid.cell_size();
    (0..grid.len())
        .filter(|&cell| !world.ground_truth()[cell].is_finite())
        .map(|cell| {
            let (cx, cy) = grid.centre(cell);
            let ox = ((x - cx).abs() - 0.5 * dx).max(0.0);
            let oy = ((y - cy).abs() - 0.5 * dy).max(0.0);
            ox.hypot(oy)
        })
        .fold(f64::INFINITY, f64::min)
}

fn measure(
    crop: &str,
    land: f64,
    world: &World,
    start: (f64, f64, f64),
    outcome: &MissionOutcome,
) -> Row {
    Row {
        crop: crop.to_owned(),
        land_fraction: land,
        planner: outcome.planner.clone(),
        end: outcome.end.label().to_owned(),
        samples: outcome.samples.len(),
        decisions: outcome.decisions.len(),
        poses: outcome.path.len(),
        poses_on_land: off_water(world, outcome.path.iter().map(|p| (p[0], p[1]))),
        samples_on_land: off_water(world, outcome.samples.iter().map(|s| (s.x, s.y))),
        dropped: outcome.dropped_samples,
        distance_km: outcome.distance / 1e3,
        start,
        coast_m: distance_to_land(world, start.0, start.1),
    }
}

/// The summary table per planner, and the stuck missions.
fn print_tables(options: &Options, crops: usize, planners: &[PlannerConfig], rows: &[Row]) {
    println!(
        "{} crops (20-50% land), budget {} samples, {} iterations, seed {}\n",
        crops, options.budget, options.iterations, options.seed
    );
    println!(
        "| planner | missions | budget spent | stuck | decision cap | with a pose on land | poses on land | samples on land | dropped readings | mean distance (km) | max distance (km) |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for planner in planners {
        let label = planner.label();
        let own: Vec<&Row> = rows.iter().filter(|r| r.planner == label).collect();
        let count = |end: &str| own.iter().filter(|r| r.end == end).count();
        let poses: usize = own.iter().map(|r| r.poses).sum();
        let on_land: usize = own.iter().map(|r| r.poses_on_land).sum();
        let distances: Vec<f64> = own.iter().map(|r| r.distance_km).collect();
        println!(
            "| {label} | {} | {} | {} | {} | {} | {:.2}% | {} | {} | {:.1} | {:.1} |",
            own.len(),
            count("budget"),
            count("stuck"),
            count("decision_cap"),
            own.iter().filter(|r| r.poses_on_land > 0).count(),
            100.0 * on_land as f64 / poses.max(1) as f64,
            own.iter().map(|r| r.samples_on_land).sum::<usize>(),
            own.iter().map(|r| r.dropped).sum::<usize>(),
            distances.iter().sum::<f64>() / distances.len().max(1) as f64,
            distances.iter().copied().fold(0.0, f64::max),
        );
    }
    let stuck: Vec<&Row> = rows.iter().filter(|r| r.end == "stuck").collect();
    if !stuck.is_empty() {
        println!("\nStuck missions (crop, planner, samples taken, decisions):");
        for r in stuck {
            println!(
                "- {} ({:.0}% land), {}: {} samples, {} decisions; start ({:.0}, {:.0}, {:.2}), {:.0} m from land",
                r.crop,
                100.0 * r.land_fraction,
                r.planner,
                r.samples,
                r.decisions,
                r.start.0,
                r.start.1,
                r.start.2,
                r.coast_m
            );
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let options = options()?;
    let crops = coastal_crops(&options.data, options.crops, options.seed, 0.2..=0.5)?;
    let planners = coastal_planners(options.budget / 2);
    let jobs: Vec<(usize, usize)> = (0..crops.len())
        .flat_map(|crop| (0..planners.len()).map(move |planner| (crop, planner)))
        .collect();
    let rows: Vec<Row> = jobs
        .par_iter()
        .map(|&(index, planner)| -> Result<Row, SimError> {
            let crop = &crops[index];
            let world = World::build(&crop.world.validate()?, 0)?;
            let mut rng = ChaCha8Rng::seed_from_u64(options.seed ^ ((index as u64) << 8));
            let (x, y, theta) = start_on_water(&world, &mut rng);
            let mut mission = MissionConfig {
                sample_budget: options.budget,
                start: StartPose { x, y, theta },
                ..MissionConfig::default()
            };
            mission.search.iterations = options.iterations;
            let outcome = run_mission(
                &mission.validate()?,
                &planners[planner].validate()?,
                &world,
                index as u64,
                None,
            )?;
            Ok(measure(
                &crop.name,
                crop.land_fraction,
                &world,
                (x, y, theta),
                &outcome,
            ))
        })
        .collect::<Result<_, _>>()?;

    let mut csv = String::from(
        "crop,land_fraction,planner,end,samples,decisions,poses,poses_on_land,samples_on_land,dropped,distance_km\n",
    );
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{:.3},{},{},{},{},{},{},{},{},{:.3}",
            r.crop,
            r.land_fraction,
            r.planner,
            r.end,
            r.samples,
            r.decisions,
            r.poses,
            r.poses_on_land,
            r.samples_on_land,
            r.dropped,
            r.distance_km
        );
    }
    let out = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../target/coastal_crops.csv"
    ));
    std::fs::write(&out, csv)?;

    print_tables(&options, crops.len(), &planners, &rows);
    println!("\nPer-mission rows: {}", out.display());
    Ok(())
}
