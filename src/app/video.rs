//! Animations of a flight (`quadsim video`, the Files menu's "Video"): the app layout or one view
//! rendered offscreen frame by frame, as `quadsim screenshot` renders one, with the simulation
//! advanced `speed / fps` simulated seconds per frame and, optionally, the 3D camera orbiting.
//!
//! Formats, chosen by the output's extension:
//! - `.mp4`: H.264 (yuv420p, what slides and browsers play) through `ffmpeg` on `PATH`, fed raw
//!   RGBA frames on its standard input. Without ffmpeg this is an error that says what to
//!   install and that `.apng` needs nothing: a file in another format than the one asked for
//!   would surprise.
//! - `.apng` or `.png`: an animated PNG, written by the `png` crate the renderer already uses.
//!   Lossless (thin plot lines and text stay sharp; a GIF's 256 colours would band the error
//!   colour map and dither the plots), no new dependency, plays in every current browser.
//!   `ffmpeg -i flight.apng flight.gif` makes a GIF of it where one is needed.
//!
//! Every file goes through [`crate::atomic_file`]: ffmpeg writes a temporary file beside the
//! target that is renamed over it once ffmpeg succeeded.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::QuadsimApp;
use super::layout::View;
use crate::render::{EguiOffscreen, GpuContext, RenderError, RgbaImage};

/// Most frames per second.
pub const MAX_FPS: u32 = 120;

/// What is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VideoFormat {
    /// H.264 in MP4, through ffmpeg.
    Mp4,
    /// Animated PNG.
    Apng,
}

impl VideoFormat {
    /// The format `path`'s extension asks for.
    pub fn of_path(path: &Path) -> Result<Self, VideoError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "mp4" => Ok(Self::Mp4),
            "apng" | "png" => Ok(Self::Apng),
            "gif" => Err(VideoError::Input(format!(
                "{}: GIF is not written (256 colours band the plots); use .apng (lossless, no \
                 ffmpeg needed) or .mp4 (needs ffmpeg), then `ffmpeg -i flight.apng flight.gif` \
                 if a GIF is needed",
                path.display()
            ))),
            _ => Err(VideoError::Input(format!(
                "{}: unknown video format {ext:?}: the extension picks it, .mp4 (through ffmpeg) \
                 or .apng (animated PNG)",
                path.display()
            ))),
        }
    }

    /// Its name in messages.
    pub fn label(self) -> &'static str {
        match self {
            Self::Mp4 => "MP4 (H.264, ffmpeg)",
            Self::Apng => "animated PNG",
        }
    }
}

/// Why a video could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// Invalid arguments: format, size, rate, duration, or ffmpeg missing for an MP4.
    #[error("{0}")]
    Input(String),
    /// No graphics adapter, or a render failure.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// Writing the file failed.
    #[error("{path}: {message}")]
    Io {
        /// The output.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// ffmpeg ran and failed.
    #[error("ffmpeg failed: {0}")]
    Ffmpeg(String),
    /// The progress callback asked to stop.
    #[error("cancelled")]
    Cancelled,
}

/// What to render.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoSpec {
    /// The output; its extension picks the [`VideoFormat`].
    pub out: PathBuf,
    /// Frames per second of the clip (1 to [`MAX_FPS`]).
    pub fps: u32,
    /// Frame size, pixels (one pixel per egui point).
    pub size: [u32; 2],
    /// The whole layout or one view.
    pub view: View,
    /// Simulated time the clip covers from the app's current time, s.
    pub duration: f64,
    /// Simulated seconds per clip second (1: real time).
    pub speed: f64,
    /// The 3D camera's turn about the vertical, degrees per clip second (0: still).
    pub orbit_deg_per_s: f64,
}

impl VideoSpec {
    /// Frames the clip has: `duration / speed` clip seconds at `fps`, at least one.
    pub fn frames(&self) -> usize {
        ((self.duration / self.speed * f64::from(self.fps)).round() as usize).max(1)
    }

