//! The waypoint reference (`kind = "waypoints"`) against an independent solution of the same
//! minimisation: here the minimum-snap (and minimum-jerk) problem is set up as the KKT system of
//! the integral of the squared derivative over each segment's physical time, with only the
//! positions, the rest at both ends and continuity to derivative r - 1 imposed, so the optimiser
//! itself has to find the higher continuity that quadsim's square system assumes. The two agree
//! at 1000 instants; the path passes through every waypoint at its time; its velocity and
//! acceleration are the finite differences of its position; bad waypoints are refused by field.

use nalgebra::{DMatrix, DVector};
use quadsim::reference::{Reference, ReferenceSpec};
use quadsim::scenario::Scenario;

const POINTS: [[f64; 3]; 5] = [
    [0.0, 0.0, 1.0],
    [1.0, 0.5, 1.5],
    [2.0, -0.5, 1.0],
    [1.0, -1.0, 2.0],
    [0.0, 0.0, 1.0],
];
const TIMES: [f64; 5] = [0.0, 2.0, 3.5, 6.0, 7.0];

/// A scenario flying the waypoints with the given extra `[reference]` lines.
fn scenario(extra: &str) -> Result<Scenario, String> {
    let points: Vec<String> = POINTS
        .iter()
        .map(|p| format!("[{}, {}, {}]", p[0], p[1], p[2]))
        .collect();
    let text = format!(
        "name = \"waypoints\"\n[run]\nduration = 8.0\n[reference]\nkind = \"waypoints\"\n\
         points = [{}]\n{extra}\n",
        points.join(", ")
    );
    Scenario::from_toml_str(&text, "test").map_err(|e| e.to_string())
}

fn falling(k: usize, j: usize) -> f64 {
    ((k - j + 1)..=k).map(|m| m as f64).product()
}

/// `d^j/dt^j t^k` at `t`.
fn d(k: usize, j: usize, t: f64) -> f64 {
    if j > k {
        0.0
    } else {
        falling(k, j) * t.powi((k - j) as i32)
    }
}

/// The coefficients (per segment, in its own time t in [0, T_i], degree 2r - 1) minimising the
/// integral of the squared r-th derivative, by the KKT system of the equality-constrained
/// quadratic programme.
fn kkt_solution(values: &[f64], durations: &[f64], r: usize) -> Vec<f64> {
    let m = durations.len();
    let c = 2 * r;
    let n = c * m;
    // The cost's Hessian: integral over [0, T] of d^r t^k d^r t^l.
    let mut h = DMatrix::<f64>::zeros(n, n);
    for (i, &t) in durations.iter().enumerate() {
        for k in r..c {
            for l in r..c {
                let p = (k + l - 2 * r + 1) as f64;
                h[(i * c + k, i * c + l)] = falling(k, r) * falling(l, r) * t.powf(p) / p;
            }
        }
    }
    let mut rows: Vec<(Vec<(usize, f64)>, f64)> = Vec::new();
    for i in 0..m {
        rows.push((
            (0..c).map(|k| (i * c + k, d(k, 0, 0.0))).collect(),
            values[i],
        ));
        rows.push((
            (0..c).map(|k| (i * c + k, d(k, 0, durations[i]))).collect(),
            values[i + 1],
        ));
    }
    for j in 1..r {
        rows.push(((0..c).map(|k| (k, d(k, j, 0.0))).collect(), 0.0));
        let last = m - 1;
        rows.push((
            (0..c)
                .map(|k| (last * c + k, d(k, j, durations[last])))
                .collect(),
            0.0,
        ));
    }
    for i in 0..m - 1 {
        for j in 1..r {
            let mut row: Vec<(usize, f64)> =
                (0..c).map(|k| (i * c + k, d(k, j, durations[i]))).collect();
            row.extend((0..c).map(|k| ((i + 1) * c + k, -d(k, j, 0.0))));
            rows.push((row, 0.0));
        }
    }
    let q = rows.len();
    let mut kkt = DMatrix::<f64>::zeros(n + q, n + q);
    let mut rhs = DVector::<f64>::zeros(n + q);
    kkt.view_mut((0, 0), (n, n)).copy_from(&(2.0 * &h));
    for (row, (entries, b)) in rows.iter().enumerate() {
        for &(col, a) in entries {
            kkt[(n + row, col)] = a;
            kkt[(col, n + row)] = a;
        }
        rhs[n + row] = *b;
    }
    let x = kkt.lu().solve(&rhs).expect("the KKT system is regular");
    x.rows(0, n).iter().copied().collect()
}

/// The KKT solution's value at `t` (held at the ends).
fn kkt_at(coefficients: &[f64], times: &[f64], r: usize, t: f64) -> f64 {
    let c = 2 * r;
    let t = t.clamp(times[0], times[times.len() - 1]);
    let i = (0..times.len() - 1)
        .find(|&i| t <= times[i + 1])
        .expect("inside");
    let local = t - times[i];
    (0..c)
        .map(|k| coefficients[i * c + k] * d(k, 0, local))
        .sum()
}

