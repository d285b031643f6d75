//! A constant force and torque.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{Disturbance, DisturbanceKind, norm};
use crate::settings::{Describe, Range, Setting, Visitor};

/// Constant d_p and d_a.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constant {
    /// d_p, N (inertial frame).
    pub force: [f64; 3],
    /// d_a, N·m (body frame).
    pub torque: [f64; 3],
}

impl Disturbance for Constant {
    fn at(&self, _t: f64) -> (Vector3<f64>, Vector3<f64>) {
        (Vector3::from(self.force), Vector3::from(self.torque))
    }
}

impl DisturbanceKind for Constant {
    fn amplitude_bound(&self) -> (f64, f64) {
        (norm(&self.force), norm(&self.torque))
    }
}

impl Describe for Constant {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const FORCE: Setting = Setting::new("force", "force d_p", "constant force, inertial frame")
            .unit("N")
            .range(Range::symmetric(1e3));
        const TORQUE: Setting = Setting::new("torque", "torque d_a", "constant torque, body frame")
            .unit("N·m")
            .range(Range::symmetric(1e3));
        v.numbers(&FORCE, &mut self.force);
        v.numbers(&TORQUE, &mut self.torque);
    }
}
