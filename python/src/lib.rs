//! `quadsim._quadsim`: the PyO3 layer over the quadsim core. It converts and nothing else: scenarios
//! are the crate's [`Scenario`] (read and written by their setting paths), runs are the crate's
//! [`Simulation`], metrics are the CLI's JSON text, recordings cross as one float64 numpy array
//! with the CSV's column names. The Python API (`python/quadsim/__init__.py`) wraps these.

mod convert;
mod sweep;
mod table;

use std::path::Path;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use quadsim::control::external::{CommandError, ExternalCommand};
use quadsim::scenario::{Scenario, ScenarioError};
use quadsim::sim::{SimError, Simulation};

use convert::{py_to_toml, py_to_value, toml_to_py, value_to_py};

/// Raises one of the exception classes of `quadsim._errors`.
fn raise<'py, A: pyo3::call::PyCallArgs<'py>>(py: Python<'py>, class: &str, args: A) -> PyErr {
    let made = py
        .import("quadsim._errors")
        .and_then(|m| m.getattr(class))
        .and_then(|c| c.call1(args));
    match made {
        Ok(e) => PyErr::from_value(e),
        Err(e) => e,
    }
}

/// A scenario problem as `quadsim.ScenarioError` (message as the CLI prints it, and the field path
/// where there is one).
pub(crate) fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let (path, value, reason) = match e {
        ScenarioError::Invalid {
            field,
            value,
            reason,
        } => (
            Some(field.clone()),
            Some(value.clone()),
            Some(reason.clone()),
        ),
        ScenarioError::Parse { .. } => (None, None, None),
        ScenarioError::Io { path, message } => (Some(path.clone()), None, Some(message.clone())),
    };
    raise(py, "ScenarioError", (e.to_string(), path, value, reason))
}

fn sim_error(py: Python<'_>, e: &SimError) -> PyErr {
    match e {
        SimError::Scenario(s) => scenario_error(py, s),
        SimError::Diverged { t, limit, state } => raise(
            py,
            "DivergedError",
            (e.to_string(), *t, limit.clone(), state.clone()),
        ),
    }
}

fn command_error(py: Python<'_>, e: &CommandError) -> PyErr {
    raise(py, "CommandError", (e.to_string(),))
}

/// A scenario: every setting readable and writable by its path (`vehicle.mass`,
/// `controller.observers.position_gain`, `vehicle.inertia[2]`), validated on every change.
#[pyclass(name = "Scenario", module = "quadsim", from_py_object)]
#[derive(Clone)]
struct PyScenario {
    inner: Scenario,
}

/// Whether a string is TOML text rather than a name or a path.
pub(crate) fn looks_like_toml(s: &str) -> bool {
    s.contains('\n') || s.contains('=')
}

impl PyScenario {
    fn from_any(source: &Bound<'_, PyAny>) -> PyResult<Scenario> {
        let py = source.py();
        if let Ok(s) = source.cast::<PyScenario>() {
            return Ok(s.borrow().inner.clone());
        }
        if let Ok(d) = source.cast::<PyDict>() {
            let table = py_to_toml(d.as_any())?;
            let s: Scenario = table.try_into().map_err(|e: toml::de::Error| {
                scenario_error(
                    py,
                    &ScenarioError::Parse {
                        origin: "dict".into(),
                        message: e.to_string().trim_end().to_string(),
                    },
                )
            })?;
            s.validate().map_err(|e| scenario_error(py, &e))?;
            return Ok(s);
        }
        // A str, or an os.PathLike (pathlib.Path) naming a file.
        let is_path =
            !source.is_instance_of::<pyo3::types::PyString>() && source.hasattr("__fspath__")?;
        let text: String = if is_path {
            source.call_method0("__fspath__")?.extract()?
        } else {
            source.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "a scenario is a built-in name, a path, TOML text, a dict or a Scenario, not {}",
                    source.get_type().name().map_or("?".into(), |n| n.to_string())
                ))
            })?
        };
        let result = if is_path {
            Scenario::from_path(Path::new(&text))
        } else if looks_like_toml(&text) {
            Scenario::from_toml_str(&text, "scenario")
        } else {
            // As the CLI reads its SCENARIO argument: a file if it exists (or ends in .toml),
            // else a built-in name.
            Scenario::load(&text)
        };
        result.map_err(|e| scenario_error(py, &e))
    }
}

