//! Scenario files: one TOML file describes a whole run (vehicle, reference, disturbance, controller,
//! learning, integrator, horizon, seed, outputs). Unknown keys are rejected; every value is
//! range-checked with an error that names the field and the allowed range.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::control::{ControllerSpec, CriticWeights};
use crate::disturbance::DisturbanceSpec;
use crate::input_file::{MAX_SCENARIO_FILE_BYTES, MAX_WEIGHTS_FILE_BYTES, read_text_limited};
use crate::mismatch::Mismatch;
use crate::model::Vehicle;
use crate::reference::ReferenceSpec;
use crate::sensors::SensorConfig;
use crate::settings::{self, Describe, Range, Setting, Visitor};
use crate::wind::WindConfig;

pub use crate::error::ScenarioError;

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
    /// Start on the reference: the position, velocity and yaw above are offsets from the
    /// reference's at t = 0 (roll, pitch and the body rates stay as given).
    pub on_reference: bool,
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
    /// The success threshold: a run succeeds when it reaches its horizon within the limits and
    /// the RMS of its position error norm over the whole run stays below this, m.
    #[serde(default = "default_success_rms")]
    pub success_rms: f64,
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

/// Half a metre: the radius of the paper's helix. A run whose RMS error over the whole run is as
/// large as the radius no longer follows the path's shape, while every controller's nominal
/// flight stays well inside it (docs/benchmark.md).
fn default_success_rms() -> f64 {
    0.5
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            duration: 40.0,
            record_rate: default_record_rate(),
            steady_window_start: None,
            estimation_window_start: None,
            success_rms: default_success_rms(),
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
    /// The vehicle the controller is built for (Table 1 by default); the plant too, unless
    /// `mismatch` says otherwise.
    #[serde(default)]
    pub vehicle: Vehicle,
    /// The true plant's parameters as factors of `vehicle` (all 1: an exact model).
    #[serde(default, skip_serializing_if = "Mismatch::is_exact")]
    pub mismatch: Mismatch,
    /// Wind (none by default).
    #[serde(default, skip_serializing_if = "WindConfig::is_default")]
    pub wind: WindConfig,
    /// Sensor noise of the state the controller measures (none by default).
    #[serde(default, skip_serializing_if = "SensorConfig::is_default")]
    pub sensors: SensorConfig,
    /// Initial state (all zero by default, as in the paper).
    #[serde(default)]
    pub initial: InitialState,
    /// Desired trajectory.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Compound disturbances.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Timed faults and pushes (`[[events]]`, src/events.rs), none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<crate::events::Event>,
    /// The controller: `kind` and its settings.
    #[serde(default)]
    pub controller: ControllerSpec,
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

impl InitialState {
    /// Largest initial |phi| and |theta|, rad.
    const MAX_TILT: f64 = 1.5;
}

impl Describe for InitialState {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const POSITION: Setting = Setting::new("position", "position", "initial position")
            .unit("m")
            .range(Range::symmetric(1e4))
            .reset();
        const VELOCITY: Setting = Setting::new("velocity", "velocity", "initial velocity")
            .unit("m/s")
            .range(Range::symmetric(1e3))
            .reset();
        const ATTITUDE: Setting = Setting::new(
            "attitude",
            "attitude Θ",
            "initial Euler angles [phi, theta, psi]; roll and pitch at most 1.5 in magnitude",
        )
        .unit("rad")
        .range(Range::symmetric(100.0))
        .reset();
        const BODY_RATES: Setting =
            Setting::new("body_rates", "body rates ω", "initial body rates")
                .unit("rad/s")
                .range(Range::symmetric(1e3))
                .reset();
        v.numbers(&POSITION, &mut self.position);
        v.numbers(&VELOCITY, &mut self.velocity);
        v.numbers(&ATTITUDE, &mut self.attitude);
        for k in 0..2 {
            let tilt = Range::symmetric(Self::MAX_TILT);
            v.constraint(&ATTITUDE, Some(k), self.attitude[k], tilt);
        }
        v.numbers(&BODY_RATES, &mut self.body_rates);
        const ON_REFERENCE: Setting = Setting::new(
            "on_reference",
            "start on the reference",
            "start on the reference: the initial position, velocity and yaw are offsets from the reference's at t = 0",
        )
        .reset();
        v.flag(&ON_REFERENCE, &mut self.on_reference);
    }
}

