//! Property tests: scenarios drawn anywhere inside the ranges the settings description gives
//! (`settings::entries`: each setting's path and range, written with `Scenario::set`), with a
//! short horizon. Each either runs to its end with finite values everywhere in its recording and
//! metrics, or stops with a divergence diagnostic (time, limit, state); nothing panics. A drawn
//! scenario also survives its TOML and its share link unchanged.

mod outputs;

use proptest::prelude::*;
use quadsim::scenario::Scenario;
use quadsim::scenario::ScenarioError;
use quadsim::settings::{self, Range, Value};
use quadsim::share::{link_for_scenario, scenario_from_url};
use quadsim::sim::{SimError, Simulation};

/// Longest drawn horizon, steps (a case takes milliseconds whatever its `dt`).
const MAX_STEPS: u32 = 400;

/// The draws a case consumes in order; past the end every draw is 0.5.
struct Draws<'a> {
    d: &'a [(u8, f64)],
    next: usize,
}

impl Draws<'_> {
    fn take(&mut self) -> (u8, f64) {
        let x = self.d.get(self.next).copied().unwrap_or((0, 0.5));
        self.next += 1;
        x
    }
    fn unit(&mut self) -> f64 {
        self.take().1
    }
    /// A value inside `range`: an end (1 in 4), near `current` (a factor of 1/10 to 10; 1 in 2),
    /// or anywhere (uniform, or uniform in log-magnitude for wide ranges; 1 in 4).
    fn inside(&mut self, range: &Range, current: f64) -> f64 {
        let (how, u) = self.take();
        let (lo, hi) = (range.lo, range.hi);
        let x = match how % 8 {
            0 => hi,
            1 if range.lo_open => lo + (hi - lo) * 1e-9 + f64::MIN_POSITIVE,
            1 => lo,
            2..=5 => current * libm::pow(10.0, 2.0 * u - 1.0),
            // lo (1 - u) + hi u does not overflow for the widest range, [-f64::MAX, f64::MAX].
            6 => lo * (1.0 - u) + hi * u,
            _ => {
                // Log-uniform magnitude between 1e-6 and the range's largest, either sign
                // allowed by the range.
                let top = lo.abs().max(hi.abs()).max(1e-6);
                let mag = libm::exp(libm::log(1e-6) + u * (libm::log(top) - libm::log(1e-6)));
                if lo < 0.0 && (u * 1e6).fract() < 0.5 {
                    -mag
                } else {
                    mag
                }
            }
        };
        if range.contains(x) {
            x
        } else {
            x.clamp(lo, hi)
        }
    }
}

/// A scenario drawn from `draws`: a built-in, kinds switched at random, then about a fifth of
/// its settings drawn inside their ranges (a draw another setting's bound refuses is skipped),
/// then a horizon of at most [`MAX_STEPS`] steps.
fn drawn_scenario(draws: &[(u8, f64)]) -> Scenario {
    let mut d = Draws { d: draws, next: 0 };
    let names = Scenario::builtin_names();
    let pick = (d.unit() * names.len() as f64) as usize;
    let mut s = Scenario::builtin(names[pick.min(names.len() - 1)]).expect("built-in");
    // Kinds first: switching a kind replaces its section by that kind's defaults.
    for e in settings::entries(&mut s.clone()) {
        if !e.options.is_empty() && d.unit() < 0.5 {
            let k = (d.unit() * e.options.len() as f64) as usize;
            let kind = e.options[k.min(e.options.len() - 1)];
            let _ = s.set(&e.path, Value::Text(kind.into()));
        }
    }
    for e in settings::entries(&mut s.clone()) {
        if d.unit() > 0.2 {
            continue;
        }
        let range = e.setting.range;
        let value = match &e.value {
            Value::Number(x) => Value::Number(d.inside(&range, *x)),
            Value::Numbers(v) => Value::Numbers(v.iter().map(|x| d.inside(&range, *x)).collect()),
            Value::None if d.unit() < 0.5 => Value::Number(d.inside(&range, range.hi.min(1.0))),
            Value::Bool(_) => Value::Bool(d.unit() < 0.5),
            _ => continue,
        };
        // A value another setting's bound refuses (a rate above 1/dt, ...) is skipped.
        let _ = s.set(&e.path, value);
    }
    // A short horizon; the metric windows inside it.
    let steps = 1 + (d.unit() * f64::from(MAX_STEPS - 1)) as u32;
    s.run.duration = f64::from(steps) * s.integrator.dt;
    s.run.steady_window_start = s.run.steady_window_start.map(|_| 0.5 * s.run.duration);
    s.run.estimation_window_start = s.run.estimation_window_start.map(|_| 0.1 * s.run.duration);
    s.output = Default::default();
    s.validate()
        .unwrap_or_else(|e| panic!("drawn scenario invalid: {e}"));
    s
}

