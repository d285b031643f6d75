//! Controllers. The paper's robust approximate-optimal controller lives in [`adp`]; the baselines
//! are the PD cascade [`pd`], the SE(3) geometric controller [`se3`], LQR about hover [`lqr`] and a
//! PX4-style PID cascade [`pid`], each of which can use the paper's disturbance observers
//! ([`observer::OptionalObservers`]); every controller implements [`Controller`], so any of them plugs into the
//! same closed loop. The scenario's `[controller]` section is a [`ControllerSpec`]: `kind` picks
//! the controller (registered in the `controllers!` list below), the rest are that kind's settings.

pub mod adp;
pub mod attitude;
pub mod basis;
pub mod command_filter;
pub mod critic;
pub mod external;
pub mod lqr;
pub mod observer;
pub mod pd;
pub mod pid;
pub mod probing;
pub mod riccati;
pub mod se3;

use nalgebra::{SVector, Vector3, Vector4};

use serde::{Deserialize, Deserializer, Serialize};

use crate::math::Real;
use crate::model::{
    AttitudeTrig, MassProperties, RigidBodyState, Vehicle, Wrench, saturate_pwm, wrench_from_pwm,
};
use crate::reference::ReferenceSample;
use crate::scenario::ScenarioError;
use crate::settings::{Describe, Setting, Visitor};
use crate::telemetry::{ATTITUDE_BASIS_LEN, Channels, POSITION_BASIS_LEN};

/// Size of the controller's continuous state (observer auxiliaries, filters, critic weights): what
/// the paper's controller uses (`adp::layout::END`); a controller needing more raises it.
pub const CONTROLLER_STATE_DIM: usize = 52;
/// The controller's continuous state, integrated together with the plant.
pub type ControllerState = SVector<f64, CONTROLLER_STATE_DIM>;

/// How a PWM command becomes the wrench the vehicle feels.
#[derive(Clone, Copy, Debug)]
pub struct Actuator<'a> {
    /// The vehicle (mixer of eq. 11).
    pub vehicle: &'a Vehicle,
    /// With the motor lag of eq. 9 on: the motors' current effective PWM (a plant state).
    pub motor_pwm: Option<Vector4<f64>>,
}

/// The result of sending a PWM command to the motors.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Actuation<T: Real = f64> {
    /// PWM the motors act on (clamped to [0, 1], lagged if the motor model is on).
    pub pwm: Vector4<T>,
    /// Which commands the saturation clipped.
    pub saturated: [T::Mask; 4],
    /// Thrust and torques the rotors produce.
    pub wrench: Wrench<T>,
}

impl Actuator<'_> {
    /// The wrench the plant receives for a PWM command: the command is clamped to [0, 1]
    /// and, without motor lag, acts at once (eq. 10); with lag the motors' state acts (eq. 9).
    pub fn apply(&self, pwm_cmd: &Vector4<f64>) -> Actuation {
        actuate(self.vehicle, self.motor_pwm, pwm_cmd)
    }
}

/// Everything a controller may read at one instant.
#[derive(Clone, Copy, Debug)]
pub struct ControlInput<'a> {
    /// Time, s.
    pub t: f64,
    /// Measured rigid-body state.
    pub state: &'a RigidBodyState,
    /// Sines and cosines of `state.attitude` (computed once per instant, shared with the plant).
    pub trig: &'a AttitudeTrig,
    /// Desired trajectory and its derivatives.
    pub reference: &'a ReferenceSample,
    /// The motors.
    pub actuator: Actuator<'a>,
    /// Whether the telemetry (errors, estimates, weights) is wanted from this evaluation;
    /// intermediate RK4 stages skip what only the telemetry needs.
    pub telemetry: bool,
    /// Whether the HJB residuals and switches are wanted too (they cost a full pass over the
    /// critic bases, which a frozen critic does not otherwise need).
    pub residuals: bool,
}

/// What a controller publishes besides its command (read by the recorder, never by the plant).
/// The estimates and critic fields are read only when [`Controller::channels`] names their group.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlTelemetry {
    /// Estimate of d_p.
    pub d_p_hat: Vector3<f64>,
    /// Estimate of d_a.
    pub d_a_hat: Vector3<f64>,
    /// Desired Euler angles Theta_d.
    pub attitude_ref: Vector3<f64>,
    /// Desired body rates omega_d.
    pub body_rates_ref: Vector3<f64>,
    /// Position error e_1.
    pub e1: [f64; 6],
    /// Attitude error e_2.
    pub e2: [f64; 6],
    /// Position critic weights.
    pub w_c1: [f64; POSITION_BASIS_LEN],
    /// Attitude critic weights.
    pub w_c2: [f64; ATTITUDE_BASIS_LEN],
    /// HJB residuals of both critics.
    pub hjb_residual: [f64; 2],
    /// Stabilising switches of both critics.
    pub pi_flag: [bool; 2],
    /// Whether the probing signal is on.
    pub probing: bool,
}

