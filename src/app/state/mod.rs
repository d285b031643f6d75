//! The app's state apart from any platform: the running simulation and its comparison, the draft
//! scenario the tuning panel edits, the run controls and the view settings. No egui, no eframe, no
//! window: everything here runs (and is unit-tested) without a screen, natively and in wasm. The
//! panels (`controls.rs`, `tuning.rs`, `ghost.rs`, `layout.rs`) draw it and call its methods; the
//! shells (`QuadsimApp` in `mod.rs`, the window in `window/`, the page in `crate::web`) feed it.
//!
//! Data flow: [`Draft::scenario`] (what the tuning panel edits) -> validated ->
//! [`AppState::apply_draft`] -> the running [`Simulation`] (and the ghost's) via `apply_live` ->
//! telemetry -> views. Views read telemetry only.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

pub mod comparison;
pub mod plot_groups;
pub mod run_controls;

use super::theme::Theme;
use crate::render::{OrbitCamera, SceneFrame};

/// The colour of the waypoint markers in the 3D view (gamma-space RGBA): amber.
pub const WAYPOINT_COLOR: [f32; 4] = [0.98, 0.72, 0.15, 1.0];
use crate::scenario::{DEFAULT_SCENARIO, Scenario, ScenarioError};
use crate::sim::{SimError, Simulation};
use crate::telemetry::Recording;
use comparison::{GhostKind, GhostRun};
use plot_groups::PlotGroups;
use run_controls::{MAX_FRAME_DT, MAX_SPEED_BUDGET_S, RunControls, STEP_BUDGET_S, TimeWindow};

/// The presets offered one click away (built-in scenario name, button text).
pub const PRESETS: [(&str, &str); 4] = [
    ("paper-learning", "Paper: learning"),
    ("paper-tracking", "Paper: tracking"),
    ("paper-no-observers", "No observers"),
    ("strong-disturbance", "Strong disturbance"),
];

/// UI state remembered between sessions (eframe storage; local storage on the web).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct UiState {
    /// The scenario being tuned, as TOML.
    pub scenario_toml: Option<String>,
    /// The scenario as last opened or saved, as TOML, when the one being tuned differs from it
    /// (its edits are unsaved).
    pub saved_scenario_toml: Option<String>,
    /// Simulated seconds per wall second.
    pub speed: f64,
    /// Step as fast as the frame budget allows.
    pub max_speed: bool,
    /// Plot time window.
    pub window: TimeWindow,
    /// Keep the camera on the vehicle.
    pub follow_vehicle: bool,
    /// Which plot groups are shown.
    pub plots: PlotGroups,
    /// Whether the tuning panel is open.
    pub tuning_open: bool,
    /// Whether the comparison run is on.
    pub ghost_on: bool,
    /// Its difference.
    pub ghost_kind: GhostKind,
    /// File paths of the Files menu.
    pub paths: FilePaths,
    /// Dark or light.
    pub theme: Theme,
    /// The Files menu's video: its simulated length, s.
    pub video_duration: f64,
}

impl Default for UiState {
    fn default() -> Self {
        Self {
            scenario_toml: None,
            saved_scenario_toml: None,
            speed: 1.0,
            max_speed: false,
            window: TimeWindow::Sliding(10.0),
            follow_vehicle: false,
            plots: PlotGroups::default(),
            tuning_open: true,
            ghost_on: false,
            ghost_kind: GhostKind::default(),
            paths: FilePaths::default(),
            theme: Theme::default(),
            video_duration: 10.0,
        }
    }
}

/// Paths typed into the Files menu (native only; on the web the Files menu downloads and uploads
/// through the browser instead).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default)]
pub struct FilePaths {
    /// Scenario TOML to open or save.
    pub scenario: String,
    /// Recording CSV.
    pub csv: String,
    /// Metrics JSON.
    pub metrics: String,
    /// Screenshot PNG (the default of `quadsim screenshot --out`).
    pub screenshot: String,
    /// Critic weights JSON (load/save).
    pub weights: String,
    /// Video (MP4 through ffmpeg, or animated PNG).
    pub video: String,
}

impl Default for FilePaths {
    fn default() -> Self {
        Self {
            scenario: "scenario.toml".into(),
            csv: "recording.csv".into(),
            metrics: "metrics.json".into(),
            screenshot: "app.png".into(),
            weights: "learned-weights.json".into(),
            video: "flight.mp4".into(),
        }
    }
}

/// A note shown in the status bar.
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    /// The text.
    pub text: String,
    /// Whether it reports a failure.
    pub error: bool,
}

