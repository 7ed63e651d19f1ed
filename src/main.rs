//! The `gputess` command line: thin argument handling over the library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Args::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gputess: error: {e}");
            ExitCode::FAILURE
        }
    }
}
