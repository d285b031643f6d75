//! Random jerk-optimal motion primitives (Mueller, Hehn and D'Andrea, "A computationally efficient
//! motion primitive for quadrocopter trajectory generation", IEEE T-RO 2015): the paths robust-
//! control benchmarks fly (AdaptiveQuadBench draws end position, velocity and acceleration each
//! from U(-2, 2) per axis over 5 s from rest at the origin).
//!
//! Per axis, the input that minimises the integral of the squared jerk from a full initial state
//! (p0, v0, a0) to a full final state (pf, vf, af) in time T is a quintic
//!
//! ```text
//! p(t) = α/120 t⁵ + β/24 t⁴ + γ/6 t³ + a0/2 t² + v0 t + p0,
//! [α, β, γ]ᵀ = 1/T⁵ [[720, -360 T, 60 T²], [-360 T, 168 T², -24 T³], [60 T², -24 T³, 3 T⁴]] [Δp, Δv, Δa]ᵀ,
//! Δp = pf - p0 - v0 T - a0 T²/2,  Δv = vf - v0 - a0 T,  Δa = af - a0
//! ```
//!
//! (the paper's eqs. 18–20 with the end state fully given). `count` primitives run back to back,
//! each from where the last ended; their end states are drawn from the scenario's seed (or the
//! reference's own `seed`) within the bounds, the positions about `start`. One more primitive of
//! the same duration then brings the vehicle to rest at the last drawn position, where it holds.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::sync::RwLock;

use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw};
use crate::math::rng::SplitMix64;
use crate::settings::{Describe, Range, Setting, Visitor};

/// A chain of random jerk-optimal primitives from rest at `start`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Primitive {
    /// Where the vehicle starts, at rest, m.
    pub start: [f64; 3],
    /// Duration T of each primitive, s.
    pub duration: f64,
    /// Drawn primitives (one more brings the vehicle to rest).
    pub count: u64,
    /// Each end position is drawn from `start ± position_bound` per axis, m.
    pub position_bound: [f64; 3],
    /// Each end velocity from `± velocity_bound` per axis, m/s.
    pub velocity_bound: [f64; 3],
    /// Each end acceleration from `± acceleration_bound` per axis, m/s².
    pub acceleration_bound: [f64; 3],
    /// The draw's seed; absent: the scenario's `seed`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Desired yaw.
    pub yaw: YawProfile,
    /// The scenario's seed, filled in before a run ([`super::ReferenceSpec::seeded`]).
    #[serde(skip)]
    pub scenario_seed: u64,
    /// The chain of the settings above (recomputed when they change).
    #[serde(skip)]
    chain: RwLock<Option<Chain>>,
    /// Set on the copy a run flies ([`Primitive::freeze`]): sampling skips comparing the
    /// settings with the chain's.
    #[serde(skip)]
    frozen: bool,
}

impl Default for Primitive {
    /// AdaptiveQuadBench's draw: ±2 per axis for position, velocity and acceleration, 5 s, from
    /// rest 1 m up.
    fn default() -> Self {
        Self {
            start: [0.0, 0.0, 1.0],
            duration: 5.0,
            count: 8,
            position_bound: [2.0; 3],
            velocity_bound: [2.0; 3],
            acceleration_bound: [2.0; 3],
            seed: None,
            yaw: YawProfile {
                value: 0.0,
                rate: 0.0,
            },
            scenario_seed: 0,
            chain: RwLock::new(None),
            frozen: false,
        }
    }
}

impl Clone for Primitive {
    fn clone(&self) -> Self {
        Self {
            start: self.start,
            duration: self.duration,
            count: self.count,
            position_bound: self.position_bound,
            velocity_bound: self.velocity_bound,
            acceleration_bound: self.acceleration_bound,
            seed: self.seed,
            yaw: self.yaw,
            scenario_seed: self.scenario_seed,
            chain: RwLock::new(self.chain.read().ok().and_then(|c| c.clone())),
            frozen: false,
        }
    }
}

impl PartialEq for Primitive {
    /// Equal settings and seed (the chain follows from them).
    fn eq(&self, other: &Self) -> bool {
        self.inputs() == other.inputs() && self.yaw == other.yaw
    }
}

