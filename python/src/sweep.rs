//! `quadsim.sweep`: the crate's sweep runner (`quadsim::sweep`) without the GIL, its results as
//! numpy columns, and shards merged in memory (`quadsim::sweep::merge::merge_results`) or from
//! results folders. Results pickle as the sweep's metadata and its results CSV (shortest
//! round-trip numbers, so the same bits), for Dask and multiprocessing workers.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use quadsim::sweep::results::{Cell, METRIC_COLUMNS, ResultsMeta};
use quadsim::sweep::spec::ColumnKind;
use quadsim::sweep::{Progress, Results, RunOptions, Shard, SweepSpec};

use crate::{looks_like_toml, scenario_error};

/// The results of a sweep or of a shard of one.
#[pyclass(name = "_SweepResults", module = "quadsim._quadsim", frozen)]
pub struct PySweepResults {
    pub inner: Results,
}

fn runtime(e: impl std::fmt::Display) -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err(e.to_string())
}

/// A column of optional floats: float64 with NaN for the absent.
fn floats<'py>(py: Python<'py>, v: impl Iterator<Item = Option<f64>>) -> Bound<'py, PyAny> {
    let v: Vec<f64> = v.map(|x| x.unwrap_or(f64::NAN)).collect();
    PyArray1::from_vec(py, v).into_any()
}

/// A parameter column as numpy: float64 (NaN where absent), int64 (float64 with NaN if a sample
/// lacks it), bool (object with None if one lacks it), text as a list (object array in Python).
fn parameter_column<'py>(
    py: Python<'py>,
    kind: ColumnKind,
    cells: &[&Cell],
) -> PyResult<Bound<'py, PyAny>> {
    let any_null = cells.iter().any(|c| matches!(c, Cell::Null));
    let num = |c: &Cell| match c {
        Cell::Float(x) => Some(*x),
        Cell::Integer(i) => Some(*i as f64),
        Cell::Bool(b) => Some(f64::from(u8::from(*b))),
        _ => None,
    };
    Ok(match kind {
        ColumnKind::Float => floats(py, cells.iter().map(|c| num(c))),
        ColumnKind::Integer if !any_null => {
            let v: Vec<i64> = cells
                .iter()
                .map(|c| match c {
                    Cell::Integer(i) => *i,
                    _ => 0,
                })
                .collect();
            PyArray1::from_vec(py, v).into_any()
        }
        ColumnKind::Integer => floats(py, cells.iter().map(|c| num(c))),
        ColumnKind::Bool if !any_null => {
            let v: Vec<bool> = cells
                .iter()
                .map(|c| matches!(c, Cell::Bool(true)))
                .collect();
            PyArray1::from_vec(py, v).into_any()
        }
        ColumnKind::Bool | ColumnKind::Text => {
            let items: Vec<Bound<'py, PyAny>> = cells
                .iter()
                .map(|c| -> PyResult<Bound<'py, PyAny>> {
                    Ok(match c {
                        Cell::Text(t) => t.into_pyobject(py)?.into_any(),
                        Cell::Bool(b) => pyo3::types::PyBool::new(py, *b).to_owned().into_any(),
                        Cell::Float(x) => x.into_pyobject(py)?.into_any(),
                        Cell::Integer(i) => i.into_pyobject(py)?.into_any(),
                        Cell::Null => py.None().into_bound(py),
                    })
                })
                .collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
    })
}

