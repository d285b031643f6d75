"""quadsim from Python: scenarios, runs, learning and a steppable simulation over the Rust core.

>>> import quadsim
>>> metrics, rec = quadsim.run("paper-tracking")
>>> rec["pos"].shape          # (samples, 3): the CSV's pos_x, pos_y, pos_z
>>> sim = quadsim.Simulation({"name": "mine", "run": {"duration": 5.0},
...                           "controller": {"kind": "external"}})
>>> sim.set_command(thrust=17.6, torque=[0, 0, 0]); sim.step(10)
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import dataclass, field
from typing import Iterable, Iterator, Optional, Sequence, Union

import numpy as np

from . import _quadsim
from ._errors import CommandError, DivergedError, QuadsimError, ScenarioError
from ._quadsim import Scenario, Simulation

__version__ = _quadsim.__version__
CONTROLLER_KINDS = tuple(_quadsim.CONTROLLER_KINDS)
#: The converged critic weights printed in the paper (Section 5).
PAPER_W_C1 = tuple(_quadsim.PAPER_W_C1)
PAPER_W_C2 = tuple(_quadsim.PAPER_W_C2)

__all__ = [
    "Scenario",
    "Simulation",
    "Recording",
    "RunResult",
    "LearnResult",
    "SeedResult",
    "run",
    "learn",
    "parse_seeds",
    "sweep",
    "sweep_merge",
    "SweepResults",
    "builtin_scenarios",
    "QuadsimError",
    "ScenarioError",
    "DivergedError",
    "CommandError",
    "CONTROLLER_KINDS",
    "PAPER_W_C1",
    "PAPER_W_C2",
]


def builtin_scenarios() -> list:
    """The names of the built-in scenarios."""
    return list(Scenario.builtin_names())


def parse_seeds(spec) -> list:
    """A seed list from ``"1-32"``, ``"3,5,8"``, an int or an iterable of ints."""
    if isinstance(spec, str):
        return list(_quadsim.parse_seeds(spec))
    if isinstance(spec, (int, np.integer)):
        return [int(spec)]
    return [int(s) for s in spec]


class Recording:
    """A recorded run: one row per recorded sample, the columns of the CSV export.

    ``data`` is a ``(samples, columns)`` float64 array (flags are 0.0 or 1.0, as in the CSV);
    ``columns`` its column names. ``rec["pos_x"]`` is one column, shape ``(samples,)``;
    ``rec["pos"]`` the group of columns ``pos_*`` (``pos_x, pos_y, pos_z``), shape
    ``(samples, 3)``; both are views into ``data``. ``rec.t`` is the time column.
    """

    __slots__ = ("columns", "data", "_index", "_groups")

    def __init__(self, columns: Sequence[str], data: np.ndarray):
        self.columns = list(columns)
        self.data = data
        self._index = {c: k for k, c in enumerate(self.columns)}
        groups: dict = {}
        for k, c in enumerate(self.columns):
            base = c.rsplit("_", 1)[0] if "_" in c else c
            groups.setdefault(base, []).append(k)
        # A group is the run of adjacent columns sharing the name before their last "_".
        self._groups = {
            g: slice(ks[0], ks[-1] + 1)
            for g, ks in groups.items()
            if g not in self._index and ks == list(range(ks[0], ks[-1] + 1))
        }

    def __len__(self) -> int:
        return self.data.shape[0]

    def __contains__(self, name: str) -> bool:
        return name in self._index or name in self._groups

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self._index:
            return self.data[:, self._index[name]]
        if name in self._groups:
            return self.data[:, self._groups[name]]
        raise KeyError(f"no column or column group {name!r}; columns: {', '.join(self.columns)}")

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    @property
    def t(self) -> np.ndarray:
        """Simulated time of each sample, s."""
        return self["t"]

    @property
    def groups(self) -> list:
        """The names of the column groups (``pos``, ``w_c1``, ...)."""
        return list(self._groups)

    def arrays(self) -> dict:
        """Every column as a 1-D array, name -> array."""
        return {c: self.data[:, k] for k, c in enumerate(self.columns)}

    def to_pandas(self):
        """The recording as a ``pandas.DataFrame`` (needs pandas), one column per CSV column."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Recording.to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(self.data, columns=self.columns)

    def __repr__(self) -> str:
        return f"Recording({len(self)} samples x {len(self.columns)} columns)"


@dataclass
class RunResult:
    """What :func:`run` returns: the metrics (a dict, as ``quadsim run --metrics`` writes them)
    and the recording. Unpacks as ``metrics, recording = quadsim.run(...)``."""

    metrics: dict
    recording: Optional[Recording]

    def __iter__(self):
        return iter((self.metrics, self.recording))


