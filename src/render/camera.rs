//! An orbit camera in the world frame (z up, metres) and the bounds it frames.

use glam::{Mat4, Vec3, Vec4};

/// An axis-aligned box in the world frame, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds3 {
    /// Smallest corner.
    pub min: [f32; 3],
    /// Largest corner.
    pub max: [f32; 3],
}

impl Bounds3 {
    /// The empty box (`min > max`); [`Bounds3::include`] grows it.
    pub const EMPTY: Self = Self {
        min: [f32::INFINITY; 3],
        max: [f32::NEG_INFINITY; 3],
    };

    /// Whether no finite point has been included.
    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| self.min[k] > self.max[k])
    }

    /// Grows the box to contain `p` (non-finite points are ignored).
    pub fn include(&mut self, p: [f32; 3]) {
        if p.iter().all(|v| v.is_finite()) {
            for (k, v) in p.iter().enumerate() {
                self.min[k] = self.min[k].min(*v);
                self.max[k] = self.max[k].max(*v);
            }
        }
    }

    /// The box around a set of points.
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a [f32; 3]>) -> Self {
        let mut b = Self::EMPTY;
        for p in points {
            b.include(*p);
        }
        b
    }

    /// Centre of the box (the origin when empty).
    pub fn center(&self) -> [f32; 3] {
        if self.is_empty() {
            return [0.0; 3];
        }
        std::array::from_fn(|k| 0.5 * (self.min[k] + self.max[k]))
    }

    /// Length of the diagonal (0 when empty).
    pub fn diagonal(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let d = Vec3::from(self.max) - Vec3::from(self.min);
        d.length()
    }
}

/// A camera that orbits `target` at `distance`, z up.
///
/// `yaw` turns about the world z axis (0: the eye lies on the +x side of the target), `pitch`
/// lifts the eye above the x-y plane. Projection: right-handed, depth in [0, 1] (wgpu).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// Point looked at, world frame, m.
    pub target: [f32; 3],
    /// Azimuth of the eye about world z, rad.
    pub yaw: f32,
    /// Elevation of the eye above the x-y plane, rad (clamped to about ±89°).
    pub pitch: f32,
    /// Distance from the eye to the target, m.
    pub distance: f32,
    /// Vertical field of view, rad.
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: [0.0; 3],
            yaw: -60f32.to_radians(),
            pitch: 30f32.to_radians(),
            distance: 5.0,
            fov_y: 45f32.to_radians(),
        }
    }
}

const PITCH_LIMIT: f32 = 1.55;

impl OrbitCamera {
    /// The default view direction, framing `bounds` entirely (see [`OrbitCamera::fit`]).
    pub fn fitted(bounds: &Bounds3) -> Self {
        let mut camera = Self::default();
        camera.fit(bounds);
        camera
    }

    /// Keeps the view direction and moves target and distance so that the bounding sphere of
    /// `bounds` fits in the vertical field of view (with a small margin).
    pub fn fit(&mut self, bounds: &Bounds3) {
        if bounds.is_empty() {
            return;
        }
        self.target = bounds.center();
        let radius = (0.5 * bounds.diagonal()).max(0.05);
        self.distance = 1.1 * radius / (0.5 * self.fov_y).sin();
    }

    /// Eye position in the world frame, m.
    pub fn eye(&self) -> Vec3 {
        let pitch = self.pitch.clamp(-PITCH_LIMIT, PITCH_LIMIT);
        let dir = Vec3::new(
            pitch.cos() * self.yaw.cos(),
            pitch.cos() * self.yaw.sin(),
            pitch.sin(),
        );
        Vec3::from(self.target) + dir * self.distance.max(1e-3)
    }

