//! A path through waypoints: a piecewise polynomial of minimum snap or minimum jerk, at rest at
//! both ends (Mellinger and Kumar 2011's minimum-snap trajectories).
//!
//! Each axis (x, y, z and, when the waypoints give one, the yaw) is a polynomial of degree
//! `2r - 1` per segment, `r = 4` for snap and `r = 3` for jerk. The polynomial that minimises
//! `integral (d^r p / dt^r)^2` through the waypoints, with its derivatives 1 to `r - 1` zero at
//! both ends, is `2r - 2` times continuously differentiable at every inner waypoint (the
//! Euler-Lagrange condition of the integral is `d^(2r) p / dt^(2r) = 0` between waypoints; the
//! free inner derivatives make the jumps of derivatives `r` to `2r - 2` vanish). So the optimum
//! is the solution of one square linear system: the positions at both ends of every segment,
//! derivatives 1 to `r - 1` zero at both ends of the path, and derivatives 1 to `2r - 2`
//! continuous at every inner waypoint, `2r` equations per segment for its `2r` coefficients. It is
//! solved once (LU, nalgebra) when the reference is first sampled after a change; the tests solve
//! the same minimisation another way (its KKT system) and compare.
//!
//! Before the first waypoint's time the vehicle is asked to hold the first point, after the last
//! one the last point. Every setting applies live: a moved waypoint re-solves the path at the next
//! sample.

use std::sync::RwLock;

use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};

use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw};
use crate::settings::{Describe, Range, Setting, Visitor};

/// Which derivative's square the path minimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Order {
    /// The fourth derivative (degree 7 per segment, continuous to the sixth derivative).
    #[default]
    Snap,
    /// The third derivative (degree 5 per segment, continuous to the fourth derivative).
    Jerk,
}

impl Order {
    /// The names of the choice.
    pub const NAMES: &'static [&'static str] = &["snap", "jerk"];

    fn name(self) -> &'static str {
        match self {
            Order::Snap => "snap",
            Order::Jerk => "jerk",
        }
    }

    /// `r`: the minimised derivative.
    pub fn r(self) -> usize {
        match self {
            Order::Snap => 4,
            Order::Jerk => 3,
        }
    }
}

/// One waypoint, m (written in a file as `[x, y, z]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Waypoint(pub [f64; 3]);

impl Describe for Waypoint {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const POSITION: Setting = Setting::new("position", "position", "the waypoint, world frame")
            .unit("m")
            .range(Range::symmetric(1e4));
        v.numbers(&POSITION, &mut self.0);
    }
}

/// A piecewise-polynomial path through `points`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoints {
    /// The waypoints, m, at least two, no two consecutive ones equal.
    pub points: Vec<Waypoint>,
    /// Minimum snap or minimum jerk.
    #[serde(default)]
    pub order: Order,
    /// Mean speed along each segment, m/s: segment time = straight-line distance / speed (used
    /// when `times` is absent).
    #[serde(default = "default_speed")]
    pub speed: f64,
    /// The time of each waypoint, s, increasing (instead of `speed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub times: Option<Vec<f64>>,
    /// The yaw at each waypoint, rad, interpolated like the position; absent: `yaw_profile`.
    #[serde(default, skip_serializing_if = "Option::is_none", rename = "yaw_at")]
    pub yaw_at: Option<Vec<f64>>,
    /// Desired yaw when the waypoints give none.
    #[serde(default)]
    pub yaw: YawProfile,
    /// The solved path of the settings above (recomputed when they change).
    #[serde(skip)]
    solved: RwLock<Option<Solved>>,
    /// Set on the copy a run flies ([`Waypoints::freeze`]): its settings no longer change, so
    /// sampling skips comparing them with the solved path's.
    #[serde(skip)]
    frozen: bool,
}

fn default_speed() -> f64 {
    0.5
}

impl Default for Waypoints {
    fn default() -> Self {
        Self {
            points: vec![
                Waypoint([0.0, 0.0, 1.0]),
                Waypoint([1.0, 0.0, 1.5]),
                Waypoint([1.0, 1.0, 1.0]),
                Waypoint([0.0, 1.0, 1.5]),
                Waypoint([0.0, 0.0, 1.0]),
            ],
            order: Order::Snap,
            speed: default_speed(),
            times: None,
            yaw_at: None,
            yaw: YawProfile::default(),
            solved: RwLock::new(None),
            frozen: false,
        }
    }
}

impl Clone for Waypoints {
    fn clone(&self) -> Self {
        Self {
            points: self.points.clone(),
            order: self.order,
            speed: self.speed,
            times: self.times.clone(),
            yaw_at: self.yaw_at.clone(),
            yaw: self.yaw,
            solved: RwLock::new(self.solved.read().ok().and_then(|s| s.clone())),
            frozen: false,
        }
    }
}

