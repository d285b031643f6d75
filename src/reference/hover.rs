//! Holding a point.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw};
use crate::settings::{Describe, Range, Setting, Visitor};

/// `P_d = position`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hover {
    /// Position to hold, m.
    pub position: [f64; 3],
    /// Desired yaw.
    #[serde(default)]
    pub yaw: YawProfile,
}

impl Default for Hover {
    fn default() -> Self {
        Self {
            position: [0.0, 0.0, 1.0],
            yaw: YawProfile::default(),
        }
    }
}

impl Reference for Hover {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        out.position = Vector3::from(self.position);
        out
    }
}

impl ReferenceKind for Hover {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Hover {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const POSITION: Setting = Setting::new("position", "position", "the point to hold")
            .unit("m")
            .range(Range::symmetric(1e4));
        v.numbers(&POSITION, &mut self.position);
        describe_yaw(&mut self.yaw, v);
    }
}
