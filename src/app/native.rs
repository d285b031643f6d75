//! Native entry points: `quadsim gui` (the eframe window on winit + wgpu) and `quadsim screenshot`
//! (the same layout rendered offscreen to a PNG, no window, no display).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use clap::{Args, ValueEnum};
use eframe::egui;

use super::files::{ScreenshotResult, request_screenshot};
use super::layout::View;
use super::{GhostKind, QuadsimApp, Theme, UiState};
use crate::render::{EguiOffscreen, GpuContext, RenderError, write_png};
use crate::scenario::{DEFAULT_SCENARIO, Scenario};

/// What kind of failure a GUI command had: the CLI (`src/cli.rs`) turns it into its exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GuiErrorKind {
    /// Invalid input: scenario, flags, files.
    Input,
    /// No graphics adapter, or no window could be opened on it.
    Graphics,
}

/// A failure of a GUI command: its kind and one line.
#[derive(Debug)]
pub struct GuiError {
    /// Input or graphics.
    pub kind: GuiErrorKind,
    /// One-line reason.
    pub message: String,
}

impl GuiError {
    fn input(message: impl Into<String>) -> Self {
        Self {
            kind: GuiErrorKind::Input,
            message: message.into(),
        }
    }
}

fn no_adapter_message(e: &RenderError) -> GuiError {
    GuiError {
        kind: GuiErrorKind::Graphics,
        message: match e {
            RenderError::NoAdapter { .. } => e.to_string(),
            other => format!(
                "{other} (for software rendering install mesa-vulkan-drivers: `apt-get install mesa-vulkan-drivers libvulkan1`)"
            ),
        },
    }
}

/// `quadsim gui`.
#[derive(Args, Debug, Clone)]
pub struct GuiArgs {
    /// Scenario file (TOML) or built-in scenario name (default: the remembered one, else
    /// paper-tracking).
    pub scenario: Option<String>,
    /// Exit after this many frames (for smoke tests and frame-time measurements).
    #[arg(long)]
    pub frames: Option<u32>,
    /// With --frames: save a screenshot of the last frame here (PNG) before exiting.
    #[arg(long, requires = "frames")]
    pub screenshot: Option<PathBuf>,
    /// Start playing at once.
    #[arg(long)]
    pub play: bool,
    /// Run the simulation to this time (s) before the first frame.
    #[arg(long)]
    pub at: Option<f64>,
    /// Start with the comparison run (observers toggled) on.
    #[arg(long)]
    pub ghost: bool,
    /// Window size in points, WxH.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: Size,
}

/// Which part of the layout `quadsim screenshot` renders.
#[derive(ValueEnum, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ViewArg {
    /// The whole app layout.
    #[default]
    All,
    /// The 3D view.
    #[value(name = "3d")]
    Scene,
    /// Critic weights.
    Weights,
    /// Disturbances and their estimates.
    Disturbances,
    /// Tracking errors.
    Errors,
    /// PWM and HJB residual.
    Pwm,
    /// Wind and air-relative velocity (scenarios with wind).
    Wind,
}

impl From<ViewArg> for View {
    fn from(v: ViewArg) -> Self {
        match v {
            ViewArg::All => View::All,
            ViewArg::Scene => View::Scene,
            ViewArg::Weights => View::Weights,
            ViewArg::Disturbances => View::Disturbances,
            ViewArg::Errors => View::Errors,
            ViewArg::Pwm => View::Pwm,
            ViewArg::Wind => View::Wind,
        }
    }
}

/// The look of `quadsim screenshot`, `video` and `figures`.
#[derive(ValueEnum, Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum ThemeArg {
    /// Light text on dark panels (the app's default).
    #[default]
    Dark,
    /// Dark text on white: for papers and slides.
    Light,
}

impl From<ThemeArg> for Theme {
    fn from(t: ThemeArg) -> Self {
        match t {
            ThemeArg::Dark => Theme::Dark,
            ThemeArg::Light => Theme::Light,
        }
    }
}

