//! The "Sweep results" window: a sweep's results folder, opened from the Files menu (a path
//! natively, an upload in the browser), as the summary per group, the sweep figures' plots and a
//! sortable table of the samples. "Fly this sample" loads a sample's full scenario (regenerated
//! from the folder's sweep file and base scenario, as `quadsim sweep FILE --sample K --print`
//! prints it) into the app, as opening a scenario file does.
//!
//! Self-contained: the app holds a [`SweepView`] and calls [`SweepView::ui`] once a frame with
//! what the Files menu opened; the reading is platform free ([`crate::sweep::folder`]).

use eframe::egui;

use super::state::AppState;
use crate::sweep::figures;
use crate::sweep::folder::OpenedSweep;
use crate::sweep::results::{Cell, METRIC_COLUMNS, SUMMARY_METRICS, SampleRow};

/// The plot the window shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SweepPlot {
    /// Box plots of the steady RMS error per group.
    #[default]
    SteadyErrorPerGroup,
    /// The failure rate per group against a swept parameter.
    FailureRate,
    /// The steady RMS error of every sample against a swept parameter.
    SteadyErrorScatter,
}

/// What the table is sorted by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SortKey {
    /// The sample index.
    #[default]
    Index,
    /// The group.
    Group,
    /// A parameter column.
    Parameter(usize),
    /// A metric column of [`METRIC_COLUMNS`].
    Metric(usize),
    /// Failed first (or last), then the diagnostic.
    Failure,
}

/// The window's state.
#[derive(Default)]
pub struct SweepView {
    /// Whether the window is shown.
    pub open: bool,
    /// The results shown.
    pub opened: Option<OpenedSweep>,
    /// Why the last file could not be opened, or the last sample not flown.
    pub error: Option<String>,
    /// The selected sample's index.
    pub selected: Option<u64>,
    /// The plot shown.
    pub plot: SweepPlot,
    /// The swept parameter (a column) the plots are against.
    pub parameter: Option<usize>,
    /// The summary's metric (of [`SUMMARY_METRICS`]).
    pub summary_metric: usize,
    /// The table's order and whether it is descending.
    pub sort: (SortKey, bool),
    /// Row positions in the table's order, and the sort they are for.
    order: Option<((SortKey, bool), Vec<usize>)>,
    /// Where "Fly this sample" was drawn this frame (the browser tests click it).
    pub fly_button: Option<egui::Rect>,
}

/// A metric's value as shown: metres in mm, the rest as is.
fn metric_text(k: usize, x: Option<f64>) -> String {
    let Some(x) = x else {
        return "-".into();
    };
    match METRIC_COLUMNS[k].1 {
        "m" => format!("{:.2}", 1e3 * x),
        "s" => format!("{x:.2}"),
        _ => format!("{x:.4}"),
    }
}

/// A metric column's header: its name and unit (mm for metres).
fn metric_header(k: usize) -> String {
    let (name, unit, _) = METRIC_COLUMNS[k];
    match unit {
        "m" => format!("{name} (mm)"),
        "" => name.to_string(),
        u => format!("{name} ({u})"),
    }
}

fn cell_text(c: &Cell) -> String {
    match c {
        Cell::Float(x) => format!("{x:.4}"),
        Cell::Integer(i) => i.to_string(),
        Cell::Text(t) => t.clone(),
        Cell::Bool(b) => b.to_string(),
        Cell::Null => "-".into(),
    }
}

/// Orders cells: numbers by value, then text, then switches, empty last.
fn cmp_cells(a: &Cell, b: &Cell) -> std::cmp::Ordering {
    let rank = |c: &Cell| match c {
        Cell::Float(_) | Cell::Integer(_) => 0,
        Cell::Text(_) => 1,
        Cell::Bool(_) => 2,
        Cell::Null => 3,
    };
    let num = |c: &Cell| match c {
        Cell::Float(x) => *x,
        Cell::Integer(i) => *i as f64,
        _ => 0.0,
    };
    rank(a).cmp(&rank(b)).then_with(|| match (a, b) {
        (Cell::Text(x), Cell::Text(y)) => x.cmp(y),
        (Cell::Bool(x), Cell::Bool(y)) => x.cmp(y),
        _ => num(a).total_cmp(&num(b)),
    })
}

