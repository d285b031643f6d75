//! The probing signal that keeps the learning persistently exciting (Remark 5).
//!
//! Each of the six input channels (three force, three torque) receives a sum of `n` sinusoids under an
//! onset ramp and an optional exponential decay `exp(-t / decay_time)`.
//!
//! The paper only asks for a probing signal that keeps the learning persistently exciting. The design
//! rule used here (the default, [`FrequencyLayout::Interleaved`]) is tied to the loop it excites:
//! - **Frequencies** lie in `[w_min, w_max]` around the position loop's bandwidth (about 1.2 rad/s at
//!   the Riccati weights of the paper's Q_1, R_1): below it the sinusoids move the vehicle (the position
//!   error follows them), far above it the position loop filters them out (the error falls as
//!   `1 / (m w^2)`) and they excite nothing the critic can learn from. The `3 n` force frequencies of a
//!   log-spaced grid over `[w_min, w_max]` are dealt round-robin to x, y, z (the same for the torques), so
//!   each channel has slow and fast components and no two channels share a frequency (the cross-axis
//!   products average out). The grid is fixed: the seed only draws the phases, so no seed can be
//!   unlucky in its frequencies.
//! - **Amplitudes** are equal (the configured A) on every sinusoid of every channel, so every channel
//!   is excited by the same force.
//! - **Onset**: the amplitude rises as `sin^2(pi t / (2 T_ramp))` over `ramp_time`, so the probing does
//!   not add to the large initial tracking error while the weights are still far from admissible ones.
//!
//! [`FrequencyLayout::Stratified`] is the former design: frequencies drawn one in each of `n`
//! log-spaced bands of `[w_min, w_max]` and amplitudes in `[A/2, A]`, all from the seed.

use std::cell::RefCell;

use serde::{Deserialize, Serialize};

use crate::math::{DetMath, SplitMix64};

use crate::settings::{Describe, Range, Setting, Visitor};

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
    /// Lowest frequency of the force sinusoids, rad/s.
    pub min_frequency: f64,
    /// Highest frequency of the force sinusoids, rad/s.
    pub max_frequency: f64,
    /// Lowest frequency of the torque sinusoids, rad/s.
    pub torque_min_frequency: f64,
    /// Highest frequency of the torque sinusoids, rad/s.
    pub torque_max_frequency: f64,
    /// Time constant of the exponential decay, s; 0 for none.
    pub decay_time: f64,
    /// Probing stops after this time, s; 0 for never.
    pub duration: f64,
    /// Seed of the generator that draws the phases (and, stratified, amplitudes and frequencies);
    /// absent: the scenario's `seed`.
    pub seed: Option<u64>,
    /// How the frequencies (and amplitudes) are laid out.
    pub frequencies: FrequencyLayout,
    /// Duration of the onset ramp `sin^2(pi t / (2 ramp_time))`, s; 0 for none.
    pub ramp_time: f64,
}

/// How the probing sinusoids are laid out over channels and frequencies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrequencyLayout {
    /// One fixed log-spaced grid of `3 n` frequencies over `[min_frequency, max_frequency]`, dealt
    /// round-robin to the three channels of a kind (force or torque); equal amplitudes; random phases.
    #[default]
    Interleaved,
    /// Frequencies drawn one in each of `n` log-spaced bands, amplitudes drawn in `[A/2, A]`.
    Stratified,
}

impl Default for ProbingConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            force_amplitude: 1.2,
            torque_amplitude: 0.05,
            sinusoids: 4,
            min_frequency: 0.19,
            max_frequency: 1.9,
            torque_min_frequency: 0.9,
            torque_max_frequency: 9.0,
            decay_time: 0.0,
            duration: 0.0,
            seed: None,
            frequencies: FrequencyLayout::Interleaved,
            ramp_time: 40.0,
        }
    }
}

