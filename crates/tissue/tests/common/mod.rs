//! What the tests share: the workspace's shipped assets.

use std::path::{Path, PathBuf};

/// `path` in the workspace's `assets/` folder.
pub fn asset(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets").join(path)
}
