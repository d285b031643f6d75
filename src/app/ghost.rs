//! The comparison ("ghost") run: a second simulation of the same scenario with one difference,
//! stepped in lockstep with the main run, drawn translucent in 3D and dashed in the plots.

use eframe::egui;
use serde::{Deserialize, Serialize};

use super::QuadsimApp;
use crate::control::ControllerSpec;
use crate::control::pd::PdConfig;
use crate::scenario::Scenario;
use crate::sim::{SimError, Simulation};

/// The one difference of the comparison run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum GhostKind {
    /// The observers switched the other way (off when the main run has them on).
    #[default]
    ObserversToggled,
    /// Both critics' Q diagonals scaled by this factor.
    QScaled(f64),
    /// Both critics' R diagonals scaled by this factor.
    RScaled(f64),
    /// Every learning rate (alpha_1, alpha_2 of both critics) scaled by this factor.
    RatesScaled(f64),
    /// The classical PD baseline ([`crate::control::pd::PdController`], `kind = "pd"`) instead
    /// of the paper's controller: no observers, no critics.
    PdBaseline,
}

impl GhostKind {
    /// Short description for the UI and the legend.
    pub fn label(&self) -> String {
        match self {
            GhostKind::ObserversToggled => "observers toggled".into(),
            GhostKind::QScaled(k) => format!("Q ×{k}"),
            GhostKind::RScaled(k) => format!("R ×{k}"),
            GhostKind::RatesScaled(k) => format!("learning rates ×{k}"),
            GhostKind::PdBaseline => "PD baseline controller".into(),
        }
    }

    /// The comparison scenario for `main`.
    pub fn apply(&self, main: &Scenario) -> Scenario {
        let mut s = main.clone();
        let pd = PdConfig {
            command_filter: match &s.controller {
                ControllerSpec::Adp(c) => c.command_filter.clone(),
                ControllerSpec::Pd(c) => c.command_filter.clone(),
                _ => Default::default(),
            },
            ..PdConfig::default()
        };
        let critics = |s: &mut Scenario, f: &dyn Fn(&mut crate::control::adp::CriticConfig)| {
            if let Some(c) = s.controller.adp_mut() {
                f(&mut c.position_critic);
                f(&mut c.attitude_critic);
            }
        };
        match *self {
            GhostKind::ObserversToggled => {
                if let Some(o) = s.controller.observers_mut() {
                    o.enabled = !o.enabled;
                }
            }
            GhostKind::QScaled(k) => critics(&mut s, &|c| c.q.iter_mut().for_each(|q| *q *= k)),
            GhostKind::RScaled(k) => critics(&mut s, &|c| c.r.iter_mut().for_each(|r| *r *= k)),
            GhostKind::RatesScaled(k) => critics(&mut s, &|c| {
                c.alpha_1 *= k;
                c.alpha_2 *= k;
            }),
            GhostKind::PdBaseline => s.controller = ControllerSpec::Pd(pd),
        }
        s.name = format!("{} ({})", main.name, self.label());
        s
    }

    fn factor(&self) -> Option<f64> {
        match *self {
            GhostKind::ObserversToggled | GhostKind::PdBaseline => None,
            GhostKind::QScaled(k) | GhostKind::RScaled(k) | GhostKind::RatesScaled(k) => Some(k),
        }
    }

    fn with_factor(&self, k: f64) -> Self {
        match self {
            GhostKind::ObserversToggled => GhostKind::ObserversToggled,
            GhostKind::PdBaseline => GhostKind::PdBaseline,
            GhostKind::QScaled(_) => GhostKind::QScaled(k),
            GhostKind::RScaled(_) => GhostKind::RScaled(k),
            GhostKind::RatesScaled(_) => GhostKind::RatesScaled(k),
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

impl QuadsimApp {
    /// The "Compare" checkbox with the kind of difference.
    pub fn ghost_toggle_ui(&mut self, ui: &mut egui::Ui) {
        let mut on = self.ghost.is_some();
        let r = ui
            .checkbox(&mut on, "Compare")
            .on_hover_text("G: a second run with one difference, drawn translucent and dashed");
        if r.changed() {
            let kind = on.then_some(self.ui_state.ghost_kind);
            self.set_ghost(kind);
        }
        let current = self.ui_state.ghost_kind;
        let mut chosen = current;
        egui::ComboBox::from_id_salt("ghost kind")
            .selected_text(current.label())
            .show_ui(ui, |ui| {
                let k = current.factor().unwrap_or(10.0);
                for kind in [
                    GhostKind::ObserversToggled,
                    GhostKind::QScaled(k),
                    GhostKind::RScaled(k),
                    GhostKind::RatesScaled(k),
                    GhostKind::PdBaseline,
                ] {
                    let same = std::mem::discriminant(&kind) == std::mem::discriminant(&current);
                    if ui.selectable_label(same, kind.label()).clicked() {
                        chosen = kind;
                    }
                }
            })
            .response
            .on_hover_text("what the comparison run changes");
        if let Some(k) = current.factor() {
            let mut k2 = k;
            let label = ui.label("×");
            ui.add(
                egui::DragValue::new(&mut k2)
                    .range(0.01..=100.0)
                    .speed(0.05),
            )
            .labelled_by(label.id);
            if k2 != k {
                chosen = current.with_factor(k2);
            }
        }
        if chosen != current {
            self.ui_state.ghost_kind = chosen;
            if self.ghost.is_some() {
                self.set_ghost(Some(chosen));
            }
        }
    }
}
