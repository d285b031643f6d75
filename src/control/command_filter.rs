//! The command filter that gives the attitude loop Theta_d and its first two derivatives
//! (docs/paper.md §3.5: eqs. 85–86 need them; the paper does not say how it gets them).
//!
//! A critically-damped-by-default second-order low-pass per channel:
//! `x_f'' = w_n² (x_cmd - x_f) - 2 zeta w_n x_f'`. Its states are part of the closed loop's RK4.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::math::Real;
use crate::settings::{Describe, Range, Setting, Visitor};

/// Settings of the roll/pitch command filter.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandFilterConfig {
    /// Natural frequency, rad/s.
    pub natural_frequency: f64,
    /// Damping ratio.
    pub damping: f64,
    /// Largest roll/pitch command, rad (below pi/2).
    pub max_tilt: f64,
}

impl Default for CommandFilterConfig {
    fn default() -> Self {
        Self {
            natural_frequency: 20.0,
            damping: 1.0,
            max_tilt: 1.0,
        }
    }
}

impl Describe for CommandFilterConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const NATURAL_FREQUENCY: Setting = Setting::new(
            "natural_frequency",
            "natural frequency",
            "of the second-order filter on the resolved roll and pitch",
        )
        .unit("rad/s")
        .range(Range::positive(1e3));
        const DAMPING: Setting = Setting::new("damping", "damping ζ", "of the command filter")
            .range(Range::positive(100.0));
        const MAX_TILT: Setting =
            Setting::new("max_tilt", "max tilt", "largest roll/pitch command")
                .unit("rad")
                .range(Range::positive(1.5));
        v.number(&NATURAL_FREQUENCY, &mut self.natural_frequency);
        v.number(&DAMPING, &mut self.damping);
        v.number(&MAX_TILT, &mut self.max_tilt);
    }
}

/// The desired attitude Theta_d with its first two derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredAttitude<T: Real = f64> {
    /// Theta_d = [phi_d, theta_d, psi_d], rad.
    pub attitude: Vector3<T>,
    /// Its rate, rad/s.
    pub rate: Vector3<T>,
    /// Its acceleration, rad/s².
    pub accel: Vector3<T>,
}

/// Second-order command filter of one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandFilter<T: Real = f64> {
    /// Natural frequency w_n, rad/s.
    pub natural_frequency: T,
    /// Damping ratio zeta.
    pub damping: T,
}

impl<T: Real> CommandFilter<T> {
    /// The filtered acceleration `x_f''` for filter state `(x_f, x_f')` and command `x_cmd`.
    #[inline(always)]
    pub fn acceleration(&self, value: T, rate: T, command: T) -> T {
        let w = self.natural_frequency;
        w * w * (command - value) - T::splat(2.0) * self.damping * w * rate
    }
}

impl<T: Real> CommandFilter<T> {
    /// Filters the roll and pitch commands (eq. 82's phi_d, theta_d) through two channels whose
    /// states are `state = [phi_f, phi_f', theta_f, theta_f']`, writes their derivatives into
    /// `state_dot` (same layout) and returns Theta_d with its derivatives, yaw `[psi_d, psi_d',
    /// psi_d'']` taken from the reference as it is.
    #[inline(always)]
    pub fn roll_pitch(
        &self,
        state: &[T],
        command: [T; 2],
        yaw: [T; 3],
        state_dot: &mut [T],
    ) -> FilteredAttitude<T> {
        let roll_acc = self.acceleration(state[0], state[1], command[0]);
        let pitch_acc = self.acceleration(state[2], state[3], command[1]);
        state_dot[..4].copy_from_slice(&[state[1], roll_acc, state[3], pitch_acc]);
        FilteredAttitude {
            attitude: Vector3::new(state[0], state[2], yaw[0]),
            rate: Vector3::new(state[1], state[3], yaw[1]),
            accel: Vector3::new(roll_acc, pitch_acc, yaw[2]),
        }
    }
}
