//! Running a sweep on every core: each sample is an independent, deterministic simulation in
//! sweep mode (no recording; [`Simulation::set_sweep_mode`]), so the rows do not depend on the
//! thread count or on which shard ran them. A worker pulls the next sample index from a shared
//! counter; the calling thread collects the rows, reports progress and writes the results folder
//! every few seconds and at the end (each file atomically), so an interrupted sweep (Ctrl-C, the
//! `stop` flag) leaves a valid results folder with every finished sample.

use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use crate::math::lanes::LANES;
use crate::scenario::Scenario;
use crate::sim::batch::{self, LaneEnd};
use crate::sim::exogenous::TableCache;
use crate::sim::{Metrics, SimError, Simulation};

use super::results::{
    Column, METRIC_COLUMNS, Results, ResultsMeta, SampleRow, Shard, metric_values,
};
use super::sampler::Sampler;
use super::spec::{SweepError, SweepSpec};

/// How a sample's simulation ended.
#[derive(Debug)]
pub enum SampleEnd {
    /// It reached its horizon: its metrics, and whether the controller has critics.
    Done(Box<Metrics>, bool),
    /// It stopped on a limit (or could not start): the simulated time reached and why.
    Failed(f64, String),
    /// The sweep was stopped while it ran (no row).
    Stopped,
}

/// Flies one scenario in sweep mode to its horizon, checking `stop` every simulated second.
pub fn run_sample(scenario: &Scenario, stop: &AtomicBool) -> SampleEnd {
    run_sample_with(scenario, stop, None)
}

/// [`run_sample`], looking the reference and disturbance up in the sweep's shared tables (the
/// same bits) when a sample before it flew the same ones.
pub fn run_sample_with(
    scenario: &Scenario,
    stop: &AtomicBool,
    tables: Option<&TableCache>,
) -> SampleEnd {
    match prepare(scenario, tables) {
        Ok(mut sim) => fly_alone(&mut sim, stop),
        Err(e) => SampleEnd::Failed(0.0, e),
    }
}

/// The simulation of a sample in sweep mode, with the shared tables when they fit.
fn prepare(scenario: &Scenario, tables: Option<&TableCache>) -> Result<Simulation, String> {
    let mut sim = Simulation::new(scenario).map_err(|e| e.to_string())?;
    sim.set_sweep_mode(true);
    if let Some(table) = tables.and_then(|t| t.table_for(scenario)) {
        sim.use_exogenous_table(table);
    }
    Ok(sim)
}

/// Flies one simulation to its horizon, checking `stop` every simulated second.
fn fly_alone(sim: &mut Simulation, stop: &AtomicBool) -> SampleEnd {
    let end = sim.scenario().run.duration;
    let per_second = (1.0 / sim.dt()).ceil().max(1.0) as u64;
    let mut steps = 0u64;
    while !sim.finished() {
        if sim.step().is_err() {
            return end_of(sim);
        }
        steps += 1;
        if steps.is_multiple_of(per_second) && stop.load(Ordering::Relaxed) && sim.time() < end {
            return SampleEnd::Stopped;
        }
    }
    end_of(sim)
}

/// How a flown simulation ended: its metrics, or where and why it failed.
fn end_of(sim: &Simulation) -> SampleEnd {
    match sim.failure() {
        Some(e) => SampleEnd::Failed(sim.time(), e.to_string()),
        None => SampleEnd::Done(Box::new(sim.metrics()), sim.has_critics()),
    }
}

