//! Running the `pss` binary from the end-to-end tests.
#![allow(dead_code)] // each test file uses a different subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `pss` with `args`.
pub fn pss(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pss"))
        .args(args)
        .output()
        .expect("the pss binary runs")
}

/// Runs `pss`, checks that it succeeded, and returns its output.
pub fn succeed(args: &[&str]) -> Output {
    let out = pss(args);
    assert!(
        out.status.success(),
        "pss {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// [`succeed`]'s standard output.
pub fn stdout_of(args: &[&str]) -> String {
    String::from_utf8(succeed(args).stdout).expect("pss prints UTF-8")
}

/// [`succeed`]'s standard error (progress, defaults, notes).
pub fn stderr_of(args: &[&str]) -> String {
    String::from_utf8_lossy(&succeed(args).stderr).to_string()
}

/// The one line that a failed run printed: checks that it failed, with exactly one line on
/// standard error, starting `pss: error: `.
pub fn one_error_line(out: &Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    let err = String::from_utf8(out.stderr.clone()).unwrap();
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got: {err}");
    assert!(lines[0].starts_with("pss: error: "), "{err}");
    lines[0].to_string()
}

/// Runs `pss`, expecting a failure; its one error line ([`one_error_line`]).
pub fn fails_with_one_line(args: &[&str]) -> String {
    let out = pss(args);
    assert!(!out.status.success(), "pss {args:?}: expected a failure");
    one_error_line(&out)
}

/// A file of the bundled `data/` folder.
pub fn bundled(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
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