impl PartialEq for Waypoints {
    /// Equal settings (the solved path follows from them).
    fn eq(&self, other: &Self) -> bool {
        self.inputs() == other.inputs() && self.yaw == other.yaw
    }
}

/// What the path is solved from.
#[derive(Clone, Debug, PartialEq)]
struct Inputs {
    points: Vec<Waypoint>,
    order: Order,
    speed: f64,
    times: Option<Vec<f64>>,
    yaw_at: Option<Vec<f64>>,
}

/// The solved path: the waypoints' times and per segment and axis the coefficients in the
/// segment's normalised time `s = (t - t_i) / T_i` in [0, 1].
#[derive(Clone, Debug, PartialEq)]
struct Solved {
    inputs: Inputs,
    times: Vec<f64>,
    /// `coefficients[axis][segment * 2r + k]`: the coefficient of `s^k`.
    coefficients: Vec<Vec<f64>>,
    r: usize,
    /// The same per segment and axis (x, y, z, yaw), padded with zero coefficients to degree 7:
    /// what sampling reads (fixed sizes, no bounds to check; a zero leading coefficient leaves
    /// Horner's result as it is, bit for bit).
    segments: Vec<[[f64; 8]; 4]>,
}

/// Why waypoints cannot make a path (the field is relative to `[reference]`).
#[derive(Clone, Debug, PartialEq)]
pub struct WaypointError {
    /// The field, relative to `[reference]`: `points`, `points[3]`, `times[2]`, ...
    pub field: String,
    /// The value given.
    pub value: String,
    /// What is allowed.
    pub reason: String,
}

impl Waypoints {
    fn inputs(&self) -> Inputs {
        Inputs {
            points: self.points.clone(),
            order: self.order,
            speed: self.speed,
            times: self.times.clone(),
            yaw_at: self.yaw_at.clone(),
        }
    }

    /// The time of each waypoint, s: `times`, or from the start at 0 each segment's straight-line
    /// length over `speed`.
    pub fn waypoint_times(&self) -> Result<Vec<f64>, WaypointError> {
        self.check()?;
        if let Some(t) = &self.times {
            return Ok(t.clone());
        }
        let mut t = vec![0.0];
        for w in self.points.windows(2) {
            let d = distance(&w[0].0, &w[1].0);
            t.push(t[t.len() - 1] + d / self.speed);
        }
        Ok(t)
    }

    /// Every condition the path needs beyond each number's range: two points at least, no two
    /// consecutive ones equal (with `speed`), increasing `times`, one time and one yaw per point.
    pub fn check(&self) -> Result<(), WaypointError> {
        let n = self.points.len();
        let err = |field: String, value: String, reason: String| WaypointError {
            field,
            value,
            reason,
        };
        if n < 2 {
            return Err(err(
                "points".into(),
                format!("{n} points"),
                "a path needs at least two waypoints".into(),
            ));
        }
        if let Some(t) = &self.times {
            if t.len() != n {
                return Err(err(
                    "times".into(),
                    format!("{} entries", t.len()),
                    format!("must have one time per waypoint ({n})"),
                ));
            }
            for i in 1..n {
                // (NaN never increases: refused too.)
                if t[i].partial_cmp(&t[i - 1]) != Some(std::cmp::Ordering::Greater) {
                    return Err(err(
                        format!("times[{i}]"),
                        t[i].to_string(),
                        format!("times must increase: after {} s", t[i - 1]),
                    ));
                }
            }
        } else {
            for i in 1..n {
                if distance(&self.points[i - 1].0, &self.points[i].0) == 0.0 {
                    return Err(err(
                        format!("points[{i}]"),
                        format!("{:?}", self.points[i].0),
                        format!(
                            "equals waypoint {}: a segment of length 0 takes no time at any \
                             speed (remove it, or give `times`)",
                            i - 1
                        ),
                    ));
                }
            }
        }
        if let Some(y) = &self.yaw_at
            && y.len() != n
        {
            return Err(err(
                "yaw_at".into(),
                format!("{} entries", y.len()),
                format!("must have one yaw per waypoint ({n})"),
            ));
        }
        Ok(())
    }

