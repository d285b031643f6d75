//! The comparison ("ghost") run: a second simulation of a modified copy of the scenario (another
//! controller, the observers switched, calm air or a wind, the exact model or a heavier plant, no
//! disturbance, scaled cost weights or learning rates), stepped in lockstep with the main run. The
//! difference is a scenario change ([`GhostKind::apply`]): the comparison is built from its
//! scenario like any run, never by hand. Plain data (no egui): the panel that picks it is
//! `app::ghost`.

use serde::{Deserialize, Serialize};

use crate::control::{CONTROLLER_KINDS, ControllerSpec, flies_on_its_own};
use crate::disturbance::DisturbanceSpec;
use crate::scenario::Scenario;
use crate::settings;
use crate::sim::{SimError, Simulation};
use crate::wind::WindConfig;

/// Speed of the steady wind of [`GhostKind::SteadyWind`] when it is first chosen, m/s: a wind a
/// quadrotor of this size notices (the wind issue's "5 m/s matters").
const DEFAULT_WIND_SPEED: f64 = 5.0;
/// Mass factor of [`GhostKind::HeavierPlant`] when it is first chosen (the payload-mismatch
/// scenario's 30 %).
const DEFAULT_MASS_FACTOR: f64 = 1.3;
/// Factor of the critic scalings when first chosen.
const DEFAULT_SCALE: f64 = 10.0;

/// The one difference of the comparison run from the main run's scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum GhostKind {
    /// The observers switched the other way (off when the main run has them on).
    #[default]
    ObserversToggled,
    /// Another controller (a kind of [`CONTROLLER_KINDS`]) with its default settings; the
    /// observer and command-filter settings carry over where both controllers have them, so that
    /// "baseline + observers" meets "ADP + observers" on equal terms.
    Controller(String),
    /// Both critics' Q diagonals scaled by this factor (the paper's controller).
    QScaled(f64),
    /// Both critics' R diagonals scaled by this factor (the paper's controller).
    RScaled(f64),
    /// Every learning rate (alpha_1, alpha_2 of both critics) scaled by this factor.
    RatesScaled(f64),
    /// No wind at all.
    CalmAir,
    /// A steady wind of this speed, m/s, along world +x in place of the scenario's wind.
    SteadyWind(f64),
    /// The plant exactly as the controller believes it (`[mismatch]` removed).
    ExactModel,
    /// The plant's mass this factor of the controller's (the rest of `[mismatch]` kept).
    HeavierPlant(f64),
    /// No compound disturbance (`[disturbance] kind = "none"`).
    NoDisturbance,
}

impl GhostKind {
    /// Short description for the UI and the legend.
    pub fn label(&self) -> String {
        match self {
            GhostKind::ObserversToggled => "observers toggled".into(),
            GhostKind::Controller(kind) => format!("controller: {kind}"),
            GhostKind::QScaled(k) => format!("Q ×{k}"),
            GhostKind::RScaled(k) => format!("R ×{k}"),
            GhostKind::RatesScaled(k) => format!("learning rates ×{k}"),
            GhostKind::CalmAir => "calm air (no wind)".into(),
            GhostKind::SteadyWind(v) => format!("steady wind {v} m/s (+x)"),
            GhostKind::ExactModel => "exact model (no mismatch)".into(),
            GhostKind::HeavierPlant(k) => format!("plant mass ×{k}"),
            GhostKind::NoDisturbance => "no disturbance".into(),
        }
    }

