//! `cargo xtask tidy`: repository conventions that a test can check.
//!
//! - every crate directory under `crates/` is named in `docs/architecture.md`;
//! - the dependency edges between the workspace's packages that `docs/architecture.md` states
//!   (its table under "Dependency edges") are exactly those of their `Cargo.toml` files
//!   (`[dependencies]`, not dev-dependencies), so the map fails CI when it stops being true;
//! - every feature a crate declares does something: it enables other features or optional
//!   dependencies, or a `cfg(feature = ...)` in the crate reads it;
//! - every Rust source file opens with a `//!` line;
//! - every library crate root denies missing docs.

use anyhow::{Context, Result, bail};
use std::collections::{BTreeMap, BTreeSet};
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
    problems.extend(edge_problems(root, &architecture)?);
    for crate_dir in crate_dirs(root)? {
        problems.extend(feature_problems(&crate_dir)?);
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

/// The workspace's packages that `docs/architecture.md`'s edge table covers: `crates/*`,
/// `xtask` and `benches`.
fn packages(root: &Path) -> Result<Vec<PathBuf>> {
    let mut dirs = crate_dirs(root)?;
    dirs.extend(["xtask", "benches"].map(|dir| root.join(dir)));
    Ok(dirs)
}

/// The keys of one `[section]` of a Cargo.toml (a line-based read: the workspace's manifests
/// write one key per line), with the text after each key's `=`.
fn section<'a>(manifest: &'a str, name: &str) -> Vec<(&'a str, &'a str)> {
    let header = format!("[{name}]");
    let mut inside = false;
    let mut keys = Vec::new();
    for line in manifest.lines() {
        let line = line.trim();
        if line.starts_with('[') {
            inside = line == header;
        } else if inside
            && !line.starts_with('#')
            && let Some((key, value)) = line.split_once('=')
        {
            let key = key.trim().trim_end_matches(".workspace").trim();
            keys.push((key, value.trim()));
        }
    }
    keys
}

fn package_name(manifest: &str) -> Option<&str> {
    section(manifest, "package")
        .into_iter()
        .find(|(key, _)| *key == "name")
        .map(|(_, value)| value.trim_matches('"'))
}

/// The edges of the table under `### Dependency edges` in `docs/architecture.md`: a row
/// `| \`package\` | \`dependency\`, ... |` (or `none`) per package.
fn stated_edges(architecture: &str) -> BTreeMap<String, BTreeSet<String>> {
    let mut edges = BTreeMap::new();
    let Some(start) = architecture.find("### Dependency edges") else {
        return edges;
    };
    let names = |cell: &str| -> BTreeSet<String> {
        cell.split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_owned)
            .collect()
    };
    for line in architecture[start..].lines().skip(1) {
        if line.starts_with("### ") || line.starts_with("## ") {
            break;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // `| a | b |` splits into ["", a, b, ""].
        if cells.len() == 4 && cells[1].starts_with('`') {
            let package = names(cells[1]).into_iter().next().unwrap_or_default();
            edges.insert(package, names(cells[2]));
        }
    }
    edges
}

/// Where the stated dependency edges and the manifests disagree.
fn edge_problems(root: &Path, architecture: &str) -> Result<Vec<String>> {
    let stated = stated_edges(architecture);
    let mut problems = Vec::new();
    if stated.is_empty() {
        problems.push("docs/architecture.md has no table under `### Dependency edges`".to_owned());
        return Ok(problems);
    }
    let mut seen = BTreeSet::new();
    for dir in packages(root)? {
        let path = dir.join("Cargo.toml");
        let manifest =
            fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
        let Some(name) = package_name(&manifest) else {
            problems.push(format!("{} has no package name", path.display()));
            continue;
        };
        seen.insert(name.to_owned());
        let actual: BTreeSet<String> = section(&manifest, "dependencies")
            .into_iter()
            .map(|(key, _)| key)
            .filter(|key| key.starts_with("pmcts-"))
            .map(str::to_owned)
            .collect();
        match stated.get(name) {
            None => problems.push(format!(
                "docs/architecture.md's dependency edges have no row for `{name}`"
            )),
            Some(edges) if *edges != actual => problems.push(format!(
                "docs/architecture.md says `{name}` depends on {edges:?}; its Cargo.toml on {actual:?}"
            )),
            Some(_) => {}
        }
    }
    for name in stated.keys().filter(|name| !seen.contains(*name)) {
        problems.push(format!(
            "docs/architecture.md's dependency edges name `{name}`, which is not a package here"
        ));
    }
    Ok(problems)
}

/// Features of the crate in `crate_dir` that do nothing: no other feature or optional
/// dependency, and no `cfg(feature = ...)` of the crate's sources reads them.
fn feature_problems(crate_dir: &Path) -> Result<Vec<String>> {
    let manifest = fs::read_to_string(crate_dir.join("Cargo.toml"))?;
    let mut sources = String::new();
    for dir in ["src", "tests", "benches", "examples"] {
        for file in rust_files(&crate_dir.join(dir))? {
            sources.push_str(&fs::read_to_string(&file)?);
        }
    }
    let mut problems = Vec::new();
    for (feature, value) in section(&manifest, "features") {
        let enables_something = value.trim_matches(|c| c == '[' || c == ']').trim() != "";
        let read = sources.contains(&format!("feature = \"{feature}\""));
        if feature != "default" && !enables_something && !read {
            problems.push(format!(
                "{}: feature `{feature}` enables nothing and no cfg reads it",
                crate_dir.join("Cargo.toml").display()
            ));
        }
    }
    Ok(problems)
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

    /// A wrong edge in the doc, a missing row and a row for no package each fail the check.
    #[test]
    fn a_stated_edge_that_is_not_in_the_manifests_fails() {
        let root = crate::project_root();
        let doc = std::fs::read_to_string(root.join("docs/architecture.md")).unwrap();
        assert!(super::edge_problems(&root, &doc).unwrap().is_empty());
        let row = "| `pmcts-eval` | `pmcts-core` |";
        assert!(doc.contains(row));
        let wrong = doc.replace(row, "| `pmcts-eval` | `pmcts-core`, `pmcts-gp` |");
        let problems = super::edge_problems(&root, &wrong).unwrap();
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(
            problems[0].contains("`pmcts-eval` depends on"),
            "{problems:?}"
        );
        let missing = doc.replace(&format!("{row}\n"), "");
        let problems = super::edge_problems(&root, &missing).unwrap();
        assert!(
            problems[0].contains("no row for `pmcts-eval`"),
            "{problems:?}"
        );
        let extra = doc.replace(row, &format!("{row}\n| `pmcts-ghost` | none |"));
        let problems = super::edge_problems(&root, &extra).unwrap();
        assert!(
            problems[0].contains("`pmcts-ghost`, which is not a package"),
            "{problems:?}"
        );
    }

    /// A declared feature that enables nothing and that no cfg reads is reported.
    #[test]
    fn a_feature_that_does_nothing_fails() {
        let dir = std::env::temp_dir().join(format!("pmcts-tidy-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("src")).unwrap();
        std::fs::write(
            dir.join("Cargo.toml"),
            "[package]\nname = \"x\"\n\n[features]\ndefault = [\"a\"]\na = []\nb = []\nc = [\"dep:y\"]\n",
        )
        .unwrap();
        std::fs::write(
            dir.join("src/lib.rs"),
            "//! x\n#[cfg(feature = \"a\")]\nfn f() {}\n",
        )
        .unwrap();
        let problems = super::feature_problems(&dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(problems.len(), 1, "{problems:?}");
        assert!(problems[0].contains("feature `b`"), "{problems:?}");
    }
}
