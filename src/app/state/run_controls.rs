//! The run controls' plain data: play state, speed, the time cursor and the plots' time window,
//! and the per-frame step budget ([`super::AppState::advance`] spends it). The toolbar and the
//! timeline that change them are `app::controls`.

use serde::{Deserialize, Serialize};

use super::UiState;

/// Wall time the simulation may use per frame, s (leaves room for drawing in a 16 ms frame).
pub const STEP_BUDGET_S: f64 = 0.008;
/// Slowest and fastest speed of the slider (simulated s per wall s).
pub const SPEED_RANGE: (f64, f64) = (0.1, 100.0);
/// Longest frame interval counted as simulated time (a stalled frame does not jump ahead; slow
/// software rendering at 5-10 frames per second still runs at real time).
pub(crate) const MAX_FRAME_DT: f64 = 0.25;
/// Largest step budget at "max" speed, s: half the frame interval, between [`STEP_BUDGET_S`] and this.
pub(crate) const MAX_SPEED_BUDGET_S: f64 = 0.05;

/// What the plots show.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum TimeWindow {
    /// The last this many seconds (ending at the cursor).
    Sliding(f64),
    /// The whole run.
    Full,
}

impl TimeWindow {
    /// Seconds shown, `None` for the whole run.
    pub fn seconds(&self) -> Option<f64> {
        match self {
            TimeWindow::Sliding(s) => Some(*s),
            TimeWindow::Full => None,
        }
    }
}

/// Play state, speed and the time cursor.
#[derive(Clone, Debug)]
pub struct RunControls {
    /// Whether the simulation advances.
    pub playing: bool,
    /// Simulated s per wall s.
    pub speed: f64,
    /// Step as fast as the budget allows.
    pub max_speed: bool,
    /// Plot window.
    pub window: TimeWindow,
    /// Inspected time (`None`: live, the latest sample).
    pub cursor_t: Option<f64>,
    /// Run (at full speed) until this time, then pause.
    pub run_target: Option<f64>,
    /// Simulated time owed to the real-time schedule, s.
    pub(crate) debt: f64,
    /// Measured real-time factor (smoothed).
    pub rtf: f64,
    /// Whether the last frame ran out of its step budget.
    pub budget_limited: bool,
}

impl RunControls {
    /// Paused at t = 0 with the remembered speed and window.
    pub fn new(state: &UiState) -> Self {
        Self {
            playing: false,
            speed: state.speed.clamp(SPEED_RANGE.0, SPEED_RANGE.1),
            max_speed: state.max_speed,
            window: state.window,
            cursor_t: None,
            run_target: None,
            debt: 0.0,
            rtf: 0.0,
            budget_limited: false,
        }
    }

    pub(crate) fn on_reset(&mut self) {
        self.cursor_t = None;
        self.run_target = None;
        self.debt = 0.0;
        self.rtf = 0.0;
    }
}
