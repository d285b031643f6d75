//! Sweep files (TOML): a base scenario, how many samples, and the scenario fields drawn per sample.
//!
//! ```toml
//! name = "mass-mismatch"
//! base = "paper-tracking"          # a built-in scenario or a path (relative to this file)
//! seed = 1                         # the sweep's seed: the same file gives the same samples
//! samples = 100                    # Monte-Carlo samples per grid point (default 1)
//! group_by = "controller.kind"     # the summary's groups
//!
//! [per_sample]
//! seed = true                      # the scenario's seed drawn per sample
//! probing_seed = true              # controller.probing.seed drawn per sample (where it exists)
//! disturbance_phases = true        # every sinusoidal disturbance term's phase ~ U(0, 2 pi)
//!
//! [parameters]
//! controller.kind = { list = ["adp", "pd", "se3"] }        # a grid axis
//! mismatch.mass = { uniform = [0.7, 1.3] }
//! "wind.velocity[0]" = { normal = { mean = 0, std = 2, min = -6, max = 6 } }
//! controller.observers.position_gain = { scale = { log_uniform = [0.5, 2] } }
//! run.duration = 20                                          # a constant (no column)
//! ```
//!
//! Every path is a described scenario setting ([`crate::settings`]), so anything the tuning panel
//! shows can be swept and every drawn scenario is validated with the usual messages.

use serde::Deserialize;

use crate::scenario::{Scenario, ScenarioError};
use crate::settings::{self, Value};

pub use super::results::ColumnKind;

/// A problem with a sweep file: the field, the value and what is allowed, as for scenarios.
pub type SweepError = ScenarioError;

pub(super) fn invalid(
    field: impl Into<String>,
    value: impl Into<String>,
    reason: impl Into<String>,
) -> SweepError {
    ScenarioError::Invalid {
        field: field.into(),
        value: value.into(),
        reason: reason.into(),
    }
}

/// What is drawn per sample besides the parameters.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerSample {
    /// Draw the scenario's `seed` per sample.
    pub seed: bool,
    /// Draw the probing signal's seed per sample (where the controller has probing).
    pub probing_seed: bool,
    /// Draw the phase of every sinusoidal disturbance term uniformly in [0, 2 pi).
    pub disturbance_phases: bool,
}

/// A distribution of one parameter.
#[derive(Clone, Debug, PartialEq)]
pub enum Distribution {
    /// U(lo, hi).
    Uniform {
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// N(mean, std²) truncated to [min, max] (drawn by the inverse CDF).
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation.
        std: f64,
        /// Lower truncation (may be -inf).
        min: f64,
        /// Upper truncation (may be +inf).
        max: f64,
    },
    /// exp(U(ln lo, ln hi)).
    LogUniform {
        /// Lower bound (> 0).
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// One of the values, each with the same probability, drawn per sample.
    Choice(Vec<Value>),
    /// A grid axis: every value, each with all the samples.
    List(Vec<Value>),
    /// The base scenario's value times a factor drawn from the inner distribution.
    Scale(Box<Distribution>),
    /// The base scenario's value plus the sample's `intensity` (the grid axis of that name)
    /// times a number drawn from the inner distribution: a family of disturbance whose size an
    /// intensity ladder sets, each replicate's draw the same at every rung (common random
    /// numbers along the ladder).
    PerIntensity(Box<Distribution>),
}

/// The keys that make a table a distribution.
pub(super) const DISTRIBUTION_KEYS: &[&str] = &[
    "uniform",
    "normal",
    "log_uniform",
    "choice",
    "list",
    "linspace",
    "scale",
    "per_intensity",
];

impl Distribution {
    /// Whether it is a grid axis (`list`, or a scale of one).
    pub fn grid_len(&self) -> Option<usize> {
        match self {
            Distribution::List(v) => Some(v.len()),
            Distribution::Scale(inner) => inner.grid_len(),
            _ => None,
        }
    }

    /// Whether it draws numbers only.
    pub(super) fn is_numeric(&self) -> bool {
        match self {
            Distribution::Choice(v) | Distribution::List(v) => {
                v.iter().all(|x| matches!(x, Value::Number(_)))
            }
            _ => true,
        }
    }

