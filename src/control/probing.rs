//! The probing signal that keeps the learning persistently exciting (Remark 5).
//!
//! Each of the six input channels (three force, three torque) receives a sum of sinusoids with
//! amplitudes drawn in `[A/2, A]`, frequencies drawn one in each of `n` log-spaced bands of
//! `[w_min, w_max]` (stratified, so that every channel has a slow and a fast component), uniform phases,
//! all from a seeded generator, under an optional exponential decay `exp(-t / decay_time)`.

use crate::math::DetMath;
use serde::{Deserialize, Serialize};

/// Most sinusoids one channel may carry.
pub const MAX_SINUSOIDS: usize = 8;

/// Settings of the probing signal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProbingConfig {
    /// Whether probing is applied (it is only ever applied while learning).
    pub enabled: bool,
    /// Largest amplitude of one force sinusoid, N.
    pub force_amplitude: f64,
    /// Largest amplitude of one torque sinusoid, N·m.
    pub torque_amplitude: f64,
    /// Sinusoids per channel (1..=8).
    pub sinusoids: usize,
    /// Lowest frequency, rad/s.
    pub min_frequency: f64,
    /// Highest frequency, rad/s.
    pub max_frequency: f64,
    /// Time constant of the exponential decay, s; 0 for none.
    pub decay_time: f64,
    /// Probing stops after this time, s; 0 for never.
    pub duration: f64,
    /// Seed of the generator that draws amplitudes, frequencies and phases; absent: the scenario's
    /// `seed`.
    pub seed: Option<u64>,
}

impl Default for ProbingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            force_amplitude: 1.0,
            torque_amplitude: 0.05,
            sinusoids: 4,
            min_frequency: 0.3,
            max_frequency: 10.0,
            decay_time: 0.0,
            duration: 0.0,
            seed: None,
        }
    }
}

/// SplitMix64: a tiny deterministic generator (same bits on every platform).
#[derive(Clone, Copy, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// One sinusoid of a channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sinusoid {
    amplitude: f64,
    omega: f64,
    phase: f64,
}

/// The realised probing signal.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbingSignal {
    channels: [[Sinusoid; MAX_SINUSOIDS]; 6],
    count: usize,
    decay_time: f64,
    duration: f64,
}

impl ProbingSignal {
    /// Draws the sinusoids from the settings.
    pub fn new(cfg: &ProbingConfig, scenario_seed: u64) -> Self {
        let mut rng = SplitMix64(cfg.seed.unwrap_or(scenario_seed));
        let count = cfg.sinusoids.min(MAX_SINUSOIDS);
        let mut channels = [[Sinusoid::default(); MAX_SINUSOIDS]; 6];
        let (lo, hi) = (
            cfg.min_frequency.max(1e-6).dln(),
            cfg.max_frequency.max(1e-6).dln(),
        );
        for (c, channel) in channels.iter_mut().enumerate() {
            let amp = if c < 3 {
                cfg.force_amplitude
            } else {
                cfg.torque_amplitude
            };
            for (k, s) in channel.iter_mut().take(count).enumerate() {
                s.amplitude = amp * (0.5 + 0.5 * rng.next_f64());
                // Stratified: the k-th sinusoid lies in the k-th of `count` log-spaced bands, so every
                // channel excites both slow and fast motion.
                let u = (k as f64 + rng.next_f64()) / count as f64;
                s.omega = (lo + (hi - lo) * u).dexp();
                s.phase = std::f64::consts::TAU * rng.next_f64();
            }
        }
        Self {
            channels,
            count,
            decay_time: cfg.decay_time,
            duration: cfg.duration,
        }
    }

    /// Whether the signal is non-zero at `t`.
    pub fn active(&self, t: f64) -> bool {
        self.count > 0 && (self.duration <= 0.0 || t < self.duration)
    }

    /// `[force (N); torque (N·m)]` at time `t`.
    pub fn at(&self, t: f64) -> [f64; 6] {
        let mut out = [0.0; 6];
        if !self.active(t) {
            return out;
        }
        let envelope = if self.decay_time > 0.0 {
            (-t / self.decay_time).dexp()
        } else {
            1.0
        };
        for (o, channel) in out.iter_mut().zip(&self.channels) {
            let mut v = 0.0;
            for s in &channel[..self.count] {
                v += s.amplitude * (s.omega * t + s.phase).dsin();
            }
            *o = envelope * v;
        }
        out
    }
}
