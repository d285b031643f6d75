//! The app's dockable panes (egui_tiles, as rerun's viewer does): the 3D view, one pane per plot
//! group, the tuning panel and the metrics table. The user drags a pane's tab to move, split or tab
//! it, drags the gaps to resize, and maximises one pane (double-click its tab, or the button at the
//! right of its tab bar; the same again or Escape restores it). The tree is remembered between
//! sessions beside the UI state (its own storage key, so [`super::state`] stays free of egui
//! types); a remembered tree that does not read back, is of another layout version, or lacks a
//! pane gives the default layout.
//!
//! Which panes are shown is part of the UI state ([`super::state::UiState::plots`],
//! `tuning_open`): each frame sets the tiles' visibility from it, and hides a plot group whose
//! channels the run lacks (no critic weights for the PD baseline, no wind in calm air).

use serde::{Deserialize, Serialize};

use eframe::egui::{self, RichText};
use egui_tiles::{
    Behavior, Container, SimplificationOptions, Tile, TileId, Tiles, Tree, UiResponse,
};

use super::ControlRects;
use super::icons;
use super::layout;
use super::state::AppState;
use super::state::plot_groups::PlotGroup;
use super::tuning;
use crate::render::ScenePaint;

/// The storage key of the remembered layout (beside eframe's `APP_KEY` of the UI state).
pub const LAYOUT_KEY: &str = "quadsim-layout";
/// The version of the remembered layout: a layout of another version gives the default one.
/// Bump it when a pane is added, removed or renamed.
pub const LAYOUT_VERSION: u32 = 1;

/// One pane of the layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Pane {
    /// The 3D view.
    Scene,
    /// A group of plots.
    Plots(PlotGroup),
    /// The tuning panel.
    Tuning,
    /// The metrics table.
    Metrics,
}

impl Pane {
    /// Every pane: each appears exactly once in a layout.
    pub fn all() -> impl Iterator<Item = Pane> {
        [Pane::Scene, Pane::Tuning, Pane::Metrics]
            .into_iter()
            .chain(PlotGroup::ALL.into_iter().map(Pane::Plots))
    }

    /// The tab title (also the tab's accessible name).
    pub fn title(self) -> &'static str {
        match self {
            Pane::Scene => "3D view",
            Pane::Plots(g) => g.title(),
            Pane::Tuning => "Tuning",
            Pane::Metrics => "Metrics",
        }
    }

    /// Whether the pane is shown: its switch in the UI state, and for a plot group, whether the
    /// run has any of its channels.
    fn shown(self, state: &AppState) -> bool {
        match self {
            Pane::Scene | Pane::Metrics => true,
            Pane::Tuning => state.view.settings.tuning_open,
            Pane::Plots(g) => {
                let mut groups = state.view.settings.plots;
                *g.shown_mut(&mut groups) && !layout::group_rows(g, state).is_empty()
            }
        }
    }
}

/// The default layout: tuning | 3D view over metrics | the plot groups as tabs of two panes, one
/// above the other (the learning: weights, disturbances, wind; the flight: states, errors,
/// PWM/HJB). At 1280×720 points each pane is about 300 points tall, so every plot keeps the height
/// its axis labels need ([`crate::plots::min_plot_height`]); six groups one above the other would
/// leave each about 50. At 1280 points the middle column is about 440 points wide, enough for the
/// metrics table with a comparison run (both columns) without scrolling sideways.
pub fn default_tree() -> Tree<Pane> {
    let mut tiles = Tiles::default();
    let tabs = |tiles: &mut Tiles<Pane>, panes: &[Pane]| {
        let ids = panes.iter().map(|p| tiles.insert_pane(*p)).collect();
        tiles.insert_tab_tile(ids)
    };
    let tuning = tabs(&mut tiles, &[Pane::Tuning]);
    let scene = tabs(&mut tiles, &[Pane::Scene]);
    let metrics = tabs(&mut tiles, &[Pane::Metrics]);
    let middle = tiles.insert_vertical_tile(vec![scene, metrics]);
    set_shares(&mut tiles, middle, &[(scene, 1.6), (metrics, 1.0)]);
    let (learning, flight) = PlotGroup::ALL.split_at(3);
    let learning: Vec<Pane> = learning.iter().map(|g| Pane::Plots(*g)).collect();
    let flight: Vec<Pane> = flight.iter().map(|g| Pane::Plots(*g)).collect();
    let upper = tabs(&mut tiles, &learning);
    let lower = tabs(&mut tiles, &flight);
    let plots = tiles.insert_vertical_tile(vec![upper, lower]);
    let root = tiles.insert_horizontal_tile(vec![tuning, middle, plots]);
    set_shares(
        &mut tiles,
        root,
        &[(tuning, 0.2), (middle, 0.39), (plots, 0.41)],
    );
    Tree::new(egui::Id::unique("quadsim dock"), root, tiles)
}

