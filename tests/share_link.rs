//! Share links (issue 5): a link made from a scenario reproduces it, and `quadsim run --url`
//! gives the very same metrics, bit for bit, as running the scenario in-process.

use std::process::Command;

use quadsim::export::metrics_json;
use quadsim::scenario::{DEFAULT_SCENARIO, Scenario};
use quadsim::share::{LinkError, ShareError, link_for_scenario, scenario_from_url};
use quadsim::sim::Simulation;

/// The default scenario, shortened so the test runs in about a second.
fn short_default() -> Scenario {
    let mut s = Scenario::builtin(DEFAULT_SCENARIO).expect("built-in default scenario");
    s.name = "share-link-test".into();
    s.run.duration = 2.0;
    s.run.steady_window_start = None;
    s.run.estimation_window_start = None;
    s.validate().expect("shortened scenario is valid");
    s
}

fn metrics_of(s: &Scenario) -> String {
    let mut sim = Simulation::new(s).expect("simulation starts");
    sim.run_to_end(|_| {}).expect("run completes");
    metrics_json(&sim.metrics())
}

#[test]
fn a_link_reproduces_the_scenario_and_its_metrics() {
    let original = short_default();
    let link = link_for_scenario("https://example.org/quadsim/?webgl", &original).unwrap();
    let decoded = scenario_from_url(&link)
        .unwrap()
        .expect("the link carries a scenario");
    assert_eq!(decoded.name, original.name);
    assert_eq!(
        decoded.to_toml_string().unwrap(),
        original.to_toml_string().unwrap()
    );
    assert_eq!(metrics_of(&decoded), metrics_of(&original));
}

#[test]
fn bad_links_are_errors_not_panics() {
    assert!(scenario_from_url("https://example.org/").unwrap().is_none());
    assert!(matches!(
        scenario_from_url("https://example.org/?s=v1.***"),
        Err(LinkError::Link(ShareError::BadBase64 { .. }))
    ));
    let not_a_scenario = quadsim::share::scenario_link("https://h/", "name = 3").unwrap();
    assert!(matches!(
        scenario_from_url(&not_a_scenario),
        Err(LinkError::Scenario(_))
    ));
}

#[test]
fn cli_run_url_gives_the_same_metrics_bits() {
    let scenario = short_default();
    let link = link_for_scenario("http://127.0.0.1:8000/", &scenario).unwrap();
    let dir = std::env::temp_dir().join(format!("quadsim-share-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("metrics.json");
    let status = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["run", "--quiet", "--url", &link, "--metrics"])
        .arg(&out)
        .status()
        .expect("quadsim runs");
    assert!(status.success(), "quadsim run --url failed: {status}");
    let native = std::fs::read_to_string(&out).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(native, metrics_of(&scenario));

    let bad = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(["run", "--quiet", "--url", "http://h/?s=garbage"])
        .output()
        .expect("quadsim runs");
    assert_eq!(bad.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("--url") && stderr.contains("version"),
        "{stderr}"
    );
}
