//! The results of a sweep: one row per sample (its drawn values and metrics, or why it failed),
//! written as CSV and Parquet, and a summary per group (median, p5, p95, worst, failure rate).
//!
//! Every output is a pure function of the rows (no clocks, no host names), so a sweep run on one
//! thread, on two, or in shards merged afterwards writes the same bytes.

use std::io::Write;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::ScenarioError;
use crate::sim::Metrics;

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

/// One value of a results table.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A real number.
    Float(f64),
    /// A whole number.
    Integer(i64),
    /// Text.
    Text(String),
    /// A switch.
    Bool(bool),
    /// Absent (a field that does not exist in this sample, a metric of a failed sample).
    Null,
}

/// The metric columns, in order, with their units and what they are.
pub const METRIC_COLUMNS: &[(&str, &str, &str)] = &[
    (
        "steady_rms_x",
        "m",
        "RMS position error x in the steady window",
    ),
    (
        "steady_rms_y",
        "m",
        "RMS position error y in the steady window",
    ),
    (
        "steady_rms_z",
        "m",
        "RMS position error z in the steady window",
    ),
    (
        "steady_rms",
        "m",
        "RMS of the position error norm in the steady window",
    ),
    (
        "steady_max_error",
        "m",
        "largest position error norm in the steady window",
    ),
    (
        "max_error",
        "m",
        "largest |position error| of any axis over the whole run",
    ),
    (
        "steady_yaw_rms",
        "rad",
        "RMS yaw error in the steady window",
    ),
    (
        "effort",
        "",
        "time average of the sum of the squared applied PWMs",
    ),
    (
        "saturated_fraction",
        "",
        "fraction of motor samples the [0, 1] saturation clipped",
    ),
    (
        "w_c1_band_entry",
        "s",
        "learning runs: time from which W_c1 stayed within 1 % of the paper's (empty: never, or no learning)",
    ),
    (
        "w_c1_max_rel_error",
        "",
        "final largest relative deviation of W_c1 from the paper's (empty: no critics)",
    ),
    (
        "rms",
        "m",
        "RMS of the position error norm over the whole run",
    ),
    (
        "success",
        "",
        "1: the sample reached its horizon within the limits with rms below run.success_rms; 0: it did not",
    ),
    (
        "t_end",
        "s",
        "simulated time reached (the horizon, or when a failed sample stopped)",
    ),
];

/// The metrics the summary reports per group (column names of [`METRIC_COLUMNS`]).
pub const SUMMARY_METRICS: &[&str] = &[
    "steady_rms",
    "steady_max_error",
    "max_error",
    "effort",
    "saturated_fraction",
    "w_c1_band_entry",
];

/// The metric values of a sample, aligned with [`METRIC_COLUMNS`]; `has_critics` and `learning`
/// say whether the W_c1 columns mean anything (the band entry only for critics that learn).
pub fn metric_values(m: &Metrics, has_critics: bool, learning: bool) -> Vec<Option<f64>> {
    let r = m.position_rms_steady;
    let norm = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    let max = m.position_max_abs.iter().copied().fold(0.0, f64::max);
    vec![
        Some(r[0]),
        Some(r[1]),
        Some(r[2]),
        Some(norm),
        Some(m.position_error_norm_max_steady),
        Some(max),
        Some(m.yaw_rms_steady),
        Some(m.control_effort),
        Some(m.saturated_fraction),
        m.w_c1_within_1pct_since.filter(|_| has_critics && learning),
        has_critics.then_some(m.w_c1_max_rel_error_paper),
        Some(m.position_rms_norm),
        Some(if m.success { 1.0 } else { 0.0 }),
        Some(m.duration),
    ]
}

/// One sample's row.
#[derive(Clone, Debug, PartialEq)]
pub struct SampleRow {
    /// Its index in the sweep.
    pub index: u64,
    /// Its group (the value of the sweep's `group_by` field).
    pub group: String,
    /// The drawn values, one per parameter column.
    pub values: Vec<Cell>,
    /// The metrics, aligned with [`METRIC_COLUMNS`] (all but `t_end` empty for a failure).
    pub metrics: Vec<Option<f64>>,
    /// Why the sample failed (diverged, or an invalid drawn scenario); `None` if it did not.
    pub failure: Option<String>,
}

