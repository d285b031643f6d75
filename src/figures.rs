//! The paper's figures 3–16 regenerated from runs, through the same plot views and 3D renderer the
//! app uses, rendered offscreen to PNG (no window, no display).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use eframe::egui;

use crate::control::CriticWeights;
use crate::plots::{self, PlotOptions};
use crate::render::offscreen::{GpuContext, write_png};
use crate::render::{EguiOffscreen, OrbitCamera, RenderError, SceneFrame, ScenePaint, scene_ui};
use crate::scenario::Scenario;
use crate::sim::{Metrics, SimError, Simulation};
use crate::telemetry::Recording;

/// Why the figures could not be made.
#[derive(Debug, thiserror::Error)]
pub enum FiguresError {
    /// No graphics adapter, or a render failure.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A run failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// What a figure shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureKind {
    /// Critic weights during learning (Fig. 3).
    Weights,
    /// Position states and references.
    PositionStates,
    /// Attitude states and references.
    AttitudeStates,
    /// Position tracking errors.
    PositionErrors,
    /// Attitude tracking errors.
    AttitudeErrors,
    /// The 3D path.
    Path3d,
    /// PWM of the four motors.
    Pwm,
    /// Disturbances and their estimates.
    Disturbances,
}

/// One of the paper's figures.
#[derive(Clone, Debug)]
pub struct FigureSpec {
    /// The paper's figure number.
    pub number: u32,
    /// Caption (the paper's).
    pub caption: &'static str,
    /// File name.
    pub file: &'static str,
    /// What it shows.
    pub kind: FigureKind,
    /// Which run: "learning", "tracking" or "no-observers".
    pub run: &'static str,
}

/// The paper's figures 3–16.
pub fn paper_figures() -> Vec<FigureSpec> {
    use FigureKind::*;
    let f = |number, caption, file, kind, run| FigureSpec {
        number,
        caption,
        file,
        kind,
        run,
    };
    vec![
        f(
            3,
            "Convergence of the critic network weights during learning",
            "fig03-weights.png",
            Weights,
            "learning",
        ),
        f(
            4,
            "Variation of states in the position subsystem",
            "fig04-position-states.png",
            PositionStates,
            "tracking",
        ),
        f(
            5,
            "Variation of states in the attitude subsystem",
            "fig05-attitude-states.png",
            AttitudeStates,
            "tracking",
        ),
        f(
            6,
            "Tracking errors in the position subsystem",
            "fig06-position-errors.png",
            PositionErrors,
            "tracking",
        ),
        f(
            7,
            "Tracking errors in the attitude subsystem",
            "fig07-attitude-errors.png",
            AttitudeErrors,
            "tracking",
        ),
        f(
            8,
            "Results of three-dimensional path",
            "fig08-path-3d.png",
            Path3d,
            "tracking",
        ),
        f(
            9,
            "Pulse-width of input signals",
            "fig09-pwm.png",
            Pwm,
            "tracking",
        ),
        f(
            10,
            "Estimates of compound disturbances",
            "fig10-disturbances.png",
            Disturbances,
            "tracking",
        ),
        f(
            11,
            "Variation of states in the position subsystem without disturbance observers",
            "fig11-position-states-no-observers.png",
            PositionStates,
            "no-observers",
        ),
        f(
            12,
            "Variation of states in the attitude subsystem without disturbance observers",
            "fig12-attitude-states-no-observers.png",
            AttitudeStates,
            "no-observers",
        ),
        f(
            13,
            "Tracking errors in the position subsystem without disturbance observers",
            "fig13-position-errors-no-observers.png",
            PositionErrors,
            "no-observers",
        ),
        f(
            14,
            "Tracking errors in the attitude subsystem without disturbance observers",
            "fig14-attitude-errors-no-observers.png",
            AttitudeErrors,
            "no-observers",
        ),
        f(
            15,
            "Results of three-dimensional path without disturbance observers",
            "fig15-path-3d-no-observers.png",
            Path3d,
            "no-observers",
        ),
        f(
            16,
            "Pulse-width of input signals without disturbance observers",
            "fig16-pwm-no-observers.png",
            Pwm,
            "no-observers",
        ),
    ]
}

/// A finished run the figures draw from.
pub struct FigureRun {
    /// Scenario name.
    pub name: String,
    /// Its recording.
    pub recording: Recording,
    /// Its metrics.
    pub metrics: Metrics,
    /// The reference path over the whole horizon (for the 3D view).
    pub reference_path: Vec<[f64; 3]>,
    /// Riccati-optimal W_c1.
    pub riccati_w_c1: Option<[f64; 9]>,
}

