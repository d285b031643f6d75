//! A stand-in for `crate::app::QuadsimApp` while that is being written: a toy first-order
//! "tracking error" with the same controls, state publishing and share links, so that the browser
//! entry, the build and the browser tests can be developed and checked now. It goes away once the
//! real app is wired into [`super::start_inner`].

use eframe::egui;
use serde::Deserialize;

use super::WebStart;
use crate::web_state::{CssRect, PublishedState};

/// The toy scenario (TOML), shaped like the real one where the tests touch it: `name`, `gain`
/// (1/s), `disturbance` (m/s) and `[run] duration` (s).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ToyScenario {
    name: String,
    gain: f64,
    disturbance: f64,
    run: ToyRun,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ToyRun {
    duration: f64,
}

impl Default for ToyScenario {
    fn default() -> Self {
        Self {
            name: "default".into(),
            gain: 1.5,
            disturbance: 0.4,
            run: ToyRun { duration: 30.0 },
        }
    }
}

impl ToyScenario {
    fn to_toml(&self) -> String {
        format!(
            "name = {:?}\ngain = {:?}\ndisturbance = {:?}\n\n[run]\nduration = {:?}\n",
            self.name, self.gain, self.disturbance, self.run.duration
        )
    }
}

const DT: f64 = 0.01;
/// Steps per second of wall time (real time).
const STEPS_PER_SECOND: f64 = 100.0;
/// At most this many steps per frame, so a slow frame never stalls the page.
const MAX_STEPS_PER_FRAME: u32 = 20;
/// Colours of the reference path and the flown path in the view: the browser test looks for them.
const REFERENCE_COLOR: egui::Color32 = egui::Color32::from_rgb(255, 140, 0);
const FLOWN_COLOR: egui::Color32 = egui::Color32::from_rgb(0, 200, 255);

/// Stand-in app (see the module documentation).
pub struct PlaceholderWebApp {
    start: WebStart,
    scenario: ToyScenario,
    error: Option<String>,
    t: f64,
    err: f64,
    running: bool,
    observers: bool,
    sum_sq_steady: f64,
    n_steady: u64,
    frame: u64,
    step_debt: f64,
    last_time: Option<f64>,
    backend: String,
    link: String,
}

