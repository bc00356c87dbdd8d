//! `cargo xtask ci` and `cargo xtask bench`: the checks CI runs, runnable locally.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The folders of the shared data directory that CI's tests read: the real grids (`data/`) and
/// the golden files of independent implementations (`golden/`).
const SHARED_FOLDERS: [&str; 2] = ["data", "golden"];

/// Checks that the shared data directory, `../shared` beside the checkout, is there with its
/// `data/` and `golden/`; returns its path, or an error saying what is missing and why it
/// matters (under `CI=true` the tests that need it fail instead of skipping).
fn check_shared(root: &Path) -> Result<PathBuf> {
    let shared = root.join("..").join("shared");
    let missing: Vec<&str> = SHARED_FOLDERS
        .into_iter()
        .filter(|folder| !shared.join(folder).is_dir())
        .collect();
    if !missing.is_empty() {
        bail!(
            "the shared data directory {} is missing {}: CI runs with CI=true, where the tests \
             that read the real grids and golden files fail instead of skipping; put the shared \
             folder (with data/ and golden/) beside the checkout and rerun",
            shared.display(),
            missing
                .iter()
                .map(|folder| format!("{folder}/"))
                .collect::<Vec<_>>()
                .join(" and ")
        );
    }
    Ok(shared)
}

/// Checks that the shared data directory is there, then runs `.ci/run` with `CI=true`, the one
/// definition of what CI checks (it needs no system packages: it adds rustup components and
/// installs Python packages into a virtual environment under `target/`), then the tidy checks.
pub(crate) fn run(root: &Path) -> Result<()> {
    check_shared(root)?;
    let status = Command::new("bash")
        .arg(root.join(".ci/run"))
        .current_dir(root)
        .env("CI", "true")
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

/// The cargo that runs this xtask (`$CARGO`), or `cargo` from the path.
pub(crate) fn cargo() -> String {
    std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    /// A checkout `<scratch>/checkout` with, beside it, `<scratch>/shared` holding `folders`.
    fn checkout_beside(name: &str, folders: &[&str]) -> PathBuf {
        let scratch = std::env::temp_dir().join(format!("xtask-ci-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&scratch);
        let checkout = scratch.join("checkout");
        fs::create_dir_all(&checkout).unwrap();
        for folder in folders {
            fs::create_dir_all(scratch.join("shared").join(folder)).unwrap();
        }
        checkout
    }

    #[test]
    fn ci_refuses_to_start_without_the_shared_directory() {
        let cases: [(&str, &[&str], Option<&str>); 4] = [
            ("none", &[], Some("missing data/ and golden/")),
            ("no-golden", &["data"], Some("missing golden/")),
            ("no-data", &["golden"], Some("missing data/")),
            ("complete", &["data", "golden"], None),
        ];
        for (name, folders, expected_error) in cases {
            let checkout = checkout_beside(name, folders);
            let result = check_shared(&checkout);
            match (expected_error, result) {
                (None, Ok(shared)) => assert!(shared.join("golden").is_dir(), "{name}"),
                (Some(expected), Err(error)) => {
                    let message = error.to_string();
                    assert!(message.contains(expected), "{name}: {message}");
                    assert!(message.contains("shared"), "{name}: {message}");
                }
                (expected, result) => panic!("{name}: expected {expected:?}, got {result:?}"),
            }
            fs::remove_dir_all(checkout.parent().unwrap()).unwrap();
        }
    }

    /// `cargo xtask ci` stops at the check, before `.ci/run` starts: a checkout whose `.ci/run`
    /// would leave a mark shows none.
    #[test]
    fn ci_without_the_shared_directory_runs_nothing() {
        let checkout = checkout_beside("runs-nothing", &[]);
        fs::create_dir_all(checkout.join(".ci")).unwrap();
        fs::write(checkout.join(".ci/run"), "touch ran\n").unwrap();
        let result = run(&checkout);
        assert!(!checkout.join("ran").exists(), ".ci/run ran: {result:?}");
        let error = result.unwrap_err().to_string();
        assert!(error.contains("shared data directory"), "{error}");
        fs::remove_dir_all(checkout.parent().unwrap()).unwrap();
    }
}
