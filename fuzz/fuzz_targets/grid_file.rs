//! Shared by the `load_*` targets: the loaders read files (the format comes from the file name),
//! so each input is written to a per-process file of the format's extension and loaded through
//! the public `load_grid`, exactly as a user's file would be.

use std::path::PathBuf;

pub fn load(data: &[u8], extension: &str) {
    let path: PathBuf =
        std::env::temp_dir().join(format!("pmcts-fuzz-{}.{extension}", std::process::id()));
    std::fs::write(&path, data).expect("the fuzz input file is writable");
    // Any input: a grid or an error naming the file, never a panic or an abort.
    if let Ok(grid) = pmcts_env::load_grid(&path, None) {
        assert!(grid.rows() > 0 && grid.cols() > 0);
    }
}
