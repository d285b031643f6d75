//! The Files menu in the browser: no file system, so the scenario TOML, the recording CSV, the
//! metrics JSON and the critic weights are offered as downloads ([`crate::web_files::download_text`]),
//! and a scenario TOML is opened through the browser's file dialog
//! ([`crate::web_files::pick_text_file`], read without blocking and picked up by the next frame).

use eframe::egui;

use super::ControlRects;
use super::state::AppState;
use crate::export::write_csv;
use crate::scenario::Scenario;

/// A file name made of the scenario name (letters, digits, `-`, `_`, `.` kept).
fn file_stem(name: &str) -> String {
    let stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if stem.is_empty() {
        "scenario".into()
    } else {
        stem
    }
}

impl AppState {
    fn download(&mut self, file_name: &str, mime: &str, text: Result<String, String>) {
        match text.and_then(|t| crate::web_files::download_text(file_name, mime, &t)) {
            Ok(()) => self.set_info(format!("{file_name} downloaded")),
            Err(e) => self.set_error(format!("{file_name}: {e}")),
        }
    }

    /// Downloads the running scenario as TOML. Files it names (a weights file) resolve against
    /// the built-in assets when it is opened again, here or in a share link.
    pub fn download_scenario(&mut self) {
        let text = self.scenario.to_toml_string().map_err(|e| e.to_string());
        if text.is_ok() {
            // The downloaded file holds the edits.
            self.mark_saved();
        }
        let name = format!("{}.toml", file_stem(&self.scenario.name));
        self.download(&name, "application/toml", text);
    }

    /// Downloads the recording as CSV.
    pub fn download_csv(&mut self) {
        let mut buf = Vec::new();
        let text = write_csv(self.sim.recording(), &mut buf)
            .map_err(|e| e.to_string())
            .and_then(|()| String::from_utf8(buf).map_err(|e| e.to_string()));
        let name = format!("{}-recording.csv", file_stem(&self.scenario.name));
        self.download(&name, "text/csv", text);
    }

    /// Downloads the metrics (and the comparison's, if on) as JSON.
    pub fn download_metrics(&mut self) {
        let text = self.metrics_json();
        let name = format!("{}-metrics.json", file_stem(&self.scenario.name));
        self.download(&name, "application/json", text);
    }

    /// Downloads the current critic weights (the format `quadsim learn` writes).
    pub fn download_weights(&mut self) {
        let text = match self.sim.weights() {
            Some(w) => serde_json::to_string_pretty(&w).map_err(|e| e.to_string()),
            None => Err("the chosen controller has no critic weights".to_string()),
        };
        let name = format!("{}-weights.json", file_stem(&self.scenario.name));
        self.download(&name, "application/json", text);
    }
}

/// The browser's Files menu's pending work: files the user is uploading, until they are read.
#[derive(Default)]
pub struct WebFiles {
    /// The scenario file being uploaded.
    pending_upload: Option<crate::web_files::PendingUpload>,
    /// The recording CSV being uploaded.
    pending_recording: Option<crate::web_files::PendingUpload>,
    /// The sweep results files being uploaded.
    pending_sweep: Option<crate::web_files::PendingUploads>,
}

impl WebFiles {
    /// Loads what the browser has finished reading (called every frame).
    pub fn poll(&mut self, state: &mut AppState) {
        self.poll_upload(state);
        self.poll_recording_upload(state);
    }

    /// Opens the browser's file dialog for a scenario TOML; [`Self::poll`] loads it.
    pub fn upload_scenario(&mut self, state: &mut AppState, ctx: &egui::Context) {
        match crate::web_files::pick_text_file(".toml,text/plain", ctx) {
            Ok(pending) => self.pending_upload = Some(pending),
            Err(e) => state.set_error(format!("open scenario: {e}")),
        }
    }

    /// Loads the uploaded scenario once the browser has read it (called every frame).
    fn poll_upload(&mut self, state: &mut AppState) {
        let Some(result) = self.pending_upload.as_ref().and_then(|p| p.take()) else {
            return;
        };
        self.pending_upload = None;
        match result {
            Ok(file) => match Scenario::from_shared_toml(&file.text, &file.name) {
                Ok(s) => state.replace_scenario(s, format!("file {}", file.name)),
                Err(e) => state.set_error(e.to_string()),
            },
            Err(e) => state.set_error(e),
        }
    }