impl Describe for IntegratorConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const DT: Setting = Setting::new("dt", "step dt", "fixed RK4 step of the closed loop")
            .unit("s")
            .range(Range::closed(1e-6, 0.02));
        const CONTROLLER_RATE: Setting = Setting::new(
            "controller_rate",
            "controller rate",
            "sample the controller at this rate with a zero-order hold (at most 1/dt); absent: continuous",
        )
        .unit("Hz")
        .range(Range::closed(1.0, 1e6))
        .reset();
        v.number(&DT, &mut self.dt);
        v.optional_number(&CONTROLLER_RATE, &mut self.controller_rate, 500.0);
        if let Some(rate) = self.controller_rate
            && self.dt > 0.0
        {
            v.constraint(
                &CONTROLLER_RATE,
                None,
                rate,
                Range::closed(1.0, 1.0 / self.dt),
            );
        }
    }
}

impl RunConfig {
    /// The settings of the run, then the bounds that depend on the integration step `dt`.
    fn describe_with_step(&mut self, v: &mut dyn Visitor, dt: f64) {
        self.describe(v);
        if dt.is_finite() && dt > 0.0 {
            v.constraint(
                &Self::RECORD_RATE,
                None,
                self.record_rate,
                Range::positive(1.0 / dt),
            );
            v.constraint(&Self::DURATION, None, self.duration, Range::closed(dt, 1e5));
        }
    }
    const DURATION: Setting =
        Setting::new("duration", "horizon", "simulated time (at least one step)")
            .unit("s")
            .range(Range::positive(1e5));
    const RECORD_RATE: Setting = Setting::new(
        "record_rate",
        "record rate",
        "rate of the recorded samples (at most 1/dt)",
    )
    .unit("Hz")
    .range(Range::positive(1e6));
}

impl Describe for RunConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const STEADY: Setting = Setting::new(
            "steady_window_start",
            "steady window start",
            "start of the steady window of the metrics; absent: half the horizon",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e5));
        const ESTIMATION: Setting = Setting::new(
            "estimation_window_start",
            "estimation window start",
            "start of the window of the estimation metrics; absent: 2 s, or a tenth of a shorter horizon",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e5));
        const SUCCESS: Setting = Setting::new(
            "success_rms",
            "success threshold",
            "a run succeeds when it reaches its horizon within the limits with the RMS of its position error (whole run) below this; default: the helix's radius",
        )
        .unit("m")
        .range(Range::positive(1e6));
        v.number(&Self::DURATION, &mut self.duration);
        v.number(&Self::RECORD_RATE, &mut self.record_rate);
        v.number(&SUCCESS, &mut self.success_rms);
        v.optional_number(&STEADY, &mut self.steady_window_start, 0.5 * self.duration);
        v.optional_number(&ESTIMATION, &mut self.estimation_window_start, 2.0);
        let window = Range::closed(0.0, self.duration.max(0.0));
        if self.duration.is_finite() {
            for (s, start) in [
                (&STEADY, self.steady_window_start),
                (&ESTIMATION, self.estimation_window_start),
            ] {
                if let Some(t) = start {
                    v.constraint(s, None, t, window);
                }
            }
        }
    }
}

impl Describe for LimitConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const MAX_TILT: Setting = Setting::new(
            "max_tilt",
            "max tilt",
            "largest |phi| and |theta| (Assumption 1: below pi/2)",
        )
        .unit("rad")
        .range(Range::positive(std::f64::consts::FRAC_PI_2));
        const MAX_POSITION_ERROR: Setting = Setting::new(
            "max_position_error",
            "max position error",
            "largest position error norm",
        )
        .unit("m")
        .range(Range::positive(1e6));
        const MAX_BODY_RATE: Setting =
            Setting::new("max_body_rate", "max body rate", "largest body rate")
                .unit("rad/s")
                .range(Range::positive(1e6));
        const MAX_CONTROLLER_STATE: Setting = Setting::new(
            "max_controller_state",
            "max controller state",
            "largest magnitude of any controller state (weights, observer auxiliaries)",
        )
        .range(Range::positive(1e12));
        v.number(&MAX_TILT, &mut self.max_tilt);
        v.number(&MAX_POSITION_ERROR, &mut self.max_position_error);
        v.number(&MAX_BODY_RATE, &mut self.max_body_rate);
        v.number(&MAX_CONTROLLER_STATE, &mut self.max_controller_state);
    }
}

