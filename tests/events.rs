//! Timed faults and pushes (`[[events]]`, src/events.rs), checked against values worked out here:
//! a weakened rotor against eq. 11 written out, a push against the impulse it carries, and the
//! bad inputs against their messages.

use quadsim::control::ControllerSpec;
use quadsim::disturbance::DisturbanceSpec;
use quadsim::events::Event;
use quadsim::reference::ReferenceSpec;
use quadsim::reference::hover::Hover;
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

/// The paper's vehicle hovering at 1 m with no disturbance and no drag, `kind` flying it.
fn hover(kind: &str, events: Vec<Event>) -> Scenario {
    let mut s = Scenario::with_defaults("events");
    s.disturbance = DisturbanceSpec::None(Default::default());
    s.vehicle.drag = [0.0; 3];
    s.reference = ReferenceSpec::Hover(Hover {
        position: [0.0, 0.0, 1.0],
        ..Default::default()
    });
    s.initial.position = [0.0, 0.0, 1.0];
    s.controller = ControllerSpec::default_of(kind).expect("kind");
    s.run.duration = 2.0;
    s.run.steady_window_start = Some(1.0);
    s.events = events;
    s
}

#[test]
fn a_rotor_at_half_efficiency_gives_eq_11_with_half_its_thrust() {
    let v = quadsim::model::Vehicle::default();
    for rotor in 1..=4u64 {
        let s = hover(
            "pd",
            vec![Event::Rotor {
                at: 0.0,
                rotor,
                efficiency: 0.5,
            }],
        );
        let mut sim = Simulation::new(&s).expect("builds");
        for _ in 0..20 {
            sim.step().expect("flies");
        }
        let x = sim.latest();
        // Eq. 11 (the "+" frame: rotor 1 front, 2 left, 3 back, 4 right) with rotor k's thrust
        // fraction halved.
        let mut f = x.pwm;
        f[(rotor - 1) as usize] *= 0.5;
        let (kt, ko, l) = (v.k_t, v.k_o, v.arm_length);
        let thrust = kt * (f[0] + f[1] + f[2] + f[3]);
        let torque = [
            kt * l * (f[1] - f[3]),
            kt * l * (f[0] - f[2]),
            ko * (f[0] - f[1] + f[2] - f[3]),
        ];
        assert!(
            (x.thrust - thrust).abs() < 1e-12,
            "rotor {rotor}: thrust {}",
            x.thrust
        );
        for k in 0..3 {
            assert!(
                (x.torque[k] - torque[k]).abs() < 1e-12,
                "rotor {rotor}: torque {:?}, eq. 11 {torque:?}",
                x.torque
            );
        }
        // The motors' commands are not halved: the controller is not told.
        assert_eq!(x.pwm, x.pwm_cmd.map(|u| u.clamp(0.0, 1.0)));
    }
}

#[test]
fn a_push_moves_the_vehicle_by_its_impulse_over_the_mass() {
    // Constant hover PWM (the external controller's default), no drag: the only horizontal
    // force is the push, and RK4 integrates a constant force exactly.
    let (start, duration, force) = (0.1, 0.05, [2.0, -1.0, 0.0]);
    let s = hover(
        "external",
        vec![Event::Push {
            at: start,
            duration,
            force,
            torque: [0.0; 3],
        }],
    );
    let mut sim = Simulation::new(&s).expect("builds");
    while sim.time() < 0.3 - 1e-9 {
        sim.step().expect("flies");
    }
    let m = s.vehicle.mass;
    let v = sim.latest().velocity;
    for k in 0..2 {
        let want = force[k] * duration / m;
        assert!(
            (v[k] - want).abs() < 1e-12,
            "v[{k}] = {}, impulse / m = {want}",
            v[k]
        );
    }
    // A torque pulse about x spins the body at its angular impulse over I_xx.
    let torque = 0.02;
    let s = hover(
        "external",
        vec![Event::Push {
            at: start,
            duration,
            force: [0.0; 3],
            torque: [torque, 0.0, 0.0],
        }],
    );
    let mut sim = Simulation::new(&s).expect("builds");
    while sim.time() < 0.2 - 1e-9 {
        sim.step().expect("flies");
    }
    let p = sim.latest().body_rates[0];
    let want = torque * duration / s.vehicle.inertia[0];
    assert!((p - want).abs() < 1e-9 * want, "p = {p}, {want}");
}

