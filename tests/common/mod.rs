//! What the graphical tests share: finding a graphics adapter, or saying why a test is skipped.
//!
//! On a machine without a graphics driver (`WGPU_BACKEND=dx12` simulates one on Linux) a graphical
//! test prints one line saying it is skipped and what to install, and passes, so that `cargo test`
//! passes on a fresh machine. CI installs the software Vulkan driver (lavapipe) and sets
//! `QUADSIM_REQUIRE_GPU=1`: there a missing adapter fails the test instead, so every graphical
//! test really runs.

use std::io::Write as _;

use quadsim::render::{GpuContext, RenderError};

/// The variable that turns a missing adapter into a test failure.
pub const REQUIRE_GPU_ENV: &str = "QUADSIM_REQUIRE_GPU";

/// A graphics context for a graphical test, or `None` when the machine has no adapter and
/// [`REQUIRE_GPU_ENV`] is not `1`: the caller then returns at once (the test is skipped, and this
/// has said so). Any other failure to set up the adapter fails the test.
pub fn gpu_or_skip() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(gpu) => Some(gpu),
        Err(e @ RenderError::NoAdapter { .. }) => {
            if std::env::var(REQUIRE_GPU_ENV).is_ok_and(|v| v.trim() == "1") {
                panic!("{REQUIRE_GPU_ENV}=1 and no graphics adapter was found: {e}");
            }
            let test = std::thread::current()
                .name()
                .unwrap_or("a graphical test")
                .to_owned();
            let line = format!(
                "{test}: skipped: no graphics adapter (install mesa-vulkan-drivers for lavapipe; \
                 {REQUIRE_GPU_ENV}=1 makes this a failure)\n"
            );
            // Straight to the process's stderr, in one write: the test harness captures
            // `eprintln!` of passing tests, and this line is meant to be seen in `cargo test`'s
            // output, whole, between the harness's own lines.
            let _ = std::io::stderr().write_all(line.as_bytes());
            None
        }
        Err(e) => panic!("the graphics adapter could not be set up: {e}"),
    }
}