    /// The differences that change something for `main`, in the order the menu lists them; the
    /// factors of the scaled ones are `current`'s where it has one.
    pub fn choices(main: &Scenario, current: &GhostKind) -> Vec<GhostKind> {
        let factor = |default: f64| match current {
            GhostKind::QScaled(k) | GhostKind::RScaled(k) | GhostKind::RatesScaled(k) => *k,
            _ => default,
        };
        let mut main = main.clone();
        let mut out = Vec::new();
        if main.controller.observers_mut().is_some() {
            out.push(GhostKind::ObserversToggled);
        }
        out.extend(
            CONTROLLER_KINDS
                .iter()
                .filter(|k| **k != main.controller.kind_name() && flies_on_its_own(k))
                .map(|k| GhostKind::Controller((*k).to_string())),
        );
        // Scaling the cost weights and the learning rates, for a kind that has them (whether it
        // has is asked of a copy: the scaling functions say).
        let k = factor(DEFAULT_SCALE);
        let mut copy = main.controller.clone();
        if copy.scale_cost(k, k) {
            out.extend([GhostKind::QScaled(k), GhostKind::RScaled(k)]);
        }
        if copy.scale_learning_rates(k) {
            out.push(GhostKind::RatesScaled(k));
        }
        if !main.wind.is_calm() {
            out.push(GhostKind::CalmAir);
        }
        out.push(match current {
            GhostKind::SteadyWind(v) => GhostKind::SteadyWind(*v),
            _ => GhostKind::SteadyWind(DEFAULT_WIND_SPEED),
        });
        if !main.mismatch.is_exact() {
            out.push(GhostKind::ExactModel);
        }
        out.push(match current {
            GhostKind::HeavierPlant(k) => GhostKind::HeavierPlant(*k),
            _ => GhostKind::HeavierPlant(DEFAULT_MASS_FACTOR),
        });
        if main.disturbance.kind_name() != "none" {
            out.push(GhostKind::NoDisturbance);
        }
        out
    }

    /// The comparison scenario for `main`: a copy with this one change.
    pub fn apply(&self, main: &Scenario) -> Scenario {
        let mut s = main.clone();
        match self {
            GhostKind::ObserversToggled => {
                if let Some(o) = s.controller.observers_mut() {
                    o.enabled = !o.enabled;
                }
            }
            GhostKind::Controller(kind) => {
                if let Some(spec) = ControllerSpec::default_of(kind) {
                    s.controller = spec;
                    carry_over_shared_settings(main, &mut s);
                }
            }
            GhostKind::QScaled(k) => {
                s.controller.scale_cost(*k, 1.0);
            }
            GhostKind::RScaled(k) => {
                s.controller.scale_cost(1.0, *k);
            }
            GhostKind::RatesScaled(k) => {
                s.controller.scale_learning_rates(*k);
            }
            GhostKind::CalmAir => s.wind = WindConfig::default(),
            GhostKind::SteadyWind(v) => {
                s.wind = WindConfig {
                    velocity: [*v, 0.0, 0.0],
                    ..WindConfig::default()
                }
            }
            GhostKind::ExactModel => s.mismatch = Default::default(),
            GhostKind::HeavierPlant(k) => s.mismatch.mass = *k,
            GhostKind::NoDisturbance => {
                if let Some(none) = DisturbanceSpec::default_of("none") {
                    s.disturbance = none;
                }
            }
        }
        s.name = format!("{} ({})", main.name, self.label());
        s
    }

    pub fn factor(&self) -> Option<f64> {
        match *self {
            GhostKind::QScaled(k)
            | GhostKind::RScaled(k)
            | GhostKind::RatesScaled(k)
            | GhostKind::SteadyWind(k)
            | GhostKind::HeavierPlant(k) => Some(k),
            _ => None,
        }
    }

    pub fn with_factor(&self, k: f64) -> Self {
        match self {
            GhostKind::QScaled(_) => GhostKind::QScaled(k),
            GhostKind::RScaled(_) => GhostKind::RScaled(k),
            GhostKind::RatesScaled(_) => GhostKind::RatesScaled(k),
            GhostKind::SteadyWind(_) => GhostKind::SteadyWind(k),
            GhostKind::HeavierPlant(_) => GhostKind::HeavierPlant(k),
            other => other.clone(),
        }
    }

    /// The range of [`Self::factor`] in the menu's drag field.
    pub fn factor_range(&self) -> std::ops::RangeInclusive<f64> {
        match self {
            GhostKind::SteadyWind(_) => -30.0..=30.0,
            GhostKind::HeavierPlant(_) => 0.2..=5.0,
            _ => 0.01..=100.0,
        }
    }

    pub fn same_variant(&self, other: &GhostKind) -> bool {
        match (self, other) {
            (GhostKind::Controller(a), GhostKind::Controller(b)) => a == b,
            _ => std::mem::discriminant(self) == std::mem::discriminant(other),
        }
    }
}

/// Sections of a controller's settings that mean the same in every controller that has them.
const SHARED_CONTROLLER_SECTIONS: [&str; 2] = ["observers", "command_filter"];