/// The output of one controller evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// PWM command (before saturation).
    pub pwm_cmd: Vector4<f64>,
    /// What the motors do with it.
    pub actuation: Actuation,
    /// Derivative of the controller state.
    pub state_dot: ControllerState,
    /// Published signals.
    pub telemetry: ControlTelemetry,
}

/// What the motors of `vehicle` do with a PWM command: clamp it to [0, 1] and act on it, or on
/// their lagged `motor_pwm` (eq. 9) when the motor model is on; the rotors' wrench (eq. 11).
#[inline(always)]
pub fn actuate<T: Real>(
    vehicle: &impl MassProperties<T>,
    motor_pwm: Option<Vector4<T>>,
    pwm_cmd: &Vector4<T>,
) -> Actuation<T> {
    let (clamped, saturated) = saturate_pwm(pwm_cmd);
    let pwm = motor_pwm.unwrap_or(clamped);
    Actuation {
        pwm,
        saturated,
        wrench: wrench_from_pwm(vehicle, &pwm),
    }
}

/// A trajectory-tracking controller: the template every controller fulfils. `Send`, so that a
/// simulation moves between threads (a sweep's workers, a Python `Simulation` stepped by any
/// thread with the GIL released).
pub trait Controller: Send {
    /// Short name for tables and legends.
    fn name(&self) -> &str;
    /// The disturbance observers of a controller that carries them as an option (the baselines,
    /// whose state is the observers' alone): its default channels and active state follow from
    /// them.
    fn optional_observers(&self) -> Option<&observer::OptionalObservers> {
        None
    }
    /// The paper's controller, when this is it (a sweep flies frozen ones in lanes).
    fn as_adp(&self) -> Option<&adp::AdpController> {
        None
    }

    /// The controller state at t = 0: zeros by default.
    fn initial_state(&self) -> ControllerState {
        ControllerState::zeros()
    }
    /// Evaluates the controller at one instant: the PWM command, what the motors make of it, the
    /// controller state's derivative and the telemetry.
    fn evaluate(&self, input: &ControlInput<'_>, state: &ControllerState, out: &mut ControlOutput);
    /// Whether the controller state holds values that must stay bounded (checked by the simulation;
    /// a non-finite value is not bounded).
    fn state_is_bounded(&self, state: &ControllerState, limit: f64) -> bool {
        state.as_slice().iter().all(|v| v.abs() < limit)
    }
    /// How many leading entries of the state can change (the rest have zero derivative, so the
    /// integrator skips them): frozen critic weights, say. By default the optional observers'
    /// entries, else the whole state.
    fn active_state_len(&self) -> usize {
        self.optional_observers()
            .map_or(CONTROLLER_STATE_DIM, |o| o.state_end())
    }
    /// Which optional telemetry groups this controller publishes: `observers` (the estimates in
    /// [`ControlTelemetry`] are real), `critics` (weights, HJB residuals, switches), `probing`.
    /// Asked once when the simulation builds the controller; the recorder copies only these
    /// groups, and the views show only them. None by default (commands, errors and references
    /// are published by every controller). The simulation sets `measured` and `wind` itself.
    /// By default the optional observers' estimates when they are on.
    fn channels(&self) -> Channels {
        self.optional_observers()
            .map_or(Channels::NONE, |o| o.channels())
    }
    /// The critic weights `(W_c1, W_c2)` held in the state, for a controller that learns them.
    fn critic_weights(
        &self,
        _state: &ControllerState,
    ) -> Option<([f64; POSITION_BASIS_LEN], [f64; ATTITUDE_BASIS_LEN])> {
        None
    }
    /// The command slot of a controller driven from outside (`kind = "external"`): the caller
    /// writes the command it holds between steps. `None` for every controller with its own law.
    fn external_command(&mut self) -> Option<&mut external::ExternalCommand> {
        None
    }
}

/// What building a controller may use besides its own settings.
#[derive(Clone, Copy, Debug)]
pub struct BuildContext<'a> {
    /// The vehicle the controller believes it flies.
    pub vehicle: &'a Vehicle,
    /// The scenario's seed.
    pub seed: u64,
    /// Learned critic weights (from a weights file) replacing the configured initial weights.
    pub weights: Option<&'a adp::CriticWeights>,
}

/// What every kind of controller's settings provide: their description and how to build the
/// controller from them.
pub trait ControllerKind: Describe {
    /// The controller these settings describe.
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError>;
    /// The disturbance observers' settings (eqs. 70, 83), for a kind that can use them.
    fn observers_mut(&mut self) -> Option<&mut observer::ObserverConfig> {
        None
    }
}

