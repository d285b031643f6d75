//! Plot views of a [`Recording`] with egui_plot: critic weights, disturbances and their
//! estimates, states and references, tracking errors, PWM, HJB residuals, measurement noise, wind.
//!
//! Every `*_plot_ui` function takes only telemetry and [`PlotOptions`]. A plot of an optional
//! channel group ([`Channels`]) is shown only for a recording that has it ([`PlotKind::is_shown`]);
//! a signal a sample lacks (the ghost run of another controller, say) is left out of its line. Each line is decimated
//! (min/max per bucket, so peaks survive) to at most [`PlotOptions::max_points`] points whatever
//! the run length. Line styles: measured/true signals solid, references and estimates dotted,
//! the ghost run and Riccati targets dashed.

use eframe::egui::{self, Color32, RichText};
use egui_plot::{
    AxisHints, GridInput, GridMark, HLine, ItemId, Legend, Line, LineStyle, Plot, PlotUi, VLine,
};

use crate::telemetry::{ATTITUDE_BASIS_LEN, Channels, Recording, Sample};

/// How the plots are drawn.
#[derive(Clone, Debug)]
pub struct PlotOptions<'a> {
    /// Riccati-optimal position critic weights W_c1*, drawn as dashed horizontal targets.
    pub w_c1_optimal: Option<[f64; 9]>,
    /// The attitude critic's Riccati weights W_c2* (small-angle linearisation), for the distance
    /// plot.
    pub w_c2_optimal: Option<[f64; ATTITUDE_BASIS_LEN]>,
    /// Which attitude critic weights W_c2 to draw (indices past the end are ignored).
    pub w_c2_indices: Vec<usize>,
    /// A second run drawn dashed.
    pub ghost: Option<&'a Recording>,
    /// Time cursor (vertical line), s.
    pub cursor_t: Option<f64>,
    /// Show only the last this many seconds (ending at the cursor when set, else at the last
    /// sample); `None`: the whole run.
    pub window_s: Option<f64>,
    /// Most points per line.
    pub max_points: usize,
    /// Height of each plot, points.
    pub height: f32,
    /// Link the time axes of all plots with this group id.
    pub link_group: Option<egui::Id>,
    /// Draw the legend (small plots in the app leave it out; hover shows the values).
    pub show_legend: bool,
    /// While the run plays: the end of the time axis (and the data drawn) advances in steps of
    /// this many seconds, about one pixel of the plot, so that a plot is the same picture
    /// between steps and a renderer that repaints only what changed skips it
    /// ([`crate::render::EguiMeshPainter::set_retained`]). `None`: the exact end.
    pub time_step: Option<f64>,
}

impl Default for PlotOptions<'_> {
    fn default() -> Self {
        Self {
            w_c1_optimal: None,
            w_c2_optimal: None,
            w_c2_indices: (0..6).collect(),
            ghost: None,
            cursor_t: None,
            window_s: None,
            max_points: 2000,
            height: 200.0,
            link_group: None,
            show_legend: true,
            time_step: None,
        }
    }
}

/// Distinct line colours (Tableau 10).
pub const PALETTE: [Color32; 10] = [
    Color32::from_rgb(31, 119, 180),
    Color32::from_rgb(255, 127, 14),
    Color32::from_rgb(44, 160, 44),
    Color32::from_rgb(214, 39, 40),
    Color32::from_rgb(148, 103, 189),
    Color32::from_rgb(140, 86, 75),
    Color32::from_rgb(227, 119, 194),
    Color32::from_rgb(127, 127, 127),
    Color32::from_rgb(188, 189, 34),
    Color32::from_rgb(23, 190, 207),
];

fn color(k: usize) -> Color32 {
    PALETTE[k % PALETTE.len()]
}

/// `t` rounded down to a whole number of `step`s (unchanged without a step).
pub fn quantize_time(t: f64, step: Option<f64>) -> f64 {
    match step {
        Some(step) if step.is_finite() && step > 0.0 && t.is_finite() => (t / step).floor() * step,
        _ => t,
    }
}

/// The time interval shown, s.
pub fn time_window(rec: &Recording, opts: &PlotOptions<'_>) -> Option<(f64, f64)> {
    let first = rec.samples.first()?.t;
    let last = rec.last()?.t;
    let end = match (opts.window_s, opts.cursor_t) {
        (Some(_), Some(c)) if c.is_finite() => c.min(last),
        _ => last,
    };
    let end = quantize_time(end, opts.time_step).max(first);
    let start = match opts.window_s {
        Some(w) if w.is_finite() && w > 0.0 => (end - w).max(first),
        _ => first,
    };
    Some((start, end))
}

fn index_range(rec: &Recording, window: (f64, f64)) -> std::ops::Range<usize> {
    let a = rec.samples.partition_point(|s| s.t < window.0);
    let b = rec.samples.partition_point(|s| s.t <= window.1);
    a..b.max(a)
}

/// `(t, f(sample))` over `range`, thinned to at most `max_points` by keeping the minimum and
/// maximum of each bucket in time order; inside a run of equal values only its ends are kept
/// (the line is the same, with fewer vertices: frozen weights are flat). Non-finite values are
/// left out.
pub fn decimated_series(
    rec: &Recording,
    range: std::ops::Range<usize>,
    max_points: usize,
    f: impl Fn(&Sample) -> f64,
) -> Vec<[f64; 2]> {
    drop_flat_interiors(min_max_series(rec, range, max_points, f))
}