impl FigureRun {
    fn from_sim(sim: &Simulation) -> Self {
        let d = sim.scenario().run.duration;
        FigureRun {
            name: sim.scenario().name.clone(),
            recording: sim.recording().clone(),
            metrics: sim.metrics(),
            reference_path: sim.reference_path(0.0, d, 2000),
            riccati_w_c1: sim.riccati_w_c1(),
        }
    }
}

/// Runs the paper's learning phase, then the tracking run and the no-observer run with the learned
/// weights. `progress(label, fraction)` is called as they go.
pub fn paper_runs(mut progress: impl FnMut(&str, f64)) -> Result<[FigureRun; 3], FiguresError> {
    let learning = Scenario::builtin("paper-learning").map_err(SimError::from)?;
    let mut sim = Simulation::new(&learning)?;
    let total = learning.run.duration + 80.0;
    sim.run_to_end(|t| progress("learning", t / total))?;
    let weights: CriticWeights = sim.weights().ok_or_else(|| {
        SimError::from(crate::error::ScenarioError::Invalid {
            field: "scenario".into(),
            value: "paper-learning".into(),
            reason: "the learning scenario's controller has no critics".into(),
        })
    })?;
    let learned = FigureRun::from_sim(&sim);
    let mut runs = Vec::new();
    for (k, (name, observers)) in [("tracking", true), ("no-observers", false)]
        .into_iter()
        .enumerate()
    {
        let mut s = Scenario::builtin("paper-tracking").map_err(SimError::from)?;
        if let Some(o) = s.controller.observers_mut() {
            o.enabled = observers;
        }
        if !observers {
            s.name = "paper-no-observers".into();
        }
        let mut sim = Simulation::with_weights(&s, Some(&weights))?;
        let offset = learning.run.duration + 40.0 * k as f64;
        sim.run_to_end(|t| progress(name, (offset + t) / total))?;
        runs.push(FigureRun::from_sim(&sim));
    }
    let mut it = runs.into_iter();
    match (it.next(), it.next()) {
        (Some(a), Some(b)) => Ok([learned, a, b]),
        _ => unreachable!("two runs were pushed"),
    }
}

/// Size of a figure in points, and pixels per point.
pub const FIGURE_SIZE: [f32; 2] = [960.0, 600.0];
/// Pixels per point of the figures.
pub const FIGURE_PPP: f32 = 1.25;

/// Draws one figure's UI (heading, caption, plot or 3D view); 3D views reach the painter through `paint`.
pub fn figure_ui(ui: &mut egui::Ui, spec: &FigureSpec, run: &FigureRun, paint: ScenePaint) {
    ui.heading(format!("Fig. {}. {}", spec.number, spec.caption));
    ui.label(format!(
        "quadsim, scenario {} ({})",
        run.name, run.metrics.controller
    ));
    let avail = ui.available_size();
    let mut opts = PlotOptions {
        height: avail.y - 8.0,
        w_c1_optimal: run.riccati_w_c1,
        ..Default::default()
    };
    match spec.kind {
        FigureKind::Weights => {
            // The weights as the paper draws them, then their distance to the Riccati targets
            // on a log axis (the rate of convergence the paper's figure shows by eye).
            opts.height = avail.y / 3.0 - 22.0;
            opts.w_c2_indices = (0..12).collect();
            plots::position_critic_weights_plot_ui(ui, &run.recording, &opts);
            plots::critic_weight_distance_plot_ui(ui, &run.recording, &opts);
            plots::attitude_critic_weights_plot_ui(ui, &run.recording, &opts);
        }
        FigureKind::PositionStates => plots::position_plot_ui(ui, &run.recording, &opts),
        FigureKind::AttitudeStates => plots::attitude_plot_ui(ui, &run.recording, &opts),
        FigureKind::PositionErrors => plots::position_error_plot_ui(ui, &run.recording, &opts),
        FigureKind::AttitudeErrors => plots::attitude_error_plot_ui(ui, &run.recording, &opts),
        FigureKind::Pwm => plots::pwm_plot_ui(ui, &run.recording, &opts),
        FigureKind::Disturbances => {
            opts.height = 0.5 * avail.y - 18.0;
            plots::disturbance_force_plot_ui(ui, &run.recording, &opts);
            plots::disturbance_torque_plot_ui(ui, &run.recording, &opts);
        }
        FigureKind::Path3d => {
            let mut frame = SceneFrame::from_recording(&run.recording, None, &run.reference_path);
            if !ui.visuals().dark_mode {
                frame.style = frame.style.light();
            }
            let camera = OrbitCamera::fitted(&frame.bounds());
            ui.label("reference: dashed blue; flown path: coloured by tracking error (blue small, red large)");
            let size = ui.available_size();
            let id = ui.scope_id().with(spec.file);
            scene_ui(ui, id, size, Arc::new(frame), camera, paint);
        }
    }
}

