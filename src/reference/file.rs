//! A planner's path from a file: `[reference] kind = "file"`, `path = "plan.csv"`, rows of
//! `t, x, y, z[, yaw]` (s, m, rad; world frame, z up), interpolated by a natural cubic spline per
//! axis. The spline passes through every row and is continuous to its second derivative, so the
//! controllers get a velocity and an acceleration that are the derivatives of the position they
//! track. Before the first row the path holds the first position at rest; after the last it holds
//! the last.
//!
//! The file is read when a run starts (`Scenario::flown_reference`), relative to the scenario's
//! folder (or from the built-in assets), as the weights file is; `builtin:figure-eight` is the
//! one quadsim ships (`assets/paths/`). Blank lines, lines starting with `#` and one header line
//! are skipped. Without `yaw` the yaw settings apply.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

use super::{Reference, ReferenceKind, ReferenceSample, YawProfile, describe_yaw};
use crate::settings::{Describe, Setting, Visitor};

/// A path read from a CSV file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilePath {
    /// The CSV file of `t, x, y, z[, yaw]` rows, relative to the scenario's folder.
    pub path: String,
    /// Desired yaw when the file gives none.
    pub yaw: YawProfile,
    /// The splines of the file's rows, once read (`Scenario::flown_reference`).
    #[serde(skip)]
    pub splines: Option<Arc<Splines>>,
}

impl Default for FilePath {
    fn default() -> Self {
        Self {
            path: "builtin:figure-eight".into(),
            yaw: YawProfile {
                value: 0.0,
                rate: 0.0,
            },
            splines: None,
        }
    }
}

impl PartialEq for FilePath {
    /// The same file and yaw settings (and the same rows, once read).
    fn eq(&self, other: &Self) -> bool {
        self.path == other.path
            && self.yaw == other.yaw
            && match (&self.splines, &other.splines) {
                (Some(a), Some(b)) => a == b,
                _ => true,
            }
    }
}

/// A natural cubic spline through `(t_i, y_i)`: its knots, values and second derivatives M_i.
#[derive(Clone, Debug, PartialEq)]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl Spline {
    /// The natural cubic spline (M_0 = M_n = 0) through the points: the tridiagonal system
    /// `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1})`, d_i the
    /// slope of interval i, solved by the Thomas algorithm. `t` increasing, at least two points.
    pub fn natural(t: &[f64], y: &[f64]) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n > 2 {
            let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / h[i]).collect();
            // Unknowns M_1 .. M_{n-2}.
            let k = n - 2;
            let mut diag: Vec<f64> = (1..=k).map(|i| 2.0 * (h[i - 1] + h[i])).collect();
            let mut rhs: Vec<f64> = (1..=k).map(|i| 6.0 * (d[i] - d[i - 1])).collect();
            for j in 1..k {
                let w = h[j] / diag[j - 1];
                diag[j] -= w * h[j];
                rhs[j] -= w * rhs[j - 1];
            }
            m[k] = rhs[k - 1] / diag[k - 1];
            for j in (0..k - 1).rev() {
                m[j + 1] = (rhs[j] - h[j + 1] * m[j + 2]) / diag[j];
            }
        }
        Self {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    /// Value, first and second derivative at `t` (held before the first and after the last knot).
    pub fn at(&self, t: f64) -> [f64; 3] {
        let last = self.t.len() - 1;
        if t <= self.t[0] {
            return [self.y[0], 0.0, 0.0];
        }
        if t >= self.t[last] {
            return [self.y[last], 0.0, 0.0];
        }
        let i = self.t.partition_point(|&ti| ti <= t) - 1;
        let (t0, t1) = (self.t[i], self.t[i + 1]);
        let h = t1 - t0;
        let (a, b) = (t1 - t, t - t0);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let c0 = self.y[i] / h - m0 * h / 6.0;
        let c1 = self.y[i + 1] / h - m1 * h / 6.0;
        [
            m0 * a * a * a / (6.0 * h) + m1 * b * b * b / (6.0 * h) + c0 * a + c1 * b,
            -m0 * a * a / (2.0 * h) + m1 * b * b / (2.0 * h) - c0 + c1,
            (m0 * a + m1 * b) / h,
        ]
    }
}