/// Registers the kinds of controller: `"toml name" => Variant(Settings)`.
macro_rules! controllers {
    ($($kind:literal => $variant:ident($ty:ty)),* $(,)?) => {
        /// The scenario's `[controller]`: which controller flies, and its settings. Without a
        /// `kind` key the paper's controller (`"adp"`) is meant.
        #[derive(Clone, Debug, PartialEq, Serialize)]
        #[serde(tag = "kind")]
        // A config, built once per run: its size does not matter.
        #[allow(clippy::large_enum_variant)]
        pub enum ControllerSpec {
            $(
                #[doc = concat!("`kind = \"", $kind, "\"`")]
                #[serde(rename = $kind)]
                $variant($ty),
            )*
        }

        /// The TOML names of every kind of controller.
        pub const CONTROLLER_KINDS: &[&str] = &[$($kind),*];

        impl ControllerSpec {
            /// Short name of the kind.
            pub fn kind_name(&self) -> &'static str {
                match self {
                    $(ControllerSpec::$variant(_) => $kind,)*
                }
            }
            /// The default settings of a kind, by its TOML name.
            pub fn default_of(kind: &str) -> Option<Self> {
                match kind {
                    $($kind => Some(ControllerSpec::$variant(<$ty>::default())),)*
                    _ => None,
                }
            }
            /// The chosen kind's settings.
            pub fn kind(&self) -> &dyn ControllerKind {
                match self {
                    $(ControllerSpec::$variant(c) => c,)*
                }
            }
            fn kind_mut(&mut self) -> &mut dyn ControllerKind {
                match self {
                    $(ControllerSpec::$variant(c) => c,)*
                }
            }
            /// Parses a kind's settings from the rest of the `[controller]` table.
            fn from_table(kind: &str, table: toml::Table) -> Result<Self, String> {
                match kind {
                    $($kind => toml::Value::Table(table)
                        .try_into::<$ty>()
                        .map(ControllerSpec::$variant)
                        .map_err(|e| e.to_string().trim_end().to_string()),)*
                    other => Err(format!(
                        "unknown controller kind \"{other}\"; known kinds: {}",
                        CONTROLLER_KINDS.join(", ")
                    )),
                }
            }
        }
    };
}

controllers! {
    "adp" => Adp(adp::AdpConfig),
    "pd" => Pd(pd::PdConfig),
    "se3" => Se3(se3::Se3Config),
    "lqr" => Lqr(lqr::LqrConfig),
    "pid" => Pid(pid::PidConfig),
    "external" => External(external::ExternalConfig),
}

/// Whether a kind flies on its own: every kind but `external`, whose commands come from outside
/// (Python, a test) between steps. The app's comparison and the built-in sweeps offer these.
pub fn flies_on_its_own(kind: &str) -> bool {
    kind != "external"
}

impl Default for ControllerSpec {
    fn default() -> Self {
        ControllerSpec::Adp(adp::AdpConfig::default())
    }
}

impl<'de> Deserialize<'de> for ControllerSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let kind = match table.remove("kind") {
            None => "adp".to_string(),
            Some(toml::Value::String(s)) => s,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "kind must be one of {}, found {other}",
                    CONTROLLER_KINDS.join(", ")
                )));
            }
        };
        ControllerSpec::from_table(&kind, table)
            .map_err(|e| D::Error::custom(format!("in [controller] (kind = \"{kind}\"): {e}")))
    }
}

impl ControllerSpec {
    /// The paper's controller's settings, if it is the chosen kind.
    pub fn adp(&self) -> Option<&adp::AdpConfig> {
        match self {
            ControllerSpec::Adp(c) => Some(c),
            _ => None,
        }
    }
    /// The paper's controller's settings, mutable, if it is the chosen kind.
    pub fn adp_mut(&mut self) -> Option<&mut adp::AdpConfig> {
        match self {
            ControllerSpec::Adp(c) => Some(c),
            _ => None,
        }
    }
    /// The disturbance observers' settings, if the chosen controller can use observers (every
    /// built-in kind can).
    pub fn observers_mut(&mut self) -> Option<&mut observer::ObserverConfig> {
        self.kind_mut().observers_mut()
    }
    /// Builds the chosen controller.
    pub fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        self.kind().build(ctx)
    }
}

/// The `kind` setting of `[controller]`.
pub const KIND: Setting = Setting::new("kind", "controller", "which controller flies");

impl Describe for ControllerSpec {
    fn describe(&mut self, v: &mut dyn Visitor) {
        if let Some(kind) = v.choice(&KIND, self.kind_name(), CONTROLLER_KINDS)
            && let Some(new) = ControllerSpec::default_of(kind)
        {
            *self = new;
        }
        self.kind_mut().describe(v);
    }
}

impl Default for ControlTelemetry {
    fn default() -> Self {
        Self {
            d_p_hat: Vector3::zeros(),
            d_a_hat: Vector3::zeros(),
            attitude_ref: Vector3::zeros(),
            body_rates_ref: Vector3::zeros(),
            e1: [0.0; 6],
            e2: [0.0; 6],
            w_c1: [0.0; POSITION_BASIS_LEN],
            w_c2: [0.0; ATTITUDE_BASIS_LEN],
            hjb_residual: [0.0; 2],
            pi_flag: [false; 2],
            probing: false,
        }
    }
}

impl Default for ControlOutput {
    fn default() -> Self {
        Self {
            pwm_cmd: Vector4::zeros(),
            actuation: Actuation::default(),
            state_dot: ControllerState::zeros(),
            telemetry: ControlTelemetry::default(),
        }
    }
}