/// The scenario the tuning panel edits, and what validating and applying it said.
#[derive(Clone, Debug)]
pub struct Draft {
    /// The edited scenario; applied to the runs when valid.
    pub scenario: Scenario,
    /// Validation messages, by field path.
    pub errors: BTreeMap<String, String>,
    /// Fields changed since the last reset that only take effect after one.
    pub pending_reset: Vec<String>,
    /// Every section of the tuning panel open.
    pub expand_all: bool,
}

impl Draft {
    fn of(scenario: &Scenario) -> Self {
        Self {
            scenario: scenario.clone(),
            errors: BTreeMap::new(),
            pending_reset: Vec::new(),
            expand_all: false,
        }
    }
}

/// How the views look: the remembered settings and the camera.
#[derive(Clone, Debug)]
pub struct ViewState {
    /// What is remembered between sessions.
    pub settings: UiState,
    /// The 3D camera.
    pub camera: OrbitCamera,
    /// Whether the camera should frame the path on the next frame.
    pub fit_pending: bool,
    /// Whether the keyboard help overlay is shown.
    pub show_help: bool,
    /// Text of the "jump to time" field.
    pub jump_text: String,
    /// Whether the panes should go back to the default layout on the next frame (the Settings
    /// menu's "Reset layout"; the layout itself is the dock's, `super::dock`).
    pub layout_reset_pending: bool,
    /// The waypoint (0-based) being dragged in the 3D view.
    pub dragging_waypoint: Option<usize>,
    /// The Faults menu's fields.
    pub faults: FaultInputs,
}

/// A fault injected from the app's Faults menu: an event at the current time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fault {
    /// Rotor `rotor` (1 to 4) at `efficiency` (0: failed).
    Rotor {
        /// Which rotor.
        rotor: u64,
        /// Its thrust and torque fraction.
        efficiency: f64,
    },
    /// A world-frame force for `duration` seconds.
    Push {
        /// Force, N.
        force: [f64; 3],
        /// How long, s.
        duration: f64,
    },
    /// A payload of `mass` at `offset` (body frame); mass 0 drops it.
    Payload {
        /// Its mass, kg.
        mass: f64,
        /// Where it sits, m.
        offset: [f64; 3],
    },
    /// An actuation delay from now, s (rounded to whole steps).
    Delay {
        /// The delay, s.
        actuation: f64,
    },
}

impl Fault {
    /// Its event at time `at` on steps of `dt`.
    pub fn event(&self, at: f64, dt: f64) -> crate::events::Event {
        use crate::events::Event;
        match *self {
            Fault::Rotor { rotor, efficiency } => Event::Rotor {
                at,
                rotor,
                efficiency,
            },
            Fault::Push { force, duration } => Event::Push {
                at,
                duration,
                force,
                torque: [0.0; 3],
            },
            Fault::Payload { mass, offset } => Event::Payload { at, mass, offset },
            Fault::Delay { actuation } => Event::Delay {
                at,
                actuation: (actuation / dt).round().max(0.0) * dt,
                sensing: 0.0,
            },
        }
    }

    /// In words, for the status bar.
    pub fn describe(&self) -> String {
        match *self {
            Fault::Rotor {
                rotor,
                efficiency: 0.0,
            } => format!("rotor {rotor} failed"),
            Fault::Rotor { rotor, efficiency } => {
                format!("rotor {rotor} at {:.0} %", 100.0 * efficiency)
            }
            Fault::Push { force, duration } => format!(
                "push of [{:.1}, {:.1}, {:.1}] N for {duration} s",
                force[0], force[1], force[2]
            ),
            Fault::Payload { mass: 0.0, .. } => "payload dropped".into(),
            Fault::Payload { mass, .. } => format!("payload of {mass} kg attached"),
            Fault::Delay { actuation } => {
                format!("actuation delay {:.0} ms", 1e3 * actuation)
            }
        }
    }
}

/// The Faults menu's fields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultInputs {
    /// The rotor of "Set rotor".
    pub rotor: u64,
    /// Its efficiency, %.
    pub efficiency_percent: f64,
    /// The push's force, N (world frame).
    pub force: [f64; 3],
    /// How long it lasts, s.
    pub duration: f64,
    /// The payload's mass, kg.
    pub payload_mass: f64,
    /// How far below the centre it hangs, m.
    pub payload_below: f64,
    /// The actuation delay, ms.
    pub delay_ms: f64,
}

