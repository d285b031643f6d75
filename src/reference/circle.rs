//! A horizontal circle at constant height.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{
    Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw, horizontal_circle,
};
use crate::settings::{Describe, Range, Setting, Visitor};

/// `P_d = [c_x + r cos(w t), c_y + r sin(w t), c_z]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre, m.
    pub center: [f64; 3],
    /// Radius, m.
    pub radius: f64,
    /// Angular rate, rad/s.
    pub omega: f64,
    /// Desired yaw.
    #[serde(default)]
    pub yaw: YawProfile,
}

impl Default for Circle {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0, 1.0],
            radius: 0.5,
            omega: 0.5,
            yaw: YawProfile::default(),
        }
    }
}

impl Reference for Circle {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        let c = self.center;
        let (p, v, a) = horizontal_circle([c[0], c[1]], self.radius, self.omega, t);
        out.position = Vector3::new(p[0], p[1], c[2]);
        out.velocity = Vector3::new(v[0], v[1], 0.0);
        out.acceleration = Vector3::new(a[0], a[1], 0.0);
        out
    }
}

impl ReferenceKind for Circle {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Circle {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const CENTER: Setting = Setting::new("center", "centre", "centre of the circle")
            .unit("m")
            .range(Range::symmetric(1e4));
        const RADIUS: Setting = Setting::new("radius", "radius r", "radius of the circle")
            .unit("m")
            .range(Range::closed(0.0, 1e3));
        const OMEGA: Setting = Setting::new("omega", "angular rate ω", "rate around the centre")
            .unit("rad/s")
            .range(Range::symmetric(100.0));
        v.numbers(&CENTER, &mut self.center);
        v.number(&RADIUS, &mut self.radius);
        v.number(&OMEGA, &mut self.omega);
        describe_yaw(&mut self.yaw, v);
    }
}
