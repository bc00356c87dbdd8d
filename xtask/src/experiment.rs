//! `cargo xtask experiment` and `cargo xtask figures`: run one of the paper's experiments, or
//! redraw an experiment's tables, report and figures from its stored trials.
//!
//! The experiment files under `experiments/` are embedded in the binary, so
//! `cargo xtask experiment synthetic` needs no file at run time; `--config FILE` runs any other.

use anyhow::{Context, Result, bail};
use clap::Args;
use pmcts_experiment::team::{TeamExperimentConfig, run_team_experiment};
use pmcts_experiment::{
    ExperimentConfig, ExperimentError, Overrides, RunOptions, Shard, StudyConfig, redraw,
    run_experiment, run_study_conditions,
};
use std::path::{Path, PathBuf};

/// The built-in experiments: name and file contents.
const BUILT_IN: &[(&str, &str)] = &[
    (
        "synthetic",
        include_str!("../../experiments/synthetic.toml"),
    ),
    ("real", include_str!("../../experiments/real.toml")),
    ("ocean", include_str!("../../experiments/ocean.toml")),
    (
        "real-worlds",
        include_str!("../../experiments/real-worlds.toml"),
    ),
    (
        "ocean-worlds",
        include_str!("../../experiments/ocean-worlds.toml"),
    ),
    ("study", include_str!("../../experiments/study.toml")),
    (
        "study-controls",
        include_str!("../../experiments/study-controls.toml"),
    ),
    (
        "study-lookahead",
        include_str!("../../experiments/study-lookahead.toml"),
    ),
    ("horizon", include_str!("../../experiments/horizon.toml")),
    ("large", include_str!("../../experiments/large.toml")),
    ("sparse", include_str!("../../experiments/sparse.toml")),
    ("poam", include_str!("../../experiments/poam.toml")),
    ("team", include_str!("../../experiments/team.toml")),
    (
        "poam-refits",
        include_str!("../../experiments/poam-refits.toml"),
    ),
];

/// Arguments of `cargo xtask experiment`.
#[derive(Debug, Args)]
pub(crate) struct ExperimentArgs {
    /// The experiment: `synthetic`, `real`, `ocean`, `real-worlds`, `ocean-worlds`, `large`,
    /// `study`, `study-controls`, `study-lookahead`, `horizon`, `sparse`, `poam`, `poam-refits` or
    /// `team` (built in), or any name with `--config FILE`. A file with `[[worlds]]` and
    /// `[[conditions]]` is a team experiment (`pmcts_experiment::team`). A file with a `[study]` table is a study:
    /// every condition it lists runs as an experiment under `DIR/<study>/<condition>/`, then the
    /// study's report.
    name: String,
    /// Number of seeds (seed indices 0..N).
    #[arg(long, value_name = "N")]
    seeds: Option<u64>,
    /// Samples per mission (the mission's sample budget).
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Output root; results go to `DIR/<name>/` (default: `results`, and `results/quick` for a
    /// `--quick` run, so a smoke run never meets a full run's results).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// A real grid as the world's field (.npy, .npz, .csv or .nc).
    #[arg(long, value_name = "FILE")]
    field: Option<PathBuf>,
    /// The array of an .npz file or the variable of a NetCDF file.
    #[arg(long, value_name = "NAME")]
    array: Option<String>,
    /// The index of a leading dimension of a NetCDF variable, e.g. `--select time=3`
    /// (repeatable, one per dimension).
    #[arg(long, value_name = "DIM=I", value_parser = parse_selection)]
    select: Vec<(String, usize)>,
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
    /// Run only this condition of a study (repeatable): the others are left as they are, and
    /// the study's report is written once every condition has finished.
    #[arg(long, value_name = "NAME")]
    condition: Vec<String>,
}

/// Runs `cargo xtask experiment`.
pub(crate) fn run(root: &Path, args: ExperimentArgs) -> Result<()> {
    let (text, origin) = experiment_text(&args)?;
    if TeamExperimentConfig::is_team(&text) {
        return run_team_command(root, &args, &text, &origin);
    }
    if StudyConfig::is_study(&text) {
        return run_study_command(root, &args, &text, &origin);
    }
    if !args.condition.is_empty() {
        bail!(
            "--condition applies to a study only; `{}` is an experiment",
            args.name
        );
    }
    run_experiment_command(root, &args, &text, &origin)
}

/// The experiment file's text (`--config FILE`, or the built-in one of that name) and where it
/// came from, for messages.
fn experiment_text(args: &ExperimentArgs) -> Result<(String, String)> {
    Ok(match &args.config {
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
                return Err(ExperimentError::UnknownExperiment {
                    name: args.name.clone(),
                    known: BUILT_IN
                        .iter()
                        .map(|(name, _)| (*name).to_owned())
                        .collect(),
                }
                .into());
            }
        },
    })
}

/// Runs a plain experiment file.
fn run_experiment_command(
    root: &Path,
    args: &ExperimentArgs,
    text: &str,
    origin: &str,
) -> Result<()> {
    let mut config = ExperimentConfig::from_toml(text, origin, args.quick)?;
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
        select: args.select.clone(),
    };
    config.apply(&overrides)?;
    let options = run_options(root, args);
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