    /// The smallest interval that holds every value it can draw (numeric distributions).
    pub(super) fn support(&self) -> Option<(f64, f64)> {
        let numbers = |v: &[Value]| {
            v.iter()
                .try_fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| match x {
                    Value::Number(x) => Some((lo.min(*x), hi.max(*x))),
                    _ => None,
                })
        };
        match self {
            Distribution::Uniform { lo, hi } | Distribution::LogUniform { lo, hi } => {
                Some((*lo, *hi))
            }
            Distribution::Normal { min, max, .. } => Some((*min, *max)),
            Distribution::Choice(v) | Distribution::List(v) => numbers(v),
            Distribution::Scale(_) | Distribution::PerIntensity(_) => None,
        }
    }

    /// Reads `{ uniform = [lo, hi] }` and the other forms; `field` names it in errors.
    pub(super) fn parse(field: &str, table: &toml::Table) -> Result<Self, SweepError> {
        let (key, value) = table
            .iter()
            .next()
            .ok_or_else(|| invalid(field, "{}", "empty distribution"))?;
        let shown = value.to_string();
        let bad =
            |reason: &str| invalid(format!("{field}.{key}"), shown.clone(), reason.to_string());
        let pair = |what: &str| -> Result<(f64, f64), SweepError> {
            let a = value
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| bad(&format!("expected [{what}]")))?;
            let x = number(&a[0]).ok_or_else(|| bad("expected numbers"))?;
            let y = number(&a[1]).ok_or_else(|| bad("expected numbers"))?;
            Ok((x, y))
        };
        let d = match key.as_str() {
            "uniform" => {
                let (lo, hi) = pair("lo, hi")?;
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(bad("needs finite lo < hi"));
                }
                Distribution::Uniform { lo, hi }
            }
            "log_uniform" => {
                let (lo, hi) = pair("lo, hi")?;
                if !(lo > 0.0 && hi.is_finite() && lo < hi) {
                    return Err(bad("needs 0 < lo < hi"));
                }
                Distribution::LogUniform { lo, hi }
            }
            "normal" => {
                let t = value
                    .as_table()
                    .ok_or_else(|| bad("expected { mean, std, min, max }"))?;
                let get = |k: &str, default: Option<f64>| -> Result<f64, SweepError> {
                    match t.get(k) {
                        Some(v) => number(v).ok_or_else(|| bad(&format!("{k} must be a number"))),
                        None => default.ok_or_else(|| bad(&format!("{k} is required"))),
                    }
                };
                if let Some(k) = t
                    .keys()
                    .find(|k| !["mean", "std", "min", "max"].contains(&k.as_str()))
                {
                    return Err(bad(&format!(
                        "unknown key {k}; allowed: mean, std, min, max"
                    )));
                }
                let (mean, std) = (get("mean", None)?, get("std", None)?);
                let (min, max) = (
                    get("min", Some(f64::NEG_INFINITY))?,
                    get("max", Some(f64::INFINITY))?,
                );
                if !(mean.is_finite() && std.is_finite() && std > 0.0) {
                    return Err(bad("needs a finite mean and std > 0"));
                }
                if min.is_nan() || max.is_nan() || min >= max {
                    return Err(bad("needs min < max"));
                }
                // The truncation must keep some probability (inverse-CDF draws of a window far in
                // a tail lose their precision).
                if (min - mean) / std > 8.0 || (max - mean) / std < -8.0 {
                    return Err(bad(
                        "[min, max] lies more than 8 standard deviations from the mean",
                    ));
                }
                Distribution::Normal {
                    mean,
                    std,
                    min,
                    max,
                }
            }
            "choice" | "list" => {
                let a = value
                    .as_array()
                    .filter(|a| !a.is_empty())
                    .ok_or_else(|| bad("expected a non-empty list of values"))?;
                let values = a
                    .iter()
                    .map(|v| {
                        toml_value(v).ok_or_else(|| {
                            bad("values must be numbers, text, true/false or lists of numbers")
                        })
                    })
                    .collect::<Result<Vec<_>, _>>()?;
                let kinds: Vec<_> = values.iter().map(std::mem::discriminant).collect();
                if kinds.iter().any(|k| *k != kinds[0]) {
                    return Err(bad("all values must be of one type"));
                }
                if key == "list" {
                    Distribution::List(values)
                } else {
                    Distribution::Choice(values)
                }
            }
            "linspace" => {
                let a = value
                    .as_array()
                    .filter(|a| a.len() == 3)
                    .ok_or_else(|| bad("expected [from, to, count]"))?;
                let (from, to) = (number(&a[0]), number(&a[1]));
                let n = a[2].as_integer().filter(|n| *n >= 2 && *n <= 1_000_000);
                let (Some(from), Some(to), Some(n)) = (from, to, n) else {
                    return Err(bad(
                        "expected [from, to, count] with finite from, to and a count of at least 2",
                    ));
                };
                if !(from.is_finite() && to.is_finite()) {
                    return Err(bad("from and to must be finite"));
                }
                let last = (n - 1) as f64;
                let values = (0..n)
                    .map(|k| Value::Number(from + (to - from) * k as f64 / last))
                    .collect();
                Distribution::List(values)
            }
            "scale" => {
                let inner = value.as_table().ok_or_else(|| {
                    bad("expected a distribution of the factor, e.g. { uniform = [0.7, 1.3] }")
                })?;
                if inner.len() != 1
                    || !inner
                        .keys()
                        .all(|k| DISTRIBUTION_KEYS.contains(&k.as_str()) && k != "scale")
                {
                    return Err(bad(&format!(
                        "expected one of {}",
                        DISTRIBUTION_KEYS[..6].join(", ")
                    )));
                }
                let inner = Distribution::parse(&format!("{field}.scale"), inner)?;
                if !inner.is_numeric() {
                    return Err(bad("a scale factor must be a number"));
                }
                Distribution::Scale(Box::new(inner))
            }
            "per_intensity" => {
                // A number (the change per unit of intensity) or a numeric distribution of it.
                let inner = match value {
                    toml::Value::Table(inner) => {
                        if inner.len() != 1
                            || !inner.keys().all(|k| {
                                ["uniform", "normal", "log_uniform", "choice"].contains(&k.as_str())
                            })
                        {
                            return Err(bad(
                                "expected a number or one of uniform, normal, log_uniform, choice",
                            ));
                        }
                        let d = Distribution::parse(&format!("{field}.per_intensity"), inner)?;
                        if !d.is_numeric() {
                            return Err(bad("the change per unit of intensity must be a number"));
                        }
                        d
                    }
                    v => match number(v) {
                        Some(x) if x.is_finite() => Distribution::Choice(vec![Value::Number(x)]),
                        _ => {
                            return Err(bad(
                                "expected a number or a distribution such as { uniform = [-1, 1] }",
                            ));
                        }
                    },
                };
                Distribution::PerIntensity(Box::new(inner))
            }
            _ => {
                return Err(bad(&format!(
                    "unknown distribution; allowed: {}",
                    DISTRIBUTION_KEYS.join(", ")
                )));
            }
        };
        if table.len() != 1 {
            return Err(invalid(
                field,
                table.to_string(),
                "a distribution has exactly one key",
            ));
        }
        Ok(d)
    }
}

