//! `cargo xtask`: the project's automation, one module per subcommand.
//!
//! Thin by design: it parses arguments and dispatches; algorithms live in the library crates.

mod ci;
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
    /// Run every check that `.ci/run` runs (format, clippy, tests, no_std build, docs, benches).
    Ci,
    /// Check repository conventions (crate docs, architecture map, file headers).
    Tidy,
    /// Run the criterion benchmarks (all, or those whose name matches FILTER).
    Bench {
        /// Only run benchmarks matching this criterion filter.
        filter: Option<String>,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let root = project_root();
    match cli.command {
        Command::Ci => ci::run(&root),
        Command::Tidy => tidy::run(&root),
        Command::Bench { filter } => ci::bench(&root, filter.as_deref()),
    }
}

/// The workspace root: the parent of this crate's manifest directory.
fn project_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}
