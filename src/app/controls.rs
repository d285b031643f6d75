//! Run controls: play/pause, single step, reset, speed, jump to time, the time cursor and window,
//! keyboard shortcuts and their help overlay. The simulation steps inside the frame under a
//! wall-time budget, so a frame never blocks however fast the user asks it to run.

use eframe::egui;

use super::icons::{self, icon_button, name_widget};
use super::state::plot_groups::PlotGroup;
use super::state::run_controls::{RunControls, SPEED_RANGE, TimeWindow};
use super::state::{AppState, PRESETS};
use super::theme::Theme;
use super::{ControlRects, PlatformFiles};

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

/// Applies the keyboard shortcuts (ignored while a text field has the keyboard).
pub fn keyboard(ctx: &egui::Context, state: &mut AppState) {
    if ctx.egui_wants_keyboard_input() {
        return;
    }
    use egui::Key;
    let pressed = |k: Key| ctx.input_mut(|i| i.consume_key(egui::Modifiers::NONE, k));
    if pressed(Key::Space) {
        state.toggle_play();
    }
    if pressed(Key::R) {
        state.reset();
    }
    if pressed(Key::ArrowRight) {
        state.single_step();
    }
    if pressed(Key::ArrowLeft) {
        state.scrub(-1.0);
    }
    let controls = &mut state.controls;
    if pressed(Key::ArrowUp) {
        controls.speed = (controls.speed * 2.0).min(SPEED_RANGE.1);
    }
    if pressed(Key::ArrowDown) {
        controls.speed = (controls.speed / 2.0).max(SPEED_RANGE.0);
    }
    if pressed(Key::L) {
        controls.cursor_t = None;
    }
    if pressed(Key::F) {
        state.view.fit_pending = true;
    }
    if pressed(Key::G) {
        state.toggle_ghost();
    }
    let help = &mut state.view.show_help;
    if pressed(Key::H) || pressed(Key::Questionmark) {
        *help = !*help;
    }
    if *help && pressed(Key::Escape) {
        *help = false;
    }
}
/// The run toolbar: play/pause, step, reset, speed, jump, observers and ghost, presets, the
/// platform's Files menu, the share link and help. Records the rectangles of the controls a
/// browser test clicks in `rects`.
pub fn run_controls_ui(
    ui: &mut egui::Ui,
    state: &mut AppState,
    rects: &mut ControlRects,
    files: &mut PlatformFiles,
) {
    ui.horizontal_wrapped(|ui| {
        let (icon, name) = if state.controls.playing {
            (icons::PAUSE, "Pause")
        } else {
            (icons::PLAY, "Play")
        };
        let r = icon_button(ui, icon, name, &format!("{name} (Space)"));
        rects.play_pause = Some(r.rect);
        if r.clicked() {
            state.toggle_play();
        }
        if icon_button(
            ui,
            icons::STEP,
            "Step",
            "Step: advance one recorded sample (Right arrow)",
        )
        .clicked()
        {
            state.single_step();
        }
        let r = icon_button(ui, icons::RESET, "Reset", "Reset: restart from t = 0 (R)");
        rects.reset = Some(r.rect);
        if r.clicked() {
            state.reset();
        }
        ui.separator();
        speed_ui(ui, &mut state.controls);
        ui.separator();
        let label = ui.label("Jump to");
        let r = ui
            .add(
                egui::TextEdit::singleline(&mut state.view.jump_text)
                    .desired_width(44.0)
                    .hint_text("t [s]"),
            )
            .labelled_by(label.id);
        let enter = r.lost_focus() && ui.input(|i| i.key_pressed(egui::Key::Enter));
        if ui.button("Go").clicked() || enter {
            match state.view.jump_text.trim().parse::<f64>() {
                Ok(t) => state.jump_to(t),
                Err(_) => state.set_error(format!(
                    "jump to {:?}: not a number of seconds",
                    state.view.jump_text
                )),
            }
        }
        ui.separator();
        if let Some(o) = state.draft.scenario.controller.observers_mut() {
            let r = ui
                .checkbox(&mut o.enabled, "Observers on")
                .on_hover_text("the disturbance observers and robust inputs F^R, tau^R (live)");
            rects.observers_toggle = Some(r.rect);
        }
        super::ghost::ghost_toggle_ui(ui, state);
        faults_menu_ui(ui, state, rects);
        ui.separator();
        ui.menu_button("Presets", |ui| {
            for (name, text) in PRESETS {
                if ui.button(text).clicked() {
                    state.load_preset(name);
                    ui.close();
                }
            }
            ui.separator();
            for name in crate::scenario::Scenario::builtin_names() {
                if !PRESETS.iter().any(|(n, _)| *n == name) && ui.button(name).clicked() {
                    state.load_preset(name);
                    ui.close();
                }
            }
        });
        let r = ui.menu_button(format!("{} Files", icons::FILES), |ui| {
            files.files_ui(ui, state, rects)
        });
        name_widget(&r.response, "Files");
        rects.files_menu = Some(r.response.rect);
        let r = ui
            .button(format!("{} Copy link", icons::LINK))
            .on_hover_text("copy a link to this setup");
        name_widget(&r, "Copy link");
        rects.copy_link = Some(r.rect);
        if r.clicked() {
            match state.share_link() {
                Ok(link) => {
                    ui.ctx().copy_text(link);
                    state.set_info("link to this scenario copied");
                }
                Err(e) => state.set_error(format!("no link: {e}")),
            }
        }
        settings_menu_ui(ui, state);
        if icon_button(ui, icons::HELP, "Help", "Help: keyboard shortcuts (H or ?)").clicked() {
            state.view.show_help = !state.view.show_help;
        }
    });
}

