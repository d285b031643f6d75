//! The comparison menu: the "Compare" checkbox and the kind of difference
//! ([`GhostKind`](super::state::comparison::GhostKind)), drawn in 3D translucent and dashed in the
//! plots.

use eframe::egui;

use super::state::AppState;
use super::state::comparison::GhostKind;

/// The "Compare" checkbox with the kind of difference (and its factor, where it has one).
pub fn ghost_toggle_ui(ui: &mut egui::Ui, state: &mut AppState) {
    let mut on = state.ghost.is_some();
    let r = ui
        .checkbox(&mut on, "Compare")
        .on_hover_text("G: a second run with one difference, drawn translucent and dashed");
    if r.changed() {
        state.toggle_ghost();
    }
    let current = state.view.settings.ghost_kind.clone();
    let mut chosen = current.clone();
    egui::ComboBox::from_id_salt("ghost kind")
        .selected_text(current.label())
        .show_ui(ui, |ui| {
            for kind in GhostKind::choices(&state.scenario, &current) {
                if ui
                    .selectable_label(kind.same_variant(&current), kind.label())
                    .clicked()
                {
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
                .range(current.factor_range())
                .speed(0.05),
        )
        .labelled_by(label.id);
        if k2 != k {
            chosen = current.with_factor(k2);
        }
    }
    if chosen != current {
        state.view.settings.ghost_kind = chosen.clone();
        if state.ghost.is_some() {
            state.set_ghost(Some(chosen));
        }
    }
}
