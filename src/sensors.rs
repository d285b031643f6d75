//! Sensor noise: what the controller measures. The scenario's `[sensors]` gives a Gaussian
//! noise sigma per measured quantity (position, velocity, attitude, body rates) and optionally a
//! sensor sample rate with a zero-order hold. The controller sees the measured state; the plant,
//! the metrics and the recorder's true state are unaffected (the recorder keeps the measured state
//! as its `measured` channel).
//!
//! The noise is drawn once per integration step (or once per sensor sample at a lower `rate`) and
//! held over the four RK4 stages of the step, so the integrator sees one consistent input per
//! step. Without `rate` the controller measures each stage's state plus the step's noise (a
//! continuous sensor with noise that is white at the step's resolution); with `rate` it measures
//! the true state at the sample instant plus that sample's noise, held until the next sample.
//!
//! The draws are counter based: the noise of sample `k` is a function of the seed and `k` alone
//! (SplitMix64 seeded by a hash of both, Box–Muller with libm's `ln`, `sin`, `cos`), so the same
//! scenario gives the same bits natively and in the browser, whatever was run before.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::math::DetMath;
use crate::math::SplitMix64;
use crate::model::RigidBodyState;
use crate::settings::{Describe, Range, Setting, Visitor};

/// The scenario's `[sensors]`: noise of the state the controller measures.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorConfig {
    /// Standard deviation of the position noise, m (each axis, inertial frame).
    pub position: f64,
    /// Standard deviation of the velocity noise, m/s (each axis, inertial frame).
    pub velocity: f64,
    /// Standard deviation of the noise on each Euler angle, rad.
    pub attitude: f64,
    /// Standard deviation of the body-rate noise, rad/s (each axis).
    pub body_rates: f64,
    /// Sensor sample rate, Hz, with a zero-order hold between samples; absent: every
    /// integration step.
    pub rate: Option<f64>,
    /// Seed of the noise; absent: derived from the scenario's `seed`.
    pub seed: Option<u64>,
}

impl SensorConfig {
    /// Whether every setting is at its default (nothing to write out).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the controller measures the true state exactly (no noise and no sampling).
    pub fn is_ideal(&self) -> bool {
        self.rate.is_none() && self.sigmas() == [0.0; 4]
    }

    /// The sigmas in the order position, velocity, attitude, body rates.
    pub fn sigmas(&self) -> [f64; 4] {
        [self.position, self.velocity, self.attitude, self.body_rates]
    }

    /// The settings, then the rate's bound that depends on the integration step `dt`.
    pub fn describe_with_step(&mut self, v: &mut dyn Visitor, dt: f64) {
        self.describe(v);
        if let Some(rate) = self.rate
            && dt > 0.0
        {
            v.constraint(&Self::RATE, None, rate, Range::closed(1.0, 1.0 / dt));
        }
    }

    const RATE: Setting = Setting::new(
        "rate",
        "sensor rate",
        "sample the sensors at this rate with a zero-order hold (at most 1/dt); absent: every step",
    )
    .unit("Hz")
    .range(Range::closed(1.0, 1e6))
    .reset();
}

impl Describe for SensorConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const POSITION: Setting = Setting::new(
            "position",
            "position noise σ",
            "standard deviation of the measured position, each axis; 0 for exact",
        )
        .unit("m")
        .range(Range::closed(0.0, 10.0));
        const VELOCITY: Setting = Setting::new(
            "velocity",
            "velocity noise σ",
            "standard deviation of the measured velocity, each axis; 0 for exact",
        )
        .unit("m/s")
        .range(Range::closed(0.0, 10.0));
        const ATTITUDE: Setting = Setting::new(
            "attitude",
            "attitude noise σ",
            "standard deviation of each measured Euler angle; 0 for exact",
        )
        .unit("rad")
        .range(Range::closed(0.0, 0.5));
        const BODY_RATES: Setting = Setting::new(
            "body_rates",
            "body-rate noise σ",
            "standard deviation of the measured body rates, each axis; 0 for exact",
        )
        .unit("rad/s")
        .range(Range::closed(0.0, 10.0));
        const SEED: Setting = Setting::new(
            "seed",
            "noise seed",
            "seed of the sensor noise; absent: derived from the scenario's seed",
        )
        .reset();
        v.number(&POSITION, &mut self.position);
        v.number(&VELOCITY, &mut self.velocity);
        v.number(&ATTITUDE, &mut self.attitude);
        v.number(&BODY_RATES, &mut self.body_rates);
        v.optional_number(&Self::RATE, &mut self.rate, 100.0);
        v.optional_integer(&SEED, &mut self.seed);
    }
}

