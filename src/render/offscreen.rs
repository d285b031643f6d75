//! Headless rendering: a [`GpuContext`] without a window, scene frames to [`RgbaImage`]s, PNGs.

use eframe::wgpu;
use std::path::Path;

use super::camera::OrbitCamera;
use super::renderer::{SceneRenderer, SceneTarget};
use super::scene::SceneFrame;

/// Colour format of offscreen images (gamma-space RGBA, 8 bits per channel).
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// What can go wrong while rendering headless.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No adapter for the requested backends.
    #[error(
        "no graphics adapter found (backends {backends}): {reason}. Install a Vulkan driver, \
         for example the software renderer: `apt-get install mesa-vulkan-drivers libvulkan1`, \
         or choose another backend with WGPU_BACKEND (vulkan, gl)"
    )]
    NoAdapter {
        /// The backends that were tried.
        backends: String,
        /// What wgpu said.
        reason: String,
    },
    /// The adapter refused to create a device.
    #[error("could not create a graphics device: {0}")]
    Device(String),
    /// Reading a rendered image back failed.
    #[error("could not read the rendered image back: {0}")]
    Readback(String),
    /// The requested image size is unusable.
    #[error("invalid image size {0}x{1}")]
    Size(u32, u32),
    /// Writing a PNG failed.
    #[error("PNG {path}: {reason}")]
    Png {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// An 8-bit RGBA image, rows top to bottom, no padding.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbaImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub pixels: Vec<u8>,
}

impl RgbaImage {
    /// The pixel at (`x`, `y`) from the top-left corner, or `None` outside.
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 4]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = ((y * self.width + x) * 4) as usize;
        let p = self.pixels.get(i..i + 4)?;
        Some([p[0], p[1], p[2], p[3]])
    }
}

/// A wgpu instance, adapter, device and queue with no window.
pub struct GpuContext {
    /// The instance.
    pub instance: wgpu::Instance,
    /// The adapter (lavapipe on a machine without GPU).
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

/// Environment variable that overrides the MSAA policy: `1` (off) or `4`.
pub const MSAA_ENV: &str = "QUADSIM_MSAA";

/// The MSAA sample count the scene renders with on `adapter`: 4 where `format` and the depth
/// format support it on a hardware adapter; 1 on a software rasteriser (lavapipe, llvmpipe,
/// SwiftShader), where every extra sample is paid on the CPU (4 samples multiply the frame time)
/// and the lines are anti-aliased analytically in the shader anyway. `QUADSIM_MSAA=1|4` overrides
/// (4 still needs the adapter's support); another value is ignored with a warning.
pub fn supported_sample_count(adapter: &wgpu::Adapter, format: wgpu::TextureFormat) -> u32 {
    let supported = max_supported_sample_count(adapter, format);
    match std::env::var(MSAA_ENV).ok().as_deref().map(str::trim) {
        Some("1") => 1,
        Some("4") => supported,
        other => {
            if let Some(v) = other.filter(|v| !v.is_empty()) {
                eprintln!("quadsim: {MSAA_ENV}={v} ignored (expected 1 or 4)");
            }
            if adapter.get_info().device_type == wgpu::DeviceType::Cpu {
                1
            } else {
                supported
            }
        }
    }
}

/// The largest of 4 and 1 that `format` and the depth format both support for MSAA on `adapter`.
pub fn max_supported_sample_count(adapter: &wgpu::Adapter, format: wgpu::TextureFormat) -> u32 {
    let ok = |f: wgpu::TextureFormat| {
        let features = adapter.get_texture_format_features(f);
        features.flags.sample_count_supported(4)
            && features
                .allowed_usages
                .contains(wgpu::TextureUsages::RENDER_ATTACHMENT)
    };
    if ok(format) && ok(super::renderer::DEPTH_FORMAT) {
        4
    } else {
        1
    }
}

impl GpuContext {
    /// A context on the backends named by `WGPU_BACKEND` (all backends when unset).
    pub fn new() -> Result<Self, RenderError> {
        Self::with_backends(wgpu::Backends::from_env().unwrap_or_default())
    }

