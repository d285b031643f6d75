//! Timed faults and pushes, the scenario's `[[events]]`: changes to the plant that the controller
//! is not told about.
//!
//! - `kind = "rotor"`: from `at` on, rotor `rotor`'s thrust and drag torque are `efficiency`
//!   times what its command gives (0: the rotor has failed). A later event of the same rotor
//!   replaces the earlier one.
//! - `kind = "push"`: from `at`, for `duration`, a force (world frame, N) and a torque (body
//!   frame, N·m) on top of the compound disturbance (the recorded `d_p`, `d_a` include them, as
//!   they include the wind's force).
//! - `kind = "payload"`: from `at` on, the vehicle carries a point mass `mass` at `offset` (body
//!   frame, from its own centre of mass): the plant's mass, centre of mass and inertia change
//!   (parallel-axis theorem) and the rotor arms are measured from the new centre
//!   ([`crate::model::LoadedBody`]). A later payload event replaces it; `mass = 0` drops it. The
//!   plant's state is the combined centre of mass while a payload is on: when one is attached or
//!   dropped the state moves to the new centre with the same motion of the body, so the vehicle
//!   does not jump.
//! - `kind = "delay"`: from `at` on, the command reaches the rotors `actuation` seconds after the
//!   controller gives it, and the controller sees the state of `sensing` seconds ago. Both are
//!   whole numbers of steps (anything else is refused with the nearest allowed values). With a
//!   delay the controller is sampled once a step (zero-order hold, its states advanced by Euler)
//!   and two delay lines hold the commands and the states since t = 0 (before t = 0: the first
//!   ones), so a delay that starts mid-run applies the command given `actuation` seconds before.
//!
//! An event acts from the first integration step that starts at or after `at` and is held over
//! each step (the four RK4 stages see the same value), so a push whose start and duration are
//! multiples of the step delivers exactly the impulse `force × duration`. The controller's
//! actuation (what its observers take as the applied wrench) stays the unfaulted one: a weakened
//! rotor shows up to it only through the motion, as a disturbance.

use nalgebra::{Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::model::Payload;
use crate::settings::{Describe, Range, Setting, Visitor};

/// One timed event.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Event {
    /// A rotor's efficiency from `at` on.
    Rotor {
        /// When it begins, s.
        at: f64,
        /// Which rotor, 1 to 4 (the frame's numbering, docs/vehicles.md).
        rotor: u64,
        /// Its thrust and drag torque as a fraction of the command's (0: failed, 1: healthy).
        efficiency: f64,
    },
    /// A force and a torque for `duration` from `at`.
    Push {
        /// When it begins, s.
        at: f64,
        /// How long it lasts, s.
        duration: f64,
        /// The force, world frame, N.
        #[serde(default)]
        force: [f64; 3],
        /// The torque, body frame, N·m.
        #[serde(default)]
        torque: [f64; 3],
    },
    /// A payload from `at` on (mass 0: none).
    Payload {
        /// When it is attached (or dropped, with mass 0), s.
        at: f64,
        /// Its mass, kg.
        mass: f64,
        /// Where it sits, body frame, from the vehicle's centre of mass, m.
        #[serde(default)]
        offset: [f64; 3],
    },
    /// Actuation and sensing delays from `at` on.
    Delay {
        /// When they begin, s.
        at: f64,
        /// How late the command reaches the rotors, s (a whole number of steps).
        #[serde(default)]
        actuation: f64,
        /// How old the state the controller sees is, s (a whole number of steps).
        #[serde(default)]
        sensing: f64,
    },
}

impl Default for Event {
    /// A healthy rotor 1 from t = 0 (an event that changes nothing until edited).
    fn default() -> Self {
        Event::Rotor {
            at: 0.0,
            rotor: 1,
            efficiency: 1.0,
        }
    }
}

/// The kinds' names, as `kind` writes them.
pub const KINDS: [&str; 4] = ["rotor", "push", "payload", "delay"];

