//! [`SceneFrame`]: the plain data one 3D frame shows, and how it is made from a [`Recording`].

use crate::telemetry::Recording;

use super::camera::Bounds3;

/// Most points kept of one path: the draw cost does not grow with the run length.
pub const MAX_PATH_POINTS: usize = 4096;

/// Colour of the reference path (gamma-space RGBA).
pub const REFERENCE_COLOR: [f32; 4] = [0.45, 0.72, 1.0, 1.0];
/// Colour of the ghost (second run) path and vehicle.
pub const GHOST_COLOR: [f32; 4] = [0.8, 0.8, 0.88, 0.3];
/// Colour of the disturbance-force arrow.
pub const DISTURBANCE_COLOR: [f32; 4] = [1.0, 0.3, 0.85, 1.0];
/// Colour of the wind arrow.
pub const WIND_COLOR: [f32; 4] = [0.35, 0.88, 0.98, 1.0];
/// Colour of the start marker.
pub const START_COLOR: [f32; 4] = [0.2, 0.85, 0.3, 1.0];
/// Colour of the end marker.
pub const END_COLOR: [f32; 4] = [0.95, 0.25, 0.2, 1.0];
/// Default background (gamma-space RGBA).
pub const BACKGROUND_COLOR: [f32; 4] = [0.105, 0.115, 0.135, 1.0];
/// Colours of the x, y and z axes (red, green, blue) on the dark background.
pub const AXIS_COLORS: [[f32; 4]; 3] = [
    [0.95, 0.25, 0.25, 1.0],
    [0.3, 0.9, 0.3, 1.0],
    [0.3, 0.5, 1.0, 1.0],
];

/// The colour map of the flown path: tracking error `t` in [0, 1] of the legend range, from
/// teal (small) through yellow to red (large). Gamma-space RGBA.
pub fn error_colormap(t: f32) -> [f32; 4] {
    const STOPS: [[f32; 3]; 5] = [
        [0.10, 0.75, 0.65],
        [0.45, 0.85, 0.30],
        [0.98, 0.85, 0.15],
        [0.98, 0.50, 0.10],
        [0.90, 0.15, 0.12],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [
        a[0] + (b[0] - a[0]) * f,
        a[1] + (b[1] - a[1]) * f,
        a[2] + (b[2] - a[2]) * f,
        1.0,
    ]
}

/// The colour of a rotor disc for a PWM duty `u` in [0, 1]: dark grey (idle) to orange (full).
pub fn pwm_colormap(u: f32) -> [f32; 4] {
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lo = [0.30, 0.32, 0.36];
    let hi = [1.0, 0.62, 0.12];
    [
        lo[0] + (hi[0] - lo[0]) * u,
        lo[1] + (hi[1] - lo[1]) * u,
        lo[2] + (hi[2] - lo[2]) * u,
        1.0,
    ]
}

/// Where the vehicle is and what its motors do.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VehiclePose {
    /// Position P in the world frame, m.
    pub position: [f32; 3],
    /// Euler angles [phi, theta, psi], rad; world_from_body = Rz(psi) Ry(theta) Rx(phi) (eq. 7).
    pub euler: [f32; 3],
    /// PWM duty of rotors 1..4 in [0, 1] (rotor 1 on -x body, 2 on +y, 3 on +x, 4 on -y: eq. 11).
    pub pwm: [f32; 4],
    /// Each rotor's efficiency when any is weakened or failed (`[[events]] kind = "rotor"`): its
    /// disc turns red as it weakens, and a failed one is crossed out. `None`: all healthy.
    pub rotor_efficiency: Option<[f32; 4]>,
    /// Where an attached payload sits, body frame, m (drawn hanging from the body).
    pub payload: Option<[f32; 3]>,
}

/// A second run drawn translucent for comparison.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Ghost {
    /// Its flown path, world frame, m.
    pub path: Vec<[f32; 3]>,
    /// Its vehicle at the same time, if any.
    pub vehicle: Option<VehiclePose>,
}