    /// A context on exactly `backends`.
    pub fn with_backends(backends: wgpu::Backends) -> Result<Self, RenderError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter {
            backends: format!("{backends:?}"),
            reason: e.to_string(),
        })?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("quadsim offscreen"),
            required_limits:
                wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(|e| RenderError::Device(e.to_string()))?;
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
        })
    }

    /// One line naming the adapter and backend.
    pub fn adapter_summary(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }

    /// MSAA sample count used for offscreen scene renders ([`supported_sample_count`]).
    pub fn sample_count(&self) -> u32 {
        supported_sample_count(&self.adapter, OFFSCREEN_FORMAT)
    }

    /// Copies a single-sample [`OFFSCREEN_FORMAT`] texture back to the CPU (rows padded to
    /// wgpu's copy alignment on the GPU, unpadded in the result).
    pub fn read_texture(&self, texture: &wgpu::Texture) -> Result<RgbaImage, RenderError> {
        TextureReadback::default().read(self, texture, |frame| {
            let row = frame.width as usize * 4;
            let mut pixels = Vec::with_capacity(row * frame.height as usize);
            for src in frame.bytes.chunks(frame.stride) {
                pixels.extend_from_slice(&src[..row]);
            }
            RgbaImage {
                width: frame.width,
                height: frame.height,
                pixels,
            }
        })
    }
}

/// Reads a window's frames back to the CPU through a buffer kept between frames of one size (no
/// 3.7 MB allocation, page faults and zeroing per frame).
#[derive(Default)]
pub struct TextureReadback {
    buffer: Option<wgpu::Buffer>,
}

/// One frame read back: its size and rows.
pub struct FrameRows<'a> {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Bytes from one row to the next (at least `width * 4`).
    pub stride: usize,
    /// The rows, 4 bytes a pixel in the texture's format.
    pub bytes: &'a [u8],
}

impl TextureReadback {
    /// Copies the 4-byte-per-texel `texture` back (after everything submitted before), waits for
    /// the copy and hands the rows to `rows`.
    pub fn read<R>(
        &mut self,
        gpu: &GpuContext,
        texture: &wgpu::Texture,
        rows: impl FnOnce(FrameRows<'_>) -> R,
    ) -> Result<R, RenderError> {
        let error = |e: &dyn std::fmt::Display| RenderError::Readback(e.to_string());
        let (width, height) = (texture.width(), texture.height());
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let stride = (width * 4).div_ceil(align) * align;
        let size = u64::from(stride) * u64::from(height);
        let buffer = match &self.buffer {
            Some(b) if b.size() == size => b.clone(),
            _ => {
                let b = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("frame readback"),
                    size,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                self.buffer = Some(b.clone());
                b
            }
        };
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame readback"),
            });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(stride),
                    rows_per_image: None,
                },
            },
            texture.size(),
        );
        let submission = gpu.queue.submit([encoder.finish()]);
        let (tx, mapped) = std::sync::mpsc::channel();
        buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            // The receiver lives until recv below returns.
            let _ = tx.send(r);
        });
        gpu.device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(submission),
                timeout: None,
            })
            .map_err(|e| error(&e))?;
        mapped
            .recv()
            .map_err(|e| error(&e))?
            .map_err(|e| error(&e))?;
        let result = {
            let view = buffer.slice(..).get_mapped_range().map_err(|e| error(&e))?;
            rows(FrameRows {
                width,
                height,
                stride: stride as usize,
                bytes: &view,
            })
        };
        buffer.unmap();
        Ok(result)
    }
}

/// A [`SceneRenderer`] with its own offscreen target, reused across frames (what a figure
/// exporter or benchmark keeps).
pub struct OffscreenScene {
    renderer: SceneRenderer,
    target: SceneTarget,
}