impl Describe for ProbingConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const ENABLED: Setting = Setting::new(
            "enabled",
            "probing",
            "sinusoids added to the inputs while learning (persistent excitation, Remark 5)",
        );
        const FORCE_AMPLITUDE: Setting = Setting::new(
            "force_amplitude",
            "force amplitude",
            "largest amplitude of one force sinusoid",
        )
        .unit("N")
        .range(Range::closed(0.0, 100.0));
        const TORQUE_AMPLITUDE: Setting = Setting::new(
            "torque_amplitude",
            "torque amplitude",
            "largest amplitude of one torque sinusoid",
        )
        .unit("N·m")
        .range(Range::closed(0.0, 10.0));
        const SINUSOIDS: Setting = Setting::new(
            "sinusoids",
            "sinusoids per channel",
            "number of sinusoids per input channel",
        )
        .range(Range::closed(0.0, MAX_SINUSOIDS as f64));
        const MIN_FREQUENCY: Setting =
            Setting::new("min_frequency", "min frequency", "lowest probing frequency")
                .unit("rad/s")
                .range(Range::positive(1e3));
        const MAX_FREQUENCY: Setting = Setting::new(
            "max_frequency",
            "max frequency",
            "highest probing frequency (at least min_frequency)",
        )
        .unit("rad/s")
        .range(Range::closed(0.0, 1e3));
        const DECAY_TIME: Setting = Setting::new(
            "decay_time",
            "decay time",
            "time constant of an exponential decay; 0 for none",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e6));
        const DURATION: Setting = Setting::new(
            "duration",
            "duration",
            "probing stops after this time; 0 for never",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e6));
        const SEED: Setting = Setting::new(
            "seed",
            "seed",
            "seed of the amplitudes, frequencies and phases; absent: the scenario's seed",
        );
        v.flag(&ENABLED, &mut self.enabled);
        v.number(&FORCE_AMPLITUDE, &mut self.force_amplitude);
        v.number(&TORQUE_AMPLITUDE, &mut self.torque_amplitude);
        let mut n = self.sinusoids as u64;
        v.integer(&SINUSOIDS, &mut n);
        self.sinusoids = usize::try_from(n).unwrap_or(usize::MAX);
        v.number(&MIN_FREQUENCY, &mut self.min_frequency);
        v.number(&MAX_FREQUENCY, &mut self.max_frequency);
        let above_min = Range::closed(self.min_frequency.max(0.0), 1e3);
        if self.min_frequency.is_finite() {
            v.constraint(&MAX_FREQUENCY, None, self.max_frequency, above_min);
        }
        const TORQUE_MIN_FREQUENCY: Setting = Setting::new(
            "torque_min_frequency",
            "torque min frequency",
            "lowest torque probing frequency",
        )
        .unit("rad/s")
        .range(Range::positive(1e3));
        const TORQUE_MAX_FREQUENCY: Setting = Setting::new(
            "torque_max_frequency",
            "torque max frequency",
            "highest torque probing frequency (at least torque_min_frequency)",
        )
        .unit("rad/s")
        .range(Range::closed(0.0, 1e3));
        const FREQUENCIES: Setting = Setting::new(
            "frequencies",
            "frequency layout",
            "interleaved: a fixed log grid dealt to the channels; stratified: one random draw per band (the former design)",
        );
        const RAMP_TIME: Setting = Setting::new(
            "ramp_time",
            "onset ramp",
            "the probing rises as sin²(pi t / 2T) over this time; 0 for none",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e6));
        v.number(&TORQUE_MIN_FREQUENCY, &mut self.torque_min_frequency);
        v.number(&TORQUE_MAX_FREQUENCY, &mut self.torque_max_frequency);
        if self.torque_min_frequency.is_finite() {
            let above_min = Range::closed(self.torque_min_frequency.max(0.0), 1e3);
            v.constraint(
                &TORQUE_MAX_FREQUENCY,
                None,
                self.torque_max_frequency,
                above_min,
            );
        }
        let layouts = ["interleaved", "stratified"];
        let current = match self.frequencies {
            FrequencyLayout::Interleaved => layouts[0],
            FrequencyLayout::Stratified => layouts[1],
        };
        if let Some(kind) = v.choice(&FREQUENCIES, current, &layouts) {
            self.frequencies = if kind == layouts[1] {
                FrequencyLayout::Stratified
            } else {
                FrequencyLayout::Interleaved
            };
        }
        v.number(&RAMP_TIME, &mut self.ramp_time);
        v.number(&DECAY_TIME, &mut self.decay_time);
        v.number(&DURATION, &mut self.duration);
        v.optional_integer(&SEED, &mut self.seed);
    }
}

/// One sinusoid of a channel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Sinusoid {
    amplitude: f64,
    omega: f64,
    phase: f64,
}

