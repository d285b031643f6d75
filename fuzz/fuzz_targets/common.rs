//! What the fuzz targets share.

use quadsim::sim::{SimError, Simulation};

/// Flies at most `max_steps` steps, or to the horizon. Returns whether the run stopped with a
/// divergence diagnostic (at a finite time); any other failed step is a bug and panics.
pub fn fly(sim: &mut Simulation, max_steps: usize) -> bool {
    for _ in 0..max_steps {
        if sim.finished() {
            break;
        }
        match sim.step() {
            Ok(()) => {}
            Err(SimError::Diverged { t, .. }) => {
                assert!(t.is_finite(), "divergence at a non-finite time");
                return true;
            }
            Err(e) => panic!("a step failed without a divergence: {e}"),
        }
    }
    false
}
