//! CPU-side tessellation of a [`SceneFrame`] into line segments and lit triangles (world frame).

use bytemuck::{Pod, Zeroable};
use glam::{Mat3, Mat4, Vec2, Vec3};

use super::scene::{DISTURBANCE_COLOR, SceneFrame, VehiclePose, error_colormap, pwm_colormap};

/// One screen-space line segment instance (see `shaders/line.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LineSegment {
    /// Start, world frame (xyz) and arc length there (w), m.
    pub p0: [f32; 4],
    /// End, world frame (xyz) and arc length there (w), m.
    pub p1: [f32; 4],
    /// Colour at the start, gamma-space RGBA.
    pub c0: [f32; 4],
    /// Colour at the end.
    pub c1: [f32; 4],
    /// x: width in pixels, y: dash period along the arc (m, 0: solid).
    pub params: [f32; 4],
}

/// One vertex of the lit triangle pipeline (see `shaders/mesh.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct MeshVertex {
    /// World frame, m.
    pub position: [f32; 3],
    /// Unit normal, world frame.
    pub normal: [f32; 3],
    /// Gamma-space RGBA.
    pub color: [f32; 4],
}

/// Lines and triangles of one layer.
#[derive(Clone, Debug, Default)]
pub struct Layer {
    /// Line segment instances.
    pub lines: Vec<LineSegment>,
    /// Triangle list.
    pub triangles: Vec<MeshVertex>,
}

/// The tessellated frame: an opaque layer (depth-written) and a translucent one drawn after it.
#[derive(Clone, Debug, Default)]
pub struct SceneGeometry {
    /// Grid, paths, vehicle, markers.
    pub opaque: Layer,
    /// The ghost run.
    pub translucent: Layer,
}

/// world_from_body = Rz(psi) Ry(theta) Rx(phi) (eq. 7), from [phi, theta, psi].
pub fn world_from_body(euler: [f32; 3]) -> Mat3 {
    let [phi, theta, psi] = euler;
    Mat3::from_rotation_z(psi) * Mat3::from_rotation_y(theta) * Mat3::from_rotation_x(phi)
}

/// Body-frame direction of rotor `i` (0-based) on the paper's "+" frame: rotor 1 on -x, 2 on +y,
/// 3 on +x, 4 on -y. This is the placement for which tau = r x F reproduces eq. 11 with z up: a
/// thrust at +y rolls +x (tau_x = K_t l (u2 - u4)) and a thrust at -x pitches +y (tau_y = K_t l
/// (u1 - u3)). On an "x" frame (`x_frame`, `src/model.rs`'s `Frame::X`): rotor 1 front-left
/// (+x, +y), 2 front-right, 3 rear-right, 4 rear-left, at 45°.
pub fn rotor_direction_body(i: usize, x_frame: bool) -> Vec3 {
    if x_frame {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        return match i % 4 {
            0 => Vec3::new(h, h, 0.0),
            1 => Vec3::new(h, -h, 0.0),
            2 => Vec3::new(-h, -h, 0.0),
            _ => Vec3::new(-h, h, 0.0),
        };
    }
    match i % 4 {
        0 => Vec3::NEG_X,
        1 => Vec3::Y,
        2 => Vec3::X,
        _ => Vec3::NEG_Y,
    }
}

/// Whether rotor `i` (0-based) spins clockwise seen from above (rotors 1 and 3).
pub fn rotor_spins_clockwise(i: usize) -> bool {
    i.is_multiple_of(2)
}

/// Projects world points to pixels (to thin polylines to segments of about a pixel or more).
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    clip_from_world: Mat4,
    size_px: Vec2,
}

impl Projector {
    /// For a viewport of `size_px` seen through `clip_from_world`.
    pub fn new(clip_from_world: Mat4, size_px: [u32; 2]) -> Self {
        Self {
            clip_from_world,
            size_px: Vec2::new(size_px[0] as f32, size_px[1] as f32),
        }
    }

