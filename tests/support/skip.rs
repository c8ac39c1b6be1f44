//! Loud skips, shared by the test crates of the workspace (each includes this file with
//! `#[path]`; cargo does not build `tests/support/` as a test of its own). A test that
//! cannot run because something outside the repository is absent says so on the
//! terminal, past the test harness's capture (so a run that skipped says so where it is
//! seen), and fails instead when the variable that requires it is `1` (`.ci/run` sets
//! them, so that CI cannot pass without running the test).
#![allow(dead_code)] // each test crate uses a different subset

use std::io::Write;
use std::path::Path;

/// Whether the environment variable `require` is `1`.
pub fn required(require: &str) -> bool {
    std::env::var(require).is_ok_and(|v| v == "1")
}

/// Says that a test is skipped because `what` is absent (`detail` says which), or panics
/// when `require=1`.
pub fn skip_loudly(what: &str, require: &str, detail: &str) {
    if required(require) {
        panic!("{what} is absent ({detail}), and {require}=1 requires it");
    }
    // Written to the process's stderr directly: `eprintln!` would be captured and shown
    // only for failing tests.
    let _ = writeln!(
        std::io::stderr().lock(),
        "SKIPPED ({what} absent; {require}=1 makes this a failure): {detail}"
    );
}

/// Says that a test is skipped because the shared data file (or folder) `path` is absent,
/// or fails under `PSS_REQUIRE_DATA=1` (so that a missing `../shared/data` cannot pass
/// unseen).
pub fn skip_absent(path: &Path) {
    skip_loudly(
        "shared data",
        "PSS_REQUIRE_DATA",
        &path.display().to_string(),
    );
}
