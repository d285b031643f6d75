//! `quadsim margin`: the delay margin it prints against a ladder of single runs flown here, a
//! field's margin, determinism, and bad input refused before anything runs.

use std::process::Command;

use quadsim::events::Event;
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

fn quadsim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(args)
        .output()
        .expect("quadsim runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = quadsim(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

/// Whether `scenario` with an actuation delay of `steps` steps succeeds, flown alone.
fn succeeds_with_delay(scenario: &Scenario, steps: u32) -> bool {
    let mut s = scenario.clone();
    s.events.push(Event::Delay {
        at: 0.0,
        actuation: f64::from(steps) * s.integrator.dt,
        sensing: 0.0,
    });
    let mut sim = Simulation::new(&s).expect("builds");
    let flew = sim.run_to_end(|_| {}).is_ok();
    let m = sim.metrics();
    assert_eq!(m.success, flew && m.position_rms_norm < s.run.success_rms);
    m.success
}

#[test]
fn the_printed_delay_margin_is_the_last_success_of_a_ladder_of_single_runs() {
    let out = json(&[
        "margin",
        "paper-tracking",
        "--quantity",
        "delay",
        "--controllers",
        "pd,lqr",
        "--json",
    ]);
    assert_eq!(out["field"], "events[0].actuation");
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    for (kind, label) in [("pd", "pd"), ("lqr", "lqr")] {
        let m = &out["controllers"][label];
        let margin = m["margin"].as_f64().expect("a margin");
        let failure = m["first_failure"]["value"].as_f64().expect("a failure");
        let dt = s.integrator.dt;
        let k = (margin / dt).round() as u32;
        assert!(
            (f64::from(k) * dt - margin).abs() < 1e-9,
            "on the step grid"
        );
        assert!((failure - margin - dt).abs() < 1e-9, "bisected to one step");
        s.controller = quadsim::control::ControllerSpec::default_of(kind).expect("kind");
        // Every delay of a whole number of milliseconds up to the margin succeeds; one step
        // more fails.
        for steps in 0..=k {
            assert!(
                succeeds_with_delay(&s, steps),
                "{kind}: {steps} steps of delay, below its margin {margin} s, failed"
            );
        }
        assert!(!succeeds_with_delay(&s, k + 1), "{kind}: {} steps", k + 1);
        // A delay margin of a few hundredths of a second, as such loops have.
        assert!((0.005..0.3).contains(&margin), "{kind}: {margin}");
    }
    // Deterministic: the same answer again.
    let again = json(&[
        "margin",
        "paper-tracking",
        "--quantity",
        "delay",
        "--controllers",
        "pd,lqr",
        "--json",
    ]);
    assert_eq!(again, out);
}

#[test]
fn a_field_margin_finds_the_weakest_rotor_the_controller_still_flies() {
    // Rotor 2 weakened from 2 s on: from its efficiency 1 towards 0 (the end of its range).
    let dir = std::env::temp_dir().join(format!("quadsim-margin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut s = Scenario::builtin("paper-tracking").expect("built-in");
    s.run.duration = 10.0;
    s.run.steady_window_start = Some(5.0);
    s.events = vec![Event::Rotor {
        at: 2.0,
        rotor: 2,
        efficiency: 1.0,
    }];
    let path = dir.join("weak.toml");
    std::fs::write(&path, s.to_toml_string().unwrap()).unwrap();
    let out = json(&[
        "margin",
        path.to_str().unwrap(),
        "--field",
        "events[0].efficiency",
        "--json",
    ]);
    let m = &out["controllers"]["adp"];
    assert_eq!(out["to"], 0.0, "towards the far end of [0, 1]");
    let margin = m["margin"].as_f64().expect("a margin");
    let failure = m["first_failure"]["value"]
        .as_f64()
        .expect("a failure: 0 cannot fly");
    assert!(failure < margin && margin - failure <= 1e-3 + 1e-12);
    let fly = |e: f64| {
        let mut t = s.clone();
        t.events[0] = Event::Rotor {
            at: 2.0,
            rotor: 2,
            efficiency: e,
        };
        let mut sim = Simulation::new(&t).unwrap();
        let _ = sim.run_to_end(|_| {});
        sim.metrics().success
    };
    assert!(fly(margin) && !fly(failure));
    assert!(fly(1.0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_margin_requests_are_refused_naming_what_is_wrong() {
    let refused = |args: &[&str]| {
        let out = quadsim(args);
        assert!(!out.status.success());
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let e = refused(&["margin", "paper-tracking"]);
    assert!(
        e.contains("--quantity delay") && e.contains("--field"),
        "{e}"
    );
    let e = refused(&[
        "margin",
        "paper-tracking",
        "--field",
        "mismatch.mass",
        "--to",
        "50",
    ]);
    assert!(
        e.contains("mismatch.mass") && e.contains("[0.1, 10]"),
        "{e}"
    );
    let e = refused(&["margin", "paper-tracking", "--field", "controller.kind"]);
    assert!(
        e.contains("controller.kind") && e.contains("not a number"),
        "{e}"
    );
    let e = refused(&["margin", "paper-tracking", "--field", "vehicle.nonsense"]);
    assert!(
        e.contains("vehicle.nonsense") && e.contains("no such setting"),
        "{e}"
    );
    let e = refused(&[
        "margin",
        "paper-tracking",
        "--quantity",
        "delay",
        "--controllers",
        "mpc9",
    ]);
    assert!(e.contains("mpc9") && e.contains("known kinds"), "{e}");
    let e = refused(&["margin", "paper-tracking", "--quantity", "wind"]);
    assert!(e.contains("wind") && e.contains("delay"), "{e}");
}
