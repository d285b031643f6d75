//! Desired trajectories P_d(t), psi_d(t) with analytic derivatives (Assumption 3).
//!
//! Each kind of trajectory is one file with its settings beside it; [`ReferenceSpec`] is the
//! scenario's `[reference]` section, one variant per kind, registered by one line in the
//! `kinds!` list below ([`crate::registry`]).
//!
//! # Adding a trajectory (a spiral as the example)
//!
//! 1. One file, `src/reference/spiral.rs` (`hover.rs` is the shortest model to copy from):
//!
//!    ```text
//!    use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw};
//!    use crate::settings::{Describe, Range, Setting, Visitor};
//!
//!    /// A horizontal spiral: `P_d = [(r0 + k t) cos(w t), (r0 + k t) sin(w t), h]`.
//!    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
//!    #[serde(deny_unknown_fields, default)]
//!    pub struct Spiral { pub radius: f64, pub growth: f64, pub omega: f64, pub height: f64, pub yaw: YawProfile }
//!
//!    impl Default for Spiral { ... }                 // the values a scenario without them gets
//!    impl Reference for Spiral {                       // P_d, v_d, a_d and the yaw at t
//!        fn sample(&self, t: f64) -> ReferenceSample { ... }
//!    }
//!    impl ReferenceKind for Spiral {
//!        fn yaw(&self) -> &YawProfile { &self.yaw }
//!    }
//!    impl Describe for Spiral {                        // one Setting per field
//!        fn describe(&mut self, v: &mut dyn Visitor) {
//!            const RADIUS: Setting = Setting::new("radius", "radius r0", "radius at t = 0")
//!                .unit("m").range(Range::positive(100.0));
//!            v.number(&RADIUS, &mut self.radius);
//!            // ... growth, omega, height ...
//!            describe_yaw(&mut self.yaw, v);
//!        }
//!    }
//!    ```
//!
//! 2. One line in `kinds!` below: `"spiral" => Spiral(spiral::Spiral),` (it declares the file
//!    as the module `reference::spiral` too).
//! 3. A scenario flies it with `[reference] kind = "spiral"`; validation, the tuning panel, the
//!    share link, sweeps (`reference.radius = { uniform = [0.5, 2] }`) and docs/settings.md
//!    (`quadsim settings`) have its settings at once. Test `sample`'s derivatives against finite
//!    differences, as `tests/physics.rs` does for the built-in kinds.

use crate::math::{DetMath, Real};
use crate::settings::{Describe, Range, Setting, Visitor};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The desired trajectory and the derivatives the controller needs at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceSample<T: Real = f64> {
    /// P_d, m.
    pub position: Vector3<T>,
    /// v_d = dP_d/dt, m/s.
    pub velocity: Vector3<T>,
    /// a_d = d²P_d/dt², m/s².
    pub acceleration: Vector3<T>,
    /// psi_d, rad.
    pub yaw: T,
    /// dpsi_d/dt, rad/s.
    pub yaw_rate: T,
    /// d²psi_d/dt², rad/s².
    pub yaw_accel: T,
}

/// A trajectory the vehicle is asked to follow: the template every reference fulfils.
pub trait Reference {
    /// The desired position, yaw and their derivatives at time `t` (s).
    fn sample(&self, t: f64) -> ReferenceSample;
}

/// Desired yaw: `psi_d(t) = value + rate * t`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YawProfile {
    /// psi_d at t = 0, rad.
    #[serde(default)]
    pub value: f64,
    /// Constant yaw rate, rad/s.
    #[serde(default)]
    pub rate: f64,
}

impl Default for YawProfile {
    fn default() -> Self {
        Self {
            value: std::f64::consts::PI / 12.0,
            rate: 0.0,
        }
    }
}

impl YawProfile {
    /// psi_d and its derivatives at `t`, with the position part left at zero.
    fn sample(&self, t: f64) -> ReferenceSample {
        ReferenceSample {
            yaw: self.value + self.rate * t,
            yaw_rate: self.rate,
            yaw_accel: 0.0,
            ..Default::default()
        }
    }
}

impl Describe for YawProfile {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const VALUE: Setting = Setting::new("value", "yaw ψ_d(0)", "desired yaw at t = 0")
            .unit("rad")
            .range(Range::symmetric(100.0));
        const RATE: Setting = Setting::new("rate", "yaw rate", "constant desired yaw rate")
            .unit("rad/s")
            .range(Range::symmetric(10.0));
        v.number(&VALUE, &mut self.value);
        v.number(&RATE, &mut self.rate);
    }
}

