//! Desired trajectories P_d(t), psi_d(t) with analytic derivatives (Assumption 3).

use crate::math::DetMath;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The desired trajectory and the derivatives the controller needs at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceSample {
    /// P_d, m.
    pub position: Vector3<f64>,
    /// v_d = dP_d/dt, m/s.
    pub velocity: Vector3<f64>,
    /// a_d = d²P_d/dt², m/s².
    pub acceleration: Vector3<f64>,
    /// psi_d, rad.
    pub yaw: f64,
    /// dpsi_d/dt, rad/s.
    pub yaw_rate: f64,
    /// d²psi_d/dt², rad/s².
    pub yaw_accel: f64,
}

/// A trajectory the vehicle is asked to follow: the template every reference fulfils.
pub trait Reference {
    /// The desired position, yaw and their derivatives at time `t` (s).
    fn sample(&self, t: f64) -> ReferenceSample;
}

/// Desired yaw: `psi_d(t) = value + rate * t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawProfile {
    /// psi_d at t = 0, rad.
    #[serde(default)]
    pub value: f64,
    /// Constant yaw rate, rad/s.
    #[serde(default)]
    pub rate: f64,
}

impl Default for YawProfile {
    fn default() -> Self {
        Self {
            value: std::f64::consts::PI / 12.0,
            rate: 0.0,
        }
    }
}

/// The reference trajectories quadsim ships.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// The paper's helix: `P_d = [c_x + r cos(w t), c_y + r sin(w t), z0 + climb t]`.
    Helix {
        /// Radius r, m.
        radius: f64,
        /// Angular rate w, rad/s.
        omega: f64,
        /// Climb rate, m/s.
        climb_rate: f64,
        /// Height at t = 0, m.
        z0: f64,
        /// Centre [c_x, c_y], m.
        #[serde(default)]
        center: [f64; 2],
        /// Desired yaw.
        #[serde(default)]
        yaw: YawProfile,
    },
    /// Hold a point.
    Hover {
        /// Position to hold, m.
        position: [f64; 3],
        /// Desired yaw.
        #[serde(default)]
        yaw: YawProfile,
    },
    /// A horizontal circle at constant height.
    Circle {
        /// Centre, m.
        center: [f64; 3],
        /// Radius, m.
        radius: f64,
        /// Angular rate, rad/s.
        omega: f64,
        /// Desired yaw.
        #[serde(default)]
        yaw: YawProfile,
    },
    /// A Lissajous curve `P_d,i = c_i + A_i sin(w_i t + phase_i)`; A = [a, a/2, 0], w = [w, 2w, 0]
    /// is a figure-eight.
    Lissajous {
        /// Centre, m.
        center: [f64; 3],
        /// Amplitudes A_i, m.
        amplitude: [f64; 3],
        /// Angular frequencies w_i, rad/s.
        omega: [f64; 3],
        /// Phases, rad.
        #[serde(default)]
        phase: [f64; 3],
        /// Desired yaw.
        #[serde(default)]
        yaw: YawProfile,
    },
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::paper_helix()
    }
}

impl ReferenceSpec {
    /// Section 5: `P_d = [0.5 cos 0.5t, 0.5 sin 0.5t, 0.05t + 0.5]`, `psi_d = pi/12`.
    pub fn paper_helix() -> Self {
        ReferenceSpec::Helix {
            radius: 0.5,
            omega: 0.5,
            climb_rate: 0.05,
            z0: 0.5,
            center: [0.0, 0.0],
            yaw: YawProfile::default(),
        }
    }

    /// The yaw profile of any reference.
    pub fn yaw(&self) -> &YawProfile {
        match self {
            ReferenceSpec::Helix { yaw, .. }
            | ReferenceSpec::Hover { yaw, .. }
            | ReferenceSpec::Circle { yaw, .. }
            | ReferenceSpec::Lissajous { yaw, .. } => yaw,
        }
    }

    /// Short name of the kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            ReferenceSpec::Helix { .. } => "helix",
            ReferenceSpec::Hover { .. } => "hover",
            ReferenceSpec::Circle { .. } => "circle",
            ReferenceSpec::Lissajous { .. } => "lissajous",
        }
    }
}

/// `a cos(w t)`-style harmonic with its first two derivatives.
fn harmonic_cos(a: f64, w: f64, t: f64) -> (f64, f64, f64) {
    let (s, c) = (w * t).dsin_cos();
    (a * c, -a * w * s, -a * w * w * c)
}

fn harmonic_sin(a: f64, w: f64, phase: f64, t: f64) -> (f64, f64, f64) {
    let (s, c) = (w * t + phase).dsin_cos();
    (a * s, a * w * c, -a * w * w * s)
}

impl Reference for ReferenceSpec {
    fn sample(&self, t: f64) -> ReferenceSample {
        let yaw = *self.yaw();
        let mut out = ReferenceSample {
            yaw: yaw.value + yaw.rate * t,
            yaw_rate: yaw.rate,
            yaw_accel: 0.0,
            ..Default::default()
        };
        match *self {
            ReferenceSpec::Helix {
                radius,
                omega,
                climb_rate,
                z0,
                center,
                ..
            } => {
                let (x, vx, ax) = harmonic_cos(radius, omega, t);
                let (y, vy, ay) = harmonic_sin(radius, omega, 0.0, t);
                out.position = Vector3::new(center[0] + x, center[1] + y, z0 + climb_rate * t);
                out.velocity = Vector3::new(vx, vy, climb_rate);
                out.acceleration = Vector3::new(ax, ay, 0.0);
            }
            ReferenceSpec::Hover { position, .. } => {
                out.position = Vector3::from(position);
            }
            ReferenceSpec::Circle {
                center,
                radius,
                omega,
                ..
            } => {
                let (x, vx, ax) = harmonic_cos(radius, omega, t);
                let (y, vy, ay) = harmonic_sin(radius, omega, 0.0, t);
                out.position = Vector3::new(center[0] + x, center[1] + y, center[2]);
                out.velocity = Vector3::new(vx, vy, 0.0);
                out.acceleration = Vector3::new(ax, ay, 0.0);
            }
            ReferenceSpec::Lissajous {
                center,
                amplitude,
                omega,
                phase,
                ..
            } => {
                for i in 0..3 {
                    let (p, v, a) = harmonic_sin(amplitude[i], omega[i], phase[i], t);
                    out.position[i] = center[i] + p;
                    out.velocity[i] = v;
                    out.acceleration[i] = a;
                }
            }
        }
        out
    }
}