impl Event {
    /// When it begins, s.
    pub fn at(&self) -> f64 {
        match self {
            Event::Rotor { at, .. }
            | Event::Push { at, .. }
            | Event::Payload { at, .. }
            | Event::Delay { at, .. } => *at,
        }
    }

    /// Its kind's name.
    pub fn kind(&self) -> &'static str {
        match self {
            Event::Rotor { .. } => "rotor",
            Event::Push { .. } => "push",
            Event::Payload { .. } => "payload",
            Event::Delay { .. } => "delay",
        }
    }

    /// An event of kind `kind` at `at`, with that kind's defaults.
    pub fn of_kind(kind: &str, at: f64) -> Self {
        match kind {
            "push" => Event::Push {
                at,
                duration: 0.1,
                force: [0.0; 3],
                torque: [0.0; 3],
            },
            "payload" => Event::Payload {
                at,
                mass: 0.0,
                offset: [0.0; 3],
            },
            "delay" => Event::Delay {
                at,
                actuation: 0.0,
                sensing: 0.0,
            },
            _ => Event::Rotor {
                at,
                rotor: 1,
                efficiency: 1.0,
            },
        }
    }
}

/// The settings of the scenario's `[[events]]` list.
pub const EVENTS: Setting = Setting::new(
    "events",
    "event",
    "timed faults and pushes the controller is not told about: a rotor's efficiency, a force and torque pulse, a payload, delays",
);

impl Describe for Event {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const KIND: Setting = Setting::new(
            "kind",
            "kind",
            "rotor: a rotor's efficiency from `at` on; push: a force and torque for `duration`; payload: a point mass from `at` on (0: dropped); delay: actuation and sensing delays from `at` on",
        );
        const AT: Setting = Setting::new(
            "at",
            "at",
            "when the event begins (it acts from the first step starting at or after it)",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e6));
        const ROTOR: Setting = Setting::new(
            "rotor",
            "rotor",
            "which rotor, 1 to 4, in the frame's numbering (docs/vehicles.md)",
        )
        .range(Range::closed(1.0, 4.0));
        const EFFICIENCY: Setting = Setting::new(
            "efficiency",
            "efficiency",
            "the rotor's thrust and drag torque as a fraction of what its command gives (0: failed)",
        )
        .range(Range::closed(0.0, 1.0));
        const DURATION: Setting = Setting::new("duration", "duration", "how long the push lasts")
            .unit("s")
            .range(Range::positive(1e6));
        const FORCE: Setting = Setting::new("force", "force", "the push's force, world frame")
            .unit("N")
            .range(Range::symmetric(1e4));
        const TORQUE: Setting = Setting::new("torque", "torque", "the push's torque, body frame")
            .unit("N·m")
            .range(Range::symmetric(1e3));
        const MASS: Setting = Setting::new(
            "mass",
            "mass",
            "the payload's mass (0: no payload, so a later event drops an earlier one)",
        )
        .unit("kg")
        .range(Range::closed(0.0, 1e3));
        const OFFSET: Setting = Setting::new(
            "offset",
            "offset",
            "where the payload sits, body frame, from the vehicle's centre of mass",
        )
        .unit("m")
        .range(Range::symmetric(10.0));
        const ACTUATION: Setting = Setting::new(
            "actuation",
            "actuation delay",
            "how late the command reaches the rotors (a whole number of integrator.dt)",
        )
        .unit("s")
        .range(Range::closed(0.0, 10.0));
        const SENSING: Setting = Setting::new(
            "sensing",
            "sensing delay",
            "how old the state the controller sees is (a whole number of integrator.dt)",
        )
        .unit("s")
        .range(Range::closed(0.0, 10.0));
        if let Some(kind) = v.choice(&KIND, self.kind(), &KINDS) {
            *self = Event::of_kind(kind, self.at());
        }
        match self {
            Event::Rotor {
                at,
                rotor,
                efficiency,
            } => {
                v.number(&AT, at);
                v.integer(&ROTOR, rotor);
                v.number(&EFFICIENCY, efficiency);
            }
            Event::Push {
                at,
                duration,
                force,
                torque,
            } => {
                v.number(&AT, at);
                v.number(&DURATION, duration);
                v.numbers(&FORCE, force);
                v.numbers(&TORQUE, torque);
            }
            Event::Payload { at, mass, offset } => {
                v.number(&AT, at);
                v.number(&MASS, mass);
                v.numbers(&OFFSET, offset);
            }
            Event::Delay {
                at,
                actuation,
                sensing,
            } => {
                v.number(&AT, at);
                v.number(&ACTUATION, actuation);
                v.number(&SENSING, sensing);
            }
        }
    }
}

