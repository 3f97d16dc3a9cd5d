//! Helpers shared by the CLI test binaries.

use std::path::{Path, PathBuf};

/// A temporary directory, unique per test binary, process and test, removed when dropped
/// (also when the test panics).
pub struct TempDir(PathBuf);

impl TempDir {
    /// A fresh, empty directory for `test`.
    pub fn new(test: &str) -> Self {
        // module_path! is `<test binary>::common`: two binaries never share a directory.
        let binary = module_path!().split("::").next().unwrap_or("tests");
        let dir = std::env::temp_dir().join(format!("dbw-{binary}-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the temporary directory");
        TempDir(dir)
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `table2` on short runs, for tests of what it writes rather than its numbers: one
/// training and one held-out seed of 4 s (longer than the 3 s settling time no index
/// counts).
#[allow(dead_code)] // not every test binary that includes this module runs table2
pub const TABLE2_SHORT: [&str; 8] = [
    "--seeds",
    "1",
    "--train-seeds",
    "1",
    "--train-duration-s",
    "4",
    "--duration-s",
    "4",
];
