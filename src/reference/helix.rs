//! The paper's helix (Section 5).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{
    Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw, horizontal_circle,
};
use crate::settings::{Describe, Range, Setting, Visitor};

/// `P_d = [c_x + r cos(w t), c_y + r sin(w t), z0 + climb t]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Helix {
    /// Radius r, m.
    pub radius: f64,
    /// Angular rate w, rad/s.
    pub omega: f64,
    /// Climb rate, m/s.
    pub climb_rate: f64,
    /// Height at t = 0, m.
    pub z0: f64,
    /// Centre [c_x, c_y], m.
    #[serde(default)]
    pub center: [f64; 2],
    /// Desired yaw.
    #[serde(default)]
    pub yaw: YawProfile,
}

impl Default for Helix {
    /// Section 5: `P_d = [0.5 cos 0.5t, 0.5 sin 0.5t, 0.05t + 0.5]`, `psi_d = pi/12`.
    fn default() -> Self {
        Self {
            radius: 0.5,
            omega: 0.5,
            climb_rate: 0.05,
            z0: 0.5,
            center: [0.0, 0.0],
            yaw: YawProfile::default(),
        }
    }
}

impl Reference for Helix {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        let (p, v, a) = horizontal_circle(self.center, self.radius, self.omega, t);
        out.position = Vector3::new(p[0], p[1], self.z0 + self.climb_rate * t);
        out.velocity = Vector3::new(v[0], v[1], self.climb_rate);
        out.acceleration = Vector3::new(a[0], a[1], 0.0);
        out
    }
}

impl ReferenceKind for Helix {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Helix {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const RADIUS: Setting = Setting::new("radius", "radius r", "radius of the helix")
            .unit("m")
            .range(Range::closed(0.0, 1e3));
        const OMEGA: Setting = Setting::new("omega", "angular rate ω", "rate around the axis")
            .unit("rad/s")
            .range(Range::symmetric(100.0));
        const CLIMB: Setting = Setting::new("climb_rate", "climb rate", "vertical speed")
            .unit("m/s")
            .range(Range::symmetric(100.0));
        const Z0: Setting = Setting::new("z0", "start height z₀", "height at t = 0")
            .unit("m")
            .range(Range::symmetric(1e4));
        const CENTER: Setting = Setting::new("center", "centre [x, y]", "axis of the helix")
            .unit("m")
            .range(Range::symmetric(1e4));
        v.number(&RADIUS, &mut self.radius);
        v.number(&OMEGA, &mut self.omega);
        v.number(&CLIMB, &mut self.climb_rate);
        v.number(&Z0, &mut self.z0);
        v.numbers(&CENTER, &mut self.center);
        describe_yaw(&mut self.yaw, v);
    }
}