impl SampleRow {
    /// A metric by its column name.
    pub fn metric(&self, name: &str) -> Option<f64> {
        let k = METRIC_COLUMNS.iter().position(|(n, ..)| *n == name)?;
        self.metrics.get(k).copied().flatten()
    }
}

/// A column of the parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Column {
    /// Name (the scenario field path).
    pub name: String,
    /// Type.
    pub kind: ColumnKind,
}

/// Which slice of a sweep a run covered.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based shard number.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Shard {
    /// Parses `K/N`.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text}: expected K/N with 1 <= K <= N, such as 3/8");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n): (u64, u64) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || n == 0 || k > n {
            return Err(bad());
        }
        Ok(Self { k, n })
    }

    /// Whether sample `index` is in this shard (indices dealt round-robin, so every shard gets
    /// a share of every grid point).
    pub fn contains(&self, index: u64) -> bool {
        index % self.n == self.k - 1
    }
}

/// What a results folder holds besides the rows (`sweep.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResultsMeta {
    /// Version of this layout.
    pub format: u32,
    /// The sweep's name.
    pub name: String,
    /// A fingerprint of the sweep file and its base scenario: only results of the same sweep merge.
    pub fingerprint: String,
    /// Samples in the whole sweep.
    pub total: u64,
    /// The slice this folder covers (`None`: the whole sweep).
    pub shard: Option<Shard>,
    /// The `group_by` field.
    pub group_by: Option<String>,
    /// The parameter columns.
    pub columns: Vec<Column>,
    /// Samples with a row.
    pub done: u64,
    /// Of those, failed.
    pub failed: u64,
    /// Whether every sample of the slice has a row (false after an interruption).
    pub complete: bool,
}

/// The results of a sweep (or of a slice of one).
#[derive(Clone, Debug, PartialEq)]
pub struct Results {
    /// What they are.
    pub meta: ResultsMeta,
    /// The rows, by index.
    pub rows: Vec<SampleRow>,
}

