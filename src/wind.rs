//! Wind: the air's velocity in the world frame as a function of time: a steady part, discrete
//! 1-cosine gusts (MIL-F-8785C's discrete gust shape) and Dryden turbulence (MIL-F-8785C's
//! low-altitude form). The plant feels it through the aerodynamic force of the air-relative
//! velocity ([`crate::model::wind_force_world`]); the controller does not know it (its observers
//! see it as part of d_p).
//!
//! The turbulence is a seeded random process: [`DrydenTurbulence`] draws it one integration step
//! at a time (an exact discretisation of the MIL-F-8785C forming filters) and interpolates it
//! linearly inside the step, so every RK4 stage of a step sees the same continuous function of
//! time. Its state is a few numbers whatever the horizon.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::math::DetMath;
use crate::math::SplitMix64;
use crate::settings::{Describe, Range, Setting, Visitor};

/// Feet per metre: the MIL-F-8785C formulas are written in feet.
const FEET_PER_METRE: f64 = 1.0 / 0.3048;
/// The lowest and highest altitude of MIL-F-8785C's low-altitude model, m (10 ft and 1000 ft).
pub const LOW_ALTITUDE_RANGE: (f64, f64) = (3.048, 304.8);
/// The airspeed the turbulence is advected at when none is given: the steady wind's speed, but at
/// least this, m/s (the frozen-turbulence hypothesis needs a nonzero speed).
pub const MIN_AIRSPEED: f64 = 1.0;
/// Mixed into the scenario's seed for the turbulence's own stream, so that its draws are not the
/// probing signal's (which starts from the scenario's seed itself).
const TURBULENCE_STREAM: u64 = 0x5455_5242_554C_454E;

/// A discrete gust `v(t) = peak (1 - cos(2 pi (t - start) / duration)) / 2` for
/// `start <= t <= start + duration`, zero otherwise.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gust {
    /// When the gust begins, s.
    pub start: f64,
    /// How long it lasts, s (0: no gust).
    pub duration: f64,
    /// Its peak velocity, m/s (world frame).
    pub peak: [f64; 3],
}

impl Gust {
    /// The gust's velocity at `t`.
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        let s = t - self.start;
        if self.duration <= 0.0 || s < 0.0 || s > self.duration {
            return Vector3::zeros();
        }
        let shape = 0.5 * (1.0 - (std::f64::consts::TAU * s / self.duration).dcos());
        Vector3::from(self.peak) * shape
    }

    /// Whether it never blows (no duration or no peak).
    pub fn is_calm(&self) -> bool {
        self.duration <= 0.0 || self.peak == [0.0; 3]
    }
}

impl Describe for Gust {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const START: Setting = Setting::new("start", "start", "when the gust begins")
            .unit("s")
            .range(Range::closed(0.0, 1e6));
        const DURATION: Setting = Setting::new(
            "duration",
            "duration",
            "how long the gust lasts; 0 for no gust",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e4));
        const PEAK: Setting = Setting::new("peak", "peak", "peak gust velocity, world frame")
            .unit("m/s")
            .range(Range::symmetric(100.0));
        v.number(&START, &mut self.start);
        v.number(&DURATION, &mut self.duration);
        v.numbers(&PEAK, &mut self.peak);
    }
}