/// Length of a phasor block, s (2^-10, exact in binary).
const BLOCK: f64 = 1.0 / 1024.0;
/// Blocks from one exactly evaluated anchor to the next.
const BLOCKS_PER_ANCHOR: i64 = 1024;
/// Largest `omega * BLOCK` the in-block polynomials cover to full precision (their truncation
/// error is below 1e-20 there); faster sinusoids are evaluated directly.
const MAX_BLOCK_ANGLE: f64 = 0.0625;

/// The phasors `exp(i (omega b BLOCK + phase))` of every sinusoid at the start of block `b`.
#[derive(Clone, Debug, PartialEq)]
struct PhasorBlock {
    block: i64,
    sin: [f64; 6 * MAX_SINUSOIDS],
    cos: [f64; 6 * MAX_SINUSOIDS],
}

/// The realised probing signal.
///
/// Evaluating `sum a sin(omega t + phase)` directly costs a libm sine (with its argument reduction)
/// per sinusoid per instant, which dominated the learning run. Instead time is cut into blocks of
/// `BLOCK` seconds: the phasor at a block start is the exactly evaluated phasor of the anchor
/// (every `BLOCKS_PER_ANCHOR` blocks) rotated block by block, and within a block the offset's sine
/// and cosine are short Taylor polynomials. Every value is a function of `t` alone (the rotation
/// always starts from the anchor and proceeds in the same order, whatever was asked before), so the
/// results are deterministic; they agree with the direct formula to about 1e-13 of the amplitude.
#[derive(Clone, Debug)]
pub struct ProbingSignal {
    channels: [[Sinusoid; MAX_SINUSOIDS]; 6],
    count: usize,
    decay_time: f64,
    duration: f64,
    ramp_time: f64,
    /// Flattened, channel-major: sinusoid `k` of channel `c` at `c * count + k`.
    amplitude: [f64; 6 * MAX_SINUSOIDS],
    omega: [f64; 6 * MAX_SINUSOIDS],
    /// `cos(omega BLOCK)`, `sin(omega BLOCK)`: one block's rotation.
    step_cos: [f64; 6 * MAX_SINUSOIDS],
    step_sin: [f64; 6 * MAX_SINUSOIDS],
    /// Whether every sinusoid is slow enough for the block polynomials.
    blocks_exact: bool,
    cache: RefCell<PhasorBlock>,
}

impl PartialEq for ProbingSignal {
    fn eq(&self, other: &Self) -> bool {
        self.channels == other.channels
            && self.count == other.count
            && self.decay_time == other.decay_time
            && self.duration == other.duration
            && self.ramp_time == other.ramp_time
    }
}