#[pymethods]
impl PyScenario {
    /// `Scenario(source)`: a built-in name (`"paper-tracking"`), a path (str or pathlib.Path),
    /// TOML text (a str with a newline or an `=`), a dict of the TOML's tables, or another
    /// Scenario (copied). Default: the paper's tracking run.
    #[new]
    #[pyo3(signature = (source = None))]
    fn new(source: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let inner = match source {
            Some(s) => Self::from_any(s)?,
            None => Scenario::builtin(quadsim::scenario::DEFAULT_SCENARIO)
                .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?,
        };
        Ok(Self { inner })
    }

    /// The names of the built-in scenarios.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        Scenario::builtin_names()
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }

    /// The value of the setting at `path` (float, bool, str, list of floats or None).
    fn get<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
        let v = self.inner.get(path).map_err(|e| scenario_error(py, &e))?;
        value_to_py(py, &v)
    }

    /// Sets the setting at `path` and validates the whole scenario; on an error (raised as
    /// `ScenarioError` with `.path`) the scenario is left as it was. Writing a kind's name to a
    /// `kind` path switches to that kind's defaults.
    fn set(&mut self, py: Python<'_>, path: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = py_to_value(value).map_err(|reason| {
            scenario_error(
                py,
                &ScenarioError::Invalid {
                    field: path.into(),
                    value: value.repr().map_or("?".into(), |r| r.to_string()),
                    reason,
                },
            )
        })?;
        self.inner.set(path, v).map_err(|e| scenario_error(py, &e))
    }

    /// Sets several settings (`{path: value}`) and validates once at the end, so that settings
    /// bound to each other (a horizon and its steady window) change together; on an error nothing
    /// changes.
    fn update(&mut self, py: Python<'_>, changes: &Bound<'_, PyDict>) -> PyResult<()> {
        let mut changed = self.inner.clone();
        for (k, value) in changes.iter() {
            let path: String = k.extract()?;
            let v = py_to_value(&value).map_err(|reason| {
                scenario_error(
                    py,
                    &ScenarioError::Invalid {
                        field: path.clone(),
                        value: value.repr().map_or("?".into(), |r| r.to_string()),
                        reason,
                    },
                )
            })?;
            quadsim::settings::set(&mut changed, &path, v).map_err(|e| scenario_error(py, &e))?;
        }
        changed.validate().map_err(|e| scenario_error(py, &e))?;
        self.inner = changed;
        Ok(())
    }

    fn __getitem__<'py>(&self, py: Python<'py>, path: &str) -> PyResult<Bound<'py, PyAny>> {
        self.get(py, path)
    }

    fn __setitem__(
        &mut self,
        py: Python<'_>,
        path: &str,
        value: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        self.set(py, path, value)
    }

    /// Every setting in effect, path -> value, in the order of the README's scenario table.
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for e in quadsim::settings::entries(&mut self.inner.clone()) {
            d.set_item(e.path, value_to_py(py, &e.value)?)?;
        }
        Ok(d)
    }

    /// The scenario as TOML text (reads back to the same scenario).
    fn to_toml(&self, py: Python<'_>) -> PyResult<String> {
        self.inner
            .to_toml_string()
            .map_err(|e| scenario_error(py, &e))
    }

    /// The scenario as a dict of its TOML tables (`Scenario(d)` reads it back).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = toml::Value::try_from(&self.inner)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        toml_to_py(py, &v)
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .cast::<PyScenario>()
            .is_ok_and(|o| o.borrow().inner == self.inner)
    }

    /// Pickles as its TOML text and the folder its relative paths resolve against (for
    /// multiprocessing and Dask workers).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let text = self.to_toml(py)?;
        let base = self
            .inner
            .base_dir
            .as_ref()
            .map(|p| p.to_string_lossy().into_owned());
        let f = py
            .import("quadsim._quadsim")?
            .getattr("_scenario_from_toml")?;
        Ok((f, (text, base)))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}: controller {}, reference {}, {} s)",
            self.inner.name,
            self.inner.controller.kind_name(),
            self.inner.reference.kind_name(),
            self.inner.run.duration
        )
    }
}

