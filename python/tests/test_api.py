"""Scenarios, runs and recordings against the CLI (the same core, bit for bit)."""

import csv
import json
import math
import subprocess

import numpy as np
import pytest

import quadsim


def cli_run(cli, scenario_arg, tmp_path):
    metrics = tmp_path / "metrics.json"
    rec = tmp_path / "rec.csv"
    subprocess.run(
        [cli, "run", scenario_arg, "--quiet", "--metrics", str(metrics), "--csv", str(rec)],
        check=True,
    )
    with open(rec, newline="") as f:
        rows = list(csv.reader(f))
    # An empty cell (a group the sample lacks) is NaN in the table.
    data = np.array([[float(c) if c else math.nan for c in r] for r in rows[1:]], dtype=np.float64)
    return json.loads(metrics.read_text()), rows[0], data


def same_bits(a, b):
    """Equal JSON values, floats compared by their bits (NaN equal to NaN)."""
    if isinstance(a, float) or isinstance(b, float):
        return (
            isinstance(a, (int, float))
            and isinstance(b, (int, float))
            and (float(a) == float(b) or (math.isnan(a) and math.isnan(b)))
            and math.copysign(1.0, a) == math.copysign(1.0, b)
        )
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same_bits, a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same_bits(a[k], b[k]) for k in a)
    return a == b


# The ADP controller, a PD one, noisy sensors (the measured-state columns) and Dryden turbulence
# with gusts (the wind columns): each run's own column layout.
@pytest.mark.parametrize(
    "name", ["paper-tracking", "pd-baseline", "noisy-sensors", "gusty-helix", "windy-helix"]
)
def test_run_gives_the_cli_metrics_and_csv_bit_for_bit(cli, tmp_path, name):
    m_cli, header, rows = cli_run(cli, name, tmp_path)
    m, rec = quadsim.run(name)
    assert m.keys() == m_cli.keys()
    for k in m:
        assert same_bits(m[k], m_cli[k]), (k, m[k], m_cli[k])
    assert rec.columns == header
    assert rec.data.shape == rows.shape
    # Every recorded value, bit for bit (the CSV's shortest round-trip text parses to the same float).
    assert np.array_equal(rec.data.view(np.uint64), rows.view(np.uint64))


def test_every_way_to_give_a_scenario_is_the_same_scenario(tmp_path):
    builtin = quadsim.Scenario("windy-helix")
    text = builtin.to_toml()
    path = tmp_path / "windy.toml"
    path.write_text(text)
    for other in [quadsim.Scenario(text), quadsim.Scenario(path), quadsim.Scenario(str(path)),
                  quadsim.Scenario(builtin.to_dict()), quadsim.Scenario(builtin)]:
        assert other.to_toml() == text
    assert quadsim.run(path).metrics == quadsim.run(builtin.to_dict()).metrics


def test_fields_read_and_write_by_path():
    s = quadsim.Scenario("paper-tracking")
    assert s["vehicle.inertia[2]"] == s["vehicle.inertia"][2]
    s["vehicle.mass"] = 2.0
    s["reference.radius"] = 0.75
    assert (s["vehicle.mass"], s["reference.radius"]) == (2.0, 0.75)
    assert s.settings()["vehicle.mass"] == 2.0
    s["controller.kind"] = "pd"
    assert s["controller.position_frequency"] > 0
    assert quadsim.Scenario(s.to_toml())["vehicle.mass"] == 2.0


def test_a_bad_field_raises_with_its_path_and_the_cli_message(cli, tmp_path):
    s = quadsim.Scenario("paper-tracking")
    before = s.to_toml()
    with pytest.raises(quadsim.ScenarioError) as e:
        s["controller.observers.position_gain"] = -3.0
    assert e.value.path == "controller.observers.position_gain"
    assert e.value.value == "-3"
    assert "allowed range" in e.value.reason
    assert s.to_toml() == before, "a refused change leaves the scenario as it was"
    # The CLI says the same of the same scenario in a file.
    bad = tmp_path / "bad.toml"
    bad.write_text(before.replace("position_gain = 60.0", "position_gain = -3.0"))
    out = subprocess.run([cli, "run", str(bad), "--quiet"], capture_output=True, text=True)
    assert out.returncode == 1
    assert out.stderr.strip() == f"quadsim: {e.value}"
    with pytest.raises(quadsim.ScenarioError) as e2:
        quadsim.Scenario(bad)
    assert str(e2.value) == str(e.value) and e2.value.path == e.value.path