/// `quadsim screenshot`.
#[derive(Args, Debug, Clone)]
pub struct ScreenshotArgs {
    /// Scenario file (TOML) or built-in scenario name (default: paper-tracking).
    pub scenario: Option<String>,
    /// Simulated time to run to before rendering, s (default: the horizon run.duration).
    #[arg(long)]
    pub at: Option<f64>,
    /// Image size in pixels, WxH.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: Size,
    /// Output PNG.
    #[arg(long, default_value = "app.png")]
    pub out: PathBuf,
    /// Render one panel only.
    #[arg(long, value_enum, default_value_t = ViewArg::All)]
    pub view: ViewArg,
    /// Include the comparison run (observers toggled).
    #[arg(long)]
    pub ghost: bool,
    /// Plot window in seconds (default: the whole run).
    #[arg(long)]
    pub window: Option<f64>,
    /// Dark or light.
    #[arg(long, value_enum, default_value_t = ThemeArg::Dark)]
    pub theme: ThemeArg,
}

/// `quadsim video`.
#[derive(Args, Debug, Clone)]
pub struct VideoArgs {
    /// Scenario file (TOML) or built-in scenario name (default: paper-tracking).
    pub scenario: Option<String>,
    /// Output: .mp4 (through ffmpeg) or .apng (animated PNG).
    #[arg(long, default_value = "flight.mp4")]
    pub out: PathBuf,
    /// Frames per second of the clip.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Frame size in pixels, WxH.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    pub size: Size,
    /// Render one panel only (3d: the 3D view).
    #[arg(long, value_enum, default_value_t = ViewArg::All)]
    pub view: ViewArg,
    /// Simulated time the clip covers, s (default: the horizon run.duration).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Simulated seconds per clip second.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Turn of the 3D camera about the vertical, degrees per clip second.
    #[arg(long, default_value_t = 0.0, value_name = "DEG_PER_S")]
    pub orbit: f64,
    /// Include the comparison run (observers toggled).
    #[arg(long)]
    pub ghost: bool,
    /// Plot window in seconds (default: 10).
    #[arg(long)]
    pub window: Option<f64>,
    /// Dark or light.
    #[arg(long, value_enum, default_value_t = ThemeArg::Dark)]
    pub theme: ThemeArg,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

/// A size WxH (points for the window, pixels for the screenshot).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Size(pub [f32; 2]);

impl Default for GuiArgs {
    fn default() -> Self {
        Self {
            scenario: None,
            frames: None,
            screenshot: None,
            play: false,
            at: None,
            ghost: false,
            size: Size([1280.0, 720.0]),
        }
    }
}

fn parse_size(s: &str) -> Result<Size, String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WxH, for example 1280x720"))?;
    let parse = |v: &str| -> Result<f32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("{s:?}: {v:?} is not a whole number of pixels"))?;
        if !(16..=8192).contains(&n) {
            return Err(format!("{s:?}: each side must be 16 to 8192 pixels"));
        }
        Ok(n as f32)
    };
    Ok(Size([parse(w)?, parse(h)?]))
}

fn load(name: Option<&str>) -> Result<Scenario, GuiError> {
    Scenario::load(name.unwrap_or(DEFAULT_SCENARIO)).map_err(|e| GuiError::input(e.to_string()))
}

/// Exit after a number of frames, optionally saving a screenshot first.
pub struct AutoExit {
    frames: u32,
    seen: u32,
    screenshot: Option<PathBuf>,
    pending: Option<ScreenshotResult>,
    wait_frames: u32,
    ui_seconds: f64,
    first_frame: Option<web_time::Instant>,
    /// How the window presents (for the summary line).
    presentation: &'static str,
    /// When the last frame's interface was built, and the intervals between frames (ms).
    last_frame: Option<web_time::Instant>,
    intervals_ms: Vec<f64>,
    outcome: Outcome,
}