/// What the chain is drawn and solved from.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Inputs {
    start: [f64; 3],
    duration: f64,
    count: u64,
    bounds: [[f64; 3]; 3],
    seed: u64,
}

/// One axis of one primitive: its initial state and the three coefficients.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Quintic {
    p0: f64,
    v0: f64,
    a0: f64,
    alpha: f64,
    beta: f64,
    gamma: f64,
}

impl Quintic {
    /// Mueller et al. 2015, eqs. 18–20 with (pf, vf, af) given.
    fn jerk_optimal(p0: f64, v0: f64, a0: f64, pf: f64, vf: f64, af: f64, t: f64) -> Self {
        let dp = pf - p0 - v0 * t - 0.5 * a0 * t * t;
        let dv = vf - v0 - a0 * t;
        let da = af - a0;
        let (t2, t3, t4) = (t * t, t * t * t, t * t * t * t);
        let t5 = t4 * t;
        Self {
            p0,
            v0,
            a0,
            alpha: (720.0 * dp - 360.0 * t * dv + 60.0 * t2 * da) / t5,
            beta: (-360.0 * t * dp + 168.0 * t2 * dv - 24.0 * t3 * da) / t5,
            gamma: (60.0 * t2 * dp - 24.0 * t3 * dv + 3.0 * t4 * da) / t5,
        }
    }

    /// Position, velocity and acceleration `tau` seconds into the primitive.
    fn at(&self, tau: f64) -> [f64; 3] {
        let Self {
            p0,
            v0,
            a0,
            alpha,
            beta,
            gamma,
        } = *self;
        let (t2, t3) = (tau * tau, tau * tau * tau);
        let t4 = t3 * tau;
        [
            alpha / 120.0 * t4 * tau + beta / 24.0 * t4 + gamma / 6.0 * t3 + 0.5 * a0 * t2
                + v0 * tau
                + p0,
            alpha / 24.0 * t4 + beta / 6.0 * t3 + 0.5 * gamma * t2 + a0 * tau + v0,
            alpha / 6.0 * t3 + 0.5 * beta * t2 + gamma * tau + a0,
        ]
    }
}

/// The primitives, each three axes, back to back from t = 0.
#[derive(Clone, Debug, PartialEq)]
struct Chain {
    inputs: Inputs,
    segments: Vec<[Quintic; 3]>,
}

/// Salt of the primitives' stream, so that they draw apart from the probing signal and the sensor
/// noise of the same scenario seed.
const STREAM: u64 = 0x7072_696d_6974_6976;

impl Chain {
    fn solve(inputs: Inputs) -> Self {
        let mut rng = SplitMix64(inputs.seed ^ STREAM);
        let mut draw = |bound: f64| bound * (2.0 * rng.next_f64() - 1.0);
        let t = inputs.duration;
        let mut state = inputs.start.map(|p| [p, 0.0, 0.0]);
        let mut segments = Vec::with_capacity(inputs.count as usize + 1);
        for k in 0..=inputs.count {
            let end: [[f64; 3]; 3] = if k < inputs.count {
                // Position, velocity and acceleration of each axis, drawn in that order.
                let [pb, vb, ab] = inputs.bounds;
                let p: [f64; 3] = std::array::from_fn(|i| inputs.start[i] + draw(pb[i]));
                let v: [f64; 3] = std::array::from_fn(|i| draw(vb[i]));
                let a: [f64; 3] = std::array::from_fn(|i| draw(ab[i]));
                std::array::from_fn(|i| [p[i], v[i], a[i]])
            } else {
                // To rest where the last drawn primitive ended.
                state.map(|[p, _, _]| [p, 0.0, 0.0])
            };
            let segment: [Quintic; 3] = std::array::from_fn(|i| {
                let [p0, v0, a0] = state[i];
                let [pf, vf, af] = end[i];
                Quintic::jerk_optimal(p0, v0, a0, pf, vf, af, t)
            });
            segments.push(segment);
            state = end;
        }
        Self { inputs, segments }
    }
}

impl Primitive {
    fn inputs(&self) -> Inputs {
        Inputs {
            start: self.start,
            duration: self.duration,
            count: self.count,
            bounds: [
                self.position_bound,
                self.velocity_bound,
                self.acceleration_bound,
            ],
            seed: self.seed.unwrap_or(self.scenario_seed),
        }
    }

