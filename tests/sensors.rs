//! Sensor noise (`[sensors]`): the controller measures the true state plus Gaussian noise of the
//! configured sigmas, drawn once per step (or per sensor sample, held in between); the recorder
//! keeps both, and everything else stays on the true state. Also the telemetry channels: a run
//! publishes (and exports) only the groups its controller and scenario have.

use quadsim::export::{read_csv, write_csv};
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;
use quadsim::telemetry::{MeasuredState, Recording, Sample};

fn run(s: &Scenario) -> Simulation {
    let mut sim = Simulation::new(s).expect("the scenario builds");
    sim.run_to_end(|_| {})
        .expect("the run stays within its limits");
    sim
}

/// The noisy-sensors scenario, shortened, recording every step.
fn noisy(duration: f64) -> Scenario {
    let mut s = Scenario::builtin("noisy-sensors").expect("built-in scenario");
    s.run.duration = duration;
    s.run.record_rate = 1.0 / s.integrator.dt;
    s.run.steady_window_start = Some(0.5 * duration);
    s
}

/// measured - true of each quantity of a sample, in the order position, velocity, attitude,
/// body rates.
fn errors(s: &Sample) -> [[f64; 3]; 4] {
    let m: MeasuredState = s.measured.expect("a noisy run records the measured state");
    let d = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    [
        d(m.position, s.position),
        d(m.velocity, s.velocity),
        d(m.attitude, s.attitude),
        d(m.body_rates, s.body_rates),
    ]
}

/// The sample variance of independent N(0, sigma^2) draws, times (n - 1) / sigma^2, is
/// chi-square with n - 1 degrees of freedom: mean n - 1, standard deviation sqrt(2 (n - 1)). For
/// large n it is close to normal, so a bound of `z` standard deviations on the ratio
/// s^2 / sigma^2 is 1 +- z sqrt(2 / (n - 1)).
fn chi_square_ratio_bound(n: usize, z: f64) -> (f64, f64) {
    let dof = (n - 1) as f64;
    let half = z * (2.0 / dof).sqrt();
    (1.0 - half, 1.0 + half)
}

#[test]
fn measured_minus_true_has_the_configured_sigma_per_channel() {
    let s = noisy(6.0);
    let sim = run(&s);
    let rec = sim.recording();
    assert!(rec.channels.measured && !rec.channels.wind);
    let sigma = s.sensors.sigmas();
    let names = ["position", "velocity", "attitude", "body rates"];
    for (q, name) in names.iter().enumerate() {
        // Three axes of independent draws, one per recorded step.
        let e: Vec<f64> = rec.samples.iter().flat_map(|x| errors(x)[q]).collect();
        let n = e.len();
        let mean = e.iter().sum::<f64>() / n as f64;
        let var = e.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        let ratio = var / (sigma[q] * sigma[q]);
        // z = 5: a false failure has probability below 1e-6 per quantity.
        let (lo, hi) = chi_square_ratio_bound(n, 5.0);
        assert!(
            (lo..=hi).contains(&ratio),
            "{name}: s^2 / sigma^2 = {ratio:.4} outside [{lo:.4}, {hi:.4}] ({n} draws)"
        );
        // The mean of n draws has standard deviation sigma / sqrt(n).
        let mean_bound = 5.0 * sigma[q] / (n as f64).sqrt();
        assert!(
            mean.abs() < mean_bound,
            "{name}: mean {mean:e} > {mean_bound:e}"
        );
    }
    // The axes are independent: the correlation of x and y position noise is within sampling
    // error of zero (its standard deviation is 1 / sqrt(n)).
    let (xs, ys): (Vec<f64>, Vec<f64>) = rec
        .samples
        .iter()
        .map(|x| (errors(x)[0][0], errors(x)[0][1]))
        .unzip();
    let dot: f64 = xs.iter().zip(&ys).map(|(a, b)| a * b).sum();
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let corr = dot / (norm(&xs) * norm(&ys));
    assert!(corr.abs() < 5.0 / (xs.len() as f64).sqrt(), "corr {corr}");
}

#[test]
fn at_a_lower_sensor_rate_the_measurement_is_held_between_samples() {
    let mut s = noisy(1.0);
    let rate = 50.0;
    s.sensors.rate = Some(rate);
    let every = (1.0 / (rate * s.integrator.dt)).round() as usize;
    let sim = run(&s);
    let rec = sim.recording();
    assert_eq!(rec.len(), 1000);
    let sigma = s.sensors.sigmas();
    for (i, x) in rec.samples.iter().enumerate() {
        let sample = &rec.samples[i - i % every];
        // Between sensor samples the controller sees the sample's measurement, unchanged...
        assert_eq!(x.measured, sample.measured, "step {i}");
        // ...which at the sample instant was the true state plus noise of plausible size.
        if i % every == 0 {
            for (q, e) in errors(x).iter().enumerate() {
                assert!(
                    e.iter().all(|v| v.abs() < 6.0 * sigma[q]),
                    "step {i}: {e:?}"
                );
                assert!(e.iter().any(|v| *v != 0.0), "step {i}: no noise");
            }
        }
    }
    // The measurement changes at every sensor sample (the noise is drawn anew).
    for k in 1..rec.len() / every {
        assert_ne!(
            rec.samples[k * every].measured,
            rec.samples[k * every - 1].measured
        );
    }
}