impl QuadsimApp {
    /// Counts frames in `--frames` mode; requests the screenshot and closes the window at the end.
    pub(crate) fn auto_exit_tick(&mut self, ctx: &egui::Context, ui_seconds: f64) {
        let Some(auto) = &mut self.auto_exit else {
            return;
        };
        ctx.request_repaint();
        auto.seen += 1;
        let now = web_time::Instant::now();
        if let Some(last) = auto.last_frame.replace(now)
            && auto.seen <= auto.frames
        {
            auto.intervals_ms.push((now - last).as_secs_f64() * 1e3);
        }
        if auto.seen == 1 {
            auto.first_frame = Some(web_time::Instant::now());
        } else if auto.seen <= auto.frames {
            auto.ui_seconds += ui_seconds;
        }
        if auto.seen < auto.frames {
            return;
        }
        let summary = |auto: &AutoExit, t: f64| {
            let n = auto.frames.saturating_sub(1).max(1) as f64;
            let wall = auto
                .first_frame
                .map(|f| f.elapsed().as_secs_f64())
                .unwrap_or(0.0);
            let mut sorted = auto.intervals_ms.clone();
            sorted.sort_by(f64::total_cmp);
            let pct = |p: f64| {
                sorted
                    .get(((sorted.len() as f64 - 1.0) * p).round() as usize)
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            format!(
                "{} frames: {:.1} ms per frame (wall, after the first; median {:.1}, 95th percentile {:.1}), {:.1} ms in ui(); sim t = {t:.2} s; presented {}",
                auto.frames,
                1e3 * wall / n,
                pct(0.5),
                pct(0.95),
                1e3 * auto.ui_seconds / n,
                auto.presentation
            )
        };
        if auto.seen == auto.frames {
            let line = summary(auto, self.state.sim.time());
            match auto.screenshot.clone() {
                Some(path) => {
                    auto.pending = Some(request_screenshot(ctx, path));
                    if let Ok(mut o) = auto.outcome.lock() {
                        *o = Some(Ok(line));
                    }
                }
                None => {
                    if let Ok(mut o) = auto.outcome.lock() {
                        *o = Some(Ok(line));
                    }
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                }
            }
            return;
        }
        auto.wait_frames += 1;
        let done = auto
            .pending
            .as_ref()
            .and_then(|slot| slot.lock().ok().and_then(|mut s| s.take()));
        let outcome = match done {
            Some(Ok(path)) => Some(Ok(format!("screenshot written to {}", path.display()))),
            Some(Err(e)) => Some(Err(format!("screenshot failed: {e}"))),
            None if auto.wait_frames > 300 => {
                Some(Err("no screenshot arrived within 300 frames".into()))
            }
            None => None,
        };
        if let Some(result) = outcome {
            if let Ok(mut o) = auto.outcome.lock() {
                *o = Some(match (o.take(), result) {
                    (Some(Ok(line)), Ok(shot)) => Ok(format!("{line}\n{shot}")),
                    (_, r) => r,
                });
            }
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }
}

/// The window's title.
const TITLE: &str = "quadsim: robust ADP quadrotor control";

/// What the command line asks of the app at start (`--ghost`, `--at`, `--play`, `--frames`).
fn configure(app: &mut QuadsimApp, args: &GuiArgs, outcome: &Outcome, presentation: &'static str) {
    if args.ghost {
        app.state.set_ghost(Some(GhostKind::ObserversToggled));
    }
    if let Some(t) = args.at.filter(|t| t.is_finite() && *t > 0.0) {
        app.state.run_to(t);
    }
    if args.play {
        app.state.controls.playing = true;
    }
    if let Some(frames) = args.frames {
        app.auto_exit = Some(AutoExit {
            frames: frames.max(1),
            seen: 0,
            screenshot: args.screenshot.clone(),
            pending: None,
            wait_frames: 0,
            ui_seconds: 0.0,
            first_frame: None,
            presentation,
            last_frame: None,
            intervals_ms: Vec::new(),
            outcome: outcome.clone(),
        });
    }
}

/// Why the remembered-state file at `path` cannot be read, if it exists and cannot: not a RON
/// map of strings (what eframe's storage and ours write). Both storages then start empty, so the
/// app starts with its defaults and shows this; the unreadable file is first copied to
/// `app.ron.unreadable` beside it, since the next save replaces it.
pub fn remembered_file_problem(path: &std::path::Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    let parsed = std::str::from_utf8(&bytes)
        .map_err(|e| e.to_string())
        .and_then(|text| {
            ron::from_str::<std::collections::HashMap<String, String>>(text)
                .map_err(|e| e.to_string())
        });
    let e = parsed.err()?;
    let copy = path.with_extension("ron.unreadable");
    let kept = match crate::atomic_file::write_bytes_atomic(&copy, &bytes) {
        Ok(()) => format!("a copy is at {}", copy.display()),
        Err(e) => format!("no copy kept: {e}"),
    };
    Some(format!(
        "the remembered settings {} could not be read ({e}); started with the defaults ({kept})",
        path.display()
    ))
}

/// The `--frames` run's result line, or why it failed.
type Outcome = Arc<Mutex<Option<Result<String, String>>>>;

/// `quadsim gui [SCENARIO]`: opens the window.
pub fn run_gui(args: &GuiArgs) -> Result<(), GuiError> {
    let scenario = match &args.scenario {
        Some(s) => Some(load(Some(s))?),
        None => None,
    };
    let outcome: Outcome = Arc::new(Mutex::new(None));
    let storage_problem = eframe::storage_dir("quadsim")
        .and_then(|dir| remembered_file_problem(&dir.join("app.ron")));
    #[cfg(target_os = "linux")]
    if let Some((gpu, conn)) = super::window::x11_window::wanted() {
        let a = args.clone();
        let out = outcome.clone();
        super::window::x11_window::run(gpu, conn, TITLE, args.size.0, move |storage| {
            let mut app = QuadsimApp::from_storage(storage, scenario);
            if let Some(p) = &storage_problem {
                app.state.set_error(p.clone());
            }
            configure(
                &mut app,
                &a,
                &out,
                "through MIT-SHM (software rasteriser on X11)",
            );
            app
        })
        .map_err(|message| GuiError {
            kind: GuiErrorKind::Graphics,
            message,
        })?;
        return finish(args, &outcome);
    }
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title(TITLE)
            .with_inner_size(args.size.0)
            .with_min_inner_size([640.0, 400.0]),
        renderer: eframe::Renderer::Wgpu,
        // The interface is flat colours (no gradients to band), and dithering is per-pixel work
        // that a software rasteriser pays for on every frame.
        dithering: false,
        // The smoke test sizes the window itself.
        persist_window: args.frames.is_none(),
        ..Default::default()
    };
    let a = args.clone();
    let out = outcome.clone();
    let result = eframe::run_native(
        "quadsim",
        options,
        Box::new(move |cc| {
            cc.egui_ctx.set_theme(egui::Theme::Dark);
            let mut app = QuadsimApp::from_creation_context(cc, scenario);
            if let Some(p) = &storage_problem {
                app.state.set_error(p.clone());
            }
            configure(&mut app, &a, &out, "through eframe's Vulkan swapchain");
            Ok(Box::new(super::window::EframeWindow::new(cc, app)))
        }),
    );
    if let Err(e) = result {
        let kind = match e {
            eframe::Error::Wgpu(_) => GuiErrorKind::Graphics,
            _ => GuiErrorKind::Input,
        };
        return Err(GuiError {
            kind,
            message: format!(
                "could not open the window: {e} (the GUI needs a display and a graphics driver; \
                 without a GPU install mesa-vulkan-drivers; without a display use `quadsim screenshot`)"
            ),
        });
    }
    finish(args, &outcome)
}

/// Prints the `--frames` run's line (or turns its failure into the error).
fn finish(args: &GuiArgs, outcome: &Outcome) -> Result<(), GuiError> {
    let outcome = outcome.lock().ok().and_then(|mut o| o.take());
    match (args.frames, outcome) {
        (None, _) => Ok(()),
        (Some(_), Some(Ok(line))) => {
            println!("{line}");
            Ok(())
        }
        (Some(_), Some(Err(e))) => Err(GuiError::input(e)),
        (Some(_), None) => Err(GuiError::input("the window closed before the last frame")),
    }
}

/// That the folder `--out` writes into exists (checked before the adapter is looked for, so a
/// typo is reported as one, not after rendering).
fn check_out_folder(out: &std::path::Path) -> Result<(), GuiError> {
    match out.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => Err(GuiError::input(format!(
            "--out {}: the folder {} does not exist",
            out.display(),
            dir.display()
        ))),
        _ => Ok(()),
    }
}

