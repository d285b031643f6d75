//! Drawing the samples: deterministic, platform independent and counter based, so that any sample
//! can be drawn alone (by `--sample K`, by any shard, by any thread) and gives the same bits.
//!
//! Sample `i` is grid point `i mod G` (of `G` grid points) and replicate `r = i div G`. A random
//! parameter of replicate `r` is drawn from a SplitMix64 stream seeded by the sweep's seed, the
//! parameter's path and `r` alone — not by the grid point — so every grid point sees the same draws
//! for the same replicate (common random numbers: the controllers of a `controller.kind` grid fly
//! the same perturbed plants, and their differences are not sampling noise).

use crate::math::DetMath;
use crate::math::SplitMix64;
use crate::scenario::Scenario;
use crate::settings::{self, Value};

use super::results::Cell;
use super::spec::{
    CONTROLLER_LABEL, ColumnKind, Distribution, INTENSITY, Parameter, SweepError, SweepSpec,
    at_parameter, get_field, set_field,
};

/// The path suffix of the probing signal's seed (the ADP controller's `probing` section).
const PROBING_SEED_SUFFIX: &str = ".probing.seed";
/// The path of the scenario's own seed.
const SCENARIO_SEED: &str = "seed";

/// 64-bit FNV-1a of a text (stable across platforms and Rust versions, unlike `Hash`).
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The random stream of one key (a parameter path) of one replicate.
pub fn stream(seed: u64, replicate: u64, key: &str) -> SplitMix64 {
    let mut g = SplitMix64(seed ^ fnv1a(key));
    let k = g.next_u64();
    let mut s = SplitMix64(k ^ replicate.wrapping_mul(0xD1B5_4A32_D192_ED03));
    // One output decorrelates neighbouring replicates' states.
    s.next_u64();
    s
}

/// Φ(x), the standard normal CDF.
fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Φ⁻¹(p) for p in (0, 1): Acklam's rational approximation refined by one Halley step on Φ.
// The coefficients as Acklam published them.
#[allow(clippy::excessive_precision)]
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383577518672690e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    let x = if p < 0.02425 {
        tail((-2.0 * p.dln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).dln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    // Halley's step: e = Φ(x) - p, u = e sqrt(2 pi) exp(x²/2).
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (0.5 * x * x).dexp();
    x - u / (1.0 + 0.5 * x * u)
}

/// Draws one number of a random numeric distribution from `u` in [0, 1).
pub fn draw_number(d: &Distribution, rng: &mut SplitMix64) -> f64 {
    let u = rng.next_f64();
    match d {
        Distribution::Uniform { lo, hi } => (lo + (hi - lo) * u).min(*hi),
        Distribution::LogUniform { lo, hi } => {
            let (a, b) = (lo.dln(), hi.dln());
            (a + (b - a) * u).dexp().clamp(*lo, *hi)
        }
        Distribution::Normal {
            mean,
            std,
            min,
            max,
        } => {
            // Standardised window; one in the upper tail is drawn mirrored, where Φ is precise.
            let (a, b) = ((min - mean) / std, (max - mean) / std);
            let mirror = a > 0.0;
            let (a, b) = if mirror { (-b, -a) } else { (a, b) };
            let (pa, pb) = (normal_cdf(a), normal_cdf(b));
            let z = normal_quantile(pa + (pb - pa) * u).clamp(a, b);
            let z = if mirror { -z } else { z };
            (mean + std * z).clamp(*min, *max)
        }
        Distribution::Choice(v) => match &v[((u * v.len() as f64) as usize).min(v.len() - 1)] {
            Value::Number(x) => *x,
            _ => f64::NAN,
        },
        Distribution::List(_) | Distribution::Scale(_) | Distribution::PerIntensity(_) => f64::NAN,
    }
}

/// The grid axes: for each parameter, its position among the axes and its length.
struct Axis {
    parameter: usize,
    len: u64,
}

/// Draws the samples of a sweep.
pub struct Sampler<'a> {
    spec: &'a SweepSpec,
    axes: Vec<Axis>,
}

/// One drawn sample.
#[derive(Clone, Debug)]
pub struct DrawnSample {
    /// Its index in the sweep.
    pub index: u64,
    /// The drawn values, one per column of [`Sampler::columns`] (`Cell::Null` where a column's
    /// field does not exist in this sample, e.g. a probing seed for a controller without probing).
    pub values: Vec<Cell>,
    /// The value of the `group_by` field.
    pub group: String,
    /// The scenario to fly.
    pub scenario: Scenario,
}

impl<'a> Sampler<'a> {
    /// The sampler of a sweep.
    pub fn new(spec: &'a SweepSpec) -> Self {
        let axes = spec
            .parameters
            .iter()
            .enumerate()
            .filter_map(|(k, p)| {
                p.distribution.grid_len().map(|len| Axis {
                    parameter: k,
                    len: len as u64,
                })
            })
            .collect();
        Self { spec, axes }
    }

