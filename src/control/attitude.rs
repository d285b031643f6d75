//! Attitude resolution (eqs. 79–82), desired body rates (eq. 85) and the attitude steady-state
//! input (eq. 86).

use nalgebra::{Matrix3, Vector3};

use crate::math::{DetMath, Real};
use crate::model::{AttitudeTrig, MassProperties, gyroscopic_acceleration};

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
pub struct ResolvedAttitude<T: Real = f64> {
    /// Total lift T (eq. 79), N.
    pub thrust: T,
    /// Commanded roll phi_d (eq. 82), rad (before the command filter).
    pub roll: T,
    /// Commanded pitch theta_d (eq. 82), rad (before the command filter).
    pub pitch: T,
}

/// Eqs. 79 and 82: the total lift and the roll/pitch that realise the commanded force `F` (eq. 77)
/// given the vehicle's roll, pitch and yaw. The denominator `F_z + m g` is kept above 5 % of `m g`
/// so that a commanded free fall does not flip the attitude command; tilt is limited to `max_tilt`.
#[inline(always)]
pub fn resolve_attitude<T: Real>(
    vehicle: &impl MassProperties<T>,
    force: &Vector3<T>,
    attitude: &AttitudeTrig<T>,
    extraction: RollExtraction,
    max_tilt: T,
) -> ResolvedAttitude<T> {
    let mg = vehicle.mass() * vehicle.gravity();
    let lift_z = force[2] + mg;
    let thrust = lift_z / (attitude.cf * attitude.ct);
    let (sp, cp) = (attitude.sp, attitude.cp);
    let denom = lift_z.max(T::splat(0.05) * mg);
    let pitch_tan = (force[0] * cp + force[1] * sp) / denom;
    let pitch = pitch_tan.atan().clamp(-max_tilt, max_tilt);
    let c = match extraction {
        RollExtraction::DesiredPitch => {
            // cos(atan(u)) = 1 / sqrt(1 + u^2), unless the tilt limit clipped the pitch.
            let unclipped = pitch.abs().lt(max_tilt);
            let exact = T::one() / (T::one() + pitch_tan * pitch_tan).sqrt();
            if T::all(unclipped) {
                exact
            } else {
                T::select(unclipped, exact, pitch.cos())
            }
        }
        RollExtraction::ActualPitch => attitude.ct,
    };
    let roll = (c * (force[0] * sp - force[1] * cp) / denom)
        .atan()
        .clamp(-max_tilt, max_tilt);
    ResolvedAttitude {
        thrust,
        roll,
        pitch,
    }
}

/// Eq. 85 and its derivative: `omega_d = W^-1(Theta_d) Theta_d'` and
/// `omega_d' = W^-1(Theta_d) Theta_d'' + d/dt(W^-1(Theta_d)) Theta_d'`.
#[inline(always)]
pub fn desired_body_rates<T: Real>(
    attitude_d: &Vector3<T>,
    attitude_d_rate: &Vector3<T>,
    attitude_d_accel: &Vector3<T>,
) -> (Vector3<T>, Vector3<T>) {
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
#[inline(always)]
pub fn steady_state_torque<T: Real>(
    vehicle: &impl MassProperties<T>,
    rates_d: &Vector3<T>,
    rates_d_dot: &Vector3<T>,
) -> Vector3<T> {
    let gyro = gyroscopic_acceleration(vehicle, rates_d);
    let inertia = vehicle.inertia();
    Vector3::new(
        inertia[0] * (rates_d_dot[0] - gyro[0]),
        inertia[1] * (rates_d_dot[1] - gyro[1]),
        inertia[2] * (rates_d_dot[2] - gyro[2]),
    )
}

/// Eq. 72: `F_d = g_1^+(x_1d) (x_1d' - f_1(x_1d)) = m a_d + k v_d`.
#[inline(always)]
pub fn steady_state_force<T: Real>(
    vehicle: &impl MassProperties<T>,
    velocity_d: &Vector3<T>,
    accel_d: &Vector3<T>,
) -> Vector3<T> {
    let (mass, drag) = (vehicle.mass(), vehicle.drag());
    Vector3::new(
        mass * accel_d[0] + drag[0] * velocity_d[0],
        mass * accel_d[1] + drag[1] * velocity_d[1],
        mass * accel_d[2] + drag[2] * velocity_d[2],
    )
}

// ---------------------------------------------------------------------------------------------
// Rotation matrices: what the geometric baselines (SE(3), and LQR and PID, which take the SE(3)
// desired attitude) share.

/// The desired attitude from the desired force direction and the reference yaw.
pub fn desired_attitude(force_world: &Vector3<f64>, yaw: f64) -> Matrix3<f64> {
    let b3 = force_world.normalize();
    let (s, c) = yaw.dsin_cos();
    let c1 = Vector3::new(c, s, 0.0);
    let b2 = b3.cross(&c1).normalize();
    let b1 = b2.cross(&b3);
    Matrix3::from_columns(&[b1, b2, b3])
}

/// Z-Y-X Euler angles `[phi, theta, psi]` of a rotation (the inverse of eq. 7).
pub fn euler_from_rotation(r: &Matrix3<f64>) -> Vector3<f64> {
    let theta = (-r[(2, 0)]).clamp(-1.0, 1.0).dasin();
    let phi = r[(2, 1)].datan2(r[(2, 2)]);
    let psi = r[(1, 0)].datan2(r[(0, 0)]);
    Vector3::new(phi, theta, psi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::world_from_body;

    #[test]
    fn desired_attitude_points_the_thrust_along_the_force_with_the_yaw() {
        let f = Vector3::new(1.0, -2.0, 15.0);
        let r = desired_attitude(&f, 0.4);
        assert!((r.column(2) - f.normalize()).norm() < 1e-12);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        // Hover: the desired attitude is the pure yaw.
        let hover = desired_attitude(&Vector3::new(0.0, 0.0, 1.0), 0.4);
        assert!((hover - world_from_body(&Vector3::new(0.0, 0.0, 0.4))).norm() < 1e-12);
        assert!((euler_from_rotation(&hover) - Vector3::new(0.0, 0.0, 0.4)).norm() < 1e-12);
    }
}
