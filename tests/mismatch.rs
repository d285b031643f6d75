//! Model mismatch: the plant apart from the controller's model. The paper counts model error as
//! part of the compound disturbance; with the observers on, a 30 % heavier plant must barely change
//! the tracking, while without them the extra weight shows as a large error.

use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

fn steady_error(s: &Scenario) -> f64 {
    let mut sim = Simulation::new(s).expect("scenario");
    sim.run_to_end(|_| {}).expect("stays within the limits");
    let e = sim.metrics().position_rms_steady;
    (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
}

#[test]
fn the_plant_is_the_model_times_the_mismatch() {
    let s = Scenario::builtin("payload-mismatch").unwrap();
    assert_eq!(s.mismatch.mass, 1.3);
    let plant = s.plant();
    assert!((plant.mass - 1.3 * s.vehicle.mass).abs() < 1e-12);
    assert_eq!(plant.inertia, s.vehicle.inertia);
    // An exact model is not written out, and a bad factor is refused with its path.
    let exact = Scenario::builtin("paper-tracking").unwrap();
    assert!(!exact.to_toml_string().unwrap().contains("[mismatch]"));
    let mut bad = exact.clone();
    bad.mismatch.k_t = 0.0;
    let e = bad.validate().unwrap_err().to_string();
    assert!(
        e.contains("mismatch.k_t") && e.contains("allowed range"),
        "{e}"
    );
}

#[test]
fn the_observers_absorb_a_30_percent_heavier_plant() {
    let exact = Scenario::builtin("paper-tracking").unwrap();
    let heavy = Scenario::builtin("payload-mismatch").unwrap();
    let e_exact = steady_error(&exact);
    let e_heavy = steady_error(&heavy);
    // The extra weight, 0.3 m g = 5.3 N, is a constant force the position observer estimates at
    // its rate (Theorem 1) and the robust input cancels: the steady error stays near the exact
    // model's, against the metres a 5.3 N force would push a 1.79 kg vehicle off the helix
    // otherwise.
    assert!(
        e_heavy < 1.5 * e_exact,
        "heavy {e_heavy} m against exact {e_exact} m"
    );
    let mut blind = heavy.clone();
    blind.controller.adp_mut().unwrap().observers.enabled = false;
    let mut sim = Simulation::new(&blind).unwrap();
    let heavy_blind = match sim.run_to_end(|_| {}) {
        Ok(()) => {
            let e = sim.metrics().position_rms_steady;
            (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
        }
        Err(_) => f64::INFINITY,
    };
    assert!(
        heavy_blind > 10.0 * e_heavy,
        "without observers {heavy_blind} m against {e_heavy} m with them"
    );
}

/// A thrust-coefficient mismatch is one the controller is not told about: its actuation (the
/// applied wrench its observers use) is its model's, while the plant feels K_t times less; the
/// position observer then sees the missing thrust as a disturbance and takes it out.
#[test]
fn a_thrust_coefficient_mismatch_reaches_the_observers_as_a_disturbance() {
    let mut s = quadsim::scenario::Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 20.0;
    s.run.steady_window_start = Some(10.0);
    s.mismatch.k_t = 0.9;
    let mut sim = quadsim::sim::Simulation::new(&s).expect("builds");
    sim.run_to_end(|_| {}).expect("flies");
    let x = sim.latest();
    // The plant's thrust is 0.9 of eq. 11 of the applied PWM with the model's K_t.
    let model = &s.vehicle;
    let eq11 = model.k_t * x.pwm.iter().sum::<f64>();
    assert!(
        (x.thrust - 0.9 * eq11).abs() < 1e-12 * eq11,
        "{} {eq11}",
        x.thrust
    );
    // The vertical estimate holds the thrust the model promised and the plant did not give
    // (world z, near level flight), beyond the paper's own disturbance.
    let est = x.observers.expect("observers").d_p_hat[2];
    let missing = -0.1 * eq11;
    assert!(
        (est - x.d_p[2] - missing).abs() < 0.1 * missing.abs(),
        "d_p_hat_z {est}, d_p_z {}, missing thrust {missing}",
        x.d_p[2]
    );
    // And the run tracks: the steady error stays near the nominal run's.
    let rms = |m: &quadsim::sim::Metrics| {
        let r = m.position_rms_steady;
        (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
    };
    let mut nominal = s.clone();
    nominal.mismatch.k_t = 1.0;
    let mut sim0 = quadsim::sim::Simulation::new(&nominal).unwrap();
    sim0.run_to_end(|_| {}).unwrap();
    assert!(
        rms(&sim.metrics()) < 2.0 * rms(&sim0.metrics()),
        "{} against {}",
        rms(&sim.metrics()),
        rms(&sim0.metrics())
    );
    let mut lanes = quadsim::sim::Simulation::new(&s).unwrap();
    lanes.set_sweep_mode(true);
    assert!(lanes.lane_law().is_none(), "it flies alone in a sweep");
}