/// A marker sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marker {
    /// Centre, world frame, m.
    pub position: [f32; 3],
    /// Gamma-space RGBA.
    pub color: [f32; 4],
    /// Radius, m.
    pub radius: f32,
}

/// How a frame is drawn: sizes and colours that are not data.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneStyle {
    /// Factor the vehicle is drawn larger than life, so that it is visible at path scale.
    pub vehicle_scale: f32,
    /// Arm length l of the vehicle, m (Table 1: 0.20 m).
    pub arm_length: f32,
    /// Whether the rotors sit on an "x" (at 45°) rather than the paper's "+".
    pub x_frame: bool,
    /// Width of the flown path, pixels.
    pub path_width_px: f32,
    /// Width of the reference path, pixels.
    pub reference_width_px: f32,
    /// Dash period of the reference path along its arc, m (0: solid).
    pub reference_dash: f32,
    /// Length of the disturbance arrow per newton, m/N.
    pub force_scale: f32,
    /// Length of the wind arrow per m/s of wind, m/(m/s).
    pub wind_scale: f32,
    /// Whether to draw the ground grid and axes.
    pub show_grid: bool,
    /// Clear colour, gamma-space RGBA.
    pub background: [f32; 4],
    /// Grid lines every metre, gamma-space RGBA.
    pub grid_major: [f32; 4],
    /// Grid lines every 0.25 m (small scenes), gamma-space RGBA.
    pub grid_minor: [f32; 4],
    /// The x, y and z axes.
    pub axis_colors: [[f32; 4]; 3],
    /// The reference path.
    pub reference_color: [f32; 4],
    /// The ghost (second run) path and vehicle.
    pub ghost_color: [f32; 4],
    /// The wind arrow.
    pub wind_color: [f32; 4],
}

impl Default for SceneStyle {
    fn default() -> Self {
        Self {
            vehicle_scale: 3.0,
            arm_length: 0.2,
            x_frame: false,
            path_width_px: 3.0,
            reference_width_px: 2.0,
            reference_dash: 0.08,
            force_scale: 0.25,
            wind_scale: 0.1,
            show_grid: true,
            background: BACKGROUND_COLOR,
            grid_major: [0.34, 0.36, 0.41, 1.0],
            grid_minor: [0.21, 0.22, 0.255, 1.0],
            axis_colors: AXIS_COLORS,
            reference_color: REFERENCE_COLOR,
            ghost_color: GHOST_COLOR,
            wind_color: WIND_COLOR,
        }
    }
}

impl SceneStyle {
    /// These sizes on a near-white background (the app's light theme, figures for print):
    /// darker grid, axes, reference, ghost and wind so that each keeps its contrast. The flown
    /// path's error colour map and the rotor colours stay (their legend is the same in both).
    pub fn light(self) -> Self {
        Self {
            background: [0.965, 0.966, 0.972, 1.0],
            grid_major: [0.64, 0.66, 0.70, 1.0],
            grid_minor: [0.84, 0.85, 0.87, 1.0],
            axis_colors: [
                [0.80, 0.10, 0.10, 1.0],
                [0.10, 0.55, 0.10, 1.0],
                [0.10, 0.25, 0.85, 1.0],
            ],
            reference_color: [0.10, 0.38, 0.85, 1.0],
            ghost_color: [0.22, 0.22, 0.32, 0.35],
            wind_color: [0.0, 0.52, 0.72, 1.0],
            ..self
        }
    }
}

/// Everything one 3D frame shows, as plain data (world frame, z up, metres).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneFrame {
    /// Reference path P_d.
    pub reference_path: Vec<[f32; 3]>,
    /// Flown path P.
    pub flown_path: Vec<[f32; 3]>,
    /// Tracking error |e_1| at each point of `flown_path`, m (may be empty: then drawn at 0).
    pub flown_error: Vec<f32>,
    /// Error mapped to the two ends of [`error_colormap`], m.
    pub error_range: [f32; 2],
    /// The vehicle, if shown.
    pub vehicle: Option<VehiclePose>,
    /// Disturbance force d_p acting on the vehicle, world frame, N.
    pub disturbance_force: Option<[f32; 3]>,
    /// Wind velocity at the vehicle, world frame, m/s (drawn as an arrow pointing at the vehicle
    /// from upwind, in the direction the air moves).
    pub wind: Option<[f32; 3]>,
    /// A second run, drawn translucent.
    pub ghost: Option<Ghost>,
    /// Start/end (or other) markers.
    pub markers: Vec<Marker>,
    /// Sizes and colours.
    pub style: SceneStyle,
}

