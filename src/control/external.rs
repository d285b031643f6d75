//! A controller whose command comes from outside the simulation (a controller written in Python,
//! a learning agent): `[controller] kind = "external"`. The caller sets the command between steps
//! with [`crate::sim::Simulation::set_external_command`], as four PWM signals or as thrust and
//! body torques (mixed to PWM by the inverse of eq. 11 of the controller's model, as every built-in
//! controller mixes its wrench). The command is held over the whole step, every RK4 stage seeing
//! the same one (a zero-order hold at the integration rate), so the external controller flies the
//! same plant, disturbances, wind and limits as the built-in ones.
//!
//! It has no state and publishes no estimates. Its telemetry is what needs no controller
//! internals: the position error e_1 against the reference, and the attitude error e_2 against the
//! desired attitude the caller gave with the command, or the level attitude at the reference yaw
//! (and body rates [0, 0, psi_d']) when it gave none. Before the first command it holds the hover
//! PWM of its model, m g / (4 K_t), on every motor.

use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

use super::{
    BuildContext, ControlInput, ControlOutput, Controller, ControllerKind, ControllerState,
};
use crate::error::ScenarioError;
use crate::model::{Vehicle, Wrench};
use crate::settings::{Describe, Visitor};

/// Settings of the external controller: none (the command is the caller's).
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExternalConfig {}

impl Describe for ExternalConfig {
    fn describe(&mut self, _v: &mut dyn Visitor) {}
}

impl ControllerKind for ExternalConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        Ok(Box::new(ExternalController::new(ctx.vehicle)))
    }
}

/// What the external controller sends to the motors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandInput {
    /// The four PWM signals (before the [0, 1] saturation).
    Pwm(Vector4<f64>),
    /// Total thrust T, N, and body torque tau, N·m, mixed by the inverse of eq. 11.
    Wrench(Wrench),
}

/// A command of the external controller, held until the next one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExternalCommand {
    /// What goes to the motors.
    pub input: CommandInput,
    /// Desired Euler angles Theta_d for the telemetry's attitude error, rad (`None`: level at
    /// the reference yaw).
    pub attitude_ref: Option<Vector3<f64>>,
    /// Desired body rates omega_d for the telemetry, rad/s (`None`: [0, 0, psi_d']).
    pub body_rates_ref: Option<Vector3<f64>>,
}

/// Why a command was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    /// The simulation's controller takes no command from outside.
    #[error(
        "only controller kind \"external\" takes a command; this simulation flies \"{0}\" (set controller.kind = \"external\")"
    )]
    NotExternal(String),
    /// A NaN or infinite entry.
    #[error("command {name}[{index}] = {value} is not finite")]
    NotFinite {
        /// Which part of the command.
        name: &'static str,
        /// Entry.
        index: usize,
        /// The value given.
        value: f64,
    },
}

impl ExternalCommand {
    /// The command of four PWM signals, with no desired attitude.
    pub fn pwm(pwm: [f64; 4]) -> Self {
        Self {
            input: CommandInput::Pwm(Vector4::from(pwm)),
            attitude_ref: None,
            body_rates_ref: None,
        }
    }

    /// The command of a thrust (N) and body torque (N·m), with no desired attitude.
    pub fn wrench(thrust: f64, torque: [f64; 3]) -> Self {
        Self {
            input: CommandInput::Wrench(Wrench {
                thrust,
                torque: Vector3::from(torque),
            }),
            attitude_ref: None,
            body_rates_ref: None,
        }
    }

    /// Checks that every entry is finite (a NaN would pass through the saturation unnoticed).
    pub fn check(&self) -> Result<(), CommandError> {
        let check = |name: &'static str, values: &[f64]| {
            values
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite())
                .map_or(Ok(()), |(index, &value)| {
                    Err(CommandError::NotFinite { name, index, value })
                })
        };
        match &self.input {
            CommandInput::Pwm(p) => check("pwm", p.as_slice())?,
            CommandInput::Wrench(w) => {
                check("thrust", &[w.thrust])?;
                check("torque", w.torque.as_slice())?;
            }
        }
        if let Some(a) = &self.attitude_ref {
            check("attitude_ref", a.as_slice())?;
        }
        if let Some(w) = &self.body_rates_ref {
            check("body_rates_ref", w.as_slice())?;
        }
        Ok(())
    }
}

/// The controller that sends the caller's command.
#[derive(Clone, Debug)]
pub struct ExternalController {
    vehicle: Vehicle,
    command: ExternalCommand,
}

impl ExternalController {
    /// The external controller for `vehicle` (its model: the mixer for a wrench command, the
    /// hover PWM before the first command).
    pub fn new(vehicle: &Vehicle) -> Self {
        Self {
            vehicle: vehicle.clone(),
            command: ExternalCommand::pwm([vehicle.hover_pwm(); 4]),
        }
    }
}

impl Controller for ExternalController {
    fn name(&self) -> &str {
        "external"
    }

    fn active_state_len(&self) -> usize {
        0
    }

    fn external_command(&mut self) -> Option<&mut ExternalCommand> {
        Some(&mut self.command)
    }

    fn evaluate(&self, input: &ControlInput<'_>, _xc: &ControllerState, out: &mut ControlOutput) {
        out.pwm_cmd = match &self.command.input {
            CommandInput::Pwm(p) => *p,
            CommandInput::Wrench(w) => self.vehicle.pwm_from_wrench(w),
        };
        out.actuation = input.actuator.apply(&out.pwm_cmd);
        out.state_dot.fill(0.0);
        if !input.telemetry {
            return;
        }
        let (x, r) = (input.state, input.reference);
        let ep = x.position - r.position;
        let ev = x.velocity - r.velocity;
        let att_d = self
            .command
            .attitude_ref
            .unwrap_or_else(|| Vector3::new(0.0, 0.0, r.yaw));
        let rates_d = self
            .command
            .body_rates_ref
            .unwrap_or_else(|| Vector3::new(0.0, 0.0, r.yaw_rate));
        let ea = x.attitude - att_d;
        let ew = x.body_rates - rates_d;
        let t = &mut out.telemetry;
        *t = Default::default();
        t.attitude_ref = att_d;
        t.body_rates_ref = rates_d;
        t.e1 = [ep[0], ep[1], ep[2], ev[0], ev[1], ev[2]];
        t.e2 = [ea[0], ea[1], ea[2], ew[0], ew[1], ew[2]];
    }
}