    /// The view transform (world -> camera).
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::from(self.target), Vec3::Z)
    }

    /// Near and far clip distances, m.
    pub fn clip_range(&self) -> (f32, f32) {
        let d = self.distance.max(1e-3);
        ((0.01 * d).max(1e-3), 100.0 * d)
    }

    /// The projection (camera -> clip) for a viewport of the given aspect ratio (width / height).
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let (near, far) = self.clip_range();
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let fov = self.fov_y.clamp(0.05, 3.0);
        glam::camera::rh::proj::directx::perspective(fov, aspect, near, far)
    }

    /// World -> clip for a viewport of `size_px` = [width, height] pixels.
    pub fn clip_from_world(&self, size_px: [u32; 2]) -> Mat4 {
        let aspect = size_px[0].max(1) as f32 / size_px[1].max(1) as f32;
        self.clip_from_view(aspect) * self.view_from_world()
    }

    /// Where the line of sight through pixel `px` (from the top-left corner, y down) meets the
    /// horizontal plane at height `z`, world frame; `None` when it runs parallel to the plane or
    /// meets it behind the camera.
    pub fn world_on_plane_z(&self, px: [f32; 2], size_px: [u32; 2], z: f32) -> Option<[f32; 3]> {
        let inverse = self.clip_from_world(size_px).inverse();
        let ndc_x = 2.0 * px[0] / size_px[0].max(1) as f32 - 1.0;
        let ndc_y = 1.0 - 2.0 * px[1] / size_px[1].max(1) as f32;
        let unproject = |depth: f32| {
            let h = inverse * Vec4::new(ndc_x, ndc_y, depth, 1.0);
            Vec3::new(h.x, h.y, h.z) / h.w
        };
        let (near, far) = (unproject(0.0), unproject(1.0));
        let dir = far - near;
        if dir.z.abs() < 1e-9 {
            return None;
        }
        let t = (z - near.z) / dir.z;
        (t >= 0.0).then(|| (near + dir * t).to_array())
    }

    /// Where a world point lands, in pixels from the top-left corner (y down), or `None` when it
    /// is behind the near plane.
    pub fn pixel_from_world(&self, p_world: [f32; 3], size_px: [u32; 2]) -> Option<[f32; 2]> {
        let clip =
            self.clip_from_world(size_px) * Vec4::new(p_world[0], p_world[1], p_world[2], 1.0);
        if clip.z < 0.0 || clip.w <= 0.0 {
            return None;
        }
        let ndc_x = clip.x / clip.w;
        let ndc_y = clip.y / clip.w;
        Some([
            (ndc_x * 0.5 + 0.5) * size_px[0] as f32,
            (0.5 - ndc_y * 0.5) * size_px[1] as f32,
        ])
    }

    /// Turns the camera about the target by `d_yaw`, `d_pitch`, rad.
    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        self.yaw = (self.yaw + d_yaw) % std::f32::consts::TAU;
        self.pitch = (self.pitch + d_pitch).clamp(-PITCH_LIMIT, PITCH_LIMIT);
    }

    /// Multiplies the distance by `factor` (> 1 moves away).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance = (self.distance * factor).clamp(1e-3, 1e6);
        }
    }

    /// Moves the target in the view plane by a drag of (`dx`, `dy`) pixels in a viewport of
    /// `height_px` pixels, so that the point under the cursor follows it.
    pub fn pan(&mut self, dx: f32, dy: f32, height_px: f32) {
        let view = self.view_from_world().inverse();
        let right = view.x_axis.truncate();
        let up = view.y_axis.truncate();
        let metres_per_px = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height_px.max(1.0);
        let t = Vec3::from(self.target) + (-dx * right + dy * up) * metres_per_px;
        self.target = t.into();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_viewport_centre() {
        let cam = OrbitCamera::fitted(&Bounds3 {
            min: [-1.0, -1.0, 0.0],
            max: [1.0, 1.0, 2.0],
        });
        let p = cam
            .pixel_from_world(cam.target, [200, 100])
            .expect("in front");
        assert!(
            (p[0] - 100.0).abs() < 1e-3 && (p[1] - 50.0).abs() < 1e-3,
            "{p:?}"
        );
    }

    #[test]
    fn world_z_points_up_on_screen() {
        let cam = OrbitCamera::default();
        let lo = cam
            .pixel_from_world([0.0, 0.0, 0.0], [100, 100])
            .expect("in front");
        let hi = cam
            .pixel_from_world([0.0, 0.0, 1.0], [100, 100])
            .expect("in front");
        assert!(hi[1] < lo[1]);
    }

    #[test]
    fn fit_contains_the_box_corners() {
        let b = Bounds3 {
            min: [-3.0, -1.0, 0.0],
            max: [2.0, 4.0, 1.5],
        };
        let cam = OrbitCamera::fitted(&b);
        for i in 0..8 {
            let c = [
                if i & 1 == 0 { b.min[0] } else { b.max[0] },
                if i & 2 == 0 { b.min[1] } else { b.max[1] },
                if i & 4 == 0 { b.min[2] } else { b.max[2] },
            ];
            let p = cam.pixel_from_world(c, [100, 100]).expect("in front");
            assert!(
                (0.0..=100.0).contains(&p[0]) && (0.0..=100.0).contains(&p[1]),
                "{c:?} -> {p:?}"
            );
        }
    }
}