impl Describe for OutputConfig {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const CSV: Setting =
            Setting::new("csv", "CSV file", "time series written by `quadsim run`");
        const METRICS: Setting = Setting::new(
            "metrics",
            "metrics file",
            "metrics JSON written by `quadsim run`",
        );
        const WEIGHTS: Setting = Setting::new(
            "weights",
            "weights file",
            "learned weights written by `quadsim learn`",
        );
        v.optional_text(&CSV, &mut self.csv);
        v.optional_text(&METRICS, &mut self.metrics);
        v.optional_text(&WEIGHTS, &mut self.weights);
    }
}

impl Describe for Scenario {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const NAME: Setting = Setting::new("name", "name", "used in tables and file names");
        const DESCRIPTION: Setting = Setting::new("description", "description", "one line");
        const SEED: Setting = Setting::new(
            "seed",
            "seed",
            "seed of every random draw (the probing signal unless it has its own)",
        );
        v.text(&NAME, &mut self.name);
        v.text(&DESCRIPTION, &mut self.description);
        v.integer(&SEED, &mut self.seed);
        v.section("vehicle", "Vehicle", &mut |v| self.vehicle.describe(v));
        v.section("mismatch", "Model mismatch", &mut |v| {
            self.mismatch.describe(v)
        });
        v.section("wind", "Wind", &mut |v| self.wind.describe(v));
        let dt = self.integrator.dt;
        v.section("sensors", "Sensor noise", &mut |v| {
            self.sensors.describe_with_step(v, dt)
        });
        v.section("initial", "Initial state", &mut |v| {
            self.initial.describe(v)
        });
        v.section("reference", "Reference", &mut |v| {
            self.reference.describe(v)
        });
        v.section("disturbance", "Disturbances", &mut |v| {
            self.disturbance.describe(v)
        });
        v.list(&crate::events::EVENTS, &mut self.events);
        // An event must happen within the run.
        for (k, e) in self.events.iter().enumerate() {
            if e.at() > self.run.duration {
                v.invalid(
                    &format!("events[{k}].at"),
                    &crate::settings::number_text(e.at()),
                    &format!(
                        "after the horizon run.duration = {} s: at most the horizon",
                        crate::settings::number_text(self.run.duration)
                    ),
                );
            }
            // A delay is a whole number of steps (the delay lines hold one value a step).
            if let crate::events::Event::Delay {
                actuation, sensing, ..
            } = e
            {
                for (key, d) in [("actuation", actuation), ("sensing", sensing)] {
                    if let Err((below, above)) = crate::events::delay_steps(*d, dt) {
                        v.invalid(
                            &format!("events[{k}].{key}"),
                            &crate::settings::number_text(*d),
                            &format!(
                                "not a whole number of steps of integrator.dt = {} s: the nearest allowed values are {} and {} s",
                                crate::settings::number_text(dt),
                                crate::settings::number_text(below),
                                crate::settings::number_text(above)
                            ),
                        );
                    }
                }
            }
        }
        v.section("controller", "Controller", &mut |v| {
            self.controller.describe(v)
        });
        v.section("integrator", "Integrator", &mut |v| {
            self.integrator.describe(v)
        });
        v.section("run", "Run", &mut |v| self.run.describe_with_step(v, dt));
        v.section("limits", "Limits", &mut |v| self.limits.describe(v));
        v.section("output", "Outputs", &mut |v| self.output.describe(v));
    }
}

