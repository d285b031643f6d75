//! The critics' learning, checked against independent computations and over many probing seeds.
//!
//! - The weight-update law (eq. 45 / 76) on the linear position error system: at the Riccati weights
//!   (computed here by Newton-Kleinman, independently of the library) the HJB residual (eq. 43) and
//!   the update vanish for any error; away from them, the law drives the weights to them.
//! - The position critic of the paper's learning scenario reaches the paper's printed W_c1 for
//!   several probing seeds; with learning off it does not.
//! - The attitude critic (beyond the paper, `error_reference`) converges to the Riccati solution of
//!   the linearised attitude error from half and from twice it, with the stabilising term off; the
//!   paper's own law from the same start does not get there.

use quadsim::control::adp::basis::{ATTITUDE_BASIS, POSITION_BASIS};
use quadsim::control::adp::critic::{CriticSettings, regressor_scales};
use quadsim::scenario::Scenario;
use quadsim::sim::{Metrics, PAPER_W_C1, Simulation};

mod independent;
use independent::kleinman;

/// Per-axis `(p11, p12, p22)` of a subsystem `e_p' = e_v, e_v' = -a e_v + b u`.
fn axis_riccati(a: [f64; 3], b: [f64; 3], q: &[f64; 6], r: &[f64; 3]) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|k| kleinman(a[k], b[k], q[k], q[k + 3], r[k]))
}

/// A tiny deterministic generator for the test's random errors (xorshift64*).
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn error(&mut self, scale: f64) -> [f64; 6] {
        [(); 6].map(|_| scale * self.uniform())
    }
}

/// The position critic of the paper's scenario, as the library's critic settings, with the given
/// per-term rates (all 1: the paper's law).
fn position_critic(s: &Scenario, term_rate: [f64; 9]) -> CriticSettings<9> {
    let c = &s.controller.adp().unwrap().position_critic;
    CriticSettings {
        basis: POSITION_BASIS,
        q: c.q,
        r: c.r,
        input_gain: [1.0 / s.vehicle.mass; 3],
        alpha_1: c.alpha_1,
        alpha_2: 0.0,
        alpha_3: s.controller.adp().unwrap().alpha_3,
        weight_floor: None,
        term_rate,
    }
}

/// The HJB residual (eq. 43) of `V = e^T P e` written out with matrices: with `nabla V = 2 P e`,
/// `u = -1/2 R^-1 g^T nabla V` (eq. 42), `e_c = e^T Q e + nabla V^T (f + g u) + u^T R u`.
fn hjb_residual_of_quadratic(
    p: &[[f64; 3]; 3],
    a: [f64; 3],
    b: [f64; 3],
    q: &[f64; 6],
    r: &[f64; 3],
    e: &[f64; 6],
) -> f64 {
    let mut out = 0.0;
    for k in 0..3 {
        let (ep, ev) = (e[k], e[k + 3]);
        let [p11, p12, p22] = p[k];
        let grad = [2.0 * (p11 * ep + p12 * ev), 2.0 * (p12 * ep + p22 * ev)];
        let u = -0.5 * b[k] * grad[1] / r[k];
        let f = [ev, -a[k] * ev + b[k] * u];
        out += q[k] * ep * ep + q[k + 3] * ev * ev + grad[0] * f[0] + grad[1] * f[1] + r[k] * u * u;
    }
    out
}

/// `[p11, 2 p12, p22]` of each axis in the position basis
/// `[ex², ex·evx, ey², ey·evy, ez², ez·evz, evx², evy², evz²]`.
fn position_weights(p: &[[f64; 3]; 3]) -> [f64; 9] {
    let mut w = [0.0; 9];
    for k in 0..3 {
        w[2 * k] = p[k][0];
        w[2 * k + 1] = 2.0 * p[k][1];
        w[6 + k] = p[k][2];
    }
    w
}

fn position_system(s: &Scenario) -> ([f64; 3], [f64; 3]) {
    let v = &s.vehicle;
    (v.drag.map(|k| k / v.mass), [1.0 / v.mass; 3])
}

