//! Scenario files: one TOML file describes a whole run (vehicle, reference, disturbance, controller,
//! learning, integrator, horizon, seed, outputs). Unknown keys are rejected; every value is
//! range-checked with an error that names the field and the allowed range.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::control::adp::{AdpConfig, CriticWeights, WeightInit};
use crate::disturbance::DisturbanceSpec;
use crate::model::Vehicle;
use crate::reference::ReferenceSpec;

/// Initial state of the vehicle.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// Position, m.
    pub position: [f64; 3],
    /// Velocity, m/s.
    pub velocity: [f64; 3],
    /// Euler angles [phi, theta, psi], rad.
    pub attitude: [f64; 3],
    /// Body rates, rad/s.
    pub body_rates: [f64; 3],
}

/// Integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorConfig {
    /// Fixed RK4 step, s (the closed loop is integrated as one system).
    pub dt: f64,
    /// If set, the controller is sampled at this rate (Hz) with a zero-order hold instead of being
    /// evaluated continuously at every RK4 stage; its own states then advance by explicit Euler at
    /// that rate, as on a flight computer.
    pub controller_rate: Option<f64>,
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            controller_rate: None,
        }
    }
}

/// Horizon, recording and metric windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Simulated horizon, s.
    pub duration: f64,
    /// Recording rate, Hz (the recorder keeps every `1 / (rate dt)`-th step).
    #[serde(default = "default_record_rate")]
    pub record_rate: f64,
    /// Start of the steady window of the metrics, s (absent: half the horizon).
    #[serde(default)]
    pub steady_window_start: Option<f64>,
    /// Start of the window of the disturbance-estimation metrics, s (absent: 2 s, or a tenth of a
    /// shorter horizon).
    #[serde(default)]
    pub estimation_window_start: Option<f64>,
}

impl RunConfig {
    /// The start of the steady window, s.
    pub fn steady_start(&self) -> f64 {
        self.steady_window_start.unwrap_or(0.5 * self.duration)
    }
    /// The start of the estimation window, s.
    pub fn estimation_start(&self) -> f64 {
        self.estimation_window_start
            .unwrap_or((0.1 * self.duration).min(2.0))
    }
}

fn default_record_rate() -> f64 {
    100.0
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            duration: 40.0,
            record_rate: default_record_rate(),
            steady_window_start: None,
            estimation_window_start: None,
        }
    }
}

/// Limits that end a run with a diagnostic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LimitConfig {
    /// Largest |phi| and |theta|, rad (Assumption 1: below pi/2).
    pub max_tilt: f64,
    /// Largest position error norm, m.
    pub max_position_error: f64,
    /// Largest body rate, rad/s.
    pub max_body_rate: f64,
    /// Largest magnitude of any controller state (critic weights, observer auxiliaries).
    pub max_controller_state: f64,
}

impl Default for LimitConfig {
    fn default() -> Self {
        Self {
            max_tilt: std::f64::consts::FRAC_PI_2,
            max_position_error: 100.0,
            max_body_rate: 100.0,
            max_controller_state: 1e6,
        }
    }
}

/// Where a run writes its outputs (the CLI's flags override these).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// CSV time series.
    pub csv: Option<String>,
    /// JSON metrics.
    pub metrics: Option<String>,
    /// Learned weights (JSON), for `quadsim learn`.
    pub weights: Option<String>,
}

/// A whole run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, used in tables and file names.
    pub name: String,
    /// One-line description.
    #[serde(default)]
    pub description: String,
    /// Seed of every random draw (the probing signal unless it has its own).
    #[serde(default)]
    pub seed: u64,
    /// The vehicle (Table 1 by default).
    #[serde(default)]
    pub vehicle: Vehicle,
    /// Initial state (all zero by default, as in the paper).
    #[serde(default)]
    pub initial: InitialState,
    /// Desired trajectory.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Compound disturbances.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// The controller.
    #[serde(default)]
    pub controller: AdpConfig,
    /// Integration.
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Horizon and recording.
    pub run: RunConfig,
    /// Divergence limits.
    #[serde(default)]
    pub limits: LimitConfig,
    /// Outputs.
    #[serde(default)]
    pub output: OutputConfig,
    /// Directory that relative paths (weights file) are resolved against; not part of the file.
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

