//! Export of recordings (CSV) and metrics (JSON). Works on any `std::io::Write`, so the browser can
//! export to memory and download.

use std::io::Write;

use crate::sim::Metrics;
use crate::telemetry::{ATTITUDE_BASIS_LEN, Recording, Sample};

/// The CSV header: one column per scalar of a [`Sample`].
pub fn csv_header() -> String {
    let mut cols: Vec<String> = vec!["t".into()];
    let v3 = |cols: &mut Vec<String>, name: &str, axes: [&str; 3]| {
        for a in axes {
            cols.push(format!("{name}_{a}"));
        }
    };
    v3(&mut cols, "pos", ["x", "y", "z"]);
    v3(&mut cols, "vel", ["x", "y", "z"]);
    v3(&mut cols, "att", ["phi", "theta", "psi"]);
    v3(&mut cols, "rate", ["p", "q", "r"]);
    v3(&mut cols, "pos_ref", ["x", "y", "z"]);
    v3(&mut cols, "vel_ref", ["x", "y", "z"]);
    v3(&mut cols, "att_ref", ["phi", "theta", "psi"]);
    v3(&mut cols, "rate_ref", ["p", "q", "r"]);
    for n in ["ex", "ey", "ez", "evx", "evy", "evz"] {
        cols.push(format!("e1_{n}"));
    }
    for n in ["ephi", "etheta", "epsi", "ep", "eq", "er"] {
        cols.push(format!("e2_{n}"));
    }
    v3(&mut cols, "d_p", ["x", "y", "z"]);
    v3(&mut cols, "d_p_hat", ["x", "y", "z"]);
    v3(&mut cols, "d_a", ["x", "y", "z"]);
    v3(&mut cols, "d_a_hat", ["x", "y", "z"]);
    for k in 1..=9 {
        cols.push(format!("w_c1_{k}"));
    }
    for k in 1..=ATTITUDE_BASIS_LEN {
        cols.push(format!("w_c2_{k}"));
    }
    for k in 1..=4 {
        cols.push(format!("pwm_cmd_{k}"));
    }
    for k in 1..=4 {
        cols.push(format!("pwm_{k}"));
    }
    cols.push("thrust".into());
    v3(&mut cols, "torque", ["x", "y", "z"]);
    v3(&mut cols, "force", ["x", "y", "z"]);
    cols.push("hjb_1".into());
    cols.push("hjb_2".into());
    cols.push("pi_1".into());
    cols.push("pi_2".into());
    for k in 1..=4 {
        cols.push(format!("sat_{k}"));
    }
    cols.push("probing".into());
    cols.join(",")
}

fn csv_row(s: &Sample, out: &mut String) {
    use std::fmt::Write as _;
    out.clear();
    let mut push = |v: f64| {
        let _ = write!(out, "{v},");
    };
    push(s.t);
    for a in [
        s.position,
        s.velocity,
        s.attitude,
        s.body_rates,
        s.position_ref,
        s.velocity_ref,
        s.attitude_ref,
        s.body_rates_ref,
    ] {
        a.iter().for_each(|v| push(*v));
    }
    s.e1.iter().chain(&s.e2).for_each(|v| push(*v));
    for a in [s.d_p, s.d_p_hat, s.d_a, s.d_a_hat] {
        a.iter().for_each(|v| push(*v));
    }
    s.w_c1.iter().chain(&s.w_c2).for_each(|v| push(*v));
    s.pwm_cmd.iter().chain(&s.pwm).for_each(|v| push(*v));
    push(s.thrust);
    s.torque.iter().chain(&s.force_world).for_each(|v| push(*v));
    s.hjb_residual.iter().for_each(|v| push(*v));
    for b in s
        .pi_flag
        .iter()
        .chain(&s.saturated)
        .chain(std::iter::once(&s.probing))
    {
        push(*b as u8 as f64);
    }
    out.pop();
}

/// Writes the recording as CSV (header plus one row per sample).
pub fn write_csv(rec: &Recording, w: &mut impl Write) -> std::io::Result<()> {
    writeln!(w, "{}", csv_header())?;
    let mut line = String::new();
    for s in &rec.samples {
        csv_row(s, &mut line);
        writeln!(w, "{line}")?;
    }
    Ok(())
}