/// The scenario's `[wind.turbulence]`: Dryden turbulence, MIL-F-8785C low-altitude form.
///
/// Intensities and scale lengths come from the altitude and the wind speed at 20 ft
/// ([`mil_f_8785c_low_altitude`]) unless `sigma` and `length` give them directly. The axes are the
/// spec's for low altitude: u along the mean (steady) wind's horizontal direction (world x when
/// there is none), w vertical (world z), v horizontal, completing them (v = z × u).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurbulenceConfig {
    /// Whether the turbulence blows.
    pub enabled: bool,
    /// Altitude above ground the statistics are taken at, m (one altitude for the whole run).
    pub altitude: f64,
    /// Wind speed at 20 ft (W20), m/s; absent: the steady wind's horizontal speed.
    pub wind_speed_20ft: Option<f64>,
    /// Intensities (sigma_u, sigma_v, sigma_w), m/s; absent: from the altitude and W20.
    pub sigma: Option<Vec<f64>>,
    /// Scale lengths (L_u, L_v, L_w), m; absent: from the altitude.
    pub length: Option<Vec<f64>>,
    /// The airspeed V that turns the spatial spectra into temporal ones, m/s; absent: the steady
    /// wind's speed, at least [`MIN_AIRSPEED`].
    pub airspeed: Option<f64>,
    /// Seed of the white noise; absent: derived from the scenario's seed.
    pub seed: Option<u64>,
}

impl Default for TurbulenceConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            altitude: 10.0,
            wind_speed_20ft: None,
            sigma: None,
            length: None,
            airspeed: None,
            seed: None,
        }
    }
}

/// MIL-F-8785C's low-altitude turbulence (§3.7, atmospheric disturbances; also MIL-HDBK-1797):
/// intensities
/// `(sigma_u, sigma_v, sigma_w)` in m/s and scale lengths `(L_u, L_v, L_w)` in m at altitude
/// `altitude` (m) for the wind speed `w20` (m/s) at 20 ft. With h in feet:
/// `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2`, `sigma_w = 0.1 W20`,
/// `sigma_u / sigma_w = sigma_v / sigma_w = 1 / (0.177 + 0.000823 h)^0.4`. These are the
/// MIL-F-8785C lengths, used with its filters ([`DrydenTurbulence`]); MIL-HDBK-1797 writes L_v
/// and L_w as half these and has 2 L_v, 2 L_w in its spectra: the same spectra.
pub fn mil_f_8785c_low_altitude(altitude: f64, w20: f64) -> ([f64; 3], [f64; 3]) {
    let h_ft = altitude * FEET_PER_METRE;
    let base = 0.177 + 0.000823 * h_ft;
    let l_u_ft = h_ft / libm::pow(base, 1.2);
    let sigma_w = 0.1 * w20;
    let sigma_u = sigma_w / libm::pow(base, 0.4);
    let l_u = l_u_ft / FEET_PER_METRE;
    ([sigma_u, sigma_u, sigma_w], [l_u, l_u, altitude])
}

impl TurbulenceConfig {
    /// The intensities (m/s) and scale lengths (m) in effect, per axis u, v, w, with `steady` the
    /// steady wind (world frame, m/s).
    pub fn sigma_and_length(&self, steady: &[f64; 3]) -> ([f64; 3], [f64; 3]) {
        let w20 = self
            .wind_speed_20ft
            .unwrap_or_else(|| steady[0].hypot(steady[1]));
        let (sigma, length) = mil_f_8785c_low_altitude(self.altitude, w20);
        let three = |given: &Option<Vec<f64>>, derived: [f64; 3]| match given {
            Some(v) if v.len() == 3 => [v[0], v[1], v[2]],
            _ => derived,
        };
        (three(&self.sigma, sigma), three(&self.length, length))
    }

    /// The airspeed V of the frozen-turbulence hypothesis, m/s.
    pub fn airspeed(&self, steady: &[f64; 3]) -> f64 {
        self.airspeed
            .unwrap_or_else(|| Vector3::from(*steady).norm().max(MIN_AIRSPEED))
    }

    /// Whether it blows at all.
    pub fn is_calm(&self, steady: &[f64; 3]) -> bool {
        !self.enabled || self.sigma_and_length(steady).0 == [0.0; 3]
    }
}