def test_bad_input_in_every_form_is_a_scenario_error():
    with pytest.raises(quadsim.ScenarioError) as e:
        quadsim.Scenario({"name": "x", "run": {"duration": -1.0}})
    assert e.value.path == "run.duration"
    with pytest.raises(quadsim.ScenarioError) as e:
        quadsim.Scenario("paper-tracking")["vehicle.masss"] = 1.0
    assert e.value.path == "vehicle.masss" and "no such setting" in str(e.value)
    with pytest.raises(quadsim.ScenarioError) as e:
        quadsim.Scenario("no-such-scenario")
    assert e.value.path == "scenario" and "paper-tracking" in str(e.value)
    with pytest.raises(quadsim.ScenarioError) as e:
        quadsim.Scenario({"name": "x", "run": {"duration": 1.0}, "vehicle": {"masss": 1.0}})
    assert "masss" in str(e.value)
    with pytest.raises(quadsim.ScenarioError):
        quadsim.Scenario("name = 'x'\n[run]\nduration = 'long'\n")
    assert issubclass(quadsim.ScenarioError, ValueError)


def test_arrays_have_the_documented_shapes_and_dtypes():
    s = quadsim.Scenario("paper-tracking")
    s.update({"run.duration": 2.0, "run.steady_window_start": 1.0,
              "run.estimation_window_start": 0.1})
    m, rec = quadsim.run(s)
    n = int(round(2.0 * s["run.record_rate"]))
    assert len(rec) == n and rec.data.shape == (n, len(rec.columns))
    assert rec.data.dtype == np.float64
    assert rec.columns[0] == "t" and np.allclose(np.diff(rec.t), 1.0 / s["run.record_rate"])
    for group, width in [("pos", 3), ("vel", 3), ("att", 3), ("rate", 3), ("pos_ref", 3),
                         ("e1", 6), ("e2", 6), ("d_p", 3), ("d_p_hat", 3), ("d_a", 3),
                         ("d_a_hat", 3), ("w_c1", 9), ("w_c2", 33), ("pwm_cmd", 4), ("pwm", 4)]:
        assert rec[group].shape == (n, width), group
        assert rec[group].dtype == np.float64
    assert rec["pos_x"].shape == (n,)
    assert np.array_equal(rec["pos"][:, 2], rec["pos_z"])
    # The observers estimate a non-zero d_p; the frozen critic keeps the learned W_c1.
    assert np.abs(rec["d_p_hat"][-1]).max() > 0.1
    assert np.array_equal(rec["w_c1"][0], rec["w_c1"][-1])
    assert np.array_equal(np.array(m["final_w_c1"]), rec["w_c1"][-1])
    df = rec.to_pandas()
    assert list(df.columns) == rec.columns and df.shape == rec.data.shape
    assert df["pos_z"].to_numpy().tobytes() == rec["pos_z"].tobytes()

    sim = quadsim.Simulation(s)
    assert sim.state.shape == (12,) and sim.state.dtype == np.float64
    assert sim.reference().shape == (12,) and sim.motors.shape == (4,)
    sim.step(3)
    assert sim.latest.shape == (len(rec.columns),) and sim.columns == rec.columns
    assert sim.time == pytest.approx(3 * sim.dt)
    # latest is the sample of the start of the last step: the recording's second row is t = dt.
    assert sim.latest[0] == pytest.approx(2 * sim.dt)


def test_a_diverging_run_raises_with_its_diagnostic_and_partial_run():
    s = quadsim.Scenario("paper-tracking")
    s["limits.max_position_error"] = 0.01
    with pytest.raises(quadsim.DivergedError) as e:
        quadsim.run(s)
    assert "limits.max_position_error" in e.value.limit
    assert e.value.t > 0 and len(e.value.recording) > 0
    assert e.value.recording.t[-1] <= e.value.t


def test_learn_seeds_are_the_single_runs_whatever_the_threads():
    s = quadsim.Scenario("paper-learning")
    s.update({"run.duration": 2.0, "run.steady_window_start": 1.0,
              "run.estimation_window_start": 0.1})
    two = quadsim.learn(s, seeds="1-3", threads=2)
    one = quadsim.learn(s, seeds=[1, 2, 3], threads=1)
    assert [r.seed for r in two] == [1, 2, 3]
    assert [r.metrics for r in two] == [r.metrics for r in one]
    for r in two:
        single = s.copy()
        single["controller.probing.seed"] = float(r.seed)
        assert quadsim.learn(single).metrics == r.metrics
    assert two[0].metrics["final_w_c1"] != two[1].metrics["final_w_c1"]


def test_learn_writes_weights_a_scenario_can_load(tmp_path):
    s = quadsim.Scenario("paper-learning")
    s.update({"run.duration": 1.0, "run.steady_window_start": 0.5,
              "run.estimation_window_start": 0.1})
    res = quadsim.learn(s)
    assert len(res.weights["w_c1"]) == 9 and len(res.weights["w_c2"]) == 33
    # The weights at the horizon (the metrics' final_w_c1 is the last sample's, one step earlier).
    assert res.weights["w_c1"] != res.metrics["initial_w_c1"]
    path = tmp_path / "w.json"
    res.save_weights(path)
    t = quadsim.Scenario("paper-tracking")
    t["controller.weights_file"] = str(path)
    t.update({"run.duration": 0.5, "run.steady_window_start": 0.25,
              "run.estimation_window_start": 0.05})
    assert quadsim.run(t).metrics["initial_w_c1"] == res.weights["w_c1"]


