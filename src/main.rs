//! The `quadsim` command line: run, learn, compare and benchmark scenarios headless.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    restore_default_sigpipe();
    let args = cli::Cli::parse();
    match cli::dispatch(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("quadsim: {}", e.message);
            ExitCode::from(e.code)
        }
    }
}

/// Output into a closed pipe (`quadsim bench | head -3`) ends the process quietly, as it does for
/// other command-line tools, rather than with a panic in `println!`: Rust's runtime ignores
/// SIGPIPE, so the write fails instead; this restores the default action.
#[cfg(target_os = "linux")]
fn restore_default_sigpipe() {
    // SAFETY: setting a signal's disposition to SIG_DFL touches no Rust state; it runs first
    // thing in `main`, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(target_os = "linux"))]
fn restore_default_sigpipe() {}
