//! Reading a sweep file: parsing it into a [`SweepSpec`] and checking it against the settings
//! description, down to a drawn scenario of every grid point (which needs the [`Sampler`]; so
//! this sits above both the spec and the sampler).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::sampler::Sampler;
use super::spec::{
    ColumnKind, Constant, DISTRIBUTION_KEYS, Distribution, EMBEDDED_SWEEPS, Parameter, PerSample,
    SweepError, SweepSpec, at_parameter, invalid, toml_value,
};
use crate::scenario::{Scenario, ScenarioError};
use crate::settings::{self, Range, Value};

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

/// Whether a path names a kind (applied before the fields of its section).
fn is_kind(path: &str) -> bool {
    path == "kind"
        || path.ends_with(".kind")
        || path == super::spec::CONTROLLER_LABEL
        || path == super::spec::INTENSITY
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
        let sampler = Sampler::new(self);
        for cell in 0..self.grid_points().min(10_000) {
            let scenario =
                sampler.scenario_for(cell, 0, &mut |p, base| self.check_support(p, base))?;
            if let Some(g) = &self.group_by {
                super::spec::get_field(&scenario, g).map_err(|e| match e {
                    ScenarioError::Invalid { reason, .. } => invalid("group_by", g.clone(), reason),
                    other => other,
                })?;
            }
        }
        Ok(())
    }

    /// Checks that every number `p` can draw lies in its setting's range; `base` is the value it
    /// scales (for a scale factor).
    fn check_support(&self, p: &Parameter, scenario: &Scenario) -> Result<(), SweepError> {
        let field = format!("parameters.{}", p.path);
        let (lo, hi, what) = match &p.distribution {
            Distribution::PerIntensity(inner) => {
                let Some((a, b)) = inner.support() else {
                    return Ok(());
                };
                let base = match super::spec::get_field(scenario, &p.path)
                    .map_err(|e| at_parameter(&p.path, "", e))?
                {
                    Value::Number(x) => x,
                    other => {
                        return Err(invalid(
                            field,
                            other.to_string(),
                            "a change per unit of intensity needs a number to change",
                        ));
                    }
                };
                let (i_lo, i_hi) = self.intensity_span().ok_or_else(|| {
                    invalid(
                        field.clone(),
                        "per_intensity",
                        "needs an intensity axis: intensity = { list = [0, 1, 2, ...] }",
                    )
                })?;
                let ends = [
                    base + i_lo * a,
                    base + i_lo * b,
                    base + i_hi * a,
                    base + i_hi * b,
                ];
                let lo = ends.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = ends.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                (
                    lo,
                    hi,
                    format!("base value {base} plus intensity [{i_lo}, {i_hi}] times [{a}, {b}]"),
                )
            }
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

impl SweepSpec {
    /// The smallest and largest value of the `intensity` axis, if the sweep has one.
    pub(crate) fn intensity_span(&self) -> Option<(f64, f64)> {
        let p = self
            .parameters
            .iter()
            .find(|p| p.path == super::spec::INTENSITY)?;
        match &p.distribution {
            Distribution::List(_) | Distribution::Choice(_) => p.distribution.support(),
            _ => None,
        }
    }
}

/// The allowed range of the setting at `path` (`a.b[2]` looks up `a.b`, `c[0].d[1]` `c[0].d`).
fn setting_range(scenario: &Scenario, path: &str) -> Option<Range> {
    // An entry of a list of numbers (`a.b[2]`, `events[0].force[1]`) has the list's range.
    let base = match path.rfind('[') {
        Some(i) if path.ends_with(']') => &path[..i],
        _ => path,
    };
    settings::entries(&mut scenario.clone())
        .into_iter()
        .find(|e| e.path == base)
        .map(|e| e.setting.range)
}