    /// Opens the browser's file dialog for a recording CSV; [`Self::poll`] shows it.
    pub fn upload_recording(&mut self, state: &mut AppState, ctx: &egui::Context) {
        match crate::web_files::pick_text_file(".csv,text/csv,text/plain", ctx) {
            Ok(pending) => self.pending_recording = Some(pending),
            Err(e) => state.set_error(format!("open recording: {e}")),
        }
    }

    /// Shows the uploaded recording once the browser has read it (called every frame).
    fn poll_recording_upload(&mut self, state: &mut AppState) {
        let Some(result) = self.pending_recording.as_ref().and_then(|p| p.take()) else {
            return;
        };
        self.pending_recording = None;
        match result {
            Ok(file) => state.open_recording_text(&file.name, &file.text),
            Err(e) => state.set_error(e),
        }
    }

    /// Opens the browser's file dialog for a sweep's results files (several at once);
    /// [`Self::take_opened_sweep`] reads them.
    pub fn upload_sweep(&mut self, state: &mut AppState, ctx: &egui::Context) {
        match crate::web_files::pick_text_files(".csv,.json,.toml,text/csv,text/plain", ctx) {
            Ok(pending) => self.pending_sweep = Some(pending),
            Err(e) => state.set_error(format!("open sweep results: {e}")),
        }
    }

    /// The sweep results once the browser has read the uploaded files (the sweep window's input).
    pub fn take_opened_sweep(
        &mut self,
    ) -> Option<Result<crate::sweep::folder::OpenedSweep, String>> {
        let result = self.pending_sweep.as_ref().and_then(|p| p.take())?;
        self.pending_sweep = None;
        Some(result.and_then(|files| {
            let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
            let texts: Vec<(String, String)> = files
                .iter()
                .map(|f| (f.name.clone(), f.text.clone()))
                .collect();
            crate::sweep::folder::OpenedSweep::from_files(&names.join(", "), &texts, None)
                .map_err(|e| e.to_string())
        }))
    }

    /// The Files menu (browser): downloads and the scenario upload.
    pub fn files_ui(&mut self, ui: &mut egui::Ui, state: &mut AppState, rects: &mut ControlRects) {
        ui.set_min_width(220.0);
        if ui
            .button("Open scenario TOML…")
            .on_hover_text("load a scenario file from this computer")
            .clicked()
        {
            self.upload_scenario(state, ui.ctx());
            ui.close();
        }
        let r = ui
            .button("Open recording CSV…")
            .on_hover_text("show a recording exported earlier as the dashed comparison");
        rects.upload_recording = Some(r.rect);
        if r.clicked() {
            self.upload_recording(state, ui.ctx());
            ui.close();
        }
        let r = ui.button("Open sweep results…").on_hover_text(
            "pick the files of a `quadsim sweep` results folder together: results.csv, \
             sweep.json, sweep.toml and base.toml (and the base's weights file, if any)",
        );
        rects.upload_sweep = Some(r.rect);
        if r.clicked() {
            self.upload_sweep(state, ui.ctx());
            ui.close();
        }
        if state.loaded_recording.is_some() && ui.button("Close opened recording").clicked() {
            state.loaded_recording = None;
            ui.close();
        }
        ui.separator();
        ui.weak("Download");
        let r = ui.button("Scenario TOML");
        rects.download_scenario = Some(r.rect);
        if r.clicked() {
            state.download_scenario();
            ui.close();
        }
        let r = ui.button("Recording CSV");
        rects.download_csv = Some(r.rect);
        if r.clicked() {
            state.download_csv();
            ui.close();
        }
        if ui.button("Metrics JSON").clicked() {
            state.download_metrics();
            ui.close();
        }
        if ui.button("Critic weights JSON").clicked() {
            state.download_weights();
            ui.close();
        }
    }
}