    /// Pixel position (y down), or `None` behind the near plane.
    pub fn pixel(&self, p: Vec3) -> Option<Vec2> {
        let c = self.clip_from_world * p.extend(1.0);
        (c.z >= 0.0 && c.w > 0.0).then(|| {
            let ndc = Vec2::new(c.x, c.y) / c.w;
            Vec2::new(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * self.size_px
        })
    }
}

/// Points of a polyline closer than this on screen to the last kept one are skipped.
const MIN_SEGMENT_PX: f32 = 3.0;

impl Layer {
    /// A polyline with one colour per point (or `colors` empty: `color` everywhere). With a
    /// `projector`, points less than [`MIN_SEGMENT_PX`] from the previous kept point on screen
    /// are skipped (the arc length, for dashes, still counts them).
    pub fn polyline(
        &mut self,
        points: &[[f32; 3]],
        colors: &[[f32; 4]],
        color: [f32; 4],
        width_px: f32,
        dash: f32,
        projector: Option<&Projector>,
    ) {
        let mut kept: Option<(Vec3, f32, [f32; 4], Option<Vec2>)> = None;
        let last = points.len().saturating_sub(1);
        for (k, p) in points.iter().enumerate() {
            let b = Vec3::from(*p);
            if !b.is_finite() {
                continue;
            }
            let c1 = colors.get(k).copied().unwrap_or(color);
            let px = projector.and_then(|pr| pr.pixel(b));
            let Some((a, arc_a, c0, px_a)) = kept else {
                kept = Some((b, 0.0, c1, px));
                continue;
            };
            let arc_b = arc_a + a.distance(b);
            if k != last
                && let (Some(pa), Some(pb)) = (px_a, px)
                && pa.distance(pb) < MIN_SEGMENT_PX
            {
                continue;
            }
            self.lines.push(LineSegment {
                p0: [a.x, a.y, a.z, arc_a],
                p1: [b.x, b.y, b.z, arc_b],
                c0,
                c1,
                params: [width_px, dash, 0.0, 0.0],
            });
            kept = Some((b, arc_b, c1, px));
        }
    }

    /// A single solid segment.
    pub fn segment(&mut self, a: Vec3, b: Vec3, color: [f32; 4], width_px: f32) {
        self.lines.push(LineSegment {
            p0: [a.x, a.y, a.z, 0.0],
            p1: [b.x, b.y, b.z, 0.0],
            c0: color,
            c1: color,
            params: [width_px, 0.0, 0.0, 0.0],
        });
    }

    fn tri(&mut self, a: Vec3, b: Vec3, c: Vec3, n: Vec3, color: [f32; 4]) {
        for p in [a, b, c] {
            self.triangles.push(MeshVertex {
                position: p.into(),
                normal: n.into(),
                color,
            });
        }
    }

    fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3, n: Vec3, color: [f32; 4]) {
        self.tri(a, b, c, n, color);
        self.tri(a, c, d, n, color);
    }

    /// A box centred at `center` with half extents `half` along the columns of `axes`.
    pub fn oriented_box(&mut self, center: Vec3, axes: Mat3, half: Vec3, color: [f32; 4]) {
        let ax = [axes.x_axis, axes.y_axis, axes.z_axis];
        for k in 0..3 {
            let (u, v) = (ax[(k + 1) % 3], ax[(k + 2) % 3]);
            let (hu, hv) = (half[(k + 1) % 3], half[(k + 2) % 3]);
            for s in [-1.0f32, 1.0] {
                let n = ax[k] * s;
                let c = center + n * half[k];
                self.quad(
                    c - u * hu - v * hv,
                    c + u * hu - v * hv,
                    c + u * hu + v * hv,
                    c - u * hu + v * hv,
                    n,
                    color,
                );
            }
        }
    }

    /// A closed cylinder (disc) of `radius` around `axis` (unit) through `center`.
    pub fn cylinder(
        &mut self,
        center: Vec3,
        axis: Vec3,
        radius: f32,
        half_height: f32,
        color: [f32; 4],
    ) {
        const N: usize = 24;
        let (u, v) = axis.any_orthonormal_pair();
        let top = center + axis * half_height;
        let bottom = center - axis * half_height;
        for k in 0..N {
            let a0 = k as f32 / N as f32 * std::f32::consts::TAU;
            let a1 = (k + 1) as f32 / N as f32 * std::f32::consts::TAU;
            let r0 = u * a0.cos() + v * a0.sin();
            let r1 = u * a1.cos() + v * a1.sin();
            self.tri(top, top + r0 * radius, top + r1 * radius, axis, color);
            self.tri(
                bottom,
                bottom + r1 * radius,
                bottom + r0 * radius,
                -axis,
                color,
            );
            self.quad(
                bottom + r0 * radius,
                bottom + r1 * radius,
                top + r1 * radius,
                top + r0 * radius,
                (r0 + r1).normalize_or_zero(),
                color,
            );
        }
    }

