//! The panels of the app: the 3D view, the plot panel, the metrics table and the status bar. Each
//! is a function of the [`AppState`] (or the parts of it it reads); `QuadsimApp::layout_ui` puts
//! them together, for the window and the headless screenshot (`quadsim screenshot`) alike.

use std::sync::Arc;

use eframe::egui::{self, Color32, RichText};

use super::state::AppState;
use super::state::plot_groups::{PlotGroup, PlotGroups};
use super::theme::error_color;
use super::wind_view::{self, Run};
use crate::plots::{self, PlotKind, PlotOptions};
use crate::render::{ScenePaint, scene_ui};
use crate::sim::Metrics;
use crate::telemetry::Channels;

/// One panel of the layout (`quadsim screenshot --view`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// The whole layout.
    All,
    /// The 3D view only.
    Scene,
    /// Critic weights.
    Weights,
    /// Disturbances and estimates.
    Disturbances,
    /// Tracking errors.
    Errors,
    /// PWM and HJB residual.
    Pwm,
    /// Wind and air-relative velocity.
    Wind,
}

type WindPlotFn = fn(&mut egui::Ui, Run<'_>, Option<Run<'_>>, &PlotOptions<'_>);

/// One plot of the plot panel.
#[derive(Clone, Copy)]
pub enum PanelPlot {
    /// A plot of the recording alone ([`crate::plots`]), shown when the run has its channels.
    Telemetry(PlotKind),
    /// A plot of the recording and its scenario ([`wind_view`]).
    Wind(WindPlotFn),
}

/// The rows (two plots each) of the telemetry plots `kinds` that `channels` has.
fn telemetry_rows(kinds: &[PlotKind], channels: &Channels) -> Vec<Vec<PanelPlot>> {
    plots::plot_rows(kinds, channels)
        .into_iter()
        .map(|row| row.into_iter().map(PanelPlot::Telemetry).collect())
        .collect()
}

/// Most points per plotted line (a wide plot on a large screen).
pub const PLOT_MAX_POINTS: usize = 800;
/// Fewest points per plotted line.
pub const PLOT_MIN_POINTS: usize = 100;

/// Points per line for a plot `width_px` pixels wide: one min/max pair (the decimation keeps both
/// extremes of a bucket) per two pixel columns, which is all a line of that width can show, and
/// what keeps a software rasteriser's triangle count in check.
pub fn plot_points_for_width(width_px: f32) -> usize {
    (width_px.max(0.0) as usize).clamp(PLOT_MIN_POINTS, PLOT_MAX_POINTS)
}

/// Whether the steady-window metrics are defined yet: the run has reached the window's start.
fn steady_defined(m: &Metrics) -> bool {
    m.duration > m.steady_window_start
}

/// A metric that has no value yet: "–", with why on hover.
fn undefined_ui(ui: &mut egui::Ui, m: &Metrics) {
    ui.monospace("–").on_hover_text(format!(
        "not defined yet: the steady window starts at t = {:.1} s",
        m.steady_window_start
    ));
}

impl PlotGroups {
    /// The plot rows to draw: each selected group's plots that the run's channels have (no
    /// critic weights or HJB residual for a controller without critics, no measured state without
    /// sensor noise), the wind only when there is wind (`windy`).
    pub fn rows(&self, channels: &Channels, windy: bool) -> Vec<Vec<PanelPlot>> {
        use PlotKind::*;
        let mut rows = Vec::new();
        if self.weights {
            rows.extend(telemetry_rows(
                &[
                    PositionCriticWeights,
                    CriticWeightDistance,
                    AttitudeCriticWeights,
                ],
                channels,
            ));
        }
        if self.disturbances {
            rows.extend(telemetry_rows(
                &[DisturbanceForce, DisturbanceTorque],
                channels,
            ));
        }
        if self.wind && windy {
            rows.push(vec![
                PanelPlot::Wind(wind_view::wind_plot_ui),
                PanelPlot::Wind(wind_view::air_velocity_plot_ui),
            ]);
        }
        if self.states {
            rows.extend(telemetry_rows(
                &[Position, Attitude, MeasurementError],
                channels,
            ));
        }
        if self.errors {
            rows.extend(telemetry_rows(&[PositionError, AttitudeError], channels));
        }
        if self.pwm_hjb {
            rows.extend(telemetry_rows(&[Pwm, HjbResidual], channels));
        }
        rows
    }
}

/// The plot rows of one group that the run's channels have (none: the pane is hidden).
pub fn group_rows(group: PlotGroup, state: &AppState) -> Vec<Vec<PanelPlot>> {
    group.only().rows(
        &state.sim.recording().channels,
        wind_view::has_wind(&state.scenario),
    )
}

/// The plot rows of one panel of `quadsim screenshot --view`.
pub fn view_rows(view: View, state: &AppState) -> Vec<Vec<PanelPlot>> {
    let group = match view {
        View::All | View::Scene => return Vec::new(),
        View::Weights => PlotGroup::Weights,
        View::Disturbances => PlotGroup::Disturbances,
        View::Errors => PlotGroup::Errors,
        View::Pwm => PlotGroup::PwmHjb,
        View::Wind => PlotGroup::Wind,
    };
    group_rows(group, state)
}

/// The 3D view with its camera controls (drag: orbit; right/middle/shift-drag: pan; scroll:
/// zoom), painted for `paint` (`None`: no renderer, a note instead). Returns the view's
/// rectangle.
pub fn scene_panel_ui(
    ui: &mut egui::Ui,
    state: &mut AppState,
    size: egui::Vec2,
    paint: Option<ScenePaint>,
) -> (egui::Rect, Vec<Option<egui::Pos2>>) {
    let frame = state.scene_frame();
    let waypoints = state.waypoint_positions();
    let view = &mut state.view;
    ui.horizontal(|ui| {
        if ui.button("Fit path").on_hover_text("F").clicked() {
            view.fit_pending = true;
        }
        ui.checkbox(&mut view.settings.follow_vehicle, "Follow vehicle");
        ui.weak("path colour = |e₁|");
        if frame.wind.is_some() {
            ui.weak("· cyan arrow: wind");
        }
    });
    if view.fit_pending {
        view.camera.fit(&frame.bounds());
        view.fit_pending = false;
    }
    if view.settings.follow_vehicle
        && let Some(v) = &frame.vehicle
    {
        view.camera.target = v.position;
    }
    let size = egui::vec2(size.x, (size.y - 24.0).max(60.0));
    let response = scene_ui(
        ui,
        egui::Id::unique("main 3d view"),
        size,
        Arc::new(frame),
        view.camera,
        paint.unwrap_or_default(),
    );
    // A drag that starts on a waypoint's marker moves that waypoint: on its horizontal plane,
    // or, with Shift, up and down.
    let marker_px = waypoint_screen_positions(&view.camera, response.rect, &waypoints);
    let pointer = response.interact_pointer_pos();
    if response.drag_started_by(egui::PointerButton::Primary) {
        view.dragging_waypoint = pointer.and_then(|at| {
            marker_px
                .iter()
                .enumerate()
                .filter_map(|(i, p)| p.map(|p| (i, p.distance(at))))
                .filter(|(_, d)| *d <= WAYPOINT_PICK_RADIUS)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(i, _)| i)
        });
    }
    let shift = ui.input(|i| i.modifiers.shift);
    let delta = response.drag_delta();
    let mut moved = None;
    if let Some(i) = view.dragging_waypoint {
        if response.dragged_by(egui::PointerButton::Primary)
            && let (Some(at), Some(w)) = (pointer, waypoints.get(i))
        {
            moved = if shift {
                // Height: a point per 0.2 % of the camera's distance.
                let dz = -f64::from(delta.y) * 0.002 * f64::from(view.camera.distance);
                Some((i, [w[0], w[1], w[2] + dz]))
            } else {
                let rect = response.rect;
                let local = at - rect.min;
                let size = [
                    rect.width().round().max(1.0) as u32,
                    rect.height().round().max(1.0) as u32,
                ];
                view.camera
                    .world_on_plane_z([local.x, local.y], size, w[2] as f32)
                    .map(|p| (i, [f64::from(p[0]), f64::from(p[1]), w[2]]))
            };
        }
        if response.drag_stopped() || !response.dragged() {
            view.dragging_waypoint = None;
        }
    }
    let dragging_waypoint = moved.is_some() || view.dragging_waypoint.is_some();
    let pan = !dragging_waypoint
        && (response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary) && shift));
    if dragging_waypoint {
        // The drag moves the waypoint, not the camera.
    } else if pan {
        let ppp = ui.ctx().pixels_per_point();
        view.camera
            .pan(delta.x * ppp, delta.y * ppp, response.rect.height() * ppp);
        view.settings.follow_vehicle = false;
    } else if response.dragged_by(egui::PointerButton::Primary) {
        view.camera.orbit(-delta.x * 0.008, delta.y * 0.008);
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            view.camera.zoom((-scroll * 0.003).exp());
        }
    }
    // The waypoints' numbers beside their markers.
    if !waypoints.is_empty() {
        let rect = response.rect;
        for (i, p) in marker_px.iter().enumerate() {
            if let Some(p) = p {
                let at = *p + egui::vec2(6.0, -6.0);
                if rect.contains(at) {
                    ui.painter().text(
                        at,
                        egui::Align2::LEFT_BOTTOM,
                        format!("{}", i + 1),
                        egui::FontId::proportional(13.0),
                        Color32::from_rgb(250, 184, 38),
                    );
                }
            }
        }
    }
    if paint.is_none() {
        ui.painter().text(
            response.rect.center(),
            egui::Align2::CENTER_CENTER,
            "3D view needs the wgpu renderer",
            egui::FontId::proportional(14.0),
            Color32::GRAY,
        );
    }
    if let Some((i, p)) = moved {
        state.move_waypoint(i, p);
    }
    (response.rect, marker_px)
}

