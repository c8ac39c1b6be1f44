//! The `pss` command-line tool: a thin layer over the pss crates.
//!
//! Every command prints one line on failure and exits non-zero; see `pss --help`.
//!
//! Signals: SIGINT, SIGTERM and SIGHUP end the program with 128 + the signal's number
//! (130, 143, 129) after removing the temporary file of any write in progress, so that an
//! interrupted run leaves the old output as it was and nothing beside it. A closed stdout
//! (`pss distance A B --json | head -c 10`) ends the program quietly by SIGPIPE, as other
//! Unix tools end, instead of a panic.

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// Restores SIGPIPE's default action, which Rust's runtime sets to "ignore" (so that a
/// write to a closed pipe fails with an error that `println!` turns into a panic).
#[cfg(unix)]
fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to SIG_DFL at start-up, before any other
    // thread exists, has no memory-safety requirement.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Starts a thread that, on SIGINT, SIGTERM or SIGHUP, removes the temporary files of the
/// writes in progress and exits with 128 + the signal. Without it, the signal's default
/// action would kill the process before the temporary file's destructor runs.
#[cfg(unix)]
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        // Without the handler, an interrupted write may leave its temporary file: still
        // no harm to the output itself.
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            pss::io::exit_removing_temporaries(128 + signal);
        }
    });
}

fn main() -> ExitCode {
    #[cfg(unix)]
    {
        default_sigpipe();
        clean_up_on_signals();
    }
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pss: error: {e}");
            ExitCode::FAILURE
        }
    }
}