/// The Faults menu: a fault acts at the current simulated time, as an event appended to the
/// scenario (so a saved file, the share link and `quadsim run` replay it).
fn faults_menu_ui(ui: &mut egui::Ui, state: &mut AppState, rects: &mut ControlRects) {
    use crate::app::state::Fault;
    rects.faults.clear();
    let r = ui.menu_button("Faults", |ui| {
        ui.label("at the current time, as an event of the scenario");
        ui.horizontal(|ui| {
            for rotor in 1..=4u64 {
                let b = ui
                    .button(format!("Fail rotor {rotor}"))
                    .on_hover_text("its thrust and drag torque drop to 0 from now on");
                rects.faults.insert(format!("Fail rotor {rotor}"), b.rect);
                if b.clicked() {
                    state.inject(Fault::Rotor {
                        rotor,
                        efficiency: 0.0,
                    });
                }
            }
        });
        let f = &mut state.view.faults;
        let mut fault = None;
        ui.horizontal(|ui| {
            let l = ui.label("rotor");
            ui.add(egui::DragValue::new(&mut f.rotor).range(1..=4))
                .labelled_by(l.id);
            let l = ui.label("at");
            ui.add(
                egui::DragValue::new(&mut f.efficiency_percent)
                    .range(0.0..=100.0)
                    .suffix(" %"),
            )
            .labelled_by(l.id);
            let b = ui.button("Set rotor");
            rects.faults.insert("Set rotor".into(), b.rect);
            if b.clicked() {
                fault = Some(Fault::Rotor {
                    rotor: f.rotor,
                    efficiency: f.efficiency_percent / 100.0,
                });
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("force x, y, z [N]");
            for k in 0..3 {
                ui.add(
                    egui::DragValue::new(&mut f.force[k])
                        .range(-1e3..=1e3)
                        .speed(0.1),
                )
                .labelled_by(l.id);
            }
            let l = ui.label("for");
            ui.add(
                egui::DragValue::new(&mut f.duration)
                    .range(0.001..=100.0)
                    .speed(0.01)
                    .suffix(" s"),
            )
            .labelled_by(l.id);
            let b = ui.button("Push");
            rects.faults.insert("Push".into(), b.rect);
            if b.clicked() {
                fault = Some(Fault::Push {
                    force: f.force,
                    duration: f.duration,
                });
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("payload");
            ui.add(
                egui::DragValue::new(&mut f.payload_mass)
                    .range(0.0..=100.0)
                    .speed(0.01)
                    .suffix(" kg"),
            )
            .labelled_by(l.id);
            let l = ui.label("hung");
            ui.add(
                egui::DragValue::new(&mut f.payload_below)
                    .range(0.0..=1.0)
                    .speed(0.005)
                    .suffix(" m below"),
            )
            .labelled_by(l.id);
            let b = ui.button("Attach payload");
            rects.faults.insert("Attach payload".into(), b.rect);
            if b.clicked() {
                fault = Some(Fault::Payload {
                    mass: f.payload_mass,
                    offset: [0.0, 0.0, -f.payload_below],
                });
            }
            let b = ui.button("Drop payload");
            rects.faults.insert("Drop payload".into(), b.rect);
            if b.clicked() {
                fault = Some(Fault::Payload {
                    mass: 0.0,
                    offset: [0.0; 3],
                });
            }
        });
        ui.horizontal(|ui| {
            let l = ui.label("actuation delay");
            ui.add(
                egui::DragValue::new(&mut f.delay_ms)
                    .range(0.0..=1000.0)
                    .suffix(" ms"),
            )
            .labelled_by(l.id);
            let b = ui.button("Set delay");
            rects.faults.insert("Set delay".into(), b.rect);
            if b.clicked() {
                fault = Some(Fault::Delay {
                    actuation: f.delay_ms / 1e3,
                });
            }
        });
        if let Some(fault) = fault {
            state.inject(fault);
        }
    });
    name_widget(&r.response, "Faults");
    rects.faults.insert("menu".into(), r.response.rect);
    r.response.on_hover_text(
        "Faults: fail or weaken a rotor, push, attach or drop a payload, delay the actuation (now)",
    );
}

/// The settings menu (a gear): the theme and which panels are shown.
fn settings_menu_ui(ui: &mut egui::Ui, state: &mut AppState) {
    let r = ui.menu_button(
        egui::RichText::new(icons::SETTINGS).size(icons::ICON_SIZE),
        |ui| {
            ui.label("Theme");
            let theme = &mut state.view.settings.theme;
            for t in Theme::ALL {
                ui.radio_value(theme, t, format!("{} {}", t.icon(), t.label()));
            }
            ui.separator();
            ui.label("Panes");
            let settings = &mut state.view.settings;
            ui.checkbox(
                &mut settings.tuning_open,
                format!("{} Tuning panel", icons::TUNING),
            );
            for g in PlotGroup::ALL {
                ui.checkbox(
                    g.shown_mut(&mut settings.plots),
                    format!("{} plots", g.title()),
                );
            }
            ui.weak("drag a tab to move, split or tab a pane;\ndouble-click it to maximise");
            if ui
                .button(format!("{} Reset layout", icons::LAYOUT))
                .on_hover_text("the default arrangement of the panes")
                .clicked()
            {
                state.view.layout_reset_pending = true;
                ui.close();
            }
        },
    );
    name_widget(&r.response, "Settings");
    r.response
        .on_hover_text("Settings: dark or light theme, which panes are shown, reset the layout");
}

/// The speed slider and the "max" switch.
fn speed_ui(ui: &mut egui::Ui, controls: &mut RunControls) {
    let label = ui.label("Speed");
    // A short slider (it is logarithmic: its length buys little precision), so that the
    // toolbar fits one line at 1280 px.
    ui.spacing_mut().slider_width = 60.0;
    ui.add_enabled(
        !controls.max_speed,
        egui::Slider::new(&mut controls.speed, SPEED_RANGE.0..=SPEED_RANGE.1)
            .logarithmic(true)
            .max_decimals(2)
            .suffix("×"),
    )
    .labelled_by(label.id);
    ui.checkbox(&mut controls.max_speed, "max")
        .on_hover_text("as fast as the machine allows");
}

/// One-click presets as a row of buttons.
pub fn presets_ui(ui: &mut egui::Ui, state: &mut AppState) {
    ui.horizontal_wrapped(|ui| {
        ui.label("Presets:");
        for (name, text) in PRESETS {
            let selected = state.scenario.name == name;
            if ui.selectable_label(selected, text).clicked() {
                state.load_preset(name);
            }
        }
    });
}

/// The time cursor slider (over `0..=now`, s) and the plot window.
pub fn timeline_ui(ui: &mut egui::Ui, controls: &mut RunControls, now: f64) {
    ui.horizontal(|ui| {
        let mut t = controls.cursor_t.unwrap_or(now);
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
            controls.playing = false;
            controls.cursor_t = Some(t);
        }
        let live = controls.cursor_t.is_none();
        if ui
            .selectable_label(live, "live")
            .on_hover_text("L: follow the latest sample")
            .clicked()
        {
            controls.cursor_t = None;
        }
        ui.separator();
        let label = ui.label("Window");
        let mut full = matches!(controls.window, TimeWindow::Full);
        let mut secs = controls.window.seconds().unwrap_or(10.0);
        ui.add_enabled(
            !full,
            egui::DragValue::new(&mut secs)
                .range(0.5..=1e4)
                .speed(0.5)
                .suffix(" s"),
        )
        .labelled_by(label.id);
        ui.checkbox(&mut full, "full run");
        controls.window = if full {
            TimeWindow::Full
        } else {
            TimeWindow::Sliding(secs)
        };
    });
}

/// The help overlay listing the shortcuts, while `show` is set (its close button clears it).
pub fn help_ui(ctx: &egui::Context, show: &mut bool) {
    if !*show {
        return;
    }
    egui::Window::new("Keyboard shortcuts")
        .open(show)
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
            ui.label("Panes: drag a tab to move, split or tab it; double-click a tab (or its corner button) to maximise, again or Escape to restore; Settings: which panes, reset layout.");
        });
}