/// How near (points) a drag must start to a waypoint's marker to move it.
pub const WAYPOINT_PICK_RADIUS: f32 = 12.0;

/// Where each waypoint sits on the 3D view's rectangle `rect` (points; `None`: behind the
/// camera), as the view draws them.
pub fn waypoint_screen_positions(
    camera: &crate::render::OrbitCamera,
    rect: egui::Rect,
    waypoints: &[[f64; 3]],
) -> Vec<Option<egui::Pos2>> {
    let size = [
        rect.width().round().max(1.0) as u32,
        rect.height().round().max(1.0) as u32,
    ];
    waypoints
        .iter()
        .map(|p| {
            camera
                .pixel_from_world([p[0] as f32, p[1] as f32, p[2] as f32], size)
                .map(|[x, y]| rect.min + egui::vec2(x, y))
        })
        .collect()
}

fn plot_options(state: &AppState, height: f32, width_px: f32) -> PlotOptions<'_> {
    // While playing live, the plots advance about a pixel at a time (see
    // `PlotOptions::time_step`): of the sliding window, or of the whole run's horizon.
    let controls = &state.controls;
    let span = (controls.window.seconds()).unwrap_or(state.scenario.run.duration);
    let time_step = (controls.playing && controls.cursor_t.is_none())
        .then(|| span / f64::from(width_px.max(1.0)));
    PlotOptions {
        w_c1_optimal: state.sim.riccati_w_c1(),
        w_c2_optimal: state.sim.riccati_w_c2(),
        ghost: state.comparison_recording(),
        cursor_t: Some(state.view_time()),
        time_step,
        window_s: controls.window.seconds(),
        max_points: plot_points_for_width(width_px),
        height,
        link_group: Some(egui::Id::unique("quadsim time axis")),
        show_legend: height >= 200.0,
        ..Default::default()
    }
}

