//! Progress bars on stderr, shown only for work that lasts longer than about a second.

use std::path::Path;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use pss_core::Real;
use pss_io::{IoError, Loaded};

/// How long work runs before its bar appears.
const SHOW_AFTER: Duration = Duration::from_secs(1);

/// Reads a file with a byte-count progress bar that appears only if the read is slow.
pub fn read<S: Real>(path: &Path, quiet: bool) -> Result<Loaded<S>, IoError> {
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
