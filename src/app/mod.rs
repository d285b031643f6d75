//! The interactive app: the simulation runs live inside the egui frame loop while the user tunes
//! the scenario, compares against a ghost run and inspects telemetry.
//!
//! - [`state`]: [`AppState`], everything the app is apart from the platform (simulation, ghost,
//!   draft scenario, run controls, view settings); no egui, no window, unit-tested headless.
//! - the panels, functions of the state (or the parts of it they use): [`controls`] (toolbar,
//!   timeline, keys, help), [`tuning`], [`ghost`] (the comparison menu), [`layout`] (3D view,
//!   plots, metrics, status bar), [`wind_view`] (the wind's plots and where the views get it);
//! - [`dock`]: the panels as dockable panes (egui_tiles): the arrangement, maximising one pane,
//!   the remembered layout;
//! - [`QuadsimApp`]: the `eframe::App` that puts the panels together around one state, with the
//!   little that depends on the platform: the rectangles a browser test clicks, the Files menu
//!   ([`files`] natively, [`files_web`] in the browser) and how 3D views reach the painter
//!   ([`crate::render::ScenePaint`], given by whoever opened the window: [`window`] natively,
//!   eframe's creation context elsewhere).
//!
//! The entry points are thin shells around it, as in eframe_template: [`native`] (`quadsim gui`,
//! `quadsim screenshot`) and `crate::web` (the browser page). The app core builds for
//! `wasm32-unknown-unknown` too: no threads, no `std::fs`, no `std::time::Instant` outside the
//! native modules.

pub mod controls;
pub mod dock;
#[cfg(not(target_arch = "wasm32"))]
pub mod files;
#[cfg(target_arch = "wasm32")]
pub mod files_web;
pub mod ghost;
pub mod icons;
pub mod layout;
#[cfg(not(target_arch = "wasm32"))]
pub mod native;
pub mod state;
pub mod sweep_view;
pub mod theme;
pub mod tuning;
#[cfg(not(target_arch = "wasm32"))]
pub mod video;
pub mod wind_view;
#[cfg(not(target_arch = "wasm32"))]
pub mod window;

use eframe::egui;

use crate::render::{SceneCallbackResources, ScenePaint, error_colormap};
use crate::scenario::Scenario;
use crate::web_state::{
    CssPoint, CssRect, PublishedControls, PublishedGhost, PublishedState, srgb8,
};

pub use dock::{Dock, Pane};
#[cfg(not(target_arch = "wasm32"))]
pub use files::NativeFiles as PlatformFiles;
#[cfg(target_arch = "wasm32")]
pub use files_web::WebFiles as PlatformFiles;
pub use layout::View;
pub use state::comparison::{GhostKind, GhostRun};
pub use state::plot_groups::{PlotGroup, PlotGroups};
pub use state::run_controls::{RunControls, TimeWindow};
pub use state::{
    AppState, Draft, FilePaths, Notice, PRESETS, UiState, ViewState, default_scenario,
};
pub use theme::Theme;

/// Screen rectangles (points) of the controls an external driver clicks (the web demo's tests).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlRects {
    /// Play/pause button.
    pub play_pause: Option<egui::Rect>,
    /// Observers on/off toggle.
    pub observers_toggle: Option<egui::Rect>,
    /// Reset button.
    pub reset: Option<egui::Rect>,
    /// Copy-link button.
    pub copy_link: Option<egui::Rect>,
    /// The 3D view.
    pub view_3d: Option<egui::Rect>,
    /// The Files menu button.
    pub files_menu: Option<egui::Rect>,
    /// Web: the Files menu's "Scenario TOML" download entry, while the menu is open.
    pub download_scenario: Option<egui::Rect>,
    /// Web: the Files menu's "Recording CSV" download entry, while the menu is open.
    pub download_csv: Option<egui::Rect>,
    /// Web: the Files menu's "Open recording CSV…" entry, while the menu is open.
    pub upload_recording: Option<egui::Rect>,
    /// Web: the Files menu's "Open sweep results…" entry, while the menu is open.
    pub upload_sweep: Option<egui::Rect>,
    /// The tuning panel's sections and choices on screen, by field path (`tuning::tuning_ui`).
    pub tuning: std::collections::BTreeMap<String, egui::Rect>,
    /// Where the 3D view draws each waypoint's marker (`None`: behind the camera).
    pub waypoint_markers: Vec<Option<egui::Pos2>>,
    /// The Faults menu (`"menu"`) and, while it is open, its buttons by label
    /// (`"Fail rotor 2"`, `"Set rotor"`, `"Push"`, ...).
    pub faults: std::collections::BTreeMap<String, egui::Rect>,
}

