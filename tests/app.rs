//! The interactive app driven headless through egui_kittest: buttons are clicked and fields set
//! by their accessible labels, exactly as a user (or a screen reader) reaches them.
//!
//! The snapshot tests render through wgpu and need a graphics adapter (software Vulkan:
//! `apt-get install mesa-vulkan-drivers libvulkan1`); without one each says it is skipped and
//! passes, unless `QUADSIM_REQUIRE_GPU=1` (as in CI) makes that a failure ([`common::gpu_or_skip`]).
//! `UPDATE_SNAPSHOTS=1 cargo test --test app` rewrites `tests/snapshots/*.png`.
#![cfg(feature = "gui")]

use eframe::egui;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use quadsim::app::QuadsimApp;
use quadsim::scenario::Scenario;

mod common;

const SIZE: [f32; 2] = [1280.0, 720.0];

fn scenario(name: &str) -> Scenario {
    Scenario::builtin(name).expect("built-in scenario")
}

/// The real app (as eframe creates it) on `name`, 60 frames per simulated wall second.
fn app(name: &str) -> Harness<'static, QuadsimApp> {
    let s = scenario(name);
    Harness::builder()
        .with_size(SIZE)
        .with_step_dt(1.0 / 60.0)
        .build_eframe(move |cc| QuadsimApp::from_creation_context(cc, Some(s)))
}

fn click(h: &mut Harness<'static, QuadsimApp>, label: &str) {
    h.get_by_label(label).click();
    h.run_steps(2);
}

/// Opens the tab of the plot group `group` (the default layout shows two groups at a time, as
/// tabs of two panes).
fn show_plots(h: &mut Harness<'static, QuadsimApp>, group: quadsim::app::PlotGroup) {
    assert!(
        h.state_mut()
            .dock
            .bring_to_front(quadsim::app::Pane::Plots(group)),
        "{group:?} in the layout"
    );
    h.run_steps(2);
}

#[test]
fn play_advances_time_and_pause_holds_it() {
    let mut h = app("paper-tracking");
    h.run_steps(3);
    assert_eq!(h.state().state.time(), 0.0, "the app starts paused");
    click(&mut h, "Play");
    assert!(h.state().state.running());
    h.run_steps(30);
    let t = h.state().state.time();
    assert!(
        t > 0.2,
        "30 frames of 1/60 s at 1× should simulate about 0.5 s, got {t}"
    );
    click(&mut h, "Pause");
    let held = h.state().state.time();
    h.run_steps(30);
    assert_eq!(h.state().state.time(), held, "pause holds the time");
    assert!(!h.state().state.running());
}

#[test]
fn keyboard_space_plays_r_resets_and_h_shows_help() {
    let mut h = app("paper-tracking");
    h.key_press(egui::Key::Space);
    h.run_steps(20);
    assert!(h.state().state.running());
    let t = h.state().state.time();
    assert!(t > 0.1, "{t}");
    h.key_press(egui::Key::R);
    h.run_steps(1);
    // Reset keeps playing: only the frames of the key press (1/60 s each) have passed since.
    assert!(h.state().state.time() < 0.05, "{}", h.state().state.time());
    h.key_press(egui::Key::Space);
    h.run_steps(1);
    assert!(!h.state().state.running());
    h.key_press(egui::Key::H);
    h.run_steps(2);
    h.get_by_label("Keyboard shortcuts");
    h.get_by_label("play / pause");
}

#[test]
fn reset_returns_to_zero() {
    let mut h = app("paper-tracking");
    click(&mut h, "Play");
    h.run_steps(20);
    click(&mut h, "Pause");
    assert!(h.state().state.time() > 0.0);
    click(&mut h, "Reset");
    assert_eq!(h.state().state.time(), 0.0);
    assert_eq!(h.state().state.sim.recording().len(), 0);
}

#[test]
fn single_step_advances_one_sample() {
    let mut h = app("paper-tracking");
    click(&mut h, "Step");
    let t = h.state().state.time();
    assert!(
        (t - 0.01).abs() < 1e-9,
        "one recorded sample at 100 Hz, got {t}"
    );
}

#[test]
fn changing_a_gain_changes_the_scenario_the_sim_uses() {
    let mut h = app("paper-tracking");
    assert_eq!(
        h.state()
            .state
            .sim
            .scenario()
            .controller
            .adp()
            .unwrap()
            .observers
            .position_gain,
        60.0
    );
    h.get_by_label("position gain l₁").set_value_accesskit(30.0);
    h.run_steps(3);
    assert_eq!(
        h.state()
            .state
            .sim
            .scenario()
            .controller
            .adp()
            .unwrap()
            .observers
            .position_gain,
        30.0
    );
    assert!(h.state().state.draft.errors.is_empty());
    assert!(
        h.state().state.draft.pending_reset.is_empty(),
        "a gain applies live"
    );
}

#[test]
fn out_of_range_entry_is_refused_with_its_message_and_the_sim_keeps_running() {
    let mut h = app("paper-tracking");
    click(&mut h, "Play");
    h.get_by_label("position gain l₁").set_value_accesskit(-5.0);
    h.run_steps(3);
    let field = "controller.observers.position_gain";
    let msg = h
        .state()
        .state
        .draft
        .errors
        .get(field)
        .cloned()
        .expect("the field has an error");
    assert!(msg.contains("allowed range is (0, 10000]"), "{msg}");
    // The reason is shown beside the field.
    h.get_by_label(&msg);
    assert_eq!(
        h.state()
            .state
            .sim
            .scenario()
            .controller
            .adp()
            .unwrap()
            .observers
            .position_gain,
        60.0
    );
    let t = h.state().state.time();
    h.run_steps(10);
    assert!(h.state().state.time() > t, "the simulation keeps running");
    assert!(h.state().state.sim.failure().is_none());
    // A valid value clears the message and applies.
    h.get_by_label("position gain l₁").set_value_accesskit(50.0);
    h.run_steps(3);
    assert!(h.state().state.draft.errors.is_empty());
    assert_eq!(
        h.state()
            .state
            .sim
            .scenario()
            .controller
            .adp()
            .unwrap()
            .observers
            .position_gain,
        50.0
    );
}

#[test]
fn initial_state_change_asks_for_a_reset() {
    let mut h = app("paper-tracking");
    h.state_mut().state.draft.scenario.initial.position[0] = 0.2;
    h.run_steps(2);
    assert_eq!(
        h.state().state.draft.pending_reset,
        vec!["initial.position"]
    );
    h.get_by_label_contains("Takes effect after a reset: initial");
    click(&mut h, "Reset now");
    assert!(h.state().state.draft.pending_reset.is_empty());
    assert_eq!(h.state().state.sim.plant().body.position[0], 0.2);
}

#[test]
fn ghost_run_without_observers_drifts_away() {
    let mut h = app("paper-tracking");
    click(&mut h, "Compare");
    let ghost = h.state().state.ghost.as_ref().expect("comparison run on");
    assert!(
        !ghost.scenario.controller.adp().unwrap().observers.enabled,
        "the comparison has the observers off"
    );
    assert!(
        h.state()
            .state
            .scenario
            .controller
            .adp()
            .unwrap()
            .observers
            .enabled
    );
    click(&mut h, "max");
    click(&mut h, "Play");
    let mut frames = 0;
    while h.state().state.time() < 10.0 && frames < 5000 {
        h.run_steps(10);
        frames += 10;
    }
    let app = &h.state().state;
    assert!(
        app.time() >= 10.0,
        "max speed reached t = {} in {frames} frames",
        app.time()
    );
    let g = app.ghost.as_ref().expect("comparison run on");
    assert!(
        (g.sim.time() - app.time()).abs() < 0.01,
        "lockstep: {} vs {}",
        g.sim.time(),
        app.time()
    );
    // RMS of |e_1| over a window of the recording.
    let rms = |rec: &quadsim::telemetry::Recording, a: f64, b: f64| {
        let s: Vec<f64> = rec
            .samples
            .iter()
            .filter(|s| s.t >= a && s.t <= b)
            .map(|s| s.position_error_norm().powi(2))
            .collect();
        (s.iter().sum::<f64>() / s.len().max(1) as f64).sqrt()
    };
    let with = rms(app.sim.recording(), 7.0, 10.0);
    let without = rms(g.sim.recording(), 7.0, 10.0);
    assert!(
        without > 5.0 * with,
        "|e1| RMS over 7-10 s: with observers {with}, without {without}"
    );
    // The comparison's error grows from the initial offset, where the observed run's shrinks.
    let start = rms(g.sim.recording(), 0.0, 0.5);
    assert!(
        without > 2.0 * start,
        "error without observers: {start} over 0-0.5 s, {without} over 7-10 s"
    );
    assert!(with < 0.5 * rms(app.sim.recording(), 0.0, 0.5));
    // Both runs' metrics are on screen.
    h.get_by_label("· comparison: observers toggled (dashed in the plots)");
}

