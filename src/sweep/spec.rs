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

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::scenario::{Scenario, ScenarioError};
use crate::settings::{self, Range, Value};

/// A problem with a sweep file: the field, the value and what is allowed, as for scenarios.
pub type SweepError = ScenarioError;

fn invalid(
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

/// The file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    name: String,
    #[serde(default)]
    description: String,
    base: String,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    samples: Option<u64>,
    #[serde(default)]
    group_by: Option<String>,
    #[serde(default)]
    per_sample: PerSample,
    #[serde(default)]
    parameters: toml::Table,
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
}

/// The type of a parameter's column.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnKind {
    /// A real number.
    Float,
    /// A whole number (seeds, list values written as integers).
    Integer,
    /// Text (kinds, file names).
    Text,
    /// A switch.
    Bool,
}

/// The keys that make a table a distribution.
const DISTRIBUTION_KEYS: &[&str] = &[
    "uniform",
    "normal",
    "log_uniform",
    "choice",
    "list",
    "linspace",
    "scale",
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
    fn is_numeric(&self) -> bool {
        match self {
            Distribution::Choice(v) | Distribution::List(v) => {
                v.iter().all(|x| matches!(x, Value::Number(_)))
            }
            _ => true,
        }
    }

    /// The smallest interval that holds every value it can draw (numeric distributions).
    fn support(&self) -> Option<(f64, f64)> {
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
            Distribution::Scale(_) => None,
        }
    }

    /// Reads `{ uniform = [lo, hi] }` and the other forms; `field` names it in errors.
    fn parse(field: &str, table: &toml::Table) -> Result<Self, SweepError> {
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

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn toml_value(v: &toml::Value) -> Option<Value> {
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

/// Whether a path names a kind (applied before the fields of its section).
fn is_kind(path: &str) -> bool {
    path == "kind" || path.ends_with(".kind")
}

/// Flattens nested tables into dotted paths: a table with one distribution key is a leaf.
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (key, value) in table {
        let path = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(t)
                if !(t.len() == 1 && t.keys().all(|k| DISTRIBUTION_KEYS.contains(&k.as_str()))) =>
            {
                flatten(&path, t, out)
            }
            _ => out.push((path, value.clone())),
        }
    }
}