    /// A cone with its base centred at `base`, pointing to `tip`.
    pub fn cone(&mut self, base: Vec3, tip: Vec3, radius: f32, color: [f32; 4]) {
        const N: usize = 16;
        let axis = (tip - base).normalize_or_zero();
        if axis == Vec3::ZERO {
            return;
        }
        let (u, v) = axis.any_orthonormal_pair();
        for k in 0..N {
            let a0 = k as f32 / N as f32 * std::f32::consts::TAU;
            let a1 = (k + 1) as f32 / N as f32 * std::f32::consts::TAU;
            let r0 = u * a0.cos() + v * a0.sin();
            let r1 = u * a1.cos() + v * a1.sin();
            let n = (r0 + r1).normalize_or_zero() + axis * 0.5;
            self.tri(
                base + r0 * radius,
                base + r1 * radius,
                tip,
                n.normalize_or_zero(),
                color,
            );
            self.tri(base, base + r1 * radius, base + r0 * radius, -axis, color);
        }
    }

    /// A UV sphere.
    pub fn sphere(&mut self, center: Vec3, radius: f32, color: [f32; 4]) {
        const STACKS: usize = 8;
        const SLICES: usize = 14;
        let point = |i: usize, j: usize| {
            let th = i as f32 / STACKS as f32 * std::f32::consts::PI;
            let ph = j as f32 / SLICES as f32 * std::f32::consts::TAU;
            Vec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
        };
        for i in 0..STACKS {
            for j in 0..SLICES {
                let (a, b, c, d) = (
                    point(i, j),
                    point(i + 1, j),
                    point(i + 1, j + 1),
                    point(i, j + 1),
                );
                for (p, q, r) in [(a, b, c), (a, c, d)] {
                    for n in [p, q, r] {
                        self.triangles.push(MeshVertex {
                            position: (center + n * radius).into(),
                            normal: n.into(),
                            color,
                        });
                    }
                }
            }
        }
    }

