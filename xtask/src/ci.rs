//! `cargo xtask ci` and `cargo xtask bench`: the checks CI runs, runnable locally.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

/// Runs `.ci/run`, the one definition of what CI checks (it installs missing system packages
/// first, so it may ask for root on a fresh machine), then the tidy checks.
pub(crate) fn run(root: &Path) -> Result<()> {
    let status = Command::new("bash")
        .arg(root.join(".ci/run"))
        .current_dir(root)
        .status()
        .context("could not start bash to run .ci/run")?;
    if !status.success() {
        bail!(".ci/run failed ({status})");
    }
    crate::tidy::run(root)
}

/// Runs the criterion benchmarks, optionally filtered.
pub(crate) fn bench(root: &Path, filter: Option<&str>) -> Result<()> {
    let mut command = Command::new(cargo());
    command
        .args(["bench", "-p", "pmcts-benches"])
        .current_dir(root);
    if let Some(filter) = filter {
        command.args(["--", filter]);
    }
    let status = command.status().context("could not start cargo bench")?;
    if !status.success() {
        bail!("cargo bench failed ({status})");
    }
    Ok(())
}

fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned())
}