/// The rows' positions sorted by `key` (ties by index; empty metrics last either way).
pub fn sorted_order(rows: &[SampleRow], (key, descending): (SortKey, bool)) -> Vec<usize> {
    let mut order: Vec<usize> = (0..rows.len()).collect();
    let direction = |o: std::cmp::Ordering| if descending { o.reverse() } else { o };
    order.sort_by(|&i, &j| {
        let (a, b) = (&rows[i], &rows[j]);
        let by = match key {
            SortKey::Index => direction(a.index.cmp(&b.index)),
            SortKey::Group => direction(a.group.cmp(&b.group)),
            SortKey::Parameter(k) => match (&a.values[k], &b.values[k]) {
                (Cell::Null, Cell::Null) => std::cmp::Ordering::Equal,
                (Cell::Null, _) => std::cmp::Ordering::Greater,
                (_, Cell::Null) => std::cmp::Ordering::Less,
                (x, y) => direction(cmp_cells(x, y)),
            },
            SortKey::Metric(k) => match (a.metrics[k], b.metrics[k]) {
                (None, None) => std::cmp::Ordering::Equal,
                (None, _) => std::cmp::Ordering::Greater,
                (_, None) => std::cmp::Ordering::Less,
                (Some(x), Some(y)) => direction(x.total_cmp(&y)),
            },
            SortKey::Failure => direction(
                a.failure
                    .is_some()
                    .cmp(&b.failure.is_some())
                    .then_with(|| a.failure.cmp(&b.failure)),
            ),
        };
        by.then(a.index.cmp(&b.index))
    });
    order
}

const CELL_W: f32 = 92.0;
const FAILURE_W: f32 = 320.0;

impl SweepView {
    /// Shows `opened` (what the Files menu just read: the results, or why they could not be read).
    pub fn show(&mut self, opened: Result<OpenedSweep, String>) {
        self.open = true;
        match opened {
            Ok(o) => {
                self.parameter = figures::numeric_columns(&o.results)
                    .first()
                    .map(|(k, _)| *k);
                self.opened = Some(o);
                self.error = None;
                self.selected = None;
                self.order = None;
            }
            Err(e) => self.error = Some(e),
        }
    }

    /// What the browser tests read of the window (`None` while it is closed).
    pub fn published(&self) -> Option<crate::web_state::PublishedSweep> {
        if !self.open {
            return None;
        }
        let mut p = crate::web_state::PublishedSweep {
            selected: self.selected,
            error: self.error.clone(),
            ..Default::default()
        };
        if let Some(o) = &self.opened {
            p.name = o.results.meta.name.clone();
            p.rows = o.results.rows.len();
            p.total = o.results.meta.total;
            p.failed = o.results.meta.failed;
        }
        Some(p)
    }

    /// Loads sample `index`'s full scenario into the app and resets it.
    pub fn fly(&mut self, state: &mut AppState, index: u64) {
        let Some(o) = &self.opened else {
            return;
        };
        match o.scenario_of(index) {
            Ok(s) => {
                state.load_scenario(s);
                if state.notice.as_ref().is_some_and(|n| n.error) {
                    self.error = state.notice.as_ref().map(|n| n.text.clone());
                } else {
                    self.error = None;
                    state.set_info(format!(
                        "flying sample {index} of sweep {}",
                        o.results.meta.name
                    ));
                }
            }
            Err(e) => {
                state.set_error(e.clone());
                self.error = Some(e);
            }
        }
    }

    /// The window (once a frame): takes what the Files menu opened, if anything.
    pub fn ui(
        &mut self,
        ctx: &egui::Context,
        state: &mut AppState,
        incoming: Option<Result<OpenedSweep, String>>,
    ) {
        if let Some(o) = incoming {
            self.show(o);
        }
        self.fly_button = None;
        if !self.open {
            return;
        }
        let mut open = true;
        egui::Window::new("Sweep results")
            .open(&mut open)
            .default_size([820.0, 640.0])
            .vscroll(false)
            .show(ctx, |ui| self.contents_ui(ui, state));
        self.open = open;
    }