impl Describe for TurbulenceConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const ENABLED: Setting = Setting::new(
            "enabled",
            "turbulence on",
            "Dryden turbulence (MIL-F-8785C low-altitude form) on top of the steady wind",
        )
        .reset();
        const ALTITUDE: Setting = Setting::new(
            "altitude",
            "altitude",
            "altitude above ground of the turbulence statistics (10 ft to 1000 ft)",
        )
        .unit("m")
        .range(Range::closed(LOW_ALTITUDE_RANGE.0, LOW_ALTITUDE_RANGE.1))
        .reset();
        const W20: Setting = Setting::new(
            "wind_speed_20ft",
            "wind at 20 ft",
            "wind speed at 20 ft, W20 (sigma_w = 0.1 W20); absent: the steady wind's horizontal speed",
        )
        .unit("m/s")
        .range(Range::closed(0.0, 50.0))
        .reset();
        const SIGMA: Setting = Setting::new(
            "sigma",
            "intensities",
            "turbulence intensities (sigma_u, sigma_v, sigma_w); absent: from altitude and W20",
        )
        .unit("m/s")
        .range(Range::closed(0.0, 20.0))
        .reset();
        const LENGTH: Setting = Setting::new(
            "length",
            "scale lengths",
            "turbulence scale lengths (L_u, L_v, L_w); absent: from the altitude",
        )
        .unit("m")
        .range(Range::positive(1e4))
        .reset();
        const AIRSPEED: Setting = Setting::new(
            "airspeed",
            "airspeed",
            "airspeed V of the frozen turbulence (time scale L/V); absent: the steady wind's speed, at least 1 m/s",
        )
        .unit("m/s")
        .range(Range::closed(0.1, 200.0))
        .reset();
        const SEED: Setting = Setting::new(
            "seed",
            "seed",
            "seed of the turbulence's white noise; absent: derived from the scenario's seed",
        )
        .reset();
        v.flag(&ENABLED, &mut self.enabled);
        v.number(&ALTITUDE, &mut self.altitude);
        v.optional_number(&W20, &mut self.wind_speed_20ft, 5.0);
        v.optional_numbers(&SIGMA, &mut self.sigma, 3);
        v.optional_numbers(&LENGTH, &mut self.length, 3);
        v.optional_number(&AIRSPEED, &mut self.airspeed, 5.0);
        v.optional_integer(&SEED, &mut self.seed);
    }
}

/// Standard normal draws from a seeded SplitMix64 (Box–Muller with the deterministic `libm`
/// logarithm, sine and cosine): the same bits on every platform.
#[derive(Clone, Debug)]
pub struct StandardNormal {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl StandardNormal {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64(seed),
            spare: None,
        }
    }

    /// The next draw of N(0, 1).
    pub fn draw(&mut self) -> f64 {
        if let Some(x) = self.spare.take() {
            return x;
        }
        // 1 - U lies in (0, 1]: the logarithm is finite.
        let u1 = 1.0 - self.rng.next_f64();
        let u2 = self.rng.next_f64();
        let radius = (-2.0 * u1.dln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).dsin_cos();
        self.spare = Some(radius * s);
        radius * c
    }
}

/// One step of the first-order forming filter in normalised form (`z` of unit variance):
/// `z' = phi z + gain n`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FirstOrderStep {
    phi: f64,
    gain: f64,
}

impl FirstOrderStep {
    /// The exact discretisation over `r = V h / L`: phi = e^-r, gain = sqrt(1 - e^-2r).
    fn new(r: f64) -> Self {
        Self {
            phi: (-r).dexp(),
            gain: (-libm::expm1(-2.0 * r)).sqrt(),
        }
    }
}

/// One step of the second-order forming filter in normalised form (state of identity stationary
/// covariance): `z' = Phi z + L n`, `L` the Cholesky factor of the step's noise covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SecondOrderStep {
    phi: [[f64; 2]; 2],
    chol: [f64; 3],
}

