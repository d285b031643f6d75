//! One scenario flown once per probing seed, in parallel (`quadsim learn --seeds`, the Python
//! package's `quadsim.learn(seeds=...)`): how robust the learning is to the probing signal.
//!
//! Each run is independent and deterministic, so the results do not depend on the thread count.

use std::sync::atomic::{AtomicUsize, Ordering};

use super::{Metrics, SimError, Simulation};
use crate::scenario::{Scenario, ScenarioError};

/// The outcome of one seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedOutcome {
    /// The probing seed.
    pub seed: u64,
    /// The metrics at the horizon, or why the run stopped.
    pub result: Result<Metrics, SimError>,
}

/// Parses a seed list: `a-b` (inclusive, at most 10,000 seeds), comma-separated items, or one seed.
pub fn parse_seeds(spec: &str) -> Result<Vec<u64>, String> {
    let bad = || format!("\"{spec}\" is not a seed list such as 1-32 or 3,5,8");
    let mut out = Vec::new();
    for item in spec.split(',').map(str::trim) {
        match item.split_once('-') {
            Some((a, b)) => {
                let (a, b): (u64, u64) = (
                    a.trim().parse().map_err(|_| bad())?,
                    b.trim().parse().map_err(|_| bad())?,
                );
                if b < a || b - a >= 10_000 {
                    return Err(bad());
                }
                out.extend(a..=b);
            }
            None => out.push(item.parse().map_err(|_| bad())?),
        }
    }
    if out.is_empty() {
        return Err(bad());
    }
    Ok(out)
}

/// Flies `scenario` once per probing seed (the paper's controller's `probing.seed`) on `threads`
/// worker threads (`None`: every core), and returns the outcomes in the order of `seeds`.
pub fn learn_seeds(
    scenario: &Scenario,
    seeds: &[u64],
    threads: Option<usize>,
) -> Result<Vec<SeedOutcome>, ScenarioError> {
    if scenario.controller.clone().probing_seed_mut().is_none() {
        return Err(ScenarioError::Invalid {
            field: scenario
                .path_of(&crate::control::KIND)
                .unwrap_or_else(|| crate::control::KIND.key.into()),
            value: format!("\"{}\"", scenario.controller.kind_name()),
            reason: "learning over probing seeds needs the paper's controller (kind = \"adp\"), the one with probing".into(),
        });
    }
    scenario.validate()?;
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, seeds.len().max(1));
    let next = AtomicUsize::new(0);
    let run = |seed: u64| {
        let mut s = scenario.clone();
        if let Some(probing_seed) = s.controller.probing_seed_mut() {
            *probing_seed = Some(seed);
        }
        let result = Simulation::new(&s).and_then(|mut sim| {
            sim.run_to_end(|_| {})?;
            Ok(sim.metrics())
        });
        SeedOutcome { seed, result }
    };
    let mut outcomes: Vec<(usize, SeedOutcome)> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                scope.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let k = next.fetch_add(1, Ordering::Relaxed);
                        let Some(&seed) = seeds.get(k) else {
                            break mine;
                        };
                        mine.push((k, run(seed)));
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_default())
            .collect()
    });
    // A worker that panicked lost its seeds: fly them here rather than drop them.
    outcomes.sort_by_key(|(k, _)| *k);
    let mut out = Vec::with_capacity(seeds.len());
    let mut done = outcomes.into_iter().peekable();
    for (k, &seed) in seeds.iter().enumerate() {
        match done.next_if(|(j, _)| *j == k) {
            Some((_, o)) => out.push(o),
            None => out.push(run(seed)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_lists_parse() {
        assert_eq!(parse_seeds("3"), Ok(vec![3]));
        assert_eq!(parse_seeds("1-3, 7"), Ok(vec![1, 2, 3, 7]));
        assert!(parse_seeds("3-1").is_err());
        assert!(parse_seeds("x").is_err());
        assert!(parse_seeds("0-20000").is_err());
    }

    /// The outcomes are the single runs' metrics, in the order asked, whatever the thread count.
    #[test]
    fn seeds_give_the_single_runs_in_order() {
        let mut s = Scenario::builtin("paper-learning").expect("built-in scenario");
        s.run.duration = 2.0;
        s.run.steady_window_start = Some(1.0);
        s.run.estimation_window_start = Some(0.1);
        let seeds = [5, 2, 9];
        let two = learn_seeds(&s, &seeds, Some(2)).expect("runs");
        let one = learn_seeds(&s, &seeds, Some(1)).expect("runs");
        assert_eq!(two, one);
        for (o, &seed) in two.iter().zip(&seeds) {
            assert_eq!(o.seed, seed);
            let mut single = s.clone();
            *single.controller.probing_seed_mut().expect("probing") = Some(seed);
            let mut sim = Simulation::new(&single).expect("builds");
            sim.run_to_end(|_| {}).expect("runs");
            assert_eq!(o.result.as_ref().ok(), Some(&sim.metrics()));
        }
        // Different seeds learn differently (the probing signal differs).
        assert_ne!(two[0].result, two[1].result);
    }
}