pub(crate) fn io_error(path: &Path, e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// File names inside a results folder.
pub const CSV_FILE: &str = "results.csv";
/// The Parquet file.
pub const PARQUET_FILE: &str = "results.parquet";
/// The summary.
pub const SUMMARY_FILE: &str = "summary.json";
/// The metadata.
pub const META_FILE: &str = "sweep.json";
/// The sweep file as given.
pub const SWEEP_FILE: &str = "sweep.toml";
/// The sweep's base scenario as resolved when it ran (a results folder regenerates any sample's
/// scenario from it and the sweep file, wherever it is opened).
pub const BASE_FILE: &str = "base.toml";

fn fmt_float(x: f64) -> String {
    // Rust's Display is the shortest text that reads back to the same bits.
    if x.is_nan() {
        "NaN".into()
    } else {
        format!("{x}")
    }
}

impl Results {
    /// Every column name, in order: index, group, the parameters, the metrics, failed, failure.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["index".to_string(), "group".to_string()];
        h.extend(self.meta.columns.iter().map(|c| c.name.clone()));
        h.extend(METRIC_COLUMNS.iter().map(|(n, ..)| n.to_string()));
        h.push("failed".into());
        h.push("failure".into());
        h
    }

    /// The rows as CSV.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(self.header())?;
        for r in &self.rows {
            let mut rec = vec![r.index.to_string(), r.group.clone()];
            rec.extend(r.values.iter().map(|c| match c {
                Cell::Float(x) => fmt_float(*x),
                Cell::Integer(i) => i.to_string(),
                Cell::Text(t) => t.clone(),
                Cell::Bool(b) => b.to_string(),
                Cell::Null => String::new(),
            }));
            rec.extend(
                r.metrics
                    .iter()
                    .map(|m| m.map(fmt_float).unwrap_or_default()),
            );
            rec.push(r.failure.is_some().to_string());
            rec.push(r.failure.clone().unwrap_or_default());
            out.write_record(rec)?;
        }
        out.flush()
    }

    /// Reads the rows of a CSV written by [`Results::write_csv`] (the columns' types from `meta`);
    /// a malformed file is refused with the line and the column of the first bad cell.
    pub fn read_csv(meta: ResultsMeta, text: &str, origin: &Path) -> Result<Self, ScenarioError> {
        let mut rd = csv::Reader::from_reader(text.as_bytes());
        let mut results = Results {
            meta,
            rows: Vec::new(),
        };
        let header = results.header();
        let got: Vec<String> = rd
            .headers()
            .map_err(|e| io_error(origin, e))?
            .iter()
            .map(str::to_string)
            .collect();
        if got != header {
            let k = header
                .iter()
                .zip(&got)
                .position(|(a, b)| a != b)
                .unwrap_or(header.len().min(got.len()));
            let what = match (header.get(k), got.get(k)) {
                (Some(want), Some(found)) => format!("{found:?} where {want:?} belongs"),
                (Some(want), None) => format!("ends before {want:?}"),
                (None, Some(found)) => format!("has the extra column {found:?}"),
                (None, None) => String::new(),
            };
            return Err(io_error(
                origin,
                format!(
                    "line 1, column {}: the header {what}; sweep.json lists the columns {}",
                    k + 1,
                    header.join(",")
                ),
            ));
        }
        let np = results.meta.columns.len();
        let nm = METRIC_COLUMNS.len();
        for rec in rd.records() {
            // The csv crate's errors name the record's line (a row with a wrong number of cells).
            let rec = rec.map_err(|e| io_error(origin, e))?;
            let line = rec.position().map_or(0, |p| p.line());
            let bad = |k: usize, what: &str| {
                io_error(
                    origin,
                    format!("line {line}, column {} ({}): {what}", k + 1, header[k]),
                )
            };
            let float = |k: usize| -> Result<Option<f64>, ScenarioError> {
                let s = &rec[k];
                if s.is_empty() {
                    Ok(None)
                } else {
                    s.parse()
                        .map(Some)
                        .map_err(|_| bad(k, &format!("{s:?} is not a number")))
                }
            };
            let index = rec[0]
                .parse()
                .map_err(|_| bad(0, &format!("{:?} is not a sample index", &rec[0])))?;
            let mut values = Vec::with_capacity(np);
            for (k, c) in results.meta.columns.iter().enumerate() {
                let s = &rec[2 + k];
                values.push(match c.kind {
                    _ if s.is_empty() && c.kind != ColumnKind::Text => Cell::Null,
                    ColumnKind::Float => Cell::Float(float(2 + k)?.unwrap_or(f64::NAN)),
                    ColumnKind::Integer => Cell::Integer(
                        s.parse()
                            .map_err(|_| bad(2 + k, &format!("{s:?} is not an integer")))?,
                    ),
                    ColumnKind::Bool => match s {
                        "true" => Cell::Bool(true),
                        "false" => Cell::Bool(false),
                        _ => return Err(bad(2 + k, &format!("{s:?} is not true or false"))),
                    },
                    ColumnKind::Text => Cell::Text(s.to_string()),
                });
            }
            let metrics = (0..nm)
                .map(|k| float(2 + np + k))
                .collect::<Result<Vec<_>, _>>()?;
            let failed = match &rec[2 + np + nm] {
                "true" => true,
                "false" => false,
                s => return Err(bad(2 + np + nm, &format!("{s:?} is not true or false"))),
            };
            let failure = failed.then(|| rec[3 + np + nm].to_string());
            results.rows.push(SampleRow {
                index,
                group: rec[1].to_string(),
                values,
                metrics,
                failure,
            });
        }
        Ok(results)
    }

    /// The rows as Parquet (one row group; parameters and metrics nullable; text as UTF-8).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn parquet_bytes(&self) -> Result<Vec<u8>, parquet::errors::ParquetError> {
        use parquet::basic::{LogicalType, Repetition, Type as Physical};
        use parquet::data_type::{BoolType, ByteArray, ByteArrayType, DoubleType, Int64Type};
        use parquet::file::properties::WriterProperties;
        use parquet::file::writer::SerializedFileWriter;
        use parquet::schema::types::Type;
        use std::sync::Arc;

        #[derive(Clone, Copy)]
        enum Col {
            Index,
            Group,
            Param(usize),
            Metric(usize),
            Failed,
            Failure,
        }
        let field = |name: &str, physical: Physical, required: bool, text: bool| {
            let rep = if required {
                Repetition::REQUIRED
            } else {
                Repetition::OPTIONAL
            };
            let b = Type::primitive_type_builder(name, physical).with_repetition(rep);
            let b = if text {
                b.with_logical_type(Some(LogicalType::String))
            } else {
                b
            };
            b.build().map(Arc::new)
        };
        let mut fields = vec![
            field("index", Physical::INT64, true, false)?,
            field("group", Physical::BYTE_ARRAY, true, true)?,
        ];
        let mut cols = vec![Col::Index, Col::Group];
        for (k, c) in self.meta.columns.iter().enumerate() {
            let (p, text) = match c.kind {
                ColumnKind::Float => (Physical::DOUBLE, false),
                ColumnKind::Integer => (Physical::INT64, false),
                ColumnKind::Bool => (Physical::BOOLEAN, false),
                ColumnKind::Text => (Physical::BYTE_ARRAY, true),
            };
            fields.push(field(&c.name, p, false, text)?);
            cols.push(Col::Param(k));
        }
        for (k, (name, ..)) in METRIC_COLUMNS.iter().enumerate() {
            fields.push(field(name, Physical::DOUBLE, false, false)?);
            cols.push(Col::Metric(k));
        }
        fields.push(field("failed", Physical::BOOLEAN, true, false)?);
        cols.push(Col::Failed);
        fields.push(field("failure", Physical::BYTE_ARRAY, false, true)?);
        cols.push(Col::Failure);
        let schema = Arc::new(
            Type::group_type_builder("sweep")
                .with_fields(fields)
                .build()?,
        );
        let props = Arc::new(
            WriterProperties::builder()
                .set_created_by("quadsim".into())
                .build(),
        );
        let mut buf = Vec::new();
        let mut writer = SerializedFileWriter::new(&mut buf, schema, props)?;
        let mut group = writer.next_row_group()?;
        let mut k = 0;
        while let Some(mut w) = group.next_column()? {
            let col = cols[k];
            k += 1;
            // Values of the present cells and the definition levels (1 present, 0 null).
            let cell = |r: &SampleRow| -> Cell {
                match col {
                    Col::Param(p) => r.values[p].clone(),
                    Col::Metric(m) => r.metrics[m].map_or(Cell::Null, Cell::Float),
                    Col::Failure => r.failure.clone().map_or(Cell::Null, Cell::Text),
                    Col::Index => Cell::Integer(r.index as i64),
                    Col::Group => Cell::Text(r.group.clone()),
                    Col::Failed => Cell::Bool(r.failure.is_some()),
                }
            };
            let cells: Vec<Cell> = self.rows.iter().map(cell).collect();
            let required = matches!(col, Col::Index | Col::Group | Col::Failed);
            let def: Vec<i16> = cells.iter().map(|c| i16::from(*c != Cell::Null)).collect();
            let def = (!required).then_some(def.as_slice());
            let kind = match col {
                Col::Index => ColumnKind::Integer,
                Col::Group | Col::Failure => ColumnKind::Text,
                Col::Failed => ColumnKind::Bool,
                Col::Metric(_) => ColumnKind::Float,
                Col::Param(p) => self.meta.columns[p].kind,
            };
            // The present cells' values (the definition levels mark the empty ones).
            fn present<T>(cells: &[Cell], value: impl Fn(&Cell) -> Option<T>) -> Vec<T> {
                cells.iter().filter_map(value).collect()
            }
            match kind {
                ColumnKind::Float => {
                    let v = present(&cells, |c| match c {
                        Cell::Float(x) => Some(*x),
                        _ => None,
                    });
                    w.typed::<DoubleType>().write_batch(&v, def, None)?;
                }
                ColumnKind::Integer => {
                    let v = present(&cells, |c| match c {
                        Cell::Integer(i) => Some(*i),
                        _ => None,
                    });
                    w.typed::<Int64Type>().write_batch(&v, def, None)?;
                }
                ColumnKind::Bool => {
                    let v = present(&cells, |c| match c {
                        Cell::Bool(b) => Some(*b),
                        _ => None,
                    });
                    w.typed::<BoolType>().write_batch(&v, def, None)?;
                }
                ColumnKind::Text => {
                    let v = present(&cells, |c| match c {
                        Cell::Text(t) => Some(ByteArray::from(t.as_str())),
                        _ => None,
                    });
                    w.typed::<ByteArrayType>().write_batch(&v, def, None)?;
                }
            }
            w.close()?;
        }
        group.close()?;
        writer.close()?;
        Ok(buf)
    }

    /// The summary of every group.
    pub fn summary(&self) -> Summary {
        let mut groups: Vec<GroupSummary> = Vec::new();
        let mut order: Vec<&str> = Vec::new();
        for r in &self.rows {
            if !order.contains(&r.group.as_str()) {
                order.push(&r.group);
            }
        }
        for g in order {
            let rows: Vec<&SampleRow> = self.rows.iter().filter(|r| r.group == g).collect();
            let failed = rows.iter().filter(|r| r.failure.is_some()).count() as u64;
            let ok: Vec<&&SampleRow> = rows.iter().filter(|r| r.failure.is_none()).collect();
            let metrics = SUMMARY_METRICS
                .iter()
                .map(|name| {
                    let mut v: Vec<f64> = ok
                        .iter()
                        .filter_map(|r| r.metric(name))
                        .filter(|x| !x.is_nan())
                        .collect();
                    v.sort_by(f64::total_cmp);
                    let stats = MetricSummary {
                        n: v.len() as u64,
                        median: quantile(&v, 0.5),
                        p5: quantile(&v, 0.05),
                        p95: quantile(&v, 0.95),
                        worst: v.last().copied(),
                    };
                    (name.to_string(), stats)
                })
                .collect();
            let succeeded = rows
                .iter()
                .filter(|r| r.metric("success") == Some(1.0))
                .count();
            groups.push(GroupSummary {
                group: g.to_string(),
                samples: rows.len() as u64,
                failed,
                failure_rate: failed as f64 / rows.len().max(1) as f64,
                success_rate: succeeded as f64 / rows.len().max(1) as f64,
                metrics,
            });
        }
        Summary {
            name: self.meta.name.clone(),
            group_by: self.meta.group_by.clone(),
            total: self.meta.total,
            done: self.rows.len() as u64,
            complete: self.meta.complete,
            groups,
        }
    }

    /// Writes the CSV, the Parquet file, the summary and the metadata into `dir` (each atomically).
    pub fn write_to(&self, dir: &Path) -> Result<(), ScenarioError> {
        let write = |name: &str, bytes: &[u8]| {
            let path = dir.join(name);
            crate::atomic_file::write_bytes_atomic(&path, bytes).map_err(|e| io_error(&path, e))
        };
        let mut csv = Vec::new();
        self.write_csv(&mut csv)
            .map_err(|e| io_error(&dir.join(CSV_FILE), e))?;
        write(CSV_FILE, &csv)?;
        // Parquet is written natively (the browser only reads results folders).
        #[cfg(not(target_arch = "wasm32"))]
        {
            let parquet = self
                .parquet_bytes()
                .map_err(|e| io_error(&dir.join(PARQUET_FILE), e))?;
            write(PARQUET_FILE, &parquet)?;
        }
        let summary = serde_json::to_string_pretty(&self.summary())
            .map_err(|e| io_error(&dir.join(SUMMARY_FILE), e))?;
        write(SUMMARY_FILE, summary.as_bytes())?;
        // The metadata last: a folder whose sweep.json says `complete` has all its files.
        let meta = serde_json::to_string_pretty(&self.meta)
            .map_err(|e| io_error(&dir.join(META_FILE), e))?;
        write(META_FILE, meta.as_bytes())
    }

    /// Reads a results folder written by [`Results::write_to`].
    pub fn read_from(dir: &Path) -> Result<Self, ScenarioError> {
        use crate::input_file::{
            MAX_SCENARIO_FILE_BYTES, MAX_SWEEP_RESULTS_FILE_BYTES, read_text_limited,
        };
        let meta_path = dir.join(META_FILE);
        let text = read_text_limited(&meta_path, MAX_SCENARIO_FILE_BYTES, "sweep metadata file")?;
        let meta: ResultsMeta = serde_json::from_str(&text).map_err(|e| io_error(&meta_path, e))?;
        let csv_path = dir.join(CSV_FILE);
        let text = read_text_limited(
            &csv_path,
            MAX_SWEEP_RESULTS_FILE_BYTES,
            "sweep results file",
        )?;
        Self::read_csv(meta, &text, &csv_path)
    }
}