@dataclass
class LearnResult(RunResult):
    """What :func:`learn` returns for one run: metrics, recording and the learned critic weights
    (``{"w_c1": [...9], "w_c2": [...33], "learned_for": s, "scenario": name}``)."""

    weights: Optional[dict] = None

    def save_weights(self, path) -> None:
        """Writes the weights as ``quadsim learn`` does (a weights file scenarios can name)."""
        if self.weights is None:
            raise QuadsimError("this run has no critic weights")
        _quadsim._write_atomic(str(path), json.dumps(self.weights, indent=2))


@dataclass
class SeedResult:
    """One seed of :func:`learn` with ``seeds``: its metrics, or the error that stopped it."""

    seed: int
    metrics: Optional[dict]
    error: Optional[QuadsimError] = field(default=None)

    @property
    def ok(self) -> bool:
        return self.error is None


def _result(parts, recording: bool, cls=RunResult, **extra):
    metrics_json, columns, data, failure = parts
    metrics = json.loads(metrics_json)
    rec = Recording(columns, data) if recording else None
    if failure is not None:
        failure.metrics = metrics
        failure.recording = rec
        raise failure
    return cls(metrics, rec, **extra)


ScenarioLike = Union[Scenario, str, dict, "os.PathLike"]


def _check_feasible(scenario, allow_infeasible: bool) -> None:
    """Refuses (or, allowed, warns about) a reference the vehicle cannot follow, as the CLI does."""
    why = _quadsim._feasibility(scenario)
    if why is None:
        return
    if not allow_infeasible:
        raise ScenarioError(
            f"{why}; allow_infeasible=True flies it anyway", path="reference", reason=why
        )
    warnings.warn(f"{why} (flown anyway: allow_infeasible=True)", stacklevel=3)


def run(
    scenario: ScenarioLike = "paper-tracking",
    *,
    recording: bool = True,
    allow_infeasible: bool = False,
) -> RunResult:
    """Runs a scenario to its horizon, as ``quadsim run`` does, with the GIL released.

    ``scenario``: a :class:`Scenario`, a built-in name, a path, TOML text or a dict. Returns the
    metrics (the very floats of ``quadsim run --metrics``) and the :class:`Recording`. A run
    that breaks a limit raises :class:`DivergedError` carrying the run up to then. A reference
    the vehicle cannot follow (more thrust, tilt or body rate than it has) raises
    :class:`ScenarioError` naming the time and the limit before anything runs, unless
    ``allow_infeasible=True`` (then it warns), as ``quadsim run --allow-infeasible``.
    """
    _check_feasible(scenario, allow_infeasible)
    return _result(_quadsim._run(scenario), recording)


def learn(
    scenario: ScenarioLike = "paper-learning",
    seeds=None,
    *,
    threads: Optional[int] = None,
    recording: bool = True,
    allow_infeasible: bool = False,
):
    """Runs a learning scenario (default: the paper's learning phase).

    Without ``seeds``: one run, returning a :class:`LearnResult` (metrics, recording, learned
    weights). With ``seeds`` (``"1-32"``, ``[3, 5, 8]``, an int): the scenario once per probing
    seed, in parallel on ``threads`` threads (default: every core) with the GIL released, as
    ``quadsim learn --seeds``; returns one :class:`SeedResult` per seed, in order (no
    recordings: a 600 s run records tens of MB). An infeasible reference is refused as by
    :func:`run`.
    """
    _check_feasible(scenario, allow_infeasible)
    if seeds is None:
        parts, weights = _quadsim._learn(scenario)
        return _result(
            parts,
            recording,
            cls=LearnResult,
            weights=json.loads(weights) if weights is not None else None,
        )
    out = []
    for seed, metrics, error in _quadsim._learn_seeds(scenario, parse_seeds(seeds), threads):
        out.append(SeedResult(seed, json.loads(metrics) if metrics is not None else None, error))
    return out


def _simulation_metrics(self) -> dict:
    """The metrics so far (as ``quadsim run --metrics`` writes them)."""
    return json.loads(self._metrics_json())


def _simulation_recording(self) -> Recording:
    """The recording so far."""
    return Recording(*self._recording())


def _simulation_weights(self):
    """The critic weights now, or None for a controller without critics."""
    w = self._weights_json()
    return None if w is None else json.loads(w)


Simulation.metrics = property(_simulation_metrics)
Simulation.recording = property(_simulation_recording)
Simulation.weights = property(_simulation_weights)


