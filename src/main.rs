//! The `quadsim` command line: run, learn, compare and benchmark scenarios headless.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::dispatch(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("quadsim: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}