#[test]
fn saving_and_reopening_a_scenario_round_trips() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-tests");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("roundtrip.toml");
    let _ = std::fs::remove_file(&path);
    let mut h = app("paper-learning");
    h.get_by_label("attitude gain l₂").set_value_accesskit(7.5);
    h.run_steps(2);
    click(&mut h, "Files");
    h.get_by_label("scenario TOML")
        .set_text_value_accesskit(&path.display().to_string());
    h.run_steps(2);
    let saved = h.state().state.scenario.clone();
    h.get_all_by_label("Save")
        .next()
        .expect("Save button")
        .click();
    h.run_steps(2);
    assert!(path.exists(), "saved to {}", path.display());
    // Change something, then reopen the file.
    h.get_by_label("attitude gain l₂").set_value_accesskit(2.0);
    h.run_steps(2);
    assert_eq!(
        h.state()
            .state
            .scenario
            .controller
            .adp()
            .unwrap()
            .observers
            .attitude_gain,
        2.0
    );
    if h.query_by_label("Open").is_none() {
        click(&mut h, "Files");
    }
    h.get_by_label("Open").click();
    h.run_steps(2);
    // The change since the save is unsaved: the app asks first.
    click(&mut h, "Discard edits and load");
    let mut reopened = h.state().state.scenario.clone();
    assert_eq!(
        reopened.controller.adp().unwrap().observers.attitude_gain,
        7.5
    );
    reopened.base_dir = saved.base_dir.clone();
    assert_eq!(reopened, saved);
    assert_eq!(h.state().state.time(), 0.0, "opening a scenario resets");

    // A built-in with an embedded weights file saves the weights beside it, and reopens.
    let path = dir.join("tracking.toml");
    h.state_mut().state.load_preset("paper-tracking");
    h.state_mut().state.view.settings.paths.scenario = path.display().to_string();
    h.state_mut().state.save_scenario_file();
    // Its built-in weights are referred to by name: the saved file runs from anywhere.
    let text = std::fs::read_to_string(&path).expect("saved");
    assert!(text.contains("builtin:paper-learned"), "{text}");
    h.state_mut().state.open_scenario_file();
    assert!(
        h.state().state.notice.as_ref().is_some_and(|n| !n.error),
        "{:?}",
        h.state().state.notice
    );
    assert_eq!(h.state().state.scenario.name, "paper-tracking");
}

#[test]
fn presets_load_with_one_click() {
    let mut h = app("paper-tracking");
    click(&mut h, "Strong disturbance");
    assert_eq!(h.state().state.scenario.name, "strong-disturbance");
    click(&mut h, "No observers");
    assert_eq!(h.state().state.scenario.name, "paper-no-observers");
    assert!(
        !h.state()
            .state
            .scenario
            .controller
            .adp()
            .unwrap()
            .observers
            .enabled
    );
}

#[test]
fn state_json_reports_time_and_control_rects() {
    let mut h = app("paper-tracking");
    click(&mut h, "Observers on");
    h.run_steps(2);
    let v: serde_json::Value = serde_json::from_str(&h.state().state_json()).expect("valid JSON");
    assert_eq!(v["t"], 0.0);
    assert_eq!(v["running"], false);
    assert_eq!(v["observers_enabled"], false);
    assert!(v["error"].is_null());
    assert!(v["metrics"]["position_rms_steady"].is_array());
    for c in ["play_pause", "observers_toggle", "reset", "copy_link"] {
        let w = v["controls"][c]["w"].as_f64().unwrap_or(0.0);
        assert!(w > 0.0, "{c}: {}", v["controls"][c]);
    }
}

/// The app rendered through wgpu at `t`, or `None` where there is no adapter (the test is then
/// skipped, see [`common::gpu_or_skip`]).
fn gpu_app(name: &str, t: f64, ghost: bool) -> Option<Harness<'static, QuadsimApp>> {
    // kittest makes its own wgpu device; this probe only decides whether there is an adapter.
    common::gpu_or_skip()?;
    let s = scenario(name);
    let mut h = Harness::builder()
        .with_size(SIZE)
        .wgpu()
        .build_eframe(move |cc| QuadsimApp::from_creation_context(cc, Some(s)));
    if ghost {
        h.state_mut()
            .state
            .set_ghost(Some(quadsim::app::GhostKind::ObserversToggled));
    }
    h.state_mut().state.run_to(t);
    h.run_steps(3);
    Some(h)
}

fn snapshot_options() -> egui_kittest::SnapshotOptions {
    egui_kittest::SnapshotOptions::new()
        .threshold(2.0)
        .max_failed_pixels(2000)
}

#[test]
fn snapshot_main_layout() {
    let Some(mut h) = gpu_app("paper-tracking", 20.0, false) else {
        return;
    };
    h.snapshot_options("app_main_layout", &snapshot_options());
}

#[test]
fn snapshot_ghost_comparison() {
    let Some(mut h) = gpu_app("paper-tracking", 12.0, true) else {
        return;
    };
    h.snapshot_options("app_ghost_comparison", &snapshot_options());
}

#[test]
fn snapshot_help_overlay() {
    let Some(mut h) = gpu_app("paper-learning", 5.0, false) else {
        return;
    };
    h.key_press(egui::Key::H);
    h.run_steps(3);
    h.snapshot_options("app_help_overlay", &snapshot_options());
}

#[test]
fn an_exported_recording_reopens_as_the_comparison() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-tests");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("recording.csv");
    let _ = std::fs::remove_file(&path);
    let mut h = app("paper-tracking");
    h.state_mut().state.sim.run_until(2.0).expect("run");
    let recorded = h.state().state.sim.recording().clone();
    click(&mut h, "Files");
    h.get_by_label("recording CSV")
        .set_text_value_accesskit(&path.display().to_string());
    h.run_steps(2);
    h.state_mut().state.export_csv();
    assert!(path.exists(), "exported to {}", path.display());
    if h.query_by_label("View").is_none() {
        click(&mut h, "Files");
    }
    h.get_by_label("View").click();
    h.run_steps(2);
    let shown = h
        .state()
        .state
        .comparison_recording()
        .expect("the recording is the comparison");
    assert_eq!(shown, &recorded, "the CSV round trip is exact");
    // A file that is not a recording is refused with a message.
    std::fs::write(&path, "not,a,recording\n1,2,3\n").expect("write");
    if h.query_by_label("View").is_none() {
        click(&mut h, "Files");
    }
    h.get_by_label("View").click();
    h.run_steps(2);
    assert!(
        h.state()
            .state
            .notice
            .as_ref()
            .is_some_and(|n| n.error && n.text.contains("line 1")),
        "{:?}",
        h.state().state.notice
    );
}

#[test]
fn ghost_with_the_pd_baseline_controller_runs_in_lockstep() {
    let mut h = app("paper-tracking");
    h.state_mut().state.view.settings.ghost_kind = quadsim::app::GhostKind::Controller("pd".into());
    click(&mut h, "Compare");
    assert_eq!(
        h.state()
            .state
            .ghost
            .as_ref()
            .map(|g| g.sim.controller_name()),
        // The observers carry over from the main run, so the comparison is PD + DO vs ADP + DO.
        Some("PD + observers")
    );
    click(&mut h, "max");
    click(&mut h, "Play");
    let mut frames = 0;
    while h.state().state.time() < 5.0 && frames < 5000 {
        h.run_steps(10);
        frames += 10;
    }
    let app = &h.state().state;
    let g = app.ghost.as_ref().expect("comparison run on");
    assert!(g.sim.failure().is_none(), "{:?}", g.sim.failure());
    assert!((g.sim.time() - app.time()).abs() < 0.01);
    // Its metrics are in the table beside the main run's.
    assert_eq!(g.sim.metrics().controller, "PD + observers");
    assert!(g.sim.recording().len() > 100);
}