/// Indices `0..n` thinned to at most `max` (first and last kept), evenly spaced.
pub fn decimated_indices(n: usize, max: usize) -> impl Iterator<Item = usize> {
    let max = max.max(2);
    let count = n.min(max);
    (0..count).map(move |k| {
        if count <= 1 || n <= max {
            k
        } else {
            // Rounded even spacing that ends exactly at n - 1.
            (k * (n - 1) + (count - 1) / 2) / (count - 1)
        }
    })
}

fn to_f32(p: &[f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn decimate_points(points: &[[f64; 3]]) -> Vec<[f32; 3]> {
    decimated_indices(points.len(), MAX_PATH_POINTS)
        .map(|i| to_f32(&points[i]))
        .collect()
}

fn pose_of(rec: &Recording, i: usize) -> Option<VehiclePose> {
    let s = rec.samples.get(i)?;
    Some(VehiclePose {
        position: to_f32(&s.position),
        euler: to_f32(&s.attitude),
        pwm: s.pwm.map(|u| u as f32),
        ..Default::default()
    })
}

impl SceneFrame {
    /// The frame of `rec` at sample `upto_index` (inclusive; `None`: the last sample): the path
    /// flown so far coloured by |e_1|, the vehicle and the disturbance force at that sample, the
    /// whole `reference_path` (when empty: the recorded P_d), and start/end markers. The error
    /// range spans the whole recording so the colours do not shift while scrubbing. Paths are
    /// decimated to at most [`MAX_PATH_POINTS`].
    pub fn from_recording(
        rec: &Recording,
        upto_index: Option<usize>,
        reference_path: &[[f64; 3]],
    ) -> Self {
        let mut frame = Self::default();
        let recorded_ref: Vec<[f64; 3]>;
        let reference = if reference_path.is_empty() {
            recorded_ref = rec.samples.iter().map(|s| s.position_ref).collect();
            &recorded_ref[..]
        } else {
            reference_path
        };
        frame.reference_path = decimate_points(reference);
        let last = match (rec.len(), upto_index) {
            (0, _) => None,
            (n, Some(i)) => Some(i.min(n - 1)),
            (n, None) => Some(n - 1),
        };
        let max_error = rec
            .samples
            .iter()
            .map(|s| s.position_error_norm() as f32)
            .filter(|e| e.is_finite())
            .fold(0.0f32, f32::max);
        frame.error_range = [0.0, max_error.max(1e-3)];
        if let Some(last) = last {
            let shown = &rec.samples[..=last];
            for i in decimated_indices(shown.len(), MAX_PATH_POINTS) {
                frame.flown_path.push(to_f32(&shown[i].position));
                frame
                    .flown_error
                    .push(shown[i].position_error_norm() as f32);
            }
            frame.vehicle = pose_of(rec, last);
            frame.disturbance_force = Some(to_f32(&rec.samples[last].d_p));
        }
        let bounds = frame.bounds();
        let diag = bounds.diagonal().max(0.1);
        frame.style.reference_dash = 0.015 * diag;
        // Vehicle 1x to 3x life size, about 8 % of the scene; the largest force arrow 15 %.
        frame.style.vehicle_scale = (0.08 * diag / frame.style.arm_length).clamp(1.0, 3.0);
        let max_force = rec
            .samples
            .iter()
            .map(|s| (s.d_p[0].powi(2) + s.d_p[1].powi(2) + s.d_p[2].powi(2)).sqrt() as f32)
            .filter(|f| f.is_finite())
            .fold(0.0f32, f32::max);
        if max_force > 1e-6 {
            frame.style.force_scale = 0.15 * diag / max_force;
        }
        let radius = 0.012 * diag;
        if let Some(first) = rec.samples.first() {
            frame.markers.push(Marker {
                position: to_f32(&first.position),
                color: START_COLOR,
                radius,
            });
        } else if let Some(first) = frame.reference_path.first() {
            frame.markers.push(Marker {
                position: *first,
                color: START_COLOR,
                radius,
            });
        }
        if let Some(end) = frame.reference_path.last() {
            frame.markers.push(Marker {
                position: *end,
                color: END_COLOR,
                radius,
            });
        }
        frame
    }

    /// Adds the wind velocity at the vehicle, m/s (world frame); `strongest` (m/s, the largest
    /// speed of the run) sets the arrow's scale so that it does not change while the wind does:
    /// the strongest wind is as long as the largest disturbance arrow may be, 15 % of the scene.
    pub fn with_wind(mut self, velocity: [f64; 3], strongest: f64) -> Self {
        let diag = self.bounds().diagonal().max(0.1);
        if strongest.is_finite() && strongest > 1e-9 {
            self.style.wind_scale = 0.15 * diag / strongest as f32;
        }
        self.wind = Some(to_f32(&velocity));
        self
    }

    /// Adds `ghost` as the translucent second run, cut at `time`, s (`None`: the whole run), so
    /// that both vehicles can be shown at the same instant.
    pub fn with_ghost(mut self, ghost: &Recording, time: Option<f64>) -> Self {
        let last = match time {
            Some(t) => ghost.index_at(t),
            None => ghost.len().checked_sub(1),
        };
        let Some(last) = last else {
            return self;
        };
        let shown = &ghost.samples[..=last];
        self.ghost = Some(Ghost {
            path: decimated_indices(shown.len(), MAX_PATH_POINTS)
                .map(|i| to_f32(&shown[i].position))
                .collect(),
            vehicle: pose_of(ghost, last),
        });
        self
    }

    /// The box around everything drawn (paths, vehicles, markers).
    pub fn bounds(&self) -> Bounds3 {
        let mut b = Bounds3::from_points(self.reference_path.iter().chain(&self.flown_path));
        if let Some(g) = &self.ghost {
            for p in &g.path {
                b.include(*p);
            }
        }
        for v in self
            .vehicle
            .iter()
            .chain(self.ghost.iter().filter_map(|g| g.vehicle.as_ref()))
        {
            b.include(v.position);
        }
        for m in &self.markers {
            b.include(m.position);
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::telemetry::Sample;

    #[test]
    fn decimation_is_bounded_and_keeps_ends() {
        for n in [0usize, 1, 2, 5, 4096, 4097, 100_000] {
            let idx: Vec<usize> = decimated_indices(n, 100).collect();
            assert!(idx.len() <= 100);
            assert_eq!(idx.len(), n.min(100));
            if n > 0 {
                assert_eq!(idx[0], 0);
                assert_eq!(*idx.last().expect("non-empty"), n - 1);
                assert!(idx.windows(2).all(|w| w[0] < w[1]));
            }
        }
    }

    #[test]
    fn from_recording_bounds_long_runs() {
        let rec = Recording::from_samples(
            (0..50_000)
                .map(|i| Sample {
                    t: i as f64 * 1e-3,
                    position: [i as f64 * 1e-4, 0.0, 1.0],
                    e1: [0.01, 0.0, 0.0, 0.0, 0.0, 0.0],
                    ..Default::default()
                })
                .collect(),
        );
        let f = SceneFrame::from_recording(&rec, Some(30_000), &[]);
        assert!(f.flown_path.len() <= MAX_PATH_POINTS);
        assert!(f.reference_path.len() <= MAX_PATH_POINTS);
        assert_eq!(f.flown_path.len(), f.flown_error.len());
        let last = f.flown_path.last().expect("path");
        assert!((last[0] - 3.0).abs() < 1e-4);
        assert!(f.vehicle.is_some());
        assert_eq!(
            SceneFrame::from_recording(&Recording::default(), None, &[]).vehicle,
            None
        );
    }
}
