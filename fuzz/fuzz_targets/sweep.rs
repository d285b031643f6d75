//! Sweep files (TOML): any text is refused with the field and the reason, or parses into a sweep
//! whose first, last and a middle sample either draw a scenario that is valid and prints as a
//! scenario file that parses back to itself (`quadsim sweep FILE --sample K --print`), or are
//! refused with a message; the first drawn sample flies [`MAX_STEPS`] steps (ending, at worst,
//! in a divergence diagnostic).
#![no_main]

use libfuzzer_sys::fuzz_target;
use quadsim::scenario::Scenario;
use quadsim::sim::Simulation;
use quadsim::sweep::{Sampler, SweepSpec};

mod common;

/// Steps of the first drawn sample: past the first controller sample and recorded samples.
const MAX_STEPS: usize = 100;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // No folder: a base given as a path resolves from the working directory, where the fuzzer
    // finds no scenario files; built-in bases are what it explores.
    let Ok(spec) = SweepSpec::from_toml_str(text, "fuzz", None) else {
        return;
    };
    let total = spec.total();
    assert!(total >= 1, "a parsed sweep has samples");
    let sampler = Sampler::new(&spec);
    let columns = sampler.columns();
    let mut flown = false;
    for index in [0, total / 2, total - 1] {
        let Ok(drawn) = sampler.sample(index, &columns) else {
            continue;
        };
        assert_eq!(drawn.index, index);
        assert_eq!(drawn.values.len(), columns.len(), "one value per column");
        let errors = drawn.scenario.validation_errors();
        assert!(errors.is_empty(), "sample {index} drawn invalid: {errors:?}");
        let printed = drawn
            .scenario
            .to_toml_string()
            .expect("a drawn scenario prints");
        let parsed = Scenario::from_shared_toml(&printed, "fuzz sample")
            .unwrap_or_else(|e| panic!("sample {index} prints a file that is refused: {e}\n{printed}"));
        assert_eq!(parsed, drawn.scenario, "sample {index} print round trip:\n{printed}");
        if flown {
            continue;
        }
        flown = true;
        let Ok(mut sim) = Simulation::new(&drawn.scenario) else {
            continue;
        };
        common::fly(&mut sim, MAX_STEPS);
    }
});
