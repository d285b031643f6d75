//! No disturbance.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{Disturbance, DisturbanceKind};
use crate::settings::{Describe, Visitor};

/// d_p = d_a = 0.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoDisturbance {}

impl Disturbance for NoDisturbance {
    fn at(&self, _t: f64) -> (Vector3<f64>, Vector3<f64>) {
        (Vector3::zeros(), Vector3::zeros())
    }
}

impl DisturbanceKind for NoDisturbance {
    fn amplitude_bound(&self) -> (f64, f64) {
        (0.0, 0.0)
    }
}

impl Describe for NoDisturbance {
    fn describe(&mut self, _v: &mut dyn Visitor) {}
}
