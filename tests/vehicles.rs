//! Vehicle presets, the "x" frame and the quadratic rotor curve, checked against values worked out
//! here by hand from the cited parameter files (RotorPy's `*_params.py`, PX4's SIH defaults) and
//! against r x F summed rotor by rotor.

use nalgebra::{Vector3, Vector4};
use quadsim::control::ControllerSpec;
use quadsim::disturbance::DisturbanceSpec;
use quadsim::model::{Frame, RotorCurve, Vehicle, VehiclePreset, Wrench};
use quadsim::reference::ReferenceSpec;
use quadsim::reference::hover::Hover;
use quadsim::scenario::Scenario;
use quadsim::settings::Value;
use quadsim::sim::Simulation;

/// The hover command of each preset from its source's numbers, written out here.
fn hover_command_by_hand(p: VehiclePreset) -> f64 {
    match p {
        // Table 1: m g / (4 K_t).
        VehiclePreset::Paper => 1.79 * 9.81 / (4.0 * 12.0),
        // RotorPy crazyflie_params.py: omega = sqrt(m g / (4 k_eta)), command omega / omega_max
        // (rotor_speed_min = 0).
        VehiclePreset::Crazyflie21 => (0.03 * 9.81 / (4.0 * 2.3e-8_f64)).sqrt() / 2500.0,
        // RotorPy hummingbird_params.py.
        VehiclePreset::Hummingbird => (0.5 * 9.81 / (4.0 * 5.57e-6_f64)).sqrt() / 1500.0,
        // PX4 SIH: thrust SIH_T_MAX u per rotor, so u = m g / (4 SIH_T_MAX), g = 9.80665.
        VehiclePreset::Px4SihQuadx => 1.0 * 9.80665 / (4.0 * 5.0),
    }
}

/// Hovering at rest at the reference, with no disturbance.
fn hover_scenario(p: VehiclePreset, kind: &str) -> Scenario {
    let mut s = Scenario::with_defaults("hover");
    s.vehicle = p.vehicle();
    s.disturbance = DisturbanceSpec::None(Default::default());
    s.reference = ReferenceSpec::Hover(Hover {
        position: [0.0, 0.0, 1.0],
        ..Default::default()
    });
    s.initial.position = [0.0, 0.0, 1.0];
    s.initial.attitude = [0.0, 0.0, std::f64::consts::PI / 12.0];
    s.controller = ControllerSpec::default_of(kind).expect("kind");
    s.run.duration = 1.0;
    s.run.steady_window_start = Some(0.5);
    s
}

#[test]
fn each_preset_hovers_at_the_command_worked_out_by_hand() {
    for p in VehiclePreset::ALL {
        let expected = hover_command_by_hand(p);
        let v = p.vehicle();
        assert!(
            (v.hover_pwm() - expected).abs() < 1e-12,
            "{}: {} vs {expected}",
            p.name(),
            v.hover_pwm()
        );
        // The four rotors at that command lift the weight exactly, torque-free.
        let w = v.wrench_from_pwm(&Vector4::repeat(expected));
        assert!((w.thrust - v.mass * v.gravity).abs() < 1e-9 * v.mass * v.gravity);
        assert!(w.torque.norm() < 1e-12);
        // A controller holding hover commands it (SE(3): no state, no probing).
        let s = hover_scenario(p, "se3");
        let mut sim = Simulation::new(&s).expect("builds");
        sim.run_to_end(|_| {}).expect("runs");
        for u in sim.latest().pwm_cmd {
            assert!(
                (u - expected).abs() < 1e-9,
                "{}: commanded {u}, hover {expected}",
                p.name()
            );
        }
    }
}

/// The wrench summed rotor by rotor: thrust F_i = K_t f_i along z_B at r_i, reaction torque
/// spin_i K_o f_i, f_i = thrust fraction of the command.
fn wrench_rotor_by_rotor(v: &Vehicle, positions: &[[f64; 2]; 4], pwm: &Vector4<f64>) -> Wrench {
    let [w_min, w_max] = v.rotor_speed;
    let mut thrust = 0.0;
    let mut torque = Vector3::zeros();
    for i in 0..4 {
        let f = match v.rotor_curve {
            RotorCurve::Linear => pwm[i],
            RotorCurve::Quadratic => {
                // k_eta omega² with k_eta = K_t / omega_max².
                let omega = w_min + pwm[i] * (w_max - w_min);
                omega * omega / (w_max * w_max)
            }
        };
        let force = Vector3::new(0.0, 0.0, v.k_t * f);
        let r = Vector3::new(positions[i][0], positions[i][1], 0.0) * v.arm_length;
        thrust += force.z;
        torque += r.cross(&force);
        // Rotors 1 and 3 spin clockwise seen from above: reaction torque +z.
        let spin = if i % 2 == 0 { 1.0 } else { -1.0 };
        torque.z += spin * v.k_o * f;
    }
    Wrench { thrust, torque }
}