/// Ramer–Douglas–Peucker: the subset of `points` that stays within `tolerance_px` of the line
/// through all of them, measured on a screen where a unit of x and y spans `scale` pixels (ends
/// always kept). With a non-finite or non-positive scale the points are returned unchanged.
pub fn simplify_polyline(points: &[[f64; 2]], scale: [f64; 2], tolerance_px: f64) -> Vec<[f64; 2]> {
    let n = points.len();
    if n < 3 || !scale.iter().all(|s| s.is_finite() && *s > 0.0) {
        return points.to_vec();
    }
    let px = |p: [f64; 2]| [p[0] * scale[0], p[1] * scale[1]];
    let tol2 = tolerance_px * tolerance_px;
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let mut stack = vec![(0, n - 1)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (px(points[a]), px(points[b]));
        let d = [pb[0] - pa[0], pb[1] - pa[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        let mut worst = (0.0, a);
        for (i, p) in points.iter().enumerate().take(b).skip(a + 1) {
            let p = px(*p);
            let v = [p[0] - pa[0], p[1] - pa[1]];
            let dist2 = if len2 > 0.0 {
                let cross = d[0] * v[1] - d[1] * v[0];
                cross * cross / len2
            } else {
                v[0] * v[0] + v[1] * v[1]
            };
            if dist2 > worst.0 {
                worst = (dist2, i);
            }
        }
        if worst.0 > tol2 {
            keep[worst.1] = true;
            stack.push((a, worst.1));
            stack.push((worst.1, b));
        }
    }
    points
        .iter()
        .zip(keep)
        .filter_map(|(p, k)| k.then_some(*p))
        .collect()
}

/// Removes the points that lie inside a horizontal run (same value as both neighbours).
fn drop_flat_interiors(points: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    if points.len() < 3 {
        return points;
    }
    let mut out = Vec::with_capacity(points.len());
    out.push(points[0]);
    for w in points.windows(3) {
        if !(w[0][1] == w[1][1] && w[1][1] == w[2][1]) {
            out.push(w[1]);
        }
    }
    out.push(points[points.len() - 1]);
    out
}

fn min_max_series(
    rec: &Recording,
    range: std::ops::Range<usize>,
    max_points: usize,
    f: impl Fn(&Sample) -> f64,
) -> Vec<[f64; 2]> {
    let samples = rec.samples.get(range).unwrap_or(&[]);
    let point = |s: &Sample| [s.t, f(s)];
    let max_points = max_points.max(4);
    if samples.len() <= max_points {
        return samples
            .iter()
            .map(point)
            .filter(|p| p[1].is_finite())
            .collect();
    }
    let buckets = max_points / 2;
    let size = samples.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max_points);
    for chunk in samples.chunks(size) {
        let mut lo: Option<(usize, f64)> = None;
        let mut hi: Option<(usize, f64)> = None;
        for (i, s) in chunk.iter().enumerate() {
            let v = f(s);
            if !v.is_finite() {
                continue;
            }
            if lo.is_none_or(|(_, m)| v < m) {
                lo = Some((i, v));
            }
            if hi.is_none_or(|(_, m)| v > m) {
                hi = Some((i, v));
            }
        }
        match (lo, hi) {
            (Some((i, a)), Some((j, b))) if i == j => out.push([chunk[i].t, a.max(b)]),
            (Some((i, a)), Some((j, b))) => {
                let (first, second) = if i < j {
                    ((i, a), (j, b))
                } else {
                    ((j, b), (i, a))
                };
                out.push([chunk[first.0].t, first.1]);
                out.push([chunk[second.0].t, second.1]);
            }
            _ => {}
        }
    }
    out
}

/// The size of tick labels and axis titles, points (egui's Small, 9, is hard to read at 1280x720).
const AXIS_FONT_SIZE: f32 = 10.5;
/// Extra points between two labelled y ticks beyond a label's height, as a rule (a short plot
/// that would otherwise label fewer than three packs them a label's height apart).
const Y_TICK_GAP: f32 = 3.0;
/// Fewest points between two labelled time ticks (room for a label such as "12.5").
const MIN_X_TICK_SPACING: f32 = 32.0;
/// The plots' `grid_spacing` minimum: the spacers get the value span of this many points
/// ([`GridInput::base_step_size`]) and work out the plot's extent from it.
const GRID_MIN_SPACING: f32 = 10.0;
/// At most about this many intervals between labelled y ticks on a plot of middle height...
const MAX_Y_TICKS: f64 = 6.0;
/// ...and at least a tick every about this many points on a tall one.
const MAX_Y_TICK_SPACING: f64 = 50.0;
/// At most about this many intervals between labelled time ticks on a plot of middle width...
const MAX_X_TICKS: f64 = 10.0;
/// ...and at least a tick every about this many points on a wide one.
const MAX_X_TICK_SPACING: f64 = 100.0;

/// The "nice" tick steps 1, 2, 2.5 and 5 times a power of ten: consecutive steps differ by at
/// most a factor of two, so some step always puts a tick every `s` to `2 s` points.
fn nice_steps_around(min_step: f64) -> [f64; 5] {
    let decade = 10f64.powf(min_step.log10().floor());
    [
        decade,
        2.0 * decade,
        2.5 * decade,
        5.0 * decade,
        10.0 * decade,
    ]
}

/// The smallest nice step (1, 2, 2.5, 5 × 10^k) of at least `min_step`.
fn nice_step_at_least(min_step: f64) -> f64 {
    nice_steps_around(min_step)
        .into_iter()
        .find(|&s| s >= min_step * (1.0 - 1e-12))
        .unwrap_or(10.0 * min_step)
}

/// The next nice step below `step`.
fn nice_step_below(step: f64) -> f64 {
    let steps = nice_steps_around(step * (1.0 - 1e-9));
    steps
        .into_iter()
        .rev()
        .find(|&s| s < step * (1.0 - 1e-9))
        .unwrap_or(step / 2.0)
}

/// How many multiples of `step` lie in `lo..=hi`.
fn marks_in(step: f64, lo: f64, hi: f64) -> i64 {
    ((hi / step).floor() - (lo / step).ceil()) as i64 + 1
}

/// The labelled tick step of an axis showing `lo..=hi` over `extent_pts` points: the smallest
/// nice step at least `min_spacing` points apart that makes at most `max_ticks` intervals over
/// the axis or, on a long axis, steps about `max_spacing` points apart; made finer (down to
/// `dense_spacing` points) until at least three ticks are labelled.
pub fn tick_step(
    lo: f64,
    hi: f64,
    extent_pts: f64,
    [min_spacing, dense_spacing]: [f64; 2],
    (max_ticks, max_spacing): (f64, f64),
) -> f64 {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0 && extent_pts > 0.0) {
        return 1.0;
    }
    let per_pt = span / extent_pts;
    let wanted = (extent_pts / max_ticks).min(max_spacing).max(min_spacing);
    let mut step = nice_step_at_least(wanted * per_pt);
    while marks_in(step, lo, hi) < 3 {
        let finer = nice_step_below(step);
        if finer / per_pt < dense_spacing {
            break;
        }
        step = finer;
    }
    step
}

/// The grid marks (one level, all labelled) of a linear axis, from [`tick_step`].
fn linear_marks(input: &GridInput, spacing: [f32; 2], max: (f64, f64)) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    if !(input.base_step_size > 0.0 && hi > lo) {
        return Vec::new();
    }
    let extent = (hi - lo) / input.base_step_size * f64::from(GRID_MIN_SPACING);
    let step = tick_step(lo, hi, extent, spacing.map(f64::from), max);
    let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
    (first..=last)
        .map(|i| GridMark {
            value: i as f64 * step,
            step_size: step,
        })
        .collect()
}

/// The grid marks of a log10 axis (the plotted values are log10 of the data): a tick every
/// whole number of decades (1, 2, 5 or 10 decades apart, whatever keeps them `min_spacing`
/// apart), and at 2 and 5 × 10^k too where a decade is tall enough for them.
fn log_marks(input: &GridInput, min_spacing: f32) -> Vec<GridMark> {
    let (lo, hi) = input.bounds;
    if !(input.base_step_size > 0.0 && hi > lo) {
        return Vec::new();
    }
    let per_pt = input.base_step_size / f64::from(GRID_MIN_SPACING);
    let decade_pts = 1.0 / per_pt;
    let min_spacing = f64::from(min_spacing);
    let step = nice_step_at_least((min_spacing * per_pt).max(1.0))
        .round()
        .max(1.0);
    let mut marks: Vec<GridMark> = ((lo / step).ceil() as i64..=(hi / step).floor() as i64)
        .map(|i| GridMark {
            value: i as f64 * step,
            step_size: step,
        })
        .collect();
    // 2 × and 5 × 10^k sit log10(2.5) = 0.4 decades from each other and from the decades.
    if step == 1.0 && 0.3 * decade_pts >= min_spacing {
        for k in lo.floor() as i64..=hi.ceil() as i64 {
            for m in [2.0f64, 5.0] {
                let value = k as f64 + m.log10();
                if (lo..=hi).contains(&value) {
                    marks.push(GridMark {
                        value,
                        step_size: 0.3,
                    });
                }
            }
        }
    }
    marks
}

/// A tick label of a linear axis: as many decimals as the step needs ("0.25", "12.5", "40"),
/// powers of ten for very small or large steps ("2e-4").
pub fn format_tick(value: f64, step: f64) -> String {
    let value = if value.abs() < 1e-9 * step.abs() {
        0.0
    } else {
        value
    };
    if step.abs() < 1e-3 || step.abs() >= 1e5 {
        return format_power_of_ten(value);
    }
    let decimals = (0..6)
        .find(|&d| {
            let scaled = step * 10f64.powi(d);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(6) as usize;
    format!("{value:.decimals$}")
}

/// `value` in a short scientific form: "2e-4", "-1.5e6", "0".
fn format_power_of_ten(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let exp = value.abs().log10().floor();
    let mantissa = value / 10f64.powf(exp);
    let m = format!("{mantissa:.2}");
    let m = m.trim_end_matches('0').trim_end_matches('.');
    format!("{m}e{exp}")
}

/// A tick label of a log10 axis, the power of ten the tick stands for: "1e-2", "5e-3".
pub fn format_log_tick(log10_value: f64) -> String {
    let exp = log10_value.floor();
    let mantissa = 10f64.powf(log10_value - exp);
    let m = mantissa.round();
    if (mantissa - m).abs() < 0.05 && m < 10.0 {
        format!("{m}e{exp}")
    } else {
        format!("{}e{}", 1.0, exp + 1.0)
    }
}

/// A value in the hover readout: four significant digits, scientific when very small or large.
pub fn format_readout(v: f64) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        return format!("{v:.3e}");
    }
    let decimals = if a == 0.0 {
        0
    } else {
        (3 - a.log10().floor() as i32).clamp(0, 6) as usize
    };
    format!("{v:.decimals$}")
}

/// The readout's first line: the time of the samples it reads.
pub fn readout_time_text(t: f64) -> String {
    format!("at t = {} s", format_readout(t))
}