/// One written figure.
#[derive(Clone, Debug)]
pub struct WrittenFigure {
    /// The spec.
    pub spec: FigureSpec,
    /// Where it was written.
    pub path: PathBuf,
}

/// Renders every figure of `runs` into `out_dir` in `theme` (light: dark text and lines on white,
/// for print) and writes `index.md` listing them with the runs' metrics. `progress(done, total)`
/// after each figure.
pub fn write_figures(
    gpu: &GpuContext,
    runs: &[FigureRun; 3],
    out_dir: &Path,
    theme: egui::Theme,
    mut progress: impl FnMut(usize, usize),
) -> Result<Vec<WrittenFigure>, FiguresError> {
    std::fs::create_dir_all(out_dir).map_err(|e| FiguresError::Io {
        path: out_dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut offscreen = EguiOffscreen::new(gpu);
    offscreen.context().set_theme(theme);
    let specs = paper_figures();
    let mut written = Vec::new();
    for (k, spec) in specs.iter().enumerate() {
        let run = match spec.run {
            "learning" => &runs[0],
            "tracking" => &runs[1],
            _ => &runs[2],
        };
        let paint = offscreen.scene_paint();
        let image = offscreen.render(gpu, FIGURE_SIZE, FIGURE_PPP, |ui| {
            figure_ui(ui, spec, run, paint)
        })?;
        let path = out_dir.join(spec.file);
        write_png(&path, &image)?;
        written.push(WrittenFigure {
            spec: spec.clone(),
            path,
        });
        progress(k + 1, specs.len());
    }
    let index = index_markdown(&written, runs);
    let index_path = out_dir.join("index.md");
    crate::atomic_file::write_bytes_atomic(&index_path, index.as_bytes()).map_err(|e| {
        FiguresError::Io {
            path: index_path.display().to_string(),
            message: e.to_string(),
        }
    })?;
    Ok(written)
}

fn index_markdown(figures: &[WrittenFigure], runs: &[FigureRun; 3]) -> String {
    let mut s = String::from("# quadsim: the paper's figures 3–16\n\n");
    s += "Regenerated by `quadsim figures`: the learning phase (600 s), then the tracking run with the learned weights frozen, with and without the disturbance observers.\n\n";
    s += "| figure | caption | run |\n|---|---|---|\n";
    for f in figures {
        let file = f
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        s += &format!(
            "| [Fig. {}]({file}) | {} | {} |\n",
            f.spec.number, f.spec.caption, f.spec.run
        );
    }
    s += "\n## Metrics\n\n| metric | learning | tracking | no observers |\n|---|---|---|---|\n";
    let mm = |v: [f64; 3]| format!("{:.1}, {:.1}, {:.1}", 1e3 * v[0], 1e3 * v[1], 1e3 * v[2]);
    let row = |name: &str, f: &dyn Fn(&Metrics) -> String| {
        format!(
            "| {name} | {} | {} | {} |\n",
            f(&runs[0].metrics),
            f(&runs[1].metrics),
            f(&runs[2].metrics)
        )
    };
    s += &row("steady RMS position error x, y, z (mm)", &|m| {
        mm(m.position_rms_steady)
    });
    s += &row("steady max position error norm (mm)", &|m| {
        format!("{:.1}", 1e3 * m.position_error_norm_max_steady)
    });
    s += &row("steady yaw RMS error (deg)", &|m| {
        format!("{:.3}", m.yaw_rms_steady.to_degrees())
    });
    s += &row("max roll/pitch error (deg)", &|m| {
        format!("{:.2}", m.tilt_error_max_abs.to_degrees())
    });
    s += &row("PWM range", &|m| {
        format!("{:.3} – {:.3}", m.pwm_range[0], m.pwm_range[1])
    });
    s += &row("d_p estimation RMS error x, y, z (N)", &|m| {
        format!(
            "{:.3}, {:.3}, {:.3}",
            m.d_p_estimation_rms[0], m.d_p_estimation_rms[1], m.d_p_estimation_rms[2]
        )
    });
    s += &row("W_c1 max deviation from the paper (%)", &|m| {
        format!("{:.3}", 100.0 * m.w_c1_max_rel_error_paper)
    });
    s += &row("W_c1 within 1 % of the paper from (s)", &|m| {
        m.w_c1_within_1pct_since
            .map(|t| format!("{t:.1}"))
            .unwrap_or_else(|| "never".into())
    });
    s
}
