//! Progress bars on stderr, shown only for work that lasts longer than about a second.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pss_core::Real;
use pss_io::{IoError, Loaded};

/// How long work runs before its bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(1);

static STRICT: AtomicBool = AtomicBool::new(false);

/// Refuses (`--strict`) the inputs that [`read`] would otherwise only warn about.
pub fn set_strict(strict: bool) {
    STRICT.store(strict, Ordering::Relaxed);
}

/// Warns on stderr (even under `--quiet`) about what the reader found wrong but could read
/// past: data after what the header declared (a header that lies about its counts), points
/// dropped for NaN or infinite values (the output's points then no longer match the input's
/// by index). Under `--strict` these are errors.
fn check<S: Real>(path: &Path, loaded: Loaded<S>) -> Result<Loaded<S>, IoError> {
    let mut problems = Vec::new();
    if let Some(surplus) = &loaded.info.surplus {
        problems.push(format!(
            "{surplus}, not read (does the header declare too few elements?)"
        ));
    }
    let dropped = loaded.info.dropped_non_finite;
    if dropped > 0 {
        problems.push(format!(
            "{dropped} points with a NaN or infinite value were dropped, so the points after them are renumbered"
        ));
    }
    if problems.is_empty() {
        return Ok(loaded);
    }
    if STRICT.load(Ordering::Relaxed) {
        return Err(IoError::InvalidModel {
            path: Some(path.to_path_buf()),
            message: format!("{} (refused under --strict)", problems.join("; ")),
        });
    }
    for p in problems {
        eprintln!("pss: warning: {}: {p}", path.display());
    }
    Ok(loaded)
}

/// [`check`]'s rule for a streamed read that dropped `dropped` points for a NaN or
/// infinite value: a warning, or under `--strict` an error.
pub fn warn_dropped(path: &Path, dropped: usize) -> Result<(), String> {
    let problem = format!(
        "{dropped} points with a NaN or infinite value were dropped, so the points after them are renumbered"
    );
    if STRICT.load(Ordering::Relaxed) {
        return Err(format!(
            "{}: {problem} (refused under --strict)",
            path.display()
        ));
    }
    eprintln!("pss: warning: {}: {problem}", path.display());
    Ok(())
}

/// Reads a file with a byte-count progress bar that appears only if the read is slow, and
/// [`check`]s what was read.
pub fn read<S: Real>(path: &Path, quiet: bool) -> Result<Loaded<S>, IoError> {
    read_quietly(path, quiet).and_then(|l| check(path, l))
}

fn read_quietly<S: Real>(path: &Path, quiet: bool) -> Result<Loaded<S>, IoError> {
    if quiet {
        return pss_io::read(path);
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {bytes}/{total_bytes} ({bytes_per_sec})")
            .expect("the template is a constant")
            .progress_chars("=> "),
    );
    bar.set_message(format!("reading {}", path.display()));
    let start = Instant::now();
    let mut shown = false;
    let result = pss_io::read_with_progress(path, &mut |done, total| {
        bar.set_length(total);
        bar.set_position(done);
        if !shown && start.elapsed() > SHOW_AFTER {
            bar.set_draw_target(ProgressDrawTarget::stderr());
            shown = true;
        }
    });
    bar.finish_and_clear();
    result
}
