//! [`SceneRenderer`]: pipelines and buffers made once, per-frame uploads, draws into any pass.

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;

use super::camera::OrbitCamera;
use super::geometry::{self, LineSegment, MeshVertex};
use super::scene::SceneFrame;

/// Depth format of every pass the scene draws into.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Uniforms shared by the line and mesh pipelines (`Globals` in the shaders).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct Globals {
    clip_from_world: [[f32; 4]; 4],
    viewport: [f32; 4],
    light_world: [f32; 4],
    flags: [u32; 4],
}

/// A vertex buffer that grows (to the next power of two) and never shrinks.
struct GrowBuffer {
    label: &'static str,
    buffer: wgpu::Buffer,
    capacity: u64,
}

impl GrowBuffer {
    fn new(device: &wgpu::Device, label: &'static str, capacity: u64) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: capacity,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            label,
            buffer,
            capacity,
        }
    }

    fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        let needed = bytes.len() as u64;
        if needed > self.capacity {
            *self = Self::new(device, self.label, needed.next_power_of_two());
        }
        if !bytes.is_empty() {
            queue.write_buffer(&self.buffer, 0, bytes);
        }
    }
}

/// Draws a [`SceneFrame`] seen by an [`OrbitCamera`].
///
/// Pipelines and buffers are created once by [`SceneRenderer::new`]; [`SceneRenderer::prepare`]
/// uploads a frame; [`SceneRenderer::paint`] records the draws into a render pass whose colour
/// attachment has `target_format` and `sample_count` samples and whose depth attachment has
/// [`DEPTH_FORMAT`] (cleared to 1.0).
pub struct SceneRenderer {
    target_format: wgpu::TextureFormat,
    sample_count: u32,
    globals: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    line_depth: wgpu::RenderPipeline,
    line_opaque: wgpu::RenderPipeline,
    line_translucent: wgpu::RenderPipeline,
    mesh_opaque: wgpu::RenderPipeline,
    mesh_translucent: wgpu::RenderPipeline,
    lines: GrowBuffer,
    triangles: GrowBuffer,
    /// Instance ranges: opaque lines, translucent lines.
    line_ranges: [std::ops::Range<u32>; 2],
    /// Vertex ranges: opaque triangles, translucent triangles.
    triangle_ranges: [std::ops::Range<u32>; 2],
    background: [f32; 4],
}

fn blend_alpha() -> wgpu::BlendState {
    wgpu::BlendState {
        color: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::SrcAlpha,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
        alpha: wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::One,
            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
            operation: wgpu::BlendOperation::Add,
        },
    }
}