    fn contents_ui(&mut self, ui: &mut egui::Ui, state: &mut AppState) {
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        let Some(o) = &self.opened else {
            ui.label("Open a sweep's results folder from the Files menu.");
            return;
        };
        let meta = &o.results.meta;
        ui.horizontal_wrapped(|ui| {
            ui.strong(&meta.name);
            ui.label(format!(
                "{} of {} samples{}, {} failed",
                o.results.rows.len(),
                meta.total,
                if meta.complete { "" } else { " (incomplete)" },
                meta.failed
            ));
            ui.weak(&o.origin);
        });
        if let Some(w) = &o.warning {
            ui.colored_label(ui.visuals().warn_fg_color, w);
        }
        if let Err(e) = &o.spec {
            ui.colored_label(ui.visuals().warn_fg_color, e);
        }
        self.benchmark_ui(ui);
        ui.separator();
        self.summary_ui(ui);
        ui.separator();
        self.plot_ui(ui);
        ui.separator();
        self.fly_ui(ui, state);
        self.table_ui(ui);
    }

    /// A benchmark family's folder: the benchmark's report and a button per family (the shown one
    /// selected) that opens it in the window.
    fn benchmark_ui(&mut self, ui: &mut egui::Ui) {
        let Some(report) = self.opened.as_ref().and_then(|o| o.benchmark.clone()) else {
            return;
        };
        let current = self
            .opened
            .as_ref()
            .map(|o| o.origin.clone())
            .unwrap_or_default();
        let mut open_family = None;
        egui::CollapsingHeader::new("Benchmark report")
            .default_open(true)
            .show(ui, |ui| {
                ui.horizontal_wrapped(|ui| {
                    ui.label("family");
                    for f in &report.families {
                        let dir = report.dir.join(f);
                        let shown = dir.display().to_string() == current;
                        if ui.selectable_label(shown, f).clicked() && !shown {
                            open_family = Some(dir);
                        }
                    }
                });
                egui::ScrollArea::both()
                    .id_salt("benchmark report")
                    .max_height(220.0)
                    .show(ui, |ui| {
                        ui.add(
                            egui::Label::new(egui::RichText::new(&report.text).monospace())
                                .wrap_mode(egui::TextWrapMode::Extend),
                        );
                    });
            });
        if let Some(dir) = open_family {
            self.show(crate::sweep::folder::OpenedSweep::open_dir(&dir).map_err(|e| e.to_string()));
        }
    }

