//! The baseline controllers as scenario kinds: each hovers and tracks the paper's helix in nominal
//! conditions, and the SE(3) controller recovers from a large attitude error. Bounds come from the
//! loops' own dynamics, not from the code's output.

use quadsim::control::ControllerSpec;
use quadsim::disturbance::DisturbanceSpec;
use quadsim::reference::ReferenceSpec;
use quadsim::reference::hover::Hover;
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

/// Nominal conditions: no disturbance, the paper's vehicle, controller `kind`.
fn nominal(kind: &str, duration: f64) -> Scenario {
    let mut s = Scenario::with_defaults(kind);
    s.disturbance = DisturbanceSpec::None(Default::default());
    s.controller = ControllerSpec::default_of(kind).expect("kind");
    if let Some(c) = s.controller.adp_mut() {
        c.learning = false;
        c.weights_file = Some("builtin:paper-learned".into());
    }
    s.run.duration = duration;
    s.run.steady_window_start = Some(0.5 * duration);
    s
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[test]
fn every_controller_hovers_at_a_point_from_the_ground() {
    for kind in ["adp", "pd", "se3"] {
        let mut s = nominal(kind, 10.0);
        s.reference = ReferenceSpec::Hover(Hover {
            position: [0.3, -0.2, 1.0],
            yaw: Default::default(),
        });
        let mut sim = Simulation::new(&s).expect("scenario");
        sim.run_to_end(|_| {}).expect("stays within the limits");
        // The slowest position loop (PD, 2 rad/s, critically damped) settles to under 1 % of the
        // 1.06 m step within about 3.3 s; after 10 s the error is far smaller.
        let e = sim.latest().position_error_norm();
        assert!(e < 1e-3, "{kind}: hover error {e} m");
    }
}

#[test]
fn every_controller_tracks_the_paper_helix_in_nominal_conditions() {
    for kind in ["adp", "pd", "se3"] {
        let s = nominal(kind, 40.0);
        let mut sim = Simulation::new(&s).expect("scenario");
        sim.run_to_end(|_| {}).expect("stays within the limits");
        let m = sim.metrics();
        // The helix asks for 0.125 m/s² of centripetal acceleration at 0.5 rad/s; every loop feeds
        // it forward, so what is left is the attitude loop's lag and unmodelled drag: a few
        // millimetres, well under 1 cm.
        let e = norm(m.position_rms_steady);
        assert!(e < 0.01, "{kind}: steady RMS error {e} m");
    }
}

#[test]
fn se3_recovers_from_a_60_degree_roll_error() {
    let mut s = nominal("se3", 6.0);
    s.reference = ReferenceSpec::Hover(Hover {
        position: [0.0, 0.0, 2.0],
        yaw: Default::default(),
    });
    s.initial.position = [0.0, 0.0, 2.0];
    s.initial.attitude = [std::f64::consts::FRAC_PI_3, 0.0, 0.0];
    let mut sim = Simulation::new(&s).expect("scenario");
    sim.run_to_end(|_| {})
        .expect("recovers without leaving the limits");
    let last = sim.latest();
    // The attitude loop (k_R = 544: 23 rad/s) levels the vehicle within a fraction of a second;
    // the position loop (k_p = 6.5: 2.5 rad/s) brings it back in a few seconds.
    assert!(last.attitude[0].abs() < 0.01, "roll {}", last.attitude[0]);
    assert!(
        last.position_error_norm() < 0.02,
        "error {}",
        last.position_error_norm()
    );
    let max_tilt = sim
        .recording()
        .samples
        .iter()
        .skip_while(|x| x.t < 1.0)
        .map(|x| x.attitude[0].abs().max(x.attitude[1].abs()))
        .fold(0.0, f64::max);
    assert!(max_tilt < 0.2, "tilt after the first second {max_tilt} rad");
}

#[test]
fn compare_flies_every_named_controller_on_the_same_scenario() {
    let dir = std::env::temp_dir().join(format!("quadsim-baselines-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("compare.json");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["compare", "paper-tracking", "--duration", "4", "--quiet"])
        .args(["--controllers", "adp,se3,pd", "--metrics"])
        .arg(&out)
        .output()
        .expect("runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for (kind, name) in [
        ("adp", "ADP + observers"),
        ("se3", "SE(3) geometric"),
        ("pd", "PD baseline"),
    ] {
        assert_eq!(json[kind]["metrics"]["controller"], name, "{json}");
        assert!(json[kind]["failure"].is_null());
    }
    let bad = std::process::Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["compare", "--controllers", "adp,mpc"])
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("\"mpc\""));
    std::fs::remove_dir_all(&dir).unwrap();
}
