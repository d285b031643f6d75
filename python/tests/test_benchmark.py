"""The Dask example's benchmark: shards of every family on a LocalCluster of two worker
processes, merged, give the families' results that one machine's `quadsim benchmark` writes."""

import importlib.util
import subprocess
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "dask_benchmark.py"

SUITE = """
name = "dask-tiny"
base = "paper-tracking"
seed = 3
trials = 2
controllers = ["pd", "se3+do"]
trajectories = ["hover", "circle"]

[parameters]
disturbance.kind = "none"
initial.on_reference = true
run.duration = 2
run.steady_window_start = 1

[[families]]
name = "force"
intensities = [0, 8]
events = [{ kind = "push", at = 0.5, duration = 1.0 }]
[families.parameters]
"events[0].force[0]" = { per_intensity = { uniform = [-1, 1] } }

[[families]]
name = "delay"
intensities = [0, 3]
events = [{ kind = "delay", at = 0.0 }]
[families.parameters]
"events[0].actuation" = { per_intensity = 0.01 }
"""


def load_example():
    spec = importlib.util.spec_from_file_location("dask_benchmark", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_dask_cluster_of_two_workers_gives_the_single_machine_benchmark(cli, tmp_path):
    distributed = pytest.importorskip(
        "dask.distributed", reason="dask[distributed] is not installed (pip install 'dask[distributed]')"
    )
    ex = load_example()
    suite = tmp_path / "tiny.toml"
    suite.write_text(SUITE)
    whole = tmp_path / "whole"
    subprocess.run([cli, "benchmark", str(suite), "--out", str(whole), "--quiet"], check=True)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        merged = ex.benchmark_on_dask(client, str(suite), 3, str(tmp_path / "merged"), threads=1, cli=cli)
    for family in ["force", "delay"]:
        for f in ["results.csv", "summary.json"]:
            assert (merged / family / f).read_bytes() == (whole / family / f).read_bytes(), f"{family}/{f}"
    report = (merged / "report.md").read_text()
    assert "## force" in report and "## Delay margins" not in report
    tables = lambda r: [line for line in r.splitlines() if line.startswith("| `")]
    assert tables(report) == tables((whole / "report.md").read_text())