/// The tuning panel draws a widget for every described setting of the scenario in effect, with
/// the label, unit and "(reset)" mark of the description.
#[test]
fn every_described_setting_is_in_the_tuning_panel() {
    for name in ["paper-learning", "pd-baseline"] {
        let mut h = app(name);
        h.state_mut().state.draft.expand_all = true;
        h.run_steps(3);
        let entries = quadsim::settings::entries(&mut h.state().state.draft.scenario.clone());
        assert!(entries.len() > 20, "{name}: {} settings", entries.len());
        for e in entries {
            let s = e.setting;
            let mut label = s.label.to_string();
            if !s.unit.is_empty() {
                label.push_str(&format!(" [{}]", s.unit));
            }
            if s.apply == quadsim::settings::Apply::Reset {
                label.push_str(" (reset)");
            }
            assert!(
                h.query_all_by_label(&label).next().is_some(),
                "{name}: no widget for {} ({label:?})",
                e.path
            );
        }
    }
}

/// Steady-window metrics read "–" until the run reaches the steady window, then show numbers.
#[test]
fn steady_metrics_are_undefined_before_the_steady_window() {
    let mut h = app("paper-tracking");
    h.run_steps(3);
    // Three steady rows in the metrics table and the status bar's steady RMS.
    assert_eq!(h.query_all_by_label("–").count(), 4);
    h.state_mut().state.run_to(21.0);
    h.run_steps(3);
    assert_eq!(h.query_all_by_label("–").count(), 0);
}

/// The label the tuning panel gives a described setting.
fn tuning_label(s: &quadsim::settings::Setting) -> String {
    let mut label = s.label.to_string();
    if !s.unit.is_empty() {
        label.push_str(&format!(" [{}]", s.unit));
    }
    if s.apply == quadsim::settings::Apply::Reset {
        label.push_str(" (reset)");
    }
    label
}

/// Choosing another controller kind in the tuning panel shows that controller's settings (and
/// only its), and the run flies it after the reset the kind asks for.
#[test]
fn the_tuning_panel_shows_the_chosen_controllers_settings() {
    let mut h = app("paper-tracking");
    h.state_mut().state.draft.expand_all = true;
    h.run_steps(2);
    for kind in quadsim::control::CONTROLLER_KINDS
        .iter()
        .filter(|k| **k != "adp" && quadsim::control::flies_on_its_own(k))
    {
        // What the kind's combo box does when a kind is picked.
        h.state_mut().state.draft.scenario.controller =
            quadsim::control::ControllerSpec::default_of(kind).expect("a kind");
        h.run_steps(3);
        // The combo box (labelled by the setting's label) shows the kind.
        let kind_label = tuning_label(&quadsim::control::KIND);
        assert_eq!(h.get_by_label(&kind_label).value().as_deref(), Some(*kind));
        let state = &h.state().state;
        assert_eq!(state.draft.scenario.controller.kind_name(), *kind);
        assert!(state.draft.errors.is_empty(), "{:?}", state.draft.errors);
        let mut controller = state.draft.scenario.controller.clone();
        let mut adp = quadsim::control::ControllerSpec::default();
        let adp_only: Vec<String> = quadsim::settings::entries(&mut adp)
            .into_iter()
            .map(|e| tuning_label(&e.setting))
            .collect();
        let entries = quadsim::settings::entries(&mut controller);
        assert!(entries.len() > 3, "{kind}: {} settings", entries.len());
        for e in &entries {
            let label = tuning_label(&e.setting);
            assert!(
                h.query_all_by_label(&label).next().is_some(),
                "{kind}: no widget for controller.{} ({label:?})",
                e.path
            );
        }
        // The paper controller's own settings (labels no setting now in effect has) are gone.
        let in_effect: Vec<String> = quadsim::settings::entries(&mut state.draft.scenario.clone())
            .into_iter()
            .map(|e| tuning_label(&e.setting))
            .collect();
        let own: Vec<&String> = adp_only.iter().filter(|l| !in_effect.contains(l)).collect();
        assert!(!own.is_empty());
        for label in own {
            assert!(
                h.query_all_by_label(label).next().is_none(),
                "{kind}: {label:?} of the paper's controller is still shown"
            );
        }
        // The kind takes effect after a reset.
        if h.query_by_label("Reset now").is_some() {
            click(&mut h, "Reset now");
        }
        assert_eq!(h.state().state.sim.scenario().controller.kind_name(), *kind);
        // Back to the paper's controller for the next kind.
        h.state_mut().state.load_preset("paper-tracking");
        h.state_mut().state.draft.expand_all = true;
        h.run_steps(2);
    }
}

/// The comparison menu offers every controller kind, and the comparison flies the chosen one.
#[test]
fn the_comparison_can_fly_any_controller_kind() {
    let mut h = app("paper-tracking");
    let main = h.state().state.scenario.clone();
    let offered = quadsim::app::GhostKind::choices(&main, &Default::default());
    for kind in quadsim::control::CONTROLLER_KINDS
        .iter()
        .filter(|k| **k != "adp" && quadsim::control::flies_on_its_own(k))
    {
        let choice = quadsim::app::GhostKind::Controller(kind.to_string());
        assert!(offered.contains(&choice), "{kind} not offered");
    }
    // What picking the last kind in the menu does; the menu then shows it.
    let last = quadsim::control::CONTROLLER_KINDS
        .iter()
        .rfind(|k| quadsim::control::flies_on_its_own(k))
        .expect("kinds");
    h.state_mut().state.view.settings.ghost_kind =
        quadsim::app::GhostKind::Controller(last.to_string());
    h.run_steps(2);
    let menu = h.get_by_label("what the comparison run changes").value();
    assert_eq!(menu, Some(format!("controller: {last}")));
    click(&mut h, "Compare");
    let g = h.state().state.ghost.as_ref().expect("comparison on");
    assert_eq!(g.scenario.controller.kind_name(), *last);
    assert_eq!(g.sim.scenario().controller.kind_name(), *last);
    h.state_mut().state.run_to(1.0);
    let g = h.state().state.ghost.as_ref().expect("comparison on");
    assert!((g.sim.time() - 1.0).abs() < 1e-9);
}

/// With wind, the 3D view draws it at the vehicle and the plot panel plots it.
#[test]
fn wind_is_drawn_and_plotted_when_the_scenario_has_wind() {
    let mut h = app("windy-helix");
    h.state_mut().state.run_to(26.0);
    h.run_steps(3);
    show_plots(&mut h, quadsim::app::PlotGroup::Wind);
    let state = &h.state().state;
    let frame = state.scene_frame();
    let wind = frame.wind.expect("a wind arrow");
    let sample = state.sim.recording().last().expect("samples");
    let expected = state.scenario.wind.velocity_at(sample.t);
    for k in 0..3 {
        assert!(
            (f64::from(wind[k]) - expected[k]).abs() < 1e-5,
            "{wind:?} vs {expected:?}"
        );
    }
    h.get_by_label("Wind velocity v_w (world frame)");
    h.get_by_label("Air-relative velocity v - v_w");
    // Calm air: neither.
    let mut h = app("paper-tracking");
    h.run_steps(3);
    assert!(h.state().state.scene_frame().wind.is_none());
    assert!(
        h.query_by_label("Wind velocity v_w (world frame)")
            .is_none()
    );
}

/// The plot panel shows the plots of the channels the run has: no critic weights or HJB residual
/// for the PD baseline (it has no critics), all of them for the paper's controller.
#[test]
fn plots_of_channels_the_run_lacks_are_hidden() {
    let critic_plots = [
        "Position critic weights W_c1",
        "Attitude critic weights W_c2",
        "HJB residual e_c",
    ];
    for (name, critics) in [("pd-baseline", false), ("paper-tracking", true)] {
        let mut h = app(name);
        h.run_steps(3);
        use quadsim::app::PlotGroup;
        // Every group's tab in turn: a plot is there when its group is open and the run has
        // its channels.
        let mut seen = std::collections::BTreeSet::new();
        for group in [
            PlotGroup::Weights,
            PlotGroup::PwmHjb,
            PlotGroup::Disturbances,
        ] {
            show_plots(&mut h, group);
            for title in critic_plots
                .iter()
                .chain(&["Motor PWM", "Disturbance force d_p vs estimate"])
            {
                if h.query_by_label(title).is_some() {
                    seen.insert(*title);
                }
            }
        }
        for title in critic_plots {
            assert_eq!(seen.contains(title), critics, "{name}: {title}");
        }
        assert!(seen.contains("Motor PWM"), "{name}");
        // Without observers the disturbance plot has no estimate.
        let estimate = seen.contains("Disturbance force d_p vs estimate");
        assert_eq!(estimate, critics, "{name}");
    }
}

