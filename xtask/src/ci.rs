//! `cargo xtask ci` and `cargo xtask bench`: the checks CI runs, runnable locally.

use anyhow::{Context, Result, bail};
use std::path::Path;
use std::process::Command;

/// Every step of `.ci/run` after its installs, in the same order.
pub(crate) const STEPS: &[(&str, &[&str])] = &[
    ("format", &["fmt", "--all", "--", "--check"]),
    (
        "clippy",
        &[
            "clippy",
            "--workspace",
            "--all-targets",
            "--",
            "-D",
            "warnings",
        ],
    ),
    ("tests", &["test", "--workspace"]),
    (
        "no_std core",
        &["build", "-p", "pmcts-core", "--no-default-features"],
    ),
    ("docs", &["doc", "--workspace", "--no-deps"]),
    ("benches compile", &["bench", "--workspace", "--no-run"]),
];

/// Runs all CI steps, stopping at the first failure.
pub(crate) fn run(root: &Path) -> Result<()> {
    for (name, args) in STEPS {
        eprintln!("==> {name}: cargo {}", args.join(" "));
        let mut command = Command::new(cargo());
        command.args(*args).current_dir(root);
        if *name == "docs" {
            command.env("RUSTDOCFLAGS", "-D warnings");
        }
        let status = command
            .status()
            .with_context(|| format!("could not start cargo for {name}"))?;
        if !status.success() {
            bail!("CI step `{name}` failed ({status})");
        }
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