/// What `__reduce__` hands to pickle: the function that rebuilds a scenario, and its arguments.
type Reduced<'py> = (Bound<'py, PyAny>, (String, Option<String>));

/// One seed's outcome for Python: the seed, the metrics' JSON, the exception that stopped it.
type SeedParts = (u64, Option<String>, Option<PyErr>);

/// What `_run` hands to Python: the metrics' JSON text, the recording's column names and rows, and
/// the divergence if the run stopped early.
type RunParts<'py> = (
    String,
    Vec<String>,
    Bound<'py, PyArray2<f64>>,
    Option<PyErr>,
);

fn recording_parts<'py>(
    py: Python<'py>,
    columns: Vec<String>,
    rows: usize,
    data: Vec<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = columns.len();
    let a = Array2::from_shape_vec((rows, c), data)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(a.into_pyarray(py))
}

/// Runs a scenario to its horizon without the GIL: the metrics (as `quadsim run --metrics`
/// writes them) and the recording.
#[pyfunction]
fn _run<'py>(py: Python<'py>, scenario: &Bound<'py, PyAny>) -> PyResult<RunParts<'py>> {
    let s = PyScenario::from_any(scenario)?;
    let outcome = py.detach(move || -> Result<_, SimError> {
        let mut sim = Simulation::new(&s)?;
        let failure = sim.run_to_end(|_| {}).err();
        let metrics = quadsim::export::metrics_json(&sim.metrics());
        let table = table::recording_table(sim.recording());
        Ok((metrics, table, failure))
    });
    let (metrics, table, failure) = outcome.map_err(|e| sim_error(py, &e))?;
    let data = recording_parts(py, table.columns.clone(), table.rows, table.data)?;
    Ok((
        metrics,
        table.columns,
        data,
        failure.map(|e| sim_error(py, &e)),
    ))
}

/// `_learn`: one learning run; its metrics, recording, divergence and learned weights (JSON as
/// `quadsim learn` writes them).
#[pyfunction]
fn _learn<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
) -> PyResult<(RunParts<'py>, Option<String>)> {
    let s = PyScenario::from_any(scenario)?;
    let outcome = py.detach(move || -> Result<_, SimError> {
        let mut sim = Simulation::new(&s)?;
        let failure = sim.run_to_end(|_| {}).err();
        let metrics = quadsim::export::metrics_json(&sim.metrics());
        let table = table::recording_table(sim.recording());
        let weights = sim
            .weights()
            .and_then(|w| serde_json::to_string_pretty(&w).ok());
        Ok((metrics, table, failure, weights))
    });
    let (metrics, table, failure, weights) = outcome.map_err(|e| sim_error(py, &e))?;
    let data = recording_parts(py, table.columns.clone(), table.rows, table.data)?;
    Ok((
        (
            metrics,
            table.columns,
            data,
            failure.map(|e| sim_error(py, &e)),
        ),
        weights,
    ))
}

/// `_feasibility(scenario)`: why the scenario's vehicle cannot follow its reference (the
/// message `quadsim run` refuses it with), or None ([`quadsim::sim::feasibility`]).
#[pyfunction]
fn _feasibility(scenario: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
    let s = PyScenario::from_any(scenario)?;
    Ok(quadsim::sim::feasibility::check_reference(&s)
        .err()
        .map(|e| format!("{}: {e}", s.name)))
}

/// Parses a seed list such as `"1-32"` or `"3,5,8"`.
#[pyfunction]
fn parse_seeds(spec: &str) -> PyResult<Vec<u64>> {
    quadsim::sim::seeds::parse_seeds(spec).map_err(pyo3::exceptions::PyValueError::new_err)
}