/// A value of the readout with its unit ("0.4123 m"; "–" where the sample lacks it).
pub fn readout_value_text(value: Option<f64>, unit: &str) -> String {
    let v = value.map_or("–".to_string(), format_readout);
    if unit.is_empty() {
        v
    } else {
        format!("{v} {unit}")
    }
}

/// How a plot's y axis maps values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YScale {
    /// Values as they are.
    Linear,
    /// log10 of the values (values ≤ 0 are left out); ticks read as powers of ten.
    Log10,
}

impl YScale {
    /// The plotted value of `v` (NaN, left out, where the log of `v` is not defined).
    fn apply(self, v: f64) -> f64 {
        match self {
            YScale::Linear => v,
            YScale::Log10 if v > 0.0 => v.log10(),
            YScale::Log10 => f64::NAN,
        }
    }
}

/// How a signal of the ghost run is read.
enum GhostGet<'f> {
    /// The ghost run does not draw this signal.
    None,
    /// With the signal's own function.
    Same,
    /// With a function of its own (the ghost's scenario differs, say).
    Own(Box<dyn Fn(&Sample) -> f64 + 'f>),
}

/// One signal of a plot: a line, its legend entry and its row of the hover readout.
pub struct Signal<'f> {
    name: String,
    color: Color32,
    style: LineStyle,
    /// The readout's unit, when it is not the plot's.
    unit: Option<&'static str>,
    ghost: GhostGet<'f>,
    get: Box<dyn Fn(&Sample) -> f64 + 'f>,
}

impl<'f> Signal<'f> {
    /// A measured or true signal: a solid line, drawn for the ghost run too.
    pub fn solid(name: impl Into<String>, k: usize, get: impl Fn(&Sample) -> f64 + 'f) -> Self {
        Self {
            name: name.into(),
            color: color(k),
            style: LineStyle::Solid,
            unit: None,
            ghost: GhostGet::Same,
            get: Box::new(get),
        }
    }

    /// A reference or estimate: a dotted line, not drawn for the ghost run.
    pub fn dotted(name: impl Into<String>, k: usize, get: impl Fn(&Sample) -> f64 + 'f) -> Self {
        Self {
            style: LineStyle::Dotted { spacing: 5.0 },
            ghost: GhostGet::None,
            ..Self::solid(name, k, get)
        }
    }

    /// The ghost run's values come from `get` (not the signal's own function).
    pub fn ghost_with(mut self, get: impl Fn(&Sample) -> f64 + 'f) -> Self {
        self.ghost = GhostGet::Own(Box::new(get));
        self
    }

    /// The readout gives this signal's values in `unit` (not the plot's).
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    fn ghost_get(&self) -> Option<&(dyn Fn(&Sample) -> f64 + 'f)> {
        match &self.ghost {
            GhostGet::None => None,
            GhostGet::Same => Some(&*self.get),
            GhostGet::Own(f) => Some(&**f),
        }
    }
}

fn solid<'f>(name: impl Into<String>, k: usize, get: impl Fn(&Sample) -> f64 + 'f) -> Signal<'f> {
    Signal::solid(name, k, get)
}

fn dotted<'f>(name: impl Into<String>, k: usize, get: impl Fn(&Sample) -> f64 + 'f) -> Signal<'f> {
    Signal::dotted(name, k, get)
}

/// The legend name (and item id) of every line of the ghost run: one entry toggles them all.
const GHOST_NAME: &str = "ghost run";

/// A line's points `(t, value)`.
type Series = Vec<[f64; 2]>;

/// What a plot shows: its id, title, y axis and signals.
pub struct PlotSpec<'s, 'f> {
    /// Unique among the plots of a view (egui id of the plot and its memory).
    pub id: &'s str,
    /// Shown above the plot.
    pub title: &'s str,
    /// What the y axis shows ("position").
    pub quantity: &'s str,
    /// Its unit ("m"); the readout's unit of each signal without one of its own.
    pub unit: &'s str,
    /// Linear or log10.
    pub scale: YScale,
    /// The lines.
    pub signals: Vec<Signal<'f>>,
}

/// The index of the last sample at or before `t` (a binary search); `None` before the first.
pub fn sample_index_at(rec: &Recording, t: f64) -> Option<usize> {
    rec.samples.partition_point(|s| s.t <= t).checked_sub(1)
}

/// One row of the hover readout.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadoutRow {
    /// The line's legend name (a ghost line's with " (ghost run)").
    pub name: String,
    /// The line's colour.
    pub color: Color32,
    /// The value at the readout's time (`None`: the sample lacks the signal, or no sample).
    pub value: Option<f64>,
    /// Its unit.
    pub unit: String,
}

/// The hover readout at time `t`: the value of every signal not in `hidden` (legend names), read
/// from the sample at or before `t` of `rec` and, for signals it draws, of `ghost`.
pub fn readout_rows(
    rec: &Recording,
    ghost: Option<&Recording>,
    signals: &[Signal<'_>],
    plot_unit: &str,
    t: f64,
    hidden: &dyn Fn(&str) -> bool,
) -> Vec<ReadoutRow> {
    let value = |r: &Recording, f: &dyn Fn(&Sample) -> f64| {
        sample_index_at(r, t)
            .map(|i| f(&r.samples[i]))
            .filter(|v| v.is_finite())
    };
    let mut rows = Vec::new();
    for s in signals.iter().filter(|s| !hidden(&s.name)) {
        // A dimensionless value reads bare ("0.4123", not "0.4123 -").
        let unit = match s.unit.unwrap_or(plot_unit) {
            "-" => String::new(),
            u => u.to_string(),
        };
        rows.push(ReadoutRow {
            name: s.name.clone(),
            color: s.color,
            value: value(rec, &*s.get),
            unit: unit.clone(),
        });
        if let (Some(g), Some(f), false) = (ghost, s.ghost_get(), hidden(GHOST_NAME)) {
            rows.push(ReadoutRow {
                name: format!("{} ({GHOST_NAME})", s.name),
                color: ghost_color(s.color),
                value: value(g, f),
                unit,
            });
        }
    }
    rows
}

fn ghost_color(c: Color32) -> Color32 {
    c.gamma_multiply(0.7)
}

/// The relative distance |w − w*| / |w*| (Euclidean norms) of weights to their target; `None`
/// when the target is zero or either is not finite.
pub fn relative_distance(w: &[f64], target: &[f64]) -> Option<f64> {
    let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
    let diff = norm(&mut w.iter().zip(target).map(|(a, b)| a - b));
    let reference = norm(&mut target.iter().copied());
    (reference > 0.0 && diff.is_finite() && w.len() == target.len()).then_some(diff / reference)
}

/// The smallest visible height of the plots drawn in one pass, kept in the context's memory for
/// whoever checks a layout (a test at a laptop's window size).
#[derive(Clone, Copy, Debug, Default)]
struct SmallestPlot {
    pass: u64,
    height: f32,
}

fn smallest_plot_id() -> egui::Id {
    egui::Id::unique("quadsim smallest plot")
}

/// Notes a plot of `visible_height` points drawn in this pass.
fn note_drawn_plot(ui: &egui::Ui, visible_height: f32) {
    let pass = ui.ctx().cumulative_pass_nr();
    ui.ctx().data_mut(|d| {
        let s = d.get_temp_mut_or_default::<SmallestPlot>(smallest_plot_id());
        if s.pass != pass || s.height.is_nan() {
            *s = SmallestPlot {
                pass,
                height: visible_height,
            };
        } else {
            s.height = s.height.min(visible_height);
        }
    });
}

/// The visible height of the shortest plot the last pass drew, points (`None` if it drew none).
pub fn smallest_plot_drawn(ctx: &egui::Context) -> Option<f32> {
    let last = ctx.cumulative_pass_nr().checked_sub(1)?;
    ctx.data(|d| d.get_temp::<SmallestPlot>(smallest_plot_id()))
        .filter(|s| s.pass == last || s.pass == last + 1)
        .map(|s| s.height)
}

/// The smallest height a plot keeps its labels whole at, points: the time axis below (its tick
/// labels and its title, a text row each, with their gaps) and a data area that holds three
/// labelled y ticks and the y axis's short title.
pub fn min_plot_height(ui: &egui::Ui) -> f32 {
    let row = y_label_height(ui);
    2.0 * row + X_AXIS_GAPS + 3.0 * row
}

/// The gaps of the time axis: between the data area and the tick labels, and between those and
/// the axis title, points.
const X_AXIS_GAPS: f32 = 8.0;

/// The height of a tick label, points: the closest two labelled y ticks may be.
fn y_label_height(ui: &egui::Ui) -> f32 {
    ui.fonts_mut(|f| f.row_height(&egui::FontId::proportional(AXIS_FONT_SIZE)))
        .ceil()
}

/// The y-axis title: "quantity [unit]" where the plot is tall enough for it along its y axis,
/// else the unit alone ("[m]") or, for a dimensionless one, the quantity alone.
fn y_axis_title(ui: &egui::Ui, quantity: &str, unit: &str, axis_pts: f32) -> RichText {
    let dimensionless = unit.is_empty() || unit == "-";
    let full = if unit.is_empty() {
        quantity.to_string()
    } else {
        format!("{quantity} [{unit}]")
    };
    let short = if dimensionless {
        quantity.to_string()
    } else {
        format!("[{unit}]")
    };
    let font = egui::FontId::proportional(AXIS_FONT_SIZE);
    let width = |text: &str| {
        ui.fonts_mut(|f| f.layout_no_wrap(text.to_string(), font.clone(), Color32::WHITE))
            .size()
            .x
    };
    let text = if width(&full) <= axis_pts {
        full
    } else {
        short
    };
    RichText::new(text).size(AXIS_FONT_SIZE)
}

/// The plot's x axis (time) and y axis (`scale`), with enough labelled ticks at any size.
fn axes(
    ui: &egui::Ui,
    spec: &PlotSpec<'_, '_>,
    height: f32,
) -> (AxisHints<'static>, AxisHints<'static>) {
    let tick_font = egui::FontId::proportional(AXIS_FONT_SIZE);
    let dense = y_label_height(ui);
    let x = AxisHints::new_x()
        .label(RichText::new("t [s]").size(AXIS_FONT_SIZE))
        .formatter(|mark, _| format_tick(mark.value, mark.step_size))
        .label_spacing(egui::Rangef::new(
            MIN_X_TICK_SPACING - 1.0,
            MIN_X_TICK_SPACING,
        ))
        .tick_label_font(tick_font.clone());
    // The x axis (tick labels and title) takes about 30 points of the plot's height.
    let title = y_axis_title(ui, spec.quantity, spec.unit, height - 34.0);
    let y = AxisHints::new_y()
        .label(title)
        .min_thickness(32.0)
        .label_spacing(egui::Rangef::new(dense - 1.0, dense))
        .tick_label_font(tick_font);
    let y = match spec.scale {
        YScale::Linear => y.formatter(|mark, _| format_tick(mark.value, mark.step_size)),
        YScale::Log10 => y.formatter(|mark, _| format_log_tick(mark.value)),
    };
    (x, y)
}

/// Draws one plot of `rec` (title, compact legend, lines, hover readout).
pub fn plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>, spec: PlotSpec<'_, '_>) {
    plot_with_extra_ui(ui, rec, opts, spec, |_| {});
}

