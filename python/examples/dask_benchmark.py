"""A quadsim benchmark on a Dask cluster: one shard of every family per task, merged into the
results folder and report one machine writes.

    python python/examples/dask_benchmark.py                        # robust, a LocalCluster of 2
    python python/examples/dask_benchmark.py my-suite.toml 16 tcp://scheduler:8786

Arguments: the suite (a built-in name or a suite file; default ``robust``), the number of shards
(default: 2 per worker), the scheduler's address (default: a LocalCluster). Each task runs
``quadsim benchmark SUITE --shard K/N --out DIR/shard-K`` on its worker (the ``quadsim`` CLI on
the worker's PATH, or ``$QUADSIM_BIN``), into a folder on a file system the client also sees (a
cluster's shared disk; the client's own disk for a LocalCluster), and the client joins them with
``quadsim benchmark merge``, which writes the report. Shards are deterministic: the merged folder
is byte for byte what ``quadsim benchmark SUITE`` writes on one machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def quadsim_cli() -> str:
    """The CLI: $QUADSIM_BIN, else PATH's ``quadsim``."""
    cli = os.environ.get("QUADSIM_BIN") or shutil.which("quadsim")
    if not cli:
        raise RuntimeError("no quadsim CLI: put it on PATH or set QUADSIM_BIN")
    return cli


def run_shard(suite: str, k: int, n: int, out: str, cli: str, threads=None) -> str:
    """One task: shard k of n of every family of the suite, into ``out``; returns ``out``."""
    cmd = [cli, "benchmark", suite, "--shard", f"{k}/{n}", "--out", out, "--quiet"]
    if threads:
        cmd += ["--threads", str(threads)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


def benchmark_on_dask(client, suite: str, shards: int, out: str, threads=None, cli=None) -> Path:
    """The benchmark as `shards` Dask tasks, merged into ``out`` (its report included)."""
    cli = cli or quadsim_cli()
    parts = Path(out).with_name(Path(out).name + "-shards")
    parts.mkdir(parents=True, exist_ok=True)
    futures = [
        client.submit(run_shard, suite, k, shards, str(parts / f"shard-{k}"), cli, threads, pure=False)
        for k in range(1, shards + 1)
    ]
    dirs = client.gather(futures)
    subprocess.run([cli, "benchmark", "merge", *dirs, "--out", out, "--quiet"], check=True)
    return Path(out)


def main(argv) -> None:
    from dask.distributed import Client, LocalCluster

    suite = argv[1] if len(argv) > 1 else "robust"
    address = argv[3] if len(argv) > 3 else None
    cluster = None if address else LocalCluster(n_workers=2, threads_per_worker=1)
    out = Path(tempfile.mkdtemp(prefix="quadsim-benchmark-")) / "merged"
    with Client(address or cluster) as client:
        workers = max(1, len(client.scheduler_info()["workers"]))
        shards = int(argv[2]) if len(argv) > 2 else 2 * workers
        merged = benchmark_on_dask(client, suite, shards, str(out), threads=1)
    if cluster is not None:
        cluster.close()
    print((merged / "report.md").read_text())
    print(f"results in {merged}")


if __name__ == "__main__":
    main(sys.argv)