/// `quadsim screenshot`: runs the scenario to `--at` and renders the layout offscreen to a PNG.
pub fn screenshot(args: &ScreenshotArgs) -> Result<(), GuiError> {
    let scenario = load(args.scenario.as_deref())?;
    let at = args.at.unwrap_or(scenario.run.duration);
    if !at.is_finite() || at < 0.0 {
        return Err(GuiError::input(format!("--at {at}: need a time >= 0 s")));
    }
    if let Some(w) = args.window
        && !(w.is_finite() && w > 0.0)
    {
        return Err(GuiError::input(format!(
            "--window {w}: need a positive number of seconds"
        )));
    }
    check_out_folder(&args.out)?;
    let gpu = GpuContext::new().map_err(|e| no_adapter_message(&e))?;
    let state = UiState {
        window: match args.window {
            Some(w) => super::TimeWindow::Sliding(w),
            None => super::TimeWindow::Full,
        },
        theme: args.theme.into(),
        ..Default::default()
    };
    let mut app = QuadsimApp::new(scenario, state);
    if args.ghost {
        app.state.set_ghost(Some(GhostKind::ObserversToggled));
    }
    app.state.run_to(at);
    let mut offscreen = EguiOffscreen::new(&gpu);
    app.set_renderer(
        offscreen.scene_paint(),
        gpu.adapter.get_info().backend.to_str(),
    );
    let view = View::from(args.view);
    let image = offscreen
        .render(&gpu, args.size.0, 1.0, |ui| app.view_ui(ui, view))
        .map_err(|e| no_adapter_message(&e))?;
    write_png(&args.out, &image).map_err(|e| GuiError::input(e.to_string()))?;
    println!(
        "{} written ({}x{}, {} at t = {:.2} s, {})",
        args.out.display(),
        image.width,
        image.height,
        app.state.scenario.name,
        app.state.sim.time(),
        gpu.adapter_summary()
    );
    Ok(())
}

