//! The `pss` command-line tool: a thin layer over the pss crates.
//!
//! Every command prints one line on failure and exits non-zero; see `pss --help`.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pss: error: {e}");
            ExitCode::FAILURE
        }
    }
}