fn plot_with_extra_ui(
    ui: &mut egui::Ui,
    rec: &Recording,
    opts: &PlotOptions<'_>,
    spec: PlotSpec<'_, '_>,
    extra: impl FnOnce(&mut PlotUi<'_>),
) {
    let plot_id = ui.make_persistent_id(spec.id);
    let hidden = egui_plot::PlotMemory::load(ui.ctx(), plot_id)
        .map(|m| m.hidden_items)
        .unwrap_or_default();
    let is_hidden = |name: &str| hidden.contains(&ItemId::new(name));
    title_row_ui(ui, opts, &spec, plot_id, &is_hidden);
    let window = time_window(rec, opts);
    let mut plot = Plot::new(spec.id).id(plot_id).height(opts.height);
    if opts.show_legend {
        // Small text, in the order the lines are drawn (W_c2[10] after W_c2[9], not after [1]).
        plot = plot.legend(
            Legend::default()
                .text_style(egui::TextStyle::Small)
                .follow_insertion_order(true),
        );
    }
    // One level of grid lines, at the labelled ticks, in one faint colour (egui_plot's default
    // grid of many fading levels is far more lines for a software rasteriser to draw); the
    // plot's background painted here as a plain rectangle: egui_plot's rounded one (a clip
    // region of its own, a fan of slivers) is far more work than one rectangle. The crosshair
    // is vertical only (time), shared by the linked plots; the readout gives the values.
    let (x_axis, y_axis) = axes(ui, &spec, opts.height);
    let scale = spec.scale;
    let dense = y_label_height(ui);
    let y_spacing = [dense + Y_TICK_GAP, dense];
    let mut plot = plot
        .custom_x_axes(vec![x_axis])
        .custom_y_axes(vec![y_axis])
        .grid_spacing(egui::Rangef::new(GRID_MIN_SPACING, GRID_MIN_SPACING + 1.0))
        .grid_color(ui.visuals().text_color().gamma_multiply(0.12))
        .grid_fade(0.0)
        .x_grid_spacer(|input| {
            linear_marks(
                &input,
                [MIN_X_TICK_SPACING; 2],
                (MAX_X_TICKS, MAX_X_TICK_SPACING),
            )
        })
        .y_grid_spacer(move |input| match scale {
            YScale::Linear => linear_marks(&input, y_spacing, (MAX_Y_TICKS, MAX_Y_TICK_SPACING)),
            YScale::Log10 => log_marks(&input, y_spacing[0]),
        })
        .show_y(false)
        .show_background(false);
    let background = ui.painter().add(egui::Shape::Noop);
    let cursor = cursor_color(ui.visuals());
    if let Some(group) = opts.link_group {
        plot = plot
            .link_axis(group, [true, false])
            .link_cursor(group, [true, false]);
    }
    if let Some((a, b)) = window {
        plot = plot.include_x(a).include_x(b);
    }
    let range = window.map(|w| index_range(rec, w)).unwrap_or(0..0);
    let ghost_range = match (opts.ghost, window) {
        (Some(g), Some(w)) => Some((g, index_range(g, w))),
        _ => None,
    };
    let max = opts.max_points;
    let mut lines: Vec<(Series, Option<Series>)> = spec
        .signals
        .iter()
        .map(|s| {
            let main = decimated_series(rec, range.clone(), max, |x| scale.apply((s.get)(x)));
            let ghost = match (s.ghost_get(), &ghost_range) {
                (Some(f), Some((g, r))) => {
                    Some(decimated_series(g, r.clone(), max, |x| scale.apply(f(x))))
                }
                _ => None,
            };
            (main, ghost)
        })
        .collect();
    // Drop the vertices the plot cannot show: the lines are simplified to within a quarter pixel at
    // an upper bound of the plot's pixels per unit (the whole width and height for the data's own
    // ranges; the plot's axes, margins and extra items only make a unit smaller on screen).
    let (lo, hi) = lines
        .iter()
        .flat_map(|(m, g)| m.iter().chain(g.iter().flatten()))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p[1]), hi.max(p[1]))
        });
    // A log axis spans whole decades around the data: egui_plot widens a flat line's range by
    // tens of decades otherwise (frozen weights at a constant distance).
    if matches!(scale, YScale::Log10) && lo.is_finite() && hi.is_finite() {
        plot = plot
            .include_y(lo.floor())
            .include_y(hi.ceil().max(lo.floor() + 1.0));
    }
    if let Some((t0, t1)) = window {
        let ppp = ui.ctx().pixels_per_point();
        let px_scale = [
            f64::from(ui.available_width() * ppp) / (t1 - t0),
            f64::from(opts.height * ppp) / (hi - lo),
        ];
        for (m, g) in &mut lines {
            *m = simplify_polyline(m, px_scale, 0.25);
            if let Some(g) = g {
                *g = simplify_polyline(g, px_scale, 0.25);
            }
        }
    }
    let resp = plot.show(ui, |plot_ui| {
        for (s, (points, ghost)) in spec.signals.iter().zip(lines) {
            plot_ui.line(
                Line::new(s.name.clone(), points)
                    .color(s.color)
                    .style(s.style),
            );
            if let Some(points) = ghost {
                plot_ui.line(
                    // One legend entry for the whole ghost run.
                    Line::new(GHOST_NAME, points)
                        .color(ghost_color(s.color))
                        .style(LineStyle::dashed_loose()),
                );
            }
        }
        extra(plot_ui);
        if let Some(t) = opts
            .cursor_t
            .filter(|t| t.is_finite())
            .map(|t| quantize_time(t, opts.time_step))
        {
            // Unnamed: no legend entry (the time cursor is not a line to hide).
            plot_ui.vline(VLine::new("", t).color(cursor).width(1.0));
        }
    });
    note_drawn_plot(ui, resp.response.rect.intersect(ui.clip_rect()).height());
    let visuals = ui.visuals();
    ui.painter().set(
        background,
        egui::epaint::RectShape::new(
            resp.response.rect,
            0,
            visuals.extreme_bg_color,
            visuals.widgets.noninteractive.bg_stroke,
            egui::StrokeKind::Inside,
        ),
    );
    if let (Some(pos), Some((t0, t1))) = (resp.response.hover_pos(), window) {
        // The time under the pointer, within the samples the plot draws.
        let t = resp.transform.value_from_position(pos).x.clamp(t0, t1);
        readout_ui(&resp.response, rec, opts, &spec, t, &is_hidden);
    }
}

