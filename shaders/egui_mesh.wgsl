// egui's tessellated meshes (src/render/egui_painter.rs): vertices in points, colours premultiplied
// in gamma space, textures sampled in gamma space, blended premultiplied. No branches: a software
// rasteriser runs every pixel through the whole shader.

struct Globals {
    // Screen size in points.
    screen_size: vec2<f32>,
    _pad: vec2<f32>,
};
@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var tex: texture_2d<f32>;
@group(1) @binding(1) var tex_sampler: sampler;

struct VertexOutput {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
    // Gamma-space, premultiplied.
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(
    @location(0) pos: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: u32,
) -> VertexOutput {
    var out: VertexOutput;
    out.position = vec4<f32>(
        2.0 * pos.x / globals.screen_size.x - 1.0,
        1.0 - 2.0 * pos.y / globals.screen_size.y,
        0.0,
        1.0,
    );
    out.uv = uv;
    out.color = vec4<f32>(
        f32(color & 255u),
        f32((color >> 8u) & 255u),
        f32((color >> 16u) & 255u),
        f32(color >> 24u),
    ) / 255.0;
    return out;
}

// For a gamma-space (non-sRGB) target, what egui prefers.
@fragment
fn fs_gamma(in: VertexOutput) -> @location(0) vec4<f32> {
    return in.color * textureSample(tex, tex_sampler, in.uv);
}

// For an sRGB target, which converts on store: hand it linear values.
@fragment
fn fs_linear(in: VertexOutput) -> @location(0) vec4<f32> {
    let c = in.color * textureSample(tex, tex_sampler, in.uv);
    let cutoff = c.rgb < vec3<f32>(0.04045);
    let lower = c.rgb / vec3<f32>(12.92);
    let higher = pow((c.rgb + vec3<f32>(0.055)) / vec3<f32>(1.055), vec3<f32>(2.4));
    return vec4<f32>(select(higher, lower, cutoff), c.a);
}