    /// The quadrotor at `pose`: body, four arms (arm 1, the -x body axis, in red), rotor discs
    /// coloured by PWM with a PWM bar above each hub, and a spin-direction arrow on each disc.
    /// `tint` replaces all colours when given (the ghost).
    pub fn vehicle(
        &mut self,
        pose: &VehiclePose,
        scale: f32,
        arm_length: f32,
        x_frame: bool,
        tint: Option<[f32; 4]>,
    ) {
        let r = world_from_body(pose.euler);
        let p = Vec3::from(pose.position);
        let s = scale.max(1e-3);
        let l = arm_length * s;
        let color = |c: [f32; 4]| tint.unwrap_or(c);
        let (bx, by, bz) = (r.x_axis, r.y_axis, r.z_axis);
        // Central body.
        self.oriented_box(
            p,
            r,
            Vec3::new(0.055, 0.055, 0.022) * s,
            color([0.78, 0.80, 0.84, 1.0]),
        );
        // An attached payload: a small box where it sits, on a line from the body's centre.
        if let Some(offset) = pose.payload {
            let at = p + r * (Vec3::from(offset) * s);
            let brown = [0.72, 0.52, 0.24, 1.0];
            self.segment(p, at, color(brown), 3.0);
            self.oriented_box(at, r, Vec3::splat(0.045 * s), color(brown));
        }
        // Arms.
        for i in 0..4 {
            let d_body = rotor_direction_body(i, x_frame);
            let d = r * d_body;
            let arm_axes = Mat3::from_cols(d, bz.cross(d), bz);
            let arm_color = if i == 0 {
                [0.85, 0.2, 0.2, 1.0]
            } else {
                [0.42, 0.44, 0.48, 1.0]
            };
            self.oriented_box(
                p + d * (0.5 * l),
                arm_axes,
                Vec3::new(0.5 * l, 0.008 * s, 0.008 * s),
                color(arm_color),
            );
            let hub = p + d * l;
            let u = pose.pwm[i];
            let disc_center = hub + bz * (0.018 * s);
            let radius = 0.085 * s;
            // A weakened rotor's disc turns red with its loss; a failed one is crossed out.
            let efficiency = pose.rotor_efficiency.map_or(1.0, |e| e[i].clamp(0.0, 1.0));
            let disc = {
                let c = pwm_colormap(u);
                let red = [0.9, 0.08, 0.08, 1.0];
                let k = 1.0 - efficiency;
                [
                    c[0] + (red[0] - c[0]) * k,
                    c[1] + (red[1] - c[1]) * k,
                    c[2] + (red[2] - c[2]) * k,
                    1.0,
                ]
            };
            self.cylinder(disc_center, bz, radius, 0.003 * s, color(disc));
            if efficiency == 0.0 && tint.is_none() {
                let lift = disc_center + bz * (0.006 * s);
                let (a, b) = ((bx + by) * (0.8 * radius), (bx - by) * (0.8 * radius));
                let red = [1.0, 0.1, 0.1, 1.0];
                self.segment(lift - a, lift + a, red, 3.0);
                self.segment(lift - b, lift + b, red, 3.0);
            }
            // PWM bar: height proportional to the duty.
            let u01 = if u.is_finite() {
                u.clamp(0.0, 1.0)
            } else {
                0.0
            };
            let bar_h = 0.12 * s * u01;
            if bar_h > 1e-6 {
                self.oriented_box(
                    hub + bz * (0.021 * s + 0.5 * bar_h),
                    r,
                    Vec3::new(0.006 * s, 0.006 * s, 0.5 * bar_h),
                    color(pwm_colormap(u)),
                );
            }
            if tint.is_none() {
                // Spin arrow: a 3/4 arc with a head, clockwise seen from above for rotors 1 and 3.
                let sign = if rotor_spins_clockwise(i) {
                    -1.0f32
                } else {
                    1.0
                };
                let arc_r = 0.62 * radius;
                let lift = disc_center + bz * (0.004 * s);
                let at = |a: f32| lift + (bx * a.cos() + by * a.sin()) * arc_r;
                let n = 12;
                let sweep = 1.5 * std::f32::consts::PI;
                let mut prev = at(0.0);
                let white = [0.95, 0.95, 0.95, 1.0];
                for k in 1..=n {
                    let a = sign * sweep * k as f32 / n as f32;
                    let q = at(a);
                    self.segment(prev, q, white, 1.5);
                    prev = q;
                }
                let a_end = sign * sweep;
                let tangent = (bx * (-a_end.sin()) + by * a_end.cos()) * sign;
                let radial = bx * a_end.cos() + by * a_end.sin();
                let head = 0.35 * arc_r;
                self.segment(
                    prev,
                    prev - tangent * head + radial * 0.5 * head,
                    white,
                    1.5,
                );
                self.segment(
                    prev,
                    prev - tangent * head - radial * 0.5 * head,
                    white,
                    1.5,
                );
            }
        }
    }

    /// An arrow from `from` along `vector`: a line shaft and a cone head.
    pub fn arrow(&mut self, from: Vec3, vector: Vec3, width_px: f32, color: [f32; 4]) {
        let len = vector.length();
        if !(len.is_finite() && len > 1e-6) {
            return;
        }
        let head = 0.25 * len;
        let dir = vector / len;
        let base = from + dir * (len - head);
        self.segment(from, base, color, width_px);
        self.cone(base, from + vector, 0.35 * head, color);
    }
}