impl Default for FaultInputs {
    fn default() -> Self {
        Self {
            rotor: 1,
            efficiency_percent: 50.0,
            force: [5.0, 0.0, 0.0],
            duration: 0.2,
            payload_mass: 0.5,
            payload_below: 0.05,
            delay_ms: 20.0,
        }
    }
}

/// A scenario waiting to replace one with unsaved edits until the user says to discard them.
#[derive(Clone, Debug)]
pub struct PendingReplace {
    /// The scenario to load.
    pub scenario: Box<Scenario>,
    /// Where it comes from ("preset paper-learning", "file runs/a.toml").
    pub source: String,
}

/// Everything the app is, apart from the platform it runs on.
pub struct AppState {
    /// The scenario the simulation runs (always valid).
    pub scenario: Scenario,
    /// The simulation.
    pub sim: Simulation,
    /// The comparison run, if enabled.
    pub ghost: Option<GhostRun>,
    /// A recording opened from a CSV file (native) or uploaded (web), drawn as the comparison when
    /// no comparison run is on: `(file name, recording)`.
    pub loaded_recording: Option<(String, Recording)>,
    /// The scenario being tuned.
    pub draft: Draft,
    /// Run controls (play, speed, cursor, budget).
    pub controls: RunControls,
    /// View settings and the camera.
    pub view: ViewState,
    /// Last status note.
    pub notice: Option<Notice>,
    /// The page the share link ("Copy link") points at: the browser page's own URL on the web,
    /// [`crate::share::LOCAL_PAGE_URL`] natively.
    pub page_url: String,
    /// Why the scenario the app was started with (a link's, on the web) could not be used; kept
    /// until another scenario is loaded.
    pub start_error: Option<String>,
    /// The scenario as last opened or saved: the tuned scenario's edits since are unsaved.
    saved_scenario: Scenario,
    /// A scenario to load once the user agrees to discard the unsaved edits.
    pub pending_replace: Option<PendingReplace>,
    /// Reference path over the whole horizon (cache, world frame).
    reference_path: Vec<[f64; 3]>,
}

/// The default scenario (the paper's tracking run).
pub fn default_scenario() -> Scenario {
    Scenario::builtin(DEFAULT_SCENARIO).unwrap_or_else(|_| Scenario::with_defaults("default"))
}

impl AppState {
    /// The state on `scenario` (falls back to the default scenario if it cannot start), paused at
    /// t = 0, with the remembered `settings`.
    pub fn new(scenario: Scenario, settings: UiState) -> Self {
        let (scenario, sim, notice) = match Simulation::new(&scenario) {
            Ok(sim) => (scenario, sim, None),
            Err(e) => {
                let fallback = default_scenario();
                // The built-in default always starts (tests/paper.rs runs it).
                #[allow(clippy::expect_used)]
                let sim = Simulation::new(&fallback).expect("the built-in default scenario starts");
                (
                    fallback,
                    sim,
                    Some(Notice {
                        text: format!("could not start {}: {e}", scenario.name),
                        error: true,
                    }),
                )
            }
        };
        let mut state = Self {
            draft: Draft::of(&scenario),
            saved_scenario: scenario.clone(),
            pending_replace: None,
            scenario,
            sim,
            ghost: None,
            loaded_recording: None,
            controls: RunControls::new(&settings),
            view: ViewState {
                settings,
                camera: OrbitCamera::default(),
                fit_pending: true,
                show_help: false,
                jump_text: String::new(),
                layout_reset_pending: false,
                dragging_waypoint: None,
                faults: FaultInputs::default(),
            },
            notice,
            page_url: crate::share::LOCAL_PAGE_URL.into(),
            start_error: None,
            reference_path: Vec::new(),
        };
        state.refresh_reference_path();
        if state.view.settings.ghost_on {
            state.set_ghost(Some(state.view.settings.ghost_kind.clone()));
        }
        state
    }

    /// The state remembered as `settings` (its scenario TOML), running `scenario` if given, else
    /// the remembered scenario, else the default one.
    pub fn restore(settings: UiState, scenario: Option<Scenario>) -> Self {
        let remembered = |toml: &Option<String>| {
            toml.as_deref()
                .and_then(|t| Scenario::from_toml_str(t, "remembered scenario").ok())
                .map(|mut s| {
                    // Relative paths of the remembered scenario resolve like built-ins.
                    s.base_dir = Scenario::builtin(DEFAULT_SCENARIO)
                        .ok()
                        .and_then(|b| b.base_dir);
                    s
                })
        };
        // A scenario given on the command line is as opened; a remembered one keeps the
        // remembered scenario it was edited from.
        let saved = match scenario {
            Some(_) => None,
            None => remembered(&settings.saved_scenario_toml),
        };
        let scenario = scenario
            .or_else(|| remembered(&settings.scenario_toml))
            .unwrap_or_else(default_scenario);
        let mut state = Self::new(scenario, settings);
        if let Some(saved) = saved {
            state.saved_scenario = saved;
        }
        state
    }

