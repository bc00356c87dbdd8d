//! `cargo xtask`: the project's automation, one module per subcommand.
//!
//! Thin by design: it parses arguments and dispatches; algorithms live in the library crates.

mod ab;
mod ci;
mod experiment;
mod fuzz;
mod merge;
mod tidy;

use anyhow::Result;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Debug, Parser)]
#[command(name = "cargo xtask", about = "pmcts project automation")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run `.ci/run` (format, clippy, tests, no_std build, docs, benches compiled), then tidy.
    Ci,
    /// Check repository conventions (crate docs, architecture map, file headers).
    Tidy,
    /// Run the benchmarks (all, or those whose name matches FILTER): criterion's, and the
    /// figures against their lower bounds on this machine (`limits`).
    Bench {
        /// Only run benchmarks matching this criterion filter.
        filter: Option<String>,
    },
    /// Time one case (the core search, the informative decision) as built from a base revision
    /// and from the working tree, alternately in one process, and compare their results.
    Ab(ab::AbArgs),
    /// Run an experiment of the paper (`synthetic`, `real`) and write its tables, figures and report.
    Experiment(experiment::ExperimentArgs),
    /// Join the shard directories of an experiment and write its tables, figures and report.
    Merge(merge::MergeArgs),
    /// Fuzz an input parser with cargo-fuzz (nightly toolchain; not part of CI).
    Fuzz(fuzz::FuzzArgs),
    /// Redraw the tables, figures and report of an experiment directory from its stored trials.
    Figures {
        /// The experiment directory (`<out>/<name>`).
        dir: PathBuf,
    },
    /// Judge whether an experiment's maps kept improving (the criterion of
    /// `experiments/large.toml`): writes `DIR/stability.md` and `DIR/figures/stability.png`.
    Stability {
        /// The experiment directory (`<out>/<name>`).
        dir: PathBuf,
        /// Metric points after this many samples are judged.
        #[arg(long, default_value_t = 2000)]
        after: usize,
        /// Largest allowed excess over a mission's running minimum RMSE (0.05: 5%).
        #[arg(long, default_value_t = 0.05)]
        tolerance: f64,
        /// The mean final RMSE must be below the mean RMSE at this many samples.
        #[arg(long, default_value_t = 5000)]
        midpoint: usize,
        /// Judge the RMSE at the world's evaluation points (`world.evaluation_points`) instead
        /// of the map's at the metric points.
        #[arg(long)]
        evaluation_points: bool,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let root = project_root();
    match cli.command {
        Command::Ci => ci::run(&root),
        Command::Tidy => tidy::run(&root),
        Command::Bench { filter } => ci::bench(&root, filter.as_deref()),
        Command::Ab(args) => ab::run(&root, &args),
        Command::Experiment(args) => experiment::run(&root, args),
        Command::Merge(args) => merge::run(&root, &args),
        Command::Fuzz(args) => fuzz::run(&root, &args),
        Command::Figures { dir } => experiment::figures(&dir),
        Command::Stability {
            dir,
            after,
            tolerance,
            midpoint,
            evaluation_points,
        } => experiment::stability(
            &dir,
            pmcts_experiment::stability::StabilityRule {
                after,
                tolerance,
                midpoint,
                scores: if evaluation_points {
                    pmcts_experiment::stability::StabilityScores::EvaluationPoints
                } else {
                    pmcts_experiment::stability::StabilityScores::Map
                },
            },
        ),
    }
}

/// The workspace root: the parent of this crate's manifest directory.
fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}
