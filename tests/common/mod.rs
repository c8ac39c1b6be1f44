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

#[path = "../support/skip.rs"]
mod skip;
/// The loud skip of a test whose shared data is absent (`tests/support/skip.rs`).
#[allow(unused_imports)] // not every test file skips
pub use skip::skip_absent;
