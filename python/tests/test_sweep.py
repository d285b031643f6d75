"""quadsim.sweep: the crate's sweep runner from Python, its shards merged (in memory and through
results folders), and the Dask example's distributed sweep equal to the single-machine one."""

import importlib.util
import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quadsim

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "dask_sweep.py"


def load_example():
    spec = importlib.util.spec_from_file_location("dask_sweep", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


EX = load_example()
SMALL = EX.SMALL_SWEEP


@pytest.fixture(scope="module")
def whole():
    return quadsim.sweep(SMALL, threads=2)


def test_the_sweep_has_its_samples_columns_and_summary(whole):
    assert len(whole) == 8
    c = whole.columns
    assert list(c)[:2] == ["index", "group"]
    assert c["index"].dtype == np.int64 and list(c["index"]) == list(range(8))
    # The grid axis: every value gets the 4 samples; the summary has one group per kind.
    assert sorted(c["controller.kind"]) == ["adp"] * 4 + ["pd"] * 4
    assert list(c["group"]) == list(c["controller.kind"])
    # The mass factor: the base value times U(0.8, 1.2); sample i is grid point i mod 2 of
    # replicate i div 2, and the grid points of a replicate share its draws (docs/sweep.md).
    base = quadsim.Scenario("paper-tracking")["mismatch.mass"]
    m = c["mismatch.mass"]
    assert m.dtype == np.float64 and ((m > 0.8 * base) & (m < 1.2 * base)).all()
    assert list(c["controller.kind"][:2]) == ["adp", "pd"]
    assert np.array_equal(m[0::2], m[1::2]) and len(set(m)) == 4
    assert c["steady_rms"].dtype == np.float64 and not c["failed"].any()
    # Every sample flew to the 5 s horizon (its last sample within a step of it).
    dt = quadsim.Scenario("paper-tracking")["integrator.dt"]
    assert (np.abs(c["t_end"] - 5.0) < 1.5 * dt).all()
    assert [g["group"] for g in whole.summary["groups"]] == ["adp", "pd"]
    df = whole.to_pandas()
    assert df.shape == (8, len(c)) and list(df.columns) == list(c)


def test_it_is_the_cli_sweep_byte_for_byte(cli, whole, tmp_path):
    sweep_file = tmp_path / "small.toml"
    sweep_file.write_text(SMALL)
    out = tmp_path / "out"
    subprocess.run([cli, "sweep", str(sweep_file), "--out", str(out), "--quiet"], check=True)
    assert (out / "results.csv").read_text() == whole.to_csv()


def test_shards_merge_into_the_whole_in_memory_and_from_folders(whole, tmp_path):
    parts = [quadsim.sweep(SMALL, threads=1, shard=f"{k}/3") for k in (1, 2, 3)]
    assert [len(p) for p in parts] == [3, 3, 2]
    # Pickled and back (as between Dask workers): the same bits.
    parts = [pickle.loads(pickle.dumps(p)) for p in parts]
    merged = quadsim.sweep_merge(parts[::-1])
    assert merged == whole and merged.to_csv() == whole.to_csv()
    dirs = []
    for k, p in enumerate(parts):
        dirs.append(tmp_path / f"shard{k}")
        p.write_to(dirs[-1])
    assert quadsim.sweep_merge(dirs) == whole
    # An incomplete merge says so; parts of another sweep are refused.
    assert quadsim.sweep_merge(parts[:2]).meta["complete"] is False
    other = quadsim.sweep(SMALL.replace("seed = 7", "seed = 8"), shard=(3, 3))
    with pytest.raises(quadsim.ScenarioError, match="not results of one sweep"):
        quadsim.sweep_merge(parts[:2] + [other])


def test_bad_sweeps_raise():
    with pytest.raises(quadsim.ScenarioError, match="no such file or built-in sweep"):
        quadsim.sweep("no-such-sweep")
    with pytest.raises(ValueError, match="K/N"):
        quadsim.sweep(SMALL, shard="4/3")


def test_a_dask_cluster_of_two_workers_gives_the_single_machine_sweep(whole):
    distributed = pytest.importorskip(
        "dask.distributed", reason="dask[distributed] is not installed (pip install 'dask[distributed]')"
    )
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        merged = EX.sweep_on_dask(client, SMALL, shards=4, threads=1)
    assert merged == whole
    assert merged.to_csv() == whole.to_csv()
    assert merged.summary == whole.summary


def test_progress_reports_every_sample_up_to_the_total():
    seen = []
    r = quadsim.sweep(SMALL, threads=2, progress=lambda d, f, t: seen.append((d, f, t)))
    assert seen, "progress was called"
    done = [d for d, _, _ in seen]
    assert done == sorted(done) and seen[-1] == (8, 0, 8) and {t for *_, t in seen} == {8}
    assert r == quadsim.sweep(SMALL, threads=2), "the same results with or without progress"
    with pytest.raises(TypeError, match="progress"):
        quadsim.sweep(SMALL, progress=3)


def test_progress_true_draws_a_line_on_stderr(capfd):
    quadsim.sweep(SMALL, threads=1, progress=True)
    err = capfd.readouterr().err
    assert "sweep: 8/8 samples, 0 failed" in err and "s left" in err


# Long enough (1000 replicates of the two kinds: 2000 samples of 5 s) that an interruption after the first samples stops it early.
LONG_SWEEP = SMALL.replace("samples = 4", "samples = 1000")


def _interrupted_folder_is_valid(out, total):
    """The folder an interrupted sweep leaves: readable, every row a finished sample, fewer than
    all of them."""
    part = quadsim.sweep_merge([out])
    assert 0 < len(part) < total
    assert not part.columns["failed"].any()
    assert (np.abs(part.columns["t_end"] - 5.0) < 0.01).all(), "every kept sample flew to the end"
    return part


def test_an_exception_from_progress_stops_the_sweep_and_keeps_the_finished_samples(tmp_path):
    class Enough(Exception):
        pass

    def stop_after_a_few(done, failed, total):
        if done >= 3:
            raise Enough(done)

    out = tmp_path / "out"
    with pytest.raises(Enough):
        quadsim.sweep(LONG_SWEEP, threads=1, out_dir=out, progress=stop_after_a_few)
    _interrupted_folder_is_valid(out, 2000)


def test_ctrl_c_stops_the_sweep_and_keeps_the_finished_samples(tmp_path):
    import os
    import signal
    import threading

    out = tmp_path / "out"
    # SIGINT to this process, as Ctrl-C sends it, once the first samples are done.
    started = threading.Event()

    def progress(done, failed, total):
        if done >= 2 and not started.is_set():
            started.set()
            threading.Timer(0.05, os.kill, (os.getpid(), signal.SIGINT)).start()

    with pytest.raises(KeyboardInterrupt):
        quadsim.sweep(LONG_SWEEP, threads=1, out_dir=out, progress=progress)
    _interrupted_folder_is_valid(out, 2000)


def test_a_stopped_sweep_resumes_to_the_uninterrupted_results(tmp_path):
    spec = """
name = "py-resume"
base = "paper-tracking"
seed = 3
samples = 12

[per_sample]
seed = true

[parameters]
run.duration = 2.0
run.steady_window_start = 1.0
mismatch.mass = { scale = { uniform = [0.8, 1.2] } }
"""
    full = tmp_path / "full"
    whole = quadsim.sweep(spec, out_dir=full)
    part = tmp_path / "part"

    def stop(done, failed, total):
        if done >= 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        quadsim.sweep(spec, out_dir=part, threads=1, progress=stop)
    resumed = quadsim.sweep(spec, out_dir=part, resume=True)
    assert list(resumed["steady_rms"]) == list(whole["steady_rms"])
    for name in ["results.csv", "results.parquet", "summary.json", "sweep.json"]:
        assert (full / name).read_bytes() == (part / name).read_bytes(), name
    with pytest.raises(ValueError):
        quadsim.sweep(spec, resume=True)
