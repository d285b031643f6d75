//! Physics checks of the model against first principles and an independent rigid-body integration.

use nalgebra::{Matrix3, Vector3, Vector4};
use quadsim::control::observer::DisturbanceObserver;
use quadsim::control::{ControlInput, ControlOutput, Controller, ControllerState};
use quadsim::disturbance::DisturbanceSpec;
use quadsim::disturbance::constant::Constant;
use quadsim::model::{
    RigidBodyState, Vehicle, Wrench, body_rates_from_euler_rates, euler_rates_from_body_rates,
    rigid_body_derivative, world_from_body,
};
use quadsim::reference::ReferenceSpec;
use quadsim::reference::hover::Hover;
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

/// A controller that sends a fixed PWM: lets the plant be tested alone through the same closed loop.
struct FixedPwm(Vector4<f64>);

impl Controller for FixedPwm {
    fn name(&self) -> &str {
        "fixed PWM"
    }
    fn initial_state(&self) -> ControllerState {
        ControllerState::zeros()
    }
    fn evaluate(
        &self,
        input: &ControlInput<'_>,
        _state: &ControllerState,
        out: &mut ControlOutput,
    ) {
        out.pwm_cmd = self.0;
        out.actuation = input.actuator.apply(&self.0);
        out.state_dot = ControllerState::zeros();
    }
}

fn hover_scenario() -> Scenario {
    let mut s = Scenario::builtin("paper-tracking").expect("built-in scenario");
    s.reference = ReferenceSpec::Hover(Hover {
        position: [0.0, 0.0, 0.0],
        yaw: Default::default(),
    });
    s.disturbance = DisturbanceSpec::None(Default::default());
    s.controller.adp_mut().expect("ADP controller").weights_file = None;
    s.run.duration = 2.0;
    s.run.steady_window_start = Some(0.0);
    s
}

#[test]
fn hover_pwm_balances_gravity() {
    let v = Vehicle::default();
    let u = v.hover_pwm();
    assert!((u - v.mass * v.gravity / (4.0 * v.k_t)).abs() < 1e-15);
    let x = RigidBodyState::default();
    let w = v.wrench_from_pwm(&Vector4::repeat(u));
    let d = rigid_body_derivative(&v, &x, &w, &Vector3::zeros(), &Vector3::zeros());
    assert!(
        d.velocity.norm() < 1e-12,
        "hover acceleration {:?}",
        d.velocity
    );
    assert!(d.body_rates.norm() < 1e-12);
    // Held through the whole closed loop for 2 s, the vehicle does not move.
    let mut sim =
        Simulation::with_controller(&hover_scenario(), Box::new(FixedPwm(Vector4::repeat(u))));
    sim.run_until(2.0).expect("hover run");
    assert!(
        sim.plant().body.position.norm() < 1e-9,
        "drifted to {:?}",
        sim.plant().body.position
    );
}

#[test]
fn free_fall_follows_half_g_t_squared() {
    let mut s = hover_scenario();
    s.vehicle.drag = [0.0; 3];
    let mut sim = Simulation::with_controller(&s, Box::new(FixedPwm(Vector4::zeros())));
    sim.run_until(1.0).expect("free fall");
    let z = sim.plant().body.position[2];
    let expected = -0.5 * s.vehicle.gravity * 1.0;
    assert!((z - expected).abs() < 1e-9, "z = {z}, expected {expected}");
    assert!((sim.plant().body.velocity[2] + s.vehicle.gravity).abs() < 1e-9);
}