/// The number of steps of `dt` in the delay `d`, when it is a whole number of them (to a
/// millionth of a step); otherwise the two nearest allowed delays.
pub fn delay_steps(d: f64, dt: f64) -> Result<usize, (f64, f64)> {
    let n = d / dt;
    let k = n.round();
    if (n - k).abs() <= 1e-6 {
        Ok(k.max(0.0) as usize)
    } else {
        // Rounded to a nanosecond, so that 13 × 0.001 reads 0.013.
        let ns = |x: f64| (x * 1e9).round() / 1e9;
        Err((ns(n.floor() * dt), ns(n.ceil() * dt)))
    }
}

/// What the events do during one integration step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventState {
    /// Each rotor's efficiency, when any differs from 1.
    pub efficiency: Option<Vector4<f64>>,
    /// The pushes' force, world frame, N.
    pub force: Vector3<f64>,
    /// The pushes' torque, body frame, N·m.
    pub torque: Vector3<f64>,
    /// The payload carried, if any.
    pub payload: Option<Payload>,
    /// The actuation and sensing delays, in steps.
    pub delay_steps: (usize, usize),
}

/// A scenario's events, ready to be looked up by the start of a step.
#[derive(Clone, Debug, PartialEq)]
pub struct EventSchedule {
    /// The rotor events (start, rotor index, efficiency), sorted by start (a stable sort: of two
    /// at one time, the later in the list wins).
    rotors: Vec<(f64, usize, f64)>,
    /// The pushes: start, end, force, torque.
    pushes: Vec<(f64, f64, Vector3<f64>, Vector3<f64>)>,
    /// The payload events (start, payload), sorted by start.
    payloads: Vec<(f64, Payload)>,
    /// The delay events (start, actuation steps, sensing steps), sorted by start.
    delays: Vec<(f64, usize, usize)>,
    /// A billionth of the step: a step that starts this close to an event's time is its first
    /// (`1000 × 0.001` may round to just below 1.0).
    tolerance: f64,
}

impl EventSchedule {
    /// The schedule of `events` on steps of `dt`; `None` when there are none.
    pub fn new(events: &[Event], dt: f64) -> Option<Self> {
        if events.is_empty() {
            return None;
        }
        let mut rotors = Vec::new();
        let mut pushes = Vec::new();
        let mut payloads = Vec::new();
        let mut delays = Vec::new();
        // A delay that is not a whole number of steps is refused by the scenario's validation;
        // here it rounds.
        let steps = |d: f64| delay_steps(d, dt).unwrap_or((d / dt).round().max(0.0) as usize);
        for e in events {
            match *e {
                Event::Rotor {
                    at,
                    rotor,
                    efficiency,
                } => rotors.push((at, (rotor.clamp(1, 4) - 1) as usize, efficiency)),
                Event::Push {
                    at,
                    duration,
                    force,
                    torque,
                } => pushes.push((
                    at,
                    at + duration,
                    Vector3::from(force),
                    Vector3::from(torque),
                )),
                Event::Payload { at, mass, offset } => payloads.push((
                    at,
                    Payload {
                        mass,
                        offset: Vector3::from(offset),
                    },
                )),
                Event::Delay {
                    at,
                    actuation,
                    sensing,
                } => delays.push((at, steps(actuation), steps(sensing))),
            }
        }
        rotors.sort_by(|a, b| a.0.total_cmp(&b.0));
        payloads.sort_by(|a, b| a.0.total_cmp(&b.0));
        delays.sort_by(|a, b| a.0.total_cmp(&b.0));
        Some(Self {
            rotors,
            pushes,
            payloads,
            delays,
            tolerance: 1e-9 * dt,
        })
    }