fn draws() -> impl Strategy<Value = Vec<(u8, f64)>> {
    prop::collection::vec((any::<u8>(), 0.0f64..1.0), 400)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn a_scenario_inside_the_ranges_runs_with_finite_outputs_or_stops_with_a_diagnostic(
        d in draws()
    ) {
        let s = drawn_scenario(&d);
        let mut sim = match Simulation::new(&s) {
            Ok(sim) => sim,
            // The one condition the ranges cannot say: an LQR gain exists for the drawn Q and R
            // (weights 1e16 apart defeat the solver). It is refused with the field, not a panic.
            Err(SimError::Scenario(ScenarioError::Invalid { field, reason, .. }))
                if s.controller.kind_name() == "lqr" && field.starts_with("controller.") =>
            {
                prop_assert!(reason.contains("LQR"), "{}", reason);
                return Ok(());
            }
            Err(e) => panic!("a valid scenario builds: {e:?}"),
        };
        match sim.run_to_end(|_| {}) {
            Ok(()) => {
                prop_assert!(sim.finished());
                let bad = outputs::non_finite_outputs(&sim);
                prop_assert!(
                    bad.is_empty(),
                    "non-finite outputs {:?}\n{}",
                    &bad[..bad.len().min(8)],
                    s.to_toml_string().unwrap_or_default()
                );
            }
            Err(e) => outputs::assert_diagnostic(&e),
        }
    }

    #[test]
    fn a_drawn_scenario_round_trips_through_toml_and_its_share_link(d in draws()) {
        let s = drawn_scenario(&d);
        let toml = s.to_toml_string().expect("serialises");
        let mut back = Scenario::from_toml_str(&toml, "round trip").expect("parses back");
        back.base_dir = s.base_dir.clone();
        prop_assert_eq!(&back, &s);
        let link = link_for_scenario("https://example.org/quadsim/?webgl", &s).expect("link");
        let mut shared = scenario_from_url(&link).expect("decodes").expect("has a scenario");
        shared.base_dir = s.base_dir.clone();
        prop_assert_eq!(&shared, &s);
    }
}

/// The property above is not vacuous: of scenarios drawn the same way (from a fixed seed), a good
/// share runs to its end (so the finite-output check is exercised) and some diverge.
#[test]
fn drawn_scenarios_both_finish_and_diverge() {
    let mut state = 0x5EED_u64;
    let mut next = || {
        // SplitMix64.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let (mut finished, mut diverged) = (0, 0);
    for _ in 0..100 {
        let d: Vec<(u8, f64)> = (0..400)
            .map(|_| {
                let x = next();
                ((x >> 56) as u8, (x >> 11) as f64 / (1u64 << 53) as f64)
            })
            .collect();
        let s = drawn_scenario(&d);
        let mut sim = match Simulation::new(&s) {
            Ok(sim) => sim,
            // As in the property above: drawn LQR weights with no stabilising gain are refused
            // with the field, which is neither a finished nor a diverged run.
            Err(SimError::Scenario(ScenarioError::Invalid { reason, .. }))
                if s.controller.kind_name() == "lqr" && reason.contains("LQR") =>
            {
                continue;
            }
            Err(e) => panic!("a valid scenario builds: {e:?}"),
        };
        match sim.run_to_end(|_| {}) {
            Ok(()) => finished += 1,
            Err(e) => {
                eprintln!("{e}");
                diverged += 1
            }
        }
    }
    eprintln!("{finished} finished, {diverged} diverged");
    // A tenth at least: the draws include small vehicle presets (a 30 g Crazyflie) under
    // disturbances drawn on the paper's scale, which many do not survive.
    assert!(
        finished >= 10 && diverged >= 1,
        "{finished} finished, {diverged} diverged"
    );
}
