//! The path-file reference (`kind = "file"`): its natural cubic spline against the same spline
//! solved another way (all piecewise coefficients at once, by LU), its errors, and a run from a
//! file written here.

use nalgebra::{DMatrix, DVector};
use quadsim::control::ControllerSpec;
use quadsim::disturbance::DisturbanceSpec;
use quadsim::reference::file::{FilePath, Spline, Splines};
use quadsim::reference::{Reference, ReferenceSpec};
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

/// The natural cubic spline through the points as 4 (n - 1) unknown coefficients of
/// `a + b u + c u² + d u³` (u = t - t_i per interval), from interpolation at both ends of each
/// interval, continuity of the first and second derivatives at inner knots, and zero second
/// derivatives at both ends, solved by LU. Returns value, slope, curvature at `t`.
fn spline_by_lu(t: &[f64], y: &[f64], at: f64) -> [f64; 3] {
    let n = t.len() - 1;
    let mut a = DMatrix::<f64>::zeros(4 * n, 4 * n);
    let mut b = DVector::<f64>::zeros(4 * n);
    let mut row = 0;
    for i in 0..n {
        let h = t[i + 1] - t[i];
        a[(row, 4 * i)] = 1.0;
        b[row] = y[i];
        row += 1;
        for k in 0..4 {
            a[(row, 4 * i + k)] = h.powi(k as i32);
        }
        b[row] = y[i + 1];
        row += 1;
        if i + 1 < n {
            // Slope and curvature continuous at t_{i+1}.
            for k in 1..4 {
                a[(row, 4 * i + k)] = k as f64 * h.powi(k as i32 - 1);
            }
            a[(row, 4 * (i + 1) + 1)] = -1.0;
            row += 1;
            a[(row, 4 * i + 2)] = 2.0;
            a[(row, 4 * i + 3)] = 6.0 * h;
            a[(row, 4 * (i + 1) + 2)] = -2.0;
            row += 1;
        }
    }
    a[(row, 2)] = 2.0;
    row += 1;
    let h = t[n] - t[n - 1];
    a[(row, 4 * (n - 1) + 2)] = 2.0;
    a[(row, 4 * (n - 1) + 3)] = 6.0 * h;
    let x = a.lu().solve(&b).expect("solvable");
    let i = (0..n).rfind(|&i| t[i] <= at).unwrap_or(0);
    let u = at - t[i];
    let c = |k| x[4 * i + k];
    [
        c(0) + c(1) * u + c(2) * u * u + c(3) * u * u * u,
        c(1) + 2.0 * c(2) * u + 3.0 * c(3) * u * u,
        2.0 * c(2) + 6.0 * c(3) * u,
    ]
}

#[test]
fn the_spline_equals_the_same_spline_solved_by_lu() {
    // Uneven knots and values.
    let t: Vec<f64> = (0..12)
        .map(|i| i as f64 * 0.7 + 0.3 * (i as f64).sin())
        .collect();
    let y: Vec<f64> = t.iter().map(|&s| (1.3 * s).cos() + 0.1 * s * s).collect();
    let s = Spline::natural(&t, &y);
    for k in 0..1000 {
        let at = t[0] + (t[11] - t[0]) * (k as f64 + 0.5) / 1000.0;
        let got = s.at(at);
        let want = spline_by_lu(&t, &y, at);
        for d in 0..3 {
            assert!((got[d] - want[d]).abs() < 1e-9, "t {at}, derivative {d}");
        }
    }
    // Through every row, at rest outside them.
    for (ti, yi) in t.iter().zip(&y).skip(1).take(10) {
        assert!((s.at(*ti)[0] - yi).abs() < 1e-12);
    }
    assert_eq!(s.at(-1.0), [y[0], 0.0, 0.0]);
    assert_eq!(s.at(100.0), [y[11], 0.0, 0.0]);
    // Two rows: a straight line.
    let line = Spline::natural(&[0.0, 2.0], &[1.0, 3.0]);
    assert_eq!(line.at(1.0), [2.0, 1.0, 0.0]);
}

