//! Native file operations of the app (paths typed into the Files menu): open/save the scenario
//! TOML, export the recording (CSV) and metrics (JSON), load/save critic weights, save a
//! screenshot of the window, render a video of the flight. Not built for the web (its Files
//! menu, `files_web.rs`, downloads and uploads; it has no video: no threads, no ffmpeg).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use eframe::egui;

use super::layout::View;
use super::state::AppState;
use super::video::{VideoSpec, render_video};
use super::{ControlRects, QuadsimApp};
use crate::export::write_csv;
use crate::render::{GpuContext, RgbaImage, write_png};
use crate::scenario::Scenario;

/// A screenshot the window was asked for: where it goes and, once written, the outcome.
pub type ScreenshotResult = Arc<Mutex<Option<Result<PathBuf, String>>>>;

fn write_text(path: &Path, text: &str) -> Result<(), String> {
    crate::atomic_file::write_bytes_atomic(path, text.as_bytes())
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// An egui screenshot as an [`RgbaImage`].
pub fn rgba_of(image: &egui::ColorImage) -> RgbaImage {
    let mut pixels = Vec::with_capacity(image.pixels.len() * 4);
    for c in &image.pixels {
        pixels.extend_from_slice(&c.to_srgba_unmultiplied());
    }
    RgbaImage {
        width: image.size[0] as u32,
        height: image.size[1] as u32,
        pixels,
    }
}

/// Asks the window for a screenshot of the next frame and writes it to `path` as PNG; the outcome
/// lands in the returned slot.
pub fn request_screenshot(ctx: &egui::Context, path: PathBuf) -> ScreenshotResult {
    let slot: ScreenshotResult = Arc::new(Mutex::new(None));
    let out = slot.clone();
    let repaint = ctx.clone();
    ctx.request_screenshot(move |image| {
        let result = write_png(&path, &rgba_of(&image))
            .map(|_| path.clone())
            .map_err(|e| e.to_string());
        if let Ok(mut s) = out.lock() {
            *s = Some(result);
        }
        repaint.request_repaint();
    });
    ctx.request_repaint();
    slot
}

/// The native Files menu's pending work: a window screenshot on its way to disk, a video being
/// rendered.
#[derive(Default)]
pub struct NativeFiles {
    /// The screenshot asked for, until it is written.
    pub pending_screenshot: Option<ScreenshotResult>,
    /// The video being rendered, until it is written.
    pub video: Option<VideoJob>,
    /// The sweep results folder (or a file in it) to open.
    pub sweep_path: String,
    /// The sweep results just opened, until the sweep window takes them.
    pub opened_sweep: Option<Result<crate::sweep::folder::OpenedSweep, String>>,
}

/// Where a video rendered in the background stands.
#[derive(Clone, Debug, Default)]
struct VideoProgress {
    done: usize,
    total: usize,
    /// Once finished: the line for the status bar, or why it failed.
    outcome: Option<Result<String, String>>,
}

/// A video rendered on its own thread (its own simulation, GPU device and offscreen painter, so
/// the window stays responsive): the Files menu's "Video".
pub struct VideoJob {
    progress: Arc<Mutex<VideoProgress>>,
    cancel: Arc<AtomicBool>,
}

impl VideoJob {
    /// Renders `state`'s scenario from t = 0 over `spec.duration` with its view settings (theme,
    /// plot window, comparison) and camera; `repaint` is asked for a frame after each video frame
    /// so that the progress shows.
    fn start(state: &AppState, spec: VideoSpec, repaint: egui::Context) -> Self {
        let progress = Arc::new(Mutex::new(VideoProgress::default()));
        let cancel = Arc::new(AtomicBool::new(false));
        let scenario = state.scenario.clone();
        let mut settings = state.view.settings.clone();
        settings.scenario_toml = None;
        let (camera, fit_pending) = (state.view.camera, state.view.fit_pending);
        let (p, c) = (progress.clone(), cancel.clone());
        std::thread::spawn(move || {
            let result = (|| {
                let gpu = GpuContext::new().map_err(|e| e.to_string())?;
                let mut app = QuadsimApp::new(scenario, settings);
                app.state.view.camera = camera;
                app.state.view.fit_pending = fit_pending;
                let summary = render_video(&gpu, &mut app, &spec, |done, total| {
                    if let Ok(mut p) = p.lock() {
                        p.done = done;
                        p.total = total;
                    }
                    repaint.request_repaint();
                    !c.load(Ordering::Relaxed)
                })
                .map_err(|e| e.to_string())?;
                Ok(format!(
                    "video: {} frames ({}) written to {}",
                    summary.frames,
                    summary.format.label(),
                    spec.out.display()
                ))
            })();
            if let Ok(mut p) = p.lock() {
                p.outcome = Some(result);
            }
            repaint.request_repaint();
        });
        Self { progress, cancel }
    }

    /// Frames done and in all.
    fn counts(&self) -> (usize, usize) {
        self.progress
            .lock()
            .map(|p| (p.done, p.total))
            .unwrap_or_default()
    }
}

impl NativeFiles {
    /// Reports a finished window screenshot in the status bar (called every frame).
    pub fn poll(&mut self, state: &mut AppState) {
        self.poll_video(state);
        let done = self
            .pending_screenshot
            .as_ref()
            .and_then(|slot| slot.lock().ok().and_then(|mut s| s.take()));
        let Some(done) = done else {
            return;
        };
        self.pending_screenshot = None;
        match &done {
            Ok(p) => state.set_info(format!("screenshot saved to {}", p.display())),
            Err(e) => state.set_error(format!("screenshot: {e}")),
        }
    }

    /// Reports a finished video, or the progress of one being rendered, in the status bar.
    fn poll_video(&mut self, state: &mut AppState) {
        let Some(job) = &self.video else {
            return;
        };
        let outcome = job.progress.lock().ok().and_then(|mut p| p.outcome.take());
        match outcome {
            Some(Ok(line)) => {
                state.set_info(line);
                self.video = None;
            }
            Some(Err(e)) => {
                state.set_error(format!("video: {e}"));
                self.video = None;
            }
            None => {
                let (done, total) = job.counts();
                state.set_info(format!("video: frame {done} of {total}…"));
            }
        }
    }

    /// The Files menu: a path per file and its buttons.
    pub fn files_ui(&mut self, ui: &mut egui::Ui, state: &mut AppState, _rects: &mut ControlRects) {
        files_ui(ui, state, &mut self.pending_screenshot);
        ui.horizontal(|ui| {
            let l = ui.label("sweep results folder");
            ui.add(egui::TextEdit::singleline(&mut self.sweep_path).desired_width(200.0))
                .labelled_by(l.id)
                .on_hover_text("the folder `quadsim sweep` wrote (or its results.csv)");
            if ui.button("Open sweep results").clicked() {
                let path = PathBuf::from(self.sweep_path.trim());
                self.opened_sweep = Some(
                    crate::sweep::folder::OpenedSweep::open_dir(&path).map_err(|e| e.to_string()),
                );
                ui.close();
            }
        });
        ui.separator();
        self.video_ui(ui, state);
    }

    /// The sweep results opened from the menu since the last call (the sweep window's input).
    pub fn take_opened_sweep(
        &mut self,
    ) -> Option<Result<crate::sweep::folder::OpenedSweep, String>> {
        self.opened_sweep.take()
    }

    /// The video row: path, simulated length, render (or the progress and a cancel button).
    fn video_ui(&mut self, ui: &mut egui::Ui, state: &mut AppState) {
        ui.horizontal(|ui| {
            ui.label(super::icons::VIDEO);
            let l = ui.label("video MP4/APNG");
            ui.add(
                egui::TextEdit::singleline(&mut state.view.settings.paths.video)
                    .desired_width(140.0)
                    .min_size(egui::vec2(140.0, 0.0)),
            )
            .labelled_by(l.id)
            .on_hover_text(".mp4 through ffmpeg (on PATH), .apng an animated PNG");
            if let Some(job) = &self.video {
                let (done, total) = job.counts();
                ui.label(format!("{done}/{total}"));
                if ui.button("Cancel").clicked() {
                    job.cancel.store(true, Ordering::Relaxed);
                }
                return;
            }
            let horizon = state.scenario.run.duration;
            let l = ui.label("length");
            let duration = &mut state.view.settings.video_duration;
            ui.add(
                egui::DragValue::new(duration)
                    .range(0.1..=horizon)
                    .speed(0.5)
                    .suffix(" s"),
            )
            .labelled_by(l.id)
            .on_hover_text("simulated seconds from t = 0");
            let render = ui
                .button("Render")
                .on_hover_text(
                    "1280x720 at 30 fps, real time, from t = 0, this theme and camera, in the \
                     background (`quadsim video --help` for more)",
                )
                .clicked();
            if render {
                let spec = VideoSpec {
                    out: PathBuf::from(state.view.settings.paths.video.trim()),
                    fps: 30,
                    size: [1280, 720],
                    view: View::All,
                    duration: duration.clamp(0.1, horizon),
                    speed: 1.0,
                    orbit_deg_per_s: 0.0,
                };
                match spec.check_ready() {
                    Ok(_) => {
                        self.video = Some(VideoJob::start(state, spec, ui.ctx().clone()));
                        ui.close();
                    }
                    Err(e) => state.set_error(format!("video: {e}")),
                }
            }
        });
    }
}

impl AppState {
    /// Opens the scenario TOML at the scenario path and resets.
    pub fn open_scenario_file(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.scenario.trim());
        match Scenario::from_path(&path) {
            Ok(s) => self.replace_scenario(s, format!("file {}", path.display())),
            Err(e) => self.set_error(e.to_string()),
        }
    }

    /// Saves the running scenario as TOML at the scenario path.
    pub fn save_scenario_file(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.scenario.trim());
        let mut s = self.scenario.clone();
        if let Err(e) = self.relocate_weights_file(&mut s, &path) {
            self.set_error(e);
            return;
        }
        let result = s
            .to_toml_string()
            .map_err(|e| e.to_string())
            .and_then(|text| write_text(&path, &text));
        match result {
            Ok(()) => {
                self.mark_saved();
                self.set_info(format!("saved {}", path.display()));
            }
            Err(e) => self.set_error(e),
        }
    }

    /// Makes the scenario's weights file resolve from `path`'s folder: a file on disk is written
    /// absolute; an embedded one (built-in scenarios) is copied next to the saved scenario.
    fn relocate_weights_file(&self, s: &mut Scenario, path: &Path) -> Result<(), String> {
        let Some(w) = s.controller.weights_file().map(str::to_string) else {
            return Ok(());
        };
        if w.starts_with(crate::scenario::BUILTIN_PREFIX) {
            // Built-in weights resolve from anywhere.
            return Ok(());
        }
        let resolved = s.resolve_path(&w);
        if resolved.starts_with("<embedded>") {
            let text = s.read_referenced(&w).map_err(|e| e.to_string())?;
            let name = resolved
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| "weights.json".into());
            let dir = path.parent().unwrap_or(Path::new(""));
            let target = dir.join(&name);
            if !target.exists() {
                write_text(&target, &text)?;
            }
            if let Some(file) = s.controller.weights_file_mut() {
                *file = Some(name);
            }
        } else if let Ok(abs) = std::fs::canonicalize(&resolved)
            && let Some(file) = s.controller.weights_file_mut()
        {
            *file = Some(abs.display().to_string());
        }
        Ok(())
    }

    /// Writes the recording as CSV.
    pub fn export_csv(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.csv.trim());
        let mut buf = Vec::new();
        let result = write_csv(self.sim.recording(), &mut buf)
            .map_err(|e| e.to_string())
            .and_then(|_| {
                crate::atomic_file::write_bytes_atomic(&path, &buf)
                    .map_err(|e| format!("{}: {e}", path.display()))
            });
        match result {
            Ok(()) => self.set_info(format!(
                "{} samples written to {}",
                self.sim.recording().len(),
                path.display()
            )),
            Err(e) => self.set_error(e),
        }
    }

    /// Writes the metrics (and the comparison's, if on) as JSON.
    pub fn export_metrics(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.metrics.trim());
        match self
            .metrics_json()
            .and_then(|text| write_text(&path, &text))
        {
            Ok(()) => self.set_info(format!("metrics written to {}", path.display())),
            Err(e) => self.set_error(e),
        }
    }

    /// Saves the current critic weights (the format `quadsim learn` writes).
    pub fn save_weights(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.weights.trim());
        let result = self
            .sim
            .weights()
            .ok_or_else(|| "the chosen controller has no critic weights".to_string())
            .and_then(|w| serde_json::to_string_pretty(&w).map_err(|e| e.to_string()))
            .and_then(|t| write_text(&path, &t));
        match result {
            Ok(()) => self.set_info(format!(
                "weights at t = {:.1} s written to {}",
                self.sim.time(),
                path.display()
            )),
            Err(e) => self.set_error(e),
        }
    }

    /// Uses the weights file at the weights path as the initial weights (takes effect on reset).
    pub fn load_weights(&mut self) {
        let path = PathBuf::from(self.view.settings.paths.weights.trim());
        match std::fs::canonicalize(&path) {
            Ok(abs) => match self.draft.scenario.controller.weights_file_mut() {
                Some(file) => {
                    *file = Some(abs.display().to_string());
                    self.set_info(format!(
                        "weights {} will be used from the next reset",
                        path.display()
                    ));
                }
                None => self.set_error("the chosen controller has no critic weights"),
            },
            Err(e) => self.set_error(format!("{}: {e}", path.display())),
        }
    }
}

