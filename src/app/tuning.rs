//! The tuning panel: every described scenario setting ([`crate::settings`]), grouped as the
//! scenario file is. It is a [`Visitor`] that draws one widget per setting, so a setting described
//! anywhere appears here without code of its own. Entries edit the draft scenario; out-of-range
//! values are shown with their reason beside the field and refused (the simulation keeps its last
//! good value). Valid changes apply live; the settings described as reset-only are marked
//! "(reset)" and listed with a button.

use std::collections::BTreeMap;

use eframe::egui::{self, RichText};

use super::state::Draft;
use super::theme::{attention_color, error_color};
use crate::scenario::Scenario;
use crate::settings::{Apply, Describe, DescribedList, Setting, Visitor, item_key, join};

/// Width of the label column, points.
const LABEL_WIDTH: f32 = 120.0;
/// Top-level sections open when the panel first shows; their subsections are open too, except
/// these (long lists a user rarely needs).
const OPEN_SECTIONS: &[&str] = &["reference", "disturbance", "controller"];
const CLOSED_SUBSECTIONS: &[&str] = &["probing", "command_filter"];

/// Draws the described settings of the draft scenario.
struct TuningVisitor<'a> {
    ui: &'a mut egui::Ui,
    path: Vec<String>,
    errors: &'a BTreeMap<String, String>,
    /// Whether the enclosing section is open by default.
    open: bool,
    /// Every section forced open (the panel's "expand all").
    expand: bool,
    /// The screen rectangles of what is on screen, by field path: each section's header (its
    /// path), each choice's box (its path) and, while that box is open, each option
    /// (`path=option`). The browser tests click at them.
    rects: &'a mut BTreeMap<String, egui::Rect>,
}

/// Records `rect` under `key` if any of it is on screen in `ui`.
fn record(rects: &mut BTreeMap<String, egui::Rect>, ui: &egui::Ui, key: String, rect: egui::Rect) {
    if ui.clip_rect().intersects(rect) {
        rects.insert(key, rect);
    }
}

/// A DragValue speed that suits the size of the value.
fn speed_for(v: f64) -> f64 {
    if v == 0.0 {
        0.01
    } else {
        (v.abs() * 0.01).max(1e-6)
    }
}

fn drag(ui: &mut egui::Ui, v: &mut f64, label: egui::Id) -> egui::Response {
    let speed = speed_for(*v);
    ui.add(egui::DragValue::new(v).speed(speed).max_decimals(6))
        .labelled_by(label)
}

impl TuningVisitor<'_> {
    fn messages(&self, path: &str) -> Vec<String> {
        let bracket = format!("{path}[");
        let colon = format!("{path}:");
        self.errors
            .iter()
            .filter(|(k, _)| *k == path || k.starts_with(&bracket) || k.starts_with(&colon))
            .map(|(_, v)| v.clone())
            .collect()
    }

    /// One row: the label (coloured when invalid; the path and help on hover), the widgets, and the
    /// field's messages below them.
    fn row(&mut self, s: &Setting, add: impl FnOnce(&mut egui::Ui, egui::Id) -> egui::Response) {
        let path = join(&self.path, s.key);
        let msgs = self.messages(&path);
        let mut text = s.label.to_string();
        if !s.unit.is_empty() {
            text.push_str(&format!(" [{}]", s.unit));
        }
        if s.apply == Apply::Reset {
            text.push_str(" (reset)");
        }
        self.ui.horizontal(|ui| {
            let rich = if msgs.is_empty() {
                RichText::new(text)
            } else {
                RichText::new(text).color(error_color(ui.visuals()))
            };
            let label = ui
                .allocate_ui_with_layout(
                    egui::vec2(LABEL_WIDTH, ui.spacing().interact_size.y),
                    egui::Layout::left_to_right(egui::Align::Center),
                    |ui| {
                        ui.set_min_width(LABEL_WIDTH);
                        ui.add(egui::Label::new(rich).truncate())
                            .on_hover_text(format!("{path}: {}", s.help))
                    },
                )
                .inner;
            add(ui, label.id);
        });
        if !msgs.is_empty() {
            self.ui.add(
                egui::Label::new(
                    RichText::new(msgs.join("; "))
                        .color(error_color(self.ui.visuals()))
                        .small(),
                )
                .wrap(),
            );
        }
    }
}

