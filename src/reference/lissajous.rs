//! Lissajous curves (a figure-eight among them).

use serde::{Deserialize, Serialize};

use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw, harmonic_sin};
use crate::settings::{Describe, Range, Setting, Visitor};

/// `P_d,i = c_i + A_i sin(w_i t + phase_i)`; A = [a, a/2, 0], w = [w, 2w, 0] is a figure-eight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lissajous {
    /// Centre, m.
    pub center: [f64; 3],
    /// Amplitudes A_i, m.
    pub amplitude: [f64; 3],
    /// Angular frequencies w_i, rad/s.
    pub omega: [f64; 3],
    /// Phases, rad.
    #[serde(default)]
    pub phase: [f64; 3],
    /// Desired yaw.
    #[serde(default)]
    pub yaw: YawProfile,
}

impl Default for Lissajous {
    fn default() -> Self {
        Self {
            center: [0.0, 0.0, 1.0],
            amplitude: [1.0, 0.5, 0.0],
            omega: [0.5, 1.0, 0.0],
            phase: [0.0; 3],
            yaw: YawProfile::default(),
        }
    }
}

impl Reference for Lissajous {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        for i in 0..3 {
            let (p, v, a) = harmonic_sin(self.amplitude[i], self.omega[i], self.phase[i], t);
            out.position[i] = self.center[i] + p;
            out.velocity[i] = v;
            out.acceleration[i] = a;
        }
        out
    }
}

impl ReferenceKind for Lissajous {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Lissajous {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const CENTER: Setting = Setting::new("center", "centre", "centre of the curve")
            .unit("m")
            .range(Range::symmetric(1e4));
        const AMPLITUDE: Setting = Setting::new("amplitude", "amplitude A", "per-axis amplitude")
            .unit("m")
            .range(Range::symmetric(1e3));
        const OMEGA: Setting = Setting::new("omega", "frequency ω", "per-axis angular frequency")
            .unit("rad/s")
            .range(Range::symmetric(100.0));
        const PHASE: Setting = Setting::new("phase", "phase φ", "per-axis phase")
            .unit("rad")
            .range(Range::symmetric(1e3));
        v.numbers(&CENTER, &mut self.center);
        v.numbers(&AMPLITUDE, &mut self.amplitude);
        v.numbers(&OMEGA, &mut self.omega);
        v.numbers(&PHASE, &mut self.phase);
        describe_yaw(&mut self.yaw, v);
    }
}