/// Mixed into the scenario seed so that the sensor noise is a stream of its own, apart from the
/// probing signal's (which starts from the scenario seed itself).
const SENSOR_STREAM: u64 = 0x5345_4E53_4F52_5321; // "SENSORS!"

/// Twelve independent standard normal numbers, the noise of sensor sample `sample`: position,
/// velocity, attitude, body rates (three each). A function of `(seed, sample)` alone.
pub fn standard_normals(seed: u64, sample: u64) -> [f64; 12] {
    // Hash the counter before seeding, so that neighbouring samples' streams do not overlap.
    let key = SplitMix64(seed ^ SplitMix64(sample).next_u64()).next_u64();
    let mut rng = SplitMix64(key);
    let mut out = [0.0; 12];
    for pair in out.chunks_exact_mut(2) {
        // Box–Muller: u1 in (0, 1] keeps the logarithm finite.
        let u1 = 1.0 - rng.next_f64();
        let u2 = rng.next_f64();
        let r = (-2.0 * u1.dln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).dsin_cos();
        pair[0] = r * c;
        pair[1] = r * s;
    }
    out
}

/// The sensors of a running simulation: the noise of the current step and, with a sample rate,
/// the held measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    sigma: [f64; 4],
    seed: u64,
    /// Steps per sensor sample (`None`: every step, measuring each RK4 stage).
    hold_every: Option<u64>,
    /// The current step's noise, already scaled by the sigmas.
    noise: [f64; 12],
    /// With a sample rate: the measurement of the last sample.
    held: Option<RigidBodyState>,
}

impl Sensors {
    /// The sensors of `cfg` for a scenario seeded `scenario_seed` stepping by `dt`; `None` when
    /// the controller measures the true state (`cfg.is_ideal()`).
    pub fn new(cfg: &SensorConfig, scenario_seed: u64, dt: f64) -> Option<Self> {
        if cfg.is_ideal() {
            return None;
        }
        Some(Self {
            sigma: cfg.sigmas(),
            seed: cfg.seed.unwrap_or(scenario_seed ^ SENSOR_STREAM),
            hold_every: cfg.rate.map(|r| ((1.0 / (r * dt)).round() as u64).max(1)),
            noise: [0.0; 12],
            held: None,
        })
    }

    /// Starts integration step `step` from the true state `x`: draws the step's noise (every step,
    /// or at a sensor sample) and, with a sample rate, takes the sample that is held.
    pub fn begin_step(&mut self, step: u64, x: &RigidBodyState) {
        let sample_now = match self.hold_every {
            None => true,
            Some(every) => step.is_multiple_of(every) || self.held.is_none(),
        };
        if !sample_now {
            return;
        }
        let z = standard_normals(self.seed, step);
        for (k, n) in self.noise.iter_mut().enumerate() {
            *n = self.sigma[k / 3] * z[k];
        }
        if self.hold_every.is_some() {
            self.held = Some(self.add_noise(x));
        }
    }

    /// What the controller measures when the true state is `x` (an RK4 stage's state).
    pub fn measure(&self, x: &RigidBodyState) -> RigidBodyState {
        match &self.held {
            Some(held) if self.hold_every.is_some() => *held,
            _ => self.add_noise(x),
        }
    }

    fn add_noise(&self, x: &RigidBodyState) -> RigidBodyState {
        let n = &self.noise;
        let v = |k: usize| Vector3::new(n[k], n[k + 1], n[k + 2]);
        RigidBodyState {
            position: x.position + v(0),
            velocity: x.velocity + v(3),
            attitude: x.attitude + v(6),
            body_rates: x.body_rates + v(9),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_draws_depend_on_seed_and_sample_only() {
        assert_eq!(standard_normals(7, 12), standard_normals(7, 12));
        assert_ne!(standard_normals(7, 12), standard_normals(7, 13));
        assert_ne!(standard_normals(7, 12), standard_normals(8, 12));
        // Neighbouring samples share no value (their streams do not overlap).
        let (a, b) = (standard_normals(1, 0), standard_normals(1, 1));
        assert!(a.iter().all(|x| !b.contains(x)));
    }

    #[test]
    fn ideal_sensors_are_no_sensors() {
        assert!(Sensors::new(&SensorConfig::default(), 1, 1e-3).is_none());
        let held_only = SensorConfig {
            rate: Some(100.0),
            ..Default::default()
        };
        assert!(Sensors::new(&held_only, 1, 1e-3).is_some());
    }
}