/// A list of settings (the wind's gusts) is edited in the tuning panel: an item is added with its
/// defaults and shows its fields, and removed again.
#[test]
fn gusts_are_added_and_removed_in_the_tuning_panel() {
    // Tall enough that the wind's settings are on screen with every section open.
    let s = scenario("windy-helix");
    let mut h = Harness::builder()
        .with_size([1280.0, 2400.0])
        .with_step_dt(1.0 / 60.0)
        .build_eframe(move |cc| QuadsimApp::from_creation_context(cc, Some(s)));
    h.state_mut().state.draft.expand_all = true;
    h.run_steps(3);
    let gusts = |h: &Harness<'_, QuadsimApp>| h.state().state.draft.scenario.wind.gusts.clone();
    assert_eq!(gusts(&h).len(), 1);
    click(&mut h, "+ 1-cosine gusts");
    assert_eq!(gusts(&h).len(), 2);
    assert_eq!(gusts(&h)[1], Default::default());
    h.run_steps(2);
    assert!(h.query_all_by_label("1-cosine gusts 1").next().is_some());
    click(&mut h, "remove 1-cosine gusts 0");
    assert_eq!(gusts(&h).len(), 1);
    assert_eq!(gusts(&h)[0], Default::default());
}

/// The waypoints are a list in the tuning panel: a row moves up and down, a waypoint is added and
/// removed, and the running path re-solves through them.
#[test]
fn waypoint_rows_move_up_and_down_and_the_path_resolves() {
    use quadsim::reference::ReferenceSpec;
    let s = scenario("crazyflie-waypoints");
    let mut h = Harness::builder()
        .with_size([1280.0, 3200.0])
        .with_step_dt(1.0 / 60.0)
        .build_eframe(move |cc| QuadsimApp::from_creation_context(cc, Some(s)));
    h.state_mut().state.draft.expand_all = true;
    h.run_steps(3);
    let points = |h: &Harness<'_, QuadsimApp>| match &h.state().state.draft.scenario.reference {
        ReferenceSpec::Waypoints(w) => w.points.iter().map(|p| p.0).collect::<Vec<_>>(),
        other => panic!("a waypoint path, not {other:?}"),
    };
    let before = points(&h);
    let path_before = h.state().state.sim.reference_path(0.0, 12.0, 200);
    // Row 2's "up" (every row has one; the first row's is disabled).
    h.get_all_by_label("up").nth(2).expect("row 2's up").click();
    h.run_steps(3);
    let after = points(&h);
    assert_eq!(after[1], before[2]);
    assert_eq!(after[2], before[1]);
    for i in [0, 3, 4] {
        assert_eq!(after[i], before[i]);
    }
    let path_after = h.state().state.sim.reference_path(0.0, 12.0, 200);
    assert_ne!(path_before, path_after, "the running path re-solved");
    // And back down: the path it had.
    h.get_all_by_label("down")
        .nth(1)
        .expect("row 1's down")
        .click();
    h.run_steps(3);
    assert_eq!(points(&h), before);
    assert_eq!(
        h.state().state.sim.reference_path(0.0, 12.0, 200),
        path_before
    );
    // A waypoint is added at the end and removed again.
    click(&mut h, "+ waypoint");
    assert_eq!(points(&h).len(), before.len() + 1);
    click(&mut h, &format!("remove waypoint {}", before.len()));
    assert_eq!(points(&h), before);
}

/// eframe's storage in memory: what `save` writes and the next start reads.
#[derive(Default)]
struct MemoryStorage(std::collections::HashMap<String, String>);

impl eframe::Storage for MemoryStorage {
    fn get_string(&self, key: &str) -> Option<String> {
        self.0.get(key).cloned()
    }
    fn set_string(&mut self, key: &str, value: String) {
        self.0.insert(key.to_owned(), value);
    }
    fn remove_string(&mut self, key: &str) {
        self.0.remove(key);
    }
    fn flush(&mut self) {}
}

#[test]
fn the_settings_menu_switches_to_the_light_theme_and_a_restart_keeps_it() {
    use eframe::App as _;
    use quadsim::app::{Theme, icons};
    let mut h = app("paper-tracking");
    h.run_steps(2);
    assert_eq!(h.ctx.theme(), egui::Theme::Dark, "dark by default");
    click(&mut h, "Settings");
    click(
        &mut h,
        &format!("{} {}", icons::LIGHT, Theme::Light.label()),
    );
    assert_eq!(h.state().state.view.settings.theme, Theme::Light);
    assert_eq!(h.ctx.theme(), egui::Theme::Light);
    assert!(!h.ctx.global_style().visuals.dark_mode);
    let mut storage = MemoryStorage::default();
    h.state_mut().save(&mut storage);
    let restarted = QuadsimApp::from_storage(Some(&storage), None);
    assert_eq!(restarted.state.view.settings.theme, Theme::Light);
    let mut h = Harness::builder()
        .with_size(SIZE)
        .build_eframe(move |_| restarted);
    h.run_steps(2);
    assert_eq!(
        h.ctx.theme(),
        egui::Theme::Light,
        "the restarted app is light"
    );
}

#[test]
fn toolbar_icons_are_named_and_explain_their_shortcuts() {
    use quadsim::app::icons;
    let mut h = app("paper-tracking");
    h.run_steps(2);
    // Icon-only buttons keep their names (screen readers, tests) and show the icon glyph.
    for name in ["Play", "Step", "Reset", "Files", "Settings", "Help"] {
        h.get_by_label(name);
    }
    h.get_by_label("Play").hover();
    // Past egui's tooltip delay.
    h.run_steps(60);
    h.get_by_label("Play (Space)");
    click(&mut h, "Play");
    h.get_by_label("Pause");
    assert!(h.state().state.running());
    // The icons are glyphs of the shipped font, not egui's replacement box.
    h.ctx.fonts_mut(|f| {
        for icon in icons::ALL {
            let c = icon.chars().next().expect("one char");
            assert!(f.has_glyph(&egui::FontId::proportional(14.0), c), "{c:?}");
        }
    });
}

#[test]
fn the_files_menu_renders_a_video_in_the_background() {
    if common::gpu_or_skip().is_none() {
        return;
    }
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-video");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("clip.apng");
    let mut h = app("paper-tracking");
    h.run_steps(2);
    click(&mut h, "Files");
    h.get_by_label("video MP4/APNG")
        .set_text_value_accesskit(&path.display().to_string());
    h.get_by_label("length").set_value_accesskit(0.2);
    h.run_steps(2);
    h.get_by_label("Render").click();
    h.run_steps(2);
    assert!(h.state().files.video.is_some(), "the video job started");
    // The app keeps running while the video renders on its own thread; wait for the outcome.
    let mut frames = 0;
    while h.state().files.video.is_some() {
        assert!(frames < 20_000, "no outcome after {frames} frames");
        std::thread::sleep(std::time::Duration::from_millis(10));
        h.run_steps(1);
        frames += 1;
    }
    let notice = h.state().state.notice.clone().expect("a notice");
    assert!(!notice.error, "{}", notice.text);
    assert!(notice.text.contains("6 frames"), "{}", notice.text);
    // 0.2 simulated s at the menu's 30 fps, 1280x720.
    let file = std::io::BufReader::new(std::fs::File::open(&path).expect("the clip"));
    let reader = png::Decoder::new(file).read_info().expect("a PNG");
    let info = reader.info();
    assert_eq!((info.width, info.height), (1280, 720));
    assert_eq!(info.animation_control.map(|a| a.num_frames), Some(6));
    assert_eq!(
        h.state().state.time(),
        0.0,
        "the app's own run was not advanced"
    );
}