    /// Checks rate, size, duration, speed and orbit, and for MP4 that the size suits yuv420p;
    /// returns the format.
    pub fn validate(&self) -> Result<VideoFormat, VideoError> {
        let format = VideoFormat::of_path(&self.out)?;
        let bad = |m: String| Err(VideoError::Input(m));
        if !(1..=MAX_FPS).contains(&self.fps) {
            return bad(format!("--fps {}: need 1 to {MAX_FPS}", self.fps));
        }
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad(format!(
                "--duration {}: need a positive number of simulated seconds",
                self.duration
            ));
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return bad(format!(
                "--speed {}: need a positive factor (simulated s per clip s)",
                self.speed
            ));
        }
        if !self.orbit_deg_per_s.is_finite() {
            return bad(format!("--orbit {}: need a number", self.orbit_deg_per_s));
        }
        let [w, h] = self.size;
        if format == VideoFormat::Mp4 && (w % 2 == 1 || h % 2 == 1) {
            return bad(format!(
                "--size {w}x{h}: MP4 (yuv420p) needs an even width and height"
            ));
        }
        Ok(format)
    }
}

impl VideoSpec {
    /// [`VideoSpec::validate`], and for MP4 that ffmpeg runs: everything checked before anything
    /// is rendered.
    pub fn check_ready(&self) -> Result<VideoFormat, VideoError> {
        let format = self.validate()?;
        if format == VideoFormat::Mp4 && !ffmpeg_available() {
            return Err(VideoError::Input(format!(
                "{}: writing MP4 needs ffmpeg on PATH (`apt-get install ffmpeg`); an animated \
                 PNG needs nothing: --out {}",
                self.out.display(),
                self.out.with_extension("apng").display()
            )));
        }
        Ok(format)
    }

    /// That the clip, started at `t0`, ends within the scenario's horizon `horizon` (s).
    pub fn check_horizon(&self, t0: f64, horizon: f64) -> Result<(), VideoError> {
        if t0 + self.duration > horizon + 1e-9 {
            return Err(VideoError::Input(format!(
                "--duration {}: runs past the scenario's horizon run.duration = {horizon} s (from \
                 t = {t0:.2} s)",
                self.duration
            )));
        }
        Ok(())
    }
}

/// What was written.
#[derive(Clone, Debug, PartialEq)]
pub struct VideoSummary {
    /// Frames written.
    pub frames: usize,
    /// Frame size, pixels.
    pub size: [u32; 2],
    /// The format.
    pub format: VideoFormat,
    /// Simulated time at the last frame, s.
    pub t_end: f64,
}

/// Whether `ffmpeg` runs from `PATH`.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Renders `app` (its scenario, theme, comparison and camera as they are) for `spec` from its
/// current time and writes the clip. `progress(done, total)` after each frame; returning `false`
/// stops with [`VideoError::Cancelled`] and leaves no file.
pub fn render_video(
    gpu: &GpuContext,
    app: &mut QuadsimApp,
    spec: &VideoSpec,
    mut progress: impl FnMut(usize, usize) -> bool,
) -> Result<VideoSummary, VideoError> {
    let format = spec.check_ready()?;
    let t0 = app.state.time();
    spec.check_horizon(t0, app.state.scenario.run.duration)?;
    let mut frames = Frames::new(gpu, app, spec, t0);
    let total = frames.total;
    let io_err = |e: std::io::Error| VideoError::Io {
        path: spec.out.display().to_string(),
        message: e.to_string(),
    };
    // The first error of the frame loop, kept whole while the writer sees an io::Error.
    let mut failure: Option<VideoError> = None;
    let mut next = |frames: &mut Frames<'_>| -> std::io::Result<Option<RgbaImage>> {
        let done = frames.done;
        if done == total {
            return Ok(None);
        }
        match frames.next() {
            Ok(image) => {
                if !progress(done + 1, total) {
                    failure = Some(VideoError::Cancelled);
                    return Err(std::io::Error::other("cancelled"));
                }
                Ok(Some(image))
            }
            Err(e) => {
                let text = e.to_string();
                failure = Some(e);
                Err(std::io::Error::other(text))
            }
        }
    };
    let result = match format {
        VideoFormat::Apng => crate::atomic_file::write_atomic(&spec.out, |w| {
            write_apng(w, spec, total, || next(&mut frames))
        }),
        VideoFormat::Mp4 => crate::atomic_file::write_atomic_by_path(&spec.out, |tmp| {
            write_mp4(tmp, spec, || next(&mut frames))
        }),
    };
    if let Err(e) = result {
        return Err(failure.take().unwrap_or_else(|| match e.kind() {
            std::io::ErrorKind::Other if e.to_string().starts_with("ffmpeg") => {
                VideoError::Ffmpeg(e.to_string())
            }
            _ => io_err(e),
        }));
    }
    Ok(VideoSummary {
        frames: total,
        size: spec.size,
        format,
        t_end: app.state.time(),
    })
}