/// `quadsim video`: renders the scenario's flight frame by frame and writes the clip;
/// `progress(done, total)` after each frame.
pub fn video(
    args: &VideoArgs,
    progress: impl FnMut(usize, usize),
) -> Result<super::video::VideoSummary, GuiError> {
    use super::video::{VideoError, VideoSpec, render_video};
    let scenario = load(args.scenario.as_deref())?;
    if let Some(w) = args.window
        && !(w.is_finite() && w > 0.0)
    {
        return Err(GuiError::input(format!(
            "--window {w}: need a positive number of seconds"
        )));
    }
    let spec = VideoSpec {
        out: args.out.clone(),
        fps: args.fps,
        size: args.size.0.map(|v| v as u32),
        view: View::from(args.view),
        duration: args.duration.unwrap_or(scenario.run.duration),
        speed: args.speed,
        orbit_deg_per_s: args.orbit,
    };
    // Every argument, the scenario's horizon and the encoder first: a wrong one is reported
    // before the adapter is looked for (a user without a driver who asks for a .gif hears that
    // GIF is not a format, not that Vulkan is missing).
    spec.check_ready()
        .and_then(|_| spec.check_horizon(0.0, scenario.run.duration))
        .map_err(|e| GuiError::input(e.to_string()))?;
    check_out_folder(&args.out)?;
    let gpu = GpuContext::new().map_err(|e| no_adapter_message(&e))?;
    let mut settings = UiState {
        theme: args.theme.into(),
        ..Default::default()
    };
    if let Some(w) = args.window {
        settings.window = super::TimeWindow::Sliding(w);
    }
    let mut app = QuadsimApp::new(scenario, settings);
    if args.ghost {
        app.state.set_ghost(Some(GhostKind::ObserversToggled));
    }
    let mut progress = progress;
    render_video(&gpu, &mut app, &spec, |done, total| {
        progress(done, total);
        true
    })
    .map_err(|e| match e {
        VideoError::Render(r) => no_adapter_message(&r),
        other => GuiError::input(other.to_string()),
    })
}
