//! Which plot groups the plot panel shows, and the groups themselves: plain data the state
//! remembers. Which plots a group draws is `app::layout` (`PlotGroups::rows`).

use serde::{Deserialize, Serialize};

/// Which plot groups the plot panel shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlotGroups {
    /// Critic weights W_c1, W_c2.
    pub weights: bool,
    /// d_p, d_a and their estimates.
    pub disturbances: bool,
    /// Position and attitude with their references.
    pub states: bool,
    /// Tracking errors.
    pub errors: bool,
    /// PWM and HJB residual.
    pub pwm_hjb: bool,
    /// Wind and air-relative velocity (when the scenario has wind).
    pub wind: bool,
}

impl Default for PlotGroups {
    fn default() -> Self {
        Self {
            weights: true,
            disturbances: true,
            states: true,
            errors: true,
            pwm_hjb: true,
            wind: true,
        }
    }
}

impl PlotGroups {
    /// No group.
    pub const NONE: PlotGroups = PlotGroups {
        weights: false,
        disturbances: false,
        states: false,
        errors: false,
        pwm_hjb: false,
        wind: false,
    };
}

/// One group of plots of the plot panel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PlotGroup {
    /// Critic weights W_c1, W_c2.
    Weights,
    /// d_p, d_a and their estimates.
    Disturbances,
    /// Wind and air-relative velocity.
    Wind,
    /// Position and attitude with their references (and the measurement error with noise).
    States,
    /// Tracking errors.
    Errors,
    /// PWM and HJB residual.
    PwmHjb,
}

impl PlotGroup {
    /// Every group, in the default layout's order.
    pub const ALL: [PlotGroup; 6] = [
        PlotGroup::Weights,
        PlotGroup::Disturbances,
        PlotGroup::Wind,
        PlotGroup::States,
        PlotGroup::Errors,
        PlotGroup::PwmHjb,
    ];

    /// The tab title.
    pub fn title(self) -> &'static str {
        match self {
            PlotGroup::Weights => "Weights",
            PlotGroup::Disturbances => "Disturbances",
            PlotGroup::Wind => "Wind",
            PlotGroup::States => "States",
            PlotGroup::Errors => "Errors",
            PlotGroup::PwmHjb => "PWM / HJB",
        }
    }

    /// Whether `groups` shows this group (its switch in the Settings menu).
    pub fn shown_mut(self, groups: &mut PlotGroups) -> &mut bool {
        match self {
            PlotGroup::Weights => &mut groups.weights,
            PlotGroup::Disturbances => &mut groups.disturbances,
            PlotGroup::Wind => &mut groups.wind,
            PlotGroup::States => &mut groups.states,
            PlotGroup::Errors => &mut groups.errors,
            PlotGroup::PwmHjb => &mut groups.pwm_hjb,
        }
    }

    /// The selection of this group alone.
    pub fn only(self) -> PlotGroups {
        let mut groups = PlotGroups::NONE;
        *self.shown_mut(&mut groups) = true;
        groups
    }
}