    /// The grid coordinate of each axis at grid point `cell` (the last axis varies fastest).
    fn coordinates(&self, mut cell: u64) -> Vec<u64> {
        let mut c = vec![0; self.axes.len()];
        for (k, axis) in self.axes.iter().enumerate().rev() {
            c[k] = cell % axis.len;
            cell /= axis.len;
        }
        c
    }

    /// The value of parameter `k` for a grid point and replicate; `current` is the value of its
    /// field before (the base value a scale factor multiplies).
    fn value_of(
        &self,
        k: usize,
        coords: &[u64],
        replicate: u64,
        current: &Value,
        intensity: f64,
    ) -> Result<Value, SweepError> {
        let p = &self.spec.parameters[k];
        let axis = self.axes.iter().position(|a| a.parameter == k);
        let pick = |d: &Distribution| -> Value {
            match (d, axis) {
                (Distribution::List(v), Some(a)) => v[coords[a] as usize].clone(),
                (Distribution::Choice(v), _) if !matches!(v[0], Value::Number(_)) => {
                    let u = stream(self.spec.seed, replicate, &p.path).next_f64();
                    v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone()
                }
                (d, _) => Value::Number(draw_number(
                    d,
                    &mut stream(self.spec.seed, replicate, &p.path),
                )),
            }
        };
        match &p.distribution {
            Distribution::Scale(inner) => {
                let Value::Number(factor) = pick(inner) else {
                    unreachable!("numeric factor")
                };
                match current {
                    Value::Number(base) => Ok(Value::Number(base * factor)),
                    other => Err(super::spec::at_parameter(
                        &p.path,
                        &other.to_string(),
                        crate::error::ScenarioError::Invalid {
                            field: p.path.clone(),
                            value: other.to_string(),
                            reason: "a scale factor needs a number to scale".into(),
                        },
                    )),
                }
            }
            Distribution::PerIntensity(inner) => {
                let Value::Number(per) = pick(inner) else {
                    unreachable!("numeric change")
                };
                match current {
                    Value::Number(base) => Ok(Value::Number(base + intensity * per)),
                    other => Err(super::spec::at_parameter(
                        &p.path,
                        &other.to_string(),
                        crate::error::ScenarioError::Invalid {
                            field: p.path.clone(),
                            value: other.to_string(),
                            reason: "a change per unit of intensity needs a number to change"
                                .into(),
                        },
                    )),
                }
            }
            d => Ok(pick(d)),
        }
    }

    /// The scenario of a grid point and replicate, with `check` called on every parameter with the
    /// scenario it is about to be set in.
    pub(crate) fn scenario_for(
        &self,
        cell: u64,
        replicate: u64,
        check: &mut dyn FnMut(&Parameter, &Scenario) -> Result<(), SweepError>,
    ) -> Result<Scenario, SweepError> {
        Ok(self.draw(cell, replicate, check)?.1)
    }

    fn draw(
        &self,
        cell: u64,
        replicate: u64,
        check: &mut dyn FnMut(&Parameter, &Scenario) -> Result<(), SweepError>,
    ) -> Result<(Vec<(String, Cell)>, Scenario), SweepError> {
        let coords = self.coordinates(cell);
        let mut s = self.spec.base_with_constants()?;
        let mut drawn = Vec::new();
        // The intensity axis is drawn first (sorted with the kinds).
        let mut intensity = 0.0;
        for (k, p) in self.spec.parameters.iter().enumerate() {
            let current = get_field(&s, &p.path).map_err(|e| at_parameter(&p.path, "", e))?;
            check(p, &s)?;
            let value = self.value_of(k, &coords, replicate, &current, intensity)?;
            if p.path == INTENSITY
                && let Value::Number(x) = value
            {
                intensity = x;
            }
            set_field(&mut s, &p.path, value.clone())
                .map_err(|e| at_parameter(&p.path, &value.to_string(), e))?;
            drawn.push((p.path.clone(), cell_of(&value, p.kind)));
        }
        let per = &self.spec.per_sample;
        let seed_of = |key: &str| stream(self.spec.seed, replicate, key).next_u64() >> 33;
        if per.seed {
            let seed = seed_of(SCENARIO_SEED);
            s.seed = seed;
            drawn.push((SCENARIO_SEED.to_string(), Cell::Integer(seed as i64)));
        }
        if per.probing_seed || per.disturbance_phases {
            for e in settings::entries(&mut s.clone()) {
                if per.probing_seed && e.path.ends_with(PROBING_SEED_SUFFIX) {
                    let seed = seed_of(&e.path);
                    settings::set(&mut s, &e.path, Value::Number(seed as f64))
                        .map_err(|er| at_parameter(&e.path, "", er))?;
                    drawn.push((e.path.clone(), Cell::Integer(seed as i64)));
                }
                if per.disturbance_phases
                    && e.path.starts_with("disturbance.")
                    && matches!(e.value, Value::Numbers(_))
                {
                    // A list of sinusoidal terms: each term's phase.
                    for i in 0.. {
                        let path = format!("{}[{i}].phase", e.path);
                        if s.get(&path).is_err() {
                            break;
                        }
                        let phase = std::f64::consts::TAU
                            * stream(self.spec.seed, replicate, &path).next_f64();
                        settings::set(&mut s, &path, Value::Number(phase))
                            .map_err(|er| at_parameter(&path, "", er))?;
                        drawn.push((path, Cell::Float(phase)));
                    }
                }
            }
        }
        s.validate().map_err(|e| at_parameter("", "", e))?;
        Ok((drawn, s))
    }