    /// Per group: samples, failures and the chosen metric's median, p5, p95 and worst.
    fn summary_ui(&mut self, ui: &mut egui::Ui) {
        let Some(o) = &self.opened else {
            return;
        };
        let name = SUMMARY_METRICS[self.summary_metric.min(SUMMARY_METRICS.len() - 1)];
        let k = METRIC_COLUMNS
            .iter()
            .position(|(n, ..)| *n == name)
            .unwrap_or(0);
        ui.horizontal(|ui| {
            ui.label("summary of");
            egui::ComboBox::from_id_salt("sweep summary metric")
                .selected_text(metric_header(k))
                .show_ui(ui, |ui| {
                    for (i, m) in SUMMARY_METRICS.iter().enumerate() {
                        let j = METRIC_COLUMNS.iter().position(|(n, ..)| n == m);
                        let label = j.map_or(m.to_string(), metric_header);
                        ui.selectable_value(&mut self.summary_metric, i, label);
                    }
                });
            ui.weak("over the successful samples");
        });
        egui::Grid::new("sweep summary")
            .striped(true)
            .num_columns(8)
            .show(ui, |ui| {
                let group_by = o.summary.group_by.as_deref().unwrap_or("group");
                for h in [
                    group_by,
                    "samples",
                    "failed",
                    "failure rate",
                    "median",
                    "p5",
                    "p95",
                    "worst",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for g in &o.summary.groups {
                    ui.label(&g.group);
                    ui.label(g.samples.to_string());
                    ui.label(g.failed.to_string());
                    ui.label(format!("{:.1} %", 100.0 * g.failure_rate));
                    let m = g.metrics.iter().find(|(n, _)| n == name).map(|(_, m)| m);
                    for x in [
                        m.and_then(|m| m.median),
                        m.and_then(|m| m.p5),
                        m.and_then(|m| m.p95),
                        m.and_then(|m| m.worst),
                    ] {
                        ui.label(metric_text(k, x));
                    }
                    ui.end_row();
                }
            });
    }

    /// The sweep figures' plots: per group box plots, or against a chosen swept parameter.
    fn plot_ui(&mut self, ui: &mut egui::Ui) {
        let Some(o) = &self.opened else {
            return;
        };
        let numeric = figures::numeric_columns(&o.results);
        ui.horizontal(|ui| {
            ui.selectable_value(
                &mut self.plot,
                SweepPlot::SteadyErrorPerGroup,
                "Steady error per group",
            );
            ui.add_enabled_ui(!numeric.is_empty(), |ui| {
                ui.selectable_value(&mut self.plot, SweepPlot::FailureRate, "Failure rate")
                    .on_disabled_hover_text("the sweep has no swept number");
                ui.selectable_value(
                    &mut self.plot,
                    SweepPlot::SteadyErrorScatter,
                    "Steady error vs parameter",
                );
            });
            if self.plot != SweepPlot::SteadyErrorPerGroup {
                let name = numeric
                    .iter()
                    .find(|(k, _)| Some(*k) == self.parameter)
                    .map_or("", |(_, n)| n.as_str());
                let l = ui.label("against");
                let _ = egui::ComboBox::from_id_salt("sweep plot parameter")
                    .selected_text(name)
                    .show_ui(ui, |ui| {
                        for (k, n) in &numeric {
                            ui.selectable_value(&mut self.parameter, Some(*k), n);
                        }
                    })
                    .response
                    .labelled_by(l.id);
            }
        });
        let size = egui::vec2(ui.available_width(), 220.0);
        let parameter = numeric.iter().find(|(k, _)| Some(*k) == self.parameter);
        ui.allocate_ui(size, |ui| {
            ui.set_min_size(size);
            match (self.plot, parameter) {
                (SweepPlot::FailureRate, Some((k, n))) => {
                    figures::failure_rate_ui(ui, &o.results, *k, n)
                }
                (SweepPlot::SteadyErrorScatter, Some((k, n))) => {
                    figures::scatter_ui(ui, &o.results, *k, n)
                }
                _ => figures::box_plot_ui(ui, &o.results),
            }
        });
    }

    /// The sample to fly (the table's selection, or typed) and the button.
    fn fly_ui(&mut self, ui: &mut egui::Ui, state: &mut AppState) {
        let Some(o) = &self.opened else {
            return;
        };
        let total = o.results.meta.total;
        let can_fly = o.spec.is_ok() && total > 0;
        let mut fly = None;
        ui.horizontal(|ui| {
            let mut index = self.selected.unwrap_or(0);
            let l = ui.label("sample index");
            let r = ui
                .add(egui::DragValue::new(&mut index).range(0..=total.saturating_sub(1)))
                .labelled_by(l.id);
            if r.changed() || self.selected.is_none() {
                self.selected = Some(index);
            }
            let button = ui
                .add_enabled(can_fly, egui::Button::new("Fly this sample"))
                .on_hover_text("load this sample's full scenario into the app and reset")
                .on_disabled_hover_text("the folder has no sweep file to regenerate it from");
            self.fly_button = Some(button.rect);
            if button.clicked() {
                fly = Some(index);
            }
            if let Some(row) = o
                .results
                .rows
                .iter()
                .find(|r| Some(r.index) == self.selected)
            {
                let text = match &row.failure {
                    Some(why) => format!("group {}: failed: {why}", row.group),
                    None => format!(
                        "group {}: steady RMS {} mm",
                        row.group,
                        metric_text(3, row.metric("steady_rms"))
                    ),
                };
                ui.weak(text);
            }
        });
        if let Some(index) = fly {
            self.fly(state, index);
        }
    }

    /// The samples: index, group, drawn values, metrics, failed and why; a header click sorts.
    fn table_ui(&mut self, ui: &mut egui::Ui) {
        let Some(o) = &self.opened else {
            return;
        };
        let rows = &o.results.rows;
        if self.order.as_ref().is_none_or(|(k, _)| *k != self.sort) {
            self.order = Some((self.sort, sorted_order(rows, self.sort)));
        }
        let order = &self.order.as_ref().expect("sorted").1;
        let columns = &o.results.meta.columns;
        let mut headers: Vec<(SortKey, String, f32)> = vec![
            (SortKey::Index, "index".into(), 60.0),
            (
                SortKey::Group,
                o.results.meta.group_by.clone().unwrap_or("group".into()),
                CELL_W,
            ),
        ];
        headers.extend(
            columns
                .iter()
                .enumerate()
                .map(|(k, c)| (SortKey::Parameter(k), c.name.clone(), CELL_W * 1.3)),
        );
        headers.extend(
            (0..METRIC_COLUMNS.len()).map(|k| (SortKey::Metric(k), metric_header(k), CELL_W * 1.3)),
        );
        headers.push((SortKey::Failure, "failed / why".into(), FAILURE_W));
        let row_h = ui.text_style_height(&egui::TextStyle::Body) + 4.0;
        let mut clicked_sort = None;
        let mut clicked_row = None;
        egui::ScrollArea::horizontal()
            .id_salt("sweep table h")
            .show(ui, |ui| {
                ui.horizontal(|ui| {
                    for (key, name, w) in &headers {
                        let arrow = match self.sort {
                            (k, false) if k == *key => " ^",
                            (k, true) if k == *key => " v",
                            _ => "",
                        };
                        let r = ui
                            .add_sized(
                                [*w, row_h],
                                egui::Button::new(
                                    egui::RichText::new(format!("{name}{arrow}")).strong(),
                                )
                                .frame(false)
                                .truncate(),
                            )
                            .on_hover_text(format!("sort by {name}"));
                        if r.clicked() {
                            clicked_sort = Some(*key);
                        }
                    }
                });
                ui.separator();
                egui::ScrollArea::vertical()
                    .id_salt("sweep table v")
                    .auto_shrink([false, false])
                    .show_rows(ui, row_h, order.len(), |ui, range| {
                        for &p in &order[range] {
                            let r = &rows[p];
                            ui.horizontal(|ui| {
                                let selected = self.selected == Some(r.index);
                                if ui
                                    .add_sized(
                                        [60.0, row_h],
                                        egui::Button::selectable(selected, r.index.to_string()),
                                    )
                                    .clicked()
                                {
                                    clicked_row = Some(r.index);
                                }
                                let cell = |ui: &mut egui::Ui, w: f32, text: String| {
                                    ui.add_sized([w, row_h], egui::Label::new(text).truncate());
                                };
                                cell(ui, CELL_W, r.group.clone());
                                for v in &r.values {
                                    cell(ui, CELL_W * 1.3, cell_text(v));
                                }
                                for (k, m) in r.metrics.iter().enumerate() {
                                    cell(ui, CELL_W * 1.3, metric_text(k, *m));
                                }
                                let why = match &r.failure {
                                    Some(w) => format!("failed: {w}"),
                                    None => "ok".into(),
                                };
                                cell(ui, FAILURE_W, why);
                            });
                        }
                    });
            });
        if let Some(key) = clicked_sort {
            self.sort = if self.sort.0 == key {
                (key, !self.sort.1)
            } else {
                (key, false)
            };
        }
        if let Some(index) = clicked_row {
            self.selected = Some(index);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(index: u64, x: Option<f64>, failure: Option<&str>) -> SampleRow {
        let mut metrics = vec![None; METRIC_COLUMNS.len()];
        metrics[3] = x;
        SampleRow {
            index,
            group: "g".into(),
            values: vec![x.map_or(Cell::Null, Cell::Float)],
            metrics,
            failure: failure.map(str::to_string),
        }
    }

    /// Sorting by a metric puts the empty cells (failed samples) last in both directions.
    #[test]
    fn sorting_keeps_empty_cells_last() {
        let rows = vec![
            row(0, Some(2.0), None),
            row(1, None, Some("diverged")),
            row(2, Some(1.0), None),
            row(3, Some(3.0), None),
        ];
        assert_eq!(
            sorted_order(&rows, (SortKey::Metric(3), false)),
            [2, 0, 3, 1]
        );
        assert_eq!(
            sorted_order(&rows, (SortKey::Metric(3), true)),
            [3, 0, 2, 1]
        );
        assert_eq!(
            sorted_order(&rows, (SortKey::Parameter(0), true)),
            [3, 0, 2, 1]
        );
        assert_eq!(sorted_order(&rows, (SortKey::Failure, true)), [1, 0, 2, 3]);
        assert_eq!(sorted_order(&rows, (SortKey::Index, true)), [3, 2, 1, 0]);
    }
}