#[test]
fn x_frame_mixer_is_r_cross_f_and_its_inverse() {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    // RotorPy's placement: 1 front-left, 2 front-right, 3 rear-right, 4 rear-left.
    let x_positions = [[h, h], [h, -h], [-h, -h], [-h, h]];
    let plus_positions = [[-1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, -1.0]];
    for (frame, positions) in [(Frame::X, x_positions), (Frame::Plus, plus_positions)] {
        for curve in [RotorCurve::Linear, RotorCurve::Quadratic] {
            let v = Vehicle {
                frame,
                rotor_curve: curve,
                rotor_speed: [150.0, 1500.0],
                ..Vehicle::default()
            };
            for k in 0..50 {
                let f = k as f64;
                let pwm = Vector4::new(
                    0.4 + 0.3 * (1.1 * f).sin(),
                    0.5 + 0.2 * (0.7 * f).cos(),
                    0.45 + 0.25 * (1.9 * f).sin(),
                    0.55 + 0.3 * (0.3 * f).cos(),
                );
                let by_hand = wrench_rotor_by_rotor(&v, &positions, &pwm);
                let w = v.wrench_from_pwm(&pwm);
                assert!(
                    (w.thrust - by_hand.thrust).abs() < 1e-12,
                    "{frame:?} {curve:?}"
                );
                assert!(
                    (w.torque - by_hand.torque).norm() < 1e-12,
                    "{frame:?} {curve:?}: {} vs {}",
                    w.torque,
                    by_hand.torque
                );
                // The inverse mixer gives the command back.
                let back = v.pwm_from_wrench(&w);
                assert!((back - pwm).norm() < 1e-10, "{frame:?} {curve:?}");
            }
            // On the linear curve the mixer matrix is the same map.
            if curve == RotorCurve::Linear {
                let pwm = Vector4::new(0.1, 0.2, 0.3, 0.4);
                let col = v.mixer_matrix() * pwm;
                let w = v.wrench_from_pwm(&pwm);
                assert!((col[0] - w.thrust).abs() < 1e-12);
                assert!((col.fixed_rows::<3>(1) - w.torque).norm() < 1e-12);
            }
        }
    }
    // X frame: more on the front pair (1, 2) lifts the nose (a negative tau_y about +y_B with z
    // up); more on the left pair (1, 4) lifts the left side (a positive tau_x).
    let v = Vehicle {
        frame: Frame::X,
        ..Vehicle::default()
    };
    let base = Vector4::repeat(0.4);
    let front = v.wrench_from_pwm(&(base + Vector4::new(0.1, 0.1, 0.0, 0.0)));
    assert!(front.torque.y < 0.0 && front.torque.x.abs() < 1e-15 && front.torque.z.abs() < 1e-15);
    let left = v.wrench_from_pwm(&(base + Vector4::new(0.1, 0.0, 0.0, 0.1)));
    assert!(left.torque.x > 0.0 && left.torque.y.abs() < 1e-15);
}

/// The one section a scenario file must have.
const RUN: &str = "name = \"bad\"\n[run]\nduration = 10.0\n";