/// The title and, when the plot has no legend of its own, a compact one: a clickable name per
/// line (in its colour; dimmed while hidden) that hides or shows it, as egui_plot's legend does.
/// Names that do not fit the row are in a "+N" menu.
fn title_row_ui(
    ui: &mut egui::Ui,
    opts: &PlotOptions<'_>,
    spec: &PlotSpec<'_, '_>,
    plot_id: egui::Id,
    is_hidden: &dyn Fn(&str) -> bool,
) {
    if opts.show_legend || spec.signals.is_empty() {
        // One line, cut with an ellipsis in a narrow window (hover shows it whole).
        ui.add(egui::Label::new(RichText::new(spec.title).strong()).truncate());
        return;
    }
    let mut entries: Vec<(String, Color32)> = spec
        .signals
        .iter()
        .map(|s| (s.name.clone(), s.color))
        .collect();
    if opts.ghost.is_some_and(|g| !g.is_empty())
        && spec.signals.iter().any(|s| s.ghost_get().is_some())
    {
        entries.push((GHOST_NAME.to_string(), cursor_color(ui.visuals())));
    }
    let mut toggled = None;
    let width = ui.available_width();
    ui.horizontal(|ui| {
        // Everything stays within the column: the title takes what it needs, less room for the
        // "+N" menu (cut with an ellipsis beyond, hover shows it whole), the names what is left.
        ui.set_max_width(width);
        ui.spacing_mut().item_spacing.x = 6.0;
        let title = RichText::new(spec.title).strong();
        let title_w = egui::WidgetText::from(title.clone())
            .into_galley(
                ui,
                Some(egui::TextWrapMode::Extend),
                f32::INFINITY,
                egui::TextStyle::Body,
            )
            .size()
            .x;
        ui.scope(|ui| {
            ui.set_max_width(title_w.min(width - 40.0).max(0.0));
            ui.add(egui::Label::new(title).truncate());
        });
        let font = egui::TextStyle::Small.resolve(ui.style());
        let mut rest = Vec::new();
        for (i, (name, color)) in entries.iter().enumerate() {
            let w = ui
                .fonts_mut(|f| f.layout_no_wrap(name.clone(), font.clone(), *color))
                .size()
                .x;
            // Room for this name and, unless it is the last, the "+N" menu.
            let reserve = if i + 1 < entries.len() { 34.0 } else { 0.0 };
            if !rest.is_empty() || ui.available_width() < w + reserve + 6.0 {
                rest.push((name, *color));
                continue;
            }
            if legend_entry_ui(ui, name, *color, is_hidden(name)).clicked() {
                toggled = Some(name.clone());
            }
        }
        if !rest.is_empty() {
            ui.menu_button(RichText::new(format!("+{}", rest.len())).small(), |ui| {
                for (name, color) in rest {
                    if legend_entry_ui(ui, name, color, is_hidden(name)).clicked() {
                        toggled = Some(name.clone());
                    }
                }
            })
            .response
            .on_hover_text("more lines: click one to hide or show it");
        }
    });
    if let Some(name) = toggled
        && let Some(mut mem) = egui_plot::PlotMemory::load(ui.ctx(), plot_id)
    {
        let id = ItemId::new(name.as_str());
        if !mem.hidden_items.remove(&id) {
            mem.hidden_items.insert(id);
        }
        mem.store(ui.ctx(), plot_id);
    }
}

/// One clickable legend name, in its line's colour (struck through and dimmed while hidden).
fn legend_entry_ui(ui: &mut egui::Ui, name: &str, color: Color32, hidden: bool) -> egui::Response {
    let text = RichText::new(name).small();
    let text = if hidden {
        text.color(ui.visuals().weak_text_color()).strikethrough()
    } else {
        text.color(color)
    };
    ui.add(
        egui::Label::new(text)
            .sense(egui::Sense::click())
            .selectable(false),
    )
    .on_hover_text(if hidden {
        format!("show {name}")
    } else {
        format!("hide {name}")
    })
}

/// The hover readout beside the pointer: the time and every shown line's value then.
fn readout_ui(
    response: &egui::Response,
    rec: &Recording,
    opts: &PlotOptions<'_>,
    spec: &PlotSpec<'_, '_>,
    t: f64,
    is_hidden: &dyn Fn(&str) -> bool,
) {
    let rows = readout_rows(rec, opts.ghost, &spec.signals, spec.unit, t, is_hidden);
    let sample_t = sample_index_at(rec, t).map(|i| rec.samples[i].t);
    egui::Tooltip::always_open(
        response.ctx.clone(),
        response.layer_id,
        response.id.with("readout"),
        egui::PopupAnchor::Pointer,
    )
    .gap(12.0)
    .show(|ui| {
        ui.label(RichText::new(readout_time_text(sample_t.unwrap_or(t))).strong());
        egui::Grid::new(response.id.with("readout rows"))
            .num_columns(2)
            .spacing([8.0, 0.0])
            .show(ui, |ui| {
                for row in rows {
                    ui.horizontal(|ui| {
                        // A swatch of the line's colour (the bundled fonts have no "●").
                        let (rect, _) =
                            ui.allocate_exact_size(egui::vec2(10.0, 10.0), egui::Sense::hover());
                        ui.painter().rect_filled(rect, 2.0, row.color);
                        ui.label(RichText::new(&row.name).color(row.color));
                    });
                    ui.monospace(readout_value_text(row.value, &row.unit));
                    ui.end_row();
                }
            });
    });
}

/// One linear plot of `rec` whose y axis reads `y_label`, "quantity [unit]".
#[allow(clippy::too_many_arguments)] // one private helper behind the public `*_plot_ui` functions
fn plot_signals(
    ui: &mut egui::Ui,
    id: &str,
    title: &str,
    y_label: &str,
    rec: &Recording,
    opts: &PlotOptions<'_>,
    signals: Vec<Signal<'_>>,
    extra: impl FnOnce(&mut PlotUi<'_>),
) {
    let (quantity, unit) = match y_label.split_once(" [") {
        Some((q, u)) => (q, u.trim_end_matches(']')),
        None => (y_label, ""),
    };
    let spec = PlotSpec {
        id,
        title,
        quantity,
        unit,
        scale: YScale::Linear,
        signals,
    };
    plot_with_extra_ui(ui, rec, opts, spec, extra);
}

/// The time cursor's line on `visuals`' plot background.
pub fn cursor_color(visuals: &egui::Visuals) -> Color32 {
    Color32::from_gray(if visuals.dark_mode { 200 } else { 70 })
}

/// W_c1, all nine position critic weights, with the Riccati-optimal targets dashed.
pub fn position_critic_weights_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let signals = (0..9)
        .map(|k| {
            solid(format!("W_c1[{k}]"), k, move |s: &Sample| {
                s.critics.map_or(f64::NAN, |c| c.w_c1[k])
            })
        })
        .collect();
    let targets = opts.w_c1_optimal;
    plot_signals(
        ui,
        "w_c1",
        "Position critic weights W_c1",
        "weight [-]",
        rec,
        opts,
        signals,
        |plot_ui| {
            if let Some(w) = targets {
                for (k, v) in w.iter().enumerate().filter(|(_, v)| v.is_finite()) {
                    plot_ui.hline(
                        // One legend entry for all nine targets (each in its weight's colour).
                        HLine::new("W_c1* (Riccati, dashed)", *v)
                            .color(color(k))
                            .style(LineStyle::dashed_dense())
                            .width(1.0),
                    );
                }
            }
        },
    );
}

