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
fn events_of_every_kind_round_trip_through_the_file_and_the_share_link_bit_for_bit() {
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
        Event::Payload {
            at: 2.5,
            mass: 0.3,
            offset: [0.02, -0.01, -0.05],
        },
        Event::Delay {
            at: 3.0,
            actuation: 0.004,
            sensing: 0.002,
        },
        Event::Payload {
            at: 3.5,
            mass: 0.0,
            offset: [0.0; 3],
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
    // The events changed the run, each of them.
    let mut calm = s.clone();
    calm.events.clear();
    assert_ne!(run(&calm), bits);
    for k in 0..4 {
        let mut fewer = s.clone();
        fewer.events.remove(k);
        assert_ne!(run(&fewer), bits, "without event {k}");
    }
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

#[test]
fn a_payload_has_the_parallel_axis_inertia_and_the_rotor_arms_of_the_new_centre() {
    let v = quadsim::model::Vehicle::default();
    let (mp, r) = (0.4, [0.05, -0.03, -0.12]);
    let body = quadsim::model::LoadedBody::new(
        &v,
        &quadsim::model::Payload {
            mass: mp,
            offset: r.into(),
        },
    );
    // Two bodies about their common centre: the vehicle's inertia plus the reduced mass
    // m m_p / (m + m_p) at their separation, written out entry by entry.
    let mu = v.mass * mp / (v.mass + mp);
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    for i in 0..3 {
        for j in 0..3 {
            let own = if i == j { v.inertia[i] } else { 0.0 };
            let delta = if i == j { 1.0 } else { 0.0 };
            let want = own + mu * (r2 * delta - r[i] * r[j]);
            assert!(
                (body.inertia[(i, j)] - want).abs() < 1e-15,
                "I[{i}][{j}] = {}, parallel axis {want}",
                body.inertia[(i, j)]
            );
        }
        assert!((body.centre[i] - mp * r[i] / (v.mass + mp)).abs() < 1e-15);
    }
    assert_eq!(body.mass, v.mass + mp);

    // At hover PWM with a payload at x = +0.1 m attached at 0.1 s: the vehicle sinks at
    // m_p g / (m + m_p) and pitches at I^-1 (c × thrust) (the rotors' arms from the new centre).
    let payload = Event::Payload {
        at: 0.1,
        mass: mp,
        offset: [0.1, 0.0, 0.0],
    };
    let mut sim = Simulation::new(&hover("external", vec![payload])).expect("builds");
    while sim.time() < 0.1 - 1e-9 {
        sim.step().expect("flies");
    }
    assert!(sim.payload().is_none(), "not before its time");
    sim.step().expect("flies");
    let (_, centre) = sim.payload().expect("attached");
    let loaded = quadsim::model::LoadedBody::new(
        &v,
        &quadsim::model::Payload {
            mass: mp,
            offset: [0.1, 0.0, 0.0].into(),
        },
    );
    assert!((centre[0] - 0.1 * mp / (v.mass + mp)).abs() < 1e-15);
    let x = sim.latest();
    let thrust = x.thrust;
    let dt = sim.dt();
    let vz = x.velocity[2];
    assert!(vz.abs() < 1e-12, "at rest when it is attached: {vz}");
    sim.step().expect("flies");
    let x = sim.latest();
    let sink = (thrust - (v.mass + mp) * v.gravity) / (v.mass + mp) * dt;
    assert!(
        (x.velocity[2] - sink).abs() < 1e-6 * sink.abs(),
        "v_z = {}, {sink}",
        x.velocity[2]
    );
    // Pitch rate after one step: torque (0, c_x T, 0) through the full inverse inertia.
    let q_dot = loaded.inertia_inv * nalgebra::Vector3::new(0.0, centre[0] * thrust, 0.0);
    for k in 0..3 {
        let want = q_dot[k] * dt;
        assert!(
            (x.body_rates[k] - want).abs() <= 1e-3 * q_dot.norm() * dt,
            "omega[{k}] = {}, {want}",
            x.body_rates[k]
        );
    }
    assert!(q_dot[1] > 0.0, "a payload ahead pitches the nose down (+q)");
}

#[test]
fn a_payload_dropped_lets_the_paper_controller_recover() {
    // 30 % of the vehicle's mass hung 5 cm below and behind from 1 s, dropped at 3 s: the
    // observers take the weight as a disturbance; the run flies and the drop leaves no jump.
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 5.0;
    s.run.steady_window_start = Some(4.0);
    let m = s.vehicle.mass;
    s.events = vec![
        Event::Payload {
            at: 1.0,
            mass: 0.3 * m,
            offset: [-0.05, 0.0, -0.05],
        },
        Event::Payload {
            at: 3.0,
            mass: 0.0,
            offset: [0.0; 3],
        },
    ];
    let mut sim = Simulation::new(&s).expect("builds");
    let mut previous = sim.plant().body.position;
    let mut worst_jump: f64 = 0.0;
    while !sim.finished() {
        sim.step().expect("flies");
        let p = sim.plant().body.position;
        worst_jump = worst_jump.max((p - previous).norm());
        previous = p;
        if (2.0..3.0).contains(&sim.time()) {
            assert!(sim.payload().is_some());
        }
    }
    assert!(sim.payload().is_none(), "dropped");
    // At most the flight's own speed (under 2 m/s) times the step, plus the move of the
    // centre (under 2 cm) at the two changes.
    assert!(worst_jump < 0.02, "largest move in one step {worst_jump} m");
    let rms = sim.metrics().position_rms_steady;
    let norm = (rms[0] * rms[0] + rms[1] * rms[1] + rms[2] * rms[2]).sqrt();
    assert!(norm < 0.1, "steady RMS after the drop {rms:?}");
}

#[test]
fn an_actuation_delay_of_k_steps_shifts_the_applied_command_by_exactly_k_samples() {
    let k = 7usize;
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 1.0;
    s.run.steady_window_start = Some(0.5);
    s.run.record_rate = 1.0 / s.integrator.dt;
    s.events = vec![Event::Delay {
        at: 0.0,
        actuation: k as f64 * s.integrator.dt,
        sensing: 0.0,
    }];
    let mut sim = Simulation::new(&s).expect("builds");
    sim.run_to_end(|_| {}).expect("flies");
    let samples = &sim.recording().samples;
    assert_eq!(samples.len(), 1000);
    let clamp = |u: [f64; 4]| u.map(|u| u.clamp(0.0, 1.0));
    for (i, x) in samples.iter().enumerate() {
        // Until k commands have been given, the first one stands in.
        let given = &samples[i.saturating_sub(k)];
        assert_eq!(x.pwm, clamp(given.pwm_cmd), "sample {i}");
    }
    // The commands themselves are of the delayed flight, not the undelayed one.
    let mut nominal = s.clone();
    nominal.events.clear();
    let mut sim0 = Simulation::new(&nominal).expect("builds");
    sim0.run_to_end(|_| {}).expect("flies");
    assert_ne!(sim0.recording().samples[500].pwm_cmd, samples[500].pwm_cmd);
}

#[test]
fn a_sensing_delay_feeds_the_controller_the_state_of_k_steps_ago() {
    // The PD controller with a sensing delay of k steps, sampled every step: replayed here on
    // the recorded true states, each command is the controller's on the state of k steps
    // before (the first state before that) and the reference of now, its filter state advanced
    // by Euler over each step.
    let k = 5usize;
    let mut s = hover("pd", Vec::new());
    s.initial.position = [0.3, -0.2, 0.8];
    s.run.duration = 0.5;
    s.run.steady_window_start = Some(0.25);
    s.run.record_rate = 1.0 / s.integrator.dt;
    let mut delayed = s.clone();
    delayed.events = vec![Event::Delay {
        at: 0.0,
        actuation: 0.0,
        sensing: k as f64 * s.integrator.dt,
    }];
    let mut sim = Simulation::new(&delayed).expect("builds");
    sim.run_to_end(|_| {}).expect("flies");
    let samples = sim.recording().samples.clone();
    assert_eq!(samples.len(), 500);
    let controller = s
        .controller
        .build(&quadsim::control::BuildContext {
            vehicle: &s.vehicle,
            seed: s.seed,
            weights: None,
        })
        .expect("builds");
    use quadsim::reference::Reference;
    let reference = s.flown_reference().expect("reference");
    let mut out = quadsim::control::ControlOutput::default();
    let mut xc = controller.initial_state();
    for (i, now) in samples.iter().enumerate() {
        let seen = &samples[i.saturating_sub(k)];
        let state = quadsim::model::RigidBodyState {
            position: seen.position.into(),
            velocity: seen.velocity.into(),
            attitude: seen.attitude.into(),
            body_rates: seen.body_rates.into(),
        };
        let trig = quadsim::model::AttitudeTrig::new(&state.attitude);
        let r = reference.sample(now.t);
        let input = quadsim::control::ControlInput {
            t: now.t,
            state: &state,
            trig: &trig,
            reference: &r,
            actuator: quadsim::control::Actuator {
                vehicle: &s.vehicle,
                motor_pwm: None,
            },
            telemetry: true,
            residuals: false,
        };
        controller.evaluate(&input, &xc, &mut out);
        assert_eq!(
            out.pwm_cmd,
            nalgebra::Vector4::from(now.pwm_cmd),
            "sample {i}"
        );
        xc += out.state_dot * s.integrator.dt;
    }
    // The delay changed the flight.
    let mut sim0 = Simulation::new(&s).expect("builds");
    sim0.run_to_end(|_| {}).expect("flies");
    assert_ne!(
        sim0.recording().samples[100].position,
        samples[100].position
    );
}

#[test]
fn a_rotors_own_coefficients_scale_its_thrust_and_its_drag_torque_apart() {
    let v = quadsim::model::Vehicle::default();
    let mut s = hover("pd", Vec::new());
    s.mismatch.rotor_k_t = [1.0, 0.8, 1.0, 1.0];
    s.mismatch.rotor_k_o = [1.0, 1.0, 1.3, 1.0];
    let mut sim = Simulation::new(&s).expect("builds");
    for _ in 0..20 {
        sim.step().expect("flies");
    }
    let x = sim.latest();
    let u = x.pwm;
    let a = [u[0], 0.8 * u[1], u[2], u[3]];
    let b = [u[0], u[1], 1.3 * u[2], u[3]];
    let (kt, ko, l) = (v.k_t, v.k_o, v.arm_length);
    assert!((x.thrust - kt * (a[0] + a[1] + a[2] + a[3])).abs() < 1e-12);
    let torque = [
        kt * l * (a[1] - a[3]),
        kt * l * (a[0] - a[2]),
        ko * (b[0] - b[1] + b[2] - b[3]),
    ];
    for k in 0..3 {
        assert!(
            (x.torque[k] - torque[k]).abs() < 1e-12,
            "{:?} {torque:?}",
            x.torque
        );
    }
    // The motor time constant factor lengthens the plant's lag, not the controller's model.
    let mut s = Scenario::builtin("crazyflie-waypoints").expect("built-in");
    let bw = s.vehicle.motor_bandwidth.expect("a lag");
    s.mismatch.motor_time_constant = 2.0;
    assert_eq!(s.plant().motor_bandwidth, Some(bw / 2.0));
    // A sample with a rotor's own coefficients flies alone in a sweep.
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.mismatch.rotor_k_t[0] = 0.9;
    let mut sim = Simulation::new(&s).unwrap();
    sim.set_sweep_mode(true);
    assert!(sim.lane_law().is_none());
}

#[test]
fn bad_delays_and_payloads_are_refused_naming_the_field_and_what_is_allowed() {
    let refused = |extra: &str| {
        let text = format!("name = \"bad\"\n[run]\nduration = 10.0\n\n[[events]]\n{extra}\n");
        Scenario::from_toml_str(&text, "bad")
            .expect_err("refused")
            .to_string()
    };
    let e = refused("kind = \"delay\"\nat = 1.0\nactuation = 0.0125");
    assert!(
        e.contains("events[0].actuation") && e.contains("0.0125") && e.contains("0.012 and 0.013"),
        "{e}"
    );
    let e = refused("kind = \"delay\"\nat = 1.0\nsensing = -0.01");
    assert!(
        e.contains("events[0].sensing") && e.contains("-0.01"),
        "{e}"
    );
    let e = refused("kind = \"payload\"\nat = 1.0\nmass = -1.0");
    assert!(e.contains("events[0].mass"), "{e}");
}