impl SceneRenderer {
    /// Creates the pipelines and buffers for passes of `target_format` with `sample_count`
    /// samples (1 or a count the adapter supports, see [`super::supported_sample_count`]).
    pub fn new(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let sample_count = sample_count.max(1);
        let globals = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("scene globals"),
            size: std::mem::size_of::<Globals>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene globals layout"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene globals"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("scene pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let line_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("line.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/line.wgsl").into()),
        });
        let mesh_shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../shaders/mesh.wgsl").into()),
        });
        let line_attributes = wgpu::vertex_attr_array![
            0 => Float32x4, 1 => Float32x4, 2 => Float32x4, 3 => Float32x4, 4 => Float32x4
        ];
        let mesh_attributes =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        let make = |label: &str,
                    shader: &wgpu::ShaderModule,
                    buffer: wgpu::VertexBufferLayout<'_>,
                    depth_write: bool,
                    depth_only: bool| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some("vs_main"),
                    buffers: &[Some(buffer)],
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(depth_write),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: wgpu::StencilState::default(),
                    // The depth pre-pass sits a hair behind the colour pass of the same lines.
                    bias: if depth_only {
                        wgpu::DepthBiasState {
                            constant: 8,
                            slope_scale: 0.0,
                            clamp: 0.0,
                        }
                    } else {
                        wgpu::DepthBiasState::default()
                    },
                }),
                multisample: wgpu::MultisampleState {
                    count: sample_count,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some(if depth_only { "fs_depth" } else { "fs_main" }),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: target_format,
                        blend: Some(blend_alpha()),
                        write_mask: if depth_only {
                            wgpu::ColorWrites::empty()
                        } else {
                            wgpu::ColorWrites::ALL
                        },
                    })],
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let line_layout = |_: ()| wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineSegment>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &line_attributes,
        };
        let mesh_layout = |_: ()| wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attributes,
        };
        let line_depth = make(
            "scene lines (depth)",
            &line_shader,
            line_layout(()),
            true,
            true,
        );
        let line_opaque = make("scene lines", &line_shader, line_layout(()), false, false);
        let line_translucent = make(
            "scene lines (translucent)",
            &line_shader,
            line_layout(()),
            false,
            false,
        );
        let mesh_opaque = make("scene mesh", &mesh_shader, mesh_layout(()), true, false);
        let mesh_translucent = make(
            "scene mesh (translucent)",
            &mesh_shader,
            mesh_layout(()),
            false,
            false,
        );
        Self {
            target_format,
            sample_count,
            globals,
            bind_group,
            line_depth,
            line_opaque,
            line_translucent,
            mesh_opaque,
            mesh_translucent,
            lines: GrowBuffer::new(device, "scene line segments", 1 << 16),
            triangles: GrowBuffer::new(device, "scene triangles", 1 << 16),
            line_ranges: [0..0, 0..0],
            triangle_ranges: [0..0, 0..0],
            background: super::scene::BACKGROUND_COLOR,
        }
    }

    /// Colour format the pipelines write.
    pub fn target_format(&self) -> wgpu::TextureFormat {
        self.target_format
    }

    /// MSAA sample count the pipelines expect.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Clear colour of the last prepared frame, converted for the target format.
    pub fn clear_color(&self) -> wgpu::Color {
        let c = self.background;
        let conv = |v: f32| {
            let v = f64::from(v);
            if self.target_format.is_srgb() {
                if v <= 0.04045 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            } else {
                v
            }
        };
        wgpu::Color {
            r: conv(c[0]),
            g: conv(c[1]),
            b: conv(c[2]),
            a: f64::from(c[3]),
        }
    }

    /// Uploads `frame` as seen by `camera` in a viewport of `size_px` = [width, height] pixels
    /// starting at the top-left corner of the attachment.
    pub fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        frame: &SceneFrame,
        camera: &OrbitCamera,
        size_px: [u32; 2],
    ) {
        let size = [size_px[0].max(1), size_px[1].max(1)];
        let light = glam::Vec3::new(0.4, -0.3, 1.0).normalize();
        let globals = Globals {
            clip_from_world: camera.clip_from_world(size).to_cols_array_2d(),
            viewport: [0.0, 0.0, size[0] as f32, size[1] as f32],
            light_world: [light.x, light.y, light.z, 0.45],
            flags: [u32::from(self.target_format.is_srgb()), 0, 0, 0],
        };
        queue.write_buffer(&self.globals, 0, bytemuck::bytes_of(&globals));
        self.background = frame.style.background;

        let projector = geometry::Projector::new(camera.clip_from_world(size), size);
        let geometry = geometry::build(frame, Some(&projector));
        let n_lines = [
            geometry.opaque.lines.len(),
            geometry.translucent.lines.len(),
        ];
        let mut lines = geometry.opaque.lines;
        lines.extend_from_slice(&geometry.translucent.lines);
        self.lines
            .write(device, queue, bytemuck::cast_slice(&lines));
        self.line_ranges = [
            0..n_lines[0] as u32,
            n_lines[0] as u32..(n_lines[0] + n_lines[1]) as u32,
        ];

        let n_tris = [
            geometry.opaque.triangles.len(),
            geometry.translucent.triangles.len(),
        ];
        let mut tris = geometry.opaque.triangles;
        tris.extend_from_slice(&geometry.translucent.triangles);
        self.triangles
            .write(device, queue, bytemuck::cast_slice(&tris));
        self.triangle_ranges = [
            0..n_tris[0] as u32,
            n_tris[0] as u32..(n_tris[0] + n_tris[1]) as u32,
        ];
    }

    /// Records the draws of the last prepared frame: opaque meshes, a depth pre-pass of the
    /// line cores, the lines, then the translucent ghost.
    pub fn paint(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_bind_group(0, &self.bind_group, &[]);
        for layer in 0..2 {
            let tris = self.triangle_ranges[layer].clone();
            if !tris.is_empty() {
                pass.set_pipeline(if layer == 0 {
                    &self.mesh_opaque
                } else {
                    &self.mesh_translucent
                });
                pass.set_vertex_buffer(0, self.triangles.buffer.slice(..));
                pass.draw(tris, 0..1);
            }
            let lines = self.line_ranges[layer].clone();
            if !lines.is_empty() {
                pass.set_vertex_buffer(0, self.lines.buffer.slice(..));
                if layer == 0 {
                    pass.set_pipeline(&self.line_depth);
                    pass.draw(0..6, lines.clone());
                }
                pass.set_pipeline(if layer == 0 {
                    &self.line_opaque
                } else {
                    &self.line_translucent
                });
                pass.set_vertex_buffer(0, self.lines.buffer.slice(..));
                pass.draw(0..6, lines);
            }
        }
    }
}