/// W_c2, the selected attitude critic weights ([`PlotOptions::w_c2_indices`]).
pub fn attitude_critic_weights_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let len = if rec.channels.critics {
        ATTITUDE_BASIS_LEN
    } else {
        0
    };
    let signals = opts
        .w_c2_indices
        .iter()
        .copied()
        .filter(|&k| k < len)
        .enumerate()
        .map(|(c, k)| {
            solid(format!("W_c2[{k}]"), c, move |s: &Sample| {
                s.critics.map_or(f64::NAN, |c| c.w_c2[k])
            })
        })
        .collect();
    plot_signals(
        ui,
        "w_c2",
        "Attitude critic weights W_c2",
        "weight [-]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// The distance of the position critic weights to their Riccati-optimal targets,
/// |W_c1 − W_c1*| / |W_c1*| (Euclidean norms), on a log axis: how fast the learning converges
/// (the paper's Fig. 3 read as a rate). The attitude weights W_c2 have no known target (their
/// subsystem has no Riccati solution) and are not drawn.
pub fn critic_weight_distance_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let Some(target) = opts.w_c1_optimal else {
        ui.add(
            egui::Label::new(RichText::new("Distance to the Riccati weights").strong()).truncate(),
        );
        ui.weak("no Riccati target for this controller");
        return;
    };
    let mut signals = vec![
        solid("|W_c1 − W_c1*| / |W_c1*|", 0, move |s: &Sample| {
            s.critics
                .and_then(|c| relative_distance(&c.w_c1, &target))
                .unwrap_or(f64::NAN)
        })
        .unit(""),
    ];
    // W_c2 against the small-angle Riccati weights (0, so not drawn, while it keeps them).
    if let Some(target_2) = opts.w_c2_optimal {
        signals.push(
            solid("|W_c2 − W_c2*| / |W_c2*|", 1, move |s: &Sample| {
                s.critics
                    .and_then(|c| relative_distance(&c.w_c2, &target_2))
                    .unwrap_or(f64::NAN)
            })
            .unit(""),
        );
    }
    let spec = PlotSpec {
        id: "w_c1_distance",
        title: if opts.w_c2_optimal.is_some() {
            "Distance to the Riccati weights |W − W*| / |W*|"
        } else {
            "Distance to the Riccati weights |W_c1 − W_c1*| / |W_c1*|"
        },
        quantity: "distance",
        unit: "",
        scale: YScale::Log10,
        signals,
    };
    plot_ui(ui, rec, opts, spec);
}

const XYZ: [&str; 3] = ["x", "y", "z"];