/// `rows` of plots in two columns, fitted to `avail_h` points.
pub fn plot_rows_ui(ui: &mut egui::Ui, state: &AppState, rows: &[Vec<PanelPlot>], avail_h: f32) {
    if rows.is_empty() {
        ui.weak("no plots selected");
        return;
    }
    // Title and spacing take about 26 points per row; a plot never gets less than its labels
    // need (a pane too short for its rows scrolls).
    let h = (avail_h / rows.len() as f32 - 26.0).max(plots::min_plot_height(ui));
    // Two columns.
    let width_px = 0.5 * ui.available_width() * ui.ctx().pixels_per_point();
    let opts = plot_options(state, h, width_px);
    let rec = state.sim.recording();
    let run = Run {
        recording: rec,
        scenario: &state.scenario,
    };
    let ghost = state.ghost.as_ref().map(|g| Run {
        recording: g.sim.recording(),
        scenario: &g.scenario,
    });
    for row in rows {
        ui.columns(2, |cols| {
            for (col, plot) in cols.iter_mut().zip(row) {
                match plot {
                    PanelPlot::Telemetry(kind) => kind.ui(col, rec, &opts),
                    PanelPlot::Wind(f) => f(col, run, ghost, &opts),
                }
            }
        });
    }
}

/// Both runs' metrics side by side.
pub fn metrics_ui(ui: &mut egui::Ui, state: &AppState) {
    let m = state.sim.metrics();
    let g = state
        .ghost
        .as_ref()
        .map(|g| (g.kind.label(), g.sim.metrics(), g));
    ui.horizontal_wrapped(|ui| {
        ui.weak(format!("steady window t ≥ {:.0} s", m.steady_window_start));
        if let Some((label, ..)) = &g {
            ui.weak(format!("· comparison: {label} (dashed in the plots)"));
        }
    });
    let e_now = state.sim.latest().position_error_norm();
    // (label, value, whether it is a steady-window metric: undefined before the window starts)
    type Row = (&'static str, fn(&Metrics) -> String, bool);
    let rows: [Row; 6] = [
        ("steady RMS e [mm]", |m| mm3(m.position_rms_steady), true),
        (
            "steady max |e| [mm]",
            |m| mm3(m.position_max_abs_steady),
            true,
        ),
        ("RMS e, all t [mm]", |m| mm3(m.position_rms), false),
        (
            "steady yaw RMS [deg]",
            |m| format!("{:.3}", m.yaw_rms_steady.to_degrees()),
            true,
        ),
        (
            "d_p est. RMS err [N]",
            |m| {
                let v = m.d_p_estimation_rms;
                format!("{:.2}, {:.2}, {:.2}", v[0], v[1], v[2])
            },
            false,
        ),
        (
            "PWM saturated [%]",
            |m| format!("{:.2}", 100.0 * m.saturated_fraction),
            false,
        ),
    ];
    let cell = |ui: &mut egui::Ui, m: &Metrics, f: fn(&Metrics) -> String, steady: bool| {
        if steady && !steady_defined(m) {
            undefined_ui(ui, m);
        } else {
            ui.monospace(f(m));
        }
    };
    egui::Grid::new("metrics")
        .striped(true)
        .spacing([10.0, 2.0])
        .num_columns(3)
        .show(ui, |ui| {
            ui.label("");
            ui.label(RichText::new("this run").strong());
            // The comparison's kind is in the line above: a short header keeps the column narrow.
            if let Some((label, ..)) = &g {
                ui.label(RichText::new("comparison").strong())
                    .on_hover_text(format!("the comparison run: {label}"));
            }
            ui.end_row();
            ui.label("|e₁| now [mm]");
            ui.monospace(format!("{:.2}", 1e3 * e_now));
            if let Some((_, _, run)) = &g {
                ui.monospace(format!(
                    "{:.2}",
                    1e3 * run.sim.latest().position_error_norm()
                ));
            }
            ui.end_row();
            for (name, f, steady) in rows {
                ui.label(name);
                cell(ui, &m, f, steady);
                if let Some((_, gm, _)) = &g {
                    cell(ui, gm, f, steady);
                }
                ui.end_row();
            }
        });
    if let Some((_, _, run)) = &g
        && let Some(e) = run.sim.failure()
    {
        ui.label(
            RichText::new(format!("comparison run stopped: {e}"))
                .color(error_color(ui.visuals()))
                .small(),
        );
    }
}

/// Sim time, real-time factor, metrics, learning phase and the last notice.
pub fn status_bar_ui(ui: &mut egui::Ui, state: &mut AppState) {
    ui.horizontal_wrapped(|ui| {
        let t = state.sim.time();
        ui.monospace(format!(
            "t = {t:7.2} / {:.0} s",
            state.scenario.run.duration
        ));
        ui.separator();
        let rtf = if state.controls.playing || state.controls.run_target.is_some() {
            format!("{:.2}× real time", state.controls.rtf)
        } else {
            "paused".to_string()
        };
        ui.monospace(rtf)
            .on_hover_text(if state.controls.budget_limited {
                "limited by the per-frame step budget"
            } else {
                "simulated seconds per wall second"
            });
        ui.separator();
        let m = state.sim.metrics();
        ui.monospace(format!(
            "|e₁| {:.2} mm · steady RMS",
            1e3 * state.sim.latest().position_error_norm(),
        ));
        if steady_defined(&m) {
            ui.monospace(format!("{} mm", mm3(m.position_rms_steady)));
        } else {
            undefined_ui(ui, &m);
        }
        ui.separator();
        ui.label(format!("phase: {}", state.learning_phase()));
        if let Some(e) = state.sim.failure() {
            ui.separator();
            ui.label(RichText::new(format!("stopped: {e}")).color(error_color(ui.visuals())));
        } else if let Some(n) = &state.notice {
            ui.separator();
            let color = if n.error {
                error_color(ui.visuals())
            } else {
                ui.visuals().weak_text_color()
            };
            ui.label(RichText::new(&n.text).color(color));
        }
    });
}

fn mm3(v: [f64; 3]) -> String {
    format!("{:.1}, {:.1}, {:.1}", 1e3 * v[0], 1e3 * v[1], 1e3 * v[2])
}