/// Runs a team experiment file (see `pmcts_experiment::team`).
fn run_team_command(root: &Path, args: &ExperimentArgs, text: &str, origin: &str) -> Result<()> {
    if args.field.is_some() || args.array.is_some() || !args.select.is_empty() {
        bail!(
            "--field, --array and --select do not apply to a team experiment: it lists its worlds"
        );
    }
    if args.samples.is_some() || !args.condition.is_empty() {
        bail!("--samples and --condition do not apply to a team experiment: edit its file");
    }
    let mut config = TeamExperimentConfig::from_toml(text, origin, args.quick)?;
    if let Some(seeds) = args.seeds {
        if seeds == 0 {
            bail!("option `--seeds`: must be at least 1, got 0");
        }
        config.experiment.seeds = seeds;
    }
    if args.config.is_some() {
        config.experiment.name.clone_from(&args.name);
    }
    let options = run_options(root, args);
    let trials = config.trials().len();
    eprintln!(
        "team experiment {}: {} worlds x {} seeds, {trials} trials of {} samples{}",
        config.experiment.name,
        config.worlds.len(),
        config.experiment.seeds,
        config.mission.sample_budget,
        args.shard
            .map(|shard| format!(", shard {shard}"))
            .unwrap_or_default(),
    );
    let started = std::time::Instant::now();
    let summary = run_team_experiment(&config, root, &options.out_dir, args.jobs, args.shard)?;
    eprintln!(
        "{} trials run, {} already finished, {:.1} s; results in {}",
        summary.trials_run,
        summary.trials_skipped,
        started.elapsed().as_secs_f64(),
        summary.experiment_dir.display()
    );
    if summary.outputs.len() <= 1 {
        eprintln!("trials are missing (a shard ran): run again without --shard once all are in");
    } else {
        eprintln!("see {}", summary.experiment_dir.join("report.md").display());
    }
    Ok(())
}

/// The run options shared by experiments and studies.
fn run_options(root: &Path, args: &ExperimentArgs) -> RunOptions {
    let default_out = if args.quick {
        "results/quick"
    } else {
        "results"
    };
    RunOptions {
        out_dir: args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from(default_out)),
        jobs: args.jobs,
        shard: args.shard,
        show_progress: !args.no_progress,
        source_dir: root.to_path_buf(),
    }
}

/// Runs a study file: every condition, then the study's report.
fn run_study_command(root: &Path, args: &ExperimentArgs, text: &str, origin: &str) -> Result<()> {
    if args.field.is_some() || args.array.is_some() || !args.select.is_empty() {
        bail!(
            "--field, --array and --select do not apply to a study: its conditions fix their worlds"
        );
    }
    let mut study = StudyConfig::from_toml(text, origin, args.quick)?;
    if args.config.is_some() {
        study.study.name.clone_from(&args.name);
    }
    study.resolve_paths(root);
    study.apply(&Overrides {
        seeds: args.seeds,
        samples: args.samples,
        ..Overrides::default()
    })?;
    let total: usize = study
        .conditions
        .iter()
        .map(|(_, c)| c.experiment.seeds as usize * c.planners.len())
        .sum();
    eprintln!(
        "study {}: {} conditions, {total} trials{}",
        study.study.name,
        study.conditions.len(),
        args.shard
            .map(|shard| format!(", shard {shard}"))
            .unwrap_or_default(),
    );
    let count = study.conditions.len();
    let options = run_options(root, args);
    let summary = run_study_conditions(&study, &options, &args.condition, |index, condition| {
        eprintln!(
            "condition {}/{count}: {} ({}: {})",
            index + 1,
            condition.name,
            condition.factor,
            condition.level
        );
    })?;
    let run: usize = summary.conditions.iter().map(|c| c.trials_run).sum();
    let skipped: usize = summary.conditions.iter().map(|c| c.trials_skipped).sum();
    let seconds: f64 = summary.conditions.iter().map(|c| c.wall_time_seconds).sum();
    eprintln!("{run} trials run, {skipped} already finished, {seconds:.1} s");
    if args.shard.is_some() {
        eprintln!("shard done: rerun without --shard once every shard has finished");
    } else if !summary.waiting.is_empty() {
        eprintln!(
            "the study's report waits for {} more condition(s): {}",
            summary.waiting.len(),
            summary.waiting.join(", ")
        );
    } else {
        eprintln!("see {}", summary.study_dir.join("report.md").display());
    }
    Ok(())
}

/// Parses `--select DIM=I`.
fn parse_selection(text: &str) -> Result<(String, usize), String> {
    pmcts_sim::config::parse_selection(text).map_err(|error| error.to_string())
}

/// Runs `cargo xtask figures DIR`.
/// `cargo xtask stability DIR`: the stability criterion over the experiment's stored trials,
/// printed and written to `DIR/stability.md`, with every mission's RMSE curve in
/// `DIR/figures/stability.png`.
pub(crate) fn stability(
    dir: &Path,
    rule: pmcts_experiment::stability::StabilityRule,
) -> Result<()> {
    use pmcts_experiment::stability::{StabilityReport, draw_stability_curves};
    let records = pmcts_experiment::read_trials(dir)?;
    if records.is_empty() {
        bail!("no trials in {}", dir.display());
    }
    let report = StabilityReport::assess(&records, rule);
    let markdown = report.markdown();
    std::fs::write(dir.join("stability.md"), &markdown)?;
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures)?;
    draw_stability_curves(&figures.join("stability.png"), &records, rule.scores)?;
    print!("{markdown}");
    Ok(())
}

pub(crate) fn figures(dir: &Path) -> Result<()> {
    let written = redraw(dir)?;
    eprintln!("rewrote {} files in {}", written.len(), dir.display());
    Ok(())
}