/// Disturbance force d_p and, with observers, its estimate (eq. 70).
pub fn disturbance_force_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let estimates = rec.channels.observers;
    let mut signals = Vec::new();
    for (k, axis) in XYZ.iter().enumerate() {
        signals.push(solid(format!("d_p,{axis}"), k, move |s: &Sample| s.d_p[k]));
        if estimates {
            signals.push(dotted(
                format!("d_p,{axis} estimate"),
                k,
                move |s: &Sample| s.observers.map_or(f64::NAN, |o| o.d_p_hat[k]),
            ));
        }
    }
    plot_signals(
        ui,
        "d_p",
        if estimates {
            "Disturbance force d_p vs estimate"
        } else {
            "Disturbance force d_p"
        },
        "force [N]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// Disturbance torque d_a and, with observers, its estimate (eq. 83).
pub fn disturbance_torque_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let estimates = rec.channels.observers;
    let mut signals = Vec::new();
    for (k, axis) in XYZ.iter().enumerate() {
        signals.push(solid(format!("d_a,{axis}"), k, move |s: &Sample| s.d_a[k]));
        if estimates {
            signals.push(dotted(
                format!("d_a,{axis} estimate"),
                k,
                move |s: &Sample| s.observers.map_or(f64::NAN, |o| o.d_a_hat[k]),
            ));
        }
    }
    plot_signals(
        ui,
        "d_a",
        if estimates {
            "Disturbance torque d_a vs estimate"
        } else {
            "Disturbance torque d_a"
        },
        "torque [N·m]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// Position P and reference P_d.
pub fn position_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let mut signals = Vec::new();
    for (k, axis) in XYZ.iter().enumerate() {
        signals.push(solid(*axis, k, move |s: &Sample| s.position[k]));
        signals.push(dotted(format!("{axis}_d"), k, move |s: &Sample| {
            s.position_ref[k]
        }));
    }
    plot_signals(
        ui,
        "position",
        "Position P vs reference P_d",
        "position [m]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// Euler angles Theta and references Theta_d, in degrees.
pub fn attitude_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    const NAMES: [&str; 3] = ["φ", "θ", "ψ"];
    let mut signals = Vec::new();
    for (k, name) in NAMES.iter().enumerate() {
        signals.push(solid(*name, k, move |s: &Sample| {
            s.attitude[k].to_degrees()
        }));
        signals.push(dotted(format!("{name}_d"), k, move |s: &Sample| {
            s.attitude_ref[k].to_degrees()
        }));
    }
    plot_signals(
        ui,
        "attitude",
        "Attitude Θ vs reference Θ_d",
        "angle [deg]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// Position-subsystem tracking error e_1 (eq. 73): position [m] and velocity [m/s] parts.
pub fn position_error_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    const NAMES: [&str; 6] = ["e_x", "e_y", "e_z", "e_vx", "e_vy", "e_vz"];
    let signals = (0..6)
        .map(|k| {
            solid(NAMES[k], k, move |s: &Sample| s.e1[k]).unit(if k < 3 { "m" } else { "m/s" })
        })
        .collect();
    plot_signals(
        ui,
        "e1",
        "Position tracking error e_1",
        "error [m, m/s]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// Attitude-subsystem tracking error e_2 (eq. 87): angles [rad] and rates [rad/s].
pub fn attitude_error_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    const NAMES: [&str; 6] = ["e_φ", "e_θ", "e_ψ", "e_p", "e_q", "e_r"];
    let signals = (0..6)
        .map(|k| {
            solid(NAMES[k], k, move |s: &Sample| s.e2[k]).unit(if k < 3 { "rad" } else { "rad/s" })
        })
        .collect();
    plot_signals(
        ui,
        "e2",
        "Attitude tracking error e_2",
        "error [rad, rad/s]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// PWM the four motors receive.
pub fn pwm_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let signals = (0..4)
        .map(|k| solid(format!("u{}", k + 1), k, move |s: &Sample| s.pwm[k]))
        .collect();
    plot_signals(
        ui,
        "pwm",
        "Motor PWM",
        "duty [-]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// HJB residuals e_c (eq. 43) of the position and attitude critics.
pub fn hjb_residual_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let signals = vec![
        solid("e_c position", 0, |s: &Sample| {
            s.critics.map_or(f64::NAN, |c| c.hjb_residual[0])
        }),
        solid("e_c attitude", 1, |s: &Sample| {
            s.critics.map_or(f64::NAN, |c| c.hjb_residual[1])
        }),
    ];
    plot_signals(
        ui,
        "hjb",
        "HJB residual e_c",
        "residual [-]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// The measurement error of the position, measured minus true (sensor noise), in mm.
pub fn measurement_error_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let signals = (0..3)
        .map(|k| {
            solid(
                format!("{} meas. − true", XYZ[k]),
                k,
                move |s: &Sample| {
                    s.measured
                        .map_or(f64::NAN, |m| 1e3 * (m.position[k] - s.position[k]))
                },
            )
        })
        .collect();
    plot_signals(
        ui,
        "measured",
        "Measured − true position",
        "error [mm]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// The wind velocity at the vehicle (world frame).
pub fn wind_plot_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    let signals = (0..3)
        .map(|k| {
            solid(format!("wind {}", XYZ[k]), k, move |s: &Sample| {
                s.wind.map_or(f64::NAN, |w| w[k])
            })
        })
        .collect();
    plot_signals(
        ui,
        "wind",
        "Wind at the vehicle",
        "velocity [m/s]",
        rec,
        opts,
        signals,
        |_| {},
    );
}

/// One plot of the views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotKind {
    /// [`position_plot_ui`].
    Position,
    /// [`attitude_plot_ui`].
    Attitude,
    /// [`position_error_plot_ui`].
    PositionError,
    /// [`attitude_error_plot_ui`].
    AttitudeError,
    /// [`disturbance_force_plot_ui`].
    DisturbanceForce,
    /// [`disturbance_torque_plot_ui`].
    DisturbanceTorque,
    /// [`position_critic_weights_plot_ui`] (critics).
    PositionCriticWeights,
    /// [`attitude_critic_weights_plot_ui`] (critics).
    AttitudeCriticWeights,
    /// [`critic_weight_distance_plot_ui`] (critics).
    CriticWeightDistance,
    /// [`pwm_plot_ui`].
    Pwm,
    /// [`hjb_residual_plot_ui`] (critics).
    HjbResidual,
    /// [`measurement_error_plot_ui`] (measured state).
    MeasurementError,
    /// [`wind_plot_ui`] (wind).
    Wind,
}

impl PlotKind {
    /// Every plot, in the order [`all_plots_ui`] draws them.
    pub const ALL: [PlotKind; 13] = [
        PlotKind::Position,
        PlotKind::Attitude,
        PlotKind::PositionError,
        PlotKind::AttitudeError,
        PlotKind::DisturbanceForce,
        PlotKind::DisturbanceTorque,
        PlotKind::Wind,
        PlotKind::MeasurementError,
        PlotKind::PositionCriticWeights,
        PlotKind::CriticWeightDistance,
        PlotKind::AttitudeCriticWeights,
        PlotKind::Pwm,
        PlotKind::HjbResidual,
    ];

    /// Whether a recording with `channels` has what this plot shows.
    pub fn is_shown(self, channels: &Channels) -> bool {
        match self {
            PlotKind::PositionCriticWeights
            | PlotKind::AttitudeCriticWeights
            | PlotKind::CriticWeightDistance
            | PlotKind::HjbResidual => channels.critics,
            PlotKind::MeasurementError => channels.measured,
            PlotKind::Wind => channels.wind,
            _ => true,
        }
    }

    /// Draws the plot.
    pub fn ui(self, ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
        let f: fn(&mut egui::Ui, &Recording, &PlotOptions<'_>) = match self {
            PlotKind::Position => position_plot_ui,
            PlotKind::Attitude => attitude_plot_ui,
            PlotKind::PositionError => position_error_plot_ui,
            PlotKind::AttitudeError => attitude_error_plot_ui,
            PlotKind::DisturbanceForce => disturbance_force_plot_ui,
            PlotKind::DisturbanceTorque => disturbance_torque_plot_ui,
            PlotKind::PositionCriticWeights => position_critic_weights_plot_ui,
            PlotKind::AttitudeCriticWeights => attitude_critic_weights_plot_ui,
            PlotKind::CriticWeightDistance => critic_weight_distance_plot_ui,
            PlotKind::Pwm => pwm_plot_ui,
            PlotKind::HjbResidual => hjb_residual_plot_ui,
            PlotKind::MeasurementError => measurement_error_plot_ui,
            PlotKind::Wind => wind_plot_ui,
        };
        f(ui, rec, opts);
    }
}

/// The plots of `kinds` that a recording with `channels` shows, two per row.
pub fn plot_rows(kinds: &[PlotKind], channels: &Channels) -> Vec<Vec<PlotKind>> {
    let shown: Vec<PlotKind> = kinds
        .iter()
        .copied()
        .filter(|k| k.is_shown(channels))
        .collect();
    shown.chunks(2).map(<[PlotKind]>::to_vec).collect()
}

/// Draws rows of plots in two columns (a row of one plot leaves the second empty).
pub fn plot_rows_ui(
    ui: &mut egui::Ui,
    rows: &[Vec<PlotKind>],
    rec: &Recording,
    opts: &PlotOptions<'_>,
) {
    for row in rows {
        ui.columns(2, |cols| {
            for (col, kind) in cols.iter_mut().zip(row) {
                kind.ui(col, rec, opts);
            }
        });
    }
}

/// Every plot the recording has, two per row.
pub fn all_plots_ui(ui: &mut egui::Ui, rec: &Recording, opts: &PlotOptions<'_>) {
    plot_rows_ui(ui, &plot_rows(&PlotKind::ALL, &rec.channels), rec, opts);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(n: usize) -> Recording {
        Recording::from_samples(
            (0..n)
                .map(|i| Sample {
                    t: i as f64 * 0.001,
                    position: [((i % 100) as f64).sin(), 0.0, 0.0],
                    ..Default::default()
                })
                .collect(),
        )
    }

    #[test]
    fn plots_of_absent_channels_are_left_out() {
        let pd = Channels::NONE;
        let rows = plot_rows(&PlotKind::ALL, &pd);
        let shown: Vec<PlotKind> = rows.concat();
        for hidden in [
            PlotKind::PositionCriticWeights,
            PlotKind::AttitudeCriticWeights,
            PlotKind::CriticWeightDistance,
            PlotKind::HjbResidual,
            PlotKind::MeasurementError,
            PlotKind::Wind,
        ] {
            assert!(!shown.contains(&hidden), "{hidden:?}");
        }
        assert!(shown.contains(&PlotKind::Pwm) && shown.contains(&PlotKind::Position));
        assert!(rows.iter().all(|r| !r.is_empty() && r.len() <= 2));
        let adp = Channels {
            critics: true,
            observers: true,
            ..Channels::NONE
        };
        assert!(
            plot_rows(&PlotKind::ALL, &adp)
                .concat()
                .contains(&PlotKind::HjbResidual)
        );
        let all = Channels {
            measured: true,
            wind: true,
            ..adp
        };
        assert_eq!(
            plot_rows(&PlotKind::ALL, &all).concat(),
            PlotKind::ALL.to_vec()
        );
    }

    #[test]
    fn a_playing_plot_advances_its_time_axis_in_whole_steps() {
        // 10 s at 1 ms; a 5 s window; steps of 50 ms (a pixel of a 100 px plot).
        let rec = rec(10_001);
        let window = |cursor: f64, step: Option<f64>| {
            let opts = PlotOptions {
                window_s: Some(5.0),
                cursor_t: Some(cursor),
                time_step: step,
                ..Default::default()
            };
            time_window(&rec, &opts).expect("a window")
        };
        let (a, b) = window(7.012, Some(0.05));
        assert!((b - 7.0).abs() < 1e-9 && (a - 2.0).abs() < 1e-9, "{a}..{b}");
        // The same picture (the same samples too) until the next step...
        for cursor in [7.0, 7.03, 7.0499] {
            let w = window(cursor, Some(0.05));
            assert_eq!(w, (a, b), "at {cursor}");
            assert_eq!(index_range(&rec, w), index_range(&rec, (a, b)));
        }
        // ...then one step on; without a step, the exact cursor.
        let (_, next) = window(7.051, Some(0.05));
        assert!((next - 7.05).abs() < 1e-9, "{next}");
        let (a, b) = window(7.012, None);
        assert!((a - 2.012).abs() < 1e-12 && b == 7.012, "{a}..{b}");
        // Never before the first sample.
        assert_eq!(window(0.01, Some(0.05)).1, 0.0);
    }

    #[test]
    fn simplification_stays_within_tolerance_and_keeps_corners() {
        // A sine sampled finely, on a 200 x 100 px screen.
        let pts: Vec<[f64; 2]> = (0..=1000)
            .map(|i| {
                let t = f64::from(i) * 0.01;
                [t, t.sin()]
            })
            .collect();
        let scale = [200.0 / 10.0, 100.0 / 2.0];
        let simple = simplify_polyline(&pts, scale, 0.25);
        assert!(simple.len() < pts.len() / 5, "{} points kept", simple.len());
        assert_eq!(simple.first(), pts.first());
        assert_eq!(simple.last(), pts.last());
        // Every original point lies within the tolerance (on screen) of the simplified segment
        // that spans it.
        let px = |p: [f64; 2]| [p[0] * scale[0], p[1] * scale[1]];
        for p in &pts {
            let k = simple
                .partition_point(|q| q[0] <= p[0])
                .clamp(1, simple.len() - 1);
            let (a, b, q) = (px(simple[k - 1]), px(simple[k]), px(*p));
            let d = [b[0] - a[0], b[1] - a[1]];
            let cross = d[0] * (q[1] - a[1]) - d[1] * (q[0] - a[0]);
            let dist = cross.abs() / (d[0] * d[0] + d[1] * d[1]).sqrt();
            assert!(dist <= 0.25 + 1e-9, "{dist} px off at t = {}", p[0]);
        }
        // A spike survives.
        let mut spiky = pts.clone();
        spiky[500][1] += 0.5;
        assert!(simplify_polyline(&spiky, scale, 0.25).contains(&spiky[500]));
    }

    #[test]
    fn flat_runs_keep_only_their_ends() {
        let pts = vec![
            [0.0, 1.0],
            [1.0, 1.0],
            [2.0, 1.0],
            [3.0, 2.0],
            [4.0, 2.0],
            [5.0, 2.0],
        ];
        assert_eq!(
            drop_flat_interiors(pts),
            vec![[0.0, 1.0], [2.0, 1.0], [3.0, 2.0], [5.0, 2.0]]
        );
        let short = vec![[0.0, 1.0], [1.0, 1.0]];
        assert_eq!(drop_flat_interiors(short.clone()), short);
    }

    #[test]
    fn decimation_is_bounded_and_keeps_extremes() {
        let r = rec(1_000_000);
        let pts = decimated_series(&r, 0..r.len(), 2000, |s| s.position[0]);
        assert!(pts.len() <= 2000, "{}", pts.len());
        let max = pts.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        let true_max = r
            .samples
            .iter()
            .map(|s| s.position[0])
            .fold(f64::MIN, f64::max);
        assert_eq!(max, true_max);
        assert!(pts.windows(2).all(|w| w[0][0] <= w[1][0]));
    }

    #[test]
    fn window_ends_at_cursor() {
        let r = rec(10_001);
        let opts = PlotOptions {
            window_s: Some(2.0),
            cursor_t: Some(5.0),
            ..Default::default()
        };
        let (a, b) = time_window(&r, &opts).expect("non-empty");
        assert!((a - 3.0).abs() < 1e-9 && (b - 5.0).abs() < 1e-9);
        let range = index_range(&r, (a, b));
        assert_eq!(range, 3000..5001);
        assert_eq!(time_window(&Recording::default(), &opts), None);
    }

    /// A recording with samples at uneven times and critic weights.
    fn uneven() -> Recording {
        let times = [0.0, 0.1, 0.25, 0.3, 0.7, 1.0, 1.6];
        Recording::from_samples(
            times
                .iter()
                .enumerate()
                .map(|(i, &t)| Sample {
                    t,
                    position: [i as f64, -2.0 * i as f64, t * t],
                    ..Default::default()
                })
                .collect(),
        )
    }

    #[test]
    fn the_readout_reads_each_line_at_the_last_sample_at_or_before_the_time() {
        let rec = uneven();
        let ghost = Recording::from_samples(
            (0..20)
                .map(|i| Sample {
                    t: f64::from(i) * 0.09,
                    position: [100.0 + f64::from(i), 0.0, 0.0],
                    ..Default::default()
                })
                .collect(),
        );
        let signals = vec![
            solid("x", 0, |s: &Sample| s.position[0]),
            dotted("y", 1, |s: &Sample| s.position[1]).unit("mm"),
            solid("z", 2, |s: &Sample| s.position[2]),
        ];
        // The sample at or before t, found here by a scan from the end.
        let at = |r: &Recording, t: f64| r.samples.iter().rev().find(|s| s.t <= t).copied();
        for t in [0.0, 0.05, 0.1, 0.2499, 0.25, 0.69, 0.7, 1.59, 1.6, 5.0] {
            let rows = readout_rows(&rec, Some(&ghost), &signals, "m", t, &|n| n == "z");
            let s = at(&rec, t).expect("a sample");
            let g = at(&ghost, t).expect("a ghost sample");
            let names: Vec<&str> = rows.iter().map(|r| r.name.as_str()).collect();
            // z is hidden; y is dotted, so the ghost run does not draw it.
            assert_eq!(names, ["x", "x (ghost run)", "y"], "at {t}");
            assert_eq!(rows[0].value, Some(s.position[0]), "x at {t}");
            assert_eq!(rows[1].value, Some(g.position[0]), "ghost x at {t}");
            assert_eq!(rows[2].value, Some(s.position[1]), "y at {t}");
            assert_eq!((rows[0].unit.as_str(), rows[2].unit.as_str()), ("m", "mm"));
            assert_eq!(rows[0].color, color(0));
            assert_eq!(
                sample_index_at(&rec, t).map(|i| rec.samples[i].t),
                Some(s.t)
            );
        }
        // Before the first sample there is no value; hiding the ghost run drops its rows.
        let rows = readout_rows(&rec, None, &signals, "m", -0.1, &|_| false);
        assert!(rows.iter().all(|r| r.value.is_none()) && rows.len() == 3);
        let rows = readout_rows(&rec, Some(&ghost), &signals, "m", 0.5, &|n| n == GHOST_NAME);
        assert_eq!(rows.len(), 3);
    }

    #[test]
    fn the_weight_distance_is_relative_to_the_targets_norm_and_reads_in_powers_of_ten() {
        // |W*| = |(3, 4, 0, ...)| = 5; W differs by (0.03, -0.04): |W - W*| = 0.05, ratio 0.01.
        let mut target = [0.0; 9];
        target[0] = 3.0;
        target[1] = 4.0;
        let mut w = target;
        w[0] += 0.03;
        w[1] -= 0.04;
        let d = relative_distance(&w, &target).expect("defined");
        assert!((d - 0.01).abs() < 1e-12, "{d}");
        assert_eq!(relative_distance(&target, &target), Some(0.0));
        assert_eq!(relative_distance(&w, &[0.0; 9]), None, "no zero target");
        // The log axis: log10(0.01) = -2 reads "1e-2"; 0 is left out.
        assert!((YScale::Log10.apply(d) + 2.0).abs() < 1e-12);
        assert!(YScale::Log10.apply(0.0).is_nan() && YScale::Log10.apply(-1.0).is_nan());
        assert_eq!(format_log_tick(-2.0), "1e-2");
        assert_eq!(format_log_tick(0.0), "1e0");
        assert_eq!(format_log_tick(2f64.log10() - 3.0), "2e-3");
        assert_eq!(format_log_tick(5f64.log10() + 1.0), "5e1");
    }

    #[test]
    fn a_short_plot_labels_at_least_three_y_ticks_and_none_too_close() {
        // A 120-point plot keeps about 90 points for its data; spans of all magnitudes and
        // offsets.
        for extent in [90.0, 150.0, 400.0] {
            for span in [1e-6, 3.3e-4, 0.07, 0.9, 1.0, 2.6, 13.0, 99.0, 4.4e5] {
                for offset in [-0.37, 0.0, 0.5, 12.3] {
                    let lo = offset * span;
                    let hi = lo + span;
                    let spacing = [15.0, 12.0];
                    let step = tick_step(lo, hi, extent, spacing, (6.0, 50.0));
                    let px = step / span * extent;
                    let n = marks_in(step, lo, hi);
                    assert!(n >= 3, "{n} ticks on {lo}..{hi} over {extent} pt");
                    assert!(px >= 12.0 - 1e-9, "{px} pt apart on {lo}..{hi}");
                    // Not crowded: at most a tick per 25 points (half the 50 asked for) or
                    // twice the six intervals asked for.
                    assert!(
                        (n - 1) as f64 <= (extent / 25.0).max(12.0),
                        "{n} ticks on {lo}..{hi} over {extent} pt"
                    );
                }
            }
        }
        assert_eq!(format_tick(2.5, 2.5), "2.5");
        assert_eq!(format_tick(0.75, 0.25), "0.75");
        assert_eq!(format_tick(-0.0, 0.5), "0.0");
        assert_eq!(format_tick(40.0, 10.0), "40");
        assert_eq!(format_tick(2e-4, 1e-4), "2e-4");
    }
}
