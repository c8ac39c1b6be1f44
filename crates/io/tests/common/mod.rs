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

/// Says that a test is skipped because the shared data file (or folder) `path` is absent:
/// on the terminal, past the test harness's capture (so a run that skipped says so where
/// it is seen), and as a failure when `PSS_REQUIRE_DATA=1` (CI sets it, so that a missing
/// `../shared/data` cannot pass unseen).
pub fn skip_absent(path: &std::path::Path) {
    if std::env::var("PSS_REQUIRE_DATA").is_ok_and(|v| v == "1") {
        panic!(
            "{} is absent, and PSS_REQUIRE_DATA=1 requires the shared data",
            path.display()
        );
    }
    use std::io::Write;
    // Written to the process's stderr directly: `eprintln!` would be captured and shown
    // only for failing tests.
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED (shared data absent; PSS_REQUIRE_DATA=1 makes this a failure): {}",
        path.display()
    );
}
