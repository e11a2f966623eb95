//! Shared helpers of the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The real data sets: `$RIGCAL_DATA` or `../shared/data` beside the repository. `None` (with a notice on
/// stderr) when absent, so the tests that need them skip.
pub fn data_dir(set: &str) -> Option<PathBuf> {
    let root = std::env::var_os("RIGCAL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let dir = root.join(set);
    if dir.exists() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: real data set {} not found (set RIGCAL_DATA or provide ../shared/data)", dir.display());
        None
    }
}