pub(super) fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

pub(super) fn toml_value(v: &toml::Value) -> Option<Value> {
    Some(match v {
        toml::Value::Float(_) | toml::Value::Integer(_) => Value::Number(number(v)?),
        toml::Value::Boolean(b) => Value::Bool(*b),
        toml::Value::String(s) => Value::Text(s.clone()),
        toml::Value::Array(a) => Value::Numbers(a.iter().map(number).collect::<Option<Vec<_>>>()?),
        _ => return None,
    })
}

/// One swept field.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// The scenario field path (`mismatch.mass`, `wind.velocity[0]`).
    pub path: String,
    /// Its distribution.
    pub distribution: Distribution,
    /// Its column type.
    pub kind: ColumnKind,
}

/// A field set to one value in every sample (no column).
#[derive(Clone, Debug, PartialEq)]
pub struct Constant {
    /// The scenario field path.
    pub path: String,
    /// Its value.
    pub value: Value,
}

/// A parsed sweep file.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// Name (used in output names).
    pub name: String,
    /// One line.
    pub description: String,
    /// The base scenario as written (built-in name or path).
    pub base_name: String,
    /// The base scenario.
    pub base: Scenario,
    /// The sweep's seed.
    pub seed: u64,
    /// Monte-Carlo samples per grid point.
    pub samples: u64,
    /// The field whose value names a sample's group.
    pub group_by: Option<String>,
    /// What is drawn per sample besides the parameters.
    pub per_sample: PerSample,
    /// Constant settings, applied first (kinds before the rest).
    pub constants: Vec<Constant>,
    /// The swept fields, in the order they are applied (kinds first: choosing a kind resets its
    /// section to that kind's defaults).
    pub parameters: Vec<Parameter>,
    /// The file's text (kept with the results).
    pub text: String,
}