    /// What the events do during the step that starts at `t`.
    pub fn state_at(&self, t: f64) -> EventState {
        let t = t + self.tolerance;
        let mut efficiency = Vector4::repeat(1.0);
        for &(at, rotor, e) in &self.rotors {
            if at > t {
                break;
            }
            efficiency[rotor] = e;
        }
        let mut state = EventState {
            efficiency: (efficiency != Vector4::repeat(1.0)).then_some(efficiency),
            ..Default::default()
        };
        for &(start, end, force, torque) in &self.pushes {
            if start <= t && t < end {
                state.force += force;
                state.torque += torque;
            }
        }
        for &(at, p) in &self.payloads {
            if at > t {
                break;
            }
            state.payload = (p.mass > 0.0).then_some(p);
        }
        for &(at, a, s) in &self.delays {
            if at > t {
                break;
            }
            state.delay_steps = (a, s);
        }
        state
    }

    /// The longest actuation and sensing delays of any event, in steps (the delay lines' length).
    pub fn longest_delays(&self) -> (usize, usize) {
        self.delays
            .iter()
            .fold((0, 0), |(a, s), &(_, da, ds)| (a.max(da), s.max(ds)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_latest_rotor_event_wins_and_pushes_add_up_while_on() {
        let events = [
            Event::Rotor {
                at: 1.0,
                rotor: 2,
                efficiency: 0.5,
            },
            Event::Rotor {
                at: 2.0,
                rotor: 2,
                efficiency: 0.0,
            },
            Event::Push {
                at: 1.0,
                duration: 0.5,
                force: [1.0, 0.0, 0.0],
                torque: [0.0; 3],
            },
            Event::Push {
                at: 1.2,
                duration: 0.1,
                force: [0.0, 2.0, 0.0],
                torque: [0.0, 0.0, 0.3],
            },
        ];
        let s = EventSchedule::new(&events, 0.1).unwrap();
        // Step k starts at k × 0.1 (rounded: 3 × 0.1 is above 0.3, 0.1 × 12 below 1.2).
        let at = |k: u32| s.state_at(f64::from(k) * 0.1);
        assert_eq!(at(9), EventState::default());
        assert_eq!(at(10).efficiency, Some(Vector4::new(1.0, 0.5, 1.0, 1.0)));
        assert_eq!(at(20).efficiency, Some(Vector4::new(1.0, 0.0, 1.0, 1.0)));
        assert_eq!(at(10).force, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(at(12).force, Vector3::new(1.0, 2.0, 0.0));
        assert_eq!(at(12).torque, Vector3::new(0.0, 0.0, 0.3));
        assert_eq!(at(13).force, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(
            at(15).force,
            Vector3::zeros(),
            "five steps of 0.1 s from 1.0 s"
        );
        assert!(EventSchedule::new(&[], 0.1).is_none());
    }
}

/// A delay line: the values of the last steps, newest at the back. [`DelayLine::get`] gives the
/// value of `n` steps ago; while it holds fewer, the oldest stands in (the value of the step the
/// delay began).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DelayLine<T> {
    values: std::collections::VecDeque<T>,
}

impl<T: Copy> DelayLine<T> {
    /// Adds this step's value, keeping the last `n + 1`, and returns the value of `n` steps ago.
    pub fn push_and_get(&mut self, value: T, n: usize) -> T {
        self.values.push_back(value);
        while self.values.len() > n + 1 {
            self.values.pop_front();
        }
        self.values.front().copied().unwrap_or(value)
    }

    /// Forgets every value (a delay begins or changes).
    pub fn clear(&mut self) {
        self.values.clear();
    }
}
