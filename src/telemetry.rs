//! What the simulation publishes: one [`Sample`] per recorded step, collected in a [`Recording`].
//!
//! Views (renderer, plots, CLI output, export) read these types and nothing else: they never reach
//! into the controller. Every vector is a plain array so that it serialises to CSV/JSON directly.

use serde::{Deserialize, Serialize};

/// Number of terms of the position critic basis (eq. 75, docs/paper.md §4.1).
pub const POSITION_BASIS_LEN: usize = 9;
/// Number of terms of the attitude critic basis (eq. 89).
pub const ATTITUDE_BASIS_LEN: usize = 33;

/// Everything the closed loop computes at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Simulated time, s.
    pub t: f64,
    /// Position P in the inertial frame, m.
    pub position: [f64; 3],
    /// Velocity v in the inertial frame, m/s.
    pub velocity: [f64; 3],
    /// Euler angles Theta = [phi, theta, psi], rad.
    pub attitude: [f64; 3],
    /// Body rates omega = [p, q, r], rad/s.
    pub body_rates: [f64; 3],
    /// Desired position P_d, m.
    pub position_ref: [f64; 3],
    /// Desired velocity v_d, m/s.
    pub velocity_ref: [f64; 3],
    /// Desired Euler angles Theta_d = [phi_d, theta_d, psi_d] (roll/pitch from the attitude resolution
    /// through the command filter, yaw from the reference), rad.
    pub attitude_ref: [f64; 3],
    /// Desired body rates omega_d (eq. 85), rad/s.
    pub body_rates_ref: [f64; 3],
    /// Position-subsystem tracking error e_1 = x_1 - x_1d (eq. 73).
    pub e1: [f64; 6],
    /// Attitude-subsystem tracking error e_2 = x_2 - x_2d (eq. 87).
    pub e2: [f64; 6],
    /// True compound disturbance force d_p, N.
    pub d_p: [f64; 3],
    /// Observer estimate of d_p (eq. 70), N. Zero when the observers are off.
    pub d_p_hat: [f64; 3],
    /// True compound disturbance torque d_a, N·m.
    pub d_a: [f64; 3],
    /// Observer estimate of d_a (eq. 83), N·m. Zero when the observers are off.
    pub d_a_hat: [f64; 3],
    /// Position critic weights W_c1.
    pub w_c1: [f64; POSITION_BASIS_LEN],
    /// Attitude critic weights W_c2.
    #[serde(with = "array33")]
    pub w_c2: [f64; ATTITUDE_BASIS_LEN],
    /// PWM commanded by the controller (before saturation).
    pub pwm_cmd: [f64; 4],
    /// PWM the motors receive (clamped to [0, 1]).
    pub pwm: [f64; 4],
    /// Total thrust T the rotors produce, N.
    pub thrust: f64,
    /// Body torque tau the rotors produce, N·m.
    pub torque: [f64; 3],
    /// Resultant force F of eq. 6 (thrust and gravity) in the inertial frame, N.
    pub force_world: [f64; 3],
    /// HJB residuals e_c (eq. 43) of the position and attitude critics.
    pub hjb_residual: [f64; 2],
    /// The stabilising switch Pi (eq. 46) of the position and attitude critics.
    pub pi_flag: [bool; 2],
    /// Whether each motor's command was clipped by the [0, 1] saturation.
    pub saturated: [bool; 4],
    /// Whether the probing signal was being applied.
    pub probing: bool,
}

impl Sample {
    /// Euclidean norm of the position tracking error, m.
    pub fn position_error_norm(&self) -> f64 {
        (self.e1[0] * self.e1[0] + self.e1[1] * self.e1[1] + self.e1[2] * self.e1[2]).sqrt()
    }
}

/// A decimated time series of [`Sample`]s.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Recording {
    /// Samples in time order.
    pub samples: Vec<Sample>,
}

impl Recording {
    /// Whether nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// The last sample, if any.
    pub fn last(&self) -> Option<&Sample> {
        self.samples.last()
    }

    /// Index of the last sample at or before `t` (the first sample if `t` precedes it).
    pub fn index_at(&self, t: f64) -> Option<usize> {
        if self.samples.is_empty() {
            return None;
        }
        let i = self.samples.partition_point(|s| s.t <= t);
        Some(i.saturating_sub(1))
    }
}

impl Default for Sample {
    fn default() -> Self {
        Self {
            t: 0.0,
            position: [0.0; 3],
            velocity: [0.0; 3],
            attitude: [0.0; 3],
            body_rates: [0.0; 3],
            position_ref: [0.0; 3],
            velocity_ref: [0.0; 3],
            attitude_ref: [0.0; 3],
            body_rates_ref: [0.0; 3],
            e1: [0.0; 6],
            e2: [0.0; 6],
            d_p: [0.0; 3],
            d_p_hat: [0.0; 3],
            d_a: [0.0; 3],
            d_a_hat: [0.0; 3],
            w_c1: [0.0; POSITION_BASIS_LEN],
            w_c2: [0.0; ATTITUDE_BASIS_LEN],
            pwm_cmd: [0.0; 4],
            pwm: [0.0; 4],
            thrust: 0.0,
            torque: [0.0; 3],
            force_world: [0.0; 3],
            hjb_residual: [0.0; 2],
            pi_flag: [false; 2],
            saturated: [false; 4],
            probing: false,
        }
    }
}

/// Serde for `[f64; 33]` (serde derives arrays up to 32 only).
mod array33 {
    use super::ATTITUDE_BASIS_LEN;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(
        v: &[f64; ATTITUDE_BASIS_LEN],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<[f64; ATTITUDE_BASIS_LEN], D::Error> {
        let v = Vec::<f64>::deserialize(d)?;
        v.as_slice().try_into().map_err(|_| {
            D::Error::custom(format!(
                "expected {ATTITUDE_BASIS_LEN} weights, found {}",
                v.len()
            ))
        })
    }
}