class SweepResults:
    """The results of :func:`sweep` (a whole sweep, or one shard): one row per sample, the
    columns of ``results.csv`` (see docs/sweep.md).

    ``columns`` is a dict of numpy arrays in the CSV's order: ``index`` (int64), ``group`` (str),
    each swept parameter (float64 with NaN where a sample lacks the field, int64, bool, or str as
    an object array), the metrics (float64, NaN where empty), ``failed`` (bool) and ``failure``
    (str or None). ``res["steady_rms"]`` is one column; ``to_pandas()`` a DataFrame; ``summary``
    the per-group summary (median, p5, p95, worst, failure rate) as ``summary.json`` holds it.
    Results pickle (for Dask or multiprocessing workers) with the same bits, and
    :func:`sweep_merge` joins shards.
    """

    __slots__ = ("_native", "_columns")

    def __init__(self, native):
        self._native = native
        self._columns = None

    @property
    def columns(self) -> dict:
        if self._columns is None:
            cols = self._native._columns()
            for k, v in cols.items():
                if isinstance(v, list):
                    cols[k] = np.array(v, dtype=object)
            self._columns = cols
        return self._columns

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __len__(self) -> int:
        return len(self._native)

    def __eq__(self, other) -> bool:
        return isinstance(other, SweepResults) and self._native == other._native

    def __reduce__(self):
        return (SweepResults, (self._native,))

    @property
    def summary(self) -> dict:
        """The per-group summary, as ``summary.json``."""
        return json.loads(self._native._summary_json())

    @property
    def meta(self) -> dict:
        """What the results cover (name, fingerprint, total, shard, columns, done, failed,
        complete), as ``sweep.json``."""
        return json.loads(self._native._meta_json())

    def summary_table(self) -> str:
        """The summary as ``quadsim sweep`` prints it."""
        return self._native.summary_table()

    def to_csv(self) -> str:
        """The rows as ``results.csv`` holds them."""
        return self._native.csv()

    def write_to(self, directory) -> None:
        """Writes a results folder (CSV, Parquet, summary, metadata) as ``quadsim sweep --out``;
        ``quadsim sweep merge`` reads it."""
        self._native.write_to(str(directory))

    def to_pandas(self):
        """The rows as a pandas DataFrame (pandas is an optional dependency)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame(self.columns)

    def __repr__(self) -> str:
        m = self.meta
        shard = f", shard {m['shard']['k']}/{m['shard']['n']}" if m.get("shard") else ""
        return f"SweepResults({m['name']!r}: {m['done']} of {m['total']} samples{shard})"


def sweep(
    source,
    threads: Optional[int] = None,
    shard=None,
    *,
    out_dir=None,
    progress=False,
    allow_infeasible: bool = False,
    resume: bool = False,
) -> SweepResults:
    """Runs a sweep as ``quadsim sweep`` does, with the GIL released, on ``threads`` threads
    (default: every core).

    ``source``: a built-in sweep name (``"mass-mismatch"``), a sweep file's path, or its TOML text.
    ``shard``: ``"K/N"`` or ``(K, N)`` for the K-th of N shards (samples dealt round-robin);
    :func:`sweep_merge` joins the shards into what one unsharded run gives, bit for bit.
    ``out_dir``: also write the results folder there as the sweep goes (as ``--out``).
    ``progress``: ``True`` prints a progress line with the rate, the time left and the failures
    on stderr; a callable is called as ``progress(done, failed, total)`` as samples finish.

    Ctrl-C (``KeyboardInterrupt``), or an exception raised by ``progress``, stops the sweep: no
    new sample starts, ``out_dir`` holds a valid results folder of every finished sample (as the
    command's Ctrl-C leaves it), and the exception propagates.

    Samples whose reference their vehicle cannot follow are refused, as ``quadsim sweep`` refuses
    them: the whole sweep with :class:`ScenarioError` when no drawn field changes that, else
    each such sample as a failed row. ``allow_infeasible=True`` flies them.

    ``resume=True`` continues an interrupted sweep in ``out_dir`` (Ctrl-C, a killed process, a
    reboot): the samples it holds are kept, only the others fly, and the folder ends as one
    uninterrupted run writes it.
    """
    report = _stderr_progress() if progress is True else (progress or None)
    try:
        native = _quadsim._sweep(
            source,
            threads,
            shard,
            None if out_dir is None else str(out_dir),
            report,
            bool(allow_infeasible),
            bool(resume),
        )
    finally:
        if progress is True:
            sys.stderr.write("\n")
    return SweepResults(native)


def _stderr_progress():
    """A ``progress(done, failed, total)`` that redraws one line on stderr."""
    start = time.monotonic()

    def report(done, failed, total):
        elapsed = time.monotonic() - start
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        sys.stderr.write(
            f"\rsweep: {done}/{total} samples, {failed} failed, {rate:.1f}/s, {left:.0f} s left   "
        )
        sys.stderr.flush()

    return report


def sweep_merge(parts) -> SweepResults:
    """Joins the results of a sweep's shards (:class:`SweepResults` or results folders written by
    ``quadsim sweep --shard``) into the results of the whole sweep, as ``quadsim sweep merge``.
    Raises :class:`ScenarioError` when the parts are not of one sweep."""
    native = [p._native if isinstance(p, SweepResults) else str(p) for p in parts]
    return SweepResults(_quadsim._sweep_merge(native))