#[pymethods]
impl PySweepResults {
    /// The columns of the results CSV, in its order: `index` (int64), `group` (list of str), the
    /// parameters, the metrics (float64, NaN where empty), `failed` (bool), `failure` (list of
    /// str or None).
    fn _columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner;
        let d = PyDict::new(py);
        let index: Vec<i64> = r.rows.iter().map(|x| x.index as i64).collect();
        d.set_item("index", PyArray1::from_vec(py, index))?;
        let groups: Vec<&str> = r.rows.iter().map(|x| x.group.as_str()).collect();
        d.set_item("group", PyList::new(py, groups)?)?;
        for (k, c) in r.meta.columns.iter().enumerate() {
            let cells: Vec<&Cell> = r
                .rows
                .iter()
                .map(|x| x.values.get(k).unwrap_or(&Cell::Null))
                .collect();
            d.set_item(&c.name, parameter_column(py, c.kind, &cells)?)?;
        }
        for (k, (name, ..)) in METRIC_COLUMNS.iter().enumerate() {
            let col = floats(
                py,
                r.rows.iter().map(|x| x.metrics.get(k).copied().flatten()),
            );
            d.set_item(*name, col)?;
        }
        let failed: Vec<bool> = r.rows.iter().map(|x| x.failure.is_some()).collect();
        d.set_item("failed", PyArray1::from_vec(py, failed))?;
        let why: Vec<Option<&str>> = r.rows.iter().map(|x| x.failure.as_deref()).collect();
        d.set_item("failure", PyList::new(py, why)?)?;
        Ok(d)
    }

    /// The per-group summary (as `summary.json`), JSON text.
    fn _summary_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.summary()).map_err(runtime)
    }

    /// The summary as `quadsim sweep` prints it.
    fn summary_table(&self) -> String {
        self.inner.summary().table()
    }

    /// What the results are (as `sweep.json`), JSON text.
    fn _meta_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.meta).map_err(runtime)
    }

    /// The results as `results.csv` holds them.
    fn csv(&self) -> PyResult<String> {
        let mut buf = Vec::new();
        self.inner.write_csv(&mut buf).map_err(runtime)?;
        String::from_utf8(buf).map_err(runtime)
    }

    /// Writes a results folder as `quadsim sweep --out DIR` does (CSV, Parquet, summary,
    /// metadata), which `quadsim sweep merge` reads.
    fn write_to(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        std::fs::create_dir_all(&dir)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", dir.display())))?;
        self.inner
            .write_to(&dir)
            .map_err(|e| scenario_error(py, &e))
    }

    fn __len__(&self) -> usize {
        self.inner.rows.len()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PySweepResults>()
            .is_ok_and(|o| o.get().inner == self.inner)
    }

    /// Pickles as the metadata and the CSV (numbers in their shortest round-trip text).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String, String))> {
        let f = py
            .import("quadsim._quadsim")?
            .getattr("_sweep_results_from")?;
        Ok((f, (self._meta_json()?, self.csv()?)))
    }
}

/// Rebuilds results from their metadata and CSV (unpickling).
#[pyfunction]
pub fn _sweep_results_from(py: Python<'_>, meta: &str, csv: &str) -> PyResult<PySweepResults> {
    let meta: ResultsMeta = serde_json::from_str(meta).map_err(runtime)?;
    let inner = Results::read_csv(meta, csv, Path::new("pickled sweep results"))
        .map_err(|e| scenario_error(py, &e))?;
    Ok(PySweepResults { inner })
}

/// A sweep from a built-in name, a path (str or os.PathLike) or TOML text (a str with a newline
/// or an `=`; a relative base scenario path resolves against the working directory).
fn load_spec(source: &Bound<'_, PyAny>) -> PyResult<SweepSpec> {
    let py = source.py();
    let is_path =
        !source.is_instance_of::<pyo3::types::PyString>() && source.hasattr("__fspath__")?;
    let text: String = if is_path {
        source.call_method0("__fspath__")?.extract()?
    } else {
        source.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(
                "a sweep is a built-in sweep name, a path or TOML text",
            )
        })?
    };
    let spec = if !is_path && looks_like_toml(&text) {
        let cwd = std::env::current_dir().ok();
        SweepSpec::from_toml_str(&text, "sweep", cwd.as_deref())
    } else {
        SweepSpec::load(&text)
    };
    spec.map_err(|e| scenario_error(py, &e))
}