impl SecondOrderStep {
    /// The exact discretisation over `r = V h / L` of the filter with the double pole at -V/L
    /// (see [`DrydenTurbulence`]): `Phi = e^-r [[1 + r, r], [-r, 1 - r]]`, and with x = 2r the
    /// noise covariance `Q = I - Phi Phi^T`: `Q11 = 1 - e^-x (1 + x + x²/2)`,
    /// `Q12 = e^-x x²/2`, `Q22 = 1 - e^-x (1 - x + x²/2)`, each written so that it keeps its
    /// digits when the step is short against L/V.
    fn new(r: f64) -> Self {
        let e = (-r).dexp();
        let x = 2.0 * r;
        let ex = (-x).dexp();
        let q11 = if x < 1.0 {
            // e^-x times the tail sum_{k >= 3} x^k / k!: positive terms, no cancellation.
            let mut term = x * x * x / 6.0;
            let mut sum = 0.0f64;
            let mut k = 3.0;
            while term > 1e-18 * sum.max(f64::MIN_POSITIVE) {
                sum += term;
                k += 1.0;
                term *= x / k;
            }
            ex * sum
        } else {
            1.0 - ex * (1.0 + x + 0.5 * x * x)
        };
        let q12 = ex * 0.5 * x * x;
        let q22 = -libm::expm1(-x) + ex * (x - 0.5 * x * x);
        let l11 = q11.sqrt();
        let l21 = if l11 > 0.0 { q12 / l11 } else { 0.0 };
        let l22 = (q22 - l21 * l21).max(0.0).sqrt();
        Self {
            phi: [[e * (1.0 + r), e * r], [-e * r, e * (1.0 - r)]],
            chol: [l11, l21, l22],
        }
    }

    fn advance(&self, z: &mut [f64; 2], n1: f64, n2: f64) {
        let p = &self.phi;
        let z0 = p[0][0] * z[0] + p[0][1] * z[1] + self.chol[0] * n1;
        let z1 = p[1][0] * z[0] + p[1][1] * z[1] + self.chol[1] * n1 + self.chol[2] * n2;
        *z = [z0, z1];
    }
}

/// The discretisation of the three filters for one step length.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TurbulenceStep {
    h: f64,
    u: FirstOrderStep,
    v: SecondOrderStep,
    w: SecondOrderStep,
}

/// Dryden turbulence, realised: MIL-F-8785C's forming filters driven by seeded white noise.
///
/// The filters (MIL-F-8785C §3.7, the Dryden form; MIL-HDBK-1797 writes the same with its own
/// lengths; MATLAB's Dryden Wind Turbulence Model block documents both), V the airspeed:
/// `H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + L_u s / V)` and
/// `H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) L_v s / V) / (1 + L_v s / V)^2`
/// (H_w likewise with sigma_w, L_w), driven by white noise of unit spectral density. Their
/// outputs are stationary Gaussian processes with variance sigma² and autocorrelations
/// `sigma_u² exp(-V tau / L_u)` and `sigma_v² (1 - V tau / (2 L_v)) exp(-V tau / L_v)`.
///
/// Each is realised in a normalised state space whose stationary covariance is the identity
/// (a = V / L): u = sigma_u z with `dz = -a z dt + sqrt(2a) dW`; v = sigma_v (z_1 + sqrt(3) z_2) / 2
/// with the state matrix `a [[-1, 1], [-1, -1]]` plus noise, which has exactly H_v's transfer
/// function and stationary statistics. A step of length h is advanced by the exact discretisation
/// (`z' = Phi z + w`, w Gaussian with the covariance of the noise integrated over the step), so the
/// samples at the step instants have exactly the continuous process's joint distribution whatever
/// h is. The state starts from the stationary distribution. Within a step the velocity is
/// interpolated linearly between the samples at its ends.
#[derive(Clone, Debug)]
pub struct DrydenTurbulence {
    sigma: [f64; 3],
    length: [f64; 3],
    airspeed: f64,
    /// World-frame unit vectors of the u, v, w axes.
    axes: [Vector3<f64>; 3],
    noise: StandardNormal,
    z_u: f64,
    z_v: [f64; 2],
    z_w: [f64; 2],
    step: Option<TurbulenceStep>,
    /// Turbulence velocity (world frame) at the start and the end of the current step.
    start: Vector3<f64>,
    end: Vector3<f64>,
    /// Start time and length of the current step (`None` before the first).
    window: Option<(f64, f64)>,
}

