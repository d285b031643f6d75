//! Headless egui: run a UI closure, paint it through `egui_wgpu::Renderer` into a texture and
//! read it back. Scene paint callbacks ([`super::SceneCallback`]) work here too.

use eframe::egui;
use eframe::egui_wgpu;
use eframe::wgpu;

use super::callback::{EguiPassFormat, SceneCallbackResources};
use super::offscreen::{GpuContext, OFFSCREEN_FORMAT, RenderError, RgbaImage};

/// Renders egui UIs offscreen, keeping the egui context and renderer between calls.
pub struct EguiOffscreen {
    ctx: egui::Context,
    renderer: egui_wgpu::Renderer,
}

/// Passes run per image: egui lays some widgets out over two passes (sizes learnt in the first).
const PASSES: usize = 3;

impl EguiOffscreen {
    /// An egui context (dark theme) and a renderer for [`OFFSCREEN_FORMAT`], with the scene
    /// callback resources installed.
    pub fn new(gpu: &GpuContext) -> Self {
        let mut renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            OFFSCREEN_FORMAT,
            egui_wgpu::RendererOptions {
                msaa_samples: 1,
                depth_stencil_format: None,
                dithering: false,
                predictable_texture_filtering: true,
            },
        );
        SceneCallbackResources::install(
            &mut renderer,
            &gpu.device,
            &gpu.adapter,
            EguiPassFormat {
                color: OFFSCREEN_FORMAT,
                sample_count: 1,
                depth: None,
            },
        );
        let ctx = egui::Context::default();
        ctx.set_theme(egui::Theme::Dark);
        Self { ctx, renderer }
    }

    /// The egui context (to change style or fonts).
    pub fn context(&self) -> &egui::Context {
        &self.ctx
    }

    /// Runs `ui_fn` in a central panel of `size_points` at `pixels_per_point` and returns the
    /// painted image (`size_points * pixels_per_point` pixels).
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        size_points: [f32; 2],
        pixels_per_point: f32,
        mut ui_fn: impl FnMut(&mut egui::Ui),
    ) -> Result<RgbaImage, RenderError> {
        let ppp = if pixels_per_point.is_finite() && pixels_per_point > 0.0 {
            pixels_per_point
        } else {
            1.0
        };
        let width = (size_points[0] * ppp).round();
        let height = (size_points[1] * ppp).round();
        let max = gpu.device.limits().max_texture_dimension_2d as f32;
        if !(width >= 1.0 && height >= 1.0 && width <= max && height <= max) {
            return Err(RenderError::Size(
                width.max(0.0) as u32,
                height.max(0.0) as u32,
            ));
        }
        let (width, height) = (width as u32, height as u32);
        let mut input = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(
                egui::Pos2::ZERO,
                egui::vec2(size_points[0], size_points[1]),
            )),
            max_texture_side: Some(gpu.device.limits().max_texture_dimension_2d as usize),
            ..Default::default()
        };
        input
            .viewports
            .entry(egui::ViewportId::ROOT)
            .or_default()
            .native_pixels_per_point = Some(ppp);

        let mut output = None;
        for pass in 0..PASSES {
            let mut raw = input.clone();
            raw.time = Some(pass as f64 * 0.1);
            let mut out = self.ctx.run_ui(raw, |ui| {
                egui::CentralPanel::default().show(ui, |ui| ui_fn(ui));
            });
            for (id, deltas) in &out.textures_delta.set {
                for delta in deltas {
                    self.renderer
                        .update_texture(&gpu.device, &gpu.queue, *id, delta);
                }
            }
            if pass + 1 < PASSES {
                for id in &out.textures_delta.free {
                    self.renderer.free_texture(id);
                }
                out.textures_delta.clear();
            }
            output = Some(out);
        }
        let Some(mut output) = output else {
            return Err(RenderError::Readback("egui produced no output".into()));
        };
        let jobs = self
            .ctx
            .tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: output.pixels_per_point,
        };
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("egui offscreen"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("egui offscreen"),
            });
        let user_buffers =
            self.renderer
                .update_buffers(&gpu.device, &gpu.queue, &mut encoder, &jobs, &screen);
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui offscreen"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    ..Default::default()
                })
                .forget_lifetime();
            self.renderer.render(&mut pass, &jobs, &screen);
        }
        gpu.queue.submit(
            user_buffers
                .into_iter()
                .chain(std::iter::once(encoder.finish())),
        );
        for id in &output.textures_delta.free {
            self.renderer.free_texture(id);
        }
        output.textures_delta.clear();
        gpu.read_texture(&texture)
    }
}

/// Renders `ui_fn` once (see [`EguiOffscreen::render`]).
pub fn render_egui_to_image(
    gpu: &GpuContext,
    size_points: [f32; 2],
    pixels_per_point: f32,
    ui_fn: impl FnMut(&mut egui::Ui),
) -> Result<RgbaImage, RenderError> {
    EguiOffscreen::new(gpu).render(gpu, size_points, pixels_per_point, ui_fn)
}