/// The native Files menu.
fn files_ui(
    ui: &mut egui::Ui,
    state: &mut AppState,
    pending_screenshot: &mut Option<ScreenshotResult>,
) {
    ui.set_min_width(330.0);
    let path_row = |ui: &mut egui::Ui, label: &str, value: &mut String| {
        let l = ui.label(label);
        ui.add(
            egui::TextEdit::singleline(value)
                .desired_width(200.0)
                .min_size(egui::vec2(200.0, 0.0)),
        )
        .labelled_by(l.id);
    };
    egui::Grid::new("files").num_columns(3).show(ui, |ui| {
        let p = &mut state.view.settings.paths;
        path_row(ui, "scenario TOML", &mut p.scenario);
        let (open, save) = ui
            .horizontal(|ui| (ui.button("Open").clicked(), ui.button("Save").clicked()))
            .inner;
        ui.end_row();
        let p = &mut state.view.settings.paths;
        path_row(ui, "recording CSV", &mut p.csv);
        let (csv, open_csv) = ui
            .horizontal(|ui| {
                let export = ui.button("Export").clicked();
                let open = ui
                    .button("View")
                    .on_hover_text("show this recording as the dashed comparison")
                    .clicked();
                (export, open)
            })
            .inner;
        ui.end_row();
        let p = &mut state.view.settings.paths;
        path_row(ui, "metrics JSON", &mut p.metrics);
        let metrics = ui.button("Export").clicked();
        ui.end_row();
        let p = &mut state.view.settings.paths;
        path_row(ui, "weights JSON", &mut p.weights);
        let (load_w, save_w) = ui
            .horizontal(|ui| (ui.button("Load").clicked(), ui.button("Save").clicked()))
            .inner;
        ui.end_row();
        let p = &mut state.view.settings.paths;
        path_row(ui, "screenshot PNG", &mut p.screenshot);
        let shot = ui.button("Save").clicked();
        ui.end_row();
        if open {
            state.open_scenario_file();
        }
        if save {
            state.save_scenario_file();
        }
        if csv {
            state.export_csv();
        }
        if open_csv {
            let path = PathBuf::from(state.view.settings.paths.csv.trim());
            let read = crate::input_file::read_text_limited(
                &path,
                crate::input_file::MAX_RECORDING_FILE_BYTES,
                "recording CSV",
            );
            match read {
                Ok(text) => state.open_recording_text(&path.display().to_string(), &text),
                Err(e) => state.set_error(e.to_string()),
            }
        }
        if metrics {
            state.export_metrics();
        }
        if load_w {
            state.load_weights();
        }
        if save_w {
            state.save_weights();
        }
        if shot {
            let path = PathBuf::from(state.view.settings.paths.screenshot.trim());
            *pending_screenshot = Some(request_screenshot(ui.ctx(), path));
            ui.close();
        }
    });
}