#[test]
fn a_preset_with_fields_beside_it_overrides_them_and_round_trips() {
    let text = r#"
name = "cf"
[run]
duration = 10.0
[vehicle]
preset = "crazyflie-2.1"
mass = 0.034
motor_bandwidth = "none"
"#;
    let s = Scenario::from_toml_str(text, "test").expect("parses");
    let cf = VehiclePreset::Crazyflie21.vehicle();
    assert_eq!(s.vehicle.preset, VehiclePreset::Crazyflie21);
    assert_eq!(s.vehicle.mass, 0.034);
    assert_eq!(s.vehicle.motor_bandwidth, None);
    assert_eq!(s.vehicle.inertia, cf.inertia);
    assert_eq!(s.vehicle.frame, Frame::X);
    assert_eq!(s.vehicle.rotor_curve, RotorCurve::Quadratic);
    // Written and read back: the same vehicle, bit for bit.
    let again =
        Scenario::from_toml_str(&s.to_toml_string().expect("writes"), "again").expect("reads back");
    assert_eq!(again.vehicle, s.vehicle);
    // The paper's vehicle writes no preset or rotor model (files of before stay as they were).
    let paper = Scenario::with_defaults("paper")
        .to_toml_string()
        .expect("writes");
    assert!(!paper.contains("preset") && !paper.contains("rotor_curve"));
    // A bad preset or word is refused, naming what is allowed.
    let bad = Scenario::from_toml_str(&format!("{RUN}[vehicle]\npreset = \"crazyflie\"\n"), "bad")
        .unwrap_err();
    assert!(bad.to_string().contains("crazyflie-2.1"), "{bad}");
    let bad = Scenario::from_toml_str(
        &format!("{RUN}[vehicle]\nmotor_bandwidth = \"off\"\n"),
        "bad",
    )
    .unwrap_err();
    assert!(bad.to_string().contains("none"), "{bad}");
    // omega_min must be below omega_max.
    let bad = Scenario::from_toml_str(
        &format!("{RUN}[vehicle]\nrotor_speed = [10.0, 5.0]\n"),
        "bad",
    )
    .and_then(|s| s.validate().map(|_| s))
    .unwrap_err();
    assert!(bad.to_string().contains("vehicle.rotor_speed"), "{bad}");
}

#[test]
fn choosing_a_preset_by_its_path_sets_every_field() {
    let mut s = Scenario::with_defaults("x");
    s.set("vehicle.preset", Value::Text("hummingbird".into()))
        .expect("a preset");
    assert_eq!(s.vehicle, VehiclePreset::Hummingbird.vehicle());
    let err = s
        .set("vehicle.preset", Value::Text("bebop".into()))
        .unwrap_err();
    assert!(err.to_string().contains("px4-sih-quadx"), "{err}");
}

#[test]
fn vehicles_table_lists_every_preset_with_its_hover_command() {
    let table = VehiclePreset::table();
    for p in VehiclePreset::ALL {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {} |", p.name())))
            .expect("a row per preset");
        assert!(
            row.contains(&format!("{:.4}", hover_command_by_hand(p))),
            "{row}"
        );
    }
}

#[test]
fn docs_vehicles_table_is_the_generated_one() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/vehicles.md"))
        .expect("docs/vehicles.md");
    let begin = doc.find("<!-- vehicles-table:begin").expect("begin marker");
    let start = doc[begin..].find('\n').unwrap() + begin + 1;
    let end = doc.find("<!-- vehicles-table:end -->").expect("end marker");
    assert_eq!(
        doc[start..end].trim(),
        VehiclePreset::table().trim(),
        "regenerate the table of docs/vehicles.md with `quadsim vehicles`"
    );
}

/// The built-in scenario of each non-paper preset.
const PRESET_SCENARIOS: [(&str, VehiclePreset); 3] = [
    ("crazyflie-waypoints", VehiclePreset::Crazyflie21),
    ("hummingbird-waypoints", VehiclePreset::Hummingbird),
    ("px4-sih-waypoints", VehiclePreset::Px4SihQuadx),
];

#[test]
fn each_preset_scenario_is_flown_by_the_papers_controller_and_the_baselines() {
    for (name, preset) in PRESET_SCENARIOS {
        let base = Scenario::builtin(name).expect("built-in");
        assert_eq!(
            base.vehicle,
            preset.vehicle(),
            "{name} flies the preset as it is"
        );
        // Every controller kind, the baselines with and without the observers, at their default
        // gains, which are stated relative to the vehicle. The path is 1-2 m across: a controller
        // that tracks it stays well inside a quarter of a metre in the steady window. The one
        // exception is the PX4 cascade without observers: its position loop is PX4's gentle
        // one (about 1.3 rad/s, with an integrator mode at 0.21 1/s, docs/paper.md §11.1), which
        // lets the disturbance's bias push it about 0.3 m off the path, as it does (0.39 m) on
        // the paper's helix; it gets half a metre.
        for (kind, observers) in [
            ("adp", true),
            ("se3", false),
            ("se3", true),
            ("lqr", false),
            ("lqr", true),
            ("pid", false),
            ("pid", true),
            ("pd", false),
            ("pd", true),
        ] {
            let mut s = base.clone();
            if kind != "adp" {
                s.controller = ControllerSpec::default_of(kind).expect("kind");
                s.set("controller.observers.enabled", Value::Bool(observers))
                    .expect("an observer switch");
            }
            let mut sim = Simulation::new(&s).expect("builds");
            sim.run_to_end(|_| {})
                .unwrap_or_else(|e| panic!("{name} with {kind} (observers {observers}): {e}"));
            let rms = Vector3::from(sim.metrics().position_rms_steady).norm();
            let bound = if kind == "pid" && !observers {
                0.5
            } else {
                0.25
            };
            assert!(
                rms < bound,
                "{name} with {kind} (observers {observers}): steady RMS {rms} m"
            );
        }
    }
}