#[test]
fn an_unreadable_remembered_state_starts_with_the_defaults_and_says_so() {
    use quadsim::app::native::remembered_file_problem;
    // The app key holds text that is not a UI state (a hand edit gone wrong).
    let mut storage = MemoryStorage::default();
    eframe::Storage::set_string(
        &mut storage,
        eframe::APP_KEY,
        "(theme: Purple, speed: )".into(),
    );
    let app = QuadsimApp::from_storage(Some(&storage), None);
    let notice = app.state.notice.as_ref().expect("a notice");
    assert!(notice.error, "shown as a problem");
    assert!(
        notice
            .text
            .contains("remembered settings could not be read")
            && notice.text.contains("defaults"),
        "{}",
        notice.text
    );
    let defaults = QuadsimApp::from_storage(None, None);
    assert_eq!(
        app.state.view.settings.theme,
        defaults.state.view.settings.theme
    );
    assert!(
        defaults.state.notice.is_none(),
        "no notice without a remembered state"
    );

    // The settings file itself: not RON, not UTF-8, or fine.
    let dir = std::env::temp_dir().join(format!("quadsim-remembered-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("app.ron");
    assert_eq!(
        remembered_file_problem(&path),
        None,
        "no file: nothing to say"
    );
    std::fs::write(&path, r#"{"app": "(max_speed: true)"}"#).unwrap();
    assert_eq!(remembered_file_problem(&path), None, "a readable file");
    for bad in [&b"{\"app\": \"(max_speed: tr"[..], &[0xff, 0xfe, 0x00][..]] {
        std::fs::write(&path, bad).unwrap();
        let problem = remembered_file_problem(&path).expect("an unreadable file is reported");
        assert!(problem.contains("could not be read"), "{problem}");
        let copy = path.with_extension("ron.unreadable");
        assert_eq!(
            std::fs::read(&copy).unwrap(),
            bad,
            "the unreadable file is kept"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_preset_asks_before_discarding_unsaved_edits() {
    let position_gain = |h: &Harness<'static, QuadsimApp>| {
        h.state()
            .state
            .scenario
            .controller
            .adp()
            .map(|c| c.observers.position_gain)
    };
    let mut h = app("paper-tracking");
    // Without edits a preset loads at once.
    click(&mut h, "Paper: learning");
    assert_eq!(h.state().state.scenario.name, "paper-learning");
    assert!(h.state().state.pending_replace.is_none());
    // An edit, then a preset: the app asks and changes nothing yet.
    h.get_by_label("position gain l₁").set_value_accesskit(30.0);
    h.run_steps(3);
    assert!(h.state().state.has_unsaved_edits());
    click(&mut h, "Strong disturbance");
    assert_eq!(
        h.state().state.scenario.name,
        "paper-learning",
        "not replaced yet"
    );
    assert_eq!(position_gain(&h), Some(30.0));
    h.get_by_label_contains("discards them");
    // Keep editing: the edit stays and the question is gone.
    click(&mut h, "Keep editing");
    assert!(h.state().state.pending_replace.is_none());
    assert_eq!(h.state().state.scenario.name, "paper-learning");
    assert_eq!(position_gain(&h), Some(30.0));
    // Asked again, discard: the preset is loaded with its own gain.
    click(&mut h, "Strong disturbance");
    click(&mut h, "Discard edits and load");
    assert_eq!(h.state().state.scenario.name, "strong-disturbance");
    assert!(!h.state().state.has_unsaved_edits());
    assert!(h.state().state.pending_replace.is_none());
}

#[test]
fn saved_edits_are_not_asked_about_and_unsaved_ones_survive_a_restart() {
    use eframe::App as _;
    let mut h = app("paper-tracking");
    h.get_by_label("position gain l₁").set_value_accesskit(30.0);
    h.run_steps(3);
    // A restart keeps the edit and that it is unsaved.
    let mut storage = MemoryStorage::default();
    h.state_mut().save(&mut storage);
    let restarted = QuadsimApp::from_storage(Some(&storage), None);
    assert!(
        restarted.state.has_unsaved_edits(),
        "still unsaved after a restart"
    );
    // Saved to a file, the same edit no longer asks.
    let dir = std::env::temp_dir().join(format!("quadsim-saved-edits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("edited.toml");
    h.state_mut().state.view.settings.paths.scenario = path.display().to_string();
    h.state_mut().state.save_scenario_file();
    assert!(path.exists(), "{:?}", h.state().state.notice);
    assert!(!h.state().state.has_unsaved_edits());
    h.state_mut().state.load_preset("paper-learning");
    assert_eq!(
        h.state().state.scenario.name,
        "paper-learning",
        "loaded without asking"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Every shown pane's rectangle in the last frame.
fn pane_rects(h: &Harness<'static, QuadsimApp>) -> Vec<(quadsim::app::Pane, egui::Rect)> {
    quadsim::app::Pane::all()
        .filter_map(|p| Some((p, h.state().dock.pane_rect(p)?)))
        .collect()
}

/// Clicks `label` twice in quick succession (egui's double click: within 0.3 s), half a second
/// after the last click.
fn double_click(h: &mut Harness<'static, QuadsimApp>, label: &str) {
    h.run_steps(30);
    h.get_by_label(label).click();
    h.run_steps(1);
    h.get_by_label(label).click();
    h.run_steps(2);
}

/// A pane is maximised (double-click on its tab, or its tab bar's button) and fills the space of
/// all panes; the same gesture, the restore button or Escape brings every pane back where it was.
#[test]
fn a_pane_is_maximised_and_restored() {
    use quadsim::app::Pane;
    let mut h = app("paper-tracking");
    h.run_steps(3);
    let layout = pane_rects(&h);
    // Tuning, 3D view, metrics and the two plot panes' open tabs.
    assert!(layout.len() >= 5, "{layout:?}");
    let metrics = h
        .state()
        .dock
        .pane_rect(Pane::Metrics)
        .expect("metrics shown");
    // The space of all panes together.
    let all = layout
        .iter()
        .fold(egui::Rect::NOTHING, |r, (_, p)| r.union(*p));
    let maximised = |h: &Harness<'static, QuadsimApp>| {
        assert_eq!(h.state().dock.maximized(), Some(Pane::Metrics));
        let shown = pane_rects(h);
        assert_eq!(shown.len(), 1, "only the maximised pane: {shown:?}");
        let r = shown[0].1;
        assert!(r.contains_rect(metrics), "{r:?} vs {metrics:?}");
        assert!(r.width() > 0.95 * all.width(), "{r:?} vs {all:?}");
        assert!(r.height() > 0.9 * all.height(), "{r:?} vs {all:?}");
    };
    let restored = |h: &Harness<'static, QuadsimApp>| {
        assert_eq!(h.state().dock.maximized(), None);
        let back = pane_rects(h);
        assert_eq!(back.len(), layout.len());
        for ((p, r), (q, s)) in back.iter().zip(&layout) {
            assert_eq!(p, q);
            assert!((r.min - s.min).length() < 0.5 && (r.max - s.max).length() < 0.5);
        }
    };
    double_click(&mut h, "Metrics");
    maximised(&h);
    double_click(&mut h, "Metrics");
    restored(&h);
    click(&mut h, "Maximise Metrics");
    maximised(&h);
    click(&mut h, "Restore Metrics");
    restored(&h);
    click(&mut h, "Maximise Metrics");
    maximised(&h);
    h.key_press(egui::Key::Escape);
    h.run_steps(2);
    restored(&h);
}

/// The arrangement the user made (here: the metrics moved behind a tab of the 3D view) is
/// remembered: after a restart from the same storage the panes are where they were; "Reset
/// layout" in the Settings menu brings back the default.
#[test]
fn the_layout_survives_a_restart_and_resets_to_the_default() {
    use eframe::App as _;
    use quadsim::app::{Pane, icons};
    let mut h = app("paper-tracking");
    h.run_steps(3);
    let default_rects = pane_rects(&h);
    let scene_before = h.state().dock.pane_rect(Pane::Scene).expect("3D view");
    {
        let tree = h.state_mut().dock.tree_mut();
        let metrics = tree.tiles.find_pane(&Pane::Metrics).expect("metrics");
        let scene = tree.tiles.find_pane(&Pane::Scene).expect("scene");
        let scene_tabs = tree.tiles.parent_of(scene).expect("tabs of the 3D view");
        tree.move_tile_to_container(metrics, scene_tabs, 1, false);
        // The 3D view stays the tab in front.
        if let Some(egui_tiles::Tile::Container(egui_tiles::Container::Tabs(t))) =
            tree.tiles.get_mut(scene_tabs)
        {
            t.set_active(scene);
        }
    }
    h.run_steps(3);
    let changed = pane_rects(&h);
    assert!(
        h.state().dock.pane_rect(Pane::Metrics).is_none(),
        "metrics behind the 3D view's tab"
    );
    let scene_after = h.state().dock.pane_rect(Pane::Scene).expect("3D view");
    assert!(scene_after.height() > scene_before.height() + 100.0);
    let mut storage = MemoryStorage::default();
    h.state_mut().save(&mut storage);
    let restarted = QuadsimApp::from_storage(Some(&storage), None);
    assert!(restarted.dock.tree() == h.state().dock.tree());
    let mut h = Harness::builder()
        .with_size(SIZE)
        .with_step_dt(1.0 / 60.0)
        .build_eframe(move |_| restarted);
    h.run_steps(3);
    assert_eq!(
        pane_rects(&h),
        changed,
        "the restarted app has the changed layout"
    );
    click(&mut h, "Settings");
    click(&mut h, &format!("{} Reset layout", icons::LAYOUT));
    h.run_steps(2);
    assert_eq!(pane_rects(&h), default_rects);
}

/// A remembered layout that does not read back (corrupt text, a pane this version does not
/// know), of another layout version, or lacking a pane gives the default layout, without a panic.
#[test]
fn a_corrupt_or_old_stored_layout_gives_the_default() {
    use eframe::App as _;
    use quadsim::app::Pane;
    use quadsim::app::dock::{Dock, LAYOUT_KEY};
    let mut h = app("paper-tracking");
    h.run_steps(2);
    let mut storage = MemoryStorage::default();
    h.state_mut().save(&mut storage);
    let good = storage.0[LAYOUT_KEY].clone();
    assert!(good.contains("\"Metrics\""), "{good}");
    let mut lacking = Dock::default();
    let metrics = lacking
        .tree()
        .tiles
        .find_pane(&Pane::Metrics)
        .expect("metrics");
    lacking.tree_mut().tiles.remove(metrics);
    let mut lacking_storage = MemoryStorage::default();
    lacking.save(&mut lacking_storage);
    let version = format!("\"version\":{}", quadsim::app::dock::LAYOUT_VERSION);
    assert!(good.contains(&version), "{good}");
    let cases = [
        "not a layout".to_string(),
        good[..good.len() / 2].to_string(),
        good.replace("\"Metrics\"", "\"Logbook\""),
        good.replace(&version, "\"version\":0"),
        lacking_storage.0[LAYOUT_KEY].clone(),
    ];
    let default = Dock::default();
    for text in cases {
        let mut s = MemoryStorage::default();
        s.0.insert(LAYOUT_KEY.to_owned(), text.clone());
        let app = QuadsimApp::from_storage(Some(&s), None);
        assert!(app.dock.tree() == default.tree(), "{text}");
        // It runs.
        let mut h = Harness::builder()
            .with_size(SIZE)
            .build_eframe(move |_| app);
        h.run_steps(2);
        assert!(h.state().dock.pane_rect(Pane::Metrics).is_some());
    }
}

/// With a comparison run the metrics table's two columns (this run, the comparison) are readable
/// in the default layout at 1280x720: every cell of the comparison's column lies inside the
/// metrics pane, none beyond its right edge (no scrolling sideways). At t = 30 s with the
/// observers toggled the comparison's errors are large (four-digit millimetres), the widest cells.
#[test]
fn the_metrics_table_with_a_ghost_shows_both_columns_without_horizontal_scrolling() {
    use egui_kittest::kittest::by;
    use quadsim::app::Pane;
    let mut h = app("paper-tracking");
    h.state_mut()
        .state
        .set_ghost(Some(quadsim::app::GhostKind::ObserversToggled));
    h.state_mut().state.run_to(30.0);
    h.run_steps(3);
    let pane = h
        .state()
        .dock
        .pane_rect(Pane::Metrics)
        .expect("metrics shown");
    let header = h.get_by_label("comparison").rect();
    let this_run = h.get_by_label("this run").rect();
    assert!(pane.contains_rect(header), "{header:?} in {pane:?}");
    assert!(this_run.right() < header.left());
    // The cells of the comparison's column: labels in the pane, below the header, starting at
    // the header's left edge.
    let cells: Vec<egui::Rect> = h
        .query_all(by().role(egui::accesskit::Role::Label))
        .map(|n| n.rect())
        .filter(|r| {
            (r.left() - header.left()).abs() < 1.0
                && r.top() > header.top()
                && r.top() < pane.bottom()
        })
        .collect();
    // |e1| now and the six metrics; the last ones may be below the pane's bottom (it scrolls
    // vertically), but the first five are on screen.
    assert!(cells.len() >= 5, "{header:?} {cells:?}");
    for r in cells {
        assert!(r.right() <= pane.right(), "{r:?} beyond {pane:?}");
    }
}

/// Hovering a plot shows the readout: the time under the pointer and each line's value at the
/// sample at or before it, read here from the recording itself.
#[test]
fn hovering_a_plot_shows_the_readout() {
    // Rendered (and snapshotted) where there is an adapter; the readout is checked either way.
    let (mut h, rendered) = match gpu_app("paper-tracking", 10.0, false) {
        Some(h) => (h, true),
        None => {
            let mut h = app("paper-tracking");
            h.state_mut().state.run_to(10.0);
            h.run_steps(3);
            (h, false)
        }
    };
    assert!(
        h.query_by_label_contains("at t = ").is_none(),
        "no readout before hovering"
    );
    show_plots(&mut h, quadsim::app::PlotGroup::PwmHjb);
    // The PWM plot lies under its title: point at its middle, right of the y axis.
    let title = h.get_by_label("Motor PWM").rect();
    let pointer = egui::pos2(title.left() + 120.0, title.bottom() + 30.0);
    h.hover_at(pointer);
    h.run_steps(2);
    let header = h
        .query_by_label_contains("at t = ")
        .expect("a readout while hovering the plot")
        .accesskit_node()
        .value() // a label's text is its accesskit value
        .unwrap_or_default();
    let t: f64 = header
        .trim_start_matches("at t = ")
        .trim_end_matches(" s")
        .parse()
        .expect("a time");
    assert!(t > 0.0 && t < 10.0, "{header}");
    // The sample the readout names (the one nearest its rounded time), and its four PWM values,
    // from the recording.
    let rec = h.state().state.sim.recording();
    let sample = *rec
        .samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .expect("a sample");
    for (k, u) in ["u1", "u2", "u3", "u4"].iter().enumerate() {
        // Its name twice: the compact legend's and the readout's.
        assert!(h.query_all_by_label(u).count() >= 2, "{u} in the readout");
        let value = quadsim::plots::readout_value_text(Some(sample.pwm[k]), "");
        assert!(
            h.query_by_label(&value).is_some(),
            "{u} = {value} at t = {} in the readout",
            sample.t
        );
    }
    if rendered {
        h.snapshot_options("app_plot_readout", &snapshot_options());
    }
    // Moving away closes it.
    h.hover_at(egui::pos2(5.0, 700.0));
    h.run_steps(2);
    assert!(h.query_by_label_contains("at t = ").is_none());
}

/// A sweep's results folder (a tiny sweep run here through the library) opens from the Files
/// menu in the "Sweep results" window, which lists its samples; "Fly this sample" loads exactly
/// the scenario `quadsim sweep FILE --sample K --print` gives; a malformed results file is an
/// error in the window naming its line.
#[test]
fn a_sweep_results_folder_opens_and_flies_a_chosen_sample() {
    use egui::accesskit::Role;
    use egui_kittest::kittest::by;
    use quadsim::sweep::{Progress, RunOptions, Sampler, SweepSpec};

    const SWEEP: &str = r#"
name = "tiny"
base = "paper-tracking"
seed = 11
samples = 2
group_by = "controller.kind"

[per_sample]
seed = true

[parameters]
run.duration = 0.5
run.steady_window_start = 0.25
controller.kind = { list = ["adp", "pd"] }
mismatch.mass = { scale = { uniform = [0.8, 1.2] } }
"#;
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-sweep");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let spec = SweepSpec::from_toml_str(SWEEP, "tiny sweep", None).expect("a valid sweep");
    let stop = std::sync::atomic::AtomicBool::new(false);
    let results = quadsim::sweep::run(
        &spec,
        RunOptions {
            threads: 1,
            shard: None,
            stop: &stop,
            stop_after: None,
            out_dir: Some(&dir),
            progress: &mut |_: Progress| {},
            allow_infeasible: false,
            resume: None,
        },
    )
    .expect("the sweep runs");
    assert_eq!(results.rows.len(), 4);

    let mut h = app("paper-tracking");
    click(&mut h, "Files");
    h.get_by_label("sweep results folder")
        .set_text_value_accesskit(&dir.display().to_string());
    h.run_steps(2);
    h.get_by_label("Open sweep results").click();
    h.run_steps(3);
    let view = &h.state().sweep;
    assert!(view.open && view.error.is_none(), "{:?}", view.error);
    let opened = view.opened.as_ref().expect("the results are shown");
    assert_eq!(opened.results, results, "the rows the sweep wrote");
    assert!(opened.spec.is_ok() && opened.warning.is_none());
    // Every sample is a row of the table (its index button), with its group.
    for r in &results.rows {
        let index = r.index.to_string();
        assert_eq!(
            h.query_all(by().label(&index).role(Role::Button)).count(),
            1,
            "sample {index} listed"
        );
    }
    assert!(h.query_all_by_label("ok").count() == 4, "no sample failed");

    // Pick sample 3 (pd, replicate 1) in the table and fly it.
    let k = 3;
    h.get(by().label("3").role(Role::Button)).click();
    h.run_steps(2);
    assert_eq!(h.state().sweep.selected, Some(k));
    h.get_by_label("Fly this sample").click();
    h.run_steps(2);
    let sampler = Sampler::new(&spec);
    let expected = sampler
        .sample(k, &sampler.columns())
        .expect("sample 3")
        .scenario;
    let flown = h.state().state.scenario.clone();
    assert_eq!(flown, expected, "the sweep's scenario of sample {k}");
    assert_eq!(
        flown.to_toml_string().expect("toml"),
        expected.to_toml_string().expect("toml"),
        "what `quadsim sweep --sample {k} --print` prints"
    );
    assert_eq!(flown.controller.kind_name(), "pd");
    assert_eq!(h.state().state.time(), 0.0, "flying a sample resets");
    assert!(
        h.state().state.notice.as_ref().is_some_and(|n| !n.error),
        "{:?}",
        h.state().state.notice
    );

    // A results file broken on its third line: the window says where, the app keeps running.
    let csv = std::fs::read_to_string(dir.join("results.csv")).expect("results.csv");
    let mut lines: Vec<&str> = csv.lines().collect();
    // index, group, controller.kind, mismatch.mass, ...: the mass is not a number.
    let mut cells: Vec<&str> = lines[2].split(',').collect();
    assert!(lines[0].starts_with("index,group,controller.kind,mismatch.mass,"));
    cells[3] = "heavy";
    let broken = cells.join(",");
    lines[2] = &broken;
    std::fs::write(dir.join("results.csv"), lines.join("\n")).expect("write");
    if h.query_by_label("Open sweep results").is_none() {
        click(&mut h, "Files");
    }
    h.get_by_label("Open sweep results").click();
    h.run_steps(3);
    let error = h.state().sweep.error.clone().expect("an error");
    assert!(error.contains("line 3"), "{error}");
    assert!(
        h.query_by_label_contains("line 3").is_some(),
        "shown in the window"
    );
}

/// The distance plot draws W_c2's distance to the attitude critic's small-angle Riccati weights
/// beside W_c1's: in `attitude-learning` (W_c2 from half the Riccati weights, learning), hovering
/// it reads the distance this test computes from the recorded weights and the Riccati solution.
#[test]
fn the_distance_plot_shows_w_c2_against_its_riccati_weights() {
    use quadsim::control::adp::attitude_riccati_weights;
    let mut h = app("attitude-learning");
    h.state_mut().state.run_to(5.0);
    h.run_steps(3);
    let name = "|W_c2 − W_c2*| / |W_c2*|";
    let s = &h.state().state.scenario;
    let adp = s.controller.adp().expect("the ADP controller");
    let target = attitude_riccati_weights(&s.vehicle, &adp.attitude_critic).expect("Riccati W_c2");
    let title = h
        .get_by_label_contains("Distance to the Riccati weights")
        .rect();
    h.hover_at(egui::pos2(title.left() + 120.0, title.bottom() + 25.0));
    h.run_steps(2);
    let header = h
        .query_by_label_contains("at t = ")
        .expect("a readout while hovering the distance plot")
        .accesskit_node()
        .value()
        .unwrap_or_default();
    let t: f64 = header
        .trim_start_matches("at t = ")
        .trim_end_matches(" s")
        .parse()
        .expect("a time");
    let rec = h.state().state.sim.recording();
    let sample = rec
        .samples
        .iter()
        .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
        .expect("a sample");
    let w = sample.critics.expect("critic weights recorded").w_c2;
    let diff: f64 = w.iter().zip(&target).map(|(a, b)| (a - b) * (a - b)).sum();
    let norm: f64 = target.iter().map(|b| b * b).sum();
    let distance = (diff / norm).sqrt();
    // Started at half the Riccati weights: about 0.5, moving as W_c2 learns.
    assert!(distance > 0.05 && distance < 5.0, "{distance}");
    let value = quadsim::plots::readout_value_text(Some(distance), "");
    assert!(h.query_by_label(name).is_some(), "{name} in the readout");
    assert!(
        h.query_by_label(&value).is_some(),
        "{name} = {value} at t = {} in the readout",
        sample.t
    );
}

/// At a laptop's window size (1280x720) every plot of the default layout is at least as tall as
/// its labels need: the time axis below the data (its tick labels and its title, a row of the axis
/// font each, and 8 points of gaps) and three labelled y ticks (a row each). Six plot groups one
/// above the other left each plot about 50 points, cutting the time axis's labels. Every group's
/// tab is opened in turn (`windy-helix` has all six), with the comparison run on.
#[test]
fn every_plot_of_the_default_layout_at_1280x720_is_as_tall_as_its_labels_need() {
    let mut h = app("windy-helix");
    h.state_mut()
        .state
        .set_ghost(Some(quadsim::app::GhostKind::ObserversToggled));
    h.state_mut().state.run_to(5.0);
    h.run_steps(3);
    let row = h
        .ctx
        .fonts_mut(|f| f.row_height(&egui::FontId::proportional(10.5)))
        .ceil();
    let need = 2.0 * row + 8.0 + 3.0 * row;
    for group in quadsim::app::PlotGroup::ALL {
        show_plots(&mut h, group);
        let shortest = quadsim::plots::smallest_plot_drawn(&h.ctx)
            .unwrap_or_else(|| panic!("{}: no plot drawn", group.title()));
        assert!(
            shortest >= need,
            "{}: a plot {shortest:.0} points tall, its labels need {need:.0}",
            group.title()
        );
    }
}

/// Presses the primary button at `from`, moves to `to` in `steps` frames and releases there.
fn drag(h: &mut Harness<'static, QuadsimApp>, from: egui::Pos2, to: egui::Pos2, shift: bool) {
    let modifiers = egui::Modifiers {
        shift,
        ..Default::default()
    };
    let button = |pos, pressed| egui::Event::PointerButton {
        pos,
        button: egui::PointerButton::Primary,
        pressed,
        modifiers,
    };
    h.input_mut()
        .events
        .push(egui::Event::ModifiersChanged(modifiers));
    h.input_mut().events.push(egui::Event::PointerMoved(from));
    h.run_steps(1);
    h.input_mut().events.push(button(from, true));
    h.run_steps(1);
    let steps = 10;
    for k in 1..=steps {
        let at = from + (to - from) * (k as f32 / steps as f32);
        h.input_mut().events.push(egui::Event::PointerMoved(at));
        h.run_steps(1);
    }
    h.input_mut().events.push(button(to, false));
    h.run_steps(1);
    h.input_mut()
        .events
        .push(egui::Event::ModifiersChanged(egui::Modifiers::default()));
    h.run_steps(1);
}

/// A waypoint's marker dragged in the 3D view moves that waypoint on its horizontal plane (with
/// Shift: its height alone), and the flown path re-solves through it at once.
#[test]
fn dragging_a_waypoint_marker_moves_the_waypoint_and_the_path_resolves() {
    let mut h = app("crazyflie-waypoints");
    h.run_steps(3);
    let waypoints = |h: &Harness<'static, QuadsimApp>| h.state().state.waypoint_positions();
    let before = waypoints(&h);
    let path_before = h.state().state.sim.reference_path(0.0, 12.0, 200);
    let marker = |h: &Harness<'static, QuadsimApp>, i: usize| {
        let rect = h.state().rects.view_3d.expect("the 3D view is shown");
        quadsim::app::layout::waypoint_screen_positions(
            &h.state().state.view.camera,
            rect,
            &waypoints(h),
        )[i]
            .expect("in front of the camera")
    };
    // Waypoint 2 (index 1), 40 points to the right.
    let from = marker(&h, 1);
    drag(&mut h, from, from + egui::vec2(40.0, 0.0), false);
    let after = waypoints(&h);
    let moved = (after[1][0] - before[1][0]).hypot(after[1][1] - before[1][1]);
    assert!(
        moved > 0.05,
        "waypoint 2 moved {moved} m: {:?} -> {:?}",
        before[1],
        after[1]
    );
    assert_eq!(after[1][2], before[1][2], "on its horizontal plane");
    for i in [0, 2, 3, 4] {
        assert_eq!(after[i], before[i], "waypoint {} stays", i + 1);
    }
    // The scenario the app flies has it, and its path goes through it now.
    let path_after = h.state().state.sim.reference_path(0.0, 12.0, 200);
    assert_ne!(path_before, path_after, "the path re-solved");
    // With Shift, only the height changes (dragging up raises it).
    let from = marker(&h, 1);
    drag(&mut h, from, from - egui::vec2(0.0, 30.0), true);
    let raised = waypoints(&h);
    assert!(
        raised[1][2] > after[1][2],
        "{:?} -> {:?}",
        after[1],
        raised[1]
    );
    assert_eq!((raised[1][0], raised[1][1]), (after[1][0], after[1][1]));
    // A drag away from any marker still orbits the camera and moves no waypoint.
    let camera = h.state().state.view.camera;
    let rect = h.state().rects.view_3d.unwrap();
    let empty = rect.left_bottom() + egui::vec2(20.0, -20.0);
    drag(&mut h, empty, empty + egui::vec2(60.0, 0.0), false);
    assert_eq!(waypoints(&h), raised);
    assert_ne!(h.state().state.view.camera, camera, "the camera orbited");
}

#[test]
fn fail_rotor_mid_run_is_an_event_of_the_scenario_and_quadsim_run_replays_the_apps_metrics() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-tests");
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let path = dir.join("failed-rotor.toml");
    let metrics_path = dir.join("failed-rotor-metrics.json");
    let _ = std::fs::remove_file(&path);
    let mut h = app("paper-tracking");
    h.state_mut().state.sim.run_until(1.5).expect("flies");
    let t = h.state().state.time();
    click(&mut h, "Faults");
    h.get_by_label("Fail rotor 2").click();
    h.run_steps(2);
    let event = quadsim::events::Event::Rotor {
        at: t,
        rotor: 2,
        efficiency: 0.0,
    };
    let state = &h.state().state;
    assert_eq!(
        state.scenario.events,
        vec![event.clone()],
        "the event, at the time it was pressed"
    );
    assert_eq!(state.sim.scenario().events, vec![event.clone()]);
    assert!(
        state
            .notice
            .as_ref()
            .is_some_and(|n| n.text.contains("rotor 2 failed")),
        "{:?}",
        state.notice
    );
    // The share link carries it.
    let link = state.share_link().expect("a link");
    let from_link = quadsim::share::scenario_from_url(&link).unwrap().unwrap();
    assert_eq!(from_link.events, vec![event]);
    // The "+" quadrotor cannot fly on three rotors: the app's run stops on a limit.
    let stopped = h.state_mut().state.sim.run_until(40.0);
    assert!(stopped.is_err(), "a failed rotor brings it down");
    // The 3D view shows the failed rotor.
    let frame = h.state().state.scene_frame();
    let efficiency = frame.vehicle.expect("the vehicle").rotor_efficiency;
    assert_eq!(efficiency, Some([1.0, 0.0, 1.0, 1.0]));
    let app_metrics: serde_json::Value =
        serde_json::from_str(&h.state().state.metrics_json().unwrap()).unwrap();
    // Saved from the Files menu, the scenario replays the run in `quadsim run`.
    click(&mut h, "Files");
    h.get_by_label("scenario TOML")
        .set_text_value_accesskit(&path.display().to_string());
    h.run_steps(2);
    h.state_mut().state.save_scenario_file();
    assert!(path.exists(), "saved to {}", path.display());
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .arg("run")
        .arg(&path)
        .arg("--metrics")
        .arg(&metrics_path)
        .arg("-q")
        .output()
        .expect("quadsim runs");
    assert!(!out.status.success(), "it diverges there too");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("diverged at t = "), "{text}");
    let cli_metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&metrics_path).unwrap()).unwrap();
    assert_eq!(cli_metrics, app_metrics, "the app's metrics, bit for bit");
    assert_eq!(cli_metrics["success"], false);
}

#[test]
fn the_faults_menu_pushes_weakens_delays_and_drops_a_payload_as_events() {
    let mut h = app("paper-tracking");
    h.state_mut().state.sim.run_until(1.0).expect("flies");
    // A click in a menu closes it: each fault opens it again.
    let press = |h: &mut Harness<'static, QuadsimApp>, label: &str| {
        if h.query_by_label(label).is_none() {
            click(h, "Faults");
        }
        h.get_by_label(label).click();
        h.run_steps(2);
    };
    press(&mut h, "Set rotor");
    press(&mut h, "Push");
    press(&mut h, "Attach payload");
    press(&mut h, "Set delay");
    let kinds: Vec<&str> = h
        .state()
        .state
        .scenario
        .events
        .iter()
        .map(|e| e.kind())
        .collect();
    assert_eq!(kinds, ["rotor", "push", "payload", "delay"]);
    h.state_mut().state.sim.run_until(1.5).expect("flies on");
    let frame = h.state().state.scene_frame();
    let vehicle = frame.vehicle.expect("the vehicle");
    assert_eq!(vehicle.rotor_efficiency, Some([0.5, 1.0, 1.0, 1.0]));
    assert_eq!(vehicle.payload, Some([0.0, 0.0, -0.05]));
    press(&mut h, "Drop payload");
    h.state_mut().state.sim.run_until(2.0).expect("flies on");
    let frame = h.state().state.scene_frame();
    assert_eq!(frame.vehicle.expect("the vehicle").payload, None, "dropped");
    // The same run from the file: the same bits.
    let s = h.state().state.scenario.clone();
    let mut fresh = quadsim::sim::Simulation::new(&s).expect("builds");
    fresh.run_until(2.0).expect("flies");
    assert_eq!(
        serde_json::to_string(&fresh.metrics()).unwrap(),
        serde_json::to_string(&h.state().state.sim.metrics()).unwrap()
    );
}

#[test]
fn a_benchmark_folder_opens_in_the_sweep_window_with_its_report_and_families() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("app-benchmark");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("tmp dir");
    let suite = dir.join("tiny.toml");
    std::fs::write(
        &suite,
        r#"
name = "tiny"
base = "paper-tracking"
trials = 2
controllers = ["pd", "se3"]
trajectories = ["hover"]
[parameters]
disturbance.kind = "none"
run.duration = 2
run.steady_window_start = 1
[[families]]
name = "force"
intensities = [0, 10]
events = [{ kind = "push", at = 0.5, duration = 1.0 }]
[families.parameters]
"events[0].force[0]" = { per_intensity = 1 }
[[families]]
name = "noise"
intensities = [0, 4]
[families.parameters]
sensors.position = { per_intensity = 0.01 }
"#,
    )
    .unwrap();
    let out = dir.join("out");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .arg("benchmark")
        .arg(&suite)
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .output()
        .expect("quadsim runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut h = app("paper-tracking");
    click(&mut h, "Files");
    h.get_by_label("sweep results folder")
        .set_text_value_accesskit(&out.display().to_string());
    h.run_steps(2);
    h.get_by_label("Open sweep results").click();
    h.run_steps(3);
    h.get_by_label("Benchmark report");
    h.get_by_label_contains("Where each controller's success rate falls below 50 %");
    let shown = |h: &Harness<'static, QuadsimApp>| {
        h.state()
            .sweep
            .opened
            .as_ref()
            .map(|o| o.results.meta.name.clone())
    };
    assert_eq!(shown(&h).as_deref(), Some("tiny-force"), "the first family");
    h.get_by_label("noise").click();
    h.run_steps(3);
    assert_eq!(
        shown(&h).as_deref(),
        Some("tiny-noise"),
        "the family clicked"
    );
    // A trial of a family flies from its folder's sweep file alone, events included.
    let sample = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .arg("sweep")
        .arg(out.join("force").join("sweep.toml"))
        .args(["--sample", "3", "--print"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&sample.stdout);
    assert!(
        text.contains("[[events]]") && text.contains("kind = \"push\""),
        "{text}"
    );
}