    /// What to remember of this state between sessions.
    pub fn settings_to_save(&self) -> UiState {
        let mut s = self.view.settings.clone();
        s.scenario_toml = self.scenario.to_toml_string().ok();
        s.saved_scenario_toml = self
            .has_unsaved_edits()
            .then(|| self.saved_scenario.to_toml_string().ok())
            .flatten();
        s.speed = self.controls.speed;
        s.max_speed = self.controls.max_speed;
        s.window = self.controls.window;
        s
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// Whether the simulation is playing.
    pub fn running(&self) -> bool {
        self.controls.playing
    }

    /// Failure of the main run, if any.
    pub fn failure(&self) -> Option<&SimError> {
        self.sim.failure()
    }

    pub(crate) fn set_error(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice {
            text: text.into(),
            error: true,
        });
    }

    pub(crate) fn set_info(&mut self, text: impl Into<String>) {
        self.notice = Some(Notice {
            text: text.into(),
            error: false,
        });
    }

    fn refresh_reference_path(&mut self) {
        let d = self.scenario.run.duration;
        self.reference_path = self.sim.reference_path(0.0, d, 2000);
    }

    /// Restarts both runs from t = 0 on the current (valid) scenario.
    pub fn reset(&mut self) {
        match Simulation::new(&self.scenario) {
            Ok(sim) => {
                self.sim = sim;
                self.draft.pending_reset.clear();
                self.notice = None;
            }
            Err(e) => self.set_error(format!("reset failed: {e}")),
        }
        let kind = self.ghost.as_ref().map(|g| g.kind.clone());
        self.set_ghost(kind);
        self.controls.on_reset();
        self.refresh_reference_path();
    }

    /// Loads a scenario (preset or file) and resets, discarding edits: see
    /// [`Self::replace_scenario`] for the way that asks first.
    pub fn load_scenario(&mut self, scenario: Scenario) {
        if let Err(e) = Simulation::new(&scenario) {
            self.set_error(format!("{}: {e}", scenario.name));
            return;
        }
        self.draft = Draft {
            expand_all: self.draft.expand_all,
            ..Draft::of(&scenario)
        };
        self.saved_scenario = scenario.clone();
        self.pending_replace = None;
        self.scenario = scenario;
        self.start_error = None;
        self.reset();
        self.view.fit_pending = true;
        self.warn_if_infeasible();
    }

    /// Loads the built-in scenario `name` (a preset) and resets, once the user agrees to discard
    /// unsaved edits.
    pub fn load_preset(&mut self, name: &str) {
        match Scenario::builtin(name) {
            Ok(s) => self.replace_scenario(s, format!("preset {name}")),
            Err(e) => self.set_error(e.to_string()),
        }
    }

    /// Whether the scenario being tuned (the draft, valid or not) differs from the one last
    /// opened or saved.
    pub fn has_unsaved_edits(&self) -> bool {
        self.draft.scenario != self.saved_scenario
    }

    /// The tuned scenario has just been written to a file: its edits are saved.
    pub fn mark_saved(&mut self) {
        self.saved_scenario = self.scenario.clone();
    }

    /// Loads `scenario` (from `source`: "preset NAME", "file PATH") and resets when there are no
    /// unsaved edits; otherwise keeps it in [`Self::pending_replace`] until
    /// [`Self::confirm_replace`] or [`Self::cancel_replace`].
    pub fn replace_scenario(&mut self, scenario: Scenario, source: String) {
        if self.has_unsaved_edits() {
            self.pending_replace = Some(PendingReplace {
                scenario: Box::new(scenario),
                source,
            });
        } else {
            self.load_replacement(scenario, &source);
        }
    }

    /// Discards the unsaved edits and loads the pending scenario.
    pub fn confirm_replace(&mut self) {
        if let Some(p) = self.pending_replace.take() {
            self.load_replacement(*p.scenario, &p.source);
        }
    }

    /// Keeps the edits: the pending scenario is dropped.
    pub fn cancel_replace(&mut self) {
        self.pending_replace = None;
    }

    fn load_replacement(&mut self, scenario: Scenario, source: &str) {
        self.load_scenario(scenario);
        if !self.notice.as_ref().is_some_and(|n| n.error) {
            self.set_info(format!("{source} loaded"));
        }
    }

