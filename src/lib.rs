//! quadsim: a simulator of the robust approximate-optimal trajectory-tracking controller for quadrotors
//! (adaptive-dynamic-programming critics with disturbance observers, Aerospace 2024).
//!
//! Data flows one way (see `ARCHITECTURE.md`):
//! scenario -> simulation (model, reference, disturbance, control) -> telemetry -> views.

pub mod atomic_file;
pub mod control;
pub mod disturbance;
pub mod error;
pub mod events;
pub mod export;
pub mod input_file;
pub mod math;
pub mod mismatch;
pub mod model;
pub mod reference;
pub mod registry;
pub mod scenario;
pub mod sensors;
pub mod settings;
pub mod share;
pub mod sim;
// In the browser too: the app's sweep window reads uploaded results folders.
pub mod sweep;
pub mod telemetry;
pub mod web_state;
pub mod wind;

#[cfg(feature = "gui")]
pub mod app;
#[cfg(feature = "gui")]
pub mod figures;
#[cfg(feature = "gui")]
pub mod plots;
#[cfg(feature = "gui")]
pub mod render;

/// The browser entry point (`scripts/build-web.sh` builds it).
#[cfg(all(target_arch = "wasm32", feature = "gui"))]
pub mod web;
/// The browser's downloads and file picker (the app's platform layer in a page).
#[cfg(all(target_arch = "wasm32", feature = "gui"))]
pub mod web_files;
