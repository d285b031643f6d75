// Lit, vertex-coloured triangles in the world frame (vehicle, rotor discs, markers, arrow heads).

struct Globals {
    clip_from_world: mat4x4<f32>,
    viewport: vec4<f32>,
    light_world: vec4<f32>,
    flags: vec4<u32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct VsIn {
    @location(0) position_world: vec3<f32>,
    @location(1) normal_world: vec3<f32>,
    @location(2) color: vec4<f32>,
};

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal_world: vec3<f32>,
    @location(1) color: vec4<f32>,
};

@vertex
fn vs_main(v: VsIn) -> VsOut {
    var out: VsOut;
    out.position = g.clip_from_world * vec4<f32>(v.position_world, 1.0);
    out.normal_world = v.normal_world;
    out.color = v.color;
    return out;
}

fn linear_from_gamma(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let n = normalize(in.normal_world);
    let l = normalize(g.light_world.xyz);
    let ambient = g.light_world.w;
    // Two-sided lighting: discs and arms are seen from below as well.
    let shade = ambient + (1.0 - ambient) * abs(dot(n, l));
    var c = vec4<f32>(in.color.rgb * shade, in.color.a);
    if (g.flags.x == 1u) {
        c = vec4<f32>(linear_from_gamma(c.rgb), c.a);
    }
    return c;
}