#[test]
fn a_bad_file_is_refused_with_its_line() {
    let err = |text: &str| Splines::from_csv(text).unwrap_err();
    let e = err("t,x,y,z\n0,0,0,1\n1,1,0,1\n1,2,0,1\n");
    assert_eq!(e.line, 4);
    assert!(e.reason.contains("does not increase"), "{}", e.reason);
    let e = err("0,0,0\n1,1,0\n");
    assert!(e.reason.contains("3 columns"), "{}", e.reason);
    let e = err("0,0,0,1\n");
    assert!(e.reason.contains("at least two"), "{}", e.reason);
    let e = err("0,0,0,1\n1,1,0\n");
    assert_eq!(e.line, 2);
    let e = err("0,0,0,1\n1,x,0,1\n");
    assert_eq!(e.line, 2);
    let e = err("0,0,0,1\n1,inf,0,1\n");
    assert!(e.reason.contains("finite"), "{}", e.reason);
    // A header, comments, blank lines, white space and a yaw column are fine.
    let ok =
        Splines::from_csv("# from a planner\nt x y z yaw\n\n0 0 0 1 0\n1 1 0 1 0.5\n2 2 1 1 1\n")
            .expect("reads");
    assert_eq!(ok.axes.len(), 4);
}

/// The helix of `paper-tracking` written as a 20 Hz path file.
fn helix_file(dir: &std::path::Path) -> std::path::PathBuf {
    let helix = Scenario::builtin("paper-tracking").unwrap().reference;
    let mut text = String::from("t,x,y,z\n");
    for k in 0..=1000 {
        let t = k as f64 * 0.05;
        let p = helix.sample(t).position;
        text.push_str(&format!("{t},{},{},{}\n", p[0], p[1], p[2]));
    }
    let path = dir.join("helix.csv");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_path_file_flies_like_the_path_it_was_written_from() {
    let dir = std::env::temp_dir().join(format!("quadsim-file-ref-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = helix_file(&dir);
    let mut s = Scenario::builtin("paper-tracking").unwrap();
    s.controller = ControllerSpec::default_of("se3").unwrap();
    s.disturbance = DisturbanceSpec::None(Default::default());
    let helix = s.clone();
    let file = FilePath {
        path: "helix.csv".into(),
        yaw: helix.reference.yaw().to_owned(),
        splines: None,
    };
    s.reference = ReferenceSpec::File(file);
    // Relative to the scenario's folder, as a file next to the scenario would be.
    let toml = dir.join("from-file.toml");
    std::fs::write(&toml, s.to_toml_string().unwrap()).unwrap();
    let s = Scenario::from_path(&toml).expect("reads");
    let flown = s.flown_reference().expect("the file reads");
    // The spline of a 20 Hz sampling follows the helix: within 10 µm everywhere; away from the
    // ends (where the natural spline's zero curvature differs from the helix's), its velocity
    // within 1e-5 m/s and its acceleration within 1e-4 m/s².
    for k in 1..400 {
        let t = 0.1 * k as f64;
        let (a, b) = (flown.sample(t), helix.reference.sample(t));
        assert!((a.position - b.position).norm() < 1e-5, "t {t}");
        if t > 2.0 && t < 38.0 {
            assert!((a.velocity - b.velocity).norm() < 1e-5, "t {t}");
            assert!((a.acceleration - b.acceleration).norm() < 1e-4, "t {t}");
        }
    }
    let run = |s: &Scenario| {
        let mut sim = Simulation::new(s).expect("builds");
        sim.run_to_end(|_| {}).expect("flies");
        nalgebra::Vector3::from(sim.metrics().position_rms_steady).norm()
    };
    let (from_file, direct) = (run(&s), run(&helix));
    assert!(
        (from_file - direct).abs() < 1e-4,
        "steady RMS {from_file} m from the file, {direct} m from the helix"
    );
    // A missing file is refused naming the field.
    std::fs::remove_file(&csv).unwrap();
    let err = Simulation::new(&s).err().expect("refused");
    assert!(err.to_string().contains("reference.path"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}