/// Asks before a scenario replaces one with unsaved edits ([`AppState::pending_replace`]):
/// discard the edits and load it, or keep editing (also Escape).
pub fn discard_prompt_ui(ctx: &egui::Context, state: &mut AppState) {
    let Some(pending) = &state.pending_replace else {
        return;
    };
    let source = pending.source.clone();
    let mut choice = None;
    let modal = egui::Modal::new(egui::Id::unique("discard unsaved edits")).show(ctx, |ui| {
        ui.set_max_width(420.0);
        ui.heading("Unsaved scenario edits");
        ui.label(format!(
            "The scenario {} has edits that are not saved to a file. Loading {source} discards them.",
            state.scenario.name
        ));
        ui.add_space(6.0);
        ui.horizontal(|ui| {
            if ui
                .button("Discard edits and load")
                .on_hover_text(format!("load {source}; the edits are lost"))
                .clicked()
            {
                choice = Some(true);
            }
            if ui
                .button("Keep editing")
                .on_hover_text("close this and keep the edits (Escape); the Files menu saves them to a file")
                .clicked()
            {
                choice = Some(false);
            }
        });
    });
    if modal.should_close() && choice.is_none() {
        choice = Some(false);
    }
    match choice {
        Some(true) => state.confirm_replace(),
        Some(false) => state.cancel_replace(),
        None => {}
    }
}
