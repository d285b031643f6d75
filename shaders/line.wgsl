// Anti-aliased, screen-space expanded line segments (one instance per segment, six vertices each).
//
// Each segment is projected, clipped against the near plane, and expanded into a quad
// `width / 2 + 1` pixels around the segment. The fragment shader computes the distance of the
// pixel to the projected segment (a capsule) and turns it into coverage: smooth edges and round
// joins at any pixel width, independent of MSAA.

struct Globals {
    clip_from_world: mat4x4<f32>,
    // Viewport origin (x, y) and size (width, height) in framebuffer pixels.
    viewport: vec4<f32>,
    // Direction towards the light in the world frame (xyz) and ambient term (w).
    light_world: vec4<f32>,
    // x: 1 when the target stores linear colour (an sRGB format), so gamma colours are decoded.
    flags: vec4<u32>,
};

@group(0) @binding(0) var<uniform> g: Globals;

struct Segment {
    // xyz: world position, w: arc length from the start of the polyline (m).
    @location(0) p0: vec4<f32>,
    @location(1) p1: vec4<f32>,
    @location(2) c0: vec4<f32>,
    @location(3) c1: vec4<f32>,
    // x: width in pixels, y: dash period along the arc (m, 0 = solid).
    @location(4) params: vec4<f32>,
};

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
    @location(1) @interpolate(flat) s0: vec2<f32>,
    @location(2) @interpolate(flat) s1: vec2<f32>,
    @location(3) @interpolate(flat) half_width: f32,
    @location(4) arc: f32,
    @location(5) @interpolate(flat) dash: f32,
};

fn pixel_from_clip(clip: vec4<f32>) -> vec2<f32> {
    let ndc = clip.xy / clip.w;
    return vec2<f32>(
        g.viewport.x + (ndc.x * 0.5 + 0.5) * g.viewport.z,
        g.viewport.y + (0.5 - ndc.y * 0.5) * g.viewport.w,
    );
}

@vertex
fn vs_main(@builtin(vertex_index) vertex_index: u32, seg: Segment) -> VsOut {
    var out: VsOut;
    var a = g.clip_from_world * vec4<f32>(seg.p0.xyz, 1.0);
    var b = g.clip_from_world * vec4<f32>(seg.p1.xyz, 1.0);
    var ca = seg.c0;
    var cb = seg.c1;
    var arc_a = seg.p0.w;
    var arc_b = seg.p1.w;
    // The near plane is z = 0 in clip space (zero-to-one depth).
    if (a.z < 0.0 && b.z < 0.0) {
        out.position = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        return out;
    }
    if (a.z < 0.0) {
        let t = a.z / (a.z - b.z);
        a = mix(a, b, t);
        ca = mix(ca, cb, t);
        arc_a = mix(arc_a, arc_b, t);
    } else if (b.z < 0.0) {
        let t = b.z / (b.z - a.z);
        b = mix(b, a, t);
        cb = mix(cb, ca, t);
        arc_b = mix(arc_b, arc_a, t);
    }
    let sa = pixel_from_clip(a);
    let sb = pixel_from_clip(b);
    let d = sb - sa;
    let len = length(d);
    var dir = vec2<f32>(1.0, 0.0);
    if (len > 1e-6) {
        dir = d / len;
    }
    let normal = vec2<f32>(-dir.y, dir.x);
    let half_width = 0.5 * seg.params.x;
    let extent = half_width + 1.0;

    var ends = array<f32, 6>(0.0, 1.0, 1.0, 0.0, 1.0, 0.0);
    var sides = array<f32, 6>(-1.0, -1.0, 1.0, -1.0, 1.0, 1.0);
    let end = ends[vertex_index % 6u];
    let side = sides[vertex_index % 6u];
    let at_b = end > 0.5;
    let base_clip = select(a, b, at_b);
    let base_px = select(sa, sb, at_b);
    let px = base_px + dir * extent * (end * 2.0 - 1.0) + normal * extent * side;
    let ndc = vec2<f32>(
        (px.x - g.viewport.x) / g.viewport.z * 2.0 - 1.0,
        1.0 - (px.y - g.viewport.y) / g.viewport.w * 2.0,
    );
    out.position = vec4<f32>(ndc * base_clip.w, base_clip.z, base_clip.w);
    out.color = select(ca, cb, at_b);
    out.arc = select(arc_a, arc_b, at_b);
    out.s0 = sa;
    out.s1 = sb;
    out.half_width = half_width;
    out.dash = seg.params.y;
    return out;
}

fn linear_from_gamma(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn coverage_of(in: VsOut) -> f32 {
    let p = in.position.xy;
    let ab = in.s1 - in.s0;
    let l2 = dot(ab, ab);
    var t = 0.0;
    if (l2 > 1e-8) {
        t = clamp(dot(p - in.s0, ab) / l2, 0.0, 1.0);
    }
    let dist = length(p - (in.s0 + ab * t));
    var coverage = clamp(in.half_width + 0.5 - dist, 0.0, 1.0);
    if (in.dash > 0.0 && fract(in.arc / in.dash) > 0.55) {
        coverage = 0.0;
    }
    return coverage;
}

// Depth pre-pass: only the line cores (coverage >= 1/2) write depth, so the faint anti-aliased
// fringe of one segment never hides its neighbours or lines behind it.
@fragment
fn fs_depth(in: VsOut) {
    if (coverage_of(in) < 0.5) {
        discard;
    }
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let coverage = coverage_of(in);
    if (coverage <= 0.0) {
        discard;
    }
    var c = in.color;
    c.a = c.a * coverage;
    if (g.flags.x == 1u) {
        c = vec4<f32>(linear_from_gamma(c.rgb), c.a);
    }
    return c;
}
