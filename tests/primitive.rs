//! The random motion-primitive reference (`kind = "primitive"`) against an independent solution of
//! the same problem: the jerk-optimal path between two full states is the quintic whose six
//! boundary conditions (p, v, a at both ends) fix it (the Euler–Lagrange equation of ∫ j² is
//! p⁽⁶⁾ = 0), solved here as a 6×6 linear system.

use nalgebra::{Matrix6, Vector6};
use quadsim::control::ControllerSpec;
use quadsim::disturbance::DisturbanceSpec;
use quadsim::reference::primitive::Primitive;
use quadsim::reference::{Reference, ReferenceSpec};
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

/// The quintic with p, v, a = `start` at 0 and `end` at `t_end`, at `t` (p, v, a).
fn quintic_by_boundary_conditions(start: [f64; 3], end: [f64; 3], t_end: f64, t: f64) -> [f64; 3] {
    let row = |t: f64, d: usize| -> [f64; 6] {
        std::array::from_fn(|k| match (k, d) {
            (k, 0) => t.powi(k as i32),
            (0, _) => 0.0,
            (k, 1) => k as f64 * t.powi(k as i32 - 1),
            (1, 2) => 0.0,
            (k, _) => (k * (k - 1)) as f64 * t.powi(k as i32 - 2),
        })
    };
    let mut a = Matrix6::zeros();
    let mut b = Vector6::zeros();
    for d in 0..3 {
        for (r, (tt, value)) in [(0.0, start[d]), (t_end, end[d])].into_iter().enumerate() {
            let i = 2 * d + r;
            let coeffs = row(tt, d);
            for k in 0..6 {
                a[(i, k)] = coeffs[k];
            }
            b[i] = value;
        }
    }
    let c = a.lu().solve(&b).expect("a unique quintic");
    std::array::from_fn(|d| {
        let r = row(t, d);
        (0..6).map(|k| r[k] * c[k]).sum()
    })
}

#[test]
fn each_primitive_is_the_quintic_of_its_end_states() {
    let mut p = Primitive::default();
    p.count = 6;
    p.scenario_seed = 11;
    let ends = p.end_states();
    assert_eq!(ends.len(), 7, "six drawn and one to rest");
    let t_seg = p.duration;
    let mut start: Vec<[f64; 3]> = (0..3).map(|i| [p.start[i], 0.0, 0.0]).collect();
    for (k, end) in ends.iter().enumerate() {
        for n in 0..=200 {
            let tau = t_seg * n as f64 / 200.0;
            // Just inside the segment at its end, so that the sample is this segment's.
            let t = k as f64 * t_seg + tau.min(t_seg * (1.0 - 1e-12));
            let got = p.sample(t);
            for axis in 0..3 {
                let want = quintic_by_boundary_conditions(
                    start[axis],
                    end[axis],
                    t_seg,
                    t - k as f64 * t_seg,
                );
                assert!(
                    (got.position[axis] - want[0]).abs() < 1e-9,
                    "segment {k}, t {t}"
                );
                assert!(
                    (got.velocity[axis] - want[1]).abs() < 1e-9,
                    "segment {k}, t {t}"
                );
                assert!(
                    (got.acceleration[axis] - want[2]).abs() < 1e-8,
                    "segment {k}, t {t}"
                );
            }
        }
        start = (0..3).map(|i| end[i]).collect();
    }
    // The draws lie within their bounds, and the last primitive ends at rest.
    for end in &ends[..6] {
        for i in 0..3 {
            assert!((end[i][0] - p.start[i]).abs() <= p.position_bound[i]);
            assert!(end[i][1].abs() <= p.velocity_bound[i]);
            assert!(end[i][2].abs() <= p.acceleration_bound[i]);
        }
    }
    let rest = p.sample(p.end_time() + 3.0);
    assert_eq!(rest.velocity.norm(), 0.0);
    for i in 0..3 {
        assert!((rest.position[i] - ends[5][i][0]).abs() < 1e-9);
    }
    // From rest at the start.
    let s0 = p.sample(0.0);
    assert!((s0.position - nalgebra::Vector3::from(p.start)).norm() < 1e-12);
    assert!(s0.velocity.norm() < 1e-12 && s0.acceleration.norm() < 1e-12);
}

#[test]
fn derivatives_match_finite_differences_and_the_chain_is_smooth() {
    let mut p = Primitive::default();
    p.count = 4;
    p.scenario_seed = 3;
    let h = 1e-5;
    for n in 1..2000 {
        let t = n as f64 * p.end_time() / 2000.0;
        let (a, b, c) = (p.sample(t - h), p.sample(t), p.sample(t + h));
        let v_fd = (c.position - a.position) / (2.0 * h);
        let a_fd = (c.velocity - a.velocity) / (2.0 * h);
        assert!((v_fd - b.velocity).norm() < 1e-5, "t {t}");
        assert!((a_fd - b.acceleration).norm() < 1e-4, "t {t}");
    }
}

#[test]
fn the_path_is_drawn_from_the_scenario_seed_unless_it_has_its_own() {
    let mut s = Scenario::with_defaults("primitives");
    s.reference = ReferenceSpec::Primitive(Primitive::default());
    s.seed = 5;
    let a = s.reference.seeded(s.seed);
    let b = s.reference.seeded(6);
    let at = |r: &ReferenceSpec| r.sample(3.0).position;
    assert_ne!(at(&a), at(&b), "another scenario seed, another path");
    assert_eq!(
        at(&a),
        at(&s.reference.seeded(5)),
        "the same seed, the same bits"
    );
    if let ReferenceSpec::Primitive(p) = &mut s.reference {
        p.seed = Some(9);
    }
    assert_eq!(
        at(&s.reference.seeded(5)),
        at(&s.reference.seeded(6)),
        "its own seed overrides the scenario's"
    );
    // Written and read back, and through the settings, the same reference.
    let back = Scenario::from_toml_str(&s.to_toml_string().unwrap(), "back").unwrap();
    assert_eq!(back.reference, s.reference);
}

#[test]
fn controllers_fly_random_primitives_and_a_seed_sweep_changes_the_path() {
    let mut s = Scenario::with_defaults("primitives");
    let mut p = Primitive::default();
    p.count = 3;
    p.position_bound = [1.0; 3];
    p.velocity_bound = [1.0; 3];
    p.acceleration_bound = [1.0; 3];
    s.reference = ReferenceSpec::Primitive(p);
    s.initial.position = [0.0, 0.0, 1.0];
    s.disturbance = DisturbanceSpec::None(Default::default());
    s.controller = ControllerSpec::default_of("se3").unwrap();
    s.run.duration = 20.0;
    s.run.steady_window_start = Some(0.0);
    let mut finals = Vec::new();
    for seed in [1, 2] {
        s.seed = seed;
        let mut sim = Simulation::new(&s).expect("builds");
        sim.run_to_end(|_| {}).expect("flies");
        let rms = nalgebra::Vector3::from(sim.metrics().position_rms_steady).norm();
        assert!(rms < 0.2, "seed {seed}: RMS {rms} m");
        finals.push(sim.latest().position);
    }
    assert_ne!(finals[0], finals[1]);
}
