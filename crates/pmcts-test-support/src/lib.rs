//! What the pmcts crates' test suites share: where the shared directory is (`../shared` beside
//! the repository, with the real grids in `data/` and the golden files of independent
//! implementations in `golden/`), and one rule for a test that needs it.
//!
//! **The rule.** Under CI (`CI=true`, which `.ci/run` sets) a missing directory fails the test,
//! so that a run without the data cannot pass as one with it. Elsewhere the test skips, and says
//! so where a passing run shows it: the notice goes to the process's standard error, not to the
//! test's captured output (which the harness shows only for a failure).
//!
//! ```no_run
//! let Some(data) = pmcts_test_support::shared_data() else {
//!     return; // skipped, with a notice
//! };
//! assert!(data.join("topobathy.npz").is_file());
//! ```

#![deny(missing_docs)]

use std::io::Write;

pub use digest::Digest;

mod digest;
use std::path::{Path, PathBuf};

/// The shared directory beside the repository (it may not exist).
pub fn shared_root() -> PathBuf {
    // crates/pmcts-test-support -> the repository -> the directory that holds it.
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let beside = crate_dir.ancestors().nth(3).unwrap_or(crate_dir);
    beside.join("shared")
}

/// `../shared/data` (the real grids), or `None` after a notice when it is missing outside CI.
///
/// # Panics
/// When it is missing under `CI=true`.
pub fn shared_data() -> Option<PathBuf> {
    required(shared_root().join("data"), "a shared-data test")
}

/// `../shared/golden` (the golden files of independent implementations), or `None` after a
/// notice when it is missing outside CI.
///
/// # Panics
/// When it is missing under `CI=true`.
pub fn shared_golden() -> Option<PathBuf> {
    required(shared_root().join("golden"), "a golden-file test")
}

/// Whether this run is CI's (`CI=true`).
pub fn in_ci() -> bool {
    std::env::var("CI").as_deref() == Ok("true")
}

fn required(dir: PathBuf, what: &str) -> Option<PathBuf> {
    if dir.is_dir() {
        return Some(dir);
    }
    assert!(
        !in_ci(),
        "{} is missing: under CI=true {what} must run",
        dir.display()
    );
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED (notice): {} is missing; {what} did not run",
        dir.display()
    );
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shared_directory_is_beside_the_repository() {
        let root = shared_root();
        assert!(root.ends_with("shared"));
        let repository = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        assert!(repository.join(".ci/run").is_file());
        assert_eq!(
            root.parent().unwrap().canonicalize().unwrap(),
            repository.join("..").canonicalize().unwrap()
        );
    }

    #[test]
    fn a_directory_that_exists_is_returned_whatever_ci_says() {
        let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        assert_eq!(required(here.clone(), "this test"), Some(here));
    }
}
