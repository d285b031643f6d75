//! The tuning panel: every scenario parameter, grouped as the scenario file is. Entries edit the
//! draft scenario; out-of-range values are shown with their reason beside the field and refused
//! (the simulation keeps its last good value). Valid changes apply live; the few that need a
//! reset (initial state, initial weights, weights file) are listed with a button.

use std::collections::BTreeMap;

use eframe::egui::{self, Color32, RichText};

use super::QuadsimApp;
use crate::control::adp::{CriticConfig, WeightInit};
use crate::disturbance::{DisturbanceSpec, SineTerm};
use crate::reference::{ReferenceSpec, YawProfile};

const ERROR_COLOR: Color32 = Color32::from_rgb(255, 110, 100);
const RESET_COLOR: Color32 = Color32::from_rgb(240, 190, 80);

/// Draws labelled fields in a three-column grid (label, value, message).
struct Fields<'a> {
    errors: &'a BTreeMap<String, String>,
}

impl Fields<'_> {
    fn messages(&self, path: &str) -> Vec<&str> {
        let bracket = format!("{path}[");
        let colon = format!("{path}:");
        self.errors
            .iter()
            .filter(|(k, _)| *k == path || k.starts_with(&bracket) || k.starts_with(&colon))
            .map(|(_, v)| v.as_str())
            .collect()
    }

    fn message_ui(&self, ui: &mut egui::Ui, path: &str) {
        let msgs = self.messages(path);
        if msgs.is_empty() {
            ui.label("");
        } else {
            ui.add(
                egui::Label::new(RichText::new(msgs.join("; ")).color(ERROR_COLOR).small()).wrap(),
            );
        }
    }

    fn row_label(&self, ui: &mut egui::Ui, label: &str, path: &str) -> egui::Response {
        let invalid = !self.messages(path).is_empty();
        let text = if invalid {
            RichText::new(label).color(ERROR_COLOR)
        } else {
            RichText::new(label)
        };
        ui.label(text).on_hover_text(path)
    }

    /// A number field; any value may be typed, the check happens on the whole scenario.
    fn num(&self, ui: &mut egui::Ui, label: &str, path: &str, v: &mut f64, speed: f64) {
        let l = self.row_label(ui, label, path);
        ui.add(egui::DragValue::new(v).speed(speed).max_decimals(6))
            .labelled_by(l.id);
        self.message_ui(ui, path);
        ui.end_row();
    }

    fn vec<const N: usize>(
        &self,
        ui: &mut egui::Ui,
        label: &str,
        path: &str,
        v: &mut [f64; N],
        speed: f64,
    ) {
        let l = self.row_label(ui, label, path);
        ui.horizontal(|ui| {
            for x in v.iter_mut() {
                ui.add(egui::DragValue::new(x).speed(speed).max_decimals(6))
                    .labelled_by(l.id);
            }
        });
        self.message_ui(ui, path);
        ui.end_row();
    }

    fn flag(&self, ui: &mut egui::Ui, label: &str, path: &str, v: &mut bool, text: &str) {
        self.row_label(ui, label, path);
        ui.checkbox(v, text);
        ui.label("");
        ui.end_row();
    }

    fn opt_num(
        &self,
        ui: &mut egui::Ui,
        label: &str,
        path: &str,
        v: &mut Option<f64>,
        default: f64,
        speed: f64,
    ) {
        let l = self.row_label(ui, label, path);
        ui.horizontal(|ui| {
            let mut on = v.is_some();
            if ui.checkbox(&mut on, "").labelled_by(l.id).changed() {
                *v = on.then_some(default);
            }
            if let Some(x) = v {
                ui.add(egui::DragValue::new(x).speed(speed).max_decimals(6))
                    .labelled_by(l.id);
            } else {
                ui.weak("off");
            }
        });
        self.message_ui(ui, path);
        ui.end_row();
    }
}

fn grid_ui(ui: &mut egui::Ui, id: &str, add: impl FnOnce(&mut egui::Ui)) {
    egui::Grid::new(id)
        .num_columns(3)
        .spacing([8.0, 3.0])
        .min_col_width(20.0)
        .show(ui, add);
}