#[test]
fn mixer_and_its_inverse_are_identity() {
    let v = Vehicle::default();
    let m = v.mixer_matrix();
    for k in 0..50 {
        let f = k as f64;
        let w = Wrench {
            thrust: 5.0 + f.sin() * 4.0,
            torque: Vector3::new(
                0.3 * (1.3 * f).cos(),
                -0.2 * (0.7 * f).sin(),
                0.05 * (2.1 * f).cos(),
            ),
        };
        let pwm = v.pwm_from_wrench(&w);
        let back = v.wrench_from_pwm(&pwm);
        assert!((back.thrust - w.thrust).abs() < 1e-12);
        assert!((back.torque - w.torque).norm() < 1e-12);
        // The closed-form wrench equals the eq. 11 matrix product.
        let col = m * pwm;
        assert!(
            (col[0] - back.thrust).abs() < 1e-12
                && (col.fixed_rows::<3>(1) - back.torque).norm() < 1e-12
        );
    }
    // Rotor layout of eq. 11: more PWM on rotor 2 rolls positive, on rotor 1 pitches positive,
    // on rotors 1 and 3 yaws positive.
    let base = Vector4::repeat(0.4);
    let roll = v.wrench_from_pwm(&(base + Vector4::new(0.0, 0.1, 0.0, 0.0)));
    assert!(roll.torque[0] > 0.0 && roll.torque[1].abs() < 1e-15);
    let pitch = v.wrench_from_pwm(&(base + Vector4::new(0.1, 0.0, 0.0, 0.0)));
    assert!(pitch.torque[1] > 0.0 && pitch.torque[0].abs() < 1e-15 && pitch.torque[2] > 0.0);
    assert!(m.try_inverse().is_some());
    // The documented placement (rotor 1 on -x, 2 on +y, 3 on +x, 4 on -y, z up) gives eq. 11 by
    // tau = r x F for the thrust part.
    let arms = [
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::y(),
        Vector3::x(),
        Vector3::new(0.0, -1.0, 0.0),
    ];
    for (i, arm) in arms.iter().enumerate() {
        let mut pwm = Vector4::zeros();
        pwm[i] = 0.5;
        let w = v.wrench_from_pwm(&pwm);
        let r_cross_f = (arm * v.arm_length).cross(&Vector3::new(0.0, 0.0, v.k_t * 0.5));
        assert!(
            (w.torque.xy() - r_cross_f.xy()).norm() < 1e-12,
            "rotor {}",
            i + 1
        );
    }
}

#[test]
fn rotation_matrix_is_orthonormal_and_matches_euler_rate_map() {
    for k in 0..40 {
        let f = k as f64;
        let att = Vector3::new(
            1.4 * (0.37 * f).sin(),
            1.4 * (0.53 * f).cos(),
            3.0 * (0.21 * f).sin(),
        );
        let r = world_from_body(&att);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        let w = euler_rates_from_body_rates(&att) * body_rates_from_euler_rates(&att);
        assert!((w - Matrix3::identity()).norm() < 1e-9);
    }
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w[2], w[1], w[2], 0.0, -w[0], -w[1], w[0], 0.0)
}

