//! Reproduction of the paper's results (Section 5, the targets of docs/paper.md §9).

use std::sync::OnceLock;

use quadsim::control::CriticWeights;
use quadsim::scenario::Scenario;
use quadsim::sim::{Metrics, PAPER_W_C1, Simulation};

mod independent;
use independent::kleinman;

struct Learned {
    weights: CriticWeights,
    metrics: Metrics,
    initial_w_c2: Vec<f64>,
}

/// The paper's learning phase, run once for every test of this file.
fn learned() -> &'static Learned {
    static CELL: OnceLock<Learned> = OnceLock::new();
    CELL.get_or_init(|| {
        let s = Scenario::builtin("paper-learning").expect("built-in learning scenario");
        let mut sim = Simulation::new(&s).expect("learning scenario builds");
        sim.run_to_end(|_| {})
            .expect("learning phase stays within its limits");
        let metrics = sim.metrics();
        Learned {
            weights: sim.weights().expect("the ADP controller has critics"),
            initial_w_c2: metrics.initial_w_c2.clone(),
            metrics,
        }
    })
}

fn riccati_w_c1(s: &Scenario) -> [f64; 9] {
    let v = &s.vehicle;
    let c = &s.controller.adp().unwrap().position_critic;
    let mut w = [0.0; 9];
    for axis in 0..3 {
        let [p11, p12, p22] = kleinman(
            v.drag[axis] / v.mass,
            1.0 / v.mass,
            c.q[axis],
            c.q[axis + 3],
            c.r[axis],
        );
        // Basis [ex², ex·evx, ey², ey·evy, ez², ez·evz, evx², evy², evz²].
        w[2 * axis] = p11;
        w[2 * axis + 1] = 2.0 * p12;
        w[6 + axis] = p22;
    }
    w
}

#[test]
fn riccati_weights_of_q1_r1_are_the_printed_w_c1() {
    let s = Scenario::builtin("paper-learning").expect("scenario");
    let w = riccati_w_c1(&s);
    for (k, (a, b)) in w.iter().zip(PAPER_W_C1).enumerate() {
        assert!(
            ((a - b) / b).abs() < 5e-4,
            "entry {k}: Riccati {a} vs printed {b}"
        );
    }
    // The library's closed form agrees with the independent iteration.
    let lib = quadsim::control::adp::position_riccati_weights(
        &s.vehicle,
        &s.controller.adp().unwrap().position_critic,
    )
    .expect("riccati");
    for (a, b) in w.iter().zip(lib) {
        assert!((a - b).abs() < 1e-9);
    }
}

#[test]
fn learning_brings_w_c1_within_one_percent_of_the_paper_and_keeps_it_there() {
    let l = learned();
    let m = &l.metrics;
    assert!(
        m.initial_w_c1.iter().all(|w| *w == 3.0),
        "learning must start from the admissible guess, not the answer"
    );
    let since = m
        .w_c1_within_1pct_since
        .expect("W_c1 never stayed within 1 % of the printed weights");
    println!(
        "W_c1 within 1 % of the paper's printed weights from t = {since:.1} s to the end (600 s)"
    );
    assert!(since < 500.0, "W_c1 entered the 1 % band only at {since} s");
    for (k, (w, p)) in l.weights.w_c1.iter().zip(PAPER_W_C1).enumerate() {
        assert!(((w - p) / p).abs() < 0.01, "W_c1[{k}] = {w}, paper {p}");
    }
}

#[test]
fn learned_w_c1_equals_the_riccati_solution_of_the_scenario() {
    let s = Scenario::builtin("paper-learning").expect("scenario");
    let target = riccati_w_c1(&s);
    for (k, (w, r)) in learned().weights.w_c1.iter().zip(target).enumerate() {
        assert!(((w - r) / r).abs() < 0.01, "W_c1[{k}] = {w}, Riccati {r}");
    }
}

#[test]
fn w_c2_starts_from_riccati_and_stays_bounded() {
    // Whether the attitude critic learns is tested in tests/learning.rs (with its stabilising term
    // off, from half and twice the Riccati weights): with the paper's law and rates it barely moves.
    let l = learned();
    let first = &l.initial_w_c2;
    // The initial attitude weights are the linearised Riccati solution (phi axis: 0.748, 0.060, 0.0225).
    assert!(
        (first[0] - 0.748).abs() < 1e-3
            && (first[1] - 0.06).abs() < 1e-3
            && (first[6] - 0.0225).abs() < 1e-3
    );
    assert!(
        l.weights
            .w_c2
            .iter()
            .all(|w| w.is_finite() && w.abs() < 5.0),
        "W_c2 unbounded: {:?}",
        l.weights.w_c2
    );
}

fn tracking(observers: bool) -> Metrics {
    let mut s = Scenario::builtin("paper-tracking").expect("scenario");
    s.controller.adp_mut().unwrap().observers.enabled = observers;
    let mut sim =
        Simulation::with_weights(&s, Some(&learned().weights)).expect("tracking scenario");
    sim.run_to_end(|_| {}).expect("tracking run");
    sim.metrics()
}