impl Visitor for TuningVisitor<'_> {
    fn section(&mut self, key: &str, label: &str, body: &mut dyn FnMut(&mut dyn Visitor)) {
        let path = join(&self.path, key);
        let open = if self.path.is_empty() {
            OPEN_SECTIONS.contains(&key)
        } else {
            self.open && !CLOSED_SUBSECTIONS.contains(&key)
        };
        let expand = self.expand;
        let errors = self.errors;
        let mut sub_path = self.path.clone();
        sub_path.push(key.to_string());
        let rects = &mut *self.rects;
        let header = egui::CollapsingHeader::new(RichText::new(label).strong())
            .id_salt(&path)
            .default_open(open)
            .open(expand.then_some(true))
            .show(self.ui, |ui| {
                let mut sub = TuningVisitor {
                    ui,
                    path: sub_path,
                    errors,
                    open,
                    expand,
                    rects,
                };
                body(&mut sub);
            })
            .header_response;
        record(self.rects, self.ui, path, header.rect);
    }
    fn number(&mut self, s: &Setting, v: &mut f64) {
        self.row(s, |ui, l| drag(ui, v, l));
    }
    fn numbers(&mut self, s: &Setting, v: &mut [f64]) {
        self.row(s, |ui, l| {
            let mut r = ui.label("");
            for x in v.iter_mut() {
                r = r.union(drag(ui, x, l));
            }
            r
        });
    }
    fn optional_number(&mut self, s: &Setting, v: &mut Option<f64>, when_on: f64) {
        self.row(s, |ui, l| {
            let mut on = v.is_some();
            let mut r = ui.checkbox(&mut on, "").labelled_by(l);
            if r.changed() {
                *v = on.then_some(when_on);
            }
            match v {
                Some(x) => r = r.union(drag(ui, x, l)),
                None => {
                    ui.weak("off");
                }
            }
            r
        });
    }
    fn optional_numbers(&mut self, s: &Setting, v: &mut Option<Vec<f64>>, len: usize) {
        self.row(s, |ui, l| {
            let mut on = v.is_some();
            let mut r = ui.checkbox(&mut on, "").labelled_by(l);
            if r.changed() {
                *v = on.then(|| vec![1.0; len]);
            }
            match v {
                Some(x) => {
                    for e in x.iter_mut() {
                        r = r.union(drag(ui, e, l));
                    }
                }
                None => {
                    ui.weak("off");
                }
            }
            r
        });
    }
    fn integer(&mut self, s: &Setting, v: &mut u64) {
        self.row(s, |ui, l| ui.add(egui::DragValue::new(v)).labelled_by(l));
    }
    fn optional_integer(&mut self, s: &Setting, v: &mut Option<u64>) {
        self.row(s, |ui, l| {
            let mut on = v.is_some();
            let mut r = ui.checkbox(&mut on, "").labelled_by(l);
            if r.changed() {
                *v = on.then_some(0);
            }
            match v {
                Some(x) => r = r.union(ui.add(egui::DragValue::new(x)).labelled_by(l)),
                None => {
                    ui.weak("off");
                }
            }
            r
        });
    }
    fn flag(&mut self, s: &Setting, v: &mut bool) {
        self.row(s, |ui, l| ui.checkbox(v, "").labelled_by(l));
    }
    fn text(&mut self, s: &Setting, v: &mut String) {
        self.row(s, |ui, l| {
            ui.add(egui::TextEdit::singleline(v).desired_width(120.0))
                .labelled_by(l)
        });
    }
    fn optional_text(&mut self, s: &Setting, v: &mut Option<String>) {
        self.row(s, |ui, l| {
            let mut text = v.clone().unwrap_or_default();
            let r = ui
                .add(
                    egui::TextEdit::singleline(&mut text)
                        .hint_text("none")
                        .desired_width(120.0),
                )
                .labelled_by(l);
            if r.changed() {
                *v = (!text.trim().is_empty()).then_some(text);
            }
            r
        });
    }
    fn choice(
        &mut self,
        s: &Setting,
        current: &'static str,
        options: &[&'static str],
    ) -> Option<&'static str> {
        let mut kind = current;
        let id = join(&self.path, s.key);
        let mut rects = std::mem::take(self.rects);
        self.row(s, |ui, l| {
            let r = egui::ComboBox::from_id_salt(&id)
                .selected_text(current)
                .show_ui(ui, |ui| {
                    for k in options {
                        let r = ui.selectable_value(&mut kind, *k, *k);
                        record(&mut rects, ui, format!("{id}={k}"), r.rect);
                    }
                })
                .response
                .labelled_by(l);
            record(&mut rects, ui, id.clone(), r.rect);
            r
        });
        *self.rects = rects;
        (kind != current).then_some(kind)
    }
    fn list(&mut self, s: &Setting, v: &mut dyn DescribedList) {
        // A row with the count and an add button, then one section per item with buttons that
        // remove it or move it up or down the list.
        let mut add = false;
        self.row(s, |ui, _| {
            ui.weak(format!("{}", v.len()));
            let r = ui.small_button(format!("+ {}", s.label));
            add = r.clicked();
            r
        });
        let mut remove = None;
        let mut swap = None;
        let n = v.len();
        for k in 0..n {
            let label = format!("{} {k}", s.label);
            self.section(&item_key(s.key, k), &label, &mut |vis| {
                v.item(k).describe(vis)
            });
            self.ui.horizontal(|ui| {
                if ui.small_button(format!("remove {} {k}", s.label)).clicked() {
                    remove = Some(k);
                }
                if ui
                    .add_enabled(k > 0, egui::Button::new("up").small())
                    .on_hover_text(format!("move {} {k} up the list", s.label))
                    .clicked()
                {
                    swap = Some((k - 1, k));
                }
                if ui
                    .add_enabled(k + 1 < n, egui::Button::new("down").small())
                    .on_hover_text(format!("move {} {k} down the list", s.label))
                    .clicked()
                {
                    swap = Some((k, k + 1));
                }
            });
        }
        if let Some(k) = remove {
            v.remove(k);
        } else if let Some((i, j)) = swap {
            v.swap(i, j);
        }
        if add {
            v.push_default();
        }
    }
}

