//! `quadsim benchmark`: the robust-control protocol of the field (docs/benchmark.md) on the sweep
//! engine. A suite lists families of disturbance and uncertainty, each with an intensity ladder
//! (0: nominal), the controllers, the trajectories and the trials per point; each family becomes
//! one sweep (grid: controller × trajectory × intensity, `trials` replicates) whose samples share
//! their draws across the grid (common random numbers), so it runs on every core, in shards, and
//! resumes as any sweep does. The report (markdown and SVG figures) is written from the families'
//! results folders, so merged shards give the same report.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::events::Event;
use crate::scenario::Scenario;
use crate::settings::number_text;

use super::results::{Results, SampleRow, quantile};
use super::spec::{SweepError, SweepSpec, invalid};

/// The built-in suites (`assets/benchmarks/`, compiled in).
pub const EMBEDDED_SUITES: &[(&str, &str)] = &[(
    "robust",
    include_str!("../../assets/benchmarks/robust.toml"),
)];

/// The suite file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SuiteFile {
    name: String,
    #[serde(default)]
    description: String,
    base: String,
    #[serde(default = "one")]
    seed: u64,
    trials: u64,
    controllers: Vec<String>,
    trajectories: Vec<String>,
    #[serde(default)]
    delay_margin: bool,
    #[serde(default)]
    parameters: toml::Table,
    families: Vec<FamilyFile>,
}