/// Bounds measured on the paper's tracking run (README, "Reproduction").
const STEADY_POSITION_ERROR_BOUND: f64 = 0.06; // m, max norm for t >= 20 s
const STEADY_YAW_ERROR_BOUND: f64 = 0.005; // rad

#[test]
fn frozen_learned_weights_track_the_helix_and_observers_follow_the_disturbances() {
    let m = tracking(true);
    println!("{m:#?}");
    assert!(
        m.position_error_norm_max_steady < STEADY_POSITION_ERROR_BOUND,
        "steady error {}",
        m.position_error_norm_max_steady
    );
    assert!(
        m.yaw_max_abs_steady < STEADY_YAW_ERROR_BOUND,
        "steady yaw error {}",
        m.yaw_max_abs_steady
    );
    // The initial error of 0.5 m (x and z) decays: the steady RMS is far below it.
    assert!(m.position_rms_steady.iter().all(|e| *e < 0.03));
    for k in 0..3 {
        assert!(
            m.d_p_estimation_rms[k] < 0.05 * m.d_p_rms[k],
            "d_p[{k}] estimation RMS {}",
            m.d_p_estimation_rms[k]
        );
        assert!(
            m.d_a_estimation_rms[k] < 0.05 * m.d_a_rms[k],
            "d_a[{k}] estimation RMS {}",
            m.d_a_estimation_rms[k]
        );
    }
    assert!(
        m.pwm_range[0] > 0.0 && m.pwm_range[1] < 1.0,
        "PWM left (0, 1): {:?}",
        m.pwm_range
    );
    assert_eq!(m.saturated_fraction, 0.0);
}

#[test]
fn without_observers_the_steady_error_is_several_times_larger() {
    let with = tracking(true);
    let without = tracking(false);
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let ratio = norm(without.position_rms_steady) / norm(with.position_rms_steady);
    println!("steady RMS error without / with observers: {ratio:.1}");
    assert!(ratio > 5.0, "ratio only {ratio}");
    assert!(without.tilt_error_max_abs > 5.0 * with.tilt_error_max_abs);
}

#[test]
fn shipped_tracking_scenario_uses_learned_weights_that_reach_the_paper() {
    let s = Scenario::builtin("paper-tracking").expect("scenario");
    let w = s
        .load_weights()
        .expect("weights file")
        .expect("tracking names a weights file");
    for (k, (a, p)) in w.w_c1.iter().zip(PAPER_W_C1).enumerate() {
        assert!(((a - p) / p).abs() < 0.01, "shipped W_c1[{k}] = {a}");
    }
}

#[test]
fn same_scenario_and_seed_give_bit_identical_recordings() {
    let mut s = Scenario::builtin("paper-learning").expect("scenario");
    s.run.duration = 5.0;
    s.run.steady_window_start = Some(1.0);
    s.run.record_rate = 1000.0;
    let run = || {
        let mut sim = Simulation::new(&s).expect("scenario");
        sim.run_to_end(|_| {}).expect("run");
        sim.take_recording()
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), b.len());
    let bits = |r: &quadsim::telemetry::Recording| -> Vec<u64> {
        r.samples
            .iter()
            .flat_map(|s| {
                let critics = s.critics.expect("the paper's controller has critics");
                let mut v: Vec<u64> = s
                    .position
                    .iter()
                    .chain(&s.attitude)
                    .chain(&s.d_p_hat())
                    .chain(&critics.w_c1)
                    .chain(&critics.w_c2)
                    .chain(&s.pwm)
                    .map(|x| x.to_bits())
                    .collect();
                v.push(critics.hjb_residual[0].to_bits());
                v
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
    // A different seed draws another probing signal.
    let mut s2 = s.clone();
    s2.seed = 8;
    let mut sim = Simulation::new(&s2).expect("scenario");
    sim.run_to_end(|_| {}).expect("run");
    assert_ne!(
        sim.recording().samples.last().map(|x| x.position),
        a.samples.last().map(|x| x.position)
    );
}

/// The PD baseline (no observers, no learning) flies the same helix under the same disturbances:
/// it stays up, and the paper's controller with observers tracks it several times better.
#[test]
fn pd_baseline_tracks_the_helix_worse_than_the_paper_controller() {
    // The built-in scenario with `kind = "pd"`: the paper's tracking run otherwise.
    let s = Scenario::builtin("pd-baseline").expect("scenario");
    assert_eq!(s.controller.kind_name(), "pd");
    let mut sim = Simulation::new(&s).expect("builds from the scenario");
    sim.run_to_end(|_| {})
        .expect("the PD baseline stays within the limits");
    let baseline = sim.metrics();
    let adp = tracking(true);
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let ratio = norm(baseline.position_rms_steady) / norm(adp.position_rms_steady);
    println!(
        "PD baseline steady RMS {:?} m, max norm {:.3} m; ADP + observers {:?} m; ratio {ratio:.1}",
        baseline.position_rms_steady,
        baseline.position_error_norm_max_steady,
        adp.position_rms_steady
    );
    assert_eq!(baseline.controller, "PD baseline");
    assert!(baseline.position_error_norm_max_steady < 1.0);
    assert!(ratio > 3.0, "ratio only {ratio}");
}
