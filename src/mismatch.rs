//! Model mismatch: the plant the simulation flies apart from the model the controller is built
//! with. `[vehicle]` is the controller's model (the paper's Table 1 by default); `[mismatch]`
//! gives the true plant's parameters as factors of it. All factors 1 (the default): the controller
//! knows the plant exactly. The paper counts model uncertainty as part of the compound disturbance
//! that its observers estimate, so this is how to test that claim.

use nalgebra::Vector4;
use serde::{Deserialize, Serialize};

use crate::model::Vehicle;
use crate::settings::{Describe, Range, Setting, Visitor};

/// The true plant's parameters as factors of the controller's model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mismatch {
    /// Mass factor (1.3: the plant is 30 % heavier than the controller believes).
    pub mass: f64,
    /// Factor of every inertia entry.
    pub inertia: f64,
    /// Lift coefficient factor K_t.
    pub k_t: f64,
    /// Reaction-torque coefficient factor K_o.
    pub k_o: f64,
    /// Arm length factor.
    pub arm_length: f64,
    /// Factor of every drag entry.
    pub drag: f64,
    /// Each rotor's own lift coefficient factor, on top of `k_t` (rotor 1 to 4).
    pub rotor_k_t: [f64; 4],
    /// Each rotor's own reaction-torque coefficient factor, on top of `k_o`.
    pub rotor_k_o: [f64; 4],
    /// Motor time constant factor: the true 1/B_w over the controller's (a vehicle with a motor
    /// lag only).
    pub motor_time_constant: f64,
}

impl Default for Mismatch {
    fn default() -> Self {
        Self {
            mass: 1.0,
            inertia: 1.0,
            k_t: 1.0,
            k_o: 1.0,
            arm_length: 1.0,
            drag: 1.0,
            rotor_k_t: [1.0; 4],
            rotor_k_o: [1.0; 4],
            motor_time_constant: 1.0,
        }
    }
}

impl Mismatch {
    /// Whether the controller's model is exact (every factor 1).
    pub fn is_exact(&self) -> bool {
        *self == Self::default()
    }

    /// The true plant for the controller's model `model`.
    pub fn plant(&self, model: &Vehicle) -> Vehicle {
        Vehicle {
            mass: model.mass * self.mass,
            inertia: model.inertia.map(|i| i * self.inertia),
            k_t: model.k_t * self.k_t,
            k_o: model.k_o * self.k_o,
            arm_length: model.arm_length * self.arm_length,
            drag: model.drag.map(|d| d * self.drag),
            motor_bandwidth: model.motor_bandwidth.map(|b| b / self.motor_time_constant),
            ..model.clone()
        }
    }

    /// The rotors' own thrust and torque factors (`rotor_k_t`, `rotor_k_o`), `None` when all
    /// are 1: the plant's wrench is then eq. 11's of its K_t and K_o alone.
    pub fn rotor_factors(&self) -> Option<(Vector4<f64>, Vector4<f64>)> {
        (self.rotor_k_t != [1.0; 4] || self.rotor_k_o != [1.0; 4])
            .then(|| (Vector4::from(self.rotor_k_t), Vector4::from(self.rotor_k_o)))
    }
}

impl Describe for Mismatch {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const MASS: Setting = Setting::new(
            "mass",
            "mass factor",
            "true mass / the controller's (1.3: the plant is 30 % heavier)",
        )
        .range(Range::closed(0.1, 10.0));
        const INERTIA: Setting = Setting::new(
            "inertia",
            "inertia factor",
            "true inertia / the controller's",
        )
        .range(Range::closed(0.1, 10.0));
        const K_T: Setting = Setting::new(
            "k_t",
            "K_t factor",
            "true lift coefficient / the controller's",
        )
        .range(Range::closed(0.1, 10.0));
        const K_O: Setting = Setting::new(
            "k_o",
            "K_o factor",
            "true reaction-torque coefficient / the controller's",
        )
        .range(Range::closed(0.1, 10.0));
        const ARM: Setting = Setting::new(
            "arm_length",
            "arm length factor",
            "true arm length / the controller's",
        )
        .range(Range::closed(0.1, 10.0));
        const DRAG: Setting = Setting::new("drag", "drag factor", "true drag / the controller's")
            .range(Range::closed(0.0, 100.0));
        v.number(&MASS, &mut self.mass);
        v.number(&INERTIA, &mut self.inertia);
        v.number(&K_T, &mut self.k_t);
        v.number(&K_O, &mut self.k_o);
        v.number(&ARM, &mut self.arm_length);
        const ROTOR_K_T: Setting = Setting::new(
            "rotor_k_t",
            "rotor K_t factors",
            "each rotor's true lift coefficient / the controller's, on top of k_t (rotors 1 to 4)",
        )
        .range(Range::closed(0.1, 10.0));
        const ROTOR_K_O: Setting = Setting::new(
            "rotor_k_o",
            "rotor K_o factors",
            "each rotor's true reaction-torque coefficient / the controller's, on top of k_o",
        )
        .range(Range::closed(0.1, 10.0));
        const MOTOR_TAU: Setting = Setting::new(
            "motor_time_constant",
            "motor time constant factor",
            "true motor time constant 1/B_w / the controller's (a vehicle with a motor lag only)",
        )
        .range(Range::closed(0.1, 10.0));
        v.number(&DRAG, &mut self.drag);
        v.numbers(&ROTOR_K_T, &mut self.rotor_k_t);
        v.numbers(&ROTOR_K_O, &mut self.rotor_k_o);
        v.number(&MOTOR_TAU, &mut self.motor_time_constant);
    }
}