    /// Switches the comparison run on (of `kind`) or off.
    pub fn set_ghost(&mut self, kind: Option<GhostKind>) {
        let settings = &mut self.view.settings;
        settings.ghost_on = kind.is_some();
        if let Some(k) = &kind {
            settings.ghost_kind = k.clone();
        }
        self.ghost = match kind {
            None => None,
            Some(kind) => match GhostRun::new(kind, &self.scenario) {
                Ok(g) => Some(g),
                Err(e) => {
                    self.set_error(format!("comparison run: {e}"));
                    None
                }
            },
        };
    }

    /// Switches the comparison run on (with the remembered kind) or off.
    pub fn toggle_ghost(&mut self) {
        let kind = match self.ghost {
            Some(_) => None,
            None => Some(self.view.settings.ghost_kind.clone()),
        };
        self.set_ghost(kind);
    }

    /// Validates the draft and, when valid and changed, applies it to the running simulations.
    /// Invalid drafts are refused: the simulation keeps its last good scenario.
    pub fn apply_draft(&mut self) {
        self.draft.errors = self
            .draft
            .scenario
            .validation_errors()
            .into_iter()
            .map(|e| match e {
                ScenarioError::Invalid {
                    field,
                    value,
                    reason,
                } => (field, format!("{value} refused: {reason}")),
                other => ("scenario".to_string(), other.to_string()),
            })
            .collect();
        if !self.draft.errors.is_empty() || self.draft.scenario == self.scenario {
            return;
        }
        let draft = self.draft.scenario.clone();
        match self.sim.apply_live(&draft) {
            Ok(pending) => {
                for p in pending {
                    if !self.draft.pending_reset.contains(&p) {
                        self.draft.pending_reset.push(p);
                    }
                }
                let reference_changed = draft.reference != self.scenario.reference
                    || draft.run.duration != self.scenario.run.duration;
                let vehicle_changed = draft.vehicle != self.scenario.vehicle
                    || draft.mismatch != self.scenario.mismatch;
                self.scenario = draft;
                if reference_changed {
                    self.refresh_reference_path();
                }
                if reference_changed || vehicle_changed {
                    self.warn_if_infeasible();
                }
                if let Some(g) = &mut self.ghost {
                    g.apply_live(&self.scenario);
                }
            }
            Err(e) => {
                self.draft
                    .errors
                    .insert("scenario".into(), format!("not applied: {e}"));
            }
        }
    }

    /// Injects a fault now: appends its event at the current simulated time to the scenario (and
    /// to the tuning panel's draft and the comparison run), so that the share link, a saved file
    /// and `quadsim run` replay the run bit for bit. A fault the scenario refuses (a delay that is
    /// not a whole number of steps, say) changes nothing and says why.
    pub fn inject(&mut self, fault: Fault) {
        let at = self.sim.time();
        let event = fault.event(at, self.sim.dt());
        match self.sim.add_event(event.clone()) {
            Ok(()) => {
                self.scenario.events.push(event.clone());
                self.draft.scenario.events.push(event);
                if let Some(g) = &mut self.ghost {
                    g.apply_live(&self.scenario);
                }
                self.set_info(format!(
                    "{} at t = {at:.3} s (an event of the scenario: saved files and links replay it)",
                    fault.describe()
                ));
            }
            Err(e) => self.set_error(format!("{}: {e}", fault.describe())),
        }
    }