    /// Draws the chain of the current settings (if not drawn yet) and marks this copy as one
    /// whose settings stay as they are: a run's own copy (`ReferenceSpec::seeded`).
    pub fn freeze(&mut self) {
        self.frozen = false;
        self.with_chain(|_| ());
        self.frozen = true;
    }

    /// Runs `f` on the chain of the current settings, drawing it first if they changed.
    fn with_chain<R>(&self, f: impl FnOnce(&Chain) -> R) -> R {
        if let Ok(guard) = self.chain.read()
            && let Some(c) = guard.as_ref()
            && (self.frozen || c.inputs == self.inputs())
        {
            return f(c);
        }
        let chain = Chain::solve(self.inputs());
        let out = f(&chain);
        if let Ok(mut guard) = self.chain.write() {
            *guard = Some(chain);
        }
        out
    }

    /// When the vehicle comes to rest for good: (count + 1) T.
    pub fn end_time(&self) -> f64 {
        (self.count + 1) as f64 * self.duration
    }

    /// The drawn end states `[p, v, a]` per axis of each primitive (the last one: at rest).
    pub fn end_states(&self) -> Vec<[[f64; 3]; 3]> {
        self.with_chain(|c| {
            c.segments
                .iter()
                .map(|s| std::array::from_fn(|i| s[i].at(self.duration)))
                .collect()
        })
    }
}

impl Reference for Primitive {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        self.with_chain(|c| {
            let n = c.segments.len();
            let tt = self.duration;
            let (k, tau) = if t <= 0.0 {
                (0, 0.0)
            } else {
                let k = (t / tt).floor() as usize;
                if k >= n {
                    (n - 1, tt)
                } else {
                    (k, t - k as f64 * tt)
                }
            };
            let held = t >= n as f64 * tt;
            for axis in 0..3 {
                let [p, v, a] = c.segments[k][axis].at(tau);
                out.position[axis] = p;
                // At rest once the last primitive is over (its end velocity and acceleration
                // are zero up to rounding).
                out.velocity[axis] = if held { 0.0 } else { v };
                out.acceleration[axis] = if held { 0.0 } else { a };
            }
        });
        if self.count == 0 {
            out.position = Vector3::from(self.start);
        }
        out
    }
}

impl ReferenceKind for Primitive {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Primitive {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const START: Setting = Setting::new("start", "start", "where the vehicle starts, at rest")
            .unit("m")
            .range(Range::symmetric(1e4));
        const DURATION: Setting = Setting::new(
            "duration",
            "primitive duration",
            "the time of each primitive (AdaptiveQuadBench: 5 s)",
        )
        .unit("s")
        .range(Range::above(0.01, 1e4));
        const COUNT: Setting = Setting::new(
            "count",
            "primitives",
            "how many random primitives run back to back (one more then brings the vehicle to rest)",
        )
        .range(Range::closed(0.0, 1e5));
        const POSITION_BOUND: Setting = Setting::new(
            "position_bound",
            "end position bound",
            "each end position is drawn uniformly from start ± this, per axis",
        )
        .unit("m")
        .range(Range::closed(0.0, 1e4));
        const VELOCITY_BOUND: Setting = Setting::new(
            "velocity_bound",
            "end velocity bound",
            "each end velocity is drawn uniformly from ± this, per axis",
        )
        .unit("m/s")
        .range(Range::closed(0.0, 1e3));
        const ACCELERATION_BOUND: Setting = Setting::new(
            "acceleration_bound",
            "end acceleration bound",
            "each end acceleration is drawn uniformly from ± this, per axis",
        )
        .unit("m/s²")
        .range(Range::closed(0.0, 1e3));
        const SEED: Setting = Setting::new(
            "seed",
            "path seed",
            "the draw's seed; absent: the scenario's seed (a sweep of seeds flies other paths)",
        );
        v.numbers(&START, &mut self.start);
        v.number(&DURATION, &mut self.duration);
        v.integer(&COUNT, &mut self.count);
        v.numbers(&POSITION_BOUND, &mut self.position_bound);
        v.numbers(&VELOCITY_BOUND, &mut self.velocity_bound);
        v.numbers(&ACCELERATION_BOUND, &mut self.acceleration_bound);
        v.optional_integer(&SEED, &mut self.seed);
        describe_yaw(&mut self.yaw, v);
    }
}