fn section(title: &str, open: bool) -> egui::CollapsingHeader {
    egui::CollapsingHeader::new(RichText::new(title).strong()).default_open(open)
}

fn reference_kind(r: &ReferenceSpec) -> &'static str {
    match r {
        ReferenceSpec::Helix { .. } => "helix",
        ReferenceSpec::Hover { .. } => "hover",
        ReferenceSpec::Circle { .. } => "circle",
        ReferenceSpec::Lissajous { .. } => "lissajous",
    }
}

fn default_reference(kind: &str) -> ReferenceSpec {
    match kind {
        "hover" => ReferenceSpec::Hover {
            position: [0.0, 0.0, 1.0],
            yaw: YawProfile::default(),
        },
        "circle" => ReferenceSpec::Circle {
            center: [0.0, 0.0, 1.0],
            radius: 0.5,
            omega: 0.5,
            yaw: YawProfile::default(),
        },
        "lissajous" => ReferenceSpec::Lissajous {
            center: [0.0, 0.0, 1.0],
            amplitude: [1.0, 0.5, 0.0],
            omega: [0.5, 1.0, 0.0],
            phase: [0.0; 3],
            yaw: YawProfile::default(),
        },
        _ => ReferenceSpec::paper_helix(),
    }
}

fn disturbance_kind(d: &DisturbanceSpec) -> &'static str {
    match d {
        DisturbanceSpec::None => "none",
        DisturbanceSpec::Constant { .. } => "constant",
        DisturbanceSpec::Paper { .. } => "paper",
        DisturbanceSpec::Sinusoids { .. } => "sinusoids",
    }
}

fn default_disturbance(kind: &str) -> DisturbanceSpec {
    // The schema's own defaults (the paper's coefficients for "paper").
    toml::from_str(&format!("kind = \"{kind}\"")).unwrap_or(DisturbanceSpec::None)
}

fn yaw_ui(f: &Fields<'_>, ui: &mut egui::Ui, yaw: &mut YawProfile) {
    f.num(
        ui,
        "yaw ψ_d(0) [rad]",
        "reference.yaw.value",
        &mut yaw.value,
        0.01,
    );
    f.num(
        ui,
        "yaw rate [rad/s]",
        "reference.yaw.rate",
        &mut yaw.rate,
        0.01,
    );
}

fn critic_ui(f: &Fields<'_>, ui: &mut egui::Ui, name: &str, c: &mut CriticConfig) {
    let p = format!("controller.{name}");
    f.vec(ui, "Q diagonal", &format!("{p}.q"), &mut c.q, 0.1);
    f.vec(ui, "R diagonal", &format!("{p}.r"), &mut c.r, 0.05);
    f.num(
        ui,
        "α₁ (gradient rate)",
        &format!("{p}.alpha_1"),
        &mut c.alpha_1,
        0.01,
    );
    f.num(
        ui,
        "α₂ (stabilising rate)",
        &format!("{p}.alpha_2"),
        &mut c.alpha_2,
        0.001,
    );
    let mut freeze = !c.learn;
    f.flag(
        ui,
        "freeze weights",
        &format!("{p}.learn"),
        &mut freeze,
        "frozen",
    );
    c.learn = !freeze;
    f.opt_num(
        ui,
        "weight floor",
        &format!("{p}.weight_floor"),
        &mut c.weight_floor,
        0.1,
        0.01,
    );
    let l = f.row_label(
        ui,
        "initial weights (reset)",
        &format!("{p}.initial_weights"),
    );
    ui.horizontal(|ui| {
        let mut riccati = matches!(c.initial_weights, WeightInit::Riccati);
        let was = riccati;
        ui.checkbox(&mut riccati, "Riccati").labelled_by(l.id);
        if riccati != was {
            c.initial_weights = if riccati {
                WeightInit::Riccati
            } else {
                WeightInit::Uniform(1.0)
            };
        }
        match &mut c.initial_weights {
            WeightInit::Uniform(v) => {
                ui.add(egui::DragValue::new(v).speed(0.1)).labelled_by(l.id);
            }
            WeightInit::Values(v) => {
                ui.weak(format!("{} explicit values", v.len()));
            }
            WeightInit::RiccatiTimes(k) => {
                ui.weak(format!("{k} x Riccati"));
            }
            WeightInit::Riccati => {}
        }
    });
    f.message_ui(ui, &format!("{p}.initial_weights"));
    ui.end_row();
}