/// `_learn_seeds`: the scenario once per probing seed on `threads` threads (None: every core),
/// without the GIL; per seed `(seed, metrics JSON or None, exception or None)`.
#[pyfunction]
#[pyo3(signature = (scenario, seeds, threads = None))]
fn _learn_seeds<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    seeds: Vec<u64>,
    threads: Option<usize>,
) -> PyResult<Vec<SeedParts>> {
    let s = PyScenario::from_any(scenario)?;
    let outcomes = py
        .detach(move || quadsim::sim::seeds::learn_seeds(&s, &seeds, threads))
        .map_err(|e| scenario_error(py, &e))?;
    Ok(outcomes
        .into_iter()
        .map(|o| match o.result {
            Ok(m) => (o.seed, Some(quadsim::export::metrics_json(&m)), None),
            Err(e) => (o.seed, None, Some(sim_error(py, &e))),
        })
        .collect())
}

/// A running simulation, stepped from Python.
/// A simulation Python holds: any Python thread may use it (one call at a time; the lock is
/// uncontended unless two threads call at once).
#[pyclass(name = "Simulation", module = "quadsim")]
struct PySimulation {
    sim: std::sync::Mutex<Simulation>,
}

impl PySimulation {
    /// The simulation (a lock poisoned by a panic in another call still guards a whole one).
    fn sim(&self) -> std::sync::MutexGuard<'_, Simulation> {
        self.sim
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn sim_mut(&mut self) -> &mut Simulation {
        self.sim
            .get_mut()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }
}

/// `Simulation.step(n)` releases the GIL from this many steps on (about 0.1 ms of simulation).
const DETACH_STEPS: u64 = 100;

