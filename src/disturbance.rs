//! Compound disturbances d_p (force, inertial frame) and d_a (torque, body frame) of eqs. 4–5.

use crate::math::DetMath;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A compound disturbance as a function of time: the template every disturbance fulfils.
pub trait Disturbance {
    /// `(d_p, d_a)` at time `t` (s): force in N (inertial frame), torque in N·m (body frame).
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>);
}

/// One sinusoidal term `amplitude * sin(omega t + phase)` of one component.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineTerm {
    /// Component index 0, 1 or 2.
    pub axis: usize,
    /// Amplitude (N or N·m).
    pub amplitude: f64,
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// Phase, rad.
    #[serde(default)]
    pub phase: f64,
}

/// The disturbances quadsim ships.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// No disturbance.
    None,
    /// Constant force and torque.
    Constant {
        /// d_p, N.
        force: [f64; 3],
        /// d_a, N·m.
        torque: [f64; 3],
    },
    /// The paper's compound disturbances (Section 5, docs/paper.md §3.6), with their coefficients:
    /// `d_p = [bp_x + ap (sin t + sin 0.5t - cos 0.8t), bp_y + ap (cos t + sin 0.5t - cos 0.8t),
    ///         bp_z + ap sin 1.5t]`,
    /// `d_a = [ba_x + aa (sin t + sin 0.5t), ba_y + aa (cos t + sin 0.5t), ba_z + aa sin t sin 0.5t]`.
    /// The middle component of d_a is not printed in the paper; it is reconstructed by analogy with d_p.
    Paper {
        /// Biases [bp_x, bp_y, bp_z] of d_p, N.
        #[serde(default = "paper_force_bias")]
        force_bias: [f64; 3],
        /// Amplitude ap of d_p's oscillation, N.
        #[serde(default = "paper_force_amplitude")]
        force_amplitude: f64,
        /// Biases [ba_x, ba_y, ba_z] of d_a, N·m.
        #[serde(default = "paper_torque_bias")]
        torque_bias: [f64; 3],
        /// Amplitude aa of d_a's oscillation, N·m.
        #[serde(default = "paper_torque_amplitude")]
        torque_amplitude: f64,
        /// Time scale factor: the disturbance is evaluated at `time_scale * t` (1 = the paper).
        #[serde(default = "one")]
        time_scale: f64,
    },
    /// Biases plus sums of sinusoids, for anything else.
    Sinusoids {
        /// Constant part of d_p, N.
        #[serde(default)]
        force_bias: [f64; 3],
        /// Sinusoidal terms of d_p.
        #[serde(default)]
        force_terms: Vec<SineTerm>,
        /// Constant part of d_a, N·m.
        #[serde(default)]
        torque_bias: [f64; 3],
        /// Sinusoidal terms of d_a.
        #[serde(default)]
        torque_terms: Vec<SineTerm>,
    },
}

fn paper_force_bias() -> [f64; 3] {
    [0.3, 0.3, 0.2]
}
fn paper_force_amplitude() -> f64 {
    0.5
}
fn paper_torque_bias() -> [f64; 3] {
    [0.1, 0.1, 0.05]
}
fn paper_torque_amplitude() -> f64 {
    0.2
}
fn one() -> f64 {
    1.0
}

impl Default for DisturbanceSpec {
    fn default() -> Self {
        DisturbanceSpec::paper()
    }
}

impl DisturbanceSpec {
    /// The paper's d_p, d_a with the printed coefficients.
    pub fn paper() -> Self {
        DisturbanceSpec::Paper {
            force_bias: paper_force_bias(),
            force_amplitude: paper_force_amplitude(),
            torque_bias: paper_torque_bias(),
            torque_amplitude: paper_torque_amplitude(),
            time_scale: 1.0,
        }
    }

    /// Short name of the kind.
    pub fn kind_name(&self) -> &'static str {
        match self {
            DisturbanceSpec::None => "none",
            DisturbanceSpec::Constant { .. } => "constant",
            DisturbanceSpec::Paper { .. } => "paper",
            DisturbanceSpec::Sinusoids { .. } => "sinusoids",
        }
    }

    /// The largest magnitude each of d_p and d_a can reach (a bound from the coefficients).
    pub fn amplitude_bound(&self) -> (f64, f64) {
        let norm = |b: &[f64; 3]| (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        match self {
            DisturbanceSpec::None => (0.0, 0.0),
            DisturbanceSpec::Constant { force, torque } => (norm(force), norm(torque)),
            DisturbanceSpec::Paper {
                force_bias,
                force_amplitude,
                torque_bias,
                torque_amplitude,
                ..
            } => (
                norm(force_bias) + 3.0 * force_amplitude.abs() * 3f64.sqrt(),
                norm(torque_bias) + 2.0 * torque_amplitude.abs() * 3f64.sqrt(),
            ),
            DisturbanceSpec::Sinusoids {
                force_bias,
                force_terms,
                torque_bias,
                torque_terms,
            } => (
                norm(force_bias) + force_terms.iter().map(|s| s.amplitude.abs()).sum::<f64>(),
                norm(torque_bias) + torque_terms.iter().map(|s| s.amplitude.abs()).sum::<f64>(),
            ),
        }
    }
}

impl Disturbance for DisturbanceSpec {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            DisturbanceSpec::None => (Vector3::zeros(), Vector3::zeros()),
            DisturbanceSpec::Constant { force, torque } => {
                (Vector3::from(*force), Vector3::from(*torque))
            }
            DisturbanceSpec::Paper {
                force_bias: bp,
                force_amplitude: ap,
                torque_bias: ba,
                torque_amplitude: aa,
                time_scale,
            } => {
                let t = t * time_scale;
                let (s1, c1) = t.dsin_cos();
                let sh = (0.5 * t).dsin();
                let c08 = (0.8 * t).dcos();
                let s15 = (1.5 * t).dsin();
                let d_p = Vector3::new(
                    bp[0] + ap * (s1 + sh - c08),
                    bp[1] + ap * (c1 + sh - c08),
                    bp[2] + ap * s15,
                );
                let d_a = Vector3::new(
                    ba[0] + aa * (s1 + sh),
                    ba[1] + aa * (c1 + sh),
                    ba[2] + aa * s1 * sh,
                );
                (d_p, d_a)
            }
            DisturbanceSpec::Sinusoids {
                force_bias,
                force_terms,
                torque_bias,
                torque_terms,
            } => {
                let mut d_p = Vector3::from(*force_bias);
                for s in force_terms {
                    d_p[s.axis.min(2)] += s.amplitude * (s.omega * t + s.phase).dsin();
                }
                let mut d_a = Vector3::from(*torque_bias);
                for s in torque_terms {
                    d_a[s.axis.min(2)] += s.amplitude * (s.omega * t + s.phase).dsin();
                }
                (d_p, d_a)
            }
        }
    }
}