/// Whether a JSON syntax error sits on a `NaN` or an `Infinity` (which JSON does not have but
/// other tools write for non-finite numbers), so the message can say why it is refused.
fn non_finite_literal_at(text: &str, e: &serde_json::Error) -> bool {
    let Some(line) = text.lines().nth(e.line().saturating_sub(1)) else {
        return false;
    };
    // serde_json's column is 1-based and may point at the literal's first or a later character.
    let in_word = |c: char| c.is_ascii_alphanumeric() || c == '+' || c == '-' || c == '.';
    let Some(before) = line.get(..e.column().saturating_sub(1).min(line.len())) else {
        return false;
    };
    let from = before
        .char_indices()
        .rev()
        .find(|(_, c)| !in_word(*c))
        .map_or(0, |(i, c)| i + c.len_utf8());
    let word = line
        .get(from..)
        .unwrap_or_default()
        .trim_start_matches(['+', '-'])
        .to_ascii_lowercase();
    word.starts_with("nan") || word.starts_with("inf")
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
        "scenarios/attitude-learning.toml",
        include_str!("../assets/scenarios/attitude-learning.toml"),
    ),
    (
        "scenarios/payload-mismatch.toml",
        include_str!("../assets/scenarios/payload-mismatch.toml"),
    ),
    (
        "scenarios/windy-helix.toml",
        include_str!("../assets/scenarios/windy-helix.toml"),
    ),
    (
        "scenarios/gusty-helix.toml",
        include_str!("../assets/scenarios/gusty-helix.toml"),
    ),
    (
        "scenarios/pd-baseline.toml",
        include_str!("../assets/scenarios/pd-baseline.toml"),
    ),
    (
        "scenarios/noisy-sensors.toml",
        include_str!("../assets/scenarios/noisy-sensors.toml"),
    ),
    (
        "scenarios/crazyflie-waypoints.toml",
        include_str!("../assets/scenarios/crazyflie-waypoints.toml"),
    ),
    (
        "scenarios/hummingbird-waypoints.toml",
        include_str!("../assets/scenarios/hummingbird-waypoints.toml"),
    ),
    (
        "scenarios/px4-sih-waypoints.toml",
        include_str!("../assets/scenarios/px4-sih-waypoints.toml"),
    ),
    (
        "scenarios/crazyflie-learning.toml",
        include_str!("../assets/scenarios/crazyflie-learning.toml"),
    ),
    (
        "scenarios/hummingbird-learning.toml",
        include_str!("../assets/scenarios/hummingbird-learning.toml"),
    ),
    (
        "scenarios/px4-sih-learning.toml",
        include_str!("../assets/scenarios/px4-sih-learning.toml"),
    ),
    (
        "paths/figure-eight.csv",
        include_str!("../assets/paths/figure-eight.csv"),
    ),
    (
        "weights/paper-learned.json",
        include_str!("../assets/weights/paper-learned.json"),
    ),
    (
        "weights/crazyflie-2.1-learned.json",
        include_str!("../assets/weights/crazyflie-2.1-learned.json"),
    ),
    (
        "weights/hummingbird-learned.json",
        include_str!("../assets/weights/hummingbird-learned.json"),
    ),
    (
        "weights/px4-sih-quadx-learned.json",
        include_str!("../assets/weights/px4-sih-quadx-learned.json"),
    ),
];

/// Name of the scenario a bare `quadsim run` uses.
pub const DEFAULT_SCENARIO: &str = "paper-tracking";

/// Prefix of a file name that refers to a file compiled into the binary (`builtin:paper-learned`
/// is `assets/weights/paper-learned.json`), so a scenario that names it runs from any directory.
pub const BUILTIN_PREFIX: &str = "builtin:";

/// Names of the built-in weight files.
pub fn builtin_weight_names() -> Vec<&'static str> {
    EMBEDDED_ASSETS
        .iter()
        .filter_map(|(p, _)| {
            p.strip_prefix("weights/")
                .and_then(|p| p.strip_suffix(".json"))
        })
        .collect()
}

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

/// The controller of a label as `quadsim compare --controllers`, sweeps (`controller = { list =
/// [...] }`) and benchmarks name one: a kind (`se3`), or a kind with its disturbance observers
/// switched on (`se3+do`) or off (`adp-do`).
pub fn parse_controller_label(label: &str) -> Result<(&str, Option<bool>), ScenarioError> {
    use crate::control::{CONTROLLER_KINDS, ControllerSpec};
    let label = label.trim();
    let (kind, observers) = if let Some(k) = label.strip_suffix("+do") {
        (k, Some(true))
    } else if let Some(k) = label.strip_suffix("-do") {
        (k, Some(false))
    } else {
        (label, None)
    };
    let Some(mut spec) = ControllerSpec::default_of(kind) else {
        return Err(ScenarioError::Invalid {
            field: "controller".into(),
            value: format!("\"{label}\""),
            reason: format!(
                "unknown controller kind \"{kind}\"; known kinds: {} (KIND+do / KIND-do: observers on / off)",
                CONTROLLER_KINDS.join(", ")
            ),
        });
    };
    if observers.is_some() && spec.observers_mut().is_none() {
        return Err(ScenarioError::Invalid {
            field: "controller".into(),
            value: format!("\"{label}\""),
            reason: format!("controller kind \"{kind}\" has no disturbance observers to switch"),
        });
    }
    Ok((kind, observers))
}