/// The splines of a file's columns: x, y, z and, when the file has it, yaw.
#[derive(Clone, Debug, PartialEq)]
pub struct Splines {
    /// One spline per column after t.
    pub axes: Vec<Spline>,
}

/// Why a file's text makes no path: the line (1-based) and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct FileError {
    /// The line, 0 for the file as a whole.
    pub line: usize,
    /// What is wrong, and what is allowed.
    pub reason: String,
}

impl Splines {
    /// Parses `t, x, y, z[, yaw]` rows (commas or white space between numbers) and fits them.
    pub fn from_csv(text: &str) -> Result<Self, FileError> {
        let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
        let mut header_seen = false;
        for (k, raw) in text.lines().enumerate() {
            let line = raw.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|f| !f.is_empty())
                .collect();
            let numbers: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
            match numbers {
                Ok(v) => rows.push((k + 1, v)),
                Err(_) if rows.is_empty() && !header_seen => header_seen = true,
                Err(_) => {
                    return Err(FileError {
                        line: k + 1,
                        reason: format!("\"{line}\" is not a row of numbers t, x, y, z[, yaw]"),
                    });
                }
            }
        }
        let Some((_, first)) = rows.first() else {
            return Err(FileError {
                line: 0,
                reason: "no rows: at least two rows of t, x, y, z[, yaw] are needed".into(),
            });
        };
        let columns = first.len();
        if columns != 4 && columns != 5 {
            return Err(FileError {
                line: rows[0].0,
                reason: format!("{columns} columns: a row is t, x, y, z or t, x, y, z, yaw"),
            });
        }
        if rows.len() < 2 {
            return Err(FileError {
                line: 0,
                reason: "one row: at least two are needed".into(),
            });
        }
        for (i, (line, row)) in rows.iter().enumerate() {
            if row.len() != columns {
                return Err(FileError {
                    line: *line,
                    reason: format!(
                        "{} columns where the first row has {columns}",
                        row.len()
                    ),
                });
            }
            if let Some(bad) = row.iter().find(|v| !v.is_finite() || v.abs() > 1e6) {
                return Err(FileError {
                    line: *line,
                    reason: format!("{bad} is not a finite number within ±1e6"),
                });
            }
            if i > 0 && row[0] <= rows[i - 1].1[0] {
                return Err(FileError {
                    line: *line,
                    reason: format!(
                        "t = {} does not increase (the row before has t = {})",
                        row[0],
                        rows[i - 1].1[0]
                    ),
                });
            }
        }
        let t: Vec<f64> = rows.iter().map(|(_, r)| r[0]).collect();
        let axes = (1..columns)
            .map(|c| {
                let y: Vec<f64> = rows.iter().map(|(_, r)| r[c]).collect();
                Spline::natural(&t, &y)
            })
            .collect();
        Ok(Self { axes })
    }
}

impl Reference for FilePath {
    fn sample(&self, t: f64) -> ReferenceSample {
        let mut out = self.yaw.sample(t);
        // Not read (a run reads it first; the tuning panel's preview may not): hold the origin.
        let Some(s) = &self.splines else {
            return out;
        };
        for axis in 0..3 {
            let [p, v, a] = s.axes[axis].at(t);
            out.position[axis] = p;
            out.velocity[axis] = v;
            out.acceleration[axis] = a;
        }
        if let Some(yaw) = s.axes.get(3) {
            let [y, yr, ya] = yaw.at(t);
            out.yaw = y;
            out.yaw_rate = yr;
            out.yaw_accel = ya;
        }
        out
    }
}

impl ReferenceKind for FilePath {
    fn yaw(&self) -> &YawProfile {
        &self.yaw
    }
}

impl Describe for FilePath {
    fn describe(&mut self, v: &mut dyn Visitor) {
        const PATH: Setting = Setting::new(
            "path",
            "path file",
            "CSV of t, x, y, z[, yaw] rows (s, m, rad), relative to the scenario's folder (builtin:figure-eight: the one shipped); a natural cubic spline through them",
        )
        .reset();
        v.text(&PATH, &mut self.path);
        describe_yaw(&mut self.yaw, v);
    }
}