fn set_shares(tiles: &mut Tiles<Pane>, linear: TileId, shares: &[(TileId, f32)]) {
    if let Some(Tile::Container(Container::Linear(l))) = tiles.get_mut(linear) {
        for &(id, share) in shares {
            l.shares.set_share(id, share);
        }
    }
}

/// Whether `tree` is a layout the app can show: a root, every tile reachable from it exactly
/// once (no dangling or shared child, no cycle), every pane exactly once, finite shares.
pub fn is_valid(tree: &Tree<Pane>) -> bool {
    let Some(root) = tree.root() else {
        return false;
    };
    let mut seen = std::collections::HashSet::new();
    let mut panes = Vec::new();
    let mut stack = vec![root];
    while let Some(id) = stack.pop() {
        if !seen.insert(id) {
            return false;
        }
        match tree.tiles.get(id) {
            None => return false,
            Some(Tile::Pane(p)) => panes.push(*p),
            Some(Tile::Container(c)) => {
                if let Container::Linear(l) = c
                    && l.shares.iter().any(|(_, s)| !s.is_finite() || *s < 0.0)
                {
                    return false;
                }
                stack.extend(c.children().copied());
            }
        }
    }
    seen.len() == tree.tiles.len()
        && Pane::all().all(|p| panes.iter().filter(|&&q| q == p).count() == 1)
        && panes.len() == Pane::all().count()
}

/// The layout as it is remembered.
#[derive(Serialize, Deserialize)]
struct StoredLayout {
    version: u32,
    tree: Tree<Pane>,
}

/// The panes, their arrangement and which one is maximised.
pub struct Dock {
    tree: Tree<Pane>,
    maximized: Option<Pane>,
    /// Each shown pane's rectangle in the last frame (points).
    pane_rects: Vec<(Pane, egui::Rect)>,
    /// Each shown pane's maximise (or restore) button in the last frame (points).
    button_rects: Vec<(Pane, egui::Rect)>,
}

impl Default for Dock {
    fn default() -> Self {
        Self::with_tree(default_tree())
    }
}

impl Dock {
    /// The dock on `tree` (the default layout if `tree` is not a valid one).
    pub fn with_tree(tree: Tree<Pane>) -> Self {
        let tree = if is_valid(&tree) {
            tree
        } else {
            default_tree()
        };
        Self {
            tree,
            maximized: None,
            pane_rects: Vec::new(),
            button_rects: Vec::new(),
        }
    }

    /// The layout remembered in `storage`, or the default one (none remembered, or one that
    /// does not read back or is not valid).
    pub fn from_storage(storage: Option<&dyn eframe::Storage>) -> Self {
        let stored = storage
            .and_then(|s| s.get_string(LAYOUT_KEY))
            .and_then(|text| serde_json::from_str::<StoredLayout>(&text).ok())
            .filter(|l| l.version == LAYOUT_VERSION);
        match stored {
            Some(l) => Self::with_tree(l.tree),
            None => Self::default(),
        }
    }

    /// Remembers the layout in `storage`.
    pub fn save(&self, storage: &mut dyn eframe::Storage) {
        let stored = StoredLayout {
            version: LAYOUT_VERSION,
            tree: self.tree.clone(),
        };
        if let Ok(text) = serde_json::to_string(&stored) {
            storage.set_string(LAYOUT_KEY, text);
        }
    }

    /// Back to the default layout, nothing maximised.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The arrangement.
    pub fn tree(&self) -> &Tree<Pane> {
        &self.tree
    }

