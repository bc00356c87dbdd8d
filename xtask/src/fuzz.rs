//! `cargo xtask fuzz TARGET [--seconds N]`: seed a target's corpus and run it under cargo-fuzz.
//!
//! The targets live in `fuzz/` (a crate of its own, built by cargo-fuzz with the nightly
//! toolchain and never by CI). Seeds come from the real files in `../shared/data/` (when
//! present), the test fixtures, the experiment files, `fuzz/seeds/`, and, for the trial-file and
//! checkpoint targets, a tiny experiment and an interrupted mission run here. The corpus, and
//! any crash libFuzzer finds, stay under `fuzz/corpus/` and `fuzz/artifacts/` (not committed).

use anyhow::{Context, Result, bail};
use clap::Args;
use pmcts_experiment::{ExperimentConfig, RunOptions, run_experiment};
use pmcts_sim::{MissionOptions, World, run_mission_with};
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The targets, with the extensions of the seed files each takes.
const TARGETS: &[(&str, &[&str])] = &[
    ("load_npy", &["npy"]),
    ("load_npz", &["npz"]),
    ("load_csv", &["csv"]),
    ("load_netcdf", &["nc"]),
    ("experiment_config", &["toml"]),
    ("checkpoint", &[]),
    ("trial_file", &[]),
];

/// Arguments of `cargo xtask fuzz`.
#[derive(Debug, Args)]
pub(crate) struct FuzzArgs {
    /// The target: load_npy, load_npz, load_csv, load_netcdf, experiment_config, checkpoint,
    /// trial_file.
    target: String,
    /// How long to fuzz (libFuzzer's -max_total_time).
    #[arg(long, value_name = "N", default_value_t = 600)]
    seconds: u64,
}

/// A tiny experiment whose trials and checkpoints seed the `trial_file` and `checkpoint`
/// targets.
const TINY: &str = r#"
[experiment]
name = "fuzz-seed"
seeds = 1
base_seed = 3
summary_every = 10

[world]
width = 10000.0
height = 10000.0
planning_rows = 10
planning_cols = 10

[world.field]
kind = "synthetic"
n_sources = 2

[mission]
sample_budget = 30
checkpoint_every = 1

[mission.search]
iterations = 30

[[planners]]
kind = "pareto_mcts"
chooser = "uniform"
"#;

pub(crate) fn run(root: &Path, args: &FuzzArgs) -> Result<()> {
    let Some(&(target, extensions)) = TARGETS.iter().find(|(name, _)| *name == args.target) else {
        let names: Vec<&str> = TARGETS.iter().map(|(name, _)| *name).collect();
        bail!(
            "unknown fuzz target `{}`; the targets are {}",
            args.target,
            names.join(", ")
        );
    };
    if args.seconds == 0 {
        bail!("--seconds must be > 0");
    }
    let cargo_fuzz = Command::new("cargo")
        .args(["+nightly", "fuzz", "--version"])
        .output();
    if !cargo_fuzz.is_ok_and(|output| output.status.success()) {
        bail!(
            "cargo-fuzz with the nightly toolchain is needed: `rustup toolchain install nightly` \
             and `cargo install cargo-fuzz`"
        );
    }
    let fuzz_dir = root.join("fuzz");
    let corpus = fuzz_dir.join("corpus").join(target);
    fs::create_dir_all(&corpus).with_context(|| format!("creating {}", corpus.display()))?;
    let seeded = seed(root, target, extensions, &corpus)?;
    println!(
        "fuzz {target}: {seeded} seed files in {}, {} s",
        corpus.display(),
        args.seconds
    );
    let status = Command::new("cargo")
        .current_dir(&fuzz_dir)
        .args(["+nightly", "fuzz", "run", target])
        .arg(&corpus)
        .arg("--")
        .arg(format!("-max_total_time={}", args.seconds))
        .args(["-rss_limit_mb=2048", "-timeout=20", "-print_final_stats=1"])
        .status()
        .context("running cargo fuzz")?;
    if !status.success() {
        bail!(
            "fuzz {target} stopped with {status}: the crashing input is under {}",
            fuzz_dir.join("artifacts").join(target).display()
        );
    }
    Ok(())
}

/// Copies the seed files of `target` into `corpus`; returns how many it holds.
fn seed(root: &Path, target: &str, extensions: &[&str], corpus: &Path) -> Result<usize> {
    let mut sources: Vec<PathBuf> = Vec::new();
    let shared = root.join("..").join("shared").join("data");
    if shared.is_dir() {
        sources.push(shared);
    } else {
        eprintln!(
            "note: {} is missing; seeding without the real files",
            shared.display()
        );
    }
    sources.push(root.join("crates/pmcts-env/tests/fixtures"));
    sources.push(root.join("experiments"));
    sources.push(root.join("fuzz/seeds").join(target));
    for dir in sources.iter().filter(|dir| dir.is_dir()) {
        for entry in fs::read_dir(dir).with_context(|| format!("listing {}", dir.display()))? {
            let path = entry?.path();
            let matches = path
                .extension()
                .and_then(|extension| extension.to_str())
                .is_some_and(|extension| extensions.contains(&extension));
            if matches || dir.ends_with(target) {
                copy_into(&path, corpus)?;
            }
        }
    }
    if matches!(target, "trial_file" | "checkpoint") {
        generated_seeds(target, corpus)?;
    }
    Ok(fs::read_dir(corpus)?.count())
}

fn copy_into(path: &Path, corpus: &Path) -> Result<()> {
    let name = path.file_name().context("a seed file has a name")?;
    fs::copy(path, corpus.join(name))
        .with_context(|| format!("copying {} into the corpus", path.display()))?;
    Ok(())
}

/// Trial files of a tiny experiment, or the checkpoint of a mission stopped after a few
/// decisions.
fn generated_seeds(target: &str, corpus: &Path) -> Result<()> {
    let config = ExperimentConfig::from_toml(TINY, "built-in fuzz seed", false)?;
    let scratch = std::env::temp_dir().join(format!("pmcts-fuzz-seed-{}", std::process::id()));
    let _ = fs::remove_dir_all(&scratch);
    fs::create_dir_all(&scratch)?;
    if target == "trial_file" {
        let options = RunOptions {
            out_dir: scratch.clone(),
            jobs: Some(1),
            shard: None,
            show_progress: false,
            source_dir: scratch.clone(),
        };
        let summary = run_experiment(&config, &options)?;
        for entry in fs::read_dir(summary.experiment_dir.join("trials"))? {
            copy_into(&entry?.path(), corpus)?;
        }
    } else {
        let world = World::build(&config.world.validate()?, 1)?;
        for stop in [1, 3] {
            let path = scratch.join(format!("stopped-after-{stop}.bin"));
            let options = MissionOptions {
                checkpoint: Some(&path),
                stop_after_decisions: Some(stop),
                on_decision: None,
            };
            let (mission, planner) = (config.mission.validate()?, config.planners[0].validate()?);
            run_mission_with(&mission, &planner, &world, 5, &options)?;
            copy_into(&path, corpus)?;
        }
    }
    fs::remove_dir_all(&scratch)?;
    Ok(())
}