/// Copies into `ghost`'s (new) controller the settings of [`SHARED_CONTROLLER_SECTIONS`] that
/// `main`'s controller has under the same path.
fn carry_over_shared_settings(main: &Scenario, ghost: &mut Scenario) {
    // Paths relative to `[controller]`.
    let mut from = main.controller.clone();
    for e in settings::entries(&mut ghost.controller.clone()) {
        let shared = SHARED_CONTROLLER_SECTIONS
            .iter()
            .any(|s| e.path.starts_with(&format!("{s}.")));
        if shared && let Ok(v) = settings::get(&mut from, &e.path) {
            let _ = settings::set(&mut ghost.controller, &e.path, v);
        }
    }
}

/// The running comparison.
pub struct GhostRun {
    /// What differs.
    pub kind: GhostKind,
    /// Its scenario.
    pub scenario: Scenario,
    /// Its simulation.
    pub sim: Simulation,
}

impl GhostRun {
    /// A comparison run of `kind` against `main`, from t = 0.
    pub fn new(kind: GhostKind, main: &Scenario) -> Result<Self, SimError> {
        let scenario = kind.apply(main);
        let sim = Simulation::new(&scenario)?;
        Ok(Self {
            kind,
            scenario,
            sim,
        })
    }

    /// Steps until time `t` (or until it fails: a diverging comparison is a result, not an error).
    pub fn catch_up(&mut self, t: f64) {
        if self.sim.failure().is_none() {
            let _ = self.sim.run_until(t);
        }
    }

    /// Follows a live change of the main scenario (keeping its own difference).
    pub fn apply_live(&mut self, main: &Scenario) {
        let scenario = self.kind.apply(main);
        if self.sim.apply_live(&scenario).is_ok() {
            self.scenario = scenario;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Scenario {
        Scenario::builtin("paper-tracking").expect("built-in scenario")
    }

    #[test]
    fn every_controller_kind_is_offered_and_flies_as_the_comparison() {
        let main = paper();
        let choices = GhostKind::choices(&main, &GhostKind::default());
        for kind in CONTROLLER_KINDS
            .iter()
            .filter(|k| **k != "adp" && flies_on_its_own(k))
        {
            let ghost = GhostKind::Controller((*kind).to_string());
            assert!(choices.contains(&ghost), "{kind} is not offered");
            let s = ghost.apply(&main);
            assert_eq!(s.controller.kind_name(), *kind);
            // Everything but the controller is the main run's.
            assert_eq!(
                (&s.reference, &s.wind, s.seed),
                (&main.reference, &main.wind, main.seed)
            );
            let mut run = GhostRun::new(ghost, &main).expect("the comparison starts");
            run.catch_up(0.5);
            assert!(
                run.sim.failure().is_none(),
                "{kind}: {:?}",
                run.sim.failure()
            );
        }
    }

    #[test]
    fn observer_settings_carry_over_to_a_controller_that_has_observers() {
        let mut main = paper();
        let observers = main.controller.observers_mut().expect("adp has observers");
        observers.position_gain = 42.0;
        let expected = observers.clone();
        for kind in CONTROLLER_KINDS {
            let mut s = GhostKind::Controller((*kind).to_string()).apply(&main);
            if let Some(o) = s.controller.observers_mut() {
                assert_eq!(*o, expected, "{kind}");
            }
        }
    }

    #[test]
    fn environment_changes_change_only_the_environment() {
        let mut main = paper();
        main.wind.velocity = [1.0, 2.0, 0.0];
        main.mismatch.mass = 1.3;
        let calm = GhostKind::CalmAir.apply(&main);
        assert!(calm.wind.is_calm());
        assert_eq!(calm.controller, main.controller);
        let windy = GhostKind::SteadyWind(4.0).apply(&main);
        assert_eq!(windy.wind.velocity_at(3.0).as_slice(), &[4.0, 0.0, 0.0]);
        assert!(GhostKind::ExactModel.apply(&main).mismatch.is_exact());
        assert_eq!(GhostKind::HeavierPlant(1.5).apply(&main).mismatch.mass, 1.5);
        let still = GhostKind::NoDisturbance.apply(&main);
        assert_eq!(still.disturbance.kind_name(), "none");
        assert_eq!(still.controller, main.controller);
        // Only what changes something is offered.
        let calm_main = paper();
        let offered = GhostKind::choices(&calm_main, &GhostKind::default());
        assert!(!offered.contains(&GhostKind::CalmAir));
        assert!(!offered.contains(&GhostKind::ExactModel));
        let offered = GhostKind::choices(&main, &GhostKind::default());
        assert!(offered.contains(&GhostKind::CalmAir));
        assert!(offered.contains(&GhostKind::ExactModel));
    }
}