/// The metrics as pretty JSON.
pub fn metrics_json(m: &Metrics) -> String {
    serde_json::to_string_pretty(m).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// A problem reading a recording CSV.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CsvError {
    /// The header is not the one [`write_csv`] writes.
    #[error("line 1: not a quadsim recording: {0}")]
    Header(String),
    /// A cell that is not a number, or a row of the wrong length.
    #[error("line {line}, column {column}: {message}")]
    Cell {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// More rows than a recording may hold.
    #[error("more than {0} rows")]
    TooLong(usize),
}

/// Most rows [`read_csv`] accepts (an hour at 100 Hz is 360,000).
pub const MAX_CSV_ROWS: usize = 2_000_000;

/// Reads a recording written by [`write_csv`] (the same columns in the same order) back.
pub fn read_csv(text: &str) -> Result<Recording, CsvError> {
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("").trim_end_matches('\r');
    let expected = csv_header();
    if header != expected {
        let found: Vec<&str> = header.split(',').collect();
        let first_bad = expected
            .split(',')
            .enumerate()
            .find(|(k, name)| found.get(*k) != Some(name))
            .map(|(k, name)| format!("column {} should be `{name}`", k + 1))
            .unwrap_or_else(|| {
                format!(
                    "{} columns, expected {}",
                    found.len(),
                    expected.split(',').count()
                )
            });
        return Err(CsvError::Header(first_bad));
    }
    let columns = expected.split(',').count();
    let mut rec = Recording::default();
    let mut values = Vec::with_capacity(columns);
    for (k, line) in lines.enumerate() {
        let line_no = k + 2;
        let line = line.trim_end_matches('\r');
        if line.is_empty() {
            continue;
        }
        if rec.samples.len() >= MAX_CSV_ROWS {
            return Err(CsvError::TooLong(MAX_CSV_ROWS));
        }
        values.clear();
        for (c, cell) in line.split(',').enumerate() {
            let v: f64 = cell.trim().parse().map_err(|_| CsvError::Cell {
                line: line_no,
                column: c + 1,
                message: format!("`{cell}` is not a number"),
            })?;
            values.push(v);
        }
        if values.len() != columns {
            return Err(CsvError::Cell {
                line: line_no,
                column: values.len().min(columns) + 1,
                message: format!("{} values, expected {columns}", values.len()),
            });
        }
        rec.samples.push(sample_from_row(&values));
    }
    Ok(rec)
}

fn sample_from_row(v: &[f64]) -> Sample {
    let mut it = v.iter().copied();
    let mut next = || it.next().unwrap_or(f64::NAN);
    let mut s = Sample {
        t: next(),
        ..Default::default()
    };
    let v3 = |next: &mut dyn FnMut() -> f64| [next(), next(), next()];
    s.position = v3(&mut next);
    s.velocity = v3(&mut next);
    s.attitude = v3(&mut next);
    s.body_rates = v3(&mut next);
    s.position_ref = v3(&mut next);
    s.velocity_ref = v3(&mut next);
    s.attitude_ref = v3(&mut next);
    s.body_rates_ref = v3(&mut next);
    s.e1.iter_mut()
        .chain(s.e2.iter_mut())
        .for_each(|x| *x = next());
    s.d_p = v3(&mut next);
    s.d_p_hat = v3(&mut next);
    s.d_a = v3(&mut next);
    s.d_a_hat = v3(&mut next);
    s.w_c1
        .iter_mut()
        .chain(s.w_c2.iter_mut())
        .for_each(|x| *x = next());
    s.pwm_cmd
        .iter_mut()
        .chain(s.pwm.iter_mut())
        .for_each(|x| *x = next());
    s.thrust = next();
    s.torque = v3(&mut next);
    s.force_world = v3(&mut next);
    s.hjb_residual = [next(), next()];
    s.pi_flag = [next() != 0.0, next() != 0.0];
    for b in s.saturated.iter_mut() {
        *b = next() != 0.0;
    }
    s.probing = next() != 0.0;
    s
}
