//! Export of recordings (CSV) and metrics (JSON). Works on any `std::io::Write`, so the browser can
//! export to memory and download. The CSV syntax (separators, line ends, quoting, blank lines,
//! line numbers) is the `csv` crate's; this module maps a [`Sample`] to a row of numbers and back.

use std::io::Write;

use crate::sim::Metrics;
use crate::telemetry::{ATTITUDE_BASIS_LEN, Recording, Sample};

/// The CSV column names (the header): one column per scalar of a [`Sample`], in the order
/// [`write_csv`] writes them.
pub fn csv_columns() -> Vec<String> {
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
    cols
}

/// The row of a sample: every scalar as a number, flags as 0 or 1, in [`csv_columns`] order.
fn sample_values(s: &Sample, out: &mut Vec<f64>) {
    out.clear();
    out.push(s.t);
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
        out.extend(a);
    }
    out.extend(s.e1.iter().chain(&s.e2));
    for a in [s.d_p, s.d_p_hat, s.d_a, s.d_a_hat] {
        out.extend(a);
    }
    out.extend(s.w_c1.iter().chain(&s.w_c2));
    out.extend(s.pwm_cmd.iter().chain(&s.pwm));
    out.push(s.thrust);
    out.extend(s.torque.iter().chain(&s.force_world));
    out.extend(s.hjb_residual);
    for b in s
        .pi_flag
        .iter()
        .chain(&s.saturated)
        .chain(std::iter::once(&s.probing))
    {
        out.push(f64::from(u8::from(*b)));
    }
}

/// Writes the recording as CSV (header plus one row per sample). Numbers are written in Rust's
/// shortest round-trip form (`{}`), so [`read_csv`] gives back the very same bits.
pub fn write_csv(rec: &Recording, w: &mut impl Write) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut writer = csv::Writer::from_writer(w);
    writer.write_record(csv_columns())?;
    let mut values = Vec::new();
    let mut cell = String::new();
    for s in &rec.samples {
        sample_values(s, &mut values);
        for v in &values {
            cell.clear();
            let _ = write!(cell, "{v}");
            writer.write_field(&cell)?;
        }
        // An empty record ends the row the fields above began.
        writer.write_record(std::iter::empty::<&[u8]>())?;
    }
    writer.flush()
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

/// Reads a recording written by [`write_csv`] (the same columns in the same order) back. Blank
/// lines are skipped; a cell may be quoted (as a spreadsheet may save it) and have spaces around
/// its number.
pub fn read_csv(text: &str) -> Result<Recording, CsvError> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        // Rows of the wrong length are reported below, with the line and what was expected.
        .flexible(true)
        .from_reader(text.as_bytes());
    let mut record = csv::StringRecord::new();
    let expected = csv_columns();
    let header_read = reader.read_record(&mut record).map_err(syntax_error)?;
    let found: Vec<&str> = if header_read {
        record.iter().collect()
    } else {
        vec![""]
    };
    if found != expected {
        let first_bad = expected
            .iter()
            .enumerate()
            .find(|(k, name)| found.get(*k) != Some(&name.as_str()))
            .map(|(k, name)| format!("column {} should be `{name}`", k + 1))
            .unwrap_or_else(|| format!("{} columns, expected {}", found.len(), expected.len()));
        return Err(CsvError::Header(first_bad));
    }
    let columns = expected.len();
    let mut rec = Recording::default();
    let mut values = Vec::with_capacity(columns);
    while reader.read_record(&mut record).map_err(syntax_error)? {
        let line_no = record_line(text, &record);
        if rec.samples.len() >= MAX_CSV_ROWS {
            return Err(CsvError::TooLong(MAX_CSV_ROWS));
        }
        values.clear();
        for (c, cell) in record.iter().enumerate() {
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

/// The 1-based line a record of `text` starts on, as an editor numbers it. The reader's position
/// of a record is where it began looking for it, before any blank lines it skipped; those are
/// counted here.
fn record_line(text: &str, record: &csv::StringRecord) -> usize {
    let Some(position) = record.position() else {
        return 0;
    };
    let line = usize::try_from(position.line()).unwrap_or(usize::MAX);
    let skipped = usize::try_from(position.byte())
        .ok()
        .and_then(|start| text.get(start..))
        .map_or(0, |rest| {
            rest.bytes()
                .take_while(|b| matches!(b, b'\r' | b'\n'))
                .filter(|&b| b == b'\n')
                .count()
        });
    line.saturating_add(skipped)
}

/// A CSV syntax error (the text is a `&str`, so neither I/O nor UTF-8 can fail) at its line.
fn syntax_error(e: csv::Error) -> CsvError {
    let line = e
        .position()
        .map_or(0, |p| usize::try_from(p.line()).unwrap_or(usize::MAX));
    CsvError::Cell {
        line,
        column: 1,
        message: e.to_string(),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn two_samples() -> Recording {
        let mut a = Sample {
            t: 0.1,
            thrust: 17.5,
            probing: true,
            ..Default::default()
        };
        a.position = [1.0e-7, -0.25, f64::MAX];
        a.saturated[2] = true;
        let b = Sample { t: 0.2, ..a };
        Recording {
            samples: vec![a, b],
        }
    }

    fn written(rec: &Recording) -> String {
        let mut buf = Vec::new();
        write_csv(rec, &mut buf).expect("writing to memory");
        String::from_utf8(buf).expect("the CSV is UTF-8")
    }

    #[test]
    fn one_line_per_sample_under_the_header() {
        let rec = two_samples();
        let text = written(&rec);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], csv_columns().join(","));
        let columns = csv_columns().len();
        assert!(lines[1..].iter().all(|l| l.split(',').count() == columns));
        assert!(lines[1].starts_with("0.1,0.0000001,-0.25,"), "{}", lines[1]);
        assert_eq!(read_csv(&text).expect("reads back"), rec);
    }

    #[test]
    fn blank_lines_crlf_and_quoted_cells_are_read() {
        let rec = two_samples();
        let text = written(&rec).replace('\n', "\r\n\r\n");
        let quoted = text.replacen("0.1,", "\" 0.1 \",", 1);
        assert_eq!(read_csv(&quoted).expect("reads back"), rec);
    }

    #[test]
    fn errors_name_the_line_the_text_has() {
        let text = written(&two_samples());
        let mut lines: Vec<&str> = text.lines().collect();
        // A blank line before the bad row: the reported line is the one an editor shows.
        lines.insert(2, "");
        lines[3] = "0.2,1,x";
        let e = read_csv(&lines.join("\n")).expect_err("bad cell");
        assert_eq!(
            e,
            CsvError::Cell {
                line: 4,
                column: 3,
                message: "`x` is not a number".into()
            }
        );
        lines[3] = "0.2,1";
        let e = read_csv(&lines.join("\n"))
            .expect_err("short row")
            .to_string();
        assert!(
            e.starts_with("line 4, column 3: 2 values, expected "),
            "{e}"
        );
        let e = read_csv("t,pos_x,oops\n")
            .expect_err("bad header")
            .to_string();
        assert_eq!(
            e,
            "line 1: not a quadsim recording: column 3 should be `pos_y`"
        );
    }
}