/// The yaw section of a reference (every kind has one).
fn describe_yaw(yaw: &mut YawProfile, v: &mut dyn Visitor) {
    v.section("yaw", "desired yaw", &mut |v| yaw.describe(v));
}

/// What every kind of reference provides besides [`Reference`].
pub trait ReferenceKind: Reference + Describe {
    /// Its desired yaw.
    fn yaw(&self) -> &YawProfile;
}

crate::registry::kinds! {
    /// The scenario's `[reference]`: one of the trajectories quadsim ships, chosen by `kind`.
    pub enum ReferenceSpec: dyn ReferenceKind;
    names REFERENCE_KINDS, setting KIND;
    dispatch Reference::sample(&self, t: f64) -> ReferenceSample;
    "helix" => Helix(helix::Helix),
    "hover" => Hover(hover::Hover),
    "circle" => Circle(circle::Circle),
    "lissajous" => Lissajous(lissajous::Lissajous),
    "waypoints" => Waypoints(waypoints::Waypoints),
    "primitive" => Primitive(primitive::Primitive),
    "file" => File(file::FilePath),
}

impl Default for ReferenceSpec {
    fn default() -> Self {
        ReferenceSpec::paper_helix()
    }
}

impl ReferenceSpec {
    /// Section 5: `P_d = [0.5 cos 0.5t, 0.5 sin 0.5t, 0.05t + 0.5]`, `psi_d = pi/12`.
    pub fn paper_helix() -> Self {
        ReferenceSpec::Helix(helix::Helix::default())
    }

    /// The yaw profile of any reference.
    pub fn yaw(&self) -> &YawProfile {
        self.kind().yaw()
    }

    /// The reference a run with scenario seed `seed` flies: a kind that draws from the seed
    /// (random motion primitives) takes it, and a kind that solves for its path (waypoints,
    /// primitives) solves it now, once: the copy's settings are not to change after.
    pub fn seeded(&self, seed: u64) -> Self {
        let mut r = self.clone();
        match &mut r {
            ReferenceSpec::Primitive(p) => {
                p.scenario_seed = seed;
                p.freeze();
            }
            ReferenceSpec::Waypoints(w) => w.freeze(),
            _ => {}
        }
        r
    }
}

/// The `kind` setting of `[reference]`.
pub const KIND: Setting = Setting::new("kind", "reference type", "which trajectory to follow");

/// `a cos(w t)` with its first two derivatives, from `(sin, cos)` of `w t`.
fn harmonic_cos_of(a: f64, w: f64, (s, c): (f64, f64)) -> (f64, f64, f64) {
    (a * c, -a * w * s, -a * w * w * c)
}

/// `a sin(w t + phase)` with its first two derivatives, from `(sin, cos)` of `w t + phase`.
fn harmonic_sin_of(a: f64, w: f64, (s, c): (f64, f64)) -> (f64, f64, f64) {
    (a * s, a * w * c, -a * w * w * s)
}

/// `a sin(w t + phase)` with its first two derivatives.
fn harmonic_sin(a: f64, w: f64, phase: f64, t: f64) -> (f64, f64, f64) {
    harmonic_sin_of(a, w, (w * t + phase).dsin_cos())
}

/// A horizontal circle `[c_x + r cos(w t), c_y + r sin(w t)]` with its derivatives (shared by the
/// helix and the circle).
fn horizontal_circle(
    center: [f64; 2],
    radius: f64,
    omega: f64,
    t: f64,
) -> ([f64; 2], [f64; 2], [f64; 2]) {
    // One sine/cosine pair for both axes: `w t + 0.0` is `w t` itself (bit for bit) unless
    // `w t` is -0, where the sine's sign differs.
    let arg = omega * t;
    let trig = arg.dsin_cos();
    let trig_y = if (arg + 0.0).to_bits() == arg.to_bits() {
        trig
    } else {
        (arg + 0.0).dsin_cos()
    };
    let (x, vx, ax) = harmonic_cos_of(radius, omega, trig);
    let (y, vy, ay) = harmonic_sin_of(radius, omega, trig_y);
    ([center[0] + x, center[1] + y], [vx, vy], [ax, ay])
}