fn drift(a: [f64; 3], e: &[f64; 6]) -> [f64; 6] {
    [e[3], e[4], e[5], -a[0] * e[3], -a[1] * e[4], -a[2] * e[5]]
}

#[test]
fn at_the_riccati_weights_the_hjb_residual_and_the_update_vanish_for_any_error() {
    let s = Scenario::builtin("paper-learning").expect("scenario");
    let (a, b) = position_system(&s);
    let c = &s.controller.adp().unwrap().position_critic;
    let p = axis_riccati(a, b, &c.q, &c.r);
    let w_star = position_weights(&p);
    let critic = position_critic(&s, [1.0; 9]);
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut w_dot = [0.0; 9];
    for _ in 0..1000 {
        let e = rng.error(2.0);
        let cost: f64 = (0..6).map(|k| c.q[k] * e[k] * e[k]).sum();
        let ev = critic.evaluate(&e, &drift(a, &e), &w_star, true, &mut w_dot);
        // The independent formula gives the same (zero) residual.
        let independent = hjb_residual_of_quadratic(&p, a, b, &c.q, &c.r, &e);
        assert!(independent.abs() < 1e-9 * cost.max(1.0), "{independent}");
        assert!(
            ev.hjb_residual.abs() < 1e-9 * cost.max(1.0),
            "e = {e:?}: residual {} at the Riccati weights",
            ev.hjb_residual
        );
        assert!(w_dot.iter().all(|d| d.abs() < 1e-9), "W_dot = {w_dot:?}");
    }
}

#[test]
fn away_from_the_riccati_weights_the_residual_matches_the_independent_formula() {
    let s = Scenario::builtin("paper-learning").expect("scenario");
    let (a, b) = position_system(&s);
    let c = &s.controller.adp().unwrap().position_critic;
    let p = axis_riccati(a, b, &c.q, &c.r);
    let critic = position_critic(&s, [1.0; 9]);
    let mut rng = Rng(42);
    for _ in 0..200 {
        // A random quadratic value function, written as P per axis and as basis weights.
        let p_other = p.map(|[p11, p12, p22]| {
            [
                p11 * (1.0 + 0.5 * rng.uniform()),
                p12 * (1.0 + 0.5 * rng.uniform()),
                p22 * (1.0 + 0.5 * rng.uniform()),
            ]
        });
        let w = position_weights(&p_other);
        let e = rng.error(1.0);
        let mut w_dot = [0.0; 9];
        let lib = critic
            .evaluate(&e, &drift(a, &e), &w, false, &mut w_dot)
            .hjb_residual;
        let independent = hjb_residual_of_quadratic(&p_other, a, b, &c.q, &c.r, &e);
        assert!(
            (lib - independent).abs() < 1e-9 * (1.0 + independent.abs()),
            "library {lib}, independent {independent}"
        );
    }
}

/// Runs the update law on random errors (each held for `dt`) from `w0`, returns the final weights.
fn learn_on_random_errors(
    critic: &CriticSettings<9>,
    a: [f64; 3],
    w0: [f64; 9],
    learn: bool,
) -> [f64; 9] {
    let mut rng = Rng(7);
    let mut w = w0;
    let mut w_dot = [0.0; 9];
    for _ in 0..300_000 {
        // Errors of a few decimetres: |sigma| about 1, where the normalisation leaves the step large.
        let e = rng.error(0.3);
        critic.evaluate(&e, &drift(a, &e), &w, learn, &mut w_dot);
        for (wk, d) in w.iter_mut().zip(&w_dot) {
            *wk += 0.02 * d;
        }
    }
    w
}

