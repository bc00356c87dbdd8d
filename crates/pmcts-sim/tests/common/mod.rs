//! Helpers shared by the sim tests: the shared data directory.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The shared data directory (`../shared/data` beside the repository), or `None` (with a
/// printed notice) when it is missing outside CI; in CI (`CI=true`) its absence fails the test.
pub fn shared_data() -> Option<PathBuf> {
    let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared")).join("data");
    if data.is_dir() {
        return Some(data);
    }
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!(
            "the shared data directory {} is missing in CI",
            data.display()
        );
    }
    // Written to the process's stderr, not the test's captured output, so that the skip
    // shows in the summary of a passing run.
    let _ = writeln!(
        std::io::stderr(),
        "SKIPPED (notice): {} is missing; a shared-data test did not run",
        data.display()
    );
    None
}