/// Ground grid z, x/y extents (whole metres) and axis lengths for `frame`.
fn grid(layer: &mut Layer, frame: &SceneFrame) {
    let mut b = frame.bounds();
    b.include([0.0, 0.0, 0.0]);
    let z0 = b.min[2].min(0.0);
    let x0 = (b.min[0] - 0.5).floor();
    let x1 = (b.max[0] + 0.5).ceil();
    let y0 = (b.min[1] - 0.5).floor();
    let y1 = (b.max[1] + 0.5).ceil();
    let span = (x1 - x0).max(y1 - y0);
    let major = frame.style.grid_major;
    let minor = frame.style.grid_minor;
    // Minor lines every 0.25 m on small scenes, major lines every metre.
    if span <= 8.0 {
        let steps_x = ((x1 - x0) * 4.0).round() as i32;
        let steps_y = ((y1 - y0) * 4.0).round() as i32;
        for k in 0..=steps_x {
            if k % 4 != 0 {
                let x = x0 + k as f32 * 0.25;
                layer.segment(Vec3::new(x, y0, z0), Vec3::new(x, y1, z0), minor, 1.0);
            }
        }
        for k in 0..=steps_y {
            if k % 4 != 0 {
                let y = y0 + k as f32 * 0.25;
                layer.segment(Vec3::new(x0, y, z0), Vec3::new(x1, y, z0), minor, 1.0);
            }
        }
    }
    let step = if span > 60.0 {
        (span / 30.0).ceil()
    } else {
        1.0
    };
    // On the positive half-axes the axis lines replace the grid lines (no depth fighting).
    let mut x = x0;
    while x <= x1 + 1e-3 {
        let end = if x.abs() < 1e-3 { 0.0f32.max(y0) } else { y1 };
        if end > y0 {
            layer.segment(Vec3::new(x, y0, z0), Vec3::new(x, end, z0), major, 1.2);
        }
        x += step;
    }
    let mut y = y0;
    while y <= y1 + 1e-3 {
        let end = if y.abs() < 1e-3 { 0.0f32.max(x0) } else { x1 };
        if end > x0 {
            layer.segment(Vec3::new(x0, y, z0), Vec3::new(end, y, z0), major, 1.2);
        }
        y += step;
    }
    // Axes from the origin (at grid height) with a tick every metre.
    let o = Vec3::new(0.0, 0.0, z0);
    let len_x = x1.max(1.0);
    let len_y = y1.max(1.0);
    let len_z = (b.max[2] - z0).ceil().max(1.0);
    let tick = 0.06 * span.clamp(1.0, 20.0) / 2.0;
    let [cx, cy, cz] = frame.style.axis_colors;
    let axes = [
        (Vec3::X, len_x, cx, Vec3::Y),
        (Vec3::Y, len_y, cy, Vec3::X),
        (Vec3::Z, len_z, cz, Vec3::X),
    ];
    for (dir, len, color, across) in axes {
        layer.segment(o, o + dir * len, color, 3.0);
        let mut m = 1.0;
        while m <= len + 1e-3 {
            let c = o + dir * m;
            layer.segment(c - across * tick, c + across * tick, color, 2.0);
            m += step;
        }
    }
}