def test_scenarios_pickle():
    import pickle

    s = quadsim.Scenario("windy-helix")
    assert pickle.loads(pickle.dumps(s)) == s


def test_long_steps_let_other_python_threads_run():
    """Simulation.step(n) releases the GIL for long calls (run_until too), and a Simulation made
    in one thread steps in another: this thread keeps running (timestamps without a long gap)
    while another one steps the simulation for about half a second."""
    import threading
    import time

    s = quadsim.Scenario("paper-tracking")
    s["run.duration"] = 1200.0
    for call in (lambda sim: sim.step(500_000), lambda sim: sim.run_until(1000.0)):
        sim = quadsim.Simulation(s)
        span = []
        done = threading.Event()

        def worker():
            t0 = time.perf_counter()
            call(sim)
            span.extend([t0, time.perf_counter()])
            done.set()

        stamps = []
        t = threading.Thread(target=worker)
        t.start()
        while not done.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)
        t.join()
        assert sim.time > 499.0
        t0, t1 = span
        inside = [t0] + [x for x in stamps if t0 < x < t1] + [t1]
        longest_gap = max(b - a for a, b in zip(inside, inside[1:]))
        # Holding the GIL, the call would leave one gap as long as itself.
        assert longest_gap < 0.5 * (t1 - t0), (longest_gap, t1 - t0)


def test_a_crazyflie_flies_waypoints_through_scenario_paths():
    s = quadsim.Scenario("crazyflie-waypoints")
    assert s["vehicle.preset"] == "crazyflie-2.1"
    assert s["vehicle.frame"] == "x" and s["vehicle.rotor_curve"] == "quadratic"
    assert s["reference.kind"] == "waypoints"
    # A 4 g payload the controller is not told about, and the SE(3) baseline at its defaults.
    s["mismatch.mass"] = 34.0 / 30.0
    s["controller.kind"] = "se3"
    metrics, rec = quadsim.run(s)
    steady = sum(x * x for x in metrics["position_rms_steady"]) ** 0.5
    assert steady < 0.25, steady
    # Choosing a preset by its path sets every vehicle field.
    s["vehicle.preset"] = "hummingbird"
    assert s["vehicle.mass"] == 0.5 and s["vehicle.arm_length"] == 0.17


def test_a_path_too_fast_for_the_vehicle_is_refused_naming_time_and_limit(cli, tmp_path):
    s = quadsim.Scenario("crazyflie-waypoints")
    s["reference.speed"] = 3.0
    s["run.steady_window_start"] = 1.0
    s["run.duration"] = 3.0
    # As `quadsim run` refuses it: before anything runs, with the time, the quantity and the limit.
    with pytest.raises(quadsim.ScenarioError) as e:
        quadsim.run(s)
    text = str(e.value)
    assert "t = " in text and "crazyflie-2.1" in text and "allow_infeasible" in text, text
    assert e.value.path == "reference"
    with pytest.raises(quadsim.ScenarioError):
        quadsim.learn(s)
    # Allowed, it warns and flies (to its end or to a limit).
    with pytest.warns(UserWarning, match="t = "):
        try:
            quadsim.run(s, allow_infeasible=True)
        except quadsim.DivergedError:
            pass
    # The CLI refuses the same file with the same words.
    path = tmp_path / "too-fast.toml"
    path.write_text(s.to_toml())
    out = subprocess.run([cli, "run", "--quiet", str(path)], capture_output=True, text=True)
    assert out.returncode != 0, out.stderr
    assert e.value.args[0].split(";")[0].split(": ", 1)[1] in out.stderr, out.stderr


def test_events_are_reached_through_scenario_paths_and_change_the_run():
    s = quadsim.Scenario("paper-tracking")
    s["run.steady_window_start"] = 2.0
    s["run.duration"] = 4.0
    calm, _ = quadsim.run(s)
    text = s.to_toml() + '\n[[events]]\nkind = "rotor"\nat = 1.0\nrotor = 2\nefficiency = 0.5\n'
    s = quadsim.Scenario(text)
    assert s["events[0].kind"] == "rotor" and s["events[0].efficiency"] == 0.5
    s["events[0].efficiency"] = 0.6
    with pytest.raises(quadsim.ScenarioError) as e:
        s["events[0].rotor"] = 5
    assert e.value.path == "events[0].rotor"
    weakened, _ = quadsim.run(s)
    assert weakened["position_rms_steady"] != calm["position_rms_steady"]
    # Parsed again from its TOML, it flies the same bits.
    again, _ = quadsim.run(quadsim.Scenario(s.to_toml()))
    assert again == weakened