/// Flies several samples' scenarios: those that can share lanes together
/// ([`crate::sim::batch`]: the same bits as alone), the others alone.
pub fn run_samples_with(
    scenarios: &[&Scenario],
    stop: &AtomicBool,
    tables: Option<&TableCache>,
) -> Vec<SampleEnd> {
    let mut ends: Vec<Option<SampleEnd>> = scenarios.iter().map(|_| None).collect();
    let mut sims = Vec::new();
    let mut which = Vec::new();
    for (k, scenario) in scenarios.iter().enumerate() {
        match prepare(scenario, tables) {
            Ok(sim) if sim.lane_law().is_some() && sims.len() < LANES => {
                sims.push(sim);
                which.push(k);
            }
            Ok(mut sim) => ends[k] = Some(fly_alone(&mut sim, stop)),
            Err(e) => ends[k] = Some(SampleEnd::Failed(0.0, e)),
        }
    }
    // One sample alone flies faster without the other three lanes.
    let batch = if sims.len() > 1 {
        batch::fly(&mut sims, stop)
    } else {
        None
    };
    match batch {
        Some(lane_ends) => {
            for ((sim, k), end) in sims.iter().zip(&which).zip(lane_ends) {
                ends[*k] = Some(match end {
                    LaneEnd::Stopped => SampleEnd::Stopped,
                    LaneEnd::Done | LaneEnd::Failed => end_of(sim),
                });
            }
        }
        None => {
            for (sim, k) in sims.iter_mut().zip(&which) {
                ends[*k] = Some(fly_alone(sim, stop));
            }
        }
    }
    ends.into_iter()
        .map(|e| e.unwrap_or(SampleEnd::Stopped))
        .collect()
}

/// Progress of a running sweep.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Samples finished.
    pub done: u64,
    /// Of those, failed.
    pub failed: u64,
    /// Samples of this run (the shard's share).
    pub total: u64,
}

/// How to run a sweep.
pub struct RunOptions<'a> {
    /// Worker threads (at least 1).
    pub threads: usize,
    /// Only this slice of the samples.
    pub shard: Option<Shard>,
    /// Set (by Ctrl-C) to stop: no new sample starts, running ones are dropped.
    pub stop: &'a AtomicBool,
    /// Start no more than this many samples, then end as an interrupted sweep (a deterministic
    /// stand-in for Ctrl-C in tests).
    pub stop_after: Option<u64>,
    /// Write the results folder here as the sweep goes (and at the end).
    pub out_dir: Option<&'a Path>,
    /// Called after every finished sample.
    pub progress: &'a mut dyn FnMut(Progress),
    /// Fly samples whose reference the vehicle cannot follow ([`crate::sim::feasibility`])
    /// instead of refusing them.
    pub allow_infeasible: bool,
    /// The results of an earlier, interrupted run of this sweep (or shard), read back from its
    /// folder: their samples are kept as they are and only the others fly, so the end is what
    /// one uninterrupted run gives (`quadsim sweep --resume`).
    pub resume: Option<Results>,
}

/// The scenario fields on which a reference's feasibility depends: the path (and the seed a
/// random path draws from), the vehicle and its mismatch, the wind, the limits and the horizon.
const FEASIBILITY_FIELDS: &[&str] = &[
    "reference",
    "vehicle",
    "mismatch",
    "wind",
    "limits",
    "run",
    "seed",
];

/// Whether a sweep's drawn fields can change whether its samples' references are feasible.
fn feasibility_varies(spec: &SweepSpec) -> bool {
    spec.parameters.iter().any(|p| {
        FEASIBILITY_FIELDS.iter().any(|f| {
            p.path == *f
                || p.path
                    .strip_prefix(f)
                    .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
        })
    })
}

/// A fingerprint of the sweep: its file and its base scenario (shards of different sweeps do not
/// merge).
pub fn fingerprint(spec: &SweepSpec) -> String {
    let base = spec.base.to_toml_string().unwrap_or_default();
    let h = |text: &str, seed: u64| {
        text.bytes().fold(seed, |h, b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    };
    format!(
        "{:016x}{:016x}",
        h(&spec.text, 0xcbf2_9ce4_8422_2325),
        h(&base, 0x8422_2325_cbf2_9ce4)
    )
}

/// The weights file a results folder keeps a copy of: the one the base scenario names by a
/// relative path that stays inside the scenario's folder (`weights_file = "learned.json"`,
/// `"out/w.json"`), copied to the same path in the results folder, where `base.toml` (written with
/// the same text, so the fingerprint holds) resolves it. Built-in weights need no copy; an absolute
/// path, or one that leaves the folder, is left where it is.
pub fn kept_weights_path(base: &Scenario) -> Option<String> {
    let path = base.controller.weights_file()?;
    let inside = !path.starts_with(crate::scenario::BUILTIN_PREFIX)
        && Path::new(path)
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)));
    inside.then(|| path.to_string())
}

