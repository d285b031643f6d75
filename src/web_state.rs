//! The state the app publishes for browser tests, as `window.__quadsim`, once per frame.
//!
//! egui draws everything into one canvas, so a browser test has no DOM to query: it reads this
//! object instead, and clicks at the screen rectangles of the controls it names. The types compile
//! on every target so the app fills them the same way natively and on the web; the page's shell
//! (`crate::web`) sets `window.__quadsim` from [`PublishedState::to_json`]. Plain data: this
//! module uses neither the app nor the page.
//!
//! The contract (JSON, read by `tests/web/web.test.mjs`; `QuadsimApp::published_state` fills it,
//! `QuadsimApp::state_json` is its JSON text):
//!
//! ```text
//! window.__quadsim = {
//!   frame: 123,                       // frames drawn since start
//!   t: 4.25,                          // simulated time, s
//!   running: true,                    // false while paused or after the run ended
//!   observers_enabled: true,          // the disturbance observers (and robust inputs) on
//!   ghost: false,                     // whether the comparison run is on
//!   ghost_run: null | { kind, t, position_err_norm, error },
//!   learning_phase: "tracking (weights frozen)",
//!   metrics: { position_err_norm: 0.02,   // current |P - P_d|, m (a number)
//!              ...every field of quadsim::sim::Metrics, named and shaped as in the JSON that
//!              `quadsim run --metrics out.json` writes (position_rms_steady: [x, y, z], ...) },
//!   error: null,                      // or the message shown for a bad link / failed load
//!   scenario_name: "paper-tracking",
//!   link: "http://host/?s=v1.…",      // what "Copy link" copies
//!   backend: "gl" | "webgpu" | "",    // the wgpu backend in use ("vulkan" etc. natively)
//!   path_colors: [[115,184,255], ...],// sRGB colours the 3D view draws the paths in
//!   invalid_fields: { "field.path": "why" },  // refused edits of the tuning panel
//!   pending_reset: ["field", ...],    // edits that take effect on the next reset
//!   controls: {                       // CSS pixels relative to the canvas' top-left corner
//!     play_pause: {x, y, w, h}, observers_toggle: {...}, reset: {...}, copy_link: {...},
//!     view_3d: {...},                 // the 3D view's rectangle
//!     files_menu: {...}, download_scenario: {...} | null,  // the latter while Files is open
//!     download_csv, upload_recording, upload_sweep: {...} | null,  // while Files is open
//!     fly_sample: {...} | null,       // the sweep window's "Fly this sample"
//!     tuning: { "vehicle": {...}, "vehicle.preset": {...},   // the tuning panel's section
//!               "vehicle.preset=hummingbird": {...}, ... },  // headers and choices on screen,
//!                                     // and the options of an open choice
//!     waypoint_markers: [{x, y} | null, ...],  // the 3D view's waypoint markers
//!     faults: { "menu": {...}, "Fail rotor 2": {...}, "Set rotor": {...}, ... },  // the
//!                                     // Faults menu, and its buttons while it is open
//!   },
//!   loaded_recording_samples: 0,      // rows of an opened recording CSV
//!   sweep: null | { name, rows, total, failed, selected, error },  // the sweep results window
//!   layout: { maximized: null | "Weights",  // the docked panes, by title: the maximised one,
//!             panes: { "3D view": {x, y, w, h}, ... },       // each shown one's rectangle
//!             maximize_buttons: { "Weights": {...}, ... } }, // and its maximise/restore button
//! }
//! ```

use std::collections::BTreeMap;

use serde::Serialize;

/// A gamma-space RGBA colour (floats in 0..=1, as the 3D view's colour constants are written) as
/// 8-bit sRGB.
pub fn srgb8(color: [f32; 4]) -> [u8; 3] {
    let c = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [c(color[0]), c(color[1]), c(color[2])]
}

/// A control's screen rectangle in CSS pixels, relative to the canvas' top-left corner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CssRect {
    pub x: f32,
    pub y: f32,
    pub w: f32,
    pub h: f32,
}

#[cfg(feature = "gui")]
impl CssRect {
    /// Converts a rectangle in egui points to CSS pixels (`zoom_factor` is `ctx.zoom_factor()`:
    /// one egui point is `zoom_factor` CSS pixels on the web).
    pub fn from_egui(rect: eframe::egui::Rect, zoom_factor: f32) -> Self {
        Self {
            x: rect.min.x * zoom_factor,
            y: rect.min.y * zoom_factor,
            w: rect.width() * zoom_factor,
            h: rect.height() * zoom_factor,
        }
    }
}

/// A point on the screen in CSS pixels, relative to the canvas' top-left corner.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CssPoint {
    pub x: f32,
    pub y: f32,
}

#[cfg(feature = "gui")]
impl CssPoint {
    /// Converts a point in egui points to CSS pixels (as [`CssRect::from_egui`]).
    pub fn from_egui(p: eframe::egui::Pos2, zoom_factor: f32) -> Self {
        Self {
            x: p.x * zoom_factor,
            y: p.y * zoom_factor,
        }
    }
}

