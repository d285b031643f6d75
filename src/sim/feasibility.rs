//! Whether the vehicle can fly the reference at all, checked before a run: the thrust the path
//! needs against the rotors' total, the tilt it needs against the run's tilt limit, and the body
//! rates it implies against the rate limit. A path beyond them is refused with the time, the
//! quantity and the limit (`quadsim run --allow-infeasible` only warns), so a user who asks for a
//! waypoint path flown too fast hears that before the controller diverges.
//!
//! The thrust is the differential-flatness one (Mellinger and Kumar 2011): to follow `P_d` the
//! rotors must supply `F = m (a_d + g e_z) - f_aero(v_d, w)`, with `f_aero` the plant's drag of
//! the air-relative velocity (the linear drag of eq. 12 and, where set, the quadratic drag, in the
//! scenario's steady wind and gusts). The thrust axis must point along `F`, so the tilt is the
//! angle of `F` from the vertical and the body rates are at least the turning rate of that axis
//! (with the yaw rate about it). The disturbances are not counted: the check is of the path, on
//! the true vehicle (`[mismatch]` applied).

use nalgebra::Vector3;

use crate::model::{drag_acceleration, wind_force_world};
use crate::reference::Reference;
use crate::scenario::Scenario;

/// Most instants the check samples (a long horizon is sampled more coarsely).
const MAX_SAMPLES: usize = 200_000;
/// The sampling interval of a horizon short enough for it, s.
const INTERVAL: f64 = 0.01;

/// The quantity a reference asks too much of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The collective thrust, against the rotors' total at full PWM.
    Thrust,
    /// The tilt of the thrust axis, against `limits.max_tilt`.
    Tilt,
    /// The body rates, against `limits.max_body_rate`.
    BodyRate,
}

/// The first instant at which a reference asks for more than the vehicle or the run's limits
/// allow.
#[derive(Clone, Debug, PartialEq)]
pub struct Infeasible {
    /// What it asks too much of.
    pub quantity: Quantity,
    /// When, s.
    pub t: f64,
    /// What it needs (N, rad or rad/s).
    pub needed: f64,
    /// What is available (N, rad or rad/s).
    pub limit: f64,
    /// The vehicle, as the message names it: its preset (`crazyflie-2.1`), or `vehicle`.
    pub vehicle: String,
}

impl std::fmt::Display for Infeasible {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ratio = self.needed / self.limit;
        match self.quantity {
            Quantity::Thrust => write!(
                f,
                "the reference needs {ratio:.2}x the {}'s maximum thrust at t = {:.2} s \
                 ({:.2} N against 4 k_t = {:.2} N)",
                self.vehicle, self.t, self.needed, self.limit
            ),
            Quantity::Tilt => write!(
                f,
                "the reference needs a tilt of {:.3} rad at t = {:.2} s, beyond limits.max_tilt = \
                 {:.3} rad",
                self.needed, self.t, self.limit
            ),
            Quantity::BodyRate => write!(
                f,
                "the reference needs body rates of {:.1} rad/s at t = {:.2} s, beyond \
                 limits.max_body_rate = {:.1} rad/s",
                self.needed, self.t, self.limit
            ),
        }
    }
}

/// What the reference needs at one instant.
#[derive(Clone, Copy, Debug)]
struct Need {
    /// The thrust vector the rotors must supply, N, world frame.
    force: Vector3<f64>,
    /// The desired yaw rate, rad/s.
    yaw_rate: f64,
}

fn need_at(
    scenario: &Scenario,
    reference: &crate::reference::ReferenceSpec,
    plant: &crate::model::Vehicle,
    t: f64,
) -> Need {
    let r = reference.sample(t);
    let wind = scenario.wind.velocity_at(t);
    // The plant's aerodynamic force at the reference velocity: eq. 12's linear drag of the
    // ground velocity plus the air-relative correction.
    let linear = plant.mass * drag_acceleration(plant, &r.velocity);
    let aero = linear + wind_force_world(plant, &r.velocity, &wind);
    let gravity = Vector3::new(0.0, 0.0, plant.mass * plant.gravity);
    Need {
        force: plant.mass * r.acceleration + gravity - aero,
        yaw_rate: r.yaw_rate,
    }
}

/// Checks the scenario's reference against its vehicle and limits over the horizon; of what it
/// asks too much, the worst instant (the largest ratio of need to limit), if any.
pub fn check_reference(scenario: &Scenario) -> Result<(), Infeasible> {
    let plant = scenario.plant();
    let vehicle = match scenario.vehicle.preset {
        crate::model::VehiclePreset::Paper => "vehicle".to_string(),
        p => p.name().to_string(),
    };
    let horizon = scenario.run.duration;
    let n = ((horizon / INTERVAL).ceil() as usize).clamp(1, MAX_SAMPLES);
    let dt = horizon / n as f64;
    let max_thrust = 4.0 * plant.k_t;
    let max_tilt = scenario.limits.max_tilt;
    let max_rate = scenario.limits.max_body_rate;
    let mut worst: Option<Infeasible> = None;
    let mut note = |quantity, t, needed: f64, limit: f64| {
        let beyond = match quantity {
            Quantity::Tilt => needed >= limit,
            _ => needed > limit,
        };
        let ratio = needed / limit;
        if beyond && worst.as_ref().is_none_or(|w| ratio > w.needed / w.limit) {
            worst = Some(Infeasible {
                quantity,
                t,
                needed,
                limit,
                vehicle: vehicle.clone(),
            });
        }
    };
    let mut previous: Option<Vector3<f64>> = None;
    // A path file that cannot be read is refused when the run starts, with its own message.
    let Ok(reference) = scenario.flown_reference() else {
        return Ok(());
    };
    for k in 0..=n {
        let t = k as f64 * dt;
        let need = need_at(scenario, &reference, &plant, t);
        let thrust = need.force.norm();
        note(Quantity::Thrust, t, thrust, max_thrust);
        let axis = need.force / thrust.max(f64::MIN_POSITIVE);
        note(Quantity::Tilt, t, axis[2].clamp(-1.0, 1.0).acos(), max_tilt);
        if let Some(before) = previous {
            // The thrust axis turns at |d axis / dt| (rad/s, small steps); the yaw turns about it.
            let turning = (axis - before).norm() / dt;
            let rate = (turning * turning + need.yaw_rate * need.yaw_rate).sqrt();
            note(Quantity::BodyRate, t, rate, max_rate);
        }
        previous = Some(axis);
    }
    worst.map_or(Ok(()), Err)
}