#[test]
fn away_from_the_riccati_weights_the_law_drives_them_there() {
    let s = Scenario::builtin("paper-learning").expect("scenario");
    let (a, b) = position_system(&s);
    let c = &s.controller.adp().unwrap().position_critic;
    let w_star = position_weights(&axis_riccati(a, b, &c.q, &c.r));
    let rel = |w: &[f64; 9]| {
        w.iter()
            .zip(&w_star)
            .map(|(x, y)| ((x - y) / y).abs())
            .fold(0.0, f64::max)
    };
    for start in [0.5, 2.0] {
        let w0 = w_star.map(|w| start * w);
        // The paper's law, and the same law on the scaled regressor (the per-term rates of
        // `error_reference`): both have the Riccati weights as their fixed point.
        let scaled =
            regressor_scales(&POSITION_BASIS, Some(&[0.5, 0.5, 0.5, 0.6, 0.6, 0.6])).map(|d| d * d);
        for rates in [[1.0; 9], scaled] {
            let critic = position_critic(&s, rates);
            let w = learn_on_random_errors(&critic, a, w0, true);
            assert!(
                rel(&w) < 1e-3,
                "from {start} x Riccati: {:.2e} away after learning ({w:?})",
                rel(&w)
            );
            // Learning switched off: nothing moves.
            let frozen = learn_on_random_errors(&critic, a, w0, false);
            assert_eq!(frozen, w0);
        }
    }
}

/// The learning scenario with this probing seed, or a variant of it.
fn learn(mut s: Scenario, seed: u64) -> Metrics {
    s.controller.adp_mut().unwrap().probing.seed = Some(seed);
    let mut sim = Simulation::new(&s).expect("scenario builds");
    sim.run_to_end(|_| {})
        .unwrap_or_else(|e| panic!("{} seed {seed}: {e}", s.name));
    sim.metrics()
}

/// Runs `runs` on both cores (each run is deterministic on its own).
fn in_parallel<T: Send>(runs: Vec<Box<dyn FnOnce() -> T + Send>>) -> Vec<T> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = runs.into_iter().map(|r| scope.spawn(r)).collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("run panicked"))
            .collect()
    })
}

#[test]
fn w_c1_reaches_the_printed_weights_for_several_probing_seeds() {
    let base = Scenario::builtin("paper-learning").expect("scenario");
    assert!(
        base.controller
            .adp()
            .unwrap()
            .position_critic
            .weight_floor
            .is_none()
    );
    assert_eq!(base.controller.adp().unwrap().position_critic.alpha_1, 5.0);
    let seeds = [1u64, 4, 9, 13];
    let runs = seeds
        .iter()
        .map(|&seed| {
            let s = base.clone();
            Box::new(move || learn(s, seed)) as Box<dyn FnOnce() -> Metrics + Send>
        })
        .collect();
    for (seed, m) in seeds.iter().zip(in_parallel(runs)) {
        let since = m.w_c1_within_1pct_since.unwrap_or(f64::INFINITY);
        println!(
            "seed {seed}: in the 1 % band from {since:.1} s, final error {:.3} %",
            100.0 * m.w_c1_max_rel_error_paper
        );
        assert!(
            since < 600.0,
            "seed {seed}: W_c1 not in the 1 % band at the end"
        );
        for (k, (w, p)) in m.final_w_c1.iter().zip(PAPER_W_C1).enumerate() {
            assert!(
                ((w - p) / p).abs() < 0.01,
                "seed {seed}: W_c1[{k}] = {w}, paper {p}"
            );
        }
    }
    // With the position critic's learning off, the weights stay at the admissible guess.
    let mut off = base.clone();
    off.controller.adp_mut().unwrap().position_critic.learn = false;
    off.run.duration = 60.0;
    off.run.steady_window_start = Some(30.0);
    let m = learn(off, 1);
    assert!(m.w_c1_within_1pct_since.is_none());
    assert!(m.final_w_c1.iter().all(|w| *w == 3.0));
}

/// The Riccati W_c2 of the linearised attitude error, computed here: per axis `e_a' = e_w`,
/// `e_w' = tau / I`, in the first 12 basis terms
/// `[ephi², ephi·ep, etheta², etheta·eq, epsi², epsi·er, ep², ep·eq, ep·er, eq², eq·er, er²]`.
fn attitude_riccati(s: &Scenario) -> [f64; 33] {
    let c = &s.controller.adp().unwrap().attitude_critic;
    let p = axis_riccati([0.0; 3], s.vehicle.inertia.map(|i| 1.0 / i), &c.q, &c.r);
    let mut w = [0.0; 33];
    for k in 0..3 {
        w[2 * k] = p[k][0];
        w[2 * k + 1] = 2.0 * p[k][1];
    }
    (w[6], w[9], w[11]) = (p[0][2], p[1][2], p[2][2]);
    w
}