impl PlaceholderWebApp {
    pub fn new(cc: &eframe::CreationContext<'_>, start: WebStart) -> Self {
        let mut error = start.link_error.clone();
        let scenario = match &start.scenario_toml {
            None => ToyScenario::default(),
            Some(text) => match toml::from_str::<ToyScenario>(text) {
                Ok(s)
                    if s.run.duration.is_finite()
                        && s.run.duration > 0.0
                        && s.gain.is_finite()
                        && s.disturbance.is_finite() =>
                {
                    s
                }
                Ok(_) => {
                    error = Some("This link's scenario has invalid numbers. Running the default scenario instead.".into());
                    ToyScenario::default()
                }
                Err(e) => {
                    error = Some(format!(
                        "This link's scenario is not a valid scenario: {}. Running the default scenario instead.",
                        e.message()
                    ));
                    ToyScenario::default()
                }
            },
        };
        if start.link_error.is_none()
            && let Some(message) = &error
        {
            super::show_notice(message);
        }
        let backend = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| rs.adapter.get_info().backend.to_str().to_owned())
            .unwrap_or_default();
        let link =
            crate::share::scenario_link(&start.page_url, &scenario.to_toml()).unwrap_or_default();
        let mut app = Self {
            start,
            scenario,
            error,
            t: 0.0,
            err: 0.0,
            running: true,
            observers: true,
            sum_sq_steady: 0.0,
            n_steady: 0,
            frame: 0,
            step_debt: 0.0,
            last_time: None,
            backend,
            link,
        };
        app.reset();
        app
    }

    fn reset(&mut self) {
        self.t = 0.0;
        self.err = 1.0;
        self.sum_sq_steady = 0.0;
        self.n_steady = 0;
        self.running = true;
    }

    /// One fixed step of e' = -gain e + d (d vanishes when the observers are on).
    fn step(&mut self) {
        let d = if self.observers {
            0.0
        } else {
            self.scenario.disturbance * (1.0 + (0.7 * self.t).sin())
        };
        self.err += DT * (-self.scenario.gain * self.err + d);
        self.t += DT;
        if self.t > 0.5 * self.scenario.run.duration {
            self.sum_sq_steady += self.err * self.err;
            self.n_steady += 1;
        }
        if self.t >= self.scenario.run.duration {
            self.running = false;
        }
    }

    fn advance(&mut self, now: f64) {
        let elapsed = self
            .last_time
            .map_or(0.0, |last| (now - last).clamp(0.0, 1.0));
        self.last_time = Some(now);
        if !self.running {
            self.step_debt = 0.0;
            return;
        }
        self.step_debt += elapsed * STEPS_PER_SECOND;
        let steps = (self.step_debt.floor() as u32).min(MAX_STEPS_PER_FRAME);
        self.step_debt = (self.step_debt - f64::from(steps)).min(f64::from(MAX_STEPS_PER_FRAME));
        for _ in 0..steps {
            if !self.running {
                break;
            }
            self.step();
        }
    }

    fn view_ui(&self, ui: &mut egui::Ui) -> egui::Rect {
        let (rect, _) = ui.allocate_exact_size(ui.available_size(), egui::Sense::hover());
        let painter = ui.painter_at(rect);
        painter.rect_filled(rect, 0.0, egui::Color32::from_rgb(20, 24, 32));
        let center = rect.center();
        let radius = 0.35 * rect.width().min(rect.height());
        let circle = |phase: f64, r: f32| {
            (0..=64)
                .map(|k| {
                    let a = phase + f64::from(k) / 64.0 * std::f64::consts::TAU;
                    center + egui::vec2(r * a.cos() as f32, r * a.sin() as f32)
                })
                .collect::<Vec<_>>()
        };
        painter.add(egui::Shape::line(
            circle(0.0, radius),
            egui::Stroke::new(4.0, REFERENCE_COLOR),
        ));
        let flown_radius = radius * (1.0 + 0.3 * self.err.clamp(-2.0, 2.0) as f32);
        painter.add(egui::Shape::line(
            circle(self.t, flown_radius),
            egui::Stroke::new(4.0, FLOWN_COLOR),
        ));
        rect
    }

    fn published_state(&self, zoom: f32, controls: [egui::Rect; 5]) -> PublishedState {
        let mut state = PublishedState {
            frame: self.frame,
            t: self.t,
            running: self.running,
            observers_enabled: self.observers,
            error: self.error.clone(),
            scenario_name: self.scenario.name.clone(),
            link: self.link.clone(),
            backend: self.backend.clone(),
            ..Default::default()
        };
        let rms = if self.n_steady > 0 {
            (self.sum_sq_steady / self.n_steady as f64).sqrt()
        } else {
            f64::NAN
        };
        let metrics = serde_json::json!({ "position_rms_steady": [rms, 0.0, 0.0] });
        state.set_metrics(&metrics, self.err.abs());
        let [play_pause, observers_toggle, reset, copy_link, view_3d] =
            controls.map(|r| Some(CssRect::from_egui(r, zoom)));
        state.controls = crate::web_state::PublishedControls {
            play_pause,
            observers_toggle,
            reset,
            copy_link,
            view_3d,
        };
        state.path_colors = [REFERENCE_COLOR, FLOWN_COLOR]
            .map(|c| [c.r(), c.g(), c.b()])
            .to_vec();
        state
    }
}

impl eframe::App for PlaceholderWebApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let now = ui.input(|i| i.time);
        self.advance(now);
        self.frame += 1;

        let mut rects = [egui::Rect::NOTHING; 5];
        egui::Panel::top("placeholder_controls").show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                ui.label("quadsim (placeholder app)");
                let play = ui.button(if self.running { "Pause" } else { "Play" });
                if play.clicked() {
                    self.running = !self.running && self.t < self.scenario.run.duration;
                }
                let observers = ui.button(if self.observers {
                    "Observers: on"
                } else {
                    "Observers: off"
                });
                if observers.clicked() {
                    self.observers = !self.observers;
                }
                let reset = ui.button("Reset");
                if reset.clicked() {
                    self.reset();
                }
                let copy = ui.button("Copy link");
                if copy.clicked() {
                    ui.ctx().copy_text(self.link.clone());
                }
                rects[..4].copy_from_slice(&[play.rect, observers.rect, reset.rect, copy.rect]);
                ui.label(format!(
                    "t = {:.2} s   |e| = {:.4} m   {}",
                    self.t,
                    self.err.abs(),
                    self.scenario.name
                ));
            });
            if let Some(error) = &self.error {
                ui.colored_label(egui::Color32::from_rgb(255, 90, 90), error);
            }
            if self.start.force_webgl {
                ui.label("WebGL2 forced by ?webgl");
            }
        });
        egui::CentralPanel::no_frame().show(ui, |ui| {
            rects[4] = self.view_ui(ui);
        });

        self.published_state(ui.ctx().zoom_factor(), rects)
            .publish();
        ui.ctx().request_repaint();
    }
}