impl Scenario {
    /// This scenario flown by the controller of `label` ([`parse_controller_label`]): a kind that
    /// is the scenario's own keeps its settings; `adp` elsewhere flies as in `paper-tracking`
    /// (the learned weights, frozen); the others fly with their defaults; `+do` / `-do` switch
    /// the observers.
    pub fn with_controller(&self, label: &str) -> Result<Scenario, ScenarioError> {
        use crate::control::ControllerSpec;
        let (kind, observers) = parse_controller_label(label)?;
        let mut s = self.clone();
        if s.controller.kind_name() != kind {
            s.controller = if kind == "adp" {
                Scenario::builtin("paper-tracking")?.controller
            } else {
                ControllerSpec::default_of(kind).ok_or_else(|| ScenarioError::Invalid {
                    field: "controller".into(),
                    value: kind.into(),
                    reason: "unknown controller kind".into(),
                })?
            };
        }
        if let (Some(on), Some(o)) = (observers, s.controller.observers_mut()) {
            o.enabled = on;
        }
        Ok(s)
    }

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
        let text = read_text_limited(path, MAX_SCENARIO_FILE_BYTES, "scenario file")?;
        if text.trim().is_empty() {
            return Err(ScenarioError::Io {
                path: path.display().to_string(),
                message:
                    "the file is empty (a scenario needs at least `name` and `[run] duration`)"
                        .into(),
            });
        }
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
        if let Some(name) = path.strip_prefix(BUILTIN_PREFIX) {
            return embedded_asset(&format!("weights/{name}.json"))
                .map(str::to_string)
                .ok_or_else(|| ScenarioError::Io {
                    path: path.to_string(),
                    message: format!(
                        "no such built-in weights; known: {}",
                        builtin_weight_names()
                            .iter()
                            .map(|n| format!("{BUILTIN_PREFIX}{n}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
        }
        self.read_referenced_limited(path, MAX_WEIGHTS_FILE_BYTES, "weights file")
    }

    /// A text file the scenario refers to by `path` (relative to its folder, or an embedded
    /// asset), at most `limit` bytes; `what` names it in messages.
    pub fn read_referenced_limited(
        &self,
        path: &str,
        limit: u64,
        what: &'static str,
    ) -> Result<String, ScenarioError> {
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
        Ok(read_text_limited(&resolved, limit, what)?)
    }

    /// Loads the weights file the controller names (`weights_file`, a kind with critics), if any,
    /// checking it.
    pub fn load_weights(&self) -> Result<Option<CriticWeights>, ScenarioError> {
        let Some(path) = self.controller.weights_file() else {
            return Ok(None);
        };
        let text = self.read_referenced(path)?;
        self.weights_from_json(&text, path).map(Some)
    }

    /// The reference a run of this scenario flies: its seed given to a kind that draws from it
    /// (motion primitives), a path solved once (waypoints), a path file read and fitted
    /// (`kind = "file"`, relative to the scenario's folder), with a clear error naming
    /// `reference.path` when it cannot be.
    pub fn flown_reference(&self) -> Result<ReferenceSpec, ScenarioError> {
        let mut r = self.reference.seeded(self.seed);
        if let ReferenceSpec::File(f) = &mut r
            && f.splines.is_none()
        {
            let field = self
                .path_of(&crate::reference::KIND)
                .map_or("reference.path".to_string(), |k| {
                    k.replace(".kind", ".path")
                });
            let text = match f.path.strip_prefix(BUILTIN_PREFIX) {
                Some(name) => embedded_asset(&format!("paths/{name}.csv"))
                    .map(str::to_string)
                    .ok_or_else(|| ScenarioError::Invalid {
                        field: field.clone(),
                        value: format!("\"{}\"", f.path),
                        reason: format!(
                            "no such built-in path; known: {}",
                            EMBEDDED_ASSETS
                                .iter()
                                .filter_map(|(p, _)| p
                                    .strip_prefix("paths/")
                                    .and_then(|p| p.strip_suffix(".csv")))
                                .map(|n| format!("{BUILTIN_PREFIX}{n}"))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    })?,
                None => self
                    .read_referenced_limited(&f.path, MAX_WEIGHTS_FILE_BYTES, "path file")
                    .map_err(|e| ScenarioError::Invalid {
                        field: field.clone(),
                        value: format!("\"{}\"", f.path),
                        reason: format!("cannot be read: {e}"),
                    })?,
            };
            let splines = crate::reference::file::Splines::from_csv(&text).map_err(|e| {
                ScenarioError::Invalid {
                    field: field.clone(),
                    value: format!("\"{}\"", f.path),
                    reason: if e.line > 0 {
                        format!("line {}: {}", e.line, e.reason)
                    } else {
                        e.reason
                    },
                }
            })?;
            f.splines = Some(std::sync::Arc::new(splines));
        }
        Ok(r)
    }

    /// Parses and checks the text of a weights file (`path` names it in messages): both critics'
    /// weights, of the right lengths, finite and within +-1e6.
    pub fn weights_from_json(
        &self,
        text: &str,
        path: &str,
    ) -> Result<CriticWeights, ScenarioError> {
        let field = self
            .controller
            .kind()
            .weights_file_setting()
            .and_then(|s| self.path_of(s))
            .unwrap_or_else(|| "weights file".into());
        let field = field.as_str();
        let w: CriticWeights = serde_json::from_str(text).map_err(|e| {
            let mut message = e.to_string();
            if e.to_string().contains("out of range") || non_finite_literal_at(text, &e) {
                message.push_str(
                    " (every weight must be a finite number within [-1e6, 1e6]; JSON has no NaN or infinity)",
                );
            }
            ScenarioError::Parse {
                origin: format!("{field} ({path})"),
                message,
            }
        })?;
        let invalid = |what: &str, value: String, reason: String| ScenarioError::Invalid {
            field: format!("{field} ({path}): {what}"),
            value,
            reason,
        };
        for (what, weights, n) in [
            ("w_c1", &w.w_c1, crate::telemetry::POSITION_BASIS_LEN),
            ("w_c2", &w.w_c2, crate::telemetry::ATTITUDE_BASIS_LEN),
        ] {
            if weights.len() != n {
                return Err(invalid(
                    what,
                    format!("{} entries", weights.len()),
                    format!("must have exactly {n} entries"),
                ));
            }
            let range = Range::symmetric(1e6);
            if let Some((i, x)) = weights
                .iter()
                .enumerate()
                .find(|(_, x)| !range.contains(**x))
            {
                let reason = if x.is_finite() {
                    range.reason()
                } else {
                    "must be a finite number".into()
                };
                return Err(invalid(
                    &format!("{what}[{i}]"),
                    settings::number_text(*x),
                    reason,
                ));
            }
        }
        Ok(w)
    }

    /// Every range check; returns the first violation.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        match self.validation_errors().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every range violation (for a UI that shows them all beside their fields): each described
    /// setting against its range, then the checks that relate two settings.
    pub fn validation_errors(&self) -> Vec<ScenarioError> {
        settings::validation_errors(&mut self.clone(), &[])
    }

    /// The settings whose change cannot take effect in a running simulation (the user must reset):
    /// those described as reset-only whose values differ between `self` and `other`.
    pub fn fields_needing_reset(&self, other: &Scenario) -> Vec<String> {
        settings::reset_fields_changed(&mut self.clone(), &mut other.clone())
    }

    /// The vehicle the simulation flies: `vehicle` with the model mismatch applied.
    pub fn plant(&self) -> Vehicle {
        self.mismatch.plant(&self.vehicle)
    }

    /// A scenario with every setting at its default (the paper's helix, disturbances and
    /// controller), as a file that names only `name` and `[run] duration` would give.
    pub fn with_defaults(name: &str) -> Self {
        Scenario {
            name: name.to_string(),
            description: String::new(),
            seed: 0,
            vehicle: Vehicle::default(),
            mismatch: Mismatch::default(),
            wind: WindConfig::default(),
            sensors: SensorConfig::default(),
            initial: InitialState::default(),
            reference: ReferenceSpec::default(),
            disturbance: DisturbanceSpec::default(),
            events: Vec::new(),
            controller: ControllerSpec::default(),
            integrator: IntegratorConfig::default(),
            run: RunConfig::default(),
            limits: LimitConfig::default(),
            output: OutputConfig::default(),
            base_dir: None,
        }
    }

    /// The README's scenario-format table: every setting with its default, then the settings of
    /// each other kind of reference, disturbance and controller.
    pub fn settings_table() -> String {
        use crate::control::CONTROLLER_KINDS;
        use crate::disturbance::DISTURBANCE_KINDS;
        use crate::reference::REFERENCE_KINDS;
        let base = Self::with_defaults("");
        let all = settings::documented_entries(&mut base.clone());
        let mut blocks = vec![(
            "every scenario (defaults; `name` and `[run] duration` are required)".to_string(),
            all,
        )];
        // The settings of the section that holds `kind` (its path without the last key).
        let section = |s: &mut Scenario, kind: &Setting| {
            let path = s.path_of(kind).unwrap_or_default();
            let prefix = path.strip_suffix(kind.key).unwrap_or(&path).to_string();
            settings::documented_entries(s)
                .into_iter()
                .filter(|e| e.path.starts_with(&prefix))
                .collect::<Vec<_>>()
        };
        for kind in REFERENCE_KINDS
            .iter()
            .filter(|k| **k != base.reference.kind_name())
        {
            let mut s = base.clone();
            s.reference = ReferenceSpec::default_of(kind).unwrap_or_default();
            blocks.push((
                format!("[reference] kind = \"{kind}\""),
                section(&mut s, &crate::reference::KIND),
            ));
        }
        for kind in DISTURBANCE_KINDS
            .iter()
            .filter(|k| **k != base.disturbance.kind_name())
        {
            let mut s = base.clone();
            s.disturbance = DisturbanceSpec::default_of(kind).unwrap_or_default();
            blocks.push((
                format!("[disturbance] kind = \"{kind}\""),
                section(&mut s, &crate::disturbance::KIND),
            ));
        }
        for kind in CONTROLLER_KINDS
            .iter()
            .filter(|k| **k != base.controller.kind_name())
        {
            let mut s = base.clone();
            s.controller = ControllerSpec::default_of(kind).unwrap_or_default();
            blocks.push((
                format!("[controller] kind = \"{kind}\""),
                section(&mut s, &crate::control::KIND),
            ));
        }
        // Each other kind of event, as an item of the list (`events[i]`).
        let default_event = crate::events::Event::default();
        for kind in crate::events::KINDS
            .iter()
            .filter(|k| **k != default_event.kind())
        {
            let mut s = base.clone();
            s.events = vec![crate::events::Event::of_kind(kind, 0.0)];
            let entries = settings::entries(&mut s)
                .into_iter()
                .filter_map(|mut e| {
                    let rest = e.path.strip_prefix("events[0].")?.to_string();
                    e.path = format!("events[i].{rest}");
                    Some(e)
                })
                .collect();
            blocks.push((format!("[[events]] kind = \"{kind}\""), entries));
        }
        settings::markdown_table(&blocks)
    }

    /// The full path of a described setting that is in effect in this scenario.
    pub fn path_of(&self, setting: &Setting) -> Option<String> {
        settings::entries(&mut self.clone())
            .into_iter()
            .find(|e| e.setting.key == setting.key && e.setting.help == setting.help)
            .map(|e| e.path)
    }

    /// Reads one setting by its path (`vehicle.mass`, `vehicle.inertia[2]`).
    pub fn get(&self, path: &str) -> Result<settings::Value, ScenarioError> {
        settings::get(&mut self.clone(), path)
    }

    /// Writes one setting by its path and validates the result; on an error the scenario is left
    /// as it was.
    pub fn set(&mut self, path: &str, value: settings::Value) -> Result<(), ScenarioError> {
        let mut changed = self.clone();
        settings::set(&mut changed, path, value)?;
        changed.validate()?;
        *self = changed;
        Ok(())
    }
}