#[test]
fn the_recorded_errors_and_the_metrics_are_of_the_true_state() {
    let sim = run(&noisy(2.0));
    for x in &sim.recording().samples {
        for k in 0..3 {
            assert_eq!(x.e1[k], x.position[k] - x.position_ref[k]);
            assert_eq!(x.e1[k + 3], x.velocity[k] - x.velocity_ref[k]);
            assert_eq!(x.e2[k], x.attitude[k] - x.attitude_ref[k]);
        }
    }
    // The metrics' RMS, recomputed here from the true position and the reference.
    let rec = sim.recording();
    let n = rec.len() as f64;
    let rms_x = (rec
        .samples
        .iter()
        .map(|x| (x.position[0] - x.position_ref[0]).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let m = sim.metrics();
    assert!(
        (m.position_rms[0] - rms_x).abs() < 1e-12 * (1.0 + rms_x),
        "{m:?}"
    );
}

fn bits(rec: &Recording) -> Vec<u64> {
    rec.samples
        .iter()
        .flat_map(|s| {
            let c = s.critics.expect("critics");
            s.position
                .iter()
                .chain(&s.velocity)
                .chain(&s.attitude)
                .chain(&s.body_rates)
                .chain(&s.e1)
                .chain(&s.d_p_hat())
                .chain(&c.w_c1)
                .chain(&s.pwm_cmd)
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn without_noise_the_run_is_bit_identical_to_one_without_the_section() {
    let mut plain = Scenario::builtin("paper-tracking").expect("built-in");
    plain.run.duration = 3.0;
    plain.run.steady_window_start = None;
    let text = format!(
        "{}\n[sensors]\nposition = 0.0\nvelocity = 0.0\nattitude = 0.0\nbody_rates = 0.0\n",
        toml::to_string(&plain).expect("serialises")
    );
    let zeros = Scenario::from_toml_str(&text, "zeros").expect("parses");
    assert_eq!(zeros.sensors, Default::default());
    let (a, b) = (run(&plain), run(&zeros));
    assert!(!a.recording().channels.measured);
    assert_eq!(bits(a.recording()), bits(b.recording()));
    assert_eq!(a.recording(), b.recording());
    let (ma, mb) = (a.metrics(), b.metrics());
    assert_eq!(
        serde_json::to_string(&ma).expect("json"),
        serde_json::to_string(&mb).expect("json")
    );
    // Any noise at all reaches the controller: the commands differ.
    let mut tiny = plain.clone();
    tiny.sensors.velocity = 1e-6;
    let c = run(&tiny);
    assert_ne!(bits(a.recording()), bits(c.recording()));
    assert!(c.recording().channels.measured);
}

#[test]
fn the_same_seed_gives_the_same_noise_and_another_seed_other_noise() {
    let s = noisy(0.5);
    let (a, b) = (run(&s), run(&s));
    assert_eq!(a.recording(), b.recording());
    let mut other = s.clone();
    other.sensors.seed = Some(12345);
    let c = run(&other);
    assert_ne!(
        a.recording().samples[10].measured,
        c.recording().samples[10].measured
    );
}

/// The paper's controller still tracks with motion-capture + IMU noise. The noise that matters is
/// the velocity noise through the position observer: its estimate is `z + L v` (eq. 70), so it
/// carries `L sigma_v` of white force noise (per step, dt apart), which the controller cancels
/// as if it were a disturbance. A second-order position loop `m (s^2 + 2 zeta w s + w^2)` driven by
/// white force noise of two-sided density `(L sigma_v)^2 dt` has the position variance
/// `(L sigma_v)^2 dt / (4 zeta w^3 m^2)`; with the loop's bandwidth w of about 1.2 rad/s and
/// damping near 1 (the Riccati gains of Q_1, R_1; src/control/adp/probing.rs) taken low, w = 1 rad/s
/// and zeta = 0.5, that bounds the noise's share of the error per axis: the steady RMS with noise
/// stays within the noiseless RMS plus three of it. The argument is linear: it holds while the
/// motors do not saturate (checked; at twice the velocity noise they do, and the bound fails).
#[test]
fn the_paper_controller_with_sensor_noise_still_tracks() {
    let noisy = Scenario::builtin("noisy-sensors").expect("built-in");
    let mut clean = noisy.clone();
    clean.sensors = Default::default();
    let with = run(&noisy).metrics();
    let without = run(&clean).metrics();
    let adp = noisy.controller.adp().expect("the paper's controller");
    let l = adp.observers.position_gain;
    let (w, zeta) = (1.0, 0.5);
    let m = noisy.vehicle.mass;
    let sigma_force = l * noisy.sensors.velocity;
    let sigma_noise = sigma_force * (noisy.integrator.dt / (4.0 * zeta * w * w * w)).sqrt() / m;
    println!(
        "steady RMS with noise {:?} m, without {:?} m, predicted noise share below {sigma_noise:.4} m",
        with.position_rms_steady, without.position_rms_steady
    );
    assert!(
        with.saturated_fraction < 0.01,
        "saturated {}",
        with.saturated_fraction
    );
    for k in 0..3 {
        let bound = without.position_rms_steady[k] + 3.0 * sigma_noise;
        assert!(
            with.position_rms_steady[k] < bound,
            "axis {k}: {} m with noise, bound {bound} m",
            with.position_rms_steady[k]
        );
    }
}

fn csv_of(rec: &Recording) -> String {
    let mut buf = Vec::new();
    write_csv(rec, &mut buf).expect("writes to memory");
    String::from_utf8(buf).expect("UTF-8")
}

#[test]
fn the_csv_has_critic_columns_only_for_a_controller_with_critics_and_round_trips() {
    for (name, critics) in [("pd-baseline", false), ("paper-tracking", true)] {
        let mut s = Scenario::builtin(name).expect("built-in");
        s.run.duration = 1.0;
        s.run.steady_window_start = None;
        let sim = run(&s);
        assert_eq!(sim.has_critics(), critics);
        assert_eq!(sim.channels().critics, critics);
        let text = csv_of(sim.recording());
        let header: Vec<&str> = text.lines().next().unwrap_or_default().split(',').collect();
        for col in ["w_c1_1", "w_c2_33", "hjb_1", "pi_2"] {
            assert_eq!(header.contains(&col), critics, "{name}: {col}");
        }
        // The PD baseline has no observers either; the paper's controller has them on.
        assert_eq!(header.contains(&"d_p_hat_x"), critics, "{name}");
        assert!(
            !header.contains(&"probing"),
            "{name}: frozen weights do not probe"
        );
        let back = read_csv(&text).expect("reads back");
        assert_eq!(&back, sim.recording(), "{name}: the round trip is exact");
        assert_eq!(back.channels, sim.channels());
    }
    // Wind and measured state have their columns when the scenario has them.
    let mut s = Scenario::builtin("windy-helix").expect("built-in");
    s.run.duration = 0.5;
    s.run.steady_window_start = None;
    s.sensors.position = 0.001;
    let sim = run(&s);
    let text = csv_of(sim.recording());
    let header = text.lines().next().unwrap_or_default();
    assert!(
        header.contains("wind_x") && header.contains("meas_pos_x"),
        "{header}"
    );
    let last = sim.recording().last().expect("samples");
    assert_eq!(last.wind.map(|w| w[0]), Some(s.wind.velocity[0]));
    assert_eq!(&read_csv(&text).expect("reads back"), sim.recording());
}

#[test]
fn bad_sensor_settings_are_refused_with_the_field_and_range() {
    let mut s = Scenario::builtin("noisy-sensors").expect("built-in");
    s.sensors.position = -0.001;
    let e = s.validate().expect_err("negative sigma").to_string();
    assert!(
        e.contains("sensors.position") && e.contains("[0, 10]"),
        "{e}"
    );
    let mut s = Scenario::builtin("noisy-sensors").expect("built-in");
    // At most one sample per integration step (dt = 1 ms).
    s.sensors.rate = Some(2000.0);
    let e = s.validate().expect_err("rate above 1/dt").to_string();
    assert!(e.contains("sensors.rate") && e.contains("1000"), "{e}");
    let e = Scenario::from_toml_str("[run]\nduration = 1.0\n[sensors]\nnoise = 1.0\n", "t")
        .expect_err("unknown key")
        .to_string();
    assert!(e.contains("noise"), "{e}");
}

/// `Simulation::measured` is, before each step, the state the controller then sees at the step's
/// start (recorded as the step's measured state), at every step and with a held sensor sample;
/// `None` with exact sensors.
#[test]
fn measured_now_is_what_the_next_step_measures() {
    for rate in [None, Some(50.0)] {
        let mut s = noisy(0.2);
        s.sensors.rate = rate;
        let mut sim = Simulation::new(&s).expect("the scenario builds");
        for i in 0..100 {
            let now = sim.measured().expect("noisy sensors measure");
            sim.step().expect("the run stays within its limits");
            let seen = sim.latest().measured.expect("a noisy run records it");
            let got = MeasuredState {
                position: now.position.into(),
                velocity: now.velocity.into(),
                attitude: now.attitude.into(),
                body_rates: now.body_rates.into(),
            };
            assert_eq!(got, seen, "rate {rate:?}, step {i}");
        }
    }
    let exact = Simulation::new(&Scenario::builtin("paper-tracking").expect("built-in"))
        .expect("the scenario builds");
    assert!(exact.measured().is_none());
}