impl QuadsimApp {
    /// The whole tuning panel (in a scroll area).
    pub fn tuning_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.heading("Tuning");
            ui.weak(&self.draft.name);
        });
        if !self.field_errors.is_empty() {
            ui.label(
                RichText::new(format!(
                    "{} value(s) refused: the simulation keeps the last good values",
                    self.field_errors.len()
                ))
                .color(ERROR_COLOR),
            );
            if let Some(msg) = self.field_errors.get("scenario") {
                ui.label(RichText::new(msg).color(ERROR_COLOR).small());
            }
            if ui.button("Revert to the running values").clicked() {
                self.draft = self.scenario.clone();
            }
        }
        if !self.pending_reset.is_empty() {
            ui.horizontal_wrapped(|ui| {
                ui.label(
                    RichText::new(format!(
                        "Takes effect after a reset: {}",
                        self.pending_reset.join(", ")
                    ))
                    .color(RESET_COLOR),
                );
                if ui.button("Reset now").clicked() {
                    self.reset();
                }
            });
        }
        ui.weak("Changes apply live; (reset) marks fields that only apply after a reset.");
        ui.separator();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| self.tuning_fields_ui(ui));
    }

    fn tuning_fields_ui(&mut self, ui: &mut egui::Ui) {
        let errors = self.field_errors.clone();
        let f = Fields { errors: &errors };
        let d = &mut self.draft;

        section("Vehicle", false).show(ui, |ui| {
            grid_ui(ui, "vehicle", |ui| {
                let v = &mut d.vehicle;
                f.num(ui, "mass m [kg]", "vehicle.mass", &mut v.mass, 0.01);
                f.num(
                    ui,
                    "gravity g [m/s²]",
                    "vehicle.gravity",
                    &mut v.gravity,
                    0.01,
                );
                f.num(
                    ui,
                    "arm length l [m]",
                    "vehicle.arm_length",
                    &mut v.arm_length,
                    0.005,
                );
                f.num(ui, "lift K_t [N]", "vehicle.k_t", &mut v.k_t, 0.1);
                f.num(ui, "reaction K_o [N·m]", "vehicle.k_o", &mut v.k_o, 0.01);
                f.vec(
                    ui,
                    "inertia I [kg·m²]",
                    "vehicle.inertia",
                    &mut v.inertia,
                    0.001,
                );
                f.vec(ui, "drag k [N·s/m]", "vehicle.drag", &mut v.drag, 0.001);
                f.opt_num(
                    ui,
                    "motor bandwidth [rad/s]",
                    "vehicle.motor_bandwidth",
                    &mut v.motor_bandwidth,
                    50.0,
                    1.0,
                );
            });
        });
        section("Initial state (reset)", false).show(ui, |ui| {
            grid_ui(ui, "initial", |ui| {
                let i = &mut d.initial;
                f.vec(
                    ui,
                    "position [m]",
                    "initial.position",
                    &mut i.position,
                    0.01,
                );
                f.vec(
                    ui,
                    "velocity [m/s]",
                    "initial.velocity",
                    &mut i.velocity,
                    0.01,
                );
                f.vec(
                    ui,
                    "attitude Θ [rad]",
                    "initial.attitude",
                    &mut i.attitude,
                    0.01,
                );
                f.vec(
                    ui,
                    "body rates ω [rad/s]",
                    "initial.body_rates",
                    &mut i.body_rates,
                    0.01,
                );
            });
        });
        section("Reference", true).show(ui, |ui| {
            let kinds = ["helix", "hover", "circle", "lissajous"];
            if let Some(kind) =
                kind_combo(ui, "reference type", reference_kind(&d.reference), &kinds)
            {
                d.reference = default_reference(kind);
            }
            grid_ui(ui, "reference", |ui| match &mut d.reference {
                ReferenceSpec::Helix {
                    radius,
                    omega,
                    climb_rate,
                    z0,
                    center,
                    yaw,
                } => {
                    f.num(ui, "radius r [m]", "reference.radius", radius, 0.01);
                    f.num(ui, "angular rate ω [rad/s]", "reference.omega", omega, 0.01);
                    f.num(
                        ui,
                        "climb rate [m/s]",
                        "reference.climb_rate",
                        climb_rate,
                        0.005,
                    );
                    f.num(ui, "height z₀ [m]", "reference.z0", z0, 0.01);
                    f.vec(ui, "centre [m]", "reference.center", center, 0.01);
                    yaw_ui(&f, ui, yaw);
                }
                ReferenceSpec::Hover { position, yaw } => {
                    f.vec(ui, "position [m]", "reference.position", position, 0.01);
                    yaw_ui(&f, ui, yaw);
                }
                ReferenceSpec::Circle {
                    center,
                    radius,
                    omega,
                    yaw,
                } => {
                    f.vec(ui, "centre [m]", "reference.center", center, 0.01);
                    f.num(ui, "radius [m]", "reference.radius", radius, 0.01);
                    f.num(ui, "angular rate [rad/s]", "reference.omega", omega, 0.01);
                    yaw_ui(&f, ui, yaw);
                }
                ReferenceSpec::Lissajous {
                    center,
                    amplitude,
                    omega,
                    phase,
                    yaw,
                } => {
                    f.vec(ui, "centre [m]", "reference.center", center, 0.01);
                    f.vec(ui, "amplitude [m]", "reference.amplitude", amplitude, 0.01);
                    f.vec(ui, "ω [rad/s]", "reference.omega", omega, 0.01);
                    f.vec(ui, "phase [rad]", "reference.phase", phase, 0.01);
                    yaw_ui(&f, ui, yaw);
                }
            });
        });
        section("Disturbances", true).show(ui, |ui| {
            let kinds = ["none", "constant", "paper", "sinusoids"];
            let current = disturbance_kind(&d.disturbance);
            if let Some(kind) = kind_combo(ui, "disturbance", current, &kinds) {
                d.disturbance = default_disturbance(kind);
            }
            grid_ui(ui, "disturbance", |ui| match &mut d.disturbance {
                DisturbanceSpec::None => {
                    ui.weak("off");
                    ui.end_row();
                }
                DisturbanceSpec::Constant { force, torque } => {
                    f.vec(ui, "force d_p [N]", "disturbance.force", force, 0.01);
                    f.vec(ui, "torque d_a [N·m]", "disturbance.torque", torque, 0.001);
                }
                DisturbanceSpec::Paper {
                    force_bias,
                    force_amplitude,
                    torque_bias,
                    torque_amplitude,
                    time_scale,
                } => {
                    f.vec(
                        ui,
                        "force bias [N]",
                        "disturbance.force_bias",
                        force_bias,
                        0.01,
                    );
                    f.num(
                        ui,
                        "force amplitude [N]",
                        "disturbance.force_amplitude",
                        force_amplitude,
                        0.01,
                    );
                    f.vec(
                        ui,
                        "torque bias [N·m]",
                        "disturbance.torque_bias",
                        torque_bias,
                        0.001,
                    );
                    f.num(
                        ui,
                        "torque amplitude [N·m]",
                        "disturbance.torque_amplitude",
                        torque_amplitude,
                        0.001,
                    );
                    f.num(ui, "time scale", "disturbance.time_scale", time_scale, 0.01);
                }
                DisturbanceSpec::Sinusoids {
                    force_bias,
                    force_terms,
                    torque_bias,
                    torque_terms,
                } => {
                    f.vec(
                        ui,
                        "force bias [N]",
                        "disturbance.force_bias",
                        force_bias,
                        0.01,
                    );
                    sine_terms_ui(&f, ui, "force_terms", force_terms);
                    f.vec(
                        ui,
                        "torque bias [N·m]",
                        "disturbance.torque_bias",
                        torque_bias,
                        0.001,
                    );
                    sine_terms_ui(&f, ui, "torque_terms", torque_terms);
                }
            });
        });
        section("Observers", true).show(ui, |ui| {
            grid_ui(ui, "observers", |ui| {
                let o = &mut d.controller.observers;
                f.flag(
                    ui,
                    "observers",
                    "controller.observers.enabled",
                    &mut o.enabled,
                    "on",
                );
                f.num(
                    ui,
                    "position gain l₁",
                    "controller.observers.position_gain",
                    &mut o.position_gain,
                    0.5,
                );
                f.num(
                    ui,
                    "attitude gain l₂",
                    "controller.observers.attitude_gain",
                    &mut o.attitude_gain,
                    0.1,
                );
            });
        });
        section("Critics", true).show(ui, |ui| {
            grid_ui(ui, "critics", |ui| {
                let c = &mut d.controller;
                f.flag(
                    ui,
                    "learning",
                    "controller.learning",
                    &mut c.learning,
                    "weight updates on",
                );
                f.num(
                    ui,
                    "α₃ (switch, eq. 46)",
                    "controller.alpha_3",
                    &mut c.alpha_3,
                    0.001,
                );
            });
            ui.label(RichText::new("Position critic (eqs. 74–76)").italics());
            grid_ui(ui, "position critic", |ui| {
                critic_ui(&f, ui, "position_critic", &mut d.controller.position_critic);
            });
            ui.label(RichText::new("Attitude critic (eqs. 88–90)").italics());
            grid_ui(ui, "attitude critic", |ui| {
                critic_ui(&f, ui, "attitude_critic", &mut d.controller.attitude_critic);
            });
            ui.horizontal(|ui| {
                let l = ui.label("weights file (reset)");
                let mut text = d.controller.weights_file.clone().unwrap_or_default();
                if ui
                    .add(
                        egui::TextEdit::singleline(&mut text)
                            .desired_width(150.0)
                            .hint_text("none"),
                    )
                    .labelled_by(l.id)
                    .changed()
                {
                    d.controller.weights_file =
                        (!text.trim().is_empty()).then(|| text.trim().to_string());
                }
            });
            f.message_ui(ui, "controller.weights_file");
        });
        section("Probing signal", false).show(ui, |ui| {
            grid_ui(ui, "probing", |ui| {
                let p = &mut d.controller.probing;
                f.flag(
                    ui,
                    "probing",
                    "controller.probing.enabled",
                    &mut p.enabled,
                    "on (while learning)",
                );
                f.num(
                    ui,
                    "force amplitude [N]",
                    "controller.probing.force_amplitude",
                    &mut p.force_amplitude,
                    0.01,
                );
                f.num(
                    ui,
                    "torque amplitude [N·m]",
                    "controller.probing.torque_amplitude",
                    &mut p.torque_amplitude,
                    0.001,
                );
                let l = f.row_label(ui, "sinusoids", "controller.probing.sinusoids");
                ui.add(egui::DragValue::new(&mut p.sinusoids))
                    .labelled_by(l.id);
                f.message_ui(ui, "controller.probing.sinusoids");
                ui.end_row();
                f.num(
                    ui,
                    "min frequency [rad/s]",
                    "controller.probing.min_frequency",
                    &mut p.min_frequency,
                    0.01,
                );
                f.num(
                    ui,
                    "max frequency [rad/s]",
                    "controller.probing.max_frequency",
                    &mut p.max_frequency,
                    0.1,
                );
                f.num(
                    ui,
                    "decay time [s]",
                    "controller.probing.decay_time",
                    &mut p.decay_time,
                    0.1,
                );
                f.num(
                    ui,
                    "duration [s]",
                    "controller.probing.duration",
                    &mut p.duration,
                    0.5,
                );
            });
        });
        section("Command filter", false).show(ui, |ui| {
            grid_ui(ui, "command filter", |ui| {
                let c = &mut d.controller.command_filter;
                f.num(
                    ui,
                    "natural frequency [rad/s]",
                    "controller.command_filter.natural_frequency",
                    &mut c.natural_frequency,
                    0.1,
                );
                f.num(
                    ui,
                    "damping ζ",
                    "controller.command_filter.damping",
                    &mut c.damping,
                    0.01,
                );
                f.num(
                    ui,
                    "max tilt [rad]",
                    "controller.command_filter.max_tilt",
                    &mut c.max_tilt,
                    0.01,
                );
            });
        });
        section("Integrator and run", false).show(ui, |ui| {
            grid_ui(ui, "integrator", |ui| {
                f.num(
                    ui,
                    "step dt [s]",
                    "integrator.dt",
                    &mut d.integrator.dt,
                    0.0001,
                );
                f.opt_num(
                    ui,
                    "controller rate [Hz] (reset)",
                    "integrator.controller_rate",
                    &mut d.integrator.controller_rate,
                    500.0,
                    1.0,
                );
                f.num(ui, "horizon [s]", "run.duration", &mut d.run.duration, 1.0);
                f.num(
                    ui,
                    "record rate [Hz]",
                    "run.record_rate",
                    &mut d.run.record_rate,
                    1.0,
                );
            });
        });
        section("Limits", false).show(ui, |ui| {
            grid_ui(ui, "limits", |ui| {
                let l = &mut d.limits;
                f.num(
                    ui,
                    "max tilt [rad]",
                    "limits.max_tilt",
                    &mut l.max_tilt,
                    0.01,
                );
                f.num(
                    ui,
                    "max position error [m]",
                    "limits.max_position_error",
                    &mut l.max_position_error,
                    0.1,
                );
                f.num(
                    ui,
                    "max body rate [rad/s]",
                    "limits.max_body_rate",
                    &mut l.max_body_rate,
                    0.1,
                );
                f.num(
                    ui,
                    "max controller state",
                    "limits.max_controller_state",
                    &mut l.max_controller_state,
                    10.0,
                );
            });
        });
    }
}