/// The 3D renderer the app draws its view with, as the window or eframe hands it over.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Renderer {
    /// How the 3D view reaches the painter of the interface.
    pub paint: ScenePaint,
    /// The wgpu backend in use (`"gl"`, `"webgpu"`, `"vulkan"`, ...), for the published state.
    pub backend: String,
}

/// The app: the platform-free [`AppState`] and what it takes to show it in an egui frame.
pub struct QuadsimApp {
    /// Everything apart from the platform.
    pub state: AppState,
    /// Control rectangles of the last frame.
    pub rects: ControlRects,
    /// The 3D renderer (`None`: no wgpu renderer, the 3D view shows a note).
    pub renderer: Option<Renderer>,
    /// The Files menu of the platform and its pending work (a screenshot, a browser upload).
    pub files: PlatformFiles,
    /// The panes and their arrangement.
    pub dock: Dock,
    /// The "Sweep results" window (opened from the Files menu).
    pub sweep: sweep_view::SweepView,
    /// Frames drawn since start.
    pub frame: u64,
    /// CSS pixels (web) or physical points per egui point: `ctx.zoom_factor()` of the last frame.
    zoom_factor: f32,
    /// Native: frames to run before exiting, and where to save a screenshot first.
    #[cfg(not(target_arch = "wasm32"))]
    pub auto_exit: Option<native::AutoExit>,
}

impl QuadsimApp {
    /// The app around `state`, without a renderer.
    pub fn with_state(state: AppState) -> Self {
        Self {
            state,
            rects: ControlRects::default(),
            renderer: None,
            files: PlatformFiles::default(),
            dock: Dock::default(),
            sweep: Default::default(),
            frame: 0,
            zoom_factor: 1.0,
            #[cfg(not(target_arch = "wasm32"))]
            auto_exit: None,
        }
    }

    /// The app on `scenario` (falls back to the default scenario if it cannot start).
    pub fn new(scenario: Scenario, ui_state: UiState) -> Self {
        Self::with_state(AppState::new(scenario, ui_state))
    }

    /// Draws the 3D view through `paint` (what the painter of the frame's context expects);
    /// `backend` names the wgpu backend.
    pub fn set_renderer(&mut self, paint: ScenePaint, backend: impl Into<String>) {
        self.renderer = Some(Renderer {
            paint,
            backend: backend.into(),
        });
    }