impl OffscreenScene {
    /// Pipelines for [`OFFSCREEN_FORMAT`] at the context's MSAA sample count.
    pub fn new(gpu: &GpuContext) -> Self {
        Self::with_sample_count(gpu, gpu.sample_count())
    }

    /// Resources for `samples`-sample MSAA (4 falls back to 1 where the adapter lacks it).
    pub fn with_sample_count(gpu: &GpuContext, samples: u32) -> Self {
        let samples = if samples > 1 {
            max_supported_sample_count(&gpu.adapter, OFFSCREEN_FORMAT)
        } else {
            1
        };
        Self {
            renderer: SceneRenderer::new(&gpu.device, OFFSCREEN_FORMAT, samples),
            target: SceneTarget::new(&gpu.device, OFFSCREEN_FORMAT, samples, [1, 1]),
        }
    }

    /// MSAA sample count in use.
    pub fn sample_count(&self) -> u32 {
        self.renderer.sample_count()
    }

    /// Renders `frame` through `camera` into a `width` x `height` image.
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        frame: &SceneFrame,
        camera: &OrbitCamera,
        width: u32,
        height: u32,
    ) -> Result<RgbaImage, RenderError> {
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::Size(width, height));
        }
        self.target.resize(&gpu.device, [width, height]);
        self.renderer
            .prepare(&gpu.device, &gpu.queue, frame, camera, [width, height]);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("scene"),
            });
        self.target.encode(&mut encoder, &self.renderer);
        gpu.queue.submit([encoder.finish()]);
        gpu.read_texture(&self.target.color)
    }
}

/// Renders one frame offscreen (creates the pipelines; keep an [`OffscreenScene`] for many).
pub fn render_scene(
    gpu: &GpuContext,
    frame: &SceneFrame,
    camera: &OrbitCamera,
    width: u32,
    height: u32,
) -> Result<RgbaImage, RenderError> {
    OffscreenScene::new(gpu).render(gpu, frame, camera, width, height)
}

/// Writes `image` as an 8-bit RGBA PNG.
pub fn write_png(path: impl AsRef<Path>, image: &RgbaImage) -> Result<(), RenderError> {
    let path = path.as_ref();
    let err = |reason: String| RenderError::Png {
        path: path.display().to_string(),
        reason,
    };
    // Encoded in memory first, so a failed encoding never touches the file.
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, image.width, image.height);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| err(e.to_string()))?;
    writer
        .write_image_data(&image.pixels)
        .map_err(|e| err(e.to_string()))?;
    writer.finish().map_err(|e| err(e.to_string()))?;
    crate::atomic_file::write_bytes_atomic(path, &bytes).map_err(|e| err(e.to_string()))
}

/// Reads an 8-bit RGB or RGBA PNG (used by golden-image tests).
pub fn read_png(path: impl AsRef<Path>) -> Result<RgbaImage, RenderError> {
    let path = path.as_ref();
    let err = |reason: String| RenderError::Png {
        path: path.display().to_string(),
        reason,
    };
    let file = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let decoder = png::Decoder::new(std::io::BufReader::new(file));
    let mut reader = decoder.read_info().map_err(|e| err(e.to_string()))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| err("image too large".into()))?;
    let mut buf = vec![0; size];
    let info = reader
        .next_frame(&mut buf)
        .map_err(|e| err(e.to_string()))?;
    let data = &buf[..info.buffer_size()];
    let pixels = match (info.color_type, info.bit_depth) {
        (png::ColorType::Rgba, png::BitDepth::Eight) => data.to_vec(),
        (png::ColorType::Rgb, png::BitDepth::Eight) => data
            .chunks(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect(),
        other => return Err(err(format!("unsupported PNG format {other:?}"))),
    };
    Ok(RgbaImage {
        width: info.width,
        height: info.height,
        pixels,
    })
}
