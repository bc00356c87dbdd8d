//! `cargo xtask merge`: join the shard directories of an experiment into one and write its
//! summary, tables, report, figures and manifest.

use anyhow::Result;
use clap::Args;
use std::path::{Path, PathBuf};

/// Arguments of `cargo xtask merge`.
#[derive(Debug, Args)]
pub(crate) struct MergeArgs {
    /// The shards' experiment directories (each `<out>/<name>` of a `--shard` run).
    #[arg(required = true, value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// Output root; the merged experiment goes to `DIR/<name>/`.
    #[arg(long, value_name = "DIR", default_value = "results")]
    out: PathBuf,
}

/// Runs `cargo xtask merge`.
pub(crate) fn run(root: &Path, args: &MergeArgs) -> Result<()> {
    let summary = pmcts_experiment::merge(&args.dirs, &args.out, root)?;
    eprintln!(
        "merged {} trials from {} directories into {}",
        summary.trials_skipped,
        args.dirs.len(),
        summary.experiment_dir.display()
    );
    Ok(())
}