/// Writes a file of the results folder atomically, creating its parent folders.
pub(crate) fn write_kept_file(
    path: &Path,
    bytes: &[u8],
) -> Result<(), crate::error::ScenarioError> {
    let io = |e| super::results::io_error(path, e);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io)?;
    }
    crate::atomic_file::write_bytes_atomic(path, bytes).map_err(io)
}

/// The number of samples of a slice and the index of its `p`-th sample.
fn slice(total: u64, shard: Option<Shard>) -> (u64, impl Fn(u64) -> u64) {
    let (k, n) = shard.map_or((1, 1), |s| (s.k, s.n));
    let count = if total >= k { (total - k) / n + 1 } else { 0 };
    (count, move |p: u64| (k - 1) + p * n)
}

/// Runs the sweep (or its shard) and returns its results, rows ordered by index.
pub fn run(spec: &SweepSpec, opts: RunOptions<'_>) -> Result<Results, SweepError> {
    let sampler = Sampler::new(spec);
    let columns = sampler.columns();
    let total = spec.total();
    let (count, index_of) = slice(total, opts.shard);
    let meta = |done: u64, failed: u64, complete: bool| ResultsMeta {
        format: 1,
        name: spec.name.clone(),
        fingerprint: fingerprint(spec),
        total,
        shard: opts.shard.filter(|s| s.n > 1),
        group_by: spec.group_by.clone(),
        columns: columns
            .iter()
            .map(|(name, kind)| Column {
                name: name.clone(),
                kind: *kind,
            })
            .collect(),
        done,
        failed,
        complete,
    };
    if let Some(dir) = opts.out_dir {
        // The sweep file and its resolved base scenario: the folder regenerates any sample's
        // scenario on its own (`quadsim gui`'s sweep viewer), wherever the base file was.
        let base = spec.base.to_toml_string()?;
        for (name, text) in [
            (super::results::SWEEP_FILE, spec.text.as_str()),
            (super::results::BASE_FILE, base.as_str()),
        ] {
            write_kept_file(&dir.join(name), text.as_bytes())?;
        }
        if let Some(weights) = kept_weights_path(&spec.base) {
            let text = spec.base.read_referenced(&weights)?;
            write_kept_file(&dir.join(&weights), text.as_bytes())?;
        }
    }
    // Feasibility: when no drawn field can change it, the first sample's check holds for every
    // sample and an infeasible sweep is refused before anything runs; otherwise each sample is
    // checked and one that is infeasible is a failed row that says so.
    let check_each = !opts.allow_infeasible && feasibility_varies(spec);
    if !opts.allow_infeasible && !check_each && count > 0 {
        let first = sampler.sample(index_of(0), &columns)?;
        if let Err(e) = crate::sim::feasibility::check_reference(&first.scenario) {
            return Err(SweepError::Invalid {
                field: "reference".into(),
                value: first.scenario.name.clone(),
                reason: format!("{e} in every sample; --allow-infeasible flies them anyway"),
            });
        }
    }
    // Resuming: the earlier rows stay, and only the samples they lack fly.
    let mut rows: Vec<SampleRow> = Vec::new();
    let mut failed = 0u64;
    if let Some(earlier) = opts.resume {
        let m = &earlier.meta;
        let this = meta(0, 0, false);
        if m.fingerprint != this.fingerprint || m.total != total || m.shard != this.shard {
            return Err(SweepError::Invalid {
                field: "--resume".into(),
                value: m.name.clone(),
                reason: format!(
                    "the results folder holds another sweep's results (or another shard's):                      {} of {} samples{}, fingerprint {}; this is {} of {} samples{}, fingerprint                      {}",
                    m.name,
                    m.total,
                    m.shard
                        .map_or(String::new(), |s| format!(", shard {}/{}", s.k, s.n)),
                    m.fingerprint,
                    this.name,
                    this.total,
                    this.shard
                        .map_or(String::new(), |s| format!(", shard {}/{}", s.k, s.n)),
                    this.fingerprint
                ),
            });
        }
        for row in earlier.rows {
            failed += u64::from(row.failure.is_some());
            rows.push(row);
        }
    }
    let kept: std::collections::BTreeSet<u64> = rows.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = (0..count)
        .map(&index_of)
        .filter(|i| !kept.contains(i))
        .collect();
    let threads = opts.threads.max(1).min(todo.len().max(1));
    let next = AtomicU64::new(0);
    let left = todo.len() as u64;
    let limit = opts.stop_after.map_or(left, |k| k.min(left));
    let stop = opts.stop;
    let (tx, rx) = mpsc::channel::<SampleRow>();
    let tables = TableCache::default();
    let mut write_error = None;
    std::thread::scope(|scope| {
        for _ in 0..threads {
            let tx = tx.clone();
            let (next, sampler, columns, todo, tables) =
                (&next, &sampler, &columns, &todo, &tables);
            scope.spawn(move || {
                loop {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    // A block of consecutive samples: they fly in one batch's lanes.
                    let p = next.fetch_add(LANES as u64, Ordering::Relaxed);
                    if p >= limit {
                        break;
                    }
                    let indices: Vec<u64> =
                        todo[p as usize..(p + LANES as u64).min(limit) as usize].to_vec();
                    let rows = std::panic::catch_unwind(AssertUnwindSafe(|| {
                        sample_rows(sampler, columns, &indices, stop, tables, check_each)
                    }))
                    .unwrap_or_else(|_| {
                        // Which sample panicked: each alone.
                        indices
                            .iter()
                            .map(|index| {
                                std::panic::catch_unwind(AssertUnwindSafe(|| {
                                    sample_rows(
                                        sampler,
                                        columns,
                                        &[*index],
                                        stop,
                                        tables,
                                        check_each,
                                    )
                                    .pop()
                                    .flatten()
                                }))
                                .unwrap_or_else(|_| {
                                    Some(failed_row(
                                        *index,
                                        columns.len(),
                                        0.0,
                                        "the simulation panicked".into(),
                                    ))
                                })
                            })
                            .collect()
                    });
                    let stopped = rows.iter().any(Option::is_none);
                    if rows.into_iter().flatten().any(|row| tx.send(row).is_err()) || stopped {
                        break;
                    }
                }
            });
        }
        drop(tx);
        let mut last_write = Instant::now();
        let mut write_cost = Duration::ZERO;
        for row in rx {
            failed += u64::from(row.failure.is_some());
            rows.push(row);
            let done = rows.len() as u64;
            (opts.progress)(Progress {
                done,
                failed,
                total: count,
            });
            // A checkpoint every 2 s, or less often if writing takes long (at most 5 % of the time).
            if let Some(dir) = opts.out_dir
                && last_write.elapsed() > Duration::from_secs(2).max(write_cost * 20)
            {
                let started = Instant::now();
                rows.sort_by_key(|r| r.index);
                let partial = Results {
                    meta: meta(done, failed, false),
                    rows: std::mem::take(&mut rows),
                };
                if let Err(e) = partial.write_to(dir) {
                    write_error = Some(e);
                    stop.store(true, Ordering::Relaxed);
                }
                rows = partial.rows;
                write_cost = started.elapsed();
                last_write = Instant::now();
            }
        }
    });
    if let Some(e) = write_error {
        return Err(e);
    }
    rows.sort_by_key(|r| r.index);
    let done = rows.len() as u64;
    let results = Results {
        meta: meta(done, failed, done == count),
        rows,
    };
    if let Some(dir) = opts.out_dir {
        results.write_to(dir)?;
    }
    Ok(results)
}

