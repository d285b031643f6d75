//! Run controls: play/pause, single step, reset, speed, jump to time, the time cursor and window,
//! keyboard shortcuts and their help overlay. The simulation steps inside the frame under a
//! wall-time budget, so a frame never blocks however fast the user asks it to run.

use eframe::egui;
use serde::{Deserialize, Serialize};

use super::{QuadsimApp, UiState};

/// Wall time the simulation may use per frame, s (leaves room for drawing in a 16 ms frame).
pub const STEP_BUDGET_S: f64 = 0.008;
/// Slowest and fastest speed of the slider (simulated s per wall s).
pub const SPEED_RANGE: (f64, f64) = (0.1, 100.0);
/// Longest frame interval counted as simulated time (a stalled frame does not jump ahead; slow
/// software rendering at 5-10 frames per second still runs at real time).
const MAX_FRAME_DT: f64 = 0.25;
/// Largest step budget at "max" speed, s: half the frame interval, between [`STEP_BUDGET_S`] and this.
const MAX_SPEED_BUDGET_S: f64 = 0.05;

/// What the plots show.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeWindow {
    /// The last this many seconds (ending at the cursor).
    Sliding(f64),
    /// The whole run.
    Full,
}

impl TimeWindow {
    /// Seconds shown, `None` for the whole run.
    pub fn seconds(&self) -> Option<f64> {
        match self {
            TimeWindow::Sliding(s) => Some(*s),
            TimeWindow::Full => None,
        }
    }
}

/// The keyboard shortcuts (key, action), as listed in the help overlay.
pub const SHORTCUTS: [(&str, &str); 9] = [
    ("Space", "play / pause"),
    ("R", "reset to t = 0"),
    ("Right", "single step (paused)"),
    ("Left", "cursor 1 s back (scrub history)"),
    ("Up / Down", "speed ×2 / ÷2"),
    ("L", "cursor back to live"),
    ("F", "fit the camera to the path"),
    ("G", "comparison run on / off"),
    ("H or ?", "this help"),
];

/// Play state, speed and the time cursor.
#[derive(Clone, Debug)]
pub struct RunControls {
    /// Whether the simulation advances.
    pub playing: bool,
    /// Simulated s per wall s.
    pub speed: f64,
    /// Step as fast as the budget allows.
    pub max_speed: bool,
    /// Plot window.
    pub window: TimeWindow,
    /// Inspected time (`None`: live, the latest sample).
    pub cursor_t: Option<f64>,
    /// Run (at full speed) until this time, then pause.
    pub run_target: Option<f64>,
    /// Simulated time owed to the real-time schedule, s.
    debt: f64,
    /// Measured real-time factor (smoothed).
    pub rtf: f64,
    /// Whether the last frame ran out of its step budget.
    pub budget_limited: bool,
}

impl RunControls {
    /// Paused at t = 0 with the remembered speed and window.
    pub fn new(state: &UiState) -> Self {
        Self {
            playing: false,
            speed: state.speed.clamp(SPEED_RANGE.0, SPEED_RANGE.1),
            max_speed: state.max_speed,
            window: state.window,
            cursor_t: None,
            run_target: None,
            debt: 0.0,
            rtf: 0.0,
            budget_limited: false,
        }
    }

    pub(crate) fn on_reset(&mut self) {
        self.cursor_t = None;
        self.run_target = None;
        self.debt = 0.0;
        self.rtf = 0.0;
    }
}

impl QuadsimApp {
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