impl DrydenTurbulence {
    /// The turbulence of `config` over the steady wind `steady` (world frame, m/s), from `seed`.
    pub fn new(config: &TurbulenceConfig, steady: &[f64; 3], seed: u64) -> Self {
        let (sigma, length) = config.sigma_and_length(steady);
        let horizontal = Vector3::new(steady[0], steady[1], 0.0);
        let e_u = if horizontal.norm() > 0.0 {
            horizontal.normalize()
        } else {
            Vector3::x()
        };
        let e_w = Vector3::z();
        let e_v = e_w.cross(&e_u);
        let mut noise = StandardNormal::new(seed);
        // The stationary distribution: every normalised state is N(0, 1), independent.
        let z_u = noise.draw();
        let z_v = [noise.draw(), noise.draw()];
        let z_w = [noise.draw(), noise.draw()];
        let mut t = Self {
            sigma,
            length,
            airspeed: config.airspeed(steady),
            axes: [e_u, e_v, e_w],
            noise,
            z_u,
            z_v,
            z_w,
            step: None,
            start: Vector3::zeros(),
            end: Vector3::zeros(),
            window: None,
        };
        t.start = t.output();
        t.end = t.start;
        t
    }

    /// The intensities (m/s) and scale lengths (m) per axis u, v, w.
    pub fn sigma_and_length(&self) -> ([f64; 3], [f64; 3]) {
        (self.sigma, self.length)
    }

    /// The airspeed V, m/s.
    pub fn airspeed(&self) -> f64 {
        self.airspeed
    }

    /// The world-frame unit vectors of the u (along the mean wind), v and w (vertical) axes.
    pub fn axes(&self) -> [Vector3<f64>; 3] {
        self.axes
    }

    /// The turbulence velocity of the current state, world frame.
    fn output(&self) -> Vector3<f64> {
        let [su, sv, sw] = self.sigma;
        let sqrt3 = 3.0f64.sqrt();
        let u = su * self.z_u;
        let v = sv * 0.5 * (self.z_v[0] + sqrt3 * self.z_v[1]);
        let w = sw * 0.5 * (self.z_w[0] + sqrt3 * self.z_w[1]);
        self.axes[0] * u + self.axes[1] * v + self.axes[2] * w
    }

    /// Begins an integration step `[t, t + h]`: the sample at its end is drawn now (the previous
    /// step's end is this one's start). Call once per step, before evaluating inside it.
    pub fn begin_step(&mut self, t: f64, h: f64) {
        if self.window.is_some() {
            self.start = self.end;
        }
        let step = match self.step {
            Some(s) if s.h.to_bits() == h.to_bits() => s,
            _ => {
                let r = |l: f64| self.airspeed * h / l;
                let s = TurbulenceStep {
                    h,
                    u: FirstOrderStep::new(r(self.length[0])),
                    v: SecondOrderStep::new(r(self.length[1])),
                    w: SecondOrderStep::new(r(self.length[2])),
                };
                self.step = Some(s);
                s
            }
        };
        let n = &mut self.noise;
        self.z_u = step.u.phi * self.z_u + step.u.gain * n.draw();
        let (a, b) = (n.draw(), n.draw());
        step.v.advance(&mut self.z_v, a, b);
        let (a, b) = (n.draw(), n.draw());
        step.w.advance(&mut self.z_w, a, b);
        self.end = self.output();
        self.window = Some((t, h));
    }

    /// The turbulence velocity at `t` (world frame, m/s): interpolated linearly inside the current
    /// step; before the first step, the initial sample.
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        match self.window {
            None => self.start,
            Some((t0, h)) => {
                let f = ((t - t0) / h).clamp(0.0, 1.0);
                self.start + (self.end - self.start) * f
            }
        }
    }
}