fn one() -> u64 {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FamilyFile {
    name: String,
    #[serde(default)]
    description: String,
    intensities: Vec<f64>,
    #[serde(default)]
    events: Vec<Event>,
    #[serde(default)]
    parameters: toml::Table,
}

/// One family: its ladder and the sweep that flies it.
#[derive(Clone, Debug)]
pub struct Family {
    /// Its name (the results subfolder).
    pub name: String,
    /// What it does, for the report.
    pub description: String,
    /// The intensity ladder.
    pub intensities: Vec<f64>,
    /// Its sweep.
    pub sweep: SweepSpec,
}

/// A loaded, checked suite.
#[derive(Clone, Debug)]
pub struct Suite {
    /// Its name.
    pub name: String,
    /// One line on it.
    pub description: String,
    /// The controllers, as labels (`se3+do`).
    pub controllers: Vec<String>,
    /// The trajectories (reference kinds at their defaults).
    pub trajectories: Vec<String>,
    /// Trials per point.
    pub trials: u64,
    /// Whether the report has each controller's delay margin on each trajectory.
    pub delay_margin: bool,
    /// The families.
    pub families: Vec<Family>,
    /// The nominal sweep: controller × trajectory, one trial, no family (the delay margins).
    pub nominal: SweepSpec,
    /// The suite file's text.
    pub text: String,
}

impl Suite {
    /// A suite file by path, or a built-in suite by name.
    pub fn load(path_or_name: &str) -> Result<Self, SweepError> {
        let p = Path::new(path_or_name);
        if p.exists() || path_or_name.ends_with(".toml") {
            let text = crate::input_file::read_text_limited(
                p,
                crate::input_file::MAX_SCENARIO_FILE_BYTES,
                "benchmark suite",
            )?;
            let dir = p.parent().map(Path::to_path_buf).unwrap_or_default();
            Self::from_toml_str(&text, &p.display().to_string(), Some(&dir))
        } else {
            let text = EMBEDDED_SUITES
                .iter()
                .find(|(n, _)| *n == path_or_name)
                .map(|(_, t)| *t)
                .ok_or_else(|| {
                    invalid(
                        "suite",
                        path_or_name,
                        format!(
                            "no such file or built-in suite; built-in: {}",
                            EMBEDDED_SUITES
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
            Self::from_toml_str(text, &format!("built-in suite {path_or_name}"), None)
        }
    }

    /// Parses and checks a suite; a base scenario given as a path resolves against `dir`.
    /// Everything is checked before anything runs: every family's sweep as `quadsim sweep`
    /// checks one (paths, ranges at every rung, every grid point valid).
    pub fn from_toml_str(text: &str, origin: &str, dir: Option<&Path>) -> Result<Self, SweepError> {
        let file: SuiteFile =
            toml::from_str(text).map_err(|e| crate::error::ScenarioError::Parse {
                origin: origin.to_string(),
                message: e.to_string().trim_end().to_string(),
            })?;
        let resolved: PathBuf = match dir {
            Some(d) if file.base.ends_with(".toml") && Path::new(&file.base).is_relative() => {
                d.join(&file.base)
            }
            _ => PathBuf::from(&file.base),
        };
        let base = Scenario::load(&resolved.to_string_lossy())?;
        if file.trials == 0 || file.trials > 100_000 {
            return Err(invalid(
                "trials",
                file.trials.to_string(),
                "allowed range is [1, 100000]",
            ));
        }
        for (key, list) in [
            ("controllers", &file.controllers),
            ("trajectories", &file.trajectories),
        ] {
            if list.is_empty() {
                return Err(invalid(key, "[]", "give at least one"));
            }
        }
        for c in &file.controllers {
            crate::scenario::parse_controller_label(c)
                .map_err(|e| invalid("controllers", format!("\"{c}\""), reason_of(e)))?;
        }
        if file.families.is_empty() {
            return Err(invalid("families", "[]", "give at least one [[families]]"));
        }
        let mut names = Vec::new();
        for f in &file.families {
            if f.name.is_empty()
                || !f
                    .name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            {
                return Err(invalid(
                    "families.name",
                    format!("\"{}\"", f.name),
                    "a family's name is its results folder: letters, digits, - and _",
                ));
            }
            if names.contains(&f.name) {
                return Err(invalid(
                    "families.name",
                    format!("\"{}\"", f.name),
                    "two families of one name",
                ));
            }
            names.push(f.name.clone());
            if f.intensities.is_empty()
                || f.intensities.iter().any(|i| !(i.is_finite() && *i >= 0.0))
                || f.intensities.windows(2).any(|w| w[0] >= w[1])
            {
                return Err(invalid(
                    format!("families.{}.intensities", f.name),
                    format!("{:?}", f.intensities),
                    "an increasing list of numbers of at least 0 (0: nominal)",
                ));
            }
        }
        let sweep_of = |name: &str,
                        description: &str,
                        intensities: Option<&[f64]>,
                        events: &[Event],
                        extra: &toml::Table,
                        trials: u64,
                        field: &str|
         -> Result<SweepSpec, SweepError> {
            let mut params = toml::Table::new();
            let list = |v: Vec<toml::Value>| {
                let mut t = toml::Table::new();
                t.insert("list".into(), toml::Value::Array(v));
                toml::Value::Table(t)
            };
            params.insert(
                super::spec::CONTROLLER_LABEL.into(),
                list(
                    file.controllers
                        .iter()
                        .map(|c| toml::Value::String(c.clone()))
                        .collect(),
                ),
            );
            params.insert(
                "reference.kind".into(),
                list(
                    file.trajectories
                        .iter()
                        .map(|c| toml::Value::String(c.clone()))
                        .collect(),
                ),
            );
            if let Some(ladder) = intensities {
                params.insert(
                    super::spec::INTENSITY.into(),
                    list(ladder.iter().map(|i| toml::Value::Float(*i)).collect()),
                );
            }
            for (k, v) in file.parameters.iter().chain(extra.iter()) {
                params.insert(k.clone(), v.clone());
            }
            let mut per_sample = toml::Table::new();
            per_sample.insert("seed".into(), toml::Value::Boolean(true));
            let mut t = toml::Table::new();
            t.insert("name".into(), toml::Value::String(name.into()));
            t.insert(
                "description".into(),
                toml::Value::String(description.into()),
            );
            // The base is the folder's own base.toml (the suite's base with the family's
            // events, which the runner writes beside the sweep file), so that
            // `quadsim sweep FAMILY/sweep.toml --sample K` draws the family's trial.
            t.insert(
                "base".into(),
                toml::Value::String(super::results::BASE_FILE.into()),
            );
            t.insert("seed".into(), toml::Value::Integer(file.seed as i64));
            t.insert("samples".into(), toml::Value::Integer(trials as i64));
            t.insert(
                "group_by".into(),
                toml::Value::String(super::spec::CONTROLLER_LABEL.into()),
            );
            t.insert("per_sample".into(), toml::Value::Table(per_sample));
            t.insert("parameters".into(), toml::Value::Table(params));
            let text = toml::to_string(&t).map_err(|e| invalid(field, "", e.to_string()))?;
            let mut scenario = base.clone();
            scenario.events.extend(events.iter().cloned());
            SweepSpec::from_toml_str_with_base(&text, origin, scenario).map_err(|e| match e {
                crate::error::ScenarioError::Invalid {
                    field: f,
                    value,
                    reason,
                } => invalid(format!("{field}: {f}"), value, reason),
                other => other,
            })
        };
        let mut families = Vec::new();
        for f in &file.families {
            let sweep = sweep_of(
                &format!("{}-{}", file.name, f.name),
                &f.description,
                Some(&f.intensities),
                &f.events,
                &f.parameters,
                file.trials,
                &format!("families.{}", f.name),
            )?;
            families.push(Family {
                name: f.name.clone(),
                description: f.description.clone(),
                intensities: f.intensities.clone(),
                sweep,
            });
        }
        let nominal = sweep_of(
            &format!("{}-nominal", file.name),
            "the suite's runs without a family",
            None,
            &[],
            &toml::Table::new(),
            1,
            "parameters",
        )?;
        Ok(Self {
            name: file.name,
            description: file.description,
            controllers: file.controllers,
            trajectories: file.trajectories,
            trials: file.trials,
            delay_margin: file.delay_margin,
            families,
            nominal,
            text: text.to_string(),
        })
    }

    /// Keeps only the families named (`--family a,b`); an unknown name is refused with the
    /// suite's families.
    pub fn only(mut self, names: &[String]) -> Result<Self, SweepError> {
        for n in names {
            if !self.families.iter().any(|f| &f.name == n) {
                return Err(invalid(
                    "--family",
                    n.clone(),
                    format!(
                        "no such family in suite {}; its families: {}",
                        self.name,
                        self.families
                            .iter()
                            .map(|f| f.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        self.families.retain(|f| names.contains(&f.name));
        Ok(self)
    }

    /// Samples over every family.
    pub fn total(&self) -> u64 {
        self.families.iter().map(|f| f.sweep.total()).sum()
    }
}

fn reason_of(e: crate::error::ScenarioError) -> String {
    match e {
        crate::error::ScenarioError::Invalid { reason, .. } => reason,
        other => other.to_string(),
    }
}

/// The file the report is written to, in the results folder.
pub const REPORT_FILE: &str = "report.md";
/// The suite's text, kept in the results folder.
pub const SUITE_FILE: &str = "suite.toml";

/// One family's results, read back from its folder.
struct FamilyResults<'a> {
    family: &'a Family,
    results: Results,
}

impl FamilyResults<'_> {
    fn column(&self, name: &str) -> Option<usize> {
        self.results
            .meta
            .columns
            .iter()
            .position(|c| c.name == name)
    }

    /// The rows of one controller at one rung.
    fn rows(&self, controller: &str, intensity: f64) -> Vec<&SampleRow> {
        let k = self.column(super::spec::INTENSITY);
        self.results
            .rows
            .iter()
            .filter(|r| r.group == controller)
            .filter(|r| {
                k.and_then(|k| r.values.get(k))
                    .and_then(cell_number)
                    .is_some_and(|x| x == intensity)
            })
            .collect()
    }

    fn success_rate(&self, controller: &str, intensity: f64) -> Option<f64> {
        let rows = self.rows(controller, intensity);
        (!rows.is_empty()).then(|| {
            rows.iter()
                .filter(|r| r.metric("success") == Some(1.0))
                .count() as f64
                / rows.len() as f64
        })
    }

    /// The sorted whole-run RMS errors of the successful trials.
    fn rms_of_successes(&self, controller: &str, intensity: f64) -> Vec<f64> {
        let mut v: Vec<f64> = self
            .rows(controller, intensity)
            .iter()
            .filter(|r| r.metric("success") == Some(1.0))
            .filter_map(|r| r.metric("rms"))
            .collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// The first rung at which the success rate is below one half.
    fn half_point(&self, controller: &str) -> Option<f64> {
        self.family
            .intensities
            .iter()
            .copied()
            .find(|i| self.success_rate(controller, *i).is_some_and(|s| s < 0.5))
    }
}

fn cell_number(c: &super::results::Cell) -> Option<f64> {
    match c {
        super::results::Cell::Float(x) => Some(*x),
        super::results::Cell::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The delay margin of each controller on each trajectory (rows: controllers, in order).
pub type DelayMargins = Vec<(String, Vec<(String, super::margin::Margin)>)>;

/// Each controller's actuation-delay margin on each trajectory of the nominal runs, each
/// controller on a thread of its own.
pub fn delay_margins(suite: &Suite) -> Result<DelayMargins, SweepError> {
    let sampler = super::Sampler::new(&suite.nominal);
    let columns = sampler.columns();
    let mut rows = Vec::new();
    let n = suite.trajectories.len() as u64;
    for (ci, c) in suite.controllers.iter().enumerate() {
        let mut scenarios = Vec::new();
        for (ti, t) in suite.trajectories.iter().enumerate() {
            let drawn = sampler.sample(ci as u64 * n + ti as u64, &columns)?;
            scenarios.push((t.clone(), drawn.scenario));
        }
        rows.push((c.clone(), scenarios));
    }
    let results = std::thread::scope(|scope| {
        let handles: Vec<_> = rows
            .iter()
            .map(|(c, scenarios)| {
                (
                    c.clone(),
                    scope.spawn(move || {
                        scenarios
                            .iter()
                            .map(|(t, s)| {
                                let (s, spec) = super::margin::MarginSpec::delay(s);
                                super::margin::margin(&s, &spec).map(|m| (t.clone(), m))
                            })
                            .collect::<Result<Vec<_>, _>>()
                    }),
                )
            })
            .collect();
        handles
            .into_iter()
            .map(|(c, h)| {
                h.join()
                    .unwrap_or_else(|_| Err(invalid("delay_margin", "", "the search stopped")))
                    .map(|v| (c, v))
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    Ok(results)
}

/// How a report was made, for its header.
pub struct Provenance<'a> {
    /// The command line.
    pub command: &'a str,
    /// Worker threads and shards do not change the results; they are said for the record.
    pub threads: usize,
    /// Wall time of the runs, s (absent: the report of merged folders).
    pub wall_s: Option<f64>,
}

/// Reads every family's results from `out/<family>/` and writes `report.md`, `success.svg` and
/// `rmse.svg` into `out`; returns the report's text.
pub fn write_report(
    suite: &Suite,
    out: &Path,
    margins: Option<&DelayMargins>,
    provenance: &Provenance<'_>,
) -> Result<String, SweepError> {
    let mut families = Vec::new();
    for f in &suite.families {
        let results = Results::read_from(&out.join(&f.name))?;
        families.push(FamilyResults { family: f, results });
    }
    let report = report_text(suite, &families, margins, provenance);
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        crate::atomic_file::write_bytes_atomic(&path, text.as_bytes()).map_err(|e| {
            crate::error::ScenarioError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            }
        })
    };
    write("success.svg", &success_svg(suite, &families))?;
    write("rmse.svg", &rmse_svg(suite, &families))?;
    write(SUITE_FILE, &suite.text)?;
    write(REPORT_FILE, &report)?;
    Ok(report)
}

/// The success threshold of the suite's runs (its base with the suite's constants).
fn success_rms_of(suite: &Suite) -> f64 {
    suite
        .nominal
        .base_with_constants()
        .map_or(suite.nominal.base.run.success_rms, |s| s.run.success_rms)
}

fn pct(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| format!("{:.0}", 100.0 * x))
}

fn mm(x: Option<f64>) -> String {
    x.map_or("–".into(), |x| {
        if x < 1.0 {
            format!("{:.0}", 1e3 * x)
        } else {
            format!("{:.2} m", x)
        }
    })
}

fn report_text(
    suite: &Suite,
    families: &[FamilyResults<'_>],
    margins: Option<&DelayMargins>,
    provenance: &Provenance<'_>,
) -> String {
    let mut s = String::new();
    let samples: usize = families.iter().map(|f| f.results.rows.len()).sum();
    let success_rms = success_rms_of(suite);
    s += &format!("# Benchmark `{}`\n\n{}\n\n", suite.name, suite.description);
    s += &format!(
        "- Command: `{}`\n- quadsim {} ({} {}), {} threads{}\n- {} samples: {} families × their rungs × {} controllers × {} trajectories ({}) × {} trials; common random numbers across controllers, trajectories and rungs\n- Success: the run reaches its horizon within the limits and the RMS of its position error over the whole run is below {} m (`run.success_rms`); RMSE statistics are over the successful trials\n\n",
        provenance.command,
        env!("CARGO_PKG_VERSION"),
        std::env::consts::OS,
        std::env::consts::ARCH,
        provenance.threads,
        provenance
            .wall_s
            .map_or(String::new(), |w| format!(", {w:.1} s")),
        samples,
        families.len(),
        suite.controllers.len(),
        suite.trajectories.len(),
        suite.trajectories.join(", "),
        suite.trials,
        success_rms
    );
    // The summary: where each controller's success rate first falls below one half.
    s += "## Where each controller's success rate falls below 50 %\n\n";
    s += "Intensity of the first rung with a success rate under 50 % (`>` the top rung: never on the ladder).\n\n";
    s += &format!(
        "| controller | {} |\n|---|{}\n",
        families
            .iter()
            .map(|f| f.family.name.as_str())
            .collect::<Vec<_>>()
            .join(" | "),
        "---|".repeat(families.len())
    );
    for c in &suite.controllers {
        let cells: Vec<String> = families
            .iter()
            .map(|f| match f.half_point(c) {
                Some(i) => number_text(i),
                None => format!(
                    "> {}",
                    number_text(*f.family.intensities.last().unwrap_or(&0.0))
                ),
            })
            .collect();
        s += &format!("| `{c}` | {} |\n", cells.join(" | "));
    }
    s += "\n![success rate against intensity](success.svg)\n\n![RMSE against intensity](rmse.svg)\n\n";
    if let Some(margins) = margins {
        s += "## Delay margins\n\n";
        s += &format!(
            "The largest actuation delay at which the nominal run still succeeds, ms (0 to 500 ms in 10 ms rungs, then bisected to one step; `quadsim margin SCENARIO --quantity delay`).\n\n| controller | {} |\n|---|{}\n",
            suite.trajectories.join(" | "),
            "---|".repeat(suite.trajectories.len())
        );
        for (c, row) in margins {
            let cells: Vec<String> = row
                .iter()
                .map(|(_, m)| match (m.margin, &m.first_failure) {
                    (None, _) => "none".into(),
                    (Some(x), None) => format!("≥ {:.0}", 1e3 * x),
                    (Some(x), Some(_)) => format!("{:.0}", 1e3 * x),
                })
                .collect();
            s += &format!("| `{c}` | {} |\n", cells.join(" | "));
        }
        s += "\n";
    }
    for f in families {
        let fam = f.family;
        let per_cell = suite.trials * suite.trajectories.len() as u64;
        s += &format!("## {}\n\n{}.\n\n", fam.name, fam.description);
        let header = format!(
            "| controller | {} |\n|---|{}\n",
            fam.intensities
                .iter()
                .map(|i| format!("I = {}", number_text(*i)))
                .collect::<Vec<_>>()
                .join(" | "),
            "---|".repeat(fam.intensities.len())
        );
        s += &format!("Success rate, % of {per_cell} trials per cell:\n\n{header}");
        for c in &suite.controllers {
            let cells: Vec<String> = fam
                .intensities
                .iter()
                .map(|i| pct(f.success_rate(c, *i)))
                .collect();
            s += &format!("| `{c}` | {} |\n", cells.join(" | "));
        }
        s += &format!(
            "\nRMSE over the whole run, median [p95] of the successful trials, mm:\n\n{header}"
        );
        for c in &suite.controllers {
            let cells: Vec<String> = fam
                .intensities
                .iter()
                .map(|i| {
                    let v = f.rms_of_successes(c, *i);
                    if v.is_empty() {
                        "–".into()
                    } else {
                        format!("{} [{}]", mm(quantile(&v, 0.5)), mm(quantile(&v, 0.95)))
                    }
                })
                .collect();
            s += &format!("| `{c}` | {} |\n", cells.join(" | "));
        }
        s += "\n";
    }
    s += &format!(
        "Each family's results are a sweep results folder beside this report (`{}/`, ...): `quadsim gui` opens them in its sweep-results window, and `quadsim sweep FAMILY/sweep.toml --sample K --print` prints any trial's scenario.\n",
        families.first().map_or("", |f| f.family.name.as_str())
    );
    s
}

/// Colours of the controllers' lines (a qualitative palette that reads on white).
const PALETTE: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
    "#7f7f7f", "#bcbd22",
];

/// The panels of one figure: per family, per controller, the points (intensity, value) and, for
/// a distribution, the band (p5, p95) about each.
type Panels = Vec<(String, Vec<Vec<(f64, f64, Option<(f64, f64)>)>>)>;

fn svg_panels(suite: &Suite, panels: &Panels, y_label: &str, y: (f64, f64), log: bool) -> String {
    let (cols, w, h) = (2usize, 420.0, 260.0);
    let rows = panels.len().div_ceil(cols);
    let legend = 30.0;
    let (width, height) = (cols as f64 * w, rows as f64 * h + legend);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    let ty = |v: f64| if log { v.max(1e-9).log10() } else { v };
    let (y0, y1) = (ty(y.0), ty(y.1));
    for (k, (name, lines)) in panels.iter().enumerate() {
        let (ox, oy) = ((k % cols) as f64 * w, (k / cols) as f64 * h);
        let (l, r, t, b) = (ox + 50.0, ox + w - 15.0, oy + 22.0, oy + h - 35.0);
        let x_max = lines
            .iter()
            .flatten()
            .map(|p| p.0)
            .fold(0.0f64, f64::max)
            .max(1e-9);
        let px = |x: f64| l + (r - l) * x / x_max;
        let py = |v: f64| b - (b - t) * ((ty(v) - y0) / (y1 - y0)).clamp(0.0, 1.0);
        s += &format!(
            "<text x=\"{}\" y=\"{}\" font-weight=\"bold\">{name}</text>\n<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#999\"/>\n",
            l,
            oy + 15.0,
            r - l,
            b - t
        );
        // Axes' ticks: the rungs on x; five values on y.
        let mut rungs: Vec<f64> = lines.iter().flatten().map(|p| p.0).collect();
        rungs.sort_by(f64::total_cmp);
        rungs.dedup();
        // A rung's label only where it does not run into the previous one.
        let mut last_label = f64::NEG_INFINITY;
        for x in rungs {
            if px(x) - last_label < 16.0 {
                continue;
            }
            last_label = px(x);
            s += &format!(
                "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>\n",
                px(x),
                b + 14.0,
                number_text(x)
            );
        }
        // y ticks: five even values, or the decades and the top on a log axis.
        let ticks: Vec<f64> = if log {
            let mut t: Vec<f64> = (-6..=6)
                .map(|k| 10f64.powi(k))
                .filter(|v| *v >= y.0 * 0.999 && *v < y.1 * 0.999)
                .collect();
            t.push(y.1);
            t
        } else {
            (0..5).map(|i| y.0 + (y.1 - y.0) * i as f64 / 4.0).collect()
        };
        for v in ticks {
            let yy = py(v);
            s += &format!(
                "<line x1=\"{l}\" x2=\"{r}\" y1=\"{yy:.1}\" y2=\"{yy:.1}\" stroke=\"#eee\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
                l - 4.0,
                yy + 4.0,
                number_text(v)
            );
        }
        s += &format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">intensity</text>\n<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 {:.1} {:.1})\">{y_label}</text>\n",
            (l + r) / 2.0,
            b + 28.0,
            ox + 12.0,
            (t + b) / 2.0,
            ox + 12.0,
            (t + b) / 2.0
        );
        // The bands first, translucent, under every line.
        for (ci, line) in lines.iter().enumerate() {
            let band: Vec<(f64, f64, f64)> = line
                .iter()
                .filter_map(|(x, _, b)| b.map(|(lo, hi)| (*x, lo, hi)))
                .collect();
            if band.len() < 2 {
                continue;
            }
            let colour = PALETTE[ci % PALETTE.len()];
            let upper = band
                .iter()
                .map(|(x, _, hi)| format!("{:.1},{:.1}", px(*x), py(*hi)));
            let lower = band
                .iter()
                .rev()
                .map(|(x, lo, _)| format!("{:.1},{:.1}", px(*x), py(*lo)));
            s += &format!(
                "<polygon points=\"{}\" fill=\"{colour}\" fill-opacity=\"0.12\" stroke=\"none\"/>\n",
                upper.chain(lower).collect::<Vec<_>>().join(" ")
            );
        }
        for (ci, line) in lines.iter().enumerate() {
            if line.is_empty() {
                continue;
            }
            let colour = PALETTE[ci % PALETTE.len()];
            let points: Vec<String> = line
                .iter()
                .map(|(x, v, _)| format!("{:.1},{:.1}", px(*x), py(*v)))
                .collect();
            s += &format!(
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.8\"/>\n",
                points.join(" ")
            );
            for (x, v, _) in line {
                s += &format!(
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"2.5\" fill=\"{colour}\"/>\n",
                    px(*x),
                    py(*v)
                );
            }
        }
    }
    // The legend along the bottom.
    let mut x = 20.0;
    let yl = height - 12.0;
    for (ci, c) in suite.controllers.iter().enumerate() {
        let colour = PALETTE[ci % PALETTE.len()];
        s += &format!(
            "<line x1=\"{x}\" x2=\"{}\" y1=\"{yl}\" y2=\"{yl}\" stroke=\"{colour}\" stroke-width=\"3\"/><text x=\"{}\" y=\"{}\">{c}</text>\n",
            x + 18.0,
            x + 22.0,
            yl + 4.0
        );
        x += 30.0 + 7.0 * c.len() as f64 + 20.0;
    }
    s += "</svg>\n";
    s
}

fn success_svg(suite: &Suite, families: &[FamilyResults<'_>]) -> String {
    let panels: Panels = families
        .iter()
        .map(|f| {
            let lines = suite
                .controllers
                .iter()
                .map(|c| {
                    f.family
                        .intensities
                        .iter()
                        .filter_map(|i| f.success_rate(c, *i).map(|s| (*i, 100.0 * s, None)))
                        .collect()
                })
                .collect();
            (f.family.name.clone(), lines)
        })
        .collect();
    svg_panels(suite, &panels, "success rate, %", (0.0, 100.0), false)
}

fn rmse_svg(suite: &Suite, families: &[FamilyResults<'_>]) -> String {
    let panels: Panels = families
        .iter()
        .map(|f| {
            let lines = suite
                .controllers
                .iter()
                .map(|c| {
                    f.family
                        .intensities
                        .iter()
                        .filter_map(|i| {
                            let v = f.rms_of_successes(c, *i);
                            let band = quantile(&v, 0.05).zip(quantile(&v, 0.95));
                            quantile(&v, 0.5).map(|m| (*i, m, band))
                        })
                        .collect()
                })
                .collect();
            (f.family.name.clone(), lines)
        })
        .collect();
    let success_rms = success_rms_of(suite);
    svg_panels(
        suite,
        &panels,
        "RMSE of the successes (median, p5-p95), m",
        (0.001, success_rms),
        true,
    )
}
