//! Scenario TOML: parse, validate, serialise and parse back (the same scenario), build the
//! simulation, run at most [`MAX_STEPS`] steps. A run that ends without a divergence diagnostic
//! must have finite values everywhere in its recording, its CSV and its metrics.
#![no_main]

use libfuzzer_sys::fuzz_target;
use quadsim::export::{metrics_json, write_csv};
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;

mod common;

/// Steps per input: enough to pass the first controller sample, the first recorded samples and
/// the observers' first updates, few enough that one input takes milliseconds whatever its
/// horizon.
const MAX_STEPS: usize = 300;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // Shared TOML: files it names resolve against the built-in assets only.
    let Ok(scenario) = Scenario::from_shared_toml(text, "fuzz") else {
        return;
    };
    let again = scenario
        .to_toml_string()
        .expect("a valid scenario serialises");
    let parsed = Scenario::from_shared_toml(&again, "fuzz round trip")
        .unwrap_or_else(|e| panic!("its own TOML is refused: {e}\n{again}"));
    assert_eq!(
        parsed, scenario,
        "TOML round trip changed the scenario:\n{again}"
    );

    let Ok(mut sim) = Simulation::new(&scenario) else {
        return;
    };
    if common::fly(&mut sim, MAX_STEPS) {
        return;
    }
    let mut csv = Vec::new();
    write_csv(sim.recording(), &mut csv).expect("writing to memory");
    let csv = String::from_utf8(csv).expect("the CSV is UTF-8");
    for (line, row) in csv.lines().enumerate().skip(1) {
        for (column, cell) in row.split(',').enumerate() {
            let v: f64 = cell.parse().expect("a number");
            assert!(
                v.is_finite(),
                "CSV line {}, column {}: {cell}",
                line + 1,
                column + 1
            );
        }
    }
    // Walked as TOML, which writes NaN and infinity as themselves (JSON writes null).
    let metrics = sim.metrics();
    let value = toml::Value::try_from(&metrics).expect("metrics serialise");
    assert!(
        all_finite(&value),
        "a non-finite metric:\n{}",
        metrics_json(&metrics)
    );
});

fn all_finite(v: &toml::Value) -> bool {
    match v {
        toml::Value::Float(x) => x.is_finite(),
        toml::Value::Array(a) => a.iter().all(all_finite),
        toml::Value::Table(t) => t.values().all(all_finite),
        _ => true,
    }
}