fn failed_row(index: u64, n_values: usize, t: f64, why: String) -> SampleRow {
    let mut metrics = vec![None; METRIC_COLUMNS.len()];
    if let Some(last) = metrics.last_mut() {
        *last = Some(t);
    }
    // A failed sample did not succeed.
    if let Some(k) = METRIC_COLUMNS.iter().position(|(n, ..)| *n == "success") {
        metrics[k] = Some(0.0);
    }
    SampleRow {
        index,
        group: String::new(),
        values: vec![super::results::Cell::Null; n_values],
        metrics,
        failure: Some(why),
    }
}

/// Draws and flies the samples `indices` (together where they can share lanes); `None` for a
/// sample the sweep stopped while it ran. With `check_feasible`, a sample whose reference its
/// vehicle cannot follow is not flown: its row fails with the reason.
fn sample_rows(
    sampler: &Sampler<'_>,
    columns: &[(String, super::spec::ColumnKind)],
    indices: &[u64],
    stop: &AtomicBool,
    tables: &TableCache,
    check_feasible: bool,
) -> Vec<Option<SampleRow>> {
    let mut rows: Vec<Option<SampleRow>> = Vec::new();
    let mut drawn_samples = Vec::new();
    for &index in indices {
        match sampler.sample(index, columns) {
            Ok(d) => {
                let infeasible = check_feasible
                    .then(|| crate::sim::feasibility::check_reference(&d.scenario).err())
                    .flatten();
                let mut row = failed_row(index, 0, 0.0, String::new());
                row.group = d.group.clone();
                row.values = d.values.clone();
                rows.push(Some(row));
                match infeasible {
                    // Not flown: the row stays failed at t = 0, saying why.
                    Some(e) => {
                        if let Some(Some(row)) = rows.last_mut() {
                            row.failure = Some(format!("infeasible: {e}"));
                        }
                    }
                    None => drawn_samples.push((rows.len() - 1, d)),
                }
            }
            Err(e) => rows.push(Some(failed_row(
                index,
                columns.len(),
                0.0,
                format!("invalid sample: {e}"),
            ))),
        }
    }
    let scenarios: Vec<&Scenario> = drawn_samples.iter().map(|(_, d)| &d.scenario).collect();
    let ends = run_samples_with(&scenarios, stop, Some(tables));
    for ((k, drawn), end) in drawn_samples.iter().zip(ends) {
        let Some(row) = rows[*k].as_mut() else {
            continue;
        };
        match end {
            SampleEnd::Done(m, critics) => {
                let learning = drawn.scenario.controller.learns();
                row.metrics = metric_values(&m, critics, learning);
                row.failure = None;
            }
            SampleEnd::Failed(t, why) => {
                if let Some(last) = row.metrics.last_mut() {
                    *last = Some(t);
                }
                row.failure = Some(why);
            }
            SampleEnd::Stopped => rows[*k] = None,
        }
    }
    rows
}