fn sine_terms_ui(f: &Fields<'_>, ui: &mut egui::Ui, name: &str, terms: &mut Vec<SineTerm>) {
    let path = format!("disturbance.{name}");
    let mut remove = None;
    for (k, t) in terms.iter_mut().enumerate() {
        let p = format!("{path}[{k}]");
        let l = f.row_label(ui, &format!("{name}[{k}] axis, A, ω, φ"), &p);
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut t.axis).range(0..=2))
                .labelled_by(l.id);
            ui.add(egui::DragValue::new(&mut t.amplitude).speed(0.01))
                .labelled_by(l.id);
            ui.add(egui::DragValue::new(&mut t.omega).speed(0.01))
                .labelled_by(l.id);
            ui.add(egui::DragValue::new(&mut t.phase).speed(0.01))
                .labelled_by(l.id);
            if ui
                .small_button("x")
                .on_hover_text("remove this term")
                .clicked()
            {
                remove = Some(k);
            }
        });
        f.message_ui(ui, &p);
        ui.end_row();
    }
    if let Some(k) = remove {
        terms.remove(k);
    }
    ui.label("");
    if ui.small_button(format!("+ {name}")).clicked() {
        terms.push(SineTerm {
            axis: 0,
            amplitude: 0.1,
            omega: 1.0,
            phase: 0.0,
        });
    }
    ui.label("");
    ui.end_row();
}

/// A combo box choosing one of `kinds` (currently `current`); the new kind when it changed.
fn kind_combo(
    ui: &mut egui::Ui,
    label: &str,
    current: &'static str,
    kinds: &[&'static str],
) -> Option<&'static str> {
    let mut kind = current;
    egui::ComboBox::from_label(label)
        .selected_text(current)
        .show_ui(ui, |ui| {
            for k in kinds {
                ui.selectable_value(&mut kind, *k, *k);
            }
        });
    (kind != current).then_some(kind)
}
