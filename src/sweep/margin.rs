//! `quadsim margin`: the largest intensity of one quantity (an actuation delay, or any numeric
//! field of the scenario) at which a run still succeeds (`success` in the metrics: the horizon
//! reached within the limits, the whole run's RMS position error below `run.success_rms`).
//!
//! The search walks a ladder of evenly spaced values from the nominal one towards the far end,
//! stops at the first rung that fails, then bisects between the last success and that rung to
//! the tolerance (on the step grid for a delay: a whole number of steps, exactly). Every run is
//! a fresh simulation of its own scenario, so the answer depends only on the scenario; the
//! controllers run on threads of their own and the result does not depend on how many.
//!
//! Success need not be monotonic in the intensity (a stronger push may happen to land well): the
//! margin is the last success before the first failure the ladder meets, and the rungs below it
//! all succeeded.

use crate::events::Event;
use crate::scenario::{Scenario, ScenarioError};
use crate::settings::{self, Value};
use crate::sim::Simulation;

/// What to search along.
#[derive(Clone, Debug, PartialEq)]
pub struct MarginSpec {
    /// The numeric field path (`events[0].actuation`, `mismatch.mass`).
    pub field: String,
    /// The nominal value, where the ladder starts (it must succeed for a margin to exist).
    pub from: f64,
    /// The far end of the ladder.
    pub to: f64,
    /// Rungs of the ladder between `from` and `to`.
    pub rungs: usize,
    /// The bisection stops when the bracket is at most this wide.
    pub tolerance: f64,
    /// Values are whole multiples of this (a delay: the step), if set.
    pub grid: Option<f64>,
}

impl MarginSpec {
    /// The actuation-delay margin of `scenario` (`--quantity delay`): the first delay event's
    /// `actuation` (one at t = 0 is added if there is none), from 0 to 0.5 s in 10 ms rungs (the
    /// range AdaptiveQuadBench searches), bisected to one step. Returns the scenario to search.
    pub fn delay(scenario: &Scenario) -> (Scenario, Self) {
        let mut s = scenario.clone();
        let index = match s
            .events
            .iter()
            .position(|e| matches!(e, Event::Delay { .. }))
        {
            Some(k) => k,
            None => {
                s.events.push(Event::Delay {
                    at: 0.0,
                    actuation: 0.0,
                    sensing: 0.0,
                });
                s.events.len() - 1
            }
        };
        let dt = s.integrator.dt;
        let to = 0.5;
        let spec = Self {
            field: format!("events[{index}].actuation"),
            from: 0.0,
            to,
            rungs: ((to / 0.01).round() as usize).max(1),
            tolerance: dt,
            grid: Some(dt),
        };
        (s, spec)
    }

    /// The margin along the numeric field `field` of `scenario`: from its value now to `to`
    /// (default: the end of the field's allowed range farther from it), `rungs` rungs (default
    /// 10), bisected to `tolerance` (default a thousandth of the span). Refuses a field that is
    /// not a number, or a `to` outside its range, naming them.
    pub fn field(
        scenario: &Scenario,
        field: &str,
        to: Option<f64>,
        rungs: Option<usize>,
        tolerance: Option<f64>,
    ) -> Result<Self, ScenarioError> {
        let invalid = |value: String, reason: String| ScenarioError::Invalid {
            field: field.to_string(),
            value,
            reason,
        };
        let from = match scenario.get(field)? {
            Value::Number(x) => x,
            other => {
                return Err(invalid(
                    other.to_string(),
                    "not a number: a margin runs along a numeric field (such as events[0].efficiency or mismatch.mass)".into(),
                ));
            }
        };
        let range = settings::entries(&mut scenario.clone())
            .into_iter()
            .find(|e| e.path == field)
            .map(|e| e.setting.range);
        let to = match (to, range) {
            (Some(to), Some(r)) if !r.contains(to) => {
                return Err(invalid(
                    settings::number_text(to),
                    format!("--to is outside the field's allowed range {}", r.interval()),
                ));
            }
            (Some(to), _) => to,
            (None, Some(r)) => {
                if (r.hi - from).abs() >= (from - r.lo).abs() {
                    r.hi
                } else {
                    r.lo
                }
            }
            (None, None) => return Err(invalid(String::new(), "no such setting".into())),
        };
        if to == from {
            return Err(invalid(
                settings::number_text(to),
                "--to equals the field's value: there is nothing to search".into(),
            ));
        }
        let rungs = rungs.unwrap_or(10);
        if rungs == 0 {
            return Err(invalid("0".into(), "--rungs must be at least 1".into()));
        }
        let tolerance = tolerance.unwrap_or((to - from).abs() / 1000.0);
        if !(tolerance > 0.0 && tolerance.is_finite()) {
            return Err(invalid(
                settings::number_text(tolerance),
                "--tolerance must be a positive number".into(),
            ));
        }
        Ok(Self {
            field: field.to_string(),
            from,
            to,
            rungs,
            tolerance,
            grid: None,
        })
    }

