//! Helpers shared by the experiment tests: scratch directories, run options, output files, shared data.

// Each test binary that includes this module uses only some of its helpers.
#![allow(dead_code)]

use pmcts_experiment::RunOptions;
use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

/// An empty scratch directory `<target tmp>/<group>/<name>`.
pub fn scratch_dir(group: &str, name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join(group)
        .join(name);
    if dir.exists() {
        fs::remove_dir_all(&dir).unwrap();
    }
    fs::create_dir_all(&dir).unwrap();
    dir
}

/// Run options writing to `out_dir` with `jobs` threads and no progress bars.
pub fn options(out_dir: &Path, jobs: usize) -> RunOptions {
    RunOptions {
        out_dir: out_dir.to_path_buf(),
        jobs: Some(jobs),
        shard: None,
        show_progress: false,
        source_dir: PathBuf::from(env!("CARGO_MANIFEST_DIR")),
    }
}

/// Every file under `dir` (relative path -> bytes), except manifests (at any depth).
pub fn files_without_manifests(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(current) = stack.pop() {
        for entry in fs::read_dir(&current).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let relative = path
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .into_owned();
                let is_manifest = path
                    .file_name()
                    .is_some_and(|name| name.to_string_lossy().starts_with("manifest"));
                if !is_manifest {
                    files.insert(relative, fs::read(&path).unwrap());
                }
            }
        }
    }
    files
}

pub use pmcts_test_support::shared_data;