impl SweepSpec {
    /// A sweep file by path, or a built-in sweep by name.
    pub fn load(path_or_name: &str) -> Result<Self, SweepError> {
        let p = Path::new(path_or_name);
        if p.exists() || path_or_name.ends_with(".toml") {
            let text = std::fs::read_to_string(p).map_err(|e| ScenarioError::Io {
                path: p.display().to_string(),
                message: e.to_string(),
            })?;
            let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
            Self::from_toml_str(&text, &p.display().to_string(), Some(&dir))
        } else {
            let text = EMBEDDED_SWEEPS
                .iter()
                .find(|(n, _)| *n == path_or_name)
                .map(|(_, t)| *t)
                .ok_or_else(|| {
                    invalid(
                        "sweep",
                        path_or_name,
                        format!(
                            "no such file or built-in sweep; built-in: {}",
                            EMBEDDED_SWEEPS
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
            Self::from_toml_str(text, &format!("built-in sweep {path_or_name}"), None)
        }
    }

    /// Parses a sweep; a base scenario given as a path resolves against `dir`.
    pub fn from_toml_str(text: &str, origin: &str, dir: Option<&Path>) -> Result<Self, SweepError> {
        Self::parse(text, origin, |name| {
            let is_path = name.ends_with(".toml");
            let resolved: PathBuf = match dir {
                Some(d) if is_path && Path::new(name).is_relative() => d.join(name),
                _ => PathBuf::from(name),
            };
            Scenario::load(&resolved.to_string_lossy()).map_err(|e| match e {
                ScenarioError::Invalid {
                    field,
                    value,
                    reason,
                } if field == "scenario" => invalid("base", value, reason),
                other => other,
            })
        })
    }

    /// Parses a sweep whose base scenario is given (the resolved base a results folder keeps as
    /// `base.toml`), whatever its `base` names: a sweep of a base file on another machine, or one
    /// opened in the browser, draws the same samples.
    pub fn from_toml_str_with_base(
        text: &str,
        origin: &str,
        base: Scenario,
    ) -> Result<Self, SweepError> {
        Self::parse(text, origin, |_| Ok(base))
    }

    fn parse(
        text: &str,
        origin: &str,
        base_of: impl FnOnce(&str) -> Result<Scenario, SweepError>,
    ) -> Result<Self, SweepError> {
        let file: SweepFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
        })?;
        let base = base_of(&file.base)?;
        let samples = file.samples.unwrap_or(1);
        if samples == 0 || samples > 100_000_000 {
            return Err(invalid(
                "samples",
                samples.to_string(),
                "allowed range is [1, 100000000]",
            ));
        }
        let mut flat = Vec::new();
        flatten("", &file.parameters, &mut flat);
        let mut constants = Vec::new();
        let mut parameters = Vec::new();
        for (path, value) in flat {
            let field = format!("parameters.{path}");
            match &value {
                toml::Value::Table(t) => {
                    let distribution = Distribution::parse(&field, t)?;
                    let kind = match (&distribution, t.values().next()) {
                        (
                            Distribution::Choice(_) | Distribution::List(_),
                            Some(toml::Value::Array(a)),
                        ) if a.iter().all(|v| v.is_integer()) => ColumnKind::Integer,
                        (d, _) => d.column_kind(),
                    };
                    parameters.push(Parameter {
                        path,
                        distribution,
                        kind,
                    });
                }
                v => {
                    let value = toml_value(v).ok_or_else(|| {
                        invalid(
                            &field,
                            v.to_string(),
                            "expected a value or a distribution such as { uniform = [lo, hi] }",
                        )
                    })?;
                    constants.push(Constant { path, value });
                }
            }
        }
        // Kinds first (shallow before deep), then the rest in file order (sorted by path).
        constants.sort_by_key(|c| (!is_kind(&c.path), c.path.matches('.').count()));
        parameters.sort_by_key(|p| {
            (
                !is_kind(&p.path),
                if is_kind(&p.path) {
                    p.path.matches('.').count()
                } else {
                    0
                },
            )
        });
        let spec = SweepSpec {
            name: file.name,
            description: file.description,
            base_name: file.base,
            base,
            seed: file.seed,
            samples,
            group_by: file.group_by,
            per_sample: file.per_sample,
            constants,
            parameters,
            text: text.to_string(),
        };
        spec.check()?;
        Ok(spec)
    }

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

    /// Checks the sweep against the settings description: every path exists, every value it can
    /// take lies in the setting's allowed range, and every grid point gives a valid scenario.
    fn check(&self) -> Result<(), SweepError> {
        if self.total() > 100_000_000 {
            return Err(invalid(
                "samples",
                self.total().to_string(),
                "the sweep has more than 100000000 samples",
            ));
        }
        for p in &self.parameters {
            if p.path == "name" || p.path == "description" {
                return Err(invalid(
                    format!("parameters.{}", p.path),
                    "",
                    "not a swept field",
                ));
            }
        }
        if let Some(g) = &self.group_by {
            self.base_with_constants()?;
            // The group field must exist in every grid point; checked below with the samples.
            if g.is_empty() {
                return Err(invalid(
                    "group_by",
                    "\"\"",
                    "expected a scenario field path such as controller.kind",
                ));
            }
        }
        // Every grid point, first replicate: all paths exist there and the scenario is valid; the
        // numeric distributions' supports lie in the settings' ranges.
        let sampler = super::sampler::Sampler::new(self);
        for cell in 0..self.grid_points().min(10_000) {
            let scenario =
                sampler.scenario_for(cell, 0, &mut |p, base| self.check_support(p, base))?;
            if let Some(g) = &self.group_by {
                scenario.get(g).map_err(|e| match e {
                    ScenarioError::Invalid { reason, .. } => invalid("group_by", g.clone(), reason),
                    other => other,
                })?;
            }
        }
        Ok(())
    }

    /// The base scenario with the constants applied.
    pub(crate) fn base_with_constants(&self) -> Result<Scenario, SweepError> {
        let mut s = self.base.clone();
        for c in &self.constants {
            settings::set(&mut s, &c.path, c.value.clone())
                .map_err(|e| at_parameter(&c.path, &c.value.to_string(), e))?;
        }
        s.validate().map_err(|e| at_parameter("", "", e))?;
        Ok(s)
    }

    /// Checks that every number `p` can draw lies in its setting's range; `base` is the value it
    /// scales (for a scale factor).
    fn check_support(&self, p: &Parameter, scenario: &Scenario) -> Result<(), SweepError> {
        let field = format!("parameters.{}", p.path);
        let (lo, hi, what) = match &p.distribution {
            Distribution::Scale(inner) => {
                let Some((a, b)) = inner.support() else {
                    return Ok(());
                };
                let base = match scenario
                    .get(&p.path)
                    .map_err(|e| at_parameter(&p.path, "", e))?
                {
                    Value::Number(x) => x,
                    other => {
                        return Err(invalid(
                            field,
                            other.to_string(),
                            "a scale factor needs a number to scale",
                        ));
                    }
                };
                let (x, y) = (a * base, b * base);
                (
                    x.min(y),
                    x.max(y),
                    format!("base value {base} times [{a}, {b}]"),
                )
            }
            d => match d.support() {
                Some((a, b)) => (a, b, format!("[{a}, {b}]")),
                None => return Ok(()),
            },
        };
        let Some(range) = setting_range(scenario, &p.path) else {
            return Ok(());
        };
        if range == Range::symmetric(f64::MAX) {
            return Ok(());
        }
        if !(range.contains(lo) && range.contains(hi)) {
            return Err(invalid(
                field,
                what,
                format!(
                    "draws values outside the setting's range: {}",
                    range.reason()
                ),
            ));
        }
        Ok(())
    }
}

impl Distribution {
    /// The column type of its values (a `list` or `choice` of TOML integers is an integer column;
    /// the parser sees that distinction, see `SweepSpec::from_toml_str`).
    fn column_kind(&self) -> ColumnKind {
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

/// The allowed range of the setting at `path` (`a.b[2]` looks up `a.b`).
fn setting_range(scenario: &Scenario, path: &str) -> Option<Range> {
    let base = path
        .split_once('[')
        .map_or(path, |(b, rest)| if rest.contains('.') { path } else { b });
    settings::entries(&mut scenario.clone())
        .into_iter()
        .find(|e| e.path == base)
        .map(|e| e.setting.range)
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