/// The scenario's `[wind]`.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "WindConfigFile")]
pub struct WindConfig {
    /// Steady wind velocity, m/s (world frame; the direction the air moves to).
    pub velocity: [f64; 3],
    /// Discrete 1-cosine gusts on top of it (`[[wind.gusts]]`); they add up where they overlap.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub gusts: Vec<Gust>,
    /// Dryden turbulence (`[wind.turbulence]`).
    #[serde(skip_serializing_if = "TurbulenceConfig::is_off")]
    pub turbulence: TurbulenceConfig,
}

/// `[wind]` as a file may write it: also the single `gust = {..}` of earlier versions, read as
/// the first of the gusts.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
struct WindConfigFile {
    velocity: [f64; 3],
    gust: Option<Gust>,
    gusts: Vec<Gust>,
    turbulence: TurbulenceConfig,
}

impl From<WindConfigFile> for WindConfig {
    fn from(f: WindConfigFile) -> Self {
        Self {
            velocity: f.velocity,
            gusts: f.gust.into_iter().chain(f.gusts).collect(),
            turbulence: f.turbulence,
        }
    }
}

impl TurbulenceConfig {
    /// Whether every setting is at its default (nothing to write out).
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }
}

impl WindConfig {
    /// Whether every setting is at its default (nothing to write out).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether there is no wind at all (the plant then skips the wind force).
    pub fn is_calm(&self) -> bool {
        self.velocity == [0.0; 3]
            && self.gusts.iter().all(Gust::is_calm)
            && self.turbulence.is_calm(&self.velocity)
    }

    /// The deterministic part of the wind at `t` (steady plus gusts), m/s, world frame.
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        let mut v = Vector3::from(self.velocity);
        for g in &self.gusts {
            v += g.velocity_at(t);
        }
        v
    }

    /// The turbulence's seed: its own, or the scenario's mixed with a constant of its stream.
    pub fn turbulence_seed(&self, scenario_seed: u64) -> u64 {
        self.turbulence
            .seed
            .unwrap_or(scenario_seed ^ TURBULENCE_STREAM)
    }
}

impl Describe for WindConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const VELOCITY: Setting = Setting::new(
            "velocity",
            "steady wind",
            "steady wind velocity, world frame (the direction the air moves to)",
        )
        .unit("m/s")
        .range(Range::symmetric(100.0));
        const GUSTS: Setting = Setting::new(
            "gusts",
            "1-cosine gusts",
            "discrete 1-cosine gusts [[wind.gusts]] {start, duration, peak}; overlapping gusts add",
        );
        v.numbers(&VELOCITY, &mut self.velocity);
        v.list(&GUSTS, &mut self.gusts);
        v.section("turbulence", "Dryden turbulence", &mut |v| {
            self.turbulence.describe(v)
        });
    }
}

/// The wind of a running simulation: the scenario's steady wind and gusts, and its turbulence
/// realised (advanced once per integration step by [`WindField::begin_step`]).
#[derive(Clone, Debug)]
pub struct WindField {
    config: WindConfig,
    turbulence: Option<DrydenTurbulence>,
}

impl WindField {
    /// The wind of `config`, its turbulence seeded from `scenario_seed` unless it has its own.
    pub fn new(config: &WindConfig, scenario_seed: u64) -> Self {
        let turbulence = (!config.turbulence.is_calm(&config.velocity)).then(|| {
            DrydenTurbulence::new(
                &config.turbulence,
                &config.velocity,
                config.turbulence_seed(scenario_seed),
            )
        });
        Self {
            config: config.clone(),
            turbulence,
        }
    }

