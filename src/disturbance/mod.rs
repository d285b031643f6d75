//! Compound disturbances d_p (force, inertial frame) and d_a (torque, body frame) of eqs. 4–5.
//!
//! Each kind is one file with its settings beside it; [`DisturbanceSpec`] is the scenario's
//! `[disturbance]` section, one variant per kind, registered by one line in the `kinds!` list
//! below ([`crate::registry`]). The plant feels the disturbance; no controller sees it.
//!
//! # Adding a disturbance (a force step as the example)
//!
//! 1. One file, `src/disturbance/step.rs` (`constant.rs` is the model to copy from):
//!
//!    ```text
//!    use super::{Disturbance, DisturbanceKind, norm};
//!    use crate::settings::{Describe, Range, Setting, Visitor};
//!
//!    /// d_p = `force` from `at` on, d_a = 0.
//!    #[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
//!    #[serde(deny_unknown_fields)]
//!    pub struct Step { pub force: [f64; 3], pub at: f64 }
//!
//!    impl Disturbance for Step {
//!        fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) { ... }
//!    }
//!    impl DisturbanceKind for Step {
//!        fn amplitude_bound(&self) -> (f64, f64) { (norm(&self.force), 0.0) }
//!    }
//!    impl Describe for Step {                        // one Setting per field
//!        fn describe(&mut self, v: &mut dyn Visitor) { ... }
//!    }
//!    ```
//!
//! 2. One line in `kinds!` below: `"step" => Step(step::Step),` (it declares the file as the
//!    module `disturbance::step` too).
//! 3. A scenario uses it with `[disturbance] kind = "step"`; validation, the tuning panel, the
//!    share link, sweeps and docs/settings.md have its settings at once.

pub use sinusoids::SineTerm;

use crate::settings::{Describe, Setting};
use nalgebra::Vector3;

/// A compound disturbance as a function of time: the template every disturbance fulfils.
pub trait Disturbance {
    /// `(d_p, d_a)` at time `t` (s): force in N (inertial frame), torque in N·m (body frame).
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>);
}

/// What every kind of disturbance provides besides [`Disturbance`].
pub trait DisturbanceKind: Disturbance + Describe {
    /// The largest magnitude each of d_p and d_a can reach (a bound from the coefficients).
    fn amplitude_bound(&self) -> (f64, f64);
}

/// Euclidean norm of a 3-vector.
fn norm(b: &[f64; 3]) -> f64 {
    (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()
}

crate::registry::kinds! {
    /// The scenario's `[disturbance]`: one of the disturbances quadsim ships, chosen by `kind`.
    pub enum DisturbanceSpec: dyn DisturbanceKind;
    names DISTURBANCE_KINDS, setting KIND;
    dispatch Disturbance::at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>);
    "paper" => Paper(paper::PaperDisturbance),
    "constant" => Constant(constant::Constant),
    "sinusoids" => Sinusoids(sinusoids::Sinusoids),
    "none" => None(none::NoDisturbance),
}

impl Default for DisturbanceSpec {
    fn default() -> Self {
        DisturbanceSpec::paper()
    }
}

impl DisturbanceSpec {
    /// The paper's d_p, d_a with the printed coefficients.
    pub fn paper() -> Self {
        DisturbanceSpec::Paper(paper::PaperDisturbance::default())
    }

    /// The largest magnitude each of d_p and d_a can reach (a bound from the coefficients).
    pub fn amplitude_bound(&self) -> (f64, f64) {
        self.kind().amplitude_bound()
    }
}

/// The `kind` setting of `[disturbance]`.
pub const KIND: Setting = Setting::new("kind", "disturbance", "which compound disturbance acts");
