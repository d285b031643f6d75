//! The command filter that gives the attitude loop Theta_d and its first two derivatives
//! (REFERENCE.md item 5: eqs. 85–86 need them; the paper does not say how it gets them).
//!
//! A critically-damped-by-default second-order low-pass per channel:
//! `x_f'' = w_n² (x_cmd - x_f) - 2 zeta w_n x_f'`. Its states are part of the closed loop's RK4.

/// Second-order command filter of one channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandFilter {
    /// Natural frequency w_n, rad/s.
    pub natural_frequency: f64,
    /// Damping ratio zeta.
    pub damping: f64,
}

impl CommandFilter {
    /// The filtered acceleration `x_f''` for filter state `(x_f, x_f')` and command `x_cmd`.
    #[inline]
    pub fn acceleration(&self, value: f64, rate: f64, command: f64) -> f64 {
        let w = self.natural_frequency;
        w * w * (command - value) - 2.0 * self.damping * w * rate
    }
}
