//! Compound disturbances d_p (force, inertial frame) and d_a (torque, body frame) of eqs. 4–5.
//!
//! Each kind is one file with its settings beside it; [`DisturbanceSpec`] is the scenario's
//! `[disturbance]` section, one variant per kind, registered in the `disturbances!` list below.

pub mod constant;
pub mod none;
pub mod paper;
pub mod sinusoids;

pub use sinusoids::SineTerm;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::settings::{Describe, Setting, Visitor};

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

/// Registers the kinds of disturbance: `"toml name" => Variant(Type)`.
macro_rules! disturbances {
    ($($kind:literal => $variant:ident($ty:ty)),* $(,)?) => {
        /// The scenario's `[disturbance]`: one of the disturbances quadsim ships, chosen by `kind`.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        #[serde(tag = "kind")]
        pub enum DisturbanceSpec {
            $(
                #[doc = concat!("`kind = \"", $kind, "\"`")]
                #[serde(rename = $kind)]
                $variant($ty),
            )*
        }

        /// The TOML names of every kind of disturbance.
        pub const DISTURBANCE_KINDS: &[&str] = &[$($kind),*];

        impl DisturbanceSpec {
            /// Short name of the kind.
            pub fn kind_name(&self) -> &'static str {
                match self {
                    $(DisturbanceSpec::$variant(_) => $kind,)*
                }
            }
            /// The default disturbance of a kind, by its TOML name.
            pub fn default_of(kind: &str) -> Option<Self> {
                match kind {
                    $($kind => Some(DisturbanceSpec::$variant(<$ty>::default())),)*
                    _ => None,
                }
            }
            /// The chosen kind's own settings and behaviour.
            pub fn kind(&self) -> &dyn DisturbanceKind {
                match self {
                    $(DisturbanceSpec::$variant(d) => d,)*
                }
            }
            fn kind_mut(&mut self) -> &mut dyn DisturbanceKind {
                match self {
                    $(DisturbanceSpec::$variant(d) => d,)*
                }
            }
        }

        impl Disturbance for DisturbanceSpec {
            fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
                match self {
                    $(DisturbanceSpec::$variant(d) => d.at(t),)*
                }
            }
        }
    };
}

disturbances! {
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

impl Describe for DisturbanceSpec {
    fn describe(&mut self, v: &mut dyn Visitor) {
        if let Some(kind) = v.choice(&KIND, self.kind_name(), DISTURBANCE_KINDS)
            && let Some(new) = DisturbanceSpec::default_of(kind)
        {
            *self = new;
        }
        self.kind_mut().describe(v);
    }
}