fn vec3(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

#[pymethods]
impl PySimulation {
    /// `Simulation(scenario)`: anything `Scenario(...)` accepts.
    #[new]
    fn new(py: Python<'_>, scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        let s = PyScenario::from_any(scenario)?;
        let sim = Simulation::new(&s).map_err(|e| sim_error(py, &e))?;
        Ok(Self {
            sim: std::sync::Mutex::new(sim),
        })
    }

    /// Advances `n` integration steps (the command of an external controller held over them).
    /// Raises `DivergedError` when a limit breaks (and on every call after). From
    /// `DETACH_STEPS` steps on, other Python threads run meanwhile (the GIL is released); a
    /// shorter call keeps it, as releasing costs about as much as a step.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        let sim = self.sim_mut();
        let mut steps = move || (0..n).try_for_each(|_| sim.step());
        let result = if n >= DETACH_STEPS {
            py.detach(steps)
        } else {
            steps()
        };
        result.map_err(|e| sim_error(py, &e))
    }

    /// Runs until simulated time `t` (s), with the GIL released (other Python threads run).
    fn run_until(&mut self, py: Python<'_>, t: f64) -> PyResult<()> {
        let sim = self.sim_mut();
        py.detach(move || sim.run_until(t))
            .map_err(|e| sim_error(py, &e))
    }

    /// Simulated time, s.
    #[getter]
    fn time(&self) -> f64 {
        self.sim().time()
    }

    /// Integration step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.sim().dt()
    }

    /// Whether the horizon run.duration is reached.
    #[getter]
    fn finished(&self) -> bool {
        self.sim().finished()
    }

    /// The rigid-body state now, shape (12,): position (m), velocity (m/s), Euler angles
    /// [phi, theta, psi] (rad), body rates [p, q, r] (rad/s); inertial frame z up.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let sim = self.sim();
        let b = &sim.plant().body;
        let mut v = [0.0; 12];
        v[..3].copy_from_slice(b.position.as_slice());
        v[3..6].copy_from_slice(b.velocity.as_slice());
        v[6..9].copy_from_slice(b.attitude.as_slice());
        v[9..].copy_from_slice(b.body_rates.as_slice());
        PyArray1::from_slice(py, &v)
    }

    /// The motors' effective PWM, shape (4,) (the lag state of eq. 9; zero without motor lag).
    #[getter]
    fn motors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sim().plant().motors.as_slice())
    }

    /// The reference at time `t` (default: now), shape (12,): position, velocity, acceleration
    /// (m, m/s, m/s²), yaw, yaw rate, yaw acceleration (rad, rad/s, rad/s²).
    #[pyo3(signature = (t = None))]
    fn reference<'py>(&self, py: Python<'py>, t: Option<f64>) -> Bound<'py, PyArray1<f64>> {
        use quadsim::reference::Reference;
        let sim = self.sim();
        let r = sim.scenario().reference.sample(t.unwrap_or(sim.time()));
        let mut v = [0.0; 12];
        v[..3].copy_from_slice(&vec3(&r.position));
        v[3..6].copy_from_slice(&vec3(&r.velocity));
        v[6..9].copy_from_slice(&vec3(&r.acceleration));
        v[9..].copy_from_slice(&[r.yaw, r.yaw_rate, r.yaw_accel]);
        PyArray1::from_slice(py, &v)
    }

    /// The last sample (the start of the last step), shape (len(columns),), in the CSV's columns.
    #[getter]
    fn latest<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let sim = self.sim_mut();
        let row = table::sample_row(sim.latest(), &sim.recording().channels);
        Ok(PyArray1::from_vec(py, row))
    }

    /// The column names of `latest` and of the recording (as in the CSV): the core and the
    /// optional groups this run has.
    #[getter]
    fn columns(&self) -> Vec<String> {
        table::columns_of(&self.sim().recording().channels)
    }

    /// What the sensors measure now, shape (12,) in the order of `state`, or None when the
    /// sensors are exact (no `[sensors]` noise or sampling): the true state plus the noise drawn
    /// for this instant (or the held sensor sample), the very state a built-in controller sees
    /// at the start of the next step. A Python controller that computes its command from it
    /// flies on the same noisy measurements.
    #[getter]
    fn measured<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let sim = self.sim();
        let b = sim.measured()?;
        let mut v = [0.0; 12];
        v[..3].copy_from_slice(b.position.as_slice());
        v[3..6].copy_from_slice(b.velocity.as_slice());
        v[6..9].copy_from_slice(b.attitude.as_slice());
        v[9..].copy_from_slice(b.body_rates.as_slice());
        Some(PyArray1::from_slice(py, &v))
    }

    /// Sets the command of the external controller (`controller.kind = "external"`), held from
    /// the next step on: either `pwm` (4 values, before the [0, 1] saturation) or `thrust` (N)
    /// and `torque` (3 values, N·m), mixed by the inverse of eq. 11. `attitude_ref` and
    /// `body_rates_ref` (3 values each) are what the telemetry's attitude error is taken against.
    #[pyo3(signature = (pwm = None, *, thrust = None, torque = None, attitude_ref = None, body_rates_ref = None))]
    fn set_command(
        &mut self,
        py: Python<'_>,
        pwm: Option<[f64; 4]>,
        thrust: Option<f64>,
        torque: Option<[f64; 3]>,
        attitude_ref: Option<[f64; 3]>,
        body_rates_ref: Option<[f64; 3]>,
    ) -> PyResult<()> {
        let mut cmd = match (pwm, thrust) {
            (Some(p), None) if torque.is_none() => ExternalCommand::pwm(p),
            (None, Some(t)) => ExternalCommand::wrench(t, torque.unwrap_or([0.0; 3])),
            _ => {
                return Err(raise(
                    py,
                    "CommandError",
                    ("give either pwm (4 values) or thrust (and torque), not both or neither",),
                ));
            }
        };
        cmd.attitude_ref = attitude_ref.map(nalgebra::Vector3::from);
        cmd.body_rates_ref = body_rates_ref.map(nalgebra::Vector3::from);
        self.sim_mut()
            .set_external_command(cmd)
            .map_err(|e| command_error(py, &e))
    }

    /// The metrics so far (as `quadsim run --metrics` writes them), JSON text.
    fn _metrics_json(&self) -> String {
        quadsim::export::metrics_json(&self.sim().metrics())
    }

    /// The recording so far: column names and a (samples, columns) float64 array.
    fn _recording<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Vec<String>, Bound<'py, PyArray2<f64>>)> {
        let t = table::recording_table(self.sim().recording());
        let data = recording_parts(py, t.columns.clone(), t.rows, t.data)?;
        Ok((t.columns, data))
    }

    /// The critic weights now (`{"w_c1": [...], "w_c2": [...], ...}`), or None without critics.
    fn _weights_json(&self) -> Option<String> {
        self.sim()
            .weights()
            .and_then(|w| serde_json::to_string_pretty(&w).ok())
    }

    /// A copy of the scenario being simulated.
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario {
            inner: self.sim().scenario().clone(),
        }
    }

    fn __repr__(&self) -> String {
        let sim = self.sim();
        format!(
            "Simulation({:?}, {}, t = {:.3} s)",
            sim.scenario().name,
            sim.controller_name(),
            sim.time()
        )
    }
}

