//! Bad input gets a clear error naming the field and the allowed range, through the library and
//! through the CLI's exit code and message. Nothing panics.

use std::path::PathBuf;
use std::process::Command;

use quadsim::scenario::{Scenario, ScenarioError};
use quadsim::sim::{SimError, Simulation};

const MINIMAL: &str = "name = \"t\"\n[run]\nduration = 1.0\n";

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::from_toml_str(text, "test.toml")
}

fn err(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn with(extra: &str) -> String {
    format!("{MINIMAL}{extra}")
}

#[test]
fn minimal_scenario_is_valid() {
    let s = parse(MINIMAL).expect("minimal scenario");
    assert_eq!(s.vehicle.mass, 1.79);
    // Round trip through TOML.
    let again = parse(&s.to_toml_string().expect("serialises")).expect("round trip");
    assert_eq!(s, again);
    for name in Scenario::builtin_names() {
        let b = Scenario::builtin(name).expect("built-in parses");
        Simulation::new(&b).expect("built-in builds");
    }
}

#[test]
fn malformed_toml_reports_line_and_column() {
    let e = err("name = \"t\"\n[run]\nduration = = 3\n");
    assert!(e.contains("line 3"), "{e}");
    assert!(e.contains("column"), "{e}");
    assert!(e.starts_with("test.toml"), "{e}");
}

#[test]
fn unknown_key_is_named() {
    let e = err(&with("[vehicle]\nmas = 2.0\n"));
    assert!(e.contains("mas"), "{e}");
    let e = err(&with(
        "[controller.position_critic]\nq = [1,1,1,1,1,1]\nr = [1,1,1]\nalpha_1 = 1\nalpha_2 = 0\ninitial_weights = 3\nalpha4 = 1\n",
    ));
    assert!(e.contains("alpha4"), "{e}");
}

#[test]
fn missing_required_key_is_named() {
    let e = err("name = \"t\"\n[run]\nrecord_rate = 10.0\n");
    assert!(e.contains("duration"), "{e}");
    let e = err("[run]\nduration = 1.0\n");
    assert!(e.contains("name"), "{e}");
}

#[test]
fn non_positive_mass_inertia_and_dt_are_refused_with_the_range() {
    for (extra, field) in [
        ("[vehicle]\nmass = -1.0\n", "vehicle.mass"),
        ("[vehicle]\nmass = 0.0\n", "vehicle.mass"),
        (
            "[vehicle]\ninertia = [0.03, 0.0, 0.04]\n",
            "vehicle.inertia[1]",
        ),
        ("[integrator]\ndt = 0.0\n", "integrator.dt"),
        ("[integrator]\ndt = -0.001\n", "integrator.dt"),
        ("[integrator]\ndt = 1.0\n", "integrator.dt"),
    ] {
        let e = err(&with(extra));
        assert!(e.contains(field), "{extra}: {e}");
        assert!(e.contains("allowed range"), "{extra}: {e}");
    }
}

#[test]
fn nan_and_out_of_range_horizon_are_refused() {
    let e = err(&with("[vehicle]\nk_t = nan\n"));
    assert!(e.contains("vehicle.k_t") && e.contains("finite"), "{e}");
    let e = err("name = \"t\"\n[run]\nduration = 1e9\n");
    assert!(
        e.contains("run.duration") && e.contains("allowed range"),
        "{e}"
    );
    let e = err("name = \"t\"\n[run]\nduration = -5.0\n");
    assert!(e.contains("run.duration"), "{e}");
}

#[test]
fn weights_of_the_wrong_length_are_refused() {
    let e = err(&with(
        "[controller.position_critic]\nq = [1,1,1,1,1,1]\nr = [1,1,1]\nalpha_1 = 1\nalpha_2 = 0\ninitial_weights = [1.0, 2.0]\n",
    ));
    assert!(e.contains("initial_weights") && e.contains("9"), "{e}");
    let dir = tempdir("weights");
    let file = dir.join("w.json");
    std::fs::write(&file, r#"{"w_c1": [1,2,3], "w_c2": []}"#).expect("write");
    let mut s = parse(MINIMAL).expect("scenario");
    s.controller.adp_mut().unwrap().weights_file = Some(file.display().to_string());
    let e = match Simulation::new(&s) {
        Ok(_) => panic!("wrong-length weights accepted"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("w_c1") && e.contains("9"), "{e}");
}

fn diverging() -> Scenario {
    let mut s = parse(MINIMAL).expect("scenario");
    s.run.duration = 30.0;
    let c = s.controller.adp_mut().unwrap();
    c.observers.enabled = false;
    c.learning = false;
    s.disturbance =
        quadsim::disturbance::DisturbanceSpec::Constant(quadsim::disturbance::constant::Constant {
            force: [0.0; 3],
            torque: [5.0, 0.0, 0.0],
        });
    s
}

#[test]
fn a_diverging_run_names_time_state_and_limit() {
    let mut sim = Simulation::new(&diverging()).expect("scenario");
    match sim.run_to_end(|_| {}) {
        Err(SimError::Diverged { t, limit, state }) => {
            assert!(t > 0.0 && t < 30.0);
            assert!(limit.contains("limits."), "{limit}");
            assert!(state.contains("Theta"), "{state}");
        }
        other => panic!("expected a divergence, got {other:?}"),
    }
    assert!(sim.step().is_err(), "a failed simulation keeps failing");
}

fn tempdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadsim-test-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn quadsim(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_reports_bad_input_with_exit_code_1_and_one_line() {
    let dir = tempdir("cli");
    let cases = [
        (
            "malformed.toml",
            "name = \"t\"\n[run]\nduration = = 3\n",
            "line 3",
        ),
        (
            "unknown.toml",
            "name = \"t\"\nbogus = 1\n[run]\nduration = 1.0\n",
            "bogus",
        ),
        ("missing.toml", "name = \"t\"\n[run]\n", "duration"),
        (
            "mass.toml",
            "name = \"t\"\n[vehicle]\nmass = -1.0\n[run]\nduration = 1.0\n",
            "vehicle.mass",
        ),
        (
            "dt.toml",
            "name = \"t\"\n[integrator]\ndt = 0.5\n[run]\nduration = 1.0\n",
            "integrator.dt",
        ),
        (
            "nan.toml",
            "name = \"t\"\n[vehicle]\ninertia = [nan, 0.03, 0.04]\n[run]\nduration = 1.0\n",
            "vehicle.inertia[0]",
        ),
    ];
    for (file, text, needle) in cases {
        let path = dir.join(file);
        std::fs::write(&path, text).expect("write");
        let (code, _out, err) = quadsim(&["run", path.to_str().expect("utf-8 path"), "--quiet"]);
        assert_eq!(code, 1, "{file}: {err}");
        assert!(err.contains(needle), "{file}: {err}");
        assert!(err.starts_with("quadsim: "), "{file}: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
    let (code, _, err) = quadsim(&["run", "no-such-scenario", "--quiet"]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("paper-tracking"),
        "lists the known scenarios: {err}"
    );
}

#[test]
fn cli_reports_divergence_with_exit_code_4() {
    let dir = tempdir("div");
    let path = dir.join("diverge.toml");
    std::fs::write(&path, diverging().to_toml_string().expect("toml")).expect("write");
    let (code, _, err) = quadsim(&["run", path.to_str().expect("utf-8"), "--quiet"]);
    assert_eq!(code, 4, "{err}");
    assert!(
        err.contains("diverged at t =") && err.contains("limits."),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
}

#[test]
fn cli_run_learn_compare_write_their_outputs() {
    let dir = tempdir("out");
    let csv = dir.join("run.csv");
    let json = dir.join("metrics.json");
    let (code, out, err) = quadsim(&[
        "run",
        "--duration",
        "3",
        "--csv",
        csv.to_str().expect("p"),
        "--metrics",
        json.to_str().expect("p"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("position RMS error"), "{out}");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t,pos_x"));
    assert_eq!(lines.count(), 300, "3 s at 100 Hz");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("valid json");
    assert!(m["position_rms"].is_array());

    let weights = dir.join("w.json");
    let (code, out, err) = quadsim(&[
        "learn",
        "--duration",
        "4",
        "--weights-out",
        weights.to_str().expect("p"),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("W_c1 learned"), "{out}");
    let w: quadsim::control::CriticWeights =
        serde_json::from_str(&std::fs::read_to_string(&weights).expect("w")).expect("weights json");
    assert_eq!((w.w_c1.len(), w.w_c2.len()), (9, 33));

    let (code, out, err) = quadsim(&["compare", "--duration", "6"]);
    assert_eq!(code, 0, "{err}");
    assert!(
        out.contains("with observers") && out.contains("without observers"),
        "{out}"
    );
}

#[test]
fn recording_csv_round_trips_and_bad_csv_is_refused_with_line_and_column() {
    use quadsim::export::{read_csv, write_csv};
    let mut s = Scenario::builtin("paper-learning").expect("scenario");
    s.run.duration = 2.0;
    s.run.steady_window_start = None;
    let mut sim = Simulation::new(&s).expect("scenario");
    sim.run_to_end(|_| {}).expect("run");
    let mut buf = Vec::new();
    write_csv(sim.recording(), &mut buf).expect("csv");
    let text = String::from_utf8(buf).expect("utf-8");
    let back = read_csv(&text).expect("reads back");
    assert_eq!(&back, sim.recording(), "the CSV round trip is exact");
    assert!(back.samples.iter().any(|x| x.probing_on()));

    let e = read_csv("t,pos_x\n1,2\n")
        .expect_err("wrong header")
        .to_string();
    assert!(e.contains("line 1") && e.contains("column 3"), "{e}");
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[3] = lines[3].replacen(',', ",abc,", 1);
    let e = read_csv(&lines.join("\n"))
        .expect_err("bad cell")
        .to_string();
    assert!(
        e.contains("line 4") && e.contains("column 2") && e.contains("abc"),
        "{e}"
    );
    lines[3] = "1,2,3".into();
    let e = read_csv(&lines.join("\n"))
        .expect_err("short row")
        .to_string();
    assert!(e.contains("line 4") && e.contains("3 values"), "{e}");
    assert!(read_csv("").is_err());
}

/// Output into a pipe that closed early (`quadsim scenarios | head -1`) ends the CLI quietly: no
/// panic in `println!`, as with other command-line tools (SIGPIPE's default action).
#[test]
#[cfg(target_os = "linux")]
fn output_into_a_closed_pipe_is_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // `settings` prints the whole settings table (tens of kB), more than one pipe write.
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadsim"))
        .arg("settings")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        out.status.success() || out.status.signal() == Some(13),
        "{:?}: {stderr}",
        out.status
    );
}