    /// The wind after a live change to `config`: its steady wind and gusts at once, the
    /// turbulence of `previous` running on as it is (the turbulence's settings apply after a
    /// reset); `None` when the plant then feels no air-relative force (calm air and no quadratic
    /// drag).
    pub fn after_live_change(
        previous: Option<Self>,
        config: &WindConfig,
        quadratic_drag: bool,
    ) -> Option<Self> {
        let field = Self {
            config: config.clone(),
            turbulence: previous.and_then(|w| w.turbulence),
        };
        (quadratic_drag || !field.is_calm()).then_some(field)
    }

    /// Whether there is no wind at all.
    pub fn is_calm(&self) -> bool {
        self.turbulence.is_none()
            && self.config.velocity == [0.0; 3]
            && self.config.gusts.iter().all(Gust::is_calm)
    }

    /// The realised turbulence, if any.
    pub fn turbulence(&self) -> Option<&DrydenTurbulence> {
        self.turbulence.as_ref()
    }

    /// Begins the integration step `[t, t + h]` (draws the turbulence at its end).
    pub fn begin_step(&mut self, t: f64, h: f64) {
        if let Some(turb) = &mut self.turbulence {
            turb.begin_step(t, h);
        }
    }

    /// The wind velocity at `t` inside the current step, m/s, world frame.
    pub fn velocity_at(&self, t: f64) -> Vector3<f64> {
        let v = self.config.velocity_at(t);
        match &self.turbulence {
            Some(turb) => v + turb.velocity_at(t),
            None => v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gust_rises_to_its_peak_at_half_its_duration_and_ends_at_zero() {
        let g = Gust {
            start: 2.0,
            duration: 4.0,
            peak: [3.0, 0.0, -1.0],
        };
        assert_eq!(g.velocity_at(1.9), Vector3::zeros());
        assert!((g.velocity_at(4.0) - Vector3::new(3.0, 0.0, -1.0)).norm() < 1e-12);
        assert!(g.velocity_at(6.0).norm() < 1e-12);
        assert_eq!(g.velocity_at(6.1), Vector3::zeros());
        assert!(
            (g.velocity_at(3.0)[0] - 1.5).abs() < 1e-12,
            "half-way up at a quarter"
        );
    }

    /// The step's noise covariance is `I - Phi Phi^T` (the state stays at unit covariance), and the
    /// short-step forms agree with the direct ones where both are accurate.
    #[test]
    fn the_second_order_step_keeps_the_stationary_covariance() {
        for r in [1e-6, 1e-3, 0.3, 0.49, 0.51, 2.0, 10.0] {
            let s = SecondOrderStep::new(r);
            let p = s.phi;
            let [l11, l21, l22] = s.chol;
            let q = [[l11 * l11, l11 * l21], [l11 * l21, l21 * l21 + l22 * l22]];
            for i in 0..2 {
                for j in 0..2 {
                    let pp = p[i][0] * p[j][0] + p[i][1] * p[j][1];
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (pp + q[i][j] - want).abs() < 1e-14,
                        "r = {r}, ({i}, {j}): {}",
                        pp + q[i][j]
                    );
                }
            }
            // The leading term of Q11 for a short step: (2r)³/6 = 4r³/3.
            if r < 1e-2 {
                let lead = 4.0 * r * r * r / 3.0;
                assert!(((l11 * l11) / lead - 1.0).abs() < 2.0 * r, "r = {r}");
            }
        }
    }

    #[test]
    fn the_low_altitude_lengths_and_intensities_follow_mil_f_8785c() {
        // h = 1000 ft: 0.177 + 0.823 = 1, so L_u = L_v = h and sigma_u = sigma_w = 0.1 W20.
        let (sigma, length) = mil_f_8785c_low_altitude(304.8, 10.0);
        assert!((length[0] - 304.8).abs() < 1e-9 && (length[1] - 304.8).abs() < 1e-9);
        assert!((length[2] - 304.8).abs() < 1e-12);
        for s in sigma {
            assert!((s - 1.0).abs() < 1e-12, "{sigma:?}");
        }
    }
}