/// The `p`-quantile of sorted values, interpolating linearly between order statistics (numpy's
/// default, Hyndman and Fan's type 7).
pub fn quantile(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 {
        return None;
    }
    let h = (n - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// One metric over a group's successful samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricSummary {
    /// Samples that have the metric.
    pub n: u64,
    /// Median.
    pub median: Option<f64>,
    /// 5th percentile.
    pub p5: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// Largest value.
    pub worst: Option<f64>,
}

/// One group's summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// The group's value.
    pub group: String,
    /// Samples.
    pub samples: u64,
    /// Failed samples.
    pub failed: u64,
    /// failed / samples.
    pub failure_rate: f64,
    /// The fraction of the samples that succeeded (`success`: the horizon reached within the
    /// limits, the whole run's RMS error below `run.success_rms`).
    #[serde(default)]
    pub success_rate: f64,
    /// The metrics of [`SUMMARY_METRICS`] over the successful samples.
    pub metrics: Vec<(String, MetricSummary)>,
}

/// The summary of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The sweep's name.
    pub name: String,
    /// The grouping field.
    pub group_by: Option<String>,
    /// Samples in the sweep.
    pub total: u64,
    /// Samples with a row.
    pub done: u64,
    /// Whether every sample of the slice ran.
    pub complete: bool,
    /// The groups in the order they first appear.
    pub groups: Vec<GroupSummary>,
}

