//! Attitude resolution (eqs. 79–82), desired body rates (eq. 85) and the attitude steady-state
//! input (eq. 86).

use crate::math::DetMath;
use nalgebra::Vector3;

use crate::model::{AttitudeTrig, Vehicle, gyroscopic_acceleration};

/// Which pitch the roll formula of eq. 82 uses (docs/paper.md §3.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollExtraction {
    /// `phi_d = atan(cos(theta_d) (F_x s_psi - F_y c_psi) / (F_z + m g))`: the exact inversion of
    /// eq. 78 (the default).
    #[default]
    DesiredPitch,
    /// The paper's printed `c_theta` with the vehicle's actual pitch.
    ActualPitch,
}

impl RollExtraction {
    /// The TOML names, in the order of the variants.
    pub const NAMES: &'static [&'static str] = &["desired_pitch", "actual_pitch"];
    /// The TOML name.
    pub fn name(&self) -> &'static str {
        match self {
            RollExtraction::DesiredPitch => "desired_pitch",
            RollExtraction::ActualPitch => "actual_pitch",
        }
    }
    /// The variant of a TOML name.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "desired_pitch" => Some(RollExtraction::DesiredPitch),
            "actual_pitch" => Some(RollExtraction::ActualPitch),
            _ => None,
        }
    }
}

/// Output of the attitude resolution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResolvedAttitude {
    /// Total lift T (eq. 79), N.
    pub thrust: f64,
    /// Commanded roll phi_d (eq. 82), rad (before the command filter).
    pub roll: f64,
    /// Commanded pitch theta_d (eq. 82), rad (before the command filter).
    pub pitch: f64,
}

/// Eqs. 79 and 82: the total lift and the roll/pitch that realise the commanded force `F` (eq. 77)
/// given the vehicle's roll, pitch and yaw. The denominator `F_z + m g` is kept above 5 % of `m g`
/// so that a commanded free fall does not flip the attitude command; tilt is limited to `max_tilt`.
pub fn resolve_attitude(
    vehicle: &Vehicle,
    force: &Vector3<f64>,
    attitude: &AttitudeTrig,
    extraction: RollExtraction,
    max_tilt: f64,
) -> ResolvedAttitude {
    let mg = vehicle.mass * vehicle.gravity;
    let lift_z = force[2] + mg;
    let thrust = lift_z / (attitude.cf * attitude.ct);
    let (sp, cp) = (attitude.sp, attitude.cp);
    let denom = lift_z.max(0.05 * mg);
    let pitch_tan = (force[0] * cp + force[1] * sp) / denom;
    let pitch = pitch_tan.datan().clamp(-max_tilt, max_tilt);
    let c = match extraction {
        // cos(atan(u)) = 1 / sqrt(1 + u^2) (unless the tilt limit clipped the pitch).
        RollExtraction::DesiredPitch if pitch.abs() < max_tilt => {
            1.0 / (1.0 + pitch_tan * pitch_tan).sqrt()
        }
        RollExtraction::DesiredPitch => pitch.dcos(),
        RollExtraction::ActualPitch => attitude.ct,
    };
    let roll = (c * (force[0] * sp - force[1] * cp) / denom)
        .datan()
        .clamp(-max_tilt, max_tilt);
    ResolvedAttitude {
        thrust,
        roll,
        pitch,
    }
}

/// Eq. 85 and its derivative: `omega_d = W^-1(Theta_d) Theta_d'` and
/// `omega_d' = W^-1(Theta_d) Theta_d'' + d/dt(W^-1(Theta_d)) Theta_d'`.
pub fn desired_body_rates(
    attitude_d: &Vector3<f64>,
    attitude_d_rate: &Vector3<f64>,
    attitude_d_accel: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    // W^-1 and its derivative do not depend on yaw.
    let trig = AttitudeTrig::roll_pitch(attitude_d[0], attitude_d[1]);
    let m = trig.body_rates_from_euler_rates();
    let m_dot = trig.body_rates_from_euler_rates_dot(attitude_d_rate);
    (
        m * attitude_d_rate,
        m * attitude_d_accel + m_dot * attitude_d_rate,
    )
}

/// Eq. 86 (dot restored per docs/paper.md §3.3): `tau_d = g_2^+(x_2d) (x_2d' - f_2(x_2d))`. The
/// pseudo-inverse of `g_2 = [0; I^-1]` keeps the rate rows: `tau_d = I (omega_d' + I^-1 (omega_d x I omega_d))`.
pub fn steady_state_torque(
    vehicle: &Vehicle,
    rates_d: &Vector3<f64>,
    rates_d_dot: &Vector3<f64>,
) -> Vector3<f64> {
    let gyro = gyroscopic_acceleration(vehicle, rates_d);
    Vector3::new(
        vehicle.inertia[0] * (rates_d_dot[0] - gyro[0]),
        vehicle.inertia[1] * (rates_d_dot[1] - gyro[1]),
        vehicle.inertia[2] * (rates_d_dot[2] - gyro[2]),
    )
}

/// Eq. 72: `F_d = g_1^+(x_1d) (x_1d' - f_1(x_1d)) = m a_d + k v_d`.
pub fn steady_state_force(
    vehicle: &Vehicle,
    velocity_d: &Vector3<f64>,
    accel_d: &Vector3<f64>,
) -> Vector3<f64> {
    Vector3::new(
        vehicle.mass * accel_d[0] + vehicle.drag[0] * velocity_d[0],
        vehicle.mass * accel_d[1] + vehicle.drag[1] * velocity_d[1],
        vehicle.mass * accel_d[2] + vehicle.drag[2] * velocity_d[2],
    )
}