/// The presets whose learning scenario ships learned weights.
const LEARNING: [(&str, &str); 3] = [
    ("crazyflie-learning", "builtin:crazyflie-2.1-learned"),
    ("hummingbird-learning", "builtin:hummingbird-learned"),
    ("px4-sih-learning", "builtin:px4-sih-quadx-learned"),
];

#[test]
fn the_papers_learning_converges_on_each_preset_for_eight_probing_seeds() {
    for (name, _) in LEARNING {
        let s = Scenario::builtin(name).expect("built-in");
        let riccati = s
            .controller
            .critic_targets(&s.vehicle)
            .and_then(|t| t.w_c1)
            .expect("the vehicle's Riccati W_c1");
        // The answer is this vehicle's, not the paper's printed weights.
        let paper = quadsim::sim::PAPER_W_C1;
        assert!(
            riccati
                .iter()
                .zip(paper)
                .any(|(r, p)| ((r - p) / p).abs() > 0.05),
            "{name}: the test needs a target apart from the paper's"
        );
        let seeds: Vec<u64> = (1..=8).collect();
        for o in quadsim::sim::seeds::learn_seeds(&s, &seeds, None).expect("runs") {
            let m = o.result.expect("learns without diverging");
            for (k, (w, r)) in m.final_w_c1.iter().zip(riccati).enumerate() {
                assert!(
                    ((w - r) / r).abs() < 0.01,
                    "{name}, seed {}: W_c1[{k}] = {w}, Riccati {r}",
                    o.seed
                );
            }
            assert!(
                m.w_c1_within_1pct_since.is_some_and(|t| t < 500.0),
                "{name}, seed {}: entered the band at {:?}",
                o.seed,
                m.w_c1_within_1pct_since
            );
        }
        // With learning off the weights stay at 3, far from the answer.
        let mut frozen = s.clone();
        frozen
            .controller
            .adp_mut()
            .expect("the paper's controller")
            .learning = false;
        frozen.run.duration = 100.0;
        frozen.run.steady_window_start = Some(50.0);
        let mut sim = Simulation::new(&frozen).expect("builds");
        sim.run_to_end(|_| {}).expect("flies");
        let m = sim.metrics();
        assert!(m.w_c1_within_1pct_since.is_none());
        assert!(m.w_c1_max_rel_error_riccati.expect("a position critic") > 0.5);
    }
}

#[test]
fn the_shipped_preset_weights_are_what_quadsim_learn_writes() {
    for (name, weights) in LEARNING {
        let s = Scenario::builtin(name).expect("built-in");
        let mut sim = Simulation::new(&s).expect("builds");
        sim.run_to_end(|_| {}).expect("learns");
        // What `quadsim learn NAME` writes (src/cli.rs: the pretty JSON of the weights).
        let written = serde_json::to_string_pretty(&sim.weights().expect("critics")).unwrap();
        let shipped = s.read_referenced(weights).expect("shipped");
        assert_eq!(
            written, shipped,
            "{name}: regenerate {weights} with `quadsim learn {name}` (see docs/vehicles.md)"
        );
    }
}

#[test]
fn a_waypoint_path_too_fast_for_a_crazyflie_is_refused_naming_it_the_time_and_the_limit() {
    use quadsim::sim::feasibility::{Quantity, check_reference};
    let mut s = Scenario::builtin("crazyflie-waypoints").expect("built-in");
    assert_eq!(check_reference(&s), Ok(()), "the built-in is feasible");
    // The 1 m square at 3 m/s: corners of a few tenths of a second ask for about 2 g sideways,
    // beyond a 1.95 thrust-to-weight ratio.
    s.set("reference.speed", Value::Number(3.0))
        .expect("a speed");
    let e = check_reference(&s).expect_err("too fast for a Crazyflie");
    assert!(
        matches!(e.quantity, Quantity::Thrust | Quantity::Tilt),
        "{e}"
    );
    let text = e.to_string();
    assert!(text.contains("t = "), "{text}");
    if e.quantity == Quantity::Thrust {
        assert!(text.contains("crazyflie-2.1's maximum thrust"), "{text}");
        assert!((e.limit - 4.0 * s.vehicle.k_t).abs() < 1e-12);
        assert!(e.needed > e.limit);
    }
}
