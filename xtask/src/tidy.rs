//! `cargo xtask tidy`: repository conventions that a test can check.
//!
//! - every crate directory under `crates/` is named in `docs/architecture.md`;
//! - every Rust source file opens with a `//!` line;
//! - every library crate root denies missing docs.

use anyhow::{Context, Result, bail};
use std::fs;
use std::path::{Path, PathBuf};

/// Runs every tidy check and reports all violations at once.
pub(crate) fn run(root: &Path) -> Result<()> {
    let mut problems = Vec::new();
    let architecture = fs::read_to_string(root.join("docs/architecture.md"))
        .context("docs/architecture.md is missing")?;
    for crate_dir in crate_dirs(root)? {
        let name = crate_dir
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        if !architecture.contains(&format!("`{name}`")) {
            problems.push(format!("crate {name} is not named in docs/architecture.md"));
        }
        let lib = crate_dir.join("src/lib.rs");
        if lib.exists() {
            let text = fs::read_to_string(&lib)?;
            if !text.contains("#![deny(missing_docs)]") {
                problems.push(format!("{} does not deny missing docs", lib.display()));
            }
        }
    }
    for dir in ["crates", "xtask", "benches"] {
        for file in rust_files(&root.join(dir))? {
            let text = fs::read_to_string(&file)?;
            if !text.trim_start().starts_with("//!") {
                problems.push(format!(
                    "{} does not open with a `//!` line",
                    file.display()
                ));
            }
        }
    }
    if problems.is_empty() {
        eprintln!("tidy: ok");
        Ok(())
    } else {
        for problem in &problems {
            eprintln!("tidy: {problem}");
        }
        bail!("{} tidy problem(s)", problems.len())
    }
}

fn crate_dirs(root: &Path) -> Result<Vec<PathBuf>> {
    let mut dirs = Vec::new();
    for entry in fs::read_dir(root.join("crates"))? {
        let path = entry?.path();
        if path.join("Cargo.toml").exists() {
            dirs.push(path);
        }
    }
    dirs.sort();
    Ok(dirs)
}

fn rust_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    if !dir.exists() {
        return Ok(files);
    }
    let mut stack = vec![dir.to_path_buf()];
    while let Some(current) = stack.pop() {
        for entry in fs::read_dir(&current)? {
            let path = entry?.path();
            let name = path.file_name().unwrap_or_default();
            if path.is_dir() {
                if name != "target" && name != "proptest-regressions" {
                    stack.push(path);
                }
            } else if path.extension().is_some_and(|ext| ext == "rs") {
                files.push(path);
            }
        }
    }
    files.sort();
    Ok(files)
}

#[cfg(test)]
mod tests {
    /// The repository itself passes its tidy checks.
    #[test]
    fn repository_is_tidy() {
        super::run(&crate::project_root()).unwrap();
    }
}