/// A problem with a scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// The TOML did not parse or did not match the schema (the message carries line and column).
    #[error("{origin}: {message}")]
    Parse {
        /// File name or "scenario".
        origin: String,
        /// The parser's message.
        message: String,
    },
    /// A value out of its allowed range.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: String,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// A file could not be read.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// What went wrong.
        message: String,
    },
}

/// Scenarios and weight files compiled into the binary (so `quadsim run` works from any directory and
/// in the browser). Paths are relative to `assets/`.
pub const EMBEDDED_ASSETS: &[(&str, &str)] = &[
    (
        "scenarios/paper-tracking.toml",
        include_str!("../assets/scenarios/paper-tracking.toml"),
    ),
    (
        "scenarios/paper-learning.toml",
        include_str!("../assets/scenarios/paper-learning.toml"),
    ),
    (
        "scenarios/paper-no-observers.toml",
        include_str!("../assets/scenarios/paper-no-observers.toml"),
    ),
    (
        "scenarios/strong-disturbance.toml",
        include_str!("../assets/scenarios/strong-disturbance.toml"),
    ),
    (
        "scenarios/figure-eight.toml",
        include_str!("../assets/scenarios/figure-eight.toml"),
    ),
    (
        "weights/paper-learned.json",
        include_str!("../assets/weights/paper-learned.json"),
    ),
];

/// Name of the scenario a bare `quadsim run` uses.
pub const DEFAULT_SCENARIO: &str = "paper-tracking";

/// Marker for the base directory of embedded scenarios.
const EMBEDDED_DIR: &str = "<embedded>/scenarios";

fn embedded_asset(path: &str) -> Option<&'static str> {
    EMBEDDED_ASSETS
        .iter()
        .find(|(p, _)| *p == path)
        .map(|(_, text)| *text)
}

/// Normalises `a/b/../c` to `a/c` (for looking embedded assets up).
fn normalise(path: &Path) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir => {
                parts.pop();
            }
            std::path::Component::Normal(s) => parts.push(s.to_string_lossy().into_owned()),
            _ => {}
        }
    }
    parts.join("/")
}

struct Check<'a> {
    errors: &'a mut Vec<ScenarioError>,
}

impl Check<'_> {
    fn fail(&mut self, field: &str, value: impl std::fmt::Display, reason: &str) {
        self.errors.push(ScenarioError::Invalid {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        });
    }
    fn finite(&mut self, field: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(field, v, "must be a finite number");
            return false;
        }
        true
    }
    fn range(&mut self, field: &str, v: f64, lo: f64, hi: f64, lo_open: bool) {
        if !self.finite(field, v) {
            return;
        }
        let below = if lo_open { v <= lo } else { v < lo };
        if below || v > hi {
            let l = if lo_open { "(" } else { "[" };
            self.fail(field, v, &format!("allowed range is {l}{lo}, {hi}]"));
        }
    }
    fn positive(&mut self, field: &str, v: f64, hi: f64) {
        self.range(field, v, 0.0, hi, true);
    }
    fn all_finite(&mut self, field: &str, v: &[f64], bound: f64) {
        for (i, x) in v.iter().enumerate() {
            self.range(&format!("{field}[{i}]"), *x, -bound, bound, false);
        }
    }
    fn all_positive(&mut self, field: &str, v: &[f64], hi: f64) {
        for (i, x) in v.iter().enumerate() {
            self.positive(&format!("{field}[{i}]"), *x, hi);
        }
    }
}