/// Largest deviation of the 21 quadratic attitude weights from the Riccati ones: relative where
/// the Riccati weight is non-zero, else relative to `sqrt(w_ii w_jj)` of the two squares.
fn quadratic_deviation(w: &[f64], riccati: &[f64; 33]) -> f64 {
    let square = |i: u8| {
        ATTITUDE_BASIS
            .iter()
            .position(|m| m.a == 2 && m.b == 0 && m.i == i)
            .map(|k| riccati[k])
            .expect("square term")
    };
    ATTITUDE_BASIS
        .iter()
        .enumerate()
        .filter(|(_, m)| m.a + m.b == 2)
        .map(|(k, m)| {
            let scale = if riccati[k] != 0.0 {
                riccati[k].abs()
            } else {
                (square(m.i) * square(m.j)).sqrt()
            };
            (w[k] - riccati[k]).abs() / scale
        })
        .fold(0.0, f64::max)
}

#[test]
fn attitude_critic_learns_the_riccati_weights_from_half_and_twice_them() {
    let base = Scenario::builtin("attitude-learning").expect("scenario");
    assert_eq!(
        base.controller.adp().unwrap().attitude_critic.alpha_2,
        0.0,
        "no stabilising bias"
    );
    let riccati = attitude_riccati(&base);
    let mut runs: Vec<Box<dyn FnOnce() -> Metrics + Send>> = Vec::new();
    let cases = [(0.5, 2u64), (2.0, 2), (0.5, 5), (2.0, 5)];
    for (start, seed) in cases {
        let mut s = base.clone();
        s.controller
            .adp_mut()
            .unwrap()
            .attitude_critic
            .initial_weights =
            quadsim::control::adp::WeightInit::Values(riccati.map(|w| start * w).to_vec());
        runs.push(Box::new(move || learn(s, seed)));
    }
    // The paper's own law (no scaling, its alpha_21) from the same half-Riccati start.
    let mut paper_law = base.clone();
    paper_law
        .controller
        .adp_mut()
        .unwrap()
        .attitude_critic
        .error_reference = None;
    paper_law
        .controller
        .adp_mut()
        .unwrap()
        .attitude_critic
        .alpha_1 = 0.05;
    runs.push(Box::new(move || learn(paper_law, 2)));
    let results = in_parallel(runs);
    for ((start, seed), m) in cases.iter().zip(&results) {
        let dev = quadratic_deviation(&m.final_w_c2, &riccati);
        println!(
            "W_c2 from {start} x Riccati, seed {seed}: {:.2} % from Riccati",
            100.0 * dev
        );
        assert!(
            m.initial_w_c2[0] == start * riccati[0],
            "the run must start at {start} x Riccati"
        );
        assert!(
            dev < 0.05,
            "from {start} x Riccati, seed {seed}: {:.2} % away",
            100.0 * dev
        );
        assert!(m.w_c1_within_1pct_since.is_some(), "W_c1 must still learn");
    }
    let dev = quadratic_deviation(&results[4].final_w_c2, &riccati);
    println!(
        "the paper's law from 0.5 x Riccati: {:.1} % from Riccati",
        100.0 * dev
    );
    assert!(
        dev > 0.3,
        "the paper's law was expected not to learn W_c2 in 600 s"
    );
}

#[test]
fn the_attitude_learning_scenario_round_trips_through_toml() {
    let s = Scenario::builtin("attitude-learning").expect("scenario");
    assert_eq!(
        s.controller.adp().unwrap().attitude_critic.initial_weights,
        quadsim::control::adp::WeightInit::RiccatiTimes(0.5)
    );
    let text = s.to_toml_string().expect("serialises");
    let back = Scenario::from_toml_str(&text, "round trip").expect("parses back");
    assert_eq!(back.controller, s.controller);
}
