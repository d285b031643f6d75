//! Wind: the air's velocity in the world frame as a function of time, a steady part plus a
//! discrete 1-cosine gust (MIL-F-8785C's discrete gust shape). The plant feels it through the
//! aerodynamic force of the air-relative velocity ([`crate::model::wind_force_world`]); the
//! controller does not know it (its observers see it as part of d_p).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::math::DetMath;
use crate::settings::{Describe, Range, Setting, Visitor};

/// A discrete gust `v(t) = peak (1 - cos(2 pi (t - start) / duration)) / 2` for
/// `start <= t <= start + duration`, zero otherwise.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gust {
    /// When the gust begins, s.
    pub start: f64,
    /// How long it lasts, s (0: no gust).
    pub duration: f64,
    /// Its peak velocity, m/s (world frame).
    pub peak: [f64; 3],
}

impl Gust {
    /// The gust's velocity at `t`.
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        let s = t - self.start;
        if self.duration <= 0.0 || s < 0.0 || s > self.duration {
            return Vector3::zeros();
        }
        let shape = 0.5 * (1.0 - (std::f64::consts::TAU * s / self.duration).dcos());
        Vector3::from(self.peak) * shape
    }
}

impl Describe for Gust {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const START: Setting = Setting::new("start", "start", "when the gust begins")
            .unit("s")
            .range(Range::closed(0.0, 1e6));
        const DURATION: Setting = Setting::new(
            "duration",
            "duration",
            "how long the gust lasts; 0 for no gust",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e4));
        const PEAK: Setting = Setting::new("peak", "peak", "peak gust velocity, world frame")
            .unit("m/s")
            .range(Range::symmetric(100.0));
        v.number(&START, &mut self.start);
        v.number(&DURATION, &mut self.duration);
        v.numbers(&PEAK, &mut self.peak);
    }
}

/// The scenario's `[wind]`.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// Steady wind velocity, m/s (world frame; the direction the air moves to).
    pub velocity: [f64; 3],
    /// A discrete 1-cosine gust on top of it.
    pub gust: Gust,
}

impl WindConfig {
    /// Whether every setting is at its default (nothing to write out).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether there is no wind at all (the plant then skips the wind force).
    pub fn is_calm(&self) -> bool {
        self.velocity == [0.0; 3] && (self.gust.duration <= 0.0 || self.gust.peak == [0.0; 3])
    }

    /// The wind velocity at `t`, m/s (world frame).
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        Vector3::from(self.velocity) + self.gust.velocity_at(t)
    }
}

impl Describe for WindConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const VELOCITY: Setting = Setting::new(
            "velocity",
            "steady wind",
            "steady wind velocity, world frame (the direction the air moves to)",
        )
        .unit("m/s")
        .range(Range::symmetric(100.0));
        v.numbers(&VELOCITY, &mut self.velocity);
        v.section("gust", "1-cosine gust", &mut |v| self.gust.describe(v));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gust_rises_to_its_peak_at_half_its_duration_and_ends_at_zero() {
        let g = Gust {
            start: 2.0,
            duration: 4.0,
            peak: [3.0, 0.0, -1.0],
        };
        assert_eq!(g.velocity_at(1.9), Vector3::zeros());
        assert!((g.velocity_at(4.0) - Vector3::new(3.0, 0.0, -1.0)).norm() < 1e-12);
        assert!(g.velocity_at(6.0).norm() < 1e-12);
        assert_eq!(g.velocity_at(6.1), Vector3::zeros());
        assert!(
            (g.velocity_at(3.0)[0] - 1.5).abs() < 1e-12,
            "half-way up at a quarter"
        );
    }
}