    /// The arrangement, to change it (an invalid one is replaced by the default next frame).
    pub fn tree_mut(&mut self) -> &mut Tree<Pane> {
        &mut self.tree
    }

    /// The maximised pane, if any.
    pub fn maximized(&self) -> Option<Pane> {
        self.maximized
    }

    /// Maximises `pane` (`None`: restores the layout).
    pub fn set_maximized(&mut self, pane: Option<Pane>) {
        self.maximized = pane;
    }

    /// Makes `pane` the open tab of its tab group (and its ancestors'), so it is drawn from the
    /// next frame on; false if the layout has no such pane.
    pub fn bring_to_front(&mut self, pane: Pane) -> bool {
        self.tree
            .make_active(|_, tile| matches!(tile, Tile::Pane(p) if *p == pane))
    }

    /// `pane`'s rectangle in the last frame (points); `None` where it was not shown (hidden,
    /// behind another tab, or another pane maximised).
    pub fn pane_rect(&self, pane: Pane) -> Option<egui::Rect> {
        self.pane_rects
            .iter()
            .find(|(p, _)| *p == pane)
            .map(|(_, r)| *r)
    }

    /// The panes shown in the last frame with their rectangles (points).
    pub fn shown_panes(&self) -> &[(Pane, egui::Rect)] {
        &self.pane_rects
    }

    /// The maximise (or restore) buttons shown in the last frame, by pane (points).
    pub fn maximize_buttons(&self) -> &[(Pane, egui::Rect)] {
        &self.button_rects
    }

    /// Draws the panes into `ui` (all of its remaining space).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        state: &mut AppState,
        rects: &mut ControlRects,
        paint: Option<ScenePaint>,
    ) {
        if std::mem::take(&mut state.view.layout_reset_pending) {
            self.reset();
        }
        if !is_valid(&self.tree) {
            self.tree = default_tree();
        }
        // Visibility from the UI state.
        let ids: Vec<(TileId, Pane)> = self
            .tree
            .tiles
            .iter()
            .filter_map(|(id, t)| match t {
                Tile::Pane(p) => Some((*id, *p)),
                Tile::Container(_) => None,
            })
            .collect();
        for &(id, pane) in &ids {
            self.tree.tiles.set_visible(id, pane.shown(state));
        }
        if let Some(p) = self.maximized
            && !p.shown(state)
        {
            self.maximized = None;
        }
        let escape = self.maximized.is_some()
            && !state.view.show_help
            && !ui.ctx().egui_wants_keyboard_input()
            && ui.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::Escape));
        let mut behavior = PaneBehavior {
            state,
            rects,
            paint,
            maximized: self.maximized,
            toggle: None,
            shown: Vec::new(),
            buttons: Vec::new(),
        };
        match self.maximized {
            Some(pane) => {
                // The maximised pane alone, in a tree of its own with the same tab bar.
                let mut alone =
                    Tree::new_tabs(egui::Id::unique("quadsim maximised pane"), vec![pane]);
                alone.ui(&mut behavior, ui);
            }
            None => self.tree.ui(&mut behavior, ui),
        }
        let PaneBehavior {
            toggle,
            shown,
            buttons,
            ..
        } = behavior;
        self.pane_rects = shown;
        self.button_rects = buttons;
        if escape {
            self.maximized = None;
        } else if let Some(p) = toggle {
            self.maximized = if self.maximized == Some(p) {
                None
            } else {
                Some(p)
            };
        }
    }
}

/// How the panes are drawn, for one frame.
struct PaneBehavior<'a> {
    state: &'a mut AppState,
    rects: &'a mut ControlRects,
    paint: Option<ScenePaint>,
    /// The pane maximised during this frame.
    maximized: Option<Pane>,
    /// The pane whose maximise/restore was asked for this frame.
    toggle: Option<Pane>,
    /// The panes drawn this frame and their rectangles.
    shown: Vec<(Pane, egui::Rect)>,
    /// The maximise (or restore) buttons drawn this frame.
    buttons: Vec<(Pane, egui::Rect)>,
}