/// The Euler-angle model (eqs. 1-7) against an independent rotation-matrix integration
/// (R' = R [omega]x, v' = (R e3 T - m g e3 - k v + d)/m) under the same time-varying inputs.
#[test]
fn euler_model_agrees_with_rotation_matrix_integration() {
    let v = Vehicle::default();
    let inputs = |t: f64| {
        let w = Wrench {
            thrust: 19.0 + 2.0 * (1.3 * t).sin(),
            torque: Vector3::new(
                0.02 * (2.0 * t).sin(),
                0.015 * (1.7 * t).cos(),
                0.01 * (0.9 * t).sin(),
            ),
        };
        (
            w,
            Vector3::new(0.3 * t.sin(), 0.2, -0.1),
            Vector3::new(0.01, -0.02 * t.cos(), 0.005),
        )
    };
    let h = 1e-3;
    let mut x = RigidBodyState {
        attitude: Vector3::new(0.1, -0.2, 0.3),
        ..Default::default()
    };
    let mut r = world_from_body(&x.attitude);
    let (mut p, mut vel, mut w) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    let inertia = v.inertia_matrix();
    let inv_inertia = inertia.try_inverse().expect("inertia invertible");
    let rm = |r: &Matrix3<f64>, vel: &Vector3<f64>, w: &Vector3<f64>, t: f64| {
        let (wr, dp, da) = inputs(t);
        let acc = (r * Vector3::z() * wr.thrust
            - Vector3::z() * v.mass * v.gravity
            - Vector3::from(v.drag).component_mul(vel)
            + dp)
            / v.mass;
        let wdot = inv_inertia * (wr.torque + da - w.cross(&(inertia * w)));
        (r * skew(w), acc, wdot)
    };
    let mut t = 0.0;
    for _ in 0..3000 {
        // Euler-angle model, RK4.
        let f = |x: &RigidBodyState, t: f64| {
            let (wr, dp, da) = inputs(t);
            rigid_body_derivative(&v, x, &wr, &dp, &da)
        };
        let add = |a: &RigidBodyState, k: f64, d: &RigidBodyState| RigidBodyState {
            position: a.position + d.position * k,
            velocity: a.velocity + d.velocity * k,
            attitude: a.attitude + d.attitude * k,
            body_rates: a.body_rates + d.body_rates * k,
        };
        let k1 = f(&x, t);
        let k2 = f(&add(&x, h / 2.0, &k1), t + h / 2.0);
        let k3 = f(&add(&x, h / 2.0, &k2), t + h / 2.0);
        let k4 = f(&add(&x, h, &k3), t + h);
        x = add(
            &add(&add(&add(&x, h / 6.0, &k1), h / 3.0, &k2), h / 3.0, &k3),
            h / 6.0,
            &k4,
        );
        // Rotation-matrix model, RK4.
        let (a1, b1, c1) = rm(&r, &vel, &w, t);
        let (a2, b2, c2) = rm(
            &(r + a1 * h / 2.0),
            &(vel + b1 * h / 2.0),
            &(w + c1 * h / 2.0),
            t + h / 2.0,
        );
        let (a3, b3, c3) = rm(
            &(r + a2 * h / 2.0),
            &(vel + b2 * h / 2.0),
            &(w + c2 * h / 2.0),
            t + h / 2.0,
        );
        let (a4, b4, c4) = rm(&(r + a3 * h), &(vel + b3 * h), &(w + c3 * h), t + h);
        p += (vel + (vel + b1 * h / 2.0) * 2.0 + (vel + b2 * h / 2.0) * 2.0 + (vel + b3 * h))
            * (h / 6.0);
        r += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        vel += (b1 + b2 * 2.0 + b3 * 2.0 + b4) * (h / 6.0);
        w += (c1 + c2 * 2.0 + c3 * 2.0 + c4) * (h / 6.0);
        t += h;
    }
    let r_euler = world_from_body(&x.attitude);
    assert!(
        (r_euler - r).norm() < 1e-7,
        "attitudes differ by {}",
        (r_euler - r).norm()
    );
    assert!((x.body_rates - w).norm() < 1e-8);
    assert!(
        (x.velocity - vel).norm() < 1e-7,
        "velocities differ by {}",
        (x.velocity - vel).norm()
    );
    assert!(
        (x.position - p).norm() < 1e-6,
        "positions differ by {}",
        (x.position - p).norm()
    );
    assert!(x.position.norm() > 0.1, "the test must move the vehicle");
}

/// Theorem 1: for a constant disturbance the estimation error decays as exp(-lambda t) with
/// lambda = l g (60 / m for position, 5 / I for attitude), whatever the controller does.
#[test]
fn observers_converge_to_a_constant_disturbance_at_the_theorem_1_rate() {
    let mut s = hover_scenario();
    s.reference = ReferenceSpec::Hover(Hover {
        position: [0.0, 0.0, 1.0],
        yaw: Default::default(),
    });
    let d_p = [0.4, -0.3, 0.2];
    let d_a = [0.02, -0.01, 0.015];
    s.disturbance = DisturbanceSpec::Constant(Constant {
        force: d_p,
        torque: d_a,
    });
    s.run.record_rate = 1000.0;
    s.controller.adp_mut().expect("ADP controller").learning = false;
    let mut sim = Simulation::new(&s).expect("scenario");
    sim.run_until(0.2).expect("run");
    let obs_p = DisturbanceObserver {
        gain: Vector3::repeat(60.0),
        input_gain: Vector3::repeat(1.0 / s.vehicle.mass),
    };
    let rate_p = obs_p.convergence_rate()[0];
    let rate_a = [
        5.0 / s.vehicle.inertia[0],
        5.0 / s.vehicle.inertia[1],
        5.0 / s.vehicle.inertia[2],
    ];
    let rec = sim.recording();
    for idx in [1usize, 2, 5, 20, 50, 100] {
        let smp = &rec.samples[idx];
        let t = smp.t;
        for k in 0..3 {
            let err = d_p[k] - smp.d_p_hat()[k];
            let predicted = d_p[k] * (-rate_p * t).exp();
            assert!(
                (err - predicted).abs() < 1e-6 * d_p[k].abs().max(1e-3),
                "d_p[{k}] at t={t}: {err} vs {predicted}"
            );
            let err_a = d_a[k] - smp.d_a_hat()[k];
            let predicted_a = d_a[k] * (-rate_a[k] * t).exp();
            assert!(
                (err_a - predicted_a).abs() < 1e-5 * d_a[k].abs(),
                "d_a[{k}] at t={t}: {err_a} vs {predicted_a}"
            );
        }
    }
}

