//! The time-only signals of a run, the reference and the disturbance, tabulated once at every
//! instant the RK4 visits (`t_k = k dt` and `t_k + dt/2`), so that the samples of a sweep that
//! fly the same reference and disturbance share them instead of each evaluating them again
//! (about a seventh of a tracking run's cost: their sines and cosines need argument reduction).
//!
//! Each entry holds the very values `Reference::sample` and `Disturbance::at` give at the very
//! time bits the simulation asks for, and a lookup checks those bits: a run with a table computes
//! the same bits as one without (any instant the table does not hold is computed as usual).

use std::sync::{Arc, Mutex};

use nalgebra::Vector3;

use crate::disturbance::{Disturbance, DisturbanceSpec};
use crate::reference::{Reference, ReferenceSample, ReferenceSpec};
use crate::scenario::Scenario;

/// One tabulated instant.
#[derive(Clone, Copy, Debug)]
struct Entry {
    /// The bits of its time.
    t: u64,
    reference: ReferenceSample,
    d_p: Vector3<f64>,
    d_a: Vector3<f64>,
}

/// The reference and disturbance of a run at the instants its RK4 visits.
#[derive(Debug)]
pub struct ExogenousTable {
    reference: ReferenceSpec,
    disturbance: DisturbanceSpec,
    dt: f64,
    /// `2 / dt`: the index of an instant is `t 2 / dt` rounded.
    inv_half_dt: f64,
    entries: Vec<Entry>,
}

impl ExogenousTable {
    /// Most instants a table holds (about 20 MB: 65 s at dt = 1 ms); a longer run gets none.
    pub const MAX_ENTRIES: usize = 1 << 17;

    /// The table of a scenario's reference and disturbance over its horizon, at the instants its
    /// simulation visits: `t_k` as the step computes it (`k dt`, from t = 0) and `t_k + dt / 2`.
    /// `None` when the run is longer than [`ExogenousTable::MAX_ENTRIES`] instants.
    pub fn new(scenario: &Scenario) -> Option<Self> {
        let dt = scenario.integrator.dt;
        let steps = (scenario.run.duration / dt).ceil();
        // (Also no table for a step that is not positive or a horizon that is not finite.)
        let fits = steps >= 0.0 && 2.0 * steps + 4.0 <= Self::MAX_ENTRIES as f64;
        if !fits {
            return None;
        }
        let steps = steps as usize + 1;
        let len = 2 * steps + 2;
        let reference = scenario.flown_reference().ok()?;
        let disturbance = scenario.disturbance.clone();
        let entry = |t: f64| {
            let (d_p, d_a) = disturbance.at(t);
            Entry {
                t: t.to_bits(),
                reference: reference.sample(t),
                d_p,
                d_a,
            }
        };
        let mut entries = Vec::with_capacity(len);
        for k in 0..=steps {
            // As `Simulation::step` computes them: `epoch + steps * dt` with the epoch at 0, and
            // the midpoint from the step's start.
            let t = 0.0 + k as f64 * dt;
            entries.push(entry(t));
            entries.push(entry(t + 0.5 * dt));
        }
        Some(Self {
            reference,
            disturbance,
            dt,
            inv_half_dt: 2.0 / dt,
            entries,
        })
    }

    /// Whether this table holds the signals of a run with this reference, disturbance and step.
    pub fn fits(&self, reference: &ReferenceSpec, disturbance: &DisturbanceSpec, dt: f64) -> bool {
        self.dt.to_bits() == dt.to_bits()
            && self.reference == *reference
            && self.disturbance == *disturbance
    }

    /// The reference and disturbance at `t`, if the table holds exactly that instant.
    #[inline]
    pub fn at(&self, t: f64) -> Option<(ReferenceSample, Vector3<f64>, Vector3<f64>)> {
        let i = (t * self.inv_half_dt).round();
        if i.is_nan() || i < 0.0 {
            return None;
        }
        let e = self.entries.get(i as usize)?;
        (e.t == t.to_bits()).then_some((e.reference, e.d_p, e.d_a))
    }
}

/// The tables of a sweep's workers: a run gets one when a sample before it flew the same
/// reference, disturbance, step and horizon (a sweep that draws the disturbance per sample never
/// builds one). At most [`TableCache::TABLES`] tables are kept, the most recently built.
#[derive(Debug, Default)]
pub struct TableCache {
    /// Signals seen: the scenario they came from and their table once built (most recent last).
    seen: Mutex<Vec<(Scenario, Option<Arc<ExogenousTable>>)>>,
}

impl TableCache {
    /// Most tables kept.
    pub const TABLES: usize = 2;
    /// Most signals remembered without a table.
    const SEEN: usize = 8;

    /// A table for `scenario`'s run, if a run with the same signals came before it.
    pub fn table_for(&self, scenario: &Scenario) -> Option<Arc<ExogenousTable>> {
        let same = |a: &Scenario| {
            a.integrator.dt.to_bits() == scenario.integrator.dt.to_bits()
                && a.run.duration >= scenario.run.duration
                && a.reference == scenario.reference
                && a.seed == scenario.seed
                && a.disturbance == scenario.disturbance
        };
        let mut seen = self.seen.lock().unwrap_or_else(|e| e.into_inner());
        let Some(pos) = seen.iter().position(|(s, _)| same(s)) else {
            if seen.len() >= Self::SEEN {
                seen.remove(0);
            }
            seen.push((scenario.clone(), None));
            return None;
        };
        let mut slot = seen.remove(pos);
        if slot.1.is_none() {
            slot.1 = ExogenousTable::new(&slot.0).map(Arc::new);
            // Keep the most recent tables only (memory stays bounded whatever the sweep).
            let built = seen.iter().filter(|(_, t)| t.is_some()).count();
            if built >= Self::TABLES
                && let Some(oldest) = seen.iter().position(|(_, t)| t.is_some())
            {
                seen[oldest].1 = None;
            }
        }
        let table = slot.1.clone();
        seen.push(slot);
        table
    }
}