/// A scenario from its TOML text and the folder its relative paths resolve against (unpickling).
#[pyfunction]
fn _scenario_from_toml(
    py: Python<'_>,
    text: &str,
    base_dir: Option<String>,
) -> PyResult<PyScenario> {
    let mut inner =
        Scenario::from_toml_str(text, "scenario").map_err(|e| scenario_error(py, &e))?;
    inner.base_dir = base_dir.map(std::path::PathBuf::from);
    Ok(PyScenario { inner })
}

/// For `bench.py`: seconds that building and running the scenario to its horizon takes in Rust
/// alone, and seconds that `_run`'s Rust side then spends on the metrics' JSON and the table
/// (skipped with `export = False`).
#[pyfunction]
#[pyo3(signature = (scenario, export = true))]
fn _time_run(py: Python<'_>, scenario: &Bound<'_, PyAny>, export: bool) -> PyResult<(f64, f64)> {
    let s = PyScenario::from_any(scenario)?;
    py.detach(move || {
        let start = std::time::Instant::now();
        let mut sim = Simulation::new(&s)?;
        sim.run_to_end(|_| {})?;
        std::hint::black_box(sim.metrics());
        let ran = start.elapsed().as_secs_f64();
        if !export {
            return Ok((ran, 0.0));
        }
        let start = std::time::Instant::now();
        std::hint::black_box(quadsim::export::metrics_json(&sim.metrics()));
        std::hint::black_box(table::recording_table(sim.recording()));
        Ok((ran, start.elapsed().as_secs_f64()))
    })
    .map_err(|e: SimError| sim_error(py, &e))
}

/// For `bench.py`: seconds that `n` single steps of the scenario take in Rust alone.
#[pyfunction]
fn _time_steps(py: Python<'_>, scenario: &Bound<'_, PyAny>, n: u64) -> PyResult<f64> {
    let s = PyScenario::from_any(scenario)?;
    py.detach(move || {
        let mut sim = Simulation::new(&s)?;
        let start = std::time::Instant::now();
        for _ in 0..n {
            sim.step()?;
        }
        Ok(start.elapsed().as_secs_f64())
    })
    .map_err(|e: SimError| sim_error(py, &e))
}

/// Writes text to a file whole or not at all (the crate's atomic write).
#[pyfunction]
fn _write_atomic(path: &str, text: &str) -> PyResult<()> {
    quadsim::atomic_file::write_bytes_atomic(Path::new(path), text.as_bytes())
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(format!("{path}: {e}")))
}

#[pymodule]
fn _quadsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<PyScenario>()?;
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(_run, m)?)?;
    m.add_function(wrap_pyfunction!(_feasibility, m)?)?;
    m.add_function(wrap_pyfunction!(_learn, m)?)?;
    m.add_function(wrap_pyfunction!(_learn_seeds, m)?)?;
    m.add_function(wrap_pyfunction!(parse_seeds, m)?)?;
    m.add_function(wrap_pyfunction!(_write_atomic, m)?)?;
    m.add_function(wrap_pyfunction!(_scenario_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(_time_run, m)?)?;
    m.add_function(wrap_pyfunction!(_time_steps, m)?)?;
    m.add_class::<sweep::PySweepResults>()?;
    m.add_function(wrap_pyfunction!(sweep::_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_merge, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::_sweep_results_from, m)?)?;
    m.add("PAPER_W_C1", quadsim::sim::PAPER_W_C1.to_vec())?;
    m.add("PAPER_W_C2", quadsim::sim::PAPER_W_C2.to_vec())?;
    m.add(
        "CONTROLLER_KINDS",
        PyList::new(m.py(), quadsim::control::CONTROLLER_KINDS)?,
    )?;
    Ok(())
}
