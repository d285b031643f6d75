//! The `quadsim` command line: run, learn, compare and benchmark scenarios headless.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    restore_default_sigpipe();
    quiet_headless_vulkan();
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

/// Headless machines (CI runners, containers, SSH sessions) often have no `XDG_RUNTIME_DIR`. There
/// Mesa's Vulkan device-select layer, which the Vulkan loader runs for every instance, tries to
/// reach a Wayland compositor to pick the GPU that drives the display, and libwayland prints
/// "error: XDG_RUNTIME_DIR is invalid or not set in the environment." for every adapter request: a
/// false error in the output of `figures`, `screenshot`, `sweep` and `video`. Without that
/// variable no Wayland display can be reached, so the layer has nothing to choose by; it is turned
/// off with the switch its manifest declares (`NODEVICE_SELECT=1`), unless the user set that
/// variable. wgpu still picks the adapter itself.
fn quiet_headless_vulkan() {
    let runtime_dir = std::env::var_os("XDG_RUNTIME_DIR");
    let usable = runtime_dir.is_some_and(|d| std::path::Path::new(&d).is_absolute());
    if !usable && std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: `set_var` is unsound only while another thread reads the environment; this
        // runs first thing in `main`, before any other thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}
