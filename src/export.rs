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