impl Summary {
    /// The printed table: per group, samples, failure rate and the steady RMS error and max error
    /// as median [p5, p95] and worst, in mm.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{}: {} of {} samples{}\n",
            self.name,
            self.done,
            self.total,
            if self.complete { "" } else { " (incomplete)" }
        );
        s += &format!(
            "{:<14} {:>7} {:>8}  {:>30}  {:>30}  {:>14}\n",
            self.group_by.as_deref().unwrap_or("group"),
            "samples",
            "failed",
            "steady RMS mm: median [p5, p95]",
            "steady max mm: median [p5, p95]",
            "worst RMS / max"
        );
        let mm = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{:.1}", 1e3 * x));
        for g in &self.groups {
            let m = |name: &str| {
                g.metrics
                    .iter()
                    .find(|(n, _)| n == name)
                    .map(|(_, m)| m.clone())
            };
            let cell = |name: &str| {
                m(name).map_or("-".into(), |m| {
                    format!("{} [{}, {}]", mm(m.median), mm(m.p5), mm(m.p95))
                })
            };
            let worst = format!(
                "{} / {}",
                mm(m("steady_rms").and_then(|m| m.worst)),
                mm(m("steady_max_error").and_then(|m| m.worst))
            );
            s += &format!(
                "{:<14} {:>7} {:>7.1}%  {:>30}  {:>30}  {:>14}\n",
                g.group,
                g.samples,
                100.0 * g.failure_rate,
                cell("steady_rms"),
                cell("steady_max_error"),
                worst
            );
            if let Some(e) = m("w_c1_band_entry").filter(|e| e.n > 0) {
                let t = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.1}"));
                s += &format!(
                    "{:<14} W_c1 in the 1 % band from: median {} s [p5 {}, p95 {}], worst {} s; never: {}\n",
                    "",
                    t(e.median),
                    t(e.p5),
                    t(e.p95),
                    t(e.worst),
                    g.samples - g.failed - e.n
                );
            }
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Results with a column of every type, a failure, empty cells and text that needs quoting.
    fn results() -> Results {
        let column = |name: &str, kind| Column {
            name: name.into(),
            kind,
        };
        let metrics = |x: f64| {
            (0..METRIC_COLUMNS.len())
                .map(|k| (k != 9).then_some(x * (k + 1) as f64))
                .collect::<Vec<_>>()
        };
        let mut failed = vec![None; METRIC_COLUMNS.len()];
        failed[METRIC_COLUMNS.len() - 1] = Some(1.25);
        // The group column is one of the parameter columns.
        let kind_path = crate::scenario::Scenario::builtin("paper-tracking")
            .ok()
            .and_then(|s| s.path_of(&crate::control::KIND))
            .expect("the controller kind's path");
        let kind_column = column(&kind_path, ColumnKind::Text);
        Results {
            meta: ResultsMeta {
                format: 1,
                name: "t".into(),
                fingerprint: "f".into(),
                total: 3,
                shard: None,
                group_by: Some(kind_column.name.clone()),
                columns: vec![
                    column("mismatch.mass", ColumnKind::Float),
                    column("seed", ColumnKind::Integer),
                    kind_column,
                    column("observers.enabled", ColumnKind::Bool),
                ],
                done: 3,
                failed: 1,
                complete: true,
            },
            rows: vec![
                SampleRow {
                    index: 0,
                    group: "adp".into(),
                    values: vec![
                        Cell::Float(1.0 / 3.0),
                        Cell::Integer(-7),
                        Cell::Text("adp".into()),
                        Cell::Bool(true),
                    ],
                    metrics: metrics(0.1),
                    failure: None,
                },
                SampleRow {
                    index: 1,
                    group: "pd".into(),
                    values: vec![
                        Cell::Float(0.5),
                        Cell::Null,
                        Cell::Text("pd".into()),
                        Cell::Bool(false),
                    ],
                    metrics: metrics(std::f64::consts::PI),
                    failure: None,
                },
                SampleRow {
                    index: 2,
                    group: "adp".into(),
                    values: vec![
                        Cell::Null,
                        Cell::Null,
                        Cell::Text(String::new()),
                        Cell::Null,
                    ],
                    metrics: failed,
                    failure: Some("diverged: |x| > 100 m, \"quoted\", at t = 1.25 s".into()),
                },
            ],
        }
    }

    fn csv_text(r: &Results) -> String {
        let mut buf = Vec::new();
        r.write_csv(&mut buf).expect("written");
        String::from_utf8(buf).expect("UTF-8")
    }

    /// What the writer writes, the reader reads back: every cell, to the bit.
    #[test]
    fn the_csv_reads_back_what_was_written() {
        let r = results();
        let back = Results::read_csv(r.meta.clone(), &csv_text(&r), Path::new("results.csv"))
            .expect("reads");
        assert_eq!(back, r);
        assert_eq!(back.summary(), r.summary());
    }

    /// A malformed file is refused with its line and the column of the bad cell, never a panic.
    #[test]
    fn a_malformed_csv_names_the_line_and_column() {
        let r = results();
        let text = csv_text(&r);
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        // Line 3 (sample 1): its mass is not a number.
        lines[2] = lines[2].replacen(",0.5,", ",heavy,", 1);
        let e = Results::read_csv(r.meta.clone(), &lines.join("\n"), Path::new("results.csv"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("line 3") && e.contains("column 3 (mismatch.mass)") && e.contains("heavy"),
            "{e}"
        );
        // A row with a cell too few: the line is named.
        let mut short = text.lines().map(str::to_string).collect::<Vec<_>>();
        short[2] = short[2].rsplit_once(',').expect("cells").0.to_string();
        let e = Results::read_csv(r.meta.clone(), &short.join("\n"), Path::new("results.csv"))
            .expect_err("refused")
            .to_string();
        assert!(e.contains("line: 3"), "{e}");
        // A header that is not sweep.json's columns.
        let e = Results::read_csv(
            r.meta.clone(),
            &text.replacen("seed", "sead", 1),
            Path::new("results.csv"),
        )
        .expect_err("refused")
        .to_string();
        assert!(
            e.contains("line 1, column 4") && e.contains("\"sead\""),
            "{e}"
        );
        // Not CSV at all, and an empty file.
        for junk in ["\u{0}\u{1}garbage", ""] {
            assert!(Results::read_csv(r.meta.clone(), junk, Path::new("x.csv")).is_err());
        }
    }
}