    /// Advances the simulation by the frame's share of simulated time, within [`STEP_BUDGET_S`].
    pub(crate) fn advance(&mut self, ctx: &egui::Context) {
        let frame_dt = ctx.input(|i| i.unstable_dt as f64).clamp(0.0, MAX_FRAME_DT);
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

    /// Applies the keyboard shortcuts (ignored while a text field has the keyboard).
    pub(crate) fn keyboard(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        use egui::Key;
        let pressed = |k: Key| ctx.input_mut(|i| i.consume_key(egui::Modifiers::NONE, k));
        if pressed(Key::Space) {
            self.toggle_play();
        }
        if pressed(Key::R) {
            self.reset();
        }
        if pressed(Key::ArrowRight) {
            self.single_step();
        }
        if pressed(Key::ArrowLeft) {
            let t = self.controls.cursor_t.unwrap_or(self.sim.time());
            self.controls.playing = false;
            self.controls.cursor_t = Some((t - 1.0).max(0.0));
        }
        if pressed(Key::ArrowUp) {
            self.controls.speed = (self.controls.speed * 2.0).min(SPEED_RANGE.1);
        }
        if pressed(Key::ArrowDown) {
            self.controls.speed = (self.controls.speed / 2.0).max(SPEED_RANGE.0);
        }
        if pressed(Key::L) {
            self.controls.cursor_t = None;
        }
        if pressed(Key::F) {
            self.request_fit();
        }
        if pressed(Key::G) {
            let kind = match self.ghost {
                Some(_) => None,
                None => Some(self.ui_state.ghost_kind),
            };
            self.set_ghost(kind);
        }
        if pressed(Key::H) || pressed(Key::Questionmark) {
            self.show_help = !self.show_help;
        }
        if self.show_help && pressed(Key::Escape) {
            self.show_help = false;
        }
    }

    /// The run toolbar: play/pause, step, reset, speed, jump, presets, observers and ghost.
    pub fn run_controls_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let play_text = if self.controls.playing {
                "Pause"
            } else {
                "Play"
            };
            let r = ui
                .add(egui::Button::new(play_text).min_size(egui::vec2(72.0, 0.0)))
                .on_hover_text("Space");
            self.rects.play_pause = Some(r.rect);
            if r.clicked() {
                self.toggle_play();
            }
            if ui
                .button("Step")
                .on_hover_text("Right arrow: advance one recorded sample")
                .clicked()
            {
                self.single_step();
            }
            let r = ui.button("Reset").on_hover_text("R: restart from t = 0");
            self.rects.reset = Some(r.rect);
            if r.clicked() {
                self.reset();
            }
            ui.separator();
            let label = ui.label("Speed");
            ui.add_enabled(
                !self.controls.max_speed,
                egui::Slider::new(&mut self.controls.speed, SPEED_RANGE.0..=SPEED_RANGE.1)
                    .logarithmic(true)
                    .max_decimals(2)
                    .suffix("×"),
            )
            .labelled_by(label.id);
            ui.checkbox(&mut self.controls.max_speed, "max")
                .on_hover_text("as fast as the machine allows");
            ui.separator();
            let label = ui.label("Jump to");
            let r = ui
                .add(
                    egui::TextEdit::singleline(&mut self.jump_text)
                        .desired_width(44.0)
                        .hint_text("t [s]"),
                )
                .labelled_by(label.id);
            let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
            if ui.button("Go").clicked() || enter {
                match self.jump_text.trim().parse::<f64>() {
                    Ok(t) => self.jump_to(t),
                    Err(_) => self.set_error(format!(
                        "jump to {:?}: not a number of seconds",
                        self.jump_text
                    )),
                }
            }
            ui.separator();
            if let Some(o) = self.draft.controller.observers_mut() {
                let r = ui
                    .checkbox(&mut o.enabled, "Observers on")
                    .on_hover_text("the disturbance observers and robust inputs F^R, tau^R (live)");
                self.rects.observers_toggle = Some(r.rect);
            }
            self.ghost_toggle_ui(ui);
            ui.separator();
            ui.menu_button("Presets", |ui| {
                for (name, text) in super::PRESETS {
                    if ui.button(text).clicked() {
                        self.load_preset(name);
                        ui.close();
                    }
                }
                ui.separator();
                for name in crate::scenario::Scenario::builtin_names() {
                    if !super::PRESETS.iter().any(|(n, _)| *n == name) && ui.button(name).clicked()
                    {
                        self.load_preset(name);
                        ui.close();
                    }
                }
            });
            let r = ui.menu_button("Files", |ui| self.files_ui(ui));
            self.rects.files_menu = Some(r.response.rect);
            let r = ui
                .button("Copy link")
                .on_hover_text("copy a link to this setup");
            self.rects.copy_link = Some(r.rect);
            if r.clicked() {
                match self.share_link() {
                    Ok(link) => {
                        ui.ctx().copy_text(link);
                        self.set_info("link to this scenario copied");
                    }
                    Err(e) => self.set_error(format!("no link: {e}")),
                }
            }
            if ui
                .button("Help")
                .on_hover_text("H: keyboard shortcuts")
                .clicked()
            {
                self.show_help = !self.show_help;
            }
        });
    }

    /// One-click presets as a row of buttons.
    pub fn presets_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label("Presets:");
            for (name, text) in super::PRESETS {
                let selected = self.scenario.name == name;
                if ui.selectable_label(selected, text).clicked() {
                    self.load_preset(name);
                }
            }
        });
    }

    /// The time cursor slider and the plot window.
    pub fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let now = self.sim.time();
            let mut t = self.controls.cursor_t.unwrap_or(now);
            let label = ui.label("Cursor");
            let width = (ui.available_width() - 330.0).max(80.0);
            ui.spacing_mut().slider_width = width;
            let r = ui
                .add(
                    egui::Slider::new(&mut t, 0.0..=now.max(1e-3))
                        .suffix(" s")
                        .max_decimals(2),
                )
                .labelled_by(label.id);
            // Only a user's scrub moves the cursor (not the slider re-rounding a live value).
            let by_user = r.dragged() || r.has_focus() || r.clicked();
            if r.changed() && by_user {
                self.controls.playing = false;
                self.controls.cursor_t = Some(t);
            }
            let live = self.controls.cursor_t.is_none();
            if ui
                .selectable_label(live, "live")
                .on_hover_text("L: follow the latest sample")
                .clicked()
            {
                self.controls.cursor_t = None;
            }
            ui.separator();
            let label = ui.label("Window");
            let mut full = matches!(self.controls.window, TimeWindow::Full);
            let mut secs = self.controls.window.seconds().unwrap_or(10.0);
            ui.add_enabled(
                !full,
                egui::DragValue::new(&mut secs)
                    .range(0.5..=1e4)
                    .speed(0.5)
                    .suffix(" s"),
            )
            .labelled_by(label.id);
            ui.checkbox(&mut full, "full run");
            self.controls.window = if full {
                TimeWindow::Full
            } else {
                TimeWindow::Sliding(secs)
            };
        });
    }

    /// The help overlay listing the shortcuts.
    pub fn help_ui(&mut self, ctx: &egui::Context) {
        if !self.show_help {
            return;
        }
        let mut open = true;
        egui::Window::new("Keyboard shortcuts")
            .open(&mut open)
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, egui::Vec2::ZERO)
            .show(ctx, |ui| {
                egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                    for (key, action) in SHORTCUTS {
                        ui.monospace(key);
                        ui.label(action);
                        ui.end_row();
                    }
                });
                ui.separator();
                ui.label("3D view: drag to orbit, right/middle-drag or shift-drag to pan, scroll to zoom.");
                ui.label("Plots: drag to pan, scroll to zoom, double-click to reset; all share the time axis.");
            });
        if !open {
            self.show_help = false;
        }
    }
}