impl Scenario {
    /// Parses and validates a scenario from TOML text. `origin` names it in messages.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads a scenario file; relative paths inside it resolve against its directory.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let mut s = Self::from_toml_str(&text, &path.display().to_string())?;
        s.base_dir = Some(path.parent().map(Path::to_path_buf).unwrap_or_default());
        Ok(s)
    }

    /// One of the scenarios compiled into the binary, by name (`paper-tracking`, ...).
    pub fn builtin(name: &str) -> Result<Self, ScenarioError> {
        let key = format!("scenarios/{name}.toml");
        let text = embedded_asset(&key).ok_or_else(|| ScenarioError::Invalid {
            field: "scenario".into(),
            value: name.into(),
            reason: format!(
                "no such built-in scenario; known: {}",
                Self::builtin_names().join(", ")
            ),
        })?;
        let mut s = Self::from_toml_str(text, &format!("built-in {name}"))?;
        s.base_dir = Some(PathBuf::from(EMBEDDED_DIR));
        Ok(s)
    }

    /// Parses a scenario that came without a directory (from a share link, an upload in the
    /// browser): files it names resolve against the built-in assets, as for a built-in scenario.
    pub fn from_shared_toml(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let mut s = Self::from_toml_str(text, origin)?;
        s.base_dir = Some(PathBuf::from(EMBEDDED_DIR));
        Ok(s)
    }

    /// Names of the built-in scenarios.
    pub fn builtin_names() -> Vec<&'static str> {
        EMBEDDED_ASSETS
            .iter()
            .filter_map(|(p, _)| {
                p.strip_prefix("scenarios/")
                    .and_then(|p| p.strip_suffix(".toml"))
            })
            .collect()
    }

    /// A file path or a built-in scenario name.
    pub fn load(path_or_name: &str) -> Result<Self, ScenarioError> {
        let p = Path::new(path_or_name);
        if p.exists() || path_or_name.ends_with(".toml") {
            Self::from_path(p)
        } else {
            Self::builtin(path_or_name)
        }
    }

    /// Serialises the scenario to TOML (round-trips through [`Scenario::from_toml_str`]).
    pub fn to_toml_string(&self) -> Result<String, ScenarioError> {
        toml::to_string(self).map_err(|e| ScenarioError::Parse {
            origin: self.name.clone(),
            message: e.to_string(),
        })
    }

    /// Resolves a path written in the scenario against its directory.
    pub fn resolve_path(&self, path: &str) -> PathBuf {
        let p = Path::new(path);
        match &self.base_dir {
            Some(dir) if p.is_relative() => dir.join(p),
            _ => p.to_path_buf(),
        }
    }

    /// Reads a text file the scenario refers to: from disk, or from the embedded assets for built-in
    /// scenarios (and as a fallback when the file is not on disk).
    pub fn read_referenced(&self, path: &str) -> Result<String, ScenarioError> {
        let resolved = self.resolve_path(path);
        if let Some(rel) = resolved.to_string_lossy().strip_prefix("<embedded>/") {
            let key = normalise(Path::new(rel));
            return embedded_asset(&key)
                .map(str::to_string)
                .ok_or_else(|| ScenarioError::Io {
                    path: path.to_string(),
                    message: "no such embedded asset".into(),
                });
        }
        std::fs::read_to_string(&resolved).map_err(|e| ScenarioError::Io {
            path: resolved.display().to_string(),
            message: e.to_string(),
        })
    }

    /// Loads the weights file named by `controller.weights_file`, if any, checking its length.
    pub fn load_weights(&self) -> Result<Option<CriticWeights>, ScenarioError> {
        let Some(path) = &self.controller.weights_file else {
            return Ok(None);
        };
        let text = self.read_referenced(path)?;
        let w: CriticWeights = serde_json::from_str(&text).map_err(|e| ScenarioError::Parse {
            origin: format!("controller.weights_file ({path})"),
            message: e.to_string(),
        })?;
        let field = "controller.weights_file";
        let mut errors = Vec::new();
        let mut c = Check {
            errors: &mut errors,
        };
        if w.w_c1.len() != crate::telemetry::POSITION_BASIS_LEN {
            c.fail(
                &format!("{field}: w_c1"),
                format!("{} entries", w.w_c1.len()),
                "must have exactly 9 entries",
            );
        }
        if w.w_c2.len() != crate::telemetry::ATTITUDE_BASIS_LEN {
            c.fail(
                &format!("{field}: w_c2"),
                format!("{} entries", w.w_c2.len()),
                "must have exactly 33 entries",
            );
        }
        c.all_finite(&format!("{field}: w_c1"), &w.w_c1, 1e6);
        c.all_finite(&format!("{field}: w_c2"), &w.w_c2, 1e6);
        match errors.into_iter().next() {
            Some(e) => Err(e),
            None => Ok(Some(w)),
        }
    }

    /// Every range check; returns the first violation.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self.validation_errors().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every range violation (for a UI that shows them all beside their fields).
    pub fn validation_errors(&self) -> Vec<ScenarioError> {
        let mut errors = Vec::new();
        let mut c = Check {
            errors: &mut errors,
        };
        let v = &self.vehicle;
        c.positive("vehicle.mass", v.mass, 1e3);
        c.range("vehicle.gravity", v.gravity, 0.0, 100.0, false);
        c.positive("vehicle.arm_length", v.arm_length, 10.0);
        c.positive("vehicle.k_t", v.k_t, 1e4);
        c.positive("vehicle.k_o", v.k_o, 1e3);
        c.all_positive("vehicle.inertia", &v.inertia, 1e3);
        for (i, d) in v.drag.iter().enumerate() {
            c.range(&format!("vehicle.drag[{i}]"), *d, 0.0, 1e3, false);
        }
        if let Some(bw) = v.motor_bandwidth {
            c.positive("vehicle.motor_bandwidth", bw, 1e4);
        }
        let i = &self.initial;
        c.all_finite("initial.position", &i.position, 1e4);
        c.all_finite("initial.velocity", &i.velocity, 1e3);
        c.all_finite("initial.body_rates", &i.body_rates, 1e3);
        for (k, a) in i.attitude.iter().take(2).enumerate() {
            c.range(&format!("initial.attitude[{k}]"), *a, -1.5, 1.5, false);
        }
        c.range("initial.attitude[2]", i.attitude[2], -100.0, 100.0, false);

        match &self.reference {
            ReferenceSpec::Helix {
                radius,
                omega,
                climb_rate,
                z0,
                center,
                ..
            } => {
                c.range("reference.radius", *radius, 0.0, 1e3, false);
                c.range("reference.omega", *omega, -100.0, 100.0, false);
                c.range("reference.climb_rate", *climb_rate, -100.0, 100.0, false);
                c.range("reference.z0", *z0, -1e4, 1e4, false);
                c.all_finite("reference.center", center, 1e4);
            }
            ReferenceSpec::Hover { position, .. } => {
                c.all_finite("reference.position", position, 1e4);
            }
            ReferenceSpec::Circle {
                center,
                radius,
                omega,
                ..
            } => {
                c.all_finite("reference.center", center, 1e4);
                c.range("reference.radius", *radius, 0.0, 1e3, false);
                c.range("reference.omega", *omega, -100.0, 100.0, false);
            }
            ReferenceSpec::Lissajous {
                center,
                amplitude,
                omega,
                phase,
                ..
            } => {
                c.all_finite("reference.center", center, 1e4);
                c.all_finite("reference.amplitude", amplitude, 1e3);
                c.all_finite("reference.omega", omega, 100.0);
                c.all_finite("reference.phase", phase, 1e3);
            }
        }
        let yaw = self.reference.yaw();
        c.range("reference.yaw.value", yaw.value, -100.0, 100.0, false);
        c.range("reference.yaw.rate", yaw.rate, -10.0, 10.0, false);
        match &self.disturbance {
            DisturbanceSpec::None => {}
            DisturbanceSpec::Constant { force, torque } => {
                c.all_finite("disturbance.force", force, 1e3);
                c.all_finite("disturbance.torque", torque, 1e3);
            }
            DisturbanceSpec::Paper {
                force_bias,
                force_amplitude,
                torque_bias,
                torque_amplitude,
                time_scale,
            } => {
                c.all_finite("disturbance.force_bias", force_bias, 1e3);
                c.range(
                    "disturbance.force_amplitude",
                    *force_amplitude,
                    -1e3,
                    1e3,
                    false,
                );
                c.all_finite("disturbance.torque_bias", torque_bias, 1e3);
                c.range(
                    "disturbance.torque_amplitude",
                    *torque_amplitude,
                    -1e3,
                    1e3,
                    false,
                );
                c.range("disturbance.time_scale", *time_scale, 0.0, 100.0, false);
            }
            DisturbanceSpec::Sinusoids {
                force_bias,
                force_terms,
                torque_bias,
                torque_terms,
            } => {
                c.all_finite("disturbance.force_bias", force_bias, 1e3);
                c.all_finite("disturbance.torque_bias", torque_bias, 1e3);
                for (name, terms) in [("force_terms", force_terms), ("torque_terms", torque_terms)]
                {
                    for (k, s) in terms.iter().enumerate() {
                        if s.axis > 2 {
                            c.fail(
                                &format!("disturbance.{name}[{k}].axis"),
                                s.axis,
                                "allowed values are 0, 1, 2",
                            );
                        }
                        c.range(
                            &format!("disturbance.{name}[{k}].amplitude"),
                            s.amplitude,
                            -1e3,
                            1e3,
                            false,
                        );
                        c.range(
                            &format!("disturbance.{name}[{k}].omega"),
                            s.omega,
                            -1e3,
                            1e3,
                            false,
                        );
                        c.range(
                            &format!("disturbance.{name}[{k}].phase"),
                            s.phase,
                            -1e3,
                            1e3,
                            false,
                        );
                    }
                }
            }
        }

        let k = &self.controller;
        c.range(
            "controller.observers.position_gain",
            k.observers.position_gain,
            0.0,
            1e4,
            true,
        );
        c.range(
            "controller.observers.attitude_gain",
            k.observers.attitude_gain,
            0.0,
            1e4,
            true,
        );
        for (name, critic, n) in [
            ("position_critic", &k.position_critic, 9usize),
            ("attitude_critic", &k.attitude_critic, 33),
        ] {
            c.all_positive(&format!("controller.{name}.q"), &critic.q, 1e6);
            c.all_positive(&format!("controller.{name}.r"), &critic.r, 1e6);
            c.range(
                &format!("controller.{name}.alpha_1"),
                critic.alpha_1,
                0.0,
                1e4,
                false,
            );
            c.range(
                &format!("controller.{name}.alpha_2"),
                critic.alpha_2,
                0.0,
                1e4,
                false,
            );
            if let Some(e_ref) = &critic.error_reference {
                c.all_positive(&format!("controller.{name}.error_reference"), e_ref, 1e3);
            }
            match &critic.initial_weights {
                WeightInit::Riccati => {}
                WeightInit::RiccatiTimes(k) => c.range(
                    &format!("controller.{name}.initial_weights.riccati_times"),
                    *k,
                    -1e3,
                    1e3,
                    false,
                ),
                WeightInit::Uniform(w) => c.range(
                    &format!("controller.{name}.initial_weights"),
                    *w,
                    -1e6,
                    1e6,
                    false,
                ),
                WeightInit::Values(v) => {
                    if v.len() != n {
                        c.fail(
                            &format!("controller.{name}.initial_weights"),
                            format!("{} entries", v.len()),
                            &format!("must have exactly {n} entries"),
                        );
                    }
                    c.all_finite(&format!("controller.{name}.initial_weights"), v, 1e6);
                }
            }
        }
        c.range("controller.alpha_3", k.alpha_3, 0.0, 1e4, false);
        c.positive(
            "controller.command_filter.natural_frequency",
            k.command_filter.natural_frequency,
            1e3,
        );
        c.positive(
            "controller.command_filter.damping",
            k.command_filter.damping,
            100.0,
        );
        c.range(
            "controller.command_filter.max_tilt",
            k.command_filter.max_tilt,
            0.0,
            1.5,
            true,
        );
        let p = &k.probing;
        c.range(
            "controller.probing.force_amplitude",
            p.force_amplitude,
            0.0,
            100.0,
            false,
        );
        c.range(
            "controller.probing.torque_amplitude",
            p.torque_amplitude,
            0.0,
            10.0,
            false,
        );
        if p.sinusoids > crate::control::probing::MAX_SINUSOIDS {
            c.fail(
                "controller.probing.sinusoids",
                p.sinusoids,
                "allowed range is [0, 8]",
            );
        }
        c.positive("controller.probing.min_frequency", p.min_frequency, 1e3);
        c.range(
            "controller.probing.max_frequency",
            p.max_frequency,
            p.min_frequency.max(0.0),
            1e3,
            false,
        );
        c.range(
            "controller.probing.decay_time",
            p.decay_time,
            0.0,
            1e6,
            false,
        );
        c.range("controller.probing.duration", p.duration, 0.0, 1e6, false);
        c.range("controller.probing.ramp_time", p.ramp_time, 0.0, 1e6, false);
        c.positive(
            "controller.probing.torque_min_frequency",
            p.torque_min_frequency,
            1e3,
        );
        c.range(
            "controller.probing.torque_max_frequency",
            p.torque_max_frequency,
            p.torque_min_frequency.max(0.0),
            1e3,
            false,
        );

        c.range("integrator.dt", self.integrator.dt, 1e-6, 0.02, false);
        if let Some(rate) = self.integrator.controller_rate {
            c.range(
                "integrator.controller_rate",
                rate,
                1.0,
                1.0 / self.integrator.dt.max(1e-9),
                false,
            );
        }
        c.range("run.duration", self.run.duration, 0.0, 1e5, true);
        if self.run.duration.is_finite()
            && self.integrator.dt.is_finite()
            && self.run.duration < self.integrator.dt
        {
            c.fail(
                "run.duration",
                self.run.duration,
                "must be at least one step (integrator.dt)",
            );
        }
        c.range(
            "run.record_rate",
            self.run.record_rate,
            0.0,
            1.0 / self.integrator.dt.max(1e-9),
            true,
        );
        if let Some(v) = self.run.steady_window_start {
            c.range(
                "run.steady_window_start",
                v,
                0.0,
                self.run.duration.max(0.0),
                false,
            );
        }
        if let Some(v) = self.run.estimation_window_start {
            c.range(
                "run.estimation_window_start",
                v,
                0.0,
                self.run.duration.max(0.0),
                false,
            );
        }
        c.range(
            "limits.max_tilt",
            self.limits.max_tilt,
            0.0,
            std::f64::consts::FRAC_PI_2,
            true,
        );
        c.positive(
            "limits.max_position_error",
            self.limits.max_position_error,
            1e6,
        );
        c.positive("limits.max_body_rate", self.limits.max_body_rate, 1e6);
        c.positive(
            "limits.max_controller_state",
            self.limits.max_controller_state,
            1e12,
        );
        errors
    }

    /// The fields whose change cannot take effect in a running simulation (the user must reset):
    /// the initial state, the critics' initial weights, the weights file, and the sampled-controller
    /// switch. Everything else applies live.
    pub fn fields_needing_reset(&self, other: &Scenario) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.initial != other.initial {
            out.push("initial");
        }
        if self.controller.position_critic.initial_weights
            != other.controller.position_critic.initial_weights
        {
            out.push("controller.position_critic.initial_weights");
        }
        if self.controller.attitude_critic.initial_weights
            != other.controller.attitude_critic.initial_weights
        {
            out.push("controller.attitude_critic.initial_weights");
        }
        if self.controller.weights_file != other.controller.weights_file {
            out.push("controller.weights_file");
        }
        if self.integrator.controller_rate.is_some() != other.integrator.controller_rate.is_some() {
            out.push("integrator.controller_rate");
        }
        out
    }
}