    /// Solves the path (see the module's documentation).
    fn solve(&self) -> Result<Solved, WaypointError> {
        let times = self.waypoint_times()?;
        let r = self.order.r();
        let durations: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
        let mut axes: Vec<Vec<f64>> = (0..3)
            .map(|a| self.points.iter().map(|p| p.0[a]).collect())
            .collect();
        if let Some(y) = &self.yaw_at {
            axes.push(y.clone());
        }
        let coefficients: Vec<Vec<f64>> = axes
            .iter()
            .map(|values| {
                minimum_derivative_coefficients(values, &durations, r).ok_or_else(|| {
                    WaypointError {
                        field: "points".into(),
                        value: String::new(),
                        reason: "the path's linear system is singular (waypoint times too far \
                                 apart in scale)"
                            .into(),
                    }
                })
            })
            .collect::<Result<_, _>>()?;
        let c = 2 * r;
        let segments = (0..durations.len())
            .map(|i| {
                std::array::from_fn(|axis| {
                    let mut out = [0.0; 8];
                    if let Some(cs) = coefficients.get(axis) {
                        out[..c].copy_from_slice(&cs[i * c..(i + 1) * c]);
                    }
                    out
                })
            })
            .collect();
        Ok(Solved {
            inputs: self.inputs(),
            times,
            coefficients,
            r,
            segments,
        })
    }

    /// Whether `inputs` are this path's settings (compared in place: no allocation per sample).
    fn solved_from(&self, inputs: &Inputs) -> bool {
        inputs.points == self.points
            && inputs.order == self.order
            && inputs.speed.to_bits() == self.speed.to_bits()
            && inputs.times == self.times
            && inputs.yaw_at == self.yaw_at
    }

    /// Solves the path of the current settings (if not solved yet) and marks this copy as one
    /// whose settings stay as they are: a run's own copy (`ReferenceSpec::seeded`).
    pub fn freeze(&mut self) {
        self.frozen = false;
        self.with_solved(|_| ());
        self.frozen = true;
    }

    /// Evaluates the solved path, solving it first if the settings changed since (the tuning
    /// panel, a sweep or a script may have changed them).
    fn with_solved<R>(&self, f: impl FnOnce(Option<&Solved>) -> R) -> R {
        if let Ok(guard) = self.solved.read()
            && let Some(s) = guard.as_ref()
            && (self.frozen || self.solved_from(&s.inputs))
        {
            return f(Some(s));
        }
        let solved = self.solve().ok();
        let out = f(solved.as_ref());
        if let Ok(mut guard) = self.solved.write() {
            *guard = solved;
        }
        out
    }
}

/// Euclidean distance of two points.
fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (Vector3::from(*a) - Vector3::from(*b)).norm()
}

/// `d^j/ds^j s^k` at `s`: `k! / (k - j)! s^(k - j)`, 0 for `j > k`.
pub fn monomial_derivative(k: usize, j: usize, s: f64) -> f64 {
    if j > k {
        return 0.0;
    }
    let falling: f64 = ((k - j + 1)..=k).map(|m| m as f64).product();
    falling * s.powi((k - j) as i32)
}

/// The coefficients (per segment, `2r` in the normalised time `s` in [0, 1]) of the polynomial
/// through `values` (one per waypoint) with segment durations `durations` that minimises
/// `integral (d^r p / dt^r)^2`, at rest to derivative `r - 1` at both ends: the square system of
/// the module's documentation. `None` if it is singular.
pub fn minimum_derivative_coefficients(
    values: &[f64],
    durations: &[f64],
    r: usize,
) -> Option<Vec<f64>> {
    let m = durations.len();
    let c = 2 * r;
    let n = c * m;
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut b = DVector::<f64>::zeros(n);
    let mut row = 0;
    // Physical derivative j of segment i at s: (1 / T_i)^j d^j/ds^j.
    let entry = |i: usize, j: usize, s: f64, k: usize| {
        monomial_derivative(k, j, s) / durations[i].powi(j as i32)
    };
    for i in 0..m {
        // Positions at both ends of the segment.
        for (s, value) in [(0.0, values[i]), (1.0, values[i + 1])] {
            for k in 0..c {
                a[(row, i * c + k)] = monomial_derivative(k, 0, s);
            }
            b[row] = value;
            row += 1;
        }
    }
    // At rest at both ends: derivatives 1..r-1 zero.
    for j in 1..r {
        for k in 0..c {
            a[(row, k)] = entry(0, j, 0.0, k);
        }
        row += 1;
        for k in 0..c {
            a[(row, (m - 1) * c + k)] = entry(m - 1, j, 1.0, k);
        }
        row += 1;
    }
    // Derivatives 1..2r-2 continuous at every inner waypoint.
    for i in 0..m.saturating_sub(1) {
        for j in 1..=(2 * r - 2) {
            for k in 0..c {
                a[(row, i * c + k)] = entry(i, j, 1.0, k);
                a[(row, (i + 1) * c + k)] = -entry(i + 1, j, 0.0, k);
            }
            row += 1;
        }
    }
    debug_assert_eq!(row, n);
    let x = a.lu().solve(&b)?;
    x.iter().all(|v| v.is_finite()).then(|| x.as_slice().to_vec())
}