/// Tessellates `frame`.
pub fn build(frame: &SceneFrame, projector: Option<&Projector>) -> SceneGeometry {
    let mut g = SceneGeometry::default();
    let style = &frame.style;
    if style.show_grid {
        grid(&mut g.opaque, frame);
    }
    g.opaque.polyline(
        &frame.reference_path,
        &[],
        style.reference_color,
        style.reference_width_px,
        style.reference_dash,
        projector,
    );
    let [lo, hi] = frame.error_range;
    let span = (hi - lo).abs().max(1e-9);
    let colors: Vec<[f32; 4]> = (0..frame.flown_path.len())
        .map(|i| error_colormap((frame.flown_error.get(i).copied().unwrap_or(lo) - lo) / span))
        .collect();
    g.opaque.polyline(
        &frame.flown_path,
        &colors,
        error_colormap(0.0),
        style.path_width_px,
        0.0,
        projector,
    );
    for m in &frame.markers {
        g.opaque.sphere(Vec3::from(m.position), m.radius, m.color);
    }
    if let Some(v) = &frame.vehicle {
        g.opaque.vehicle(
            v,
            style.vehicle_scale,
            style.arm_length,
            style.x_frame,
            None,
        );
        if let Some(f) = frame.disturbance_force {
            g.opaque.arrow(
                Vec3::from(v.position),
                Vec3::from(f) * style.force_scale,
                3.0,
                DISTURBANCE_COLOR,
            );
        }
        if let Some(w) = frame.wind {
            // Pointing at the vehicle from upwind, its head just outside the drawn rotors: the air
            // arrives from the arrow's tail (the disturbance arrow starts at the vehicle).
            let arrow = Vec3::from(w) * style.wind_scale;
            let gap = arrow.normalize_or_zero() * (1.2 * style.arm_length * style.vehicle_scale);
            let tip = Vec3::from(v.position) - gap;
            g.opaque.arrow(tip - arrow, arrow, 3.0, style.wind_color);
        }
    }
    if let Some(ghost) = &frame.ghost {
        g.translucent.polyline(
            &ghost.path,
            &[],
            style.ghost_color,
            style.path_width_px,
            0.0,
            projector,
        );
        if let Some(v) = &ghost.vehicle {
            g.translucent.vehicle(
                v,
                style.vehicle_scale,
                style.arm_length,
                style.x_frame,
                Some(style.ghost_color),
            );
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_is_zyx() {
        // Pure yaw of 90 degrees maps body x to world y.
        let r = world_from_body([0.0, 0.0, std::f32::consts::FRAC_PI_2]);
        assert!((r * Vec3::X - Vec3::Y).length() < 1e-6);
        // Positive roll lifts body y toward world z.
        let r = world_from_body([0.3, 0.0, 0.0]);
        assert!((r * Vec3::Y).z > 0.0);
        // Positive pitch tilts body x toward world -z.
        let r = world_from_body([0.0, 0.3, 0.0]);
        assert!((r * Vec3::X).z < 0.0);
        // Composition order: Rz * Ry * Rx.
        let e = [0.1f32, -0.2, 0.7];
        let expect =
            Mat3::from_rotation_z(e[2]) * Mat3::from_rotation_y(e[1]) * Mat3::from_rotation_x(e[0]);
        assert!((world_from_body(e) - expect).abs_diff_eq(Mat3::ZERO, 1e-6));
    }

    #[test]
    fn rotor_layout_matches_eq_11() {
        // tau_x = K_t l (u2 - u4): rotor 2 on +y, rotor 4 on -y (a force up at +y rolls +x).
        assert_eq!(rotor_direction_body(1, false), Vec3::Y);
        assert_eq!(rotor_direction_body(3, false), Vec3::NEG_Y);
        // tau_y = K_t l (u1 - u3): with tau = r x F and z up, rotor 1 sits on -x, rotor 3 on +x.
        for i in 0..4 {
            let torque = (rotor_direction_body(i, false) * 0.2).cross(Vec3::Z);
            let expected = match i {
                0 => Vec3::new(0.0, 0.2, 0.0),
                1 => Vec3::new(0.2, 0.0, 0.0),
                2 => Vec3::new(0.0, -0.2, 0.0),
                _ => Vec3::new(-0.2, 0.0, 0.0),
            };
            assert!(
                (torque - expected).length() < 1e-6,
                "rotor {}: {torque}",
                i + 1
            );
        }
        assert!(rotor_spins_clockwise(0) && rotor_spins_clockwise(2));
        assert!(!rotor_spins_clockwise(1) && !rotor_spins_clockwise(3));
        // Both frames are drawn where the model puts the rotors, with the model's spins.
        for (frame, x) in [
            (crate::model::Frame::Plus, false),
            (crate::model::Frame::X, true),
        ] {
            for i in 0..4 {
                let [px, py] = frame.rotor_position(i);
                let d = rotor_direction_body(i, x);
                assert!((d.x - px as f32).abs() < 1e-6 && (d.y - py as f32).abs() < 1e-6);
                assert_eq!(rotor_spins_clockwise(i), frame.spin(i) > 0.0);
            }
        }
    }

    #[test]
    fn the_wind_arrow_points_downwind_at_the_vehicle_from_outside_its_rotors() {
        let mut frame = SceneFrame {
            vehicle: Some(VehiclePose {
                position: [1.0, 2.0, 3.0],
                ..Default::default()
            }),
            ..Default::default()
        };
        let wind_lines = |frame: &SceneFrame| -> Vec<LineSegment> {
            build(frame, None)
                .opaque
                .lines
                .into_iter()
                .filter(|l| l.c0 == crate::render::scene::WIND_COLOR)
                .collect()
        };
        assert!(wind_lines(&frame).is_empty(), "no wind, no arrow");
        frame.wind = Some([4.0, 0.0, 0.0]);
        let shaft = wind_lines(&frame);
        assert_eq!(shaft.len(), 1);
        let (a, b) = (
            Vec3::from_slice(&shaft[0].p0),
            Vec3::from_slice(&shaft[0].p1),
        );
        // Along +x (where the air moves), upwind of the vehicle (smaller x), ending outside the
        // drawn rotors (arm length times the drawing scale).
        let s = &frame.style;
        assert!(b.x > a.x && (b - a).y.abs() < 1e-6 && (b - a).z.abs() < 1e-6);
        assert!(b.x < 1.0 - s.arm_length * s.vehicle_scale, "{b}");
        // Shaft and head together: the wind times its scale.
        let head = 0.25 * 4.0 * s.wind_scale;
        assert!(((b - a).length() + head - 4.0 * s.wind_scale).abs() < 1e-5);
    }
}
