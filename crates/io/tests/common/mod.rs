//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// The shared real data (`../shared/data` beside the project), or `None` with a printed reason.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        skip_absent(&dir);
        None
    }
}

/// The project's bundled `data/` folder.
pub fn bundled_data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../data")
}

/// The seed corpus of tiny valid files.
pub fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")
}

#[path = "../../../../tests/support/skip.rs"]
mod skip;
/// The loud skip of a test whose shared data is absent (`tests/support/skip.rs`).
#[allow(unused_imports)] // not every test file skips
pub use skip::skip_absent;