/// The clip's frames, rendered one by one.
struct Frames<'a> {
    gpu: &'a GpuContext,
    app: &'a mut QuadsimApp,
    offscreen: EguiOffscreen,
    size: [f32; 2],
    view: View,
    fps: f64,
    /// Simulated seconds per frame.
    dt_sim: f64,
    /// Camera turn per frame, rad.
    d_yaw: f32,
    t0: f64,
    total: usize,
    done: usize,
}

impl<'a> Frames<'a> {
    fn new(gpu: &'a GpuContext, app: &'a mut QuadsimApp, spec: &VideoSpec, t0: f64) -> Self {
        let offscreen = EguiOffscreen::new(gpu);
        app.set_renderer(
            offscreen.scene_paint(),
            gpu.adapter.get_info().backend.to_str(),
        );
        let fps = f64::from(spec.fps);
        Self {
            gpu,
            app,
            offscreen,
            size: [spec.size[0] as f32, spec.size[1] as f32],
            view: spec.view,
            fps,
            dt_sim: spec.speed / fps,
            d_yaw: (spec.orbit_deg_per_s.to_radians() / fps) as f32,
            t0,
            total: spec.frames(),
            done: 0,
        }
    }

    /// The next frame: the simulation one frame further on (frame k shows t0 + k speed / fps,
    /// k = 1..=total), the camera turned, the view rendered.
    fn next(&mut self) -> Result<RgbaImage, VideoError> {
        let k = self.done + 1;
        let t = self.t0 + k as f64 * self.dt_sim;
        self.app.state.run_to(t);
        let (app, view) = (&mut *self.app, self.view);
        let image = if self.done == 0 {
            // The first frame lays the interface out over several passes, as a screenshot.
            self.offscreen
                .render(self.gpu, self.size, 1.0, |ui| app.view_ui(ui, view))?
        } else {
            app.state.view.camera.orbit(self.d_yaw, 0.0);
            let time = 1.0 + self.done as f64 / self.fps;
            self.offscreen
                .frame(self.gpu, self.size, time, |ui| app.view_ui(ui, view))?;
            self.offscreen.read_last_frame(self.gpu)?
        };
        self.done = k;
        Ok(image)
    }
}