/// The whole tuning panel (in a scroll area): the draft's settings, its refused values (with a
/// button back to the `running` scenario's) and the fields waiting for a reset. Returns whether
/// the user asked for that reset. `rects` gets this frame's rectangles of the sections and
/// choices on screen (see `TuningVisitor::rects`).
pub fn tuning_ui(
    ui: &mut egui::Ui,
    draft: &mut Draft,
    running: &Scenario,
    rects: &mut BTreeMap<String, egui::Rect>,
) -> bool {
    rects.clear();
    let mut reset = false;
    ui.horizontal(|ui| {
        ui.heading("Tuning");
        ui.weak(&draft.scenario.name);
    });
    if !draft.errors.is_empty() {
        ui.label(
            RichText::new(format!(
                "{} value(s) refused: the simulation keeps the last good values",
                draft.errors.len()
            ))
            .color(error_color(ui.visuals())),
        );
        if let Some(msg) = draft.errors.get("scenario") {
            ui.label(RichText::new(msg).color(error_color(ui.visuals())).small());
        }
        if ui.button("Revert to the running values").clicked() {
            draft.scenario = running.clone();
        }
    }
    if !draft.pending_reset.is_empty() {
        ui.horizontal_wrapped(|ui| {
            ui.label(
                RichText::new(format!(
                    "Takes effect after a reset: {}",
                    draft.pending_reset.join(", ")
                ))
                .color(attention_color(ui.visuals())),
            );
            reset = ui.button("Reset now").clicked();
        });
    }
    ui.horizontal_wrapped(|ui| {
        ui.weak("Changes apply live; (reset) marks fields that only apply after a reset.");
        ui.checkbox(&mut draft.expand_all, "expand all")
            .on_hover_text("open every section");
    });
    ui.separator();
    egui::ScrollArea::vertical()
        .auto_shrink([false, false])
        .show(ui, |ui| {
            let mut v = TuningVisitor {
                ui,
                path: Vec::new(),
                errors: &draft.errors,
                open: true,
                expand: draft.expand_all,
                rects,
            };
            draft.scenario.describe(&mut v);
        });
    reset
}