impl Behavior<Pane> for PaneBehavior<'_> {
    fn pane_ui(&mut self, ui: &mut egui::Ui, _tile_id: TileId, pane: &mut Pane) -> UiResponse {
        self.shown.push((*pane, ui.max_rect()));
        let state = &mut *self.state;
        egui::Frame::new()
            .inner_margin(egui::Margin::symmetric(4, 2))
            .show(ui, |ui| match *pane {
                Pane::Scene => {
                    let size = ui.available_size();
                    let (rect, markers) = layout::scene_panel_ui(ui, state, size, self.paint);
                    self.rects.view_3d = Some(rect);
                    self.rects.waypoint_markers = markers;
                }
                Pane::Plots(g) => {
                    let rows = layout::group_rows(g, state);
                    let h = ui.available_height();
                    // A pane shorter than its plots' labels need scrolls rather than cuts them.
                    egui::ScrollArea::vertical()
                        .id_salt(("plots scroll", g.title()))
                        .auto_shrink([false, false])
                        .show(ui, |ui| layout::plot_rows_ui(ui, state, &rows, h));
                }
                Pane::Tuning => {
                    if tuning::tuning_ui(
                        ui,
                        &mut state.draft,
                        &state.scenario,
                        &mut self.rects.tuning,
                    ) {
                        state.reset();
                    }
                }
                Pane::Metrics => {
                    egui::ScrollArea::vertical()
                        .id_salt("metrics scroll")
                        .auto_shrink([false, false])
                        .show(ui, |ui| layout::metrics_ui(ui, state));
                }
            });
        UiResponse::None
    }

    fn tab_title_for_pane(&mut self, pane: &Pane) -> egui::WidgetText {
        pane.title().into()
    }

    fn on_tab_button(
        &mut self,
        tiles: &mut Tiles<Pane>,
        tile_id: TileId,
        response: egui::Response,
    ) -> egui::Response {
        if response.double_clicked()
            && let Some(p) = tiles.get_pane(&tile_id)
        {
            self.toggle = Some(*p);
        }
        response.on_hover_text("drag to move, split or tab; double-click to maximise or restore")
    }

    fn top_bar_right_ui(
        &mut self,
        tiles: &Tiles<Pane>,
        ui: &mut egui::Ui,
        _tile_id: TileId,
        tabs: &egui_tiles::Tabs,
        _scroll_offset: &mut f32,
    ) {
        let Some(pane) = tabs.active.and_then(|id| tiles.get_pane(&id)).copied() else {
            return;
        };
        let maximized = self.maximized == Some(pane);
        let (icon, name, tip) = if maximized {
            (icons::RESTORE, "Restore", "restore the layout (Escape)")
        } else {
            (
                icons::MAXIMIZE,
                "Maximise",
                "maximise this pane (or double-click its tab)",
            )
        };
        let r = ui
            .add(egui::Button::new(RichText::new(icon).size(14.0)).frame(false))
            .on_hover_text(tip);
        icons::name_widget(&r, &format!("{name} {}", pane.title()));
        self.buttons.push((pane, r.rect));
        if r.clicked() {
            self.toggle = Some(pane);
        }
    }

    fn simplification_options(&self) -> SimplificationOptions {
        SimplificationOptions {
            all_panes_must_have_tabs: true,
            ..Default::default()
        }
    }

    fn gap_width(&self, _style: &egui::Style) -> f32 {
        3.0
    }

    fn tab_bar_height(&self, _style: &egui::Style) -> f32 {
        22.0
    }

    fn min_size(&self) -> f32 {
        48.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_layout_has_every_pane_once() {
        let tree = default_tree();
        assert!(is_valid(&tree));
        for pane in Pane::all() {
            assert!(tree.tiles.find_pane(&pane).is_some(), "{pane:?}");
        }
    }

    #[test]
    fn a_layout_with_a_pane_twice_or_a_dangling_child_is_not_valid() {
        let mut twice = default_tree();
        let extra = twice.tiles.insert_pane(Pane::Metrics);
        let root = twice.root().expect("root");
        if let Some(Tile::Container(c)) = twice.tiles.get_mut(root) {
            c.add_child(extra);
        }
        assert!(!is_valid(&twice));
        let mut dangling = default_tree();
        let scene = dangling.tiles.find_pane(&Pane::Scene).expect("scene");
        dangling.tiles.remove(scene);
        assert!(!is_valid(&dangling));
        assert!(is_valid(&Dock::with_tree(dangling).tree));
    }
}