/// Writes `total` frames from `next` as an animated PNG (looping, `1 / fps` s a frame). The first
/// frame is whole; each later one is the rectangle that changed since the frame before, with the
/// pixels that did not change transparent, blended over the canvas (which is kept: dispose op
/// none). A layout whose tuning panel and toolbars stand still costs a fraction of whole frames.
fn write_apng(
    w: &mut dyn Write,
    spec: &VideoSpec,
    total: usize,
    mut next: impl FnMut() -> std::io::Result<Option<RgbaImage>>,
) -> std::io::Result<()> {
    let png_err = |e: png::EncodingError| std::io::Error::other(e.to_string());
    let [width, height] = spec.size;
    let mut encoder = png::Encoder::new(w, width, height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let n = u32::try_from(total).map_err(std::io::Error::other)?;
    encoder.set_animated(n, 0).map_err(png_err)?;
    // fps <= MAX_FPS fits the delay's u16 denominator.
    encoder
        .set_frame_delay(1, spec.fps as u16)
        .map_err(png_err)?;
    encoder
        .set_dispose_op(png::DisposeOp::None)
        .map_err(png_err)?;
    encoder.set_blend_op(png::BlendOp::Over).map_err(png_err)?;
    let mut writer = encoder.write_header().map_err(png_err)?;
    let mut previous: Option<RgbaImage> = None;
    while let Some(mut image) = next()? {
        // Opaque, so that a transparent pixel of a later frame can only mean "unchanged".
        for px in image.pixels.chunks_exact_mut(4) {
            px[3] = 255;
        }
        match &previous {
            None => writer.write_image_data(&image.pixels).map_err(png_err)?,
            Some(before) => {
                let d = FrameDelta::between(before, &image);
                writer.reset_frame_position().map_err(png_err)?;
                writer
                    .set_frame_dimension(d.width, d.height)
                    .map_err(png_err)?;
                writer.set_frame_position(d.x, d.y).map_err(png_err)?;
                writer.write_image_data(&d.pixels).map_err(png_err)?;
            }
        }
        previous = Some(image);
    }
    writer.finish().map_err(png_err)
}

/// The rectangle of `after` that differs from `before` (same size), as RGBA with the pixels that
/// are equal in both transparent black; one transparent pixel at the origin when nothing changed.
struct FrameDelta {
    x: u32,
    y: u32,
    width: u32,
    height: u32,
    pixels: Vec<u8>,
}

impl FrameDelta {
    fn between(before: &RgbaImage, after: &RgbaImage) -> Self {
        let w = after.width as usize;
        let px = |img: &RgbaImage, x: usize, y: usize| {
            let i = 4 * (y * w + x);
            [
                img.pixels[i],
                img.pixels[i + 1],
                img.pixels[i + 2],
                img.pixels[i + 3],
            ]
        };
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for (y, (a, b)) in before
            .pixels
            .chunks_exact(4 * w)
            .zip(after.pixels.chunks_exact(4 * w))
            .enumerate()
        {
            if a == b {
                continue;
            }
            let first = (0..w).find(|&x| a[4 * x..4 * x + 4] != b[4 * x..4 * x + 4]);
            let last = (0..w)
                .rev()
                .find(|&x| a[4 * x..4 * x + 4] != b[4 * x..4 * x + 4]);
            if let (Some(f), Some(l)) = (first, last) {
                x0 = x0.min(f);
                x1 = x1.max(l);
                y0 = y0.min(y);
                y1 = y;
            }
        }
        if x0 == usize::MAX {
            return Self {
                x: 0,
                y: 0,
                width: 1,
                height: 1,
                pixels: vec![0; 4],
            };
        }
        let mut pixels = Vec::with_capacity(4 * (x1 - x0 + 1) * (y1 - y0 + 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = px(after, x, y);
                if px(before, x, y) == p {
                    pixels.extend_from_slice(&[0; 4]);
                } else {
                    pixels.extend_from_slice(&p);
                }
            }
        }
        Self {
            x: x0 as u32,
            y: y0 as u32,
            width: (x1 - x0 + 1) as u32,
            height: (y1 - y0 + 1) as u32,
            pixels,
        }
    }
}

/// Pipes the frames from `next` into ffmpeg, which writes H.264 MP4 to `path`.
fn write_mp4(
    path: &Path,
    spec: &VideoSpec,
    mut next: impl FnMut() -> std::io::Result<Option<RgbaImage>>,
) -> std::io::Result<()> {
    let [width, height] = spec.size;
    let mut child = Command::new("ffmpeg")
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgba"])
        .args(["-s", &format!("{width}x{height}")])
        .args(["-r", &spec.fps.to_string(), "-i", "-"])
        // H.264 at a quality that keeps one-pixel plot lines, in the pixel format players expect,
        // with the index first so that a browser starts playing before the whole file arrived.
        .args(["-c:v", "libx264", "-preset", "medium", "-crf", "18"])
        .args([
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
            "-f",
            "mp4",
        ])
        .arg(path)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| std::io::Error::other(format!("ffmpeg could not start: {e}")))?;
    // ffmpeg's messages are read on a thread, so that a chatty ffmpeg never blocks on a full pipe
    // while this thread blocks writing frames to it.
    let stderr = child.stderr.take().map(|mut s| {
        std::thread::spawn(move || {
            let mut text = String::new();
            let _ = s.read_to_string(&mut text);
            text
        })
    });
    let mut stdin = child.stdin.take();
    let fed = (|| -> std::io::Result<()> {
        while let Some(image) = next()? {
            if let Some(pipe) = stdin.as_mut() {
                pipe.write_all(&image.pixels)?;
            }
        }
        Ok(())
    })();
    // Closing the pipe ends ffmpeg's input.
    drop(stdin);
    if fed.is_err() && !matches!(&fed, Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe) {
        let _ = child.kill();
    }
    let status = child.wait()?;
    let messages = stderr
        .and_then(|h| h.join().ok())
        .unwrap_or_default()
        .trim()
        .to_owned();
    match (fed, status.success()) {
        (Ok(()), true) => Ok(()),
        (Err(e), _) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e),
        _ => Err(std::io::Error::other(format!(
            "ffmpeg ({status}): {}",
            if messages.is_empty() {
                "no message"
            } else {
                &messages
            }
        ))),
    }
}