fn check_against_kkt(order: &str, r: usize) {
    let times: Vec<String> = TIMES.iter().map(|t| t.to_string()).collect();
    let s = scenario(&format!(
        "order = \"{order}\"\ntimes = [{}]",
        times.join(", ")
    ))
    .expect("valid");
    let durations: Vec<f64> = TIMES.windows(2).map(|w| w[1] - w[0]).collect();
    let per_axis: Vec<Vec<f64>> = (0..3)
        .map(|a| {
            let values: Vec<f64> = POINTS.iter().map(|p| p[a]).collect();
            kkt_solution(&values, &durations, r)
        })
        .collect();
    let mut worst = 0.0f64;
    for k in 0..1000 {
        let t = 7.5 * f64::from(k) / 999.0;
        let sample = s.reference.sample(t);
        for a in 0..3 {
            let expected = kkt_at(&per_axis[a], &TIMES, r, t);
            worst = worst.max((sample.position[a] - expected).abs());
        }
    }
    eprintln!("{order}: largest difference from the KKT solution {worst:e} m");
    assert!(worst < 1e-9, "{order}: largest difference {worst:e} m");
    // Through every waypoint at its time, at rest at both ends.
    for (p, &t) in POINTS.iter().zip(&TIMES) {
        let sample = s.reference.sample(t);
        for a in 0..3 {
            assert!((sample.position[a] - p[a]).abs() < 1e-12, "{order} at {t}");
        }
    }
    for t in [TIMES[0], TIMES[4]] {
        let sample = s.reference.sample(t);
        assert!(sample.velocity.norm() < 1e-9, "{order}: at rest at {t}");
        assert!(sample.acceleration.norm() < 1e-9, "{order}: at rest at {t}");
    }
}

#[test]
fn minimum_snap_equals_the_kkt_solution_and_passes_through_every_waypoint() {
    check_against_kkt("snap", 4);
}

#[test]
fn minimum_jerk_equals_the_kkt_solution_and_passes_through_every_waypoint() {
    check_against_kkt("jerk", 3);
}

#[test]
fn velocity_and_acceleration_are_the_derivatives_of_the_position() {
    let s = scenario("speed = 0.8\nyaw_at = [0.0, 0.5, 1.0, 0.5, 0.0]").expect("valid");
    let h = 1e-5;
    for k in 1..200 {
        let t = 0.0371 * f64::from(k);
        let (before, now, after) = (
            s.reference.sample(t - h),
            s.reference.sample(t),
            s.reference.sample(t + h),
        );
        let v = (after.position - before.position) / (2.0 * h);
        let a = (after.velocity - before.velocity) / (2.0 * h);
        assert!(
            (v - now.velocity).norm() < 1e-6,
            "t = {t}: {v} vs {}",
            now.velocity
        );
        assert!((a - now.acceleration).norm() < 1e-5, "t = {t}");
        let yaw_rate = (after.yaw - before.yaw) / (2.0 * h);
        assert!((yaw_rate - now.yaw_rate).abs() < 1e-6, "t = {t}");
    }
    // Segment times from the speed: the second waypoint at |p1 - p0| / speed.
    let d: f64 = (0..3)
        .map(|a| (POINTS[1][a] - POINTS[0][a]).powi(2))
        .sum::<f64>()
        .sqrt();
    let at = s.reference.sample(d / 0.8);
    for a in 0..3 {
        assert!((at.position[a] - POINTS[1][a]).abs() < 1e-12);
    }
    assert!((at.yaw - 0.5).abs() < 1e-12);
}

#[test]
fn a_settings_change_re_solves_the_path() {
    let mut s = scenario("").expect("valid");
    let before = s.reference.sample(1.0);
    s.set(
        "reference.points[1].position[2]",
        quadsim::settings::Value::Number(3.0),
    )
    .expect("a waypoint moved by path");
    let ReferenceSpec::Waypoints(w) = &s.reference else {
        panic!("waypoints");
    };
    assert_eq!(w.points[1].0[2], 3.0);
    let after = s.reference.sample(1.0);
    assert_ne!(before.position, after.position);
    // The same as a path solved from scratch.
    let fresh = Scenario::from_toml_str(&s.to_toml_string().expect("toml"), "again").expect("ok");
    assert_eq!(fresh.reference.sample(1.0), after);
}