    /// The app inside eframe: installs the 3D view's GPU resources in egui_wgpu's renderer and
    /// restores the UI state; `scenario` (a command-line argument) overrides the remembered one.
    pub fn from_creation_context(
        cc: &eframe::CreationContext<'_>,
        scenario: Option<Scenario>,
    ) -> Self {
        let mut app = Self::from_storage(cc.storage, scenario);
        theme::apply(&cc.egui_ctx, app.state.view.settings.theme);
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            SceneCallbackResources::install_in_render_state(rs);
            app.set_renderer(
                ScenePaint::EGUI_WGPU,
                rs.adapter.get_info().backend.to_str(),
            );
        }
        app
    }

    /// The app with the UI state and layout remembered in `storage` (eframe's key and
    /// [`dock::LAYOUT_KEY`]), running `scenario`, or else the remembered scenario, or else the
    /// default one. No renderer yet. A remembered state that cannot be read (edited by hand,
    /// written by another version) gives the defaults and a notice saying so.
    pub fn from_storage(storage: Option<&dyn eframe::Storage>, scenario: Option<Scenario>) -> Self {
        let remembered = storage.and_then(|s| s.get_string(eframe::APP_KEY));
        let (ui_state, problem) = match remembered.as_deref().map(ron::from_str::<UiState>) {
            None => (UiState::default(), None),
            Some(Ok(ui_state)) => (ui_state, None),
            Some(Err(e)) => (UiState::default(), Some(e)),
        };
        let mut app = Self::with_state(AppState::restore(ui_state, scenario));
        app.dock = Dock::from_storage(storage);
        if let Some(e) = problem {
            app.state.set_error(format!(
                "the remembered settings could not be read ({e}); started with the defaults"
            ));
        }
        app
    }

    /// Remembers the UI state and the layout in `storage`.
    pub fn save_to(&self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.state.settings_to_save());
        self.dock.save(storage);
    }

    /// The state the web demo publishes on `window.__quadsim` each frame (rectangles in CSS
    /// pixels; see [`crate::web_state`] for the contract).
    pub fn published_state(&self) -> PublishedState {
        let s = &self.state;
        let rect = |r: Option<egui::Rect>| r.map(|r| CssRect::from_egui(r, self.zoom_factor));
        let error = s
            .sim
            .failure()
            .map(|e| e.to_string())
            .or_else(|| s.start_error.clone())
            .or_else(|| {
                s.notice
                    .as_ref()
                    .filter(|n| n.error)
                    .map(|n| n.text.clone())
            });
        let mut published = PublishedState {
            frame: self.frame,
            t: s.sim.time(),
            running: s.controls.playing,
            observers_enabled: s
                .scenario
                .controller
                .clone()
                .observers_mut()
                .is_some_and(|o| o.enabled),
            ghost: s.ghost.is_some(),
            ghost_run: s.ghost.as_ref().map(|g| PublishedGhost {
                kind: g.kind.label(),
                t: g.sim.time(),
                position_err_norm: g.sim.latest().position_error_norm(),
                error: g.sim.failure().map(|e| e.to_string()),
            }),
            learning_phase: s.learning_phase().to_string(),
            error,
            scenario_name: s.scenario.name.clone(),
            link: s.share_link().unwrap_or_default(),
            backend: self
                .renderer
                .as_ref()
                .map(|r| r.backend.clone())
                .unwrap_or_default(),
            // The reference path, and the flown path at its smallest error (most of a good run).
            path_colors: vec![
                srgb8(
                    s.view
                        .settings
                        .theme
                        .scene_style(Default::default())
                        .reference_color,
                ),
                srgb8(error_colormap(0.0)),
            ],
            invalid_fields: s.draft.errors.clone(),
            pending_reset: s.draft.pending_reset.clone(),
            controls: PublishedControls {
                play_pause: rect(self.rects.play_pause),
                observers_toggle: rect(self.rects.observers_toggle),
                reset: rect(self.rects.reset),
                copy_link: rect(self.rects.copy_link),
                view_3d: rect(self.rects.view_3d),
                files_menu: rect(self.rects.files_menu),
                download_scenario: rect(self.rects.download_scenario),
                download_csv: rect(self.rects.download_csv),
                upload_recording: rect(self.rects.upload_recording),
                upload_sweep: rect(self.rects.upload_sweep),
                fly_sample: rect(self.sweep.fly_button),
                tuning: self
                    .rects
                    .tuning
                    .iter()
                    .filter_map(|(k, r)| Some((k.clone(), rect(Some(*r))?)))
                    .collect(),
                faults: self
                    .rects
                    .faults
                    .iter()
                    .filter_map(|(k, r)| Some((k.clone(), rect(Some(*r))?)))
                    .collect(),
                waypoint_markers: self
                    .rects
                    .waypoint_markers
                    .iter()
                    .map(|p| p.map(|p| CssPoint::from_egui(p, self.zoom_factor)))
                    .collect(),
            },
            sweep: self.sweep.published(),
            layout: {
                let by_title = |list: &[(Pane, egui::Rect)]| {
                    list.iter()
                        .filter_map(|(p, r)| Some((p.title().to_string(), rect(Some(*r))?)))
                        .collect()
                };
                crate::web_state::PublishedLayout {
                    maximized: self.dock.maximized().map(|p| p.title().to_string()),
                    panes: by_title(self.dock.shown_panes()),
                    maximize_buttons: by_title(self.dock.maximize_buttons()),
                }
            },
            loaded_recording_samples: s.loaded_recording.as_ref().map_or(0, |(_, r)| r.len()),
            ..Default::default()
        };
        published.set_metrics(&s.sim.metrics(), s.sim.latest().position_error_norm());
        published
    }

    /// [`Self::published_state`] as JSON text.
    pub fn state_json(&self) -> String {
        self.published_state().to_json()
    }

    /// Runs one frame of simulation (within the wall-time budget) and draws the whole app.
    pub fn frame_ui(&mut self, ui: &mut egui::Ui) {
        self.frame += 1;
        self.zoom_factor = ui.ctx().zoom_factor();
        self.rects.download_scenario = None;
        self.rects.download_csv = None;
        self.rects.upload_recording = None;
        self.rects.upload_sweep = None;
        self.files.poll(&mut self.state);
        theme::apply(ui.ctx(), self.state.view.settings.theme);
        controls::keyboard(ui.ctx(), &mut self.state);
        let frame_dt = ui.ctx().input(|i| i.unstable_dt as f64);
        self.state.advance(frame_dt);
        self.state.apply_draft();
        self.layout_ui(ui);
        let opened = self.files.take_opened_sweep();
        self.sweep.ui(ui.ctx(), &mut self.state, opened);
        if self.state.controls.playing || self.state.controls.run_target.is_some() {
            ui.ctx().request_repaint();
        }
    }

    /// The whole app layout (no stepping: [`QuadsimApp::frame_ui`] steps and then calls this).
    pub fn layout_ui(&mut self, ui: &mut egui::Ui) {
        let Self {
            state,
            rects,
            renderer,
            files,
            dock,
            ..
        } = self;
        egui::Panel::top("toolbar").show(ui, |ui| {
            ui.add_space(2.0);
            controls::run_controls_ui(ui, state, rects, files);
            controls::presets_ui(ui, state);
        });
        egui::Panel::bottom("status").show(ui, |ui| layout::status_bar_ui(ui, state));
        egui::Panel::bottom("timeline").show(ui, |ui| {
            let now = state.sim.time();
            controls::timeline_ui(ui, &mut state.controls, now)
        });
        let paint = renderer.as_ref().map(|r| r.paint);
        egui::CentralPanel::default()
            .frame(egui::Frame::central_panel(ui.style()).inner_margin(2))
            .show(ui, |ui| dock.ui(ui, state, rects, paint));
        let ctx = ui.ctx().clone();
        controls::help_ui(&ctx, &mut state.view.show_help);
        controls::discard_prompt_ui(&ctx, state);
    }

    /// One panel alone, filling `ui` (for `quadsim screenshot --view`).
    pub fn view_ui(&mut self, ui: &mut egui::Ui, view: View) {
        theme::apply(ui.ctx(), self.state.view.settings.theme);
        let size = ui.available_size();
        match view {
            View::All => self.layout_ui(ui),
            View::Scene => {
                let paint = self.renderer.as_ref().map(|r| r.paint);
                let (rect, markers) = layout::scene_panel_ui(ui, &mut self.state, size, paint);
                self.rects.view_3d = Some(rect);
                self.rects.waypoint_markers = markers;
            }
            _ => {
                let rows = layout::view_rows(view, &self.state);
                layout::plot_rows_ui(ui, &self.state, &rows, size.y);
            }
        }
    }
}

/// The panels' background colour of `visuals` (the default one of their theme when the panels
/// are transparent): the clear colour of quadsim's own X11 window.
#[cfg(target_os = "linux")]
pub(crate) fn panel_background(visuals: &egui::Visuals) -> egui::Color32 {
    if visuals.panel_fill == egui::Color32::TRANSPARENT {
        let theme = if visuals.dark_mode {
            Theme::Dark
        } else {
            Theme::Light
        };
        theme.visuals().panel_fill
    } else {
        visuals.panel_fill
    }
}

impl eframe::App for QuadsimApp {
    /// The panels' colour of the app's theme: `visuals` are those of the window's context, which
    /// is not the app's own when the app runs in an inner context (`window::nested`).
    fn clear_color(&self, _visuals: &egui::Visuals) -> [f32; 4] {
        self.state
            .view
            .settings
            .theme
            .visuals()
            .panel_fill
            .to_normalized_gamma_f32()
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        #[cfg(not(target_arch = "wasm32"))]
        let started = web_time::Instant::now();
        self.frame_ui(ui);
        #[cfg(not(target_arch = "wasm32"))]
        self.auto_exit_tick(ui.ctx(), started.elapsed().as_secs_f64());
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.save_to(storage);
    }
}