#[test]
fn a_failed_rotor_brings_the_paper_controller_down_and_the_run_says_when() {
    // Rotor 1 failed at 1 s: a "+" quadrotor without one rotor cannot hold its yaw and attitude.
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 6.0;
    s.run.steady_window_start = Some(3.0);
    s.events = vec![Event::Rotor {
        at: 1.0,
        rotor: 1,
        efficiency: 0.0,
    }];
    let mut sim = Simulation::new(&s).expect("builds");
    let e = sim.run_to_end(|_| {}).expect_err("a failed rotor");
    let text = e.to_string();
    assert!(text.contains("diverged at t = "), "{text}");
    assert!(sim.time() > 1.0, "nothing happens before the failure");
    // Without the event the same run flies.
    s.events.clear();
    Simulation::new(&s)
        .unwrap()
        .run_to_end(|_| {})
        .expect("flies");
}

#[test]
fn events_round_trip_through_the_file_and_the_share_link_bit_for_bit() {
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 4.0;
    s.run.steady_window_start = Some(2.0);
    s.events = vec![
        Event::Rotor {
            at: 1.5,
            rotor: 3,
            efficiency: 0.8,
        },
        Event::Push {
            at: 2.0,
            duration: 0.25,
            force: [0.5, 0.0, -0.2],
            torque: [0.0, 0.01, 0.0],
        },
    ];
    let text = s.to_toml_string().expect("writes");
    assert!(text.contains("[[events]]"), "{text}");
    let back = Scenario::from_toml_str(&text, "events").expect("reads");
    assert_eq!(back.events, s.events);
    let link = quadsim::share::link_for_scenario("https://example.org/", &s).expect("a link");
    let from_link = quadsim::share::scenario_from_url(&link)
        .expect("the link's scenario")
        .expect("a scenario in the link");
    let run = |s: &Scenario| {
        let mut sim = Simulation::new(s).unwrap();
        sim.run_to_end(|_| {}).unwrap();
        serde_json::to_string(&sim.metrics()).unwrap()
    };
    let bits = run(&s);
    assert_eq!(run(&back), bits);
    assert_eq!(run(&from_link), bits);
    // The events changed the run.
    let mut calm = s.clone();
    calm.events.clear();
    assert_ne!(run(&calm), bits);
    // A sample with events flies alone in a sweep (the lanes do not model them).
    let mut sim = Simulation::new(&s).unwrap();
    sim.set_sweep_mode(true);
    assert!(sim.lane_law().is_none());
    let mut sim = Simulation::new(&calm).unwrap();
    sim.set_sweep_mode(true);
    assert!(sim.lane_law().is_some());
}

#[test]
fn bad_events_are_refused_naming_the_field_the_value_and_what_is_allowed() {
    let refused = |extra: &str| {
        let text = format!("name = \"bad\"\n[run]\nduration = 10.0\n\n[[events]]\n{extra}\n");
        Scenario::from_toml_str(&text, "bad")
            .expect_err("refused")
            .to_string()
    };
    let e = refused("kind = \"rotor\"\nat = 1.0\nrotor = 5\nefficiency = 0.5");
    assert!(
        e.contains("events[0].rotor") && e.contains('5') && e.contains("[1, 4]"),
        "{e}"
    );
    let e = refused("kind = \"rotor\"\nat = 12.0\nrotor = 2\nefficiency = 0.5");
    assert!(e.contains("events[0].at") && e.contains("horizon"), "{e}");
    let e = refused("kind = \"rotor\"\nat = 1.0\nrotor = 2\nefficiency = 1.5");
    assert!(
        e.contains("events[0].efficiency") && e.contains("[0, 1]"),
        "{e}"
    );
    let e = refused("kind = \"push\"\nat = 1.0\nduration = -0.1\nforce = [1, 0, 0]");
    assert!(e.contains("events[0].duration"), "{e}");
    let e = refused("kind = \"tornado\"\nat = 1.0");
    assert!(
        e.contains("tornado") && e.contains("rotor") && e.contains("push"),
        "{e}"
    );
}