    /// Rung `i` of the ladder (0: `from`, `rungs`: `to`), on the grid if there is one.
    fn rung(&self, i: usize) -> f64 {
        // The far end exactly (`1 + (0.1 - 1)` is below 0.1 in floating point).
        if i >= self.rungs {
            return self.snap(self.to);
        }
        let x = self.from + (self.to - self.from) * i as f64 / self.rungs as f64;
        self.snap(x)
    }

    fn snap(&self, x: f64) -> f64 {
        match self.grid {
            // A whole number of steps, rounded to a nanosecond so that 43 × 0.001 reads 0.043
            // (still a whole number of steps to the events' tolerance).
            Some(g) => ((x / g).round() * g * 1e9).round() / 1e9,
            None => x,
        }
    }
}

/// One run of the search.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Trial {
    /// The field's value.
    pub value: f64,
    /// Whether it succeeded.
    pub success: bool,
    /// The whole run's RMS position error norm, m (up to where it stopped).
    pub rms: f64,
    /// Why it did not succeed (the limit it broke, or its RMS against the threshold).
    pub why: Option<String>,
}

/// The answer for one scenario (one controller).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Margin {
    /// The largest value known to succeed (`None`: the nominal value already fails).
    pub margin: Option<f64>,
    /// The smallest value known to fail beyond it (`None`: every rung up to `to` succeeded, so
    /// the margin is at least `to`).
    pub first_failure: Option<Trial>,
    /// Every run, in the order flown.
    pub trials: Vec<Trial>,
}

/// Flies `scenario` with `field` set to `value`.
pub fn trial(scenario: &Scenario, field: &str, value: f64) -> Result<Trial, ScenarioError> {
    let mut s = scenario.clone();
    s.set(field, Value::Number(value))?;
    let mut sim = Simulation::new(&s).map_err(|e| match e {
        crate::sim::SimError::Scenario(e) => e,
        other => ScenarioError::Invalid {
            field: field.to_string(),
            value: settings::number_text(value),
            reason: other.to_string(),
        },
    })?;
    sim.set_sweep_mode(true);
    let stopped = sim.run_to_end(|_| {}).err();
    let m = sim.metrics();
    let why = match (&stopped, m.success) {
        (Some(e), _) => Some(e.to_string()),
        (None, false) => Some(format!(
            "RMS position error {:.3} m is not below run.success_rms = {} m",
            m.position_rms_norm, s.run.success_rms
        )),
        (None, true) => None,
    };
    Ok(Trial {
        value,
        success: m.success,
        rms: m.position_rms_norm,
        why,
    })
}

/// The margin of `scenario` along `spec`.
pub fn margin(scenario: &Scenario, spec: &MarginSpec) -> Result<Margin, ScenarioError> {
    let mut trials = Vec::new();
    let fly = |value: f64, trials: &mut Vec<Trial>| -> Result<Trial, ScenarioError> {
        let t = trial(scenario, &spec.field, value)?;
        trials.push(t.clone());
        Ok(t)
    };
    let nominal = fly(spec.rung(0), &mut trials)?;
    if !nominal.success {
        return Ok(Margin {
            margin: None,
            first_failure: Some(nominal),
            trials,
        });
    }
    let mut good = nominal.value;
    let mut bad = None;
    for i in 1..=spec.rungs {
        let t = fly(spec.rung(i), &mut trials)?;
        if t.success {
            good = t.value;
        } else {
            bad = Some(t);
            break;
        }
    }
    let Some(mut bad) = bad else {
        return Ok(Margin {
            margin: Some(good),
            first_failure: None,
            trials,
        });
    };
    // Bisection between the last success and the first failure.
    loop {
        let width = (bad.value - good).abs();
        let done = match spec.grid {
            // Neighbours on the grid.
            Some(g) => width <= 1.5 * g,
            None => width <= spec.tolerance,
        };
        if done {
            break;
        }
        let mid = spec.snap(0.5 * (good + bad.value));
        if mid == good || mid == bad.value {
            break;
        }
        let t = fly(mid, &mut trials)?;
        if t.success {
            good = t.value;
        } else {
            bad = t;
        }
    }
    Ok(Margin {
        margin: Some(good),
        first_failure: Some(bad),
        trials,
    })
}

/// The margins of several scenarios (one per controller) along one spec, each on a thread of
/// its own; in the order given.
pub fn margins(
    scenarios: &[(String, Scenario)],
    spec: &MarginSpec,
) -> Vec<(String, Result<Margin, ScenarioError>)> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = scenarios
            .iter()
            .map(|(label, s)| (label.clone(), scope.spawn(move || margin(s, spec))))
            .collect();
        handles
            .into_iter()
            .map(|(label, h)| {
                let r = h.join().unwrap_or_else(|_| {
                    Err(ScenarioError::Invalid {
                        field: spec.field.clone(),
                        value: String::new(),
                        reason: "the search stopped unexpectedly".into(),
                    })
                });
                (label, r)
            })
            .collect()
    })
}