impl ProbingSignal {
    /// Draws the sinusoids from the settings.
    pub fn new(cfg: &ProbingConfig, scenario_seed: u64) -> Self {
        let mut rng = SplitMix64(cfg.seed.unwrap_or(scenario_seed));
        let count = cfg.sinusoids.min(MAX_SINUSOIDS);
        let mut channels = [[Sinusoid::default(); MAX_SINUSOIDS]; 6];
        let band = |min: f64, max: f64| (min.max(1e-6).dln(), max.max(1e-6).dln());
        let force_band = band(cfg.min_frequency, cfg.max_frequency);
        let torque_band = band(cfg.torque_min_frequency, cfg.torque_max_frequency);
        for (c, channel) in channels.iter_mut().enumerate() {
            let (amp, (lo, hi)) = if c < 3 {
                (cfg.force_amplitude, force_band)
            } else {
                (cfg.torque_amplitude, torque_band)
            };
            for (k, s) in channel.iter_mut().take(count).enumerate() {
                match cfg.frequencies {
                    FrequencyLayout::Interleaved => {
                        s.amplitude = amp;
                        // Grid point c % 3 + 3 k of 3 count log-spaced points.
                        let points = 3 * count;
                        let u = if points > 1 {
                            (c % 3 + 3 * k) as f64 / (points - 1) as f64
                        } else {
                            0.0
                        };
                        s.omega = (lo + (hi - lo) * u).dexp();
                    }
                    FrequencyLayout::Stratified => {
                        s.amplitude = amp * (0.5 + 0.5 * rng.next_f64());
                        // The k-th sinusoid lies in the k-th of `count` log-spaced bands, so every
                        // channel excites both slow and fast motion.
                        let u = (k as f64 + rng.next_f64()) / count as f64;
                        s.omega = (lo + (hi - lo) * u).dexp();
                    }
                }
                s.phase = std::f64::consts::TAU * rng.next_f64();
            }
        }
        let mut amplitude = [0.0; 6 * MAX_SINUSOIDS];
        let mut omega = [0.0; 6 * MAX_SINUSOIDS];
        let mut step_cos = [1.0; 6 * MAX_SINUSOIDS];
        let mut step_sin = [0.0; 6 * MAX_SINUSOIDS];
        for (c, channel) in channels.iter().enumerate() {
            for (k, s) in channel[..count].iter().enumerate() {
                let i = c * count + k;
                amplitude[i] = s.amplitude;
                omega[i] = s.omega;
                (step_sin[i], step_cos[i]) = (s.omega * BLOCK).dsin_cos();
            }
        }
        let blocks_exact = omega[..6 * count]
            .iter()
            .all(|w| (w * BLOCK).abs() <= MAX_BLOCK_ANGLE);
        Self {
            channels,
            count,
            decay_time: cfg.decay_time,
            duration: cfg.duration,
            ramp_time: cfg.ramp_time,
            amplitude,
            omega,
            step_cos,
            step_sin,
            blocks_exact,
            cache: RefCell::new(PhasorBlock {
                block: i64::MIN,
                sin: [0.0; 6 * MAX_SINUSOIDS],
                cos: [0.0; 6 * MAX_SINUSOIDS],
            }),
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
        let envelope = self.envelope(t);
        let block = (t / BLOCK).floor();
        // Blocks index times up to about 2^53 ms: beyond that (or for non-finite t) evaluate directly.
        if !self.blocks_exact || !block.is_finite() || block.abs() >= 1e15 {
            return self.at_direct(t, envelope);
        }
        let block = block as i64;
        // Exact: t and the block start are within a factor 2 of each other (or the block is 0).
        let offset = t - block as f64 * BLOCK;
        let mut cache = self.cache.borrow_mut();
        self.advance_to(&mut cache, block);
        let n = 6 * self.count;
        let mut terms = [0.0; 6 * MAX_SINUSOIDS];
        for i in 0..n {
            let x = self.omega[i] * offset;
            let x2 = x * x;
            // sin x and cos x for |x| <= MAX_BLOCK_ANGLE (next terms below 1e-20).
            let sin_x = x
                * (1.0
                    + x2 * (-1.0 / 6.0
                        + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 / 362_880.0))));
            let cos_x = 1.0
                + x2 * (-0.5
                    + x2 * (1.0 / 24.0
                        + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40_320.0 - x2 / 3_628_800.0))));
            // Im(exp(i theta_b) exp(i x)).
            terms[i] = self.amplitude[i] * (cache.sin[i] * cos_x + cache.cos[i] * sin_x);
        }
        for (c, o) in out.iter_mut().enumerate() {
            *o = envelope
                * terms[c * self.count..(c + 1) * self.count]
                    .iter()
                    .sum::<f64>();
        }
        out
    }

    /// The onset ramp times the decay at `t`.
    fn envelope(&self, t: f64) -> f64 {
        let decay = if self.decay_time > 0.0 {
            (-t / self.decay_time).dexp()
        } else {
            1.0
        };
        let ramp = if self.ramp_time > 0.0 && t < self.ramp_time {
            let s = (0.5 * std::f64::consts::PI * t.max(0.0) / self.ramp_time).dsin();
            s * s
        } else {
            1.0
        };
        ramp * decay
    }

    /// The direct formula `envelope * sum a sin(omega t + phase)`.
    fn at_direct(&self, t: f64, envelope: f64) -> [f64; 6] {
        let mut out = [0.0; 6];
        for (o, channel) in out.iter_mut().zip(&self.channels) {
            let mut v = 0.0;
            for s in &channel[..self.count] {
                v += s.amplitude * (s.omega * t + s.phase).dsin();
            }
            *o = envelope * v;
        }
        out
    }

    /// Brings the cached phasors to the start of `block`: from the cache if it lies earlier in the
    /// same anchor interval, otherwise from the anchor's exact values, one block rotation at a time.
    fn advance_to(&self, cache: &mut PhasorBlock, block: i64) {
        if cache.block == block {
            return;
        }
        let anchor = block - block.rem_euclid(BLOCKS_PER_ANCHOR);
        if !(anchor..block).contains(&cache.block) {
            let t_anchor = anchor as f64 * BLOCK;
            for (c, channel) in self.channels.iter().enumerate() {
                for (k, s) in channel[..self.count].iter().enumerate() {
                    let i = c * self.count + k;
                    (cache.sin[i], cache.cos[i]) = (s.omega * t_anchor + s.phase).dsin_cos();
                }
            }
            cache.block = anchor;
        }
        let n = 6 * self.count;
        while cache.block < block {
            for i in 0..n {
                let (s, c) = (cache.sin[i], cache.cos[i]);
                cache.sin[i] = s * self.step_cos[i] + c * self.step_sin[i];
                cache.cos[i] = c * self.step_cos[i] - s * self.step_sin[i];
            }
            cache.block += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn signal(max_frequency: f64) -> ProbingSignal {
        let cfg = ProbingConfig {
            sinusoids: 4,
            max_frequency,
            torque_max_frequency: max_frequency,
            ..ProbingConfig::default()
        };
        ProbingSignal::new(&cfg, 7)
    }

    #[test]
    fn block_evaluation_matches_the_direct_formula() {
        let p = signal(10.0);
        assert!(p.blocks_exact);
        let mut worst: f64 = 0.0;
        // Forward in RK4-like steps, then a jump back and forth across anchors.
        let times = (0..20_000).map(|k| k as f64 * 0.0005).chain([
            599.9993,
            3.25,
            1.0 + 1e-12,
            0.0,
            123.456789,
            1.0,
        ]);
        for t in times {
            let fast = p.at(t);
            let direct = p.at_direct(t, p.envelope(t));
            for (a, b) in fast.iter().zip(&direct) {
                worst = worst.max((a - b).abs());
            }
        }
        // Amplitudes are O(1) N and O(0.05) N·m.
        assert!(worst < 1e-11, "largest deviation {worst:e}");
    }

    #[test]
    fn values_depend_on_time_alone() {
        let a = signal(10.0);
        let b = signal(10.0);
        // `a` walks up to the time, `b` jumps straight there and back.
        for k in 0..3000 {
            a.at(k as f64 * 0.001);
        }
        b.at(500.0);
        for t in [2.9995, 3.0, 2.0, 0.5] {
            let (va, vb) = (a.at(t), b.at(t));
            for (x, y) in va.iter().zip(&vb) {
                assert_eq!(x.to_bits(), y.to_bits(), "t = {t}");
            }
        }
    }

    #[test]
    fn interleaved_grid_gives_every_channel_distinct_frequencies_across_the_band() {
        let cfg = ProbingConfig::default();
        let p = ProbingSignal::new(&cfg, 3);
        for (kind, band) in [
            (0..3, (cfg.min_frequency, cfg.max_frequency)),
            (3..6, (cfg.torque_min_frequency, cfg.torque_max_frequency)),
        ] {
            let mut all: Vec<f64> = Vec::new();
            for c in kind {
                let w: Vec<f64> = p.channels[c][..p.count].iter().map(|s| s.omega).collect();
                // Each channel spans most of the band.
                assert!(
                    w[0] < band.0 * 2.0 && w[p.count - 1] > band.1 / 2.0,
                    "{w:?}"
                );
                all.extend(w);
            }
            all.sort_by(f64::total_cmp);
            assert!((all[0] - band.0).abs() < 1e-12 && (all[all.len() - 1] - band.1).abs() < 1e-9);
            assert!(all.windows(2).all(|p| p[1] > p[0] * 1.05), "{all:?}");
        }
        assert!(
            p.channels[0][..p.count]
                .iter()
                .all(|s| s.amplitude == cfg.force_amplitude)
        );
        // The onset ramp: nothing at t = 0, half way at half the ramp, full after it.
        assert_eq!(p.envelope(0.0), 0.0);
        assert!((p.envelope(0.5 * cfg.ramp_time) - 0.5).abs() < 1e-12);
        assert_eq!(p.envelope(cfg.ramp_time), 1.0);
    }

    #[test]
    fn fast_sinusoids_fall_back_to_the_direct_formula() {
        let p = signal(500.0);
        assert!(!p.blocks_exact);
        for t in [0.0, 0.0123, 7.5] {
            assert_eq!(p.at(t), p.at_direct(t, p.envelope(t)));
        }
    }
}