/// Where an instant falls on the path: its segment, the normalised time s in it, the segment's
/// duration, and whether the path holds there (before the first or after the last waypoint).
#[derive(Clone, Copy, Debug)]
struct Place {
    segment: usize,
    s: f64,
    duration: f64,
    held: bool,
}

impl Solved {
    /// The place of `t` on the path (found once per sample, shared by the axes).
    #[inline]
    fn place(&self, t: f64) -> Place {
        let times = &self.times;
        let last = times.len() - 1;
        let (segment, s) = if t <= times[0] {
            (0, 0.0)
        } else if t >= times[last] {
            (last - 1, 1.0)
        } else {
            // The segment that holds t (the last whose start is at or before t).
            let i = times.partition_point(|&ti| ti <= t) - 1;
            (i, (t - times[i]) / (times[i + 1] - times[i]))
        };
        Place {
            segment,
            s,
            duration: times[segment + 1] - times[segment],
            held: t <= times[0] || t >= times[last],
        }
    }

    /// Value and the first two derivatives (per second) of `axis` at `place`.
    #[inline]
    fn axis_at(&self, axis: usize, place: Place) -> [f64; 3] {
        let Place {
            segment,
            s,
            duration,
            held,
        } = place;
        // The polynomial and its first two derivatives in s by one Horner pass (p'' = 2 d2).
        let cs = &self.segments[segment][axis];
        let (mut p, mut d1, mut d2) = (cs[7], 0.0, 0.0);
        for &a in cs[..7].iter().rev() {
            d2 = d2 * s + d1;
            d1 = d1 * s + p;
            p = p * s + a;
        }
        if held {
            return [p, 0.0, 0.0];
        }
        [p, d1 / duration, 2.0 * d2 / (duration * duration)]
    }
}

impl Reference for Waypoints {
    fn sample(&self, t: f64) -> ReferenceSample {
        self.with_solved(|solved| {
            let mut out = self.yaw.sample(t);
            let Some(s) = solved else {
                // Refused by validation before a run; a first point to hold otherwise.
                if let Some(p) = self.points.first() {
                    out.position = p.0.into();
                }
                return out;
            };
            let place = s.place(t);
            for axis in 0..3 {
                let [p, v, a] = s.axis_at(axis, place);
                out.position[axis] = p;
                out.velocity[axis] = v;
                out.acceleration[axis] = a;
            }
            if s.coefficients.len() > 3 {
                let [y, yr, ya] = s.axis_at(3, place);
                out.yaw = y;
                out.yaw_rate = yr;
                out.yaw_accel = ya;
            }
            out
        })
    }
}

impl ReferenceKind for Waypoints {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for Waypoints {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const POINTS: Setting = Setting::new(
            "points",
            "waypoint",
            "the waypoints [[x, y, z], ...], world frame; at least two",
        );
        const ORDER: Setting = Setting::new(
            "order",
            "minimises",
            "snap (7th-order segments, smooth to the 6th derivative) or jerk (5th order)",
        );
        const SPEED: Setting = Setting::new(
            "speed",
            "mean speed",
            "segment time = straight-line length / speed (when times is absent)",
        )
        .unit("m/s")
        .range(Range::positive(100.0));
        const TIMES: Setting = Setting::new(
            "times",
            "waypoint times",
            "the time of each waypoint, increasing; absent: from the speed",
        )
        .unit("s")
        .range(Range::closed(0.0, 1e5));
        const YAW_AT: Setting = Setting::new(
            "yaw_at",
            "yaw at waypoints",
            "the yaw at each waypoint, interpolated like the position; absent: the yaw settings",
        )
        .unit("rad")
        .range(Range::symmetric(100.0));
        v.list(&POINTS, &mut self.points);
        if let Some(order) = v.choice(&ORDER, self.order.name(), Order::NAMES) {
            self.order = if order == "jerk" {
                Order::Jerk
            } else {
                Order::Snap
            };
        }
        v.number(&SPEED, &mut self.speed);
        let n = self.points.len();
        v.optional_numbers(&TIMES, &mut self.times, n);
        v.optional_numbers(&YAW_AT, &mut self.yaw_at, n);
        if let Err(e) = self.check() {
            v.invalid(&e.field, &e.value, &e.reason);
        }
        describe_yaw(&mut self.yaw, v);
    }
}