/// The `k` worst samples: failures first (in index order), then by steady RMS error, largest first.
pub fn worst(results: &Results, k: usize) -> Vec<u64> {
    let mut rows: Vec<&SampleRow> = results.rows.iter().collect();
    rows.sort_by(|a, b| {
        let key = |r: &SampleRow| r.metric("steady_rms").unwrap_or(f64::NAN);
        b.failure
            .is_some()
            .cmp(&a.failure.is_some())
            .then_with(|| key(b).total_cmp(&key(a)))
            .then(a.index.cmp(&b.index))
    });
    rows.into_iter().take(k).map(|r| r.index).collect()
}

/// Flies sample `index` again with its recording (the same bits as in the sweep) and writes
/// `recordings/sample-INDEX.csv` and its scenario `recordings/sample-INDEX.toml` into `dir`.
pub fn keep_recording(spec: &SweepSpec, index: u64, dir: &Path) -> Result<(), SweepError> {
    let sampler = Sampler::new(spec);
    let columns = sampler.columns();
    let drawn = sampler.sample(index, &columns)?;
    let io = |path: &Path, e: std::io::Error| crate::error::ScenarioError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let toml = dir.join("recordings").join(format!("sample-{index}.toml"));
    let text = drawn.scenario.to_toml_string()?;
    crate::atomic_file::write_bytes_atomic(&toml, text.as_bytes()).map_err(|e| io(&toml, e))?;
    let mut sim = Simulation::new(&drawn.scenario).map_err(|e| match e {
        SimError::Scenario(s) => s,
        other => crate::error::ScenarioError::Invalid {
            field: format!("sample {index}"),
            value: String::new(),
            reason: other.to_string(),
        },
    })?;
    // A failure is part of what the recording shows: keep what ran.
    let _ = sim.run_to_end(|_| {});
    let csv = dir.join("recordings").join(format!("sample-{index}.csv"));
    crate::atomic_file::write_atomic(&csv, |mut w| {
        crate::export::write_csv(sim.recording(), &mut w)
    })
    .map_err(|e| io(&csv, e))
}