    /// The learning phase, in words.
    pub fn learning_phase(&self) -> &'static str {
        if !self.scenario.controller.learns() {
            "tracking (weights frozen)"
        } else if self.sim.latest().probing_on() {
            "learning, probing on"
        } else {
            "learning, probing off"
        }
    }

    /// A link that reopens the running scenario ([`crate::share`]'s `?s=v1.…` on
    /// [`Self::page_url`]); what "Copy link" copies.
    pub fn share_link(&self) -> Result<String, crate::share::LinkError> {
        crate::share::link_for_scenario(&self.page_url, &self.scenario)
    }

    /// Shows a recording CSV (as `quadsim run --csv` or the Files menu writes it) as the
    /// comparison, or reports why it cannot be read.
    pub fn open_recording_text(&mut self, name: &str, text: &str) {
        match crate::export::read_csv(text) {
            Ok(rec) if rec.is_empty() => self.set_error(format!("{name}: no samples")),
            Ok(rec) => {
                let n = rec.len();
                self.loaded_recording = Some((name.to_string(), rec));
                self.set_info(format!(
                    "{name}: {n} samples shown as the comparison (dashed)"
                ));
            }
            Err(e) => self.set_error(format!("{name}: {e}")),
        }
    }

    /// The recording drawn as the comparison: the comparison run's, else an opened recording.
    pub fn comparison_recording(&self) -> Option<&Recording> {
        match &self.ghost {
            Some(g) => Some(g.sim.recording()),
            None => self.loaded_recording.as_ref().map(|(_, r)| r),
        }
    }

    /// The metrics (and the comparison's, if on) as JSON text, as the Files menu writes them.
    pub fn metrics_json(&self) -> Result<String, String> {
        match &self.ghost {
            None => Ok(crate::export::metrics_json(&self.sim.metrics())),
            Some(g) => serde_json::to_string_pretty(&serde_json::json!({
                "run": self.sim.metrics(),
                "comparison": { "kind": g.kind.label(), "metrics": g.sim.metrics(),
                                "failure": g.sim.failure().map(|e| e.to_string()) },
            }))
            .map_err(|e| e.to_string()),
        }
    }

    /// The time the views show: the cursor, or the latest sample.
    pub fn view_time(&self) -> f64 {
        self.controls.cursor_t.unwrap_or(self.sim.time())
    }

    /// The 3D frame at the view time (main run, reference, wind, ghost).
    pub fn scene_frame(&self) -> SceneFrame {
        let rec = self.sim.recording();
        let index = self.controls.cursor_t.and_then(|t| rec.index_at(t));
        let mut frame = SceneFrame::from_recording(rec, index, &self.reference_path);
        frame.style = self.view.settings.theme.scene_style(frame.style);
        frame.style.x_frame = self.scenario.vehicle.frame == crate::model::Frame::X;
        // The waypoints of a waypoint path, numbered by the 3D view (`waypoint_positions`).
        let waypoints = self.waypoint_positions();
        let radius = if waypoints.is_empty() {
            0.0
        } else {
            0.008 * frame.bounds().diagonal().max(0.1)
        };
        for p in waypoints {
            frame.markers.push(crate::render::scene::Marker {
                position: p.map(|x| x as f32),
                color: WAYPOINT_COLOR,
                radius,
            });
        }
        let shown = index.or(rec.len().checked_sub(1));
        // The faults at the shown instant, from the scenario's events (a weakened or failed
        // rotor, a payload): what the 3D view marks on the vehicle.
        if let (Some(sample), Some(vehicle)) = (
            shown.and_then(|i| rec.samples.get(i)),
            frame.vehicle.as_mut(),
        ) && let Some(events) =
            crate::events::EventSchedule::new(&self.scenario.events, self.sim.dt())
        {
            let now = events.state_at(sample.t);
            vehicle.rotor_efficiency = now.efficiency.map(|e| e.map(|x| x as f32).into());
            vehicle.payload = now.payload.map(|p| p.offset.map(|x| x as f32).into());
        }
        if let Some(sample) = shown.and_then(|i| rec.samples.get(i))
            && let Some(wind) = super::wind_view::wind_at(&self.scenario, sample)
        {
            let strongest = rec
                .samples
                .iter()
                .filter_map(|s| super::wind_view::wind_at(&self.scenario, s))
                .map(norm)
                .fold(0.0, f64::max);
            frame = frame.with_wind(wind, strongest);
        }
        match self.comparison_recording() {
            Some(g) => frame.with_ghost(g, Some(self.view_time())),
            None => frame,
        }
    }

    /// Says in the status bar when the vehicle cannot fly the scenario's reference (more thrust,
    /// tilt or body rate than it has: `sim::feasibility`). The app flies it anyway, as
    /// `quadsim run --allow-infeasible` does, so that a path can be edited back.
    fn warn_if_infeasible(&mut self) {
        if let Err(e) = crate::sim::feasibility::check_reference(&self.scenario) {
            self.set_error(format!("{e}: the run may diverge"));
        }
    }

    /// The waypoints of the flown scenario's reference when it is a waypoint path (else none),
    /// world frame, m, in their order.
    pub fn waypoint_positions(&self) -> Vec<[f64; 3]> {
        match &self.scenario.reference {
            crate::reference::ReferenceSpec::Waypoints(w) => w.points.iter().map(|p| p.0).collect(),
            _ => Vec::new(),
        }
    }

    /// Moves waypoint `i` of a waypoint path to `position` (world frame, m) in the tuned scenario
    /// and applies it: the reference re-solves at once. A position that makes no path (on top of
    /// a neighbour) stays a draft error, and the flown path stays as it was.
    pub fn move_waypoint(&mut self, i: usize, position: [f64; 3]) {
        if let crate::reference::ReferenceSpec::Waypoints(w) = &mut self.draft.scenario.reference
            && let Some(p) = w.points.get_mut(i)
        {
            p.0 = position;
            self.apply_draft();
        }
    }

    /// Plays or pauses.
    pub fn toggle_play(&mut self) {
        self.controls.playing = !self.controls.playing;
        self.controls.debt = 0.0;
        if self.controls.playing {
            self.controls.cursor_t = None;
            if self.sim.finished() {
                self.set_info("the run reached its horizon (run.duration): reset or extend it");
                self.controls.playing = false;
            }
        }
    }

    /// Advances by one recorded sample (1 / run.record_rate s), both runs.
    pub fn single_step(&mut self) {
        self.controls.playing = false;
        self.controls.cursor_t = None;
        let h = 1.0 / self.scenario.run.record_rate;
        let target = self.sim.time() + h.max(self.sim.dt());
        while self.sim.time() < target - 0.5 * self.sim.dt() && self.step_both() {}
    }

    /// Moves the cursor `dt` seconds through the history (pausing), from the cursor or the
    /// latest sample.
    pub fn scrub(&mut self, dt: f64) {
        let t = self.controls.cursor_t.unwrap_or(self.sim.time());
        self.controls.playing = false;
        self.controls.cursor_t = Some((t + dt).clamp(0.0, self.sim.time()));
    }

    /// Jumps to time `t`: ahead of the simulation it runs there at full speed; behind, it moves
    /// the cursor through the history.
    pub fn jump_to(&mut self, t: f64) {
        if !t.is_finite() || t < 0.0 {
            self.set_error(format!("jump to {t}: need a time >= 0 s"));
            return;
        }
        let t = t.min(self.scenario.run.duration);
        if t > self.sim.time() {
            self.controls.run_target = Some(t);
            self.controls.cursor_t = None;
        } else {
            self.controls.playing = false;
            self.controls.cursor_t = Some(t);
        }
    }

    /// Runs both simulations to time `t` now (blocking; for the command line and tests).
    pub fn run_to(&mut self, t: f64) {
        let t = t.clamp(0.0, self.scenario.run.duration);
        if let Err(e) = self.sim.run_until(t) {
            self.set_error(e.to_string());
        }
        if let Some(g) = &mut self.ghost {
            g.catch_up(self.sim.time());
        }
    }

    /// One integration step of the main run and the ghost's in lockstep; false when the main run
    /// cannot go on (failed or at its horizon).
    fn step_both(&mut self) -> bool {
        if self.sim.finished() || self.sim.failure().is_some() {
            return false;
        }
        if let Err(e) = self.sim.step() {
            self.set_error(e.to_string());
            return false;
        }
        if let Some(g) = &mut self.ghost {
            g.catch_up(self.sim.time());
        }
        true
    }

    /// Advances the simulation by the share of simulated time of a frame that took `frame_dt`
    /// wall seconds, within [`STEP_BUDGET_S`] of wall time.
    pub fn advance(&mut self, frame_dt: f64) {
        let frame_dt = frame_dt.clamp(0.0, MAX_FRAME_DT);
        let clock = web_time::Instant::now();
        let t0 = self.sim.time();
        let budget = if self.controls.max_speed || self.controls.run_target.is_some() {
            (0.5 * frame_dt).clamp(STEP_BUDGET_S, MAX_SPEED_BUDGET_S)
        } else {
            STEP_BUDGET_S
        };
        let within_budget = |clock: &web_time::Instant| clock.elapsed().as_secs_f64() < budget;
        // A comparison run switched on mid-run first catches up (within the budget).
        if let Some(g) = &mut self.ghost {
            let now = self.sim.time();
            while g.sim.time() < now - 0.5 * g.sim.dt() && g.sim.failure().is_none() {
                if !within_budget(&clock) {
                    return;
                }
                let until = (g.sim.time() + 0.05).min(now);
                g.catch_up(until);
            }
        }
        let mut limited = false;
        if let Some(target) = self.controls.run_target {
            while self.sim.time() < target - 0.5 * self.sim.dt() {
                if !within_budget(&clock) {
                    limited = true;
                    break;
                }
                if !self.step_both() {
                    self.controls.run_target = None;
                    break;
                }
            }
            if self.sim.time() >= target - 0.5 * self.sim.dt() {
                self.controls.run_target = None;
                self.controls.playing = false;
            }
        } else if self.controls.playing {
            if self.controls.max_speed {
                limited = true;
                while within_budget(&clock) {
                    if !self.step_both() {
                        break;
                    }
                }
            } else {
                self.controls.debt += frame_dt * self.controls.speed;
                let dt = self.sim.dt();
                while self.controls.debt >= 0.5 * dt {
                    if !within_budget(&clock) {
                        limited = true;
                        // Do not accumulate a backlog the machine cannot work off.
                        self.controls.debt = self.controls.debt.min(0.1 * self.controls.speed);
                        break;
                    }
                    if !self.step_both() {
                        break;
                    }
                    self.controls.debt -= dt;
                }
            }
            if self.sim.finished() || self.sim.failure().is_some() {
                self.controls.playing = false;
                if self.sim.finished() && self.sim.failure().is_none() {
                    self.set_info(format!(
                        "run complete at t = {:.1} s (run.duration)",
                        self.sim.time()
                    ));
                }
            }
        }
        self.controls.budget_limited = limited;
        if frame_dt > 0.0 && (self.controls.playing || self.controls.run_target.is_some()) {
            let rtf = (self.sim.time() - t0) / frame_dt;
            self.controls.rtf = if self.controls.rtf > 0.0 {
                0.9 * self.controls.rtf + 0.1 * rtf
            } else {
                rtf
            };
        } else if !self.controls.playing {
            self.controls.rtf = 0.0;
        }
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(name: &str) -> AppState {
        AppState::new(
            Scenario::builtin(name).expect("built-in scenario"),
            UiState::default(),
        )
    }

    #[test]
    fn a_refused_draft_keeps_the_running_scenario_and_names_the_field() {
        let mut s = state("paper-tracking");
        let running = s.scenario.clone();
        let observers = s.draft.scenario.controller.observers_mut();
        observers
            .expect("the paper's controller has observers")
            .position_gain = -5.0;
        s.apply_draft();
        assert_eq!(s.scenario, running);
        let (field, msg) = s.draft.errors.iter().next().expect("one refused field");
        assert!(field.ends_with("observers.position_gain"), "{field}");
        assert!(msg.contains("-5"), "{msg}");
    }

    #[test]
    fn an_edit_that_makes_the_path_infeasible_is_flown_with_a_warning() {
        let mut s = state("crazyflie-waypoints");
        assert!(
            s.notice.as_ref().is_none_or(|n| !n.error),
            "the built-in is feasible"
        );
        s.draft
            .scenario
            .set("reference.speed", crate::settings::Value::Number(3.0))
            .expect("a valid speed");
        s.apply_draft();
        assert_eq!(s.scenario, s.draft.scenario, "flown anyway");
        let notice = s.notice.as_ref().expect("a warning");
        assert!(
            notice.error && notice.text.contains("t = "),
            "{}",
            notice.text
        );
        assert!(notice.text.contains("may diverge"), "{}", notice.text);
    }

    #[test]
    fn playing_steps_by_the_frame_interval_times_the_speed_and_stops_at_the_horizon() {
        let mut s = state("paper-tracking");
        s.controls.speed = 2.0;
        s.toggle_play();
        // Ten frames of 20 ms at 2x: 0.4 s of simulated time (the budget is far from binding for
        // this few steps, but a very slow machine may be limited: then it is less, never more).
        for _ in 0..10 {
            s.advance(0.02);
        }
        let t = s.time();
        assert!(t <= 0.4 + 1e-9, "{t}");
        if !s.controls.budget_limited {
            assert!((t - 0.4).abs() < 1e-9, "{t}");
        }
        s.scrub(-1.0);
        assert_eq!(s.controls.cursor_t, Some(0.0), "the cursor stops at t = 0");
        assert!(!s.running(), "scrubbing pauses");
        s.run_to(1e9);
        assert_eq!(s.time(), s.scenario.run.duration);
        s.toggle_play();
        assert!(!s.running(), "a finished run does not play");
    }

    #[test]
    fn the_ghost_follows_live_changes_and_restarts_with_a_reset() {
        let mut s = state("paper-tracking");
        s.set_ghost(Some(GhostKind::ObserversToggled));
        s.run_to(0.5);
        let g = s.ghost.as_ref().expect("ghost on");
        assert!((g.sim.time() - 0.5).abs() < 1e-9);
        s.draft.scenario.seed = 7;
        s.apply_draft();
        assert_eq!(s.ghost.as_ref().map(|g| g.scenario.seed), Some(7));
        s.reset();
        assert_eq!(s.ghost.as_ref().map(|g| g.sim.time()), Some(0.0));
        s.toggle_ghost();
        assert!(s.ghost.is_none() && !s.view.settings.ghost_on);
    }
}