/// The screen rectangles of the controls a browser test clicks. `None` while not on screen.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PublishedControls {
    pub play_pause: Option<CssRect>,
    pub observers_toggle: Option<CssRect>,
    pub reset: Option<CssRect>,
    pub copy_link: Option<CssRect>,
    pub view_3d: Option<CssRect>,
    pub files_menu: Option<CssRect>,
    /// The Files menu's "Scenario TOML" download (web), while the menu is open.
    pub download_scenario: Option<CssRect>,
    /// The Files menu's "Recording CSV" download (web), while the menu is open.
    pub download_csv: Option<CssRect>,
    /// The Files menu's "Open recording CSV…" upload (web), while the menu is open.
    pub upload_recording: Option<CssRect>,
    /// The Files menu's "Open sweep results…" upload (web), while the menu is open.
    pub upload_sweep: Option<CssRect>,
    /// The sweep results window's "Fly this sample" button, while the window shows results.
    pub fly_sample: Option<CssRect>,
    /// The tuning panel's section headers and choice boxes on screen, by field path
    /// (`"vehicle"`, `"vehicle.preset"`), and each option of an open choice box
    /// (`"vehicle.preset=crazyflie-2.1"`).
    pub tuning: BTreeMap<String, CssRect>,
    /// Where the 3D view draws each waypoint's marker (`null`: behind the camera).
    pub waypoint_markers: Vec<Option<CssPoint>>,
    /// The Faults menu (`"menu"`) and, while it is open, its buttons by label.
    pub faults: BTreeMap<String, CssRect>,
}

/// The docked panes.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PublishedLayout {
    /// The maximised pane's title, if one is.
    pub maximized: Option<String>,
    /// Each shown pane's rectangle, by title.
    pub panes: BTreeMap<String, CssRect>,
    /// Each shown pane's maximise (or, maximised, restore) button, by the pane's title.
    pub maximize_buttons: BTreeMap<String, CssRect>,
}

/// The sweep results window, while open.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PublishedSweep {
    /// The sweep's name (from its `sweep.json`), or "" before any results were opened.
    pub name: String,
    /// Rows read from `results.csv`.
    pub rows: usize,
    /// Samples the sweep has in all.
    pub total: u64,
    /// Rows that record a failed sample.
    pub failed: u64,
    /// The sample "Fly this sample" loads.
    pub selected: Option<u64>,
    /// Why the files could not be opened or the sample not flown.
    pub error: Option<String>,
}

/// The comparison ("ghost") run, when on.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PublishedGhost {
    /// What it changes (`GhostKind::label`).
    pub kind: String,
    pub t: f64,
    pub position_err_norm: f64,
    pub error: Option<String>,
}

/// Everything `window.__quadsim` holds; see the module documentation for the JSON shape.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PublishedState {
    pub frame: u64,
    pub t: f64,
    pub running: bool,
    pub observers_enabled: bool,
    pub ghost: bool,
    pub ghost_run: Option<PublishedGhost>,
    pub learning_phase: String,
    /// Run metrics by name (see [`Self::set_metrics`]); serde_json writes each `f64` in its
    /// shortest exact form, so the page reads the very same bits (NaN and infinities: `null`).
    pub metrics: serde_json::Map<String, serde_json::Value>,
    pub error: Option<String>,
    pub scenario_name: String,
    pub link: String,
    pub backend: String,
    /// sRGB colours the 3D view draws the paths in (the screenshot test looks for them).
    pub path_colors: Vec<[u8; 3]>,
    /// Refused tuning-panel edits, by field path.
    pub invalid_fields: BTreeMap<String, String>,
    /// Edits that take effect on the next reset.
    pub pending_reset: Vec<String>,
    pub controls: PublishedControls,
    /// Samples of the recording opened from a CSV file (shown as the comparison), 0 if none.
    pub loaded_recording_samples: usize,
    /// The sweep results window, while open.
    pub sweep: Option<PublishedSweep>,
    /// The docked panes.
    pub layout: PublishedLayout,
}

impl PublishedState {
    /// Sets [`Self::metrics`] to the fields of `metrics` (a `quadsim::sim::Metrics`, say) plus
    /// `position_err_norm`, the current position error norm.
    pub fn set_metrics<M: Serialize>(&mut self, metrics: &M, position_err_norm: f64) {
        self.metrics = match serde_json::to_value(metrics) {
            Ok(serde_json::Value::Object(map)) => map,
            Ok(other) => serde_json::Map::from_iter([("value".to_owned(), other)]),
            Err(e) => serde_json::Map::from_iter([("error".to_owned(), e.to_string().into())]),
        };
        self.metrics
            .insert("position_err_norm".into(), position_err_norm.into());
    }

    /// The JSON text of the state.
    pub fn to_json(&self) -> String {
        // Serialising these plain types cannot fail (string keys, no custom Serialize impls).
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\":{:?}}}", e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_has_the_contract_shape() {
        #[derive(Serialize)]
        struct M {
            position_rms_steady: [f64; 3],
            yaw_rms: f64,
        }
        let mut state = PublishedState {
            t: 1.5,
            running: true,
            ..Default::default()
        };
        let m = M {
            position_rms_steady: [0.1 + 0.2, 1e-300, 3.0],
            yaw_rms: f64::NAN,
        };
        state.set_metrics(&m, 0.25);
        state.controls.play_pause = Some(CssRect {
            x: 1.0,
            y: 2.0,
            w: 3.0,
            h: 4.0,
        });
        let value: serde_json::Value = serde_json::from_str(&state.to_json()).unwrap();
        assert_eq!(value["t"], 1.5);
        assert_eq!(value["running"], true);
        assert_eq!(value["error"], serde_json::Value::Null);
        let rms = &value["metrics"]["position_rms_steady"];
        assert_eq!(rms[0].as_f64(), Some(0.1 + 0.2));
        assert_eq!(rms[1].as_f64(), Some(1e-300));
        assert_eq!(value["metrics"]["yaw_rms"], serde_json::Value::Null);
        assert_eq!(value["metrics"]["position_err_norm"], 0.25);
        assert_eq!(value["controls"]["play_pause"]["h"], 4.0);
        assert_eq!(value["controls"]["reset"], serde_json::Value::Null);
    }
}
