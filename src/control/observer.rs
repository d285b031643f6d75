//! The disturbance observers of the position (eq. 70) and attitude (eq. 83) subsystems.
//!
//! Generic form (eq. 17, second line corrected per docs/paper.md §3.2):
//! `z_dot = -l(x) (f(x) + g(x)(p(x) + U + z))`, `D_hat = z + p(x)`. With the paper's choice
//! `p(x) = l x`, `l = [0 | L]`, `L = diag(l_k)` and `g = [0; G]`, only the rate rows matter:
//! `p = L rate`, `z_dot = -L (f_rate + G (L rate + U + z))`. The estimation error then obeys
//! `D_tilde_dot = -L G D_tilde` (eq. 19): each axis converges at rate `l_k G_k` (Theorem 1).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::settings::{Describe, Range, Setting, Visitor};

/// The disturbance observers' settings (Section 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObserverConfig {
    /// Whether the observers and the robust inputs F^R, tau^R are on (off = the paper's comparison).
    pub enabled: bool,
    /// Gain l of `l_1 = [0 | l I_3]` (60 in the paper).
    pub position_gain: f64,
    /// Gain l of `l_2 = [0 | l I_3]` (5 in the paper).
    pub attitude_gain: f64,
}

impl Default for ObserverConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            position_gain: 60.0,
            attitude_gain: 5.0,
        }
    }
}

impl Describe for ObserverConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const ENABLED: Setting = Setting::new(
            "enabled",
            "observers",
            "disturbance observers and the robust inputs F^R, tau^R (eqs. 70-71, 83-84)",
        );
        const POSITION_GAIN: Setting = Setting::new(
            "position_gain",
            "position gain l₁",
            "observer gain of the position subsystem (60 in the paper)",
        )
        .range(Range::positive(1e4));
        const ATTITUDE_GAIN: Setting = Setting::new(
            "attitude_gain",
            "attitude gain l₂",
            "observer gain of the attitude subsystem (5 in the paper)",
        )
        .range(Range::positive(1e4));
        v.flag(&ENABLED, &mut self.enabled);
        v.number(&POSITION_GAIN, &mut self.position_gain);
        v.number(&ATTITUDE_GAIN, &mut self.attitude_gain);
    }
}

/// A disturbance observer of one subsystem with `p(x) = L x_rate`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceObserver {
    /// Diagonal of L (60 for position, 5 for attitude in the paper).
    pub gain: Vector3<f64>,
    /// Diagonal of G (1/m for position, 1/I for attitude).
    pub input_gain: Vector3<f64>,
}

impl DisturbanceObserver {
    /// `D_hat = z + p(x)`.
    #[inline]
    pub fn estimate(&self, z: &Vector3<f64>, rate: &Vector3<f64>) -> Vector3<f64> {
        z + self.gain.component_mul(rate)
    }

    /// `z_dot = -L (f_rate + G (p(x) + U + z))`, with `f_rate` the drift of the rate rows and `U` the
    /// applied input (force or torque).
    #[inline]
    pub fn z_dot(
        &self,
        z: &Vector3<f64>,
        rate: &Vector3<f64>,
        f_rate: &Vector3<f64>,
        input: &Vector3<f64>,
    ) -> Vector3<f64> {
        let p = self.gain.component_mul(rate);
        -self
            .gain
            .component_mul(&(f_rate + self.input_gain.component_mul(&(p + input + z))))
    }

    /// The convergence rate of each axis' estimation error, `lambda(l_D g)` (Theorem 1), 1/s.
    pub fn convergence_rate(&self) -> Vector3<f64> {
        self.gain.component_mul(&self.input_gain)
    }
}