/// `_sweep(source, threads, shard, out_dir, progress, allow_infeasible)`: runs the sweep (or
/// shard `"K/N"` or `(K, N)`) on `threads` threads (None: every core) without the GIL; samples
/// whose reference their vehicle cannot follow are refused unless `allow_infeasible`; with
/// `resume`, the samples `out_dir` already holds are kept and only the others fly. The calling thread waits,
/// calling `progress(done, failed, total)` (when given) as samples finish and checking for
/// signals: Ctrl-C (KeyboardInterrupt) or any exception from `progress` stops the sweep (no new
/// sample starts), the results folder keeps every finished sample, and the exception is raised.
#[pyfunction]
#[pyo3(signature = (source, threads = None, shard = None, out_dir = None, progress = None, allow_infeasible = false, resume = false))]
// Python's keyword arguments, one Rust argument each.
#[allow(clippy::too_many_arguments)]
pub fn _sweep(
    py: Python<'_>,
    source: &Bound<'_, PyAny>,
    threads: Option<usize>,
    shard: Option<&Bound<'_, PyAny>>,
    out_dir: Option<PathBuf>,
    progress: Option<Bound<'_, PyAny>>,
    allow_infeasible: bool,
    resume: bool,
) -> PyResult<PySweepResults> {
    let spec = load_spec(source)?;
    // Resuming: the folder's last checkpoint (none if the run was stopped before its first).
    let earlier = match (&out_dir, resume) {
        (_, false) => None,
        (None, true) => {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "resume=True: needs out_dir, the folder of the interrupted sweep",
            ));
        }
        (Some(dir), true) => {
            let meta = dir.join(quadsim::sweep::results::META_FILE);
            if meta.is_file() {
                Some(Results::read_from(dir).map_err(|e| scenario_error(py, &e))?)
            } else {
                None
            }
        }
    };
    let shard = match shard {
        None => None,
        Some(s) => {
            let text = match s.extract::<(u64, u64)>() {
                Ok((k, n)) => format!("{k}/{n}"),
                Err(_) => s.extract::<String>()?,
            };
            Some(Shard::parse(&text).map_err(pyo3::exceptions::PyValueError::new_err)?)
        }
    };
    let threads = match threads {
        Some(0) => {
            return Err(pyo3::exceptions::PyValueError::new_err(
                "threads = 0: at least one thread",
            ));
        }
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if let Some(p) = &progress
        && !p.is_callable()
    {
        return Err(pyo3::exceptions::PyTypeError::new_err(
            "progress: a callable progress(done, failed, total)",
        ));
    }
    if let Some(dir) = &out_dir {
        std::fs::create_dir_all(dir)
            .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", dir.display())))?;
    }
    let stop = AtomicBool::new(false);
    let (sender, receiver) = std::sync::mpsc::channel::<Progress>();
    // Waited on without the GIL, which wants what it borrows shareable between threads.
    let receiver = std::sync::Mutex::new(receiver);
    let mut raised: Option<PyErr> = None;
    let results = std::thread::scope(|scope| {
        let (spec, stop, out_dir) = (&spec, &stop, out_dir.as_deref());
        let runner = scope.spawn(move || {
            let mut report = |p: Progress| {
                // The receiver lives until the runner ends.
                let _ = sender.send(p);
            };
            quadsim::sweep::run(
                spec,
                RunOptions {
                    threads,
                    shard,
                    stop,
                    stop_after: None,
                    out_dir,
                    progress: &mut report,
                    allow_infeasible,
                    resume: earlier,
                },
            )
        });
        loop {
            // Wait without the GIL; every 100 ms (or at a finished sample) take it back to
            // report and to see whether Python was interrupted.
            let (latest, ended) = py.detach(|| {
                let Ok(receiver) = receiver.lock() else {
                    return (None, true);
                };
                let mut latest = None;
                let ended = match receiver.recv_timeout(std::time::Duration::from_millis(100)) {
                    Ok(p) => {
                        latest = Some(p);
                        while let Ok(p) = receiver.try_recv() {
                            latest = Some(p);
                        }
                        false
                    }
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => false,
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => true,
                };
                (latest, ended)
            });
            if raised.is_none() {
                let reported = match (&progress, latest) {
                    (Some(f), Some(p)) => f.call1((p.done, p.failed, p.total)).map(|_| ()),
                    _ => Ok(()),
                };
                if let Err(e) = reported.and_then(|()| py.check_signals()) {
                    stop.store(true, std::sync::atomic::Ordering::SeqCst);
                    raised = Some(e);
                }
            }
            if ended {
                break;
            }
        }
        py.detach(|| runner.join())
    });
    let results = results.map_err(|_| runtime("the sweep's runner thread panicked"))?;
    if let Some(e) = raised {
        return Err(e);
    }
    let inner = results.map_err(|e| scenario_error(py, &e))?;
    Ok(PySweepResults { inner })
}

/// `_sweep_merge(parts)`: results (of `_sweep`) or results folders joined into the results of
/// the whole sweep, as `quadsim sweep merge` joins folders.
#[pyfunction]
pub fn _sweep_merge(py: Python<'_>, parts: &Bound<'_, PyList>) -> PyResult<PySweepResults> {
    let mut all = Vec::with_capacity(parts.len());
    for (k, p) in parts.iter().enumerate() {
        if let Ok(r) = p.cast::<PySweepResults>() {
            all.push((format!("part {}", k + 1), r.get().inner.clone()));
        } else {
            let dir: PathBuf = p.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "sweep_merge takes sweep results or results folders",
                )
            })?;
            let r = Results::read_from(&dir).map_err(|e| scenario_error(py, &e))?;
            all.push((dir.display().to_string(), r));
        }
    }
    let inner = py
        .detach(move || quadsim::sweep::merge::merge_results(all))
        .map_err(|e| scenario_error(py, &e))?;
    Ok(PySweepResults { inner })
}