    /// The columns of the drawn values: every parameter, then the per-sample seeds and phases
    /// of any grid point, with their types.
    pub fn columns(&self) -> Vec<(String, ColumnKind)> {
        let mut cols: Vec<(String, ColumnKind)> = self
            .spec
            .parameters
            .iter()
            .map(|p| (p.path.clone(), p.kind))
            .collect();
        let grid = self.spec.grid_points();
        for cell in 0..grid.min(1000) {
            if let Ok((drawn, _)) = self.draw(cell, 0, &mut |_, _| Ok(())) {
                for (name, c) in drawn {
                    if !cols.iter().any(|(n, _)| *n == name) {
                        let kind = match c {
                            Cell::Integer(_) => ColumnKind::Integer,
                            _ => ColumnKind::Float,
                        };
                        cols.push((name, kind));
                    }
                }
            }
        }
        cols
    }

    /// Sample `index` with its values laid out along `columns`.
    pub fn sample(
        &self,
        index: u64,
        columns: &[(String, ColumnKind)],
    ) -> Result<DrawnSample, SweepError> {
        let grid = self.spec.grid_points();
        let (cell, replicate) = (index % grid, index / grid);
        let (drawn, mut scenario) = self.draw(cell, replicate, &mut |_, _| Ok(()))?;
        let values = columns
            .iter()
            .map(|(name, _)| {
                drawn
                    .iter()
                    .find(|(n, _)| n == name)
                    .map_or(Cell::Null, |(_, c)| c.clone())
            })
            .collect();
        let group = match &self.spec.group_by {
            // The controller by label: the label drawn.
            Some(path) if path == CONTROLLER_LABEL => drawn
                .iter()
                .find(|(n, _)| n == CONTROLLER_LABEL)
                .map_or_else(
                    || scenario.controller.kind_name().to_string(),
                    |(_, c)| match c {
                        Cell::Text(t) => t.clone(),
                        other => format!("{other:?}"),
                    },
                ),
            Some(path) => match scenario.get(path) {
                Ok(Value::Text(t)) => t,
                Ok(v) => v.to_string(),
                Err(_) => String::new(),
            },
            None => "all".to_string(),
        };
        scenario.name = format!("{}-{index}", self.spec.name);
        scenario.description = format!(
            "sample {index} of sweep {} (base {})",
            self.spec.name, self.spec.base_name
        );
        Ok(DrawnSample {
            index,
            values,
            group,
            scenario,
        })
    }
}

/// A drawn value as a results cell of the column's type.
fn cell_of(v: &Value, kind: ColumnKind) -> Cell {
    match (v, kind) {
        (Value::Number(x), ColumnKind::Integer) => Cell::Integer(*x as i64),
        (Value::Number(x), _) => Cell::Float(*x),
        (Value::Bool(b), _) => Cell::Bool(*b),
        (Value::Text(t), _) => Cell::Text(t.clone()),
        (Value::None, _) => Cell::Null,
        (v @ Value::Numbers(_), _) => Cell::Text(v.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Φ⁻¹ inverts Φ to near machine precision over the body and the tails.
    #[test]
    fn the_normal_quantile_inverts_the_cdf() {
        for k in 1..1000 {
            let p = k as f64 / 1000.0;
            let x = normal_quantile(p);
            assert!((normal_cdf(x) - p).abs() < 1e-14, "p = {p}");
        }
        for p in [1e-10, 1e-6, 1.0 - 1e-6] {
            let x = normal_quantile(p);
            assert!(
                ((normal_cdf(x) - p) / p.min(1.0 - p)).abs() < 1e-9,
                "p = {p}"
            );
        }
        // Φ(1.959963984540054) = 0.975 (the familiar 95 % two-sided point).
        assert!((normal_quantile(0.975) - 1.959963984540054).abs() < 1e-12);
    }
}