#[test]
fn bad_waypoints_are_refused_naming_the_field() {
    let cases = [
        (
            "points = [[0.0, 0.0, 1.0]]",
            "reference.points",
            "at least two",
        ),
        (
            "points = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 0.0, 1.0]]",
            "reference.points[2]",
            "length 0",
        ),
        (
            "points = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]]\ntimes = [0.0, 2.0, 2.0]",
            "reference.times[2]",
            "increase",
        ),
        (
            "points = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]\nyaw_at = [0.0]",
            "reference.yaw_at",
            "2",
        ),
    ];
    for (lines, field, why) in cases {
        let text = format!(
            "name = \"bad\"\n[run]\nduration = 5.0\n[reference]\nkind = \"waypoints\"\n{lines}\n"
        );
        let e = Scenario::from_toml_str(&text, "test")
            .expect_err(lines)
            .to_string();
        assert!(e.contains(field) && e.contains(why), "{lines}: {e}");
    }
}

#[test]
fn the_paper_controller_flies_a_waypoint_path() {
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    let w = scenario("speed = 0.4").expect("valid").reference;
    s.reference = w;
    s.initial.position = POINTS[0];
    s.run.duration = 20.0;
    let mut sim = quadsim::sim::Simulation::new(&s).expect("builds");
    sim.run_to_end(|_| {}).expect("flies to the end");
    let m = sim.metrics();
    let rms = m
        .position_rms_steady
        .iter()
        .map(|e| e * e)
        .sum::<f64>()
        .sqrt();
    assert!(rms < 0.1, "steady RMS error {rms} m");
}

/// The peak acceleration of a rest-to-rest minimum-snap segment of length `d` over `t` seconds:
/// the polynomial is `d (35 s^4 - 84 s^5 + 70 s^6 - 20 s^7)`, whose second derivative peaks at
/// `s = (5 - sqrt 5) / 10` with `84 sqrt 5 / 25 d / t^2` (about 7.51 d / t^2).
fn min_snap_peak_acceleration(d: f64, t: f64) -> f64 {
    84.0 * 5f64.sqrt() / 25.0 * d / (t * t)
}

#[test]
fn a_path_flown_too_fast_is_refused_with_its_time_and_limit_and_the_built_ins_pass() {
    use quadsim::sim::feasibility::{Quantity, check_reference};
    for name in Scenario::builtin_names() {
        let s = Scenario::builtin(name).expect("built-in");
        assert_eq!(check_reference(&s), Ok(()), "{name}");
    }
    // 4 m in 1 s on the paper's vehicle: the peak acceleration is about 30 m/s², which with
    // gravity needs 1.79 kg x |a + g| of thrust, above its 4 k_t = 48 N.
    let text = "name = \"too fast\"\n[run]\nduration = 2.0\n[reference]\nkind = \"waypoints\"\n\
                points = [[0, 0, 1], [4, 0, 1]]\ntimes = [0, 1]\n";
    let s = Scenario::from_toml_str(text, "test").expect("valid");
    let e = check_reference(&s).expect_err("too fast");
    assert_eq!(e.quantity, Quantity::Thrust);
    let a = min_snap_peak_acceleration(4.0, 1.0);
    let needed = 1.79 * (a * a + 9.81f64.powi(2)).sqrt();
    // The worst instant, found on the check's 10 ms grid: the acceleration's first peak at
    // s = (5 - sqrt 5) / 10 (drag adds a few hundredths of a newton).
    assert!(
        (e.needed - needed).abs() < 0.01 * needed,
        "{e:?} vs {needed}"
    );
    assert!((e.t - (5.0 - 5f64.sqrt()) / 10.0).abs() <= 0.02, "{e:?}");
    assert_eq!(e.limit, 48.0);
    let message = e.to_string();
    assert!(
        message.contains("maximum thrust") && message.contains("t = "),
        "{message}"
    );
    // Slowed down to 4 s it is flown.
    let slow = text.replace("times = [0, 1]", "times = [0, 4]");
    let s = Scenario::from_toml_str(&slow, "test").expect("valid");
    assert_eq!(check_reference(&s), Ok(()));
}

#[test]
fn the_cli_refuses_an_infeasible_path_unless_allowed() {
    let dir = std::env::temp_dir().join(format!("quadsim-infeasible-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("too-fast.toml");
    std::fs::write(
        &path,
        "name = \"too fast\"\n[run]\nduration = 2.0\n[reference]\nkind = \"waypoints\"\n\
         points = [[0, 0, 1], [4, 0, 1]]\ntimes = [0, 1]\n",
    )
    .expect("write");
    let bin = env!("CARGO_BIN_EXE_quadsim");
    let refused = std::process::Command::new(bin)
        .args(["run", path.to_str().expect("utf-8"), "--quiet"])
        .output()
        .expect("runs");
    assert_eq!(refused.status.code(), Some(1));
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("maximum thrust") && err.contains("--allow-infeasible"),
        "{err}"
    );
    let allowed = std::process::Command::new(bin)
        .args([
            "run",
            path.to_str().expect("utf-8"),
            "--quiet",
            "--allow-infeasible",
        ])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&allowed.stderr);
    assert!(
        err.contains("warning") && err.contains("maximum thrust"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
