//! `cargo xtask experiment` and `cargo xtask figures`: run one of the paper's experiments, or
//! redraw an experiment's tables, report and figures from its stored trials.
//!
//! The experiment files under `experiments/` are embedded in the binary, so
//! `cargo xtask experiment synthetic` needs no file at run time; `--config FILE` runs any other.

use anyhow::{Context, Result, bail};
use clap::Args;
use pmcts_sim::SimError;
use pmcts_sim::experiment::{
    ExperimentConfig, Overrides, RunOptions, Shard, redraw, run_experiment,
};
use std::path::{Path, PathBuf};

/// The built-in experiments: name and file contents.
const BUILT_IN: &[(&str, &str)] = &[
    (
        "synthetic",
        include_str!("../../experiments/synthetic.toml"),
    ),
    ("real", include_str!("../../experiments/real.toml")),
];

/// Arguments of `cargo xtask experiment`.
#[derive(Debug, Args)]
pub(crate) struct ExperimentArgs {
    /// The experiment: `synthetic` or `real` (built in), or any name with `--config FILE`.
    name: String,
    /// Number of seeds (seed indices 0..N).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Samples per mission (the mission's sample budget).
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Output root; results go to `DIR/<name>/`.
    #[arg(long, value_name = "DIR", default_value = "results")]
    out: PathBuf,
    /// A real grid as the world's field (.npy, .npz, .csv, or .nc with NetCDF support).
    #[arg(long, value_name = "FILE")]
    field: Option<PathBuf>,
    /// The array of an .npz file or the variable of a NetCDF file.
    #[arg(long, value_name = "NAME")]
    array: Option<String>,
    /// A smoke run of under a minute: the experiment file's `[quick]` overrides.
    #[arg(long)]
    quick: bool,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Run only shard I of N (trials I, I+N, I+2N, ...; I from 0); join shards with `merge`.
    #[arg(long, value_name = "I/N")]
    shard: Option<Shard>,
    /// Read the experiment from FILE instead of the built-in one (relative paths inside it are
    /// taken from the project root).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Do not draw progress bars (they are drawn only on a terminal anyway).
    #[arg(long)]
    no_progress: bool,
}

/// Runs `cargo xtask experiment`.
pub(crate) fn run(root: &Path, args: ExperimentArgs) -> Result<()> {
    let (text, origin) = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("cannot read {}", path.display()))?;
            (text, path.display().to_string())
        }
        None => match BUILT_IN.iter().find(|(name, _)| *name == args.name) {
            Some((name, text)) => (
                (*text).to_owned(),
                format!("built-in {name} (experiments/{name}.toml)"),
            ),
            None => {
                return Err(SimError::UnknownExperiment {
                    name: args.name.clone(),
                    known: BUILT_IN
                        .iter()
                        .map(|(name, _)| (*name).to_owned())
                        .collect(),
                }
                .into());
            }
        },
    };
    let mut config = ExperimentConfig::from_toml(&text, &origin, args.quick)?;
    if args.config.is_some() {
        config.experiment.name.clone_from(&args.name);
    } else if config.experiment.name != args.name {
        bail!(
            "built-in experiment `{}` is named `{}` in its file",
            args.name,
            config.experiment.name
        );
    }
    config.resolve_paths(root);
    let field = match &args.field {
        Some(path) => Some(
            std::path::absolute(path).with_context(|| format!("bad path {}", path.display()))?,
        ),
        None => None,
    };
    let overrides = Overrides {
        seeds: args.seeds,
        samples: args.samples,
        field,
        array: args.array.clone(),
    };
    config.apply(&overrides)?;
    let options = RunOptions {
        out_dir: args.out.clone(),
        jobs: args.jobs,
        shard: args.shard,
        show_progress: !args.no_progress,
        source_dir: root.to_path_buf(),
    };
    let trials = config.experiment.seeds as usize * config.planners.len();
    eprintln!(
        "experiment {}: {} planners x {} seeds = {trials} trials of {} samples{}",
        config.experiment.name,
        config.planners.len(),
        config.experiment.seeds,
        config.mission.sample_budget,
        args.shard
            .map(|shard| format!(", shard {shard}"))
            .unwrap_or_default(),
    );
    let summary = run_experiment(&config, &options)?;
    eprintln!(
        "{} trials run, {} already finished, {:.1} s; results in {}",
        summary.trials_run,
        summary.trials_skipped,
        summary.wall_time_seconds,
        summary.experiment_dir.display()
    );
    if args.shard.is_some() {
        eprintln!("shard done: join the shards with `cargo xtask merge <dir>...`");
    } else {
        eprintln!("see {}", summary.experiment_dir.join("report.md").display());
    }
    Ok(())
}

/// Runs `cargo xtask figures DIR`.
pub(crate) fn figures(dir: &Path) -> Result<()> {
    let written = redraw(dir)?;
    eprintln!("rewrote {} files in {}", written.len(), dir.display());
    Ok(())
}