/// Colour (MSAA and resolve) and depth textures the scene renders into, resized on demand.
pub struct SceneTarget {
    size: [u32; 2],
    format: wgpu::TextureFormat,
    sample_count: u32,
    msaa: Option<wgpu::TextureView>,
    /// Single-sample colour result (`RENDER_ATTACHMENT | COPY_SRC | TEXTURE_BINDING`).
    pub color: wgpu::Texture,
    color_view: wgpu::TextureView,
    depth: wgpu::TextureView,
}

impl SceneTarget {
    /// Textures of `size_px` for `format` with `sample_count` samples.
    pub fn new(
        device: &wgpu::Device,
        format: wgpu::TextureFormat,
        sample_count: u32,
        size_px: [u32; 2],
    ) -> Self {
        let size = [size_px[0].max(1), size_px[1].max(1)];
        let extent = wgpu::Extent3d {
            width: size[0],
            height: size[1],
            depth_or_array_layers: 1,
        };
        let texture =
            |label: &str, format: wgpu::TextureFormat, samples: u32, usage: wgpu::TextureUsages| {
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
        let color = texture(
            "scene colour",
            format,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let msaa = (sample_count > 1).then(|| {
            texture(
                "scene colour (msaa)",
                format,
                sample_count,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&wgpu::TextureViewDescriptor::default())
        });
        let depth = texture(
            "scene depth",
            DEPTH_FORMAT,
            sample_count.max(1),
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&wgpu::TextureViewDescriptor::default());
        let color_view = color.create_view(&wgpu::TextureViewDescriptor::default());
        Self {
            size,
            format,
            sample_count: sample_count.max(1),
            msaa,
            color,
            color_view,
            depth,
        }
    }

    /// Size in pixels.
    pub fn size(&self) -> [u32; 2] {
        self.size
    }

    /// The single-sample colour view (what a paint callback samples).
    pub fn color_view(&self) -> &wgpu::TextureView {
        &self.color_view
    }

    /// Recreates the textures when `size_px` differs; returns whether it did.
    pub fn resize(&mut self, device: &wgpu::Device, size_px: [u32; 2]) -> bool {
        let size = [size_px[0].max(1), size_px[1].max(1)];
        if size == self.size {
            return false;
        }
        *self = Self::new(device, self.format, self.sample_count, size);
        true
    }

    /// Records one pass that clears and draws the prepared frame of `renderer` (which must have
    /// been made for this target's format and sample count).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, renderer: &SceneRenderer) {
        let (view, resolve_target) = match &self.msaa {
            Some(msaa) => (msaa, Some(&self.color_view)),
            None => (&self.color_view, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(renderer.clear_color()),
                    store: if self.msaa.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        renderer.paint(&mut pass);
    }
}