/// The sparse gradients of both critic bases agree with central finite differences of the terms.
#[test]
fn critic_basis_gradients_match_finite_differences() {
    use quadsim::control::adp::basis::{ATTITUDE_BASIS, POSITION_BASIS, power_table};
    let e = [0.3, -0.2, 0.15, -0.4, 0.25, 0.1];
    let h = 1e-6;
    for m in POSITION_BASIS.iter().chain(ATTITUDE_BASIS.iter()) {
        let (gi, gj) = m.gradient_from_powers(&power_table(&e));
        let mut numeric = [0.0; 6];
        for (k, n) in numeric.iter_mut().enumerate() {
            let (mut lo, mut hi) = (e, e);
            lo[k] -= h;
            hi[k] += h;
            *n = (m.value(&hi) - m.value(&lo)) / (2.0 * h);
        }
        let mut analytic = [0.0; 6];
        analytic[m.i as usize] += gi;
        analytic[m.j as usize] += gj;
        for k in 0..6 {
            assert!(
                (analytic[k] - numeric[k]).abs() < 1e-8,
                "{m:?}: d/de{k} {} vs {}",
                analytic[k],
                numeric[k]
            );
        }
    }
}

/// The built-in `strong-disturbance` (twice the paper's coefficients) stays within what the
/// rotors can do: at hover thrust the PWM that cancels its torque lies in [0, 1] at every instant
/// of the 40 s run. With the coefficients tripled the torque is out of reach, whatever the
/// thrust, for part of the run from about t = 1.2 s: no controller can then keep the attitude
/// (docs/paper.md §11.2). The rotors' wrench is eq. 11 written out here and solved by LU; the
/// disturbance torque is the paper's (Section 5) from the scenario's coefficients.
#[test]
fn the_strong_disturbance_stays_within_the_rotors_authority() {
    let s = Scenario::builtin("strong-disturbance").expect("built-in");
    let quadsim::disturbance::DisturbanceSpec::Paper(d) = &s.disturbance else {
        panic!("strong-disturbance uses the paper's disturbance");
    };
    let v = &s.vehicle;
    let (kt, ko, l) = (v.k_t, v.k_o, v.arm_length);
    #[rustfmt::skip]
    let mixer = nalgebra::Matrix4::new(
        kt,     kt,     kt,      kt,
        0.0,    kt * l, 0.0,     -kt * l,
        kt * l, 0.0,    -kt * l, 0.0,
        ko,     -ko,    ko,      -ko,
    );
    let lu = mixer.lu();
    let torque_of = |scale: f64, t: f64| {
        let (ba, aa) = (d.torque_bias, d.torque_amplitude);
        let (s1, c1, sh) = (t.sin(), t.cos(), (0.5 * t).sin());
        Vector3::new(
            ba[0] + aa * (s1 + sh),
            ba[1] + aa * (c1 + sh),
            ba[2] + aa * s1 * sh,
        ) * scale
    };
    let hover = v.mass * v.gravity;
    let (mut lowest, mut highest) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut out_of_reach = Vec::new();
    for k in 0..=40_000 {
        let t = k as f64 * 1e-3;
        let tau = -torque_of(1.0, t);
        let pwm = lu
            .solve(&Vector4::new(hover, tau[0], tau[1], tau[2]))
            .expect("eq. 11 is invertible");
        lowest = lowest.min(pwm.min());
        highest = highest.max(pwm.max());
        // Tripled: with the roll and pitch torques fixed (p2 - p4 and p1 - p3), the largest yaw
        // torque any thrust allows is k_o (2 - |p1 - p3| - |p2 - p4|) (rotors 1 and 3 at the top
        // of their range, 2 and 4 at the bottom).
        let tau3 = -torque_of(1.5, t);
        let (d13, d24) = (tau3[1] / (kt * l), tau3[0] / (kt * l));
        if tau3[2].abs() > ko * (2.0 - d13.abs() - d24.abs()) {
            out_of_reach.push(t);
        }
    }
    assert!(
        lowest > 0.0 && highest < 1.0,
        "PWM to cancel the torque at hover: {lowest:.3} to {highest:.3}"
    );
    let first = out_of_reach
        .first()
        .copied()
        .expect("tripled is out of reach");
    assert!(
        (1.0..1.5).contains(&first) && out_of_reach.len() > 2_000,
        "tripled: out of reach from t = {first} s for {} ms",
        out_of_reach.len()
    );
}
