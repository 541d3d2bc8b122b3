//! Where the repository is.

use std::path::PathBuf;

/// The workspace root (this crate's parent directory).
pub fn root() -> PathBuf {
    let xtask = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    xtask.parent().unwrap_or(xtask).to_path_buf()
}