/// Built-in sweeps compiled into the binary (`assets/sweeps/`).
pub const EMBEDDED_SWEEPS: &[(&str, &str)] = &[
    ("seeds", include_str!("../../assets/sweeps/seeds.toml")),
    (
        "mass-mismatch",
        include_str!("../../assets/sweeps/mass-mismatch.toml"),
    ),
    ("wind", include_str!("../../assets/sweeps/wind.toml")),
];

impl SweepSpec {
    /// Number of grid points (the product of the `list` lengths).
    pub fn grid_points(&self) -> u64 {
        self.parameters
            .iter()
            .filter_map(|p| p.distribution.grid_len())
            .fold(1u64, |n, k| n.saturating_mul(k as u64))
    }

    /// Number of samples in all: grid points times samples per point.
    pub fn total(&self) -> u64 {
        self.grid_points().saturating_mul(self.samples)
    }

    /// The base scenario with the constants applied.
    pub(crate) fn base_with_constants(&self) -> Result<Scenario, SweepError> {
        let mut s = self.base.clone();
        for c in &self.constants {
            set_field(&mut s, &c.path, c.value.clone())
                .map_err(|e| at_parameter(&c.path, &c.value.to_string(), e))?;
        }
        s.validate().map_err(|e| at_parameter("", "", e))?;
        Ok(s)
    }
}

impl Distribution {
    /// The column type of its values (a `list` or `choice` of TOML integers is an integer column;
    /// the parser sees that distinction, see `SweepSpec::from_toml_str`).
    pub(super) fn column_kind(&self) -> ColumnKind {
        match self {
            Distribution::Choice(v) | Distribution::List(v) => match &v[0] {
                Value::Number(_) => ColumnKind::Float,
                Value::Bool(_) => ColumnKind::Bool,
                _ => ColumnKind::Text,
            },
            _ => ColumnKind::Float,
        }
    }
}

/// Puts a parameter's path in front of a settings error.
pub(crate) fn at_parameter(path: &str, value: &str, e: ScenarioError) -> SweepError {
    match e {
        ScenarioError::Invalid {
            field,
            value: v,
            reason,
        } => {
            let field = if path.is_empty() {
                // The whole drawn scenario failed validation: the field may be a parameter or a
                // value the base keeps (a steady window beyond a swept-down duration).
                format!("{field} (in the sample's scenario)")
            } else if field == path {
                format!("parameters.{field}")
            } else {
                format!("parameters.{path} ({field})")
            };
            invalid(
                field,
                if v.is_empty() { value.to_string() } else { v },
                reason,
            )
        }
        other => other,
    }
}

/// The path of the controller by label (`controller = { list = ["adp", "se3+do"] }`): not a
/// scenario field, but the scenario flown by that controller ([`Scenario::with_controller`]).
pub const CONTROLLER_LABEL: &str = "controller";

/// Writes a swept field: a scenario setting, or the controller by label.
pub(crate) fn set_field(
    s: &mut Scenario,
    path: &str,
    value: Value,
) -> Result<(), crate::error::ScenarioError> {
    if path == INTENSITY {
        return match value {
            Value::Number(x) if x.is_finite() && x >= 0.0 => Ok(()),
            other => Err(crate::error::ScenarioError::Invalid {
                field: path.into(),
                value: other.to_string(),
                reason: "an intensity is a number of at least 0".into(),
            }),
        };
    }
    if path == CONTROLLER_LABEL {
        let Value::Text(label) = &value else {
            return Err(crate::error::ScenarioError::Invalid {
                field: path.into(),
                value: value.to_string(),
                reason: "expected a controller label such as \"se3+do\"".into(),
            });
        };
        *s = s.with_controller(label)?;
        return Ok(());
    }
    settings::set(s, path, value)
}

/// Reads a swept field (the controller by label reads as its kind, the intensity as 0).
pub(crate) fn get_field(s: &Scenario, path: &str) -> Result<Value, crate::error::ScenarioError> {
    if path == CONTROLLER_LABEL {
        return Ok(Value::Text(s.controller.kind_name().to_string()));
    }
    if path == INTENSITY {
        return Ok(Value::Number(0.0));
    }
    s.get(path)
}

/// The path of the intensity axis (`intensity = { list = [0, 1, 2, 4] }`): not a scenario field,
/// but the number the `per_intensity` parameters multiply.
pub const INTENSITY: &str = "intensity";
