//! Charts for noise sweeps and training runs, each written as an SVG (for documents) and a PNG (for a
//! quick look), both 1000×600.
//!
//! Drawing is done by `plotters`. PNG text is rasterised with DejaVu Sans, embedded in the binary
//! through the `dejavu` crate and plotters' `ab_glyph` font backend, so charts render the same on
//! a fresh machine that has no system fonts. SVG text names the generic `sans-serif` family and is
//! rendered by whatever views the file.
//!
//! Both images are rendered in memory first and then written under a temporary name in the target
//! directory and renamed into place, so a crash never leaves a half-written plot behind.
//!
//! The inputs are taken as they come from experiments: non-finite values are skipped (a non-finite
//! `y` leaves a gap in its line), empty series draw nothing but keep their legend entry, a single
//! point or all-equal values get a padded axis range, and more series than palette colours cycle the
//! colours with a different marker shape per cycle.

// Axis scales and marker shapes are pixels, not results: std's float maths is fine here (see clippy.toml).
#![allow(clippy::disallowed_methods)]
use std::ffi::OsString;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::OnceLock;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::error::{CliError, Result};

/// Width of both images, in pixels.
pub const WIDTH: u32 = 1000;
/// Height of both images, in pixels.
pub const HEIGHT: u32 = 600;

/// One point of a [`Series`]: `(x, y)` with an optional 95 % interval `(lo, hi)` for `y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Abscissa, in data units (the symlog transform is the chart's, not the point's).
    pub x: f64,
    /// Ordinate.
    pub y: f64,
    /// The interval around `y`, drawn as error bars (few points) or a shaded band (many points).
    /// Ignored unless both ends are finite; the ends may come in either order.
    pub interval: Option<(f64, f64)>,
}

impl Point {
    /// A point without an interval.
    pub fn new(x: f64, y: f64) -> Self {
        Point { x, y, interval: None }
    }

    /// A point with the interval `lo..=hi` around `y`.
    pub fn with_interval(x: f64, y: f64, lo: f64, hi: f64) -> Self {
        Point { x, y, interval: Some((lo, hi)) }
    }
}

/// One line of a chart. Its points are drawn in order of `x` (they need not come sorted).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// The legend entry; an empty name leaves the series out of the legend.
    pub name: String,
    /// The points, in any order.
    pub points: Vec<Point>,
}

impl Series {
    /// A named series.
    pub fn new(name: impl Into<String>, points: Vec<Point>) -> Self {
        Series { name: name.into(), points }
    }
}

/// What [`line_chart`] draws.
#[derive(Debug, Clone, Copy)]
pub struct Chart<'a> {
    /// Heading above the plot area.
    pub title: &'a str,
    /// Label of the x axis.
    pub x_label: &'a str,
    /// Label of the y axis.
    pub y_label: &'a str,
    /// The lines, one legend entry each.
    pub series: &'a [Series],
    /// Use a symmetric-log x axis: `x ↦ sign(x)·log10(1 + |x|/c)`, with `c` the smallest non-zero
    /// `|x|` in the data. Unlike a log axis it still shows `x = 0` (the noiseless end of a sweep),
    /// and above `c` it is close to logarithmic, so a grid such as 0, 0.001, 0.003, 0.01, 0.03, 0.1
    /// comes out roughly evenly spaced. Ticks sit at the data's own x values (thinned where they
    /// would overlap; at decades when there are more than 15 distinct values), labelled in data units.
    pub x_log: bool,
    /// Fixed y range `(lo, hi)` with `lo < hi`; `None` fits the data. Lines, bands and bars that
    /// leave a fixed range are clipped at its edges.
    pub y_range: Option<(f64, f64)>,
}

/// Draws `chart` as a line chart with a marker at each point (unless a series has more than
/// [`MAX_MARKERS`] points) and its intervals as error bars or bands, and writes `<stem>.svg` and
/// `<stem>.png`.
///
/// `stem` is a path without extension; a trailing `.svg` or `.png` is dropped, any other dot is kept
/// (so `sweep-p0.01` gives `sweep-p0.01.svg`). Missing parent directories are created.
///
/// Fails on an empty or non-finite `y_range`, or when a file cannot be written.
pub fn line_chart(stem: &Path, chart: &Chart) -> Result<()> {
    if let Some((lo, hi)) = chart.y_range {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            crate::bail!("plot y range {lo}..{hi} is not allowed: it needs finite ends with lo < hi");
        }
    }
    let lines = chart
        .series
        .iter()
        .enumerate()
        .map(|(i, series)| {
            // A point without a finite x has no place on the axis, so it is dropped; a non-finite
            // y is kept, so the line shows a gap there.
            let mut points: Vec<&Point> = series.points.iter().filter(|p| p.x.is_finite()).collect();
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            let (colour, marker) = series_style(i);
            Line {
                points: points.iter().map(|p| (p.x, p.y)).collect(),
                intervals: points.iter().map(|p| finite_interval(p.interval)).collect(),
                colour,
                alpha: 1.0,
                width: 2,
                marker: (points.len() <= MAX_MARKERS).then_some(marker),
                label: (!series.name.is_empty()).then(|| series.name.clone()),
            }
        })
        .collect();
    render(
        stem,
        &Figure {
            title: chart.title,
            x_label: chart.x_label,
            y_label: chart.y_label,
            x_log: chart.x_log,
            y_range: chart.y_range,
            lines,
        },
    )
}

/// Draws learning curves and writes `<stem>.svg` and `<stem>.png` (see [`line_chart`] for `stem`).
///
/// Each run is `(name, episode returns)` and gets one colour: its raw returns as a faint line and
/// their moving average over `window` episodes as a bold line with a legend entry. Several runs
/// (e.g. seeds) share one chart. The x axis counts episodes from 1; the average at episode `i` is
/// the mean of episodes `i − window + 1 ..= i`, so it starts at episode `window` (a `window` of 0
/// counts as 1, and a run shorter than `window` gets a single average over the whole run).
/// Non-finite returns are left out of the averages and leave a gap in the raw line.
pub fn learning_curves(stem: &Path, title: &str, runs: &[(String, Vec<f64>)], window: usize) -> Result<()> {
    let window = window.max(1);
    // All raw lines come first so every bold average is drawn on top of every faint line.
    let raw = runs.iter().enumerate().map(|(i, (_, returns))| Line {
        points: returns.iter().enumerate().map(|(e, &r)| ((e + 1) as f64, r)).collect(),
        intervals: Vec::new(),
        colour: series_style(i).0,
        alpha: 0.25,
        width: 1,
        marker: None,
        label: None,
    });
    let averages = runs.iter().enumerate().map(|(i, (name, returns))| Line {
        points: moving_average(returns, window),
        intervals: Vec::new(),
        colour: series_style(i).0,
        alpha: 1.0,
        width: 3,
        marker: None,
        label: Some(name.clone()),
    });
    let x_label = format!("episode (bold: mean of the last {window} episodes)");
    render(
        stem,
        &Figure {
            title,
            x_label: &x_label,
            y_label: "episode return",
            x_log: false,
            y_range: None,
            lines: raw.chain(averages).collect(),
        },
    )
}

/// Series with more points than this are drawn without point markers, which would blur into a
/// thick line.
pub const MAX_MARKERS: usize = 60;

/// Intervals of a series with at most this many are drawn as error bars, more as a band: dense
/// bars overlap into an unreadable comb.
const MAX_ERROR_BARS: usize = 25;

/// The font family every text uses; [`ensure_fonts`] registers the embedded DejaVu Sans under it.
const FONT: &str = "sans-serif";

/// The title's font size in pixels, and the least it shrinks to for a long title.
const CAPTION: u32 = 26;
const MIN_CAPTION: u32 = 12;

/// Matplotlib's `tab10` palette: ten colours chosen to be told apart, familiar from ML plots.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// Point marker shapes, one per trip around [`PALETTE`], so series 0 and 10 still differ.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Marker {
    Circle,
    Square,
    Triangle,
    Diamond,
}

const MARKERS: [Marker; 4] = [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Diamond];

/// Colour and marker of the `i`-th series.
fn series_style(i: usize) -> (RGBColor, Marker) {
    (PALETTE[i % PALETTE.len()], MARKERS[(i / PALETTE.len()) % MARKERS.len()])
}

/// The interval if both ends are finite, ordered `(lo, hi)`.
fn finite_interval(interval: Option<(f64, f64)>) -> Option<(f64, f64)> {
    let (a, b) = interval?;
    (a.is_finite() && b.is_finite()).then(|| (a.min(b), a.max(b)))
}

/// Trailing moving average `(episode, mean)` over full windows of `window` episodes (clamped to the
/// run's length), counting only finite returns; a window without any is NaN, i.e. a gap.
fn moving_average(returns: &[f64], window: usize) -> Vec<(f64, f64)> {
    let window = window.clamp(1, returns.len().max(1));
    let mut out = Vec::with_capacity(returns.len().saturating_sub(window - 1));
    // A running sum keeps this O(n); non-finite values stay out of it, since one infinity would
    // otherwise poison every later window (inf − inf = NaN).
    let (mut sum, mut count) = (0.0, 0usize);
    for (i, &r) in returns.iter().enumerate() {
        if r.is_finite() {
            sum += r;
            count += 1;
        }
        if i >= window {
            let old = returns[i - window];
            if old.is_finite() {
                sum -= old;
                count -= 1;
            }
        }
        if i + 1 >= window {
            let mean = if count > 0 { sum / count as f64 } else { f64::NAN };
            out.push(((i + 1) as f64, mean));
        }
    }
    out
}

/// A backend-independent description of one chart, shared by [`line_chart`] and [`learning_curves`].
struct Figure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    x_log: bool,
    y_range: Option<(f64, f64)>,
    /// Drawn in order, later lines on top.
    lines: Vec<Line>,
}

/// One polyline of a [`Figure`], in data coordinates.
struct Line {
    /// Finite x, sorted; a non-finite y breaks the line.
    points: Vec<(f64, f64)>,
    /// Either empty or one entry per point.
    intervals: Vec<Option<(f64, f64)>>,
    colour: RGBColor,
    alpha: f64,
    width: u32,
    marker: Option<Marker>,
    label: Option<String>,
}

/// How x data values map onto the axis.
#[derive(Debug, Clone, Copy)]
enum XScale {
    Linear,
    /// `sign(x)·log10(1 + |x|/c)`.
    SymLog {
        c: f64,
    },
}

impl XScale {
    fn forward(self, x: f64) -> f64 {
        match self {
            XScale::Linear => x,
            XScale::SymLog { c } => x.signum() * (x.abs() / c).ln_1p() / std::f64::consts::LN_10,
        }
    }
}

/// Corner for the legend.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Corner {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Corner {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

/// The axis ranges, ticks and legend corner of a [`Figure`]: everything that depends on the data but
/// not on the backend, computed once for both images.
struct Frame {
    scale: XScale,
    /// x range in axis (transformed) units.
    x: (f64, f64),
    y: (f64, f64),
    /// Tick positions (axis units) with their labels (data units).
    x_ticks: Vec<(f64, String)>,
    y_ticks: Vec<(f64, String)>,
    legend: Corner,
    /// Nothing finite to draw, so the chart says so instead of showing bare axes.
    empty: bool,
}

impl Frame {
    fn new(fig: &Figure) -> Frame {
        // Only what will be drawn decides the ranges: points with a finite y, and finite intervals.
        let drawn = || {
            fig.lines.iter().flat_map(|line| {
                line.points.iter().enumerate().flat_map(move |(i, &(x, y))| {
                    let interval = line.intervals.get(i).copied().flatten();
                    [Some(y), interval.map(|iv| iv.0), interval.map(|iv| iv.1)]
                        .into_iter()
                        .flatten()
                        .filter(|v| v.is_finite())
                        .map(move |v| (x, v))
                })
            })
        };
        let mut xs: Vec<f64> = drawn().map(|(x, _)| x).collect();
        xs.sort_by(f64::total_cmp);
        xs.dedup();

        let scale = if fig.x_log {
            let c = xs.iter().map(|x| x.abs()).filter(|&a| a > 0.0).fold(f64::INFINITY, f64::min);
            XScale::SymLog { c: if c.is_finite() { c } else { 1.0 } }
        } else {
            XScale::Linear
        };
        let ts: Vec<f64> = xs.iter().map(|&x| scale.forward(x)).collect();
        let x = padded_range(ts.iter().copied(), 0.02);
        let y = match fig.y_range {
            Some(range) => range,
            None => padded_range(drawn().map(|(_, y)| y), 0.05),
        };
        let x_ticks = match scale {
            XScale::Linear => linear_ticks(x, 10),
            XScale::SymLog { .. } => symlog_ticks(&xs, scale, x),
        };
        let empty = drawn().next().is_none();
        let mut frame = Frame { scale, x, y, x_ticks, y_ticks: linear_ticks(y, 8), legend: Corner::UpperLeft, empty };
        frame.legend = best_corner(fig, &frame);
        frame
    }

    /// The visible region in axis units.
    fn rect(&self) -> Rect {
        Rect { x0: self.x.0, x1: self.x.1, y0: self.y.0, y1: self.y.1 }
    }
}

/// `(min, max)` of `values` widened by `pad` of the span on each side, so markers at the ends are not
/// cut by the axes. A zero span (one point, or all equal) is widened by 10 % of the value (or ±1
/// around 0), and no values at all give `(0, 1)`.
fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    // Relative test: a span lost in rounding (1e9 vs 1e9 + 1e-7) is as flat as a zero one.
    if span <= 1e-12 * lo.abs().max(hi.abs()) {
        let half = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return (lo - half, hi + half);
    }
    (lo - pad * span, hi + pad * span)
}

/// About `n` round-numbered ticks across `range`, labelled with as many decimals as they need.
fn linear_ticks(range: (f64, f64), n: usize) -> Vec<(f64, String)> {
    let mut ticks = RangedCoordf64::from(range.0..range.1).key_points(n);
    if ticks.is_empty() {
        ticks = vec![range.0, range.1];
    }
    let labels = format_together(&ticks);
    ticks.into_iter().zip(labels).collect()
}

/// Ticks of a symlog axis at the data's x values, or at 0 and the decades when there are too many
/// of them, dropping ticks that would crowd the previous one.
fn symlog_ticks(xs: &[f64], scale: XScale, range: (f64, f64)) -> Vec<(f64, String)> {
    const MAX_DATA_TICKS: usize = 15;
    let lo = xs.first().copied().unwrap_or(0.0);
    let hi = xs.last().copied().unwrap_or(0.0);
    let mut candidates: Vec<f64> = xs.to_vec();
    if xs.len() > MAX_DATA_TICKS {
        let top = lo.abs().max(hi.abs()).log10().ceil() as i32;
        let mut decades = vec![0.0];
        for k in top.saturating_sub(12)..=top {
            let d = 10f64.powi(k);
            decades.extend([-d, d]);
        }
        decades.retain(|&d| d >= lo && d <= hi);
        decades.sort_by(f64::total_cmp);
        if decades.len() >= 2 {
            candidates = decades;
        }
    }
    // Labels of 15 px type need about a twentieth of the 1000 px axis each.
    let min_gap = (range.1 - range.0) / 20.0;
    let mut ticks: Vec<(f64, String)> = Vec::new();
    for x in candidates {
        let t = scale.forward(x);
        if ticks.last().is_none_or(|&(last, _)| t - last >= min_gap) {
            ticks.push((t, format_value(x)));
        }
    }
    if ticks.is_empty() {
        ticks = linear_ticks(range, 5);
    }
    ticks
}

/// Labels for ticks that share one format: the fewest decimals (or significant digits in scientific
/// notation, for very large or small values) that tell every tick apart and round-trip to it.
fn format_together(values: &[f64]) -> Vec<String> {
    let max = values.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let gap = values.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|&g| g > 0.0).fold(f64::INFINITY, f64::min);
    let tolerance = if gap.is_finite() { gap * 1e-3 } else { max * 1e-9 };
    format_with_tolerance(values, max, tolerance)
}

/// A single value's shortest label up to about six significant digits.
fn format_value(v: f64) -> String {
    format_with_tolerance(&[v], v.abs(), v.abs() * 1e-6).pop().unwrap_or_default()
}

fn format_with_tolerance(values: &[f64], max: f64, tolerance: f64) -> Vec<String> {
    let scientific = max >= 1e6 || (max > 0.0 && max < 1e-3);
    let format = |v: f64, digits: usize| {
        let s = if scientific { format!("{v:.digits$e}") } else { format!("{v:.digits$}") };
        // "-0.00" for a tick at -1e-17 reads as a bug; every zero is "0".
        if s.parse::<f64>() == Ok(0.0) {
            "0".to_string()
        } else {
            s
        }
    };
    let fits = |digits: usize| {
        values.iter().all(|&v| format(v, digits).parse::<f64>().is_ok_and(|p| (p - v).abs() <= tolerance))
    };
    let digits = (0..=10).find(|&d| fits(d)).unwrap_or(10);
    values.iter().map(|&v| format(v, digits)).collect()
}

/// The label of the tick nearest to `t`. Plotters hands the formatter back the tick positions it
/// was given, so this is an exact lookup in practice.
fn tick_label(ticks: &[(f64, String)], t: f64) -> String {
    ticks
        .iter()
        .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        .map(|(_, label)| label.clone())
        .unwrap_or_default()
}

/// The legend corner that covers the fewest drawn samples, preferring upper-left, then upper-right,
/// lower-left, lower-right on ties. The legend's size is estimated from the label lengths.
fn best_corner(fig: &Figure, frame: &Frame) -> Corner {
    let labels: Vec<&str> = fig.lines.iter().filter_map(|l| l.label.as_deref()).collect();
    if labels.is_empty() {
        return Corner::UpperLeft;
    }
    // Approximate plotting area and legend box in pixels (DejaVu Sans at 16 px averages ≈ 9 px
    // per character; each entry is ≈ 20 px tall), as fractions of the plotting area.
    let (plot_w, plot_h) = (WIDTH as f64 - 125.0, HEIGHT as f64 - 135.0);
    let longest = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0) as f64;
    let w = ((longest * 9.0 + 70.0) / plot_w).min(1.0);
    let h = ((labels.len() as f64 * 20.0 + 30.0) / plot_h).min(1.0);
    let boxes = [
        (Corner::UpperLeft, (0.0, w), (1.0 - h, 1.0)),
        (Corner::UpperRight, (1.0 - w, 1.0), (1.0 - h, 1.0)),
        (Corner::LowerLeft, (0.0, w), (0.0, h)),
        (Corner::LowerRight, (1.0 - w, 1.0), (0.0, h)),
    ];
    let mut counts = [0usize; 4];
    let (sx, sy) = (frame.x.1 - frame.x.0, frame.y.1 - frame.y.0);
    let mut count = |t: f64, y: f64| {
        let (u, v) = ((t - frame.x.0) / sx, (y - frame.y.0) / sy);
        for (n, (_, (u0, u1), (v0, v1))) in counts.iter_mut().zip(&boxes) {
            if u >= *u0 && u <= *u1 && v >= *v0 && v <= *v1 {
                *n += 1;
            }
        }
    };
    for line in &fig.lines {
        let pts: Vec<(f64, f64)> = line.points.iter().map(|&(x, y)| (frame.scale.forward(x), y)).collect();
        // Sample along segments too: a sparse sweep's line can cross a corner between its points.
        let per_segment = (400 / pts.len().max(1)).clamp(1, 20);
        for pair in pts.windows(2) {
            let ((t0, y0), (t1, y1)) = (pair[0], pair[1]);
            if y0.is_finite() && y1.is_finite() {
                for k in 0..per_segment {
                    let f = k as f64 / per_segment as f64;
                    count(t0 + f * (t1 - t0), y0 + f * (y1 - y0));
                }
            }
        }
        for (i, &(t, y)) in pts.iter().enumerate() {
            count(t, y);
            if let Some(Some((lo, hi))) = line.intervals.get(i) {
                count(t, *lo);
                count(t, *hi);
            }
        }
    }
    let best = (0..4).min_by_key(|&i| (counts[i], i)).unwrap_or(0);
    boxes[best].0
}

/// An axis-aligned rectangle in axis units.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Rect {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

/// The part of segment `a`–`b` inside `r` (Liang–Barsky), or `None`. An end that is inside comes
/// back bit-identical, which lets [`clip_polyline`] rejoin consecutive segments.
fn clip_segment(a: (f64, f64), b: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - r.x0), (dx, r.x1 - a.0), (-dy, a.1 - r.y0), (dy, r.y1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// The visible polylines of `points` within `r`: plotters does not clip to the plotting area, so
/// without this a fixed y range would let lines run over the axes and title. Non-finite points
/// split the line.
fn clip_polyline(points: &[(f64, f64)], r: &Rect) -> Vec<Vec<(f64, f64)>> {
    let finite = |p: (f64, f64)| p.0.is_finite() && p.1.is_finite();
    let mut out: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut current: Vec<(f64, f64)> = Vec::new();
    for pair in points.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let clipped = if finite(a) && finite(b) { clip_segment(a, b, r) } else { None };
        match clipped {
            Some((ca, cb)) if current.last() == Some(&ca) => current.push(cb),
            Some((ca, cb)) => {
                if current.len() > 1 {
                    out.push(std::mem::take(&mut current));
                }
                current = vec![ca, cb];
            }
            None => {
                if current.len() > 1 {
                    out.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        out.push(current);
    }
    out
}

/// Finite points inside `r` with no finite neighbour: a polyline would not show them at all.
fn isolated_points(points: &[(f64, f64)], r: &Rect) -> Vec<(f64, f64)> {
    let finite = |i: usize| points.get(i).is_some_and(|p| p.0.is_finite() && p.1.is_finite());
    (0..points.len())
        .filter(|&i| finite(i) && !(i > 0 && finite(i - 1)) && !finite(i + 1) && r.contains(points[i]))
        .map(|i| points[i])
        .collect()
}

/// The outline of a marker around its centre, in pixels. Every shape is a polygon (the circle a
/// 16-gon) so that all markers are one element type: plotters' type-erased `DynElement` cannot be
/// used with a backend that borrows its pixel buffer.
fn marker_outline(marker: Marker) -> Vec<(i32, i32)> {
    match marker {
        Marker::Circle => (0..16)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                ((4.5 * a.cos()).round() as i32, (4.5 * a.sin()).round() as i32)
            })
            .collect(),
        Marker::Square => vec![(-4, -4), (4, -4), (4, 4), (-4, 4)],
        Marker::Triangle => vec![(0, -6), (5, 3), (-5, 3)],
        Marker::Diamond => vec![(0, -6), (5, 0), (0, 6), (-5, 0)],
    }
}

/// A linear f64 axis with ticks exactly where [`Frame`] put them. (Plotters' own `with_key_points`
/// wrapper would do, but it loses the default value formatting that `configure_mesh` insists on even
/// when, as here, every label comes from a custom formatter.)
struct TickedAxis {
    range: RangedCoordf64,
    ticks: Vec<f64>,
}

impl TickedAxis {
    fn new(range: (f64, f64), ticks: &[(f64, String)]) -> Self {
        TickedAxis { range: (range.0..range.1).into(), ticks: ticks.iter().map(|t| t.0).collect() }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.range.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // Only bold grid lines: the light ones between ticks add clutter and no information here.
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.range.range()
    }
}

/// The title's font size: [`CAPTION`] px, or less when the title (a sweep's long task label, say) would
/// otherwise run past the picture's edges, down to [`MIN_CAPTION`] px.
fn caption_size<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, title: &str) -> u32 {
    let room = f64::from(WIDTH - 40); // the chart's margins
    match root.estimate_text_size(title, &(FONT, CAPTION).into_text_style(root)) {
        Ok((w, _)) if f64::from(w) > room => ((f64::from(CAPTION) * room / f64::from(w)) as u32).max(MIN_CAPTION),
        _ => CAPTION,
    }
}

/// Draws `fig` onto `root`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    frame: &Frame,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let x_axis = TickedAxis::new(frame.x, &frame.x_ticks);
    let y_axis = TickedAxis::new(frame.y, &frame.y_ticks);
    let mut chart = ChartBuilder::on(root)
        .caption(fig.title, (FONT, caption_size(root, fig.title)))
        .margin(20)
        .x_label_area_size(55)
        .y_label_area_size(85)
        .build_cartesian_2d(x_axis, y_axis)?;
    let x_format = |t: &f64| tick_label(&frame.x_ticks, *t);
    let y_format = |y: &f64| tick_label(&frame.y_ticks, *y);
    chart
        .configure_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .axis_desc_style((FONT, 20))
        .label_style((FONT, 15))
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .bold_line_style(BLACK.mix(0.1))
        .axis_style(BLACK.mix(0.7))
        .draw()?;

    let rect = frame.rect();
    let mut any_label = false;
    for line in &fig.lines {
        let colour = line.colour.mix(line.alpha);
        let stroke = colour.stroke_width(line.width);
        let points: Vec<(f64, f64)> = line.points.iter().map(|&(x, y)| (frame.scale.forward(x), y)).collect();

        draw_intervals(&mut chart, &points, &line.intervals, line.colour, &rect)?;

        let anno = chart.draw_series(clip_polyline(&points, &rect).into_iter().map(|p| PathElement::new(p, stroke)))?;
        if let Some(label) = &line.label {
            any_label = true;
            // The legend sample: a short stroke, with the line's marker on it if it has one.
            let legend_stroke = line.colour.stroke_width(line.width.max(2));
            let anno = anno.label(label.as_str());
            match line.marker {
                Some(marker) => {
                    let (outline, fill) = (marker_outline(marker), line.colour.filled());
                    anno.legend(move |at| {
                        EmptyElement::at(at)
                            + PathElement::new(vec![(0, 0), (24, 0)], legend_stroke)
                            + Polygon::new(outline.iter().map(|&(x, y)| (x + 12, y)).collect::<Vec<_>>(), fill)
                    })
                }
                None => {
                    anno.legend(move |at| EmptyElement::at(at) + PathElement::new(vec![(0, 0), (24, 0)], legend_stroke))
                }
            };
        }

        chart.draw_series(
            isolated_points(&points, &rect).into_iter().map(|p| Circle::new(p, line.width + 1, colour.filled())),
        )?;
        if let Some(marker) = line.marker {
            let outline = marker_outline(marker);
            let visible = points.iter().copied().filter(|&p| rect.contains(p));
            chart.draw_series(visible.map(|p| EmptyElement::at(p) + Polygon::new(outline.clone(), colour.filled())))?;
        }
    }

    if frame.empty {
        let grey = BLACK.mix(0.5);
        let style = TextStyle::from((FONT, 22).into_font()).color(&grey).pos(Pos::new(HPos::Center, VPos::Center));
        let centre = ((frame.x.0 + frame.x.1) / 2.0, (frame.y.0 + frame.y.1) / 2.0);
        chart.draw_series(std::iter::once(Text::new("no data", centre, style)))?;
    }

    if any_label {
        chart
            .configure_series_labels()
            .position(frame.legend.position())
            .margin(10)
            .legend_area_size(34)
            .background_style(WHITE.mix(0.92).filled())
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 16))
            .draw()?;
    }
    Ok(())
}

/// Draws a line's intervals, clipped to the y range: error bars with caps if there are few, a
/// translucent band (one polygon per unbroken run of intervals) if there are many.
fn draw_intervals<DB: DrawingBackend, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    points: &[(f64, f64)],
    intervals: &[Option<(f64, f64)>],
    colour: RGBColor,
    rect: &Rect,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let visible: Vec<Option<(f64, f64, f64)>> = points
        .iter()
        .zip(intervals)
        .map(|(&(t, _), iv)| {
            let (lo, hi) = (*iv)?;
            (t >= rect.x0 && t <= rect.x1 && hi >= rect.y0 && lo <= rect.y1).then_some((t, lo, hi))
        })
        .collect();
    let count = visible.iter().flatten().count();
    if count == 0 {
        return Ok(());
    }
    let clamp = |v: f64| v.clamp(rect.y0, rect.y1);
    let bar = colour.mix(0.8).stroke_width(2);

    if count <= MAX_ERROR_BARS {
        let bars =
            visible.iter().flatten().map(|&(t, lo, hi)| PathElement::new(vec![(t, clamp(lo)), (t, clamp(hi))], bar));
        chart.draw_series(bars)?;
        // A cap marks a real end of the interval, so an end cut off by the range gets none.
        let caps = visible
            .iter()
            .flatten()
            .flat_map(|&(t, lo, hi)| [(t, lo), (t, hi)])
            .filter(|&(_, v)| v >= rect.y0 && v <= rect.y1)
            .map(|at| EmptyElement::at(at) + PathElement::new(vec![(-5, 0), (5, 0)], bar));
        chart.draw_series(caps)?;
        return Ok(());
    }

    let band = colour.mix(0.2).filled();
    for run in visible.split(|v| v.is_none()) {
        let run: Vec<(f64, f64, f64)> = run.iter().flatten().copied().collect();
        match run.len() {
            0 => {}
            // A run of one has no width to fill; show it as a bare bar.
            1 => {
                let (t, lo, hi) = run[0];
                chart.draw_series(std::iter::once(PathElement::new(vec![(t, clamp(lo)), (t, clamp(hi))], bar)))?;
            }
            _ => {
                let upper = run.iter().map(|&(t, _, hi)| (t, clamp(hi)));
                let lower = run.iter().rev().map(|&(t, lo, _)| (t, clamp(lo)));
                chart.draw_series(std::iter::once(Polygon::new(upper.chain(lower).collect::<Vec<_>>(), band)))?;
            }
        }
    }
    Ok(())
}

/// Registers the embedded DejaVu Sans as [`FONT`] with plotters, once per process. Both backends
/// need it: the PNG rasterises with it, and the SVG's layout (legend size, centring) measures with it.
fn ensure_fonts() -> Result<()> {
    static REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "the embedded DejaVu Sans font could not be loaded".to_string())
        })
        .clone()
        .map_err(CliError)
}

/// Renders `fig` to SVG and PNG in memory, then writes both next to `stem`.
fn render(stem: &Path, fig: &Figure) -> Result<()> {
    ensure_fonts()?;
    let frame = Frame::new(fig);
    let plot_error = |e: &dyn std::fmt::Display| CliError(format!("cannot draw plot {}: {e}", stem.display()));

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, fig, &frame).map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }

    let mut pixels = vec![0u8; WIDTH as usize * HEIGHT as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut pixels, (WIDTH, HEIGHT)).into_drawing_area();
        draw(&root, fig, &frame).map_err(|e| plot_error(&e))?;
        root.present().map_err(|e| plot_error(&e))?;
    }
    let png = encode_png(&pixels).map_err(|e| plot_error(&e))?;

    let stem = strip_image_extension(stem);
    if let Some(dir) = stem.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir)
            .map_err(|e| CliError(format!("cannot create plot directory {}: {e}", dir.display())))?;
    }
    write_atomically(&with_suffix(&stem, ".svg"), svg.as_bytes())?;
    write_atomically(&with_suffix(&stem, ".png"), &png)
}

/// Encodes an RGB8 buffer of [`WIDTH`]×[`HEIGHT`] as PNG. Done here rather than by plotters' own
/// file output, which picks the format from the file name and so could not write the temporary name.
fn encode_png(rgb: &[u8]) -> std::result::Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, WIDTH, HEIGHT);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(rgb)?;
    writer.finish()?;
    Ok(out)
}

/// `stem` without a trailing `.svg`/`.png`, which a caller may pass by habit.
fn strip_image_extension(stem: &Path) -> PathBuf {
    match stem.extension().and_then(|e| e.to_str()) {
        Some(ext) if ext.eq_ignore_ascii_case("svg") || ext.eq_ignore_ascii_case("png") => stem.with_extension(""),
        _ => stem.to_path_buf(),
    }
}

/// `stem` with `suffix` appended; unlike `with_extension` it keeps dots already in the name.
fn with_suffix(stem: &Path, suffix: &str) -> PathBuf {
    let mut name = OsString::from(stem.as_os_str());
    name.push(suffix);
    PathBuf::from(name)
}

/// Writes `bytes` to a temporary file beside `path`, syncs it and renames it over `path`, so readers
/// and crashes only ever see the old file or the complete new one.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    // Process id and a counter keep concurrent writers (threads or processes) off each other's file.
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp =
        path.with_file_name(format!(".{name}.{}-{}.tmp", std::process::id(), COUNTER.fetch_add(1, Ordering::Relaxed)));
    let written = (|| {
        let mut file = fs::File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        let _ = fs::remove_file(&tmp);
        CliError(format!("cannot write plot {}: {e}", path.display()))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty directory for one test.
    fn test_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("decohere-plot-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Checks both files of `stem` and that no temporary file is left in its directory.
    fn check_outputs(stem: &Path, title: &str) {
        let svg = fs::read_to_string(with_suffix(stem, ".svg")).unwrap();
        assert!(svg.starts_with("<svg"), "SVG starts with {:?}", &svg[..svg.len().min(40)]);
        assert!(svg.contains(title), "SVG lacks the title {title:?}");
        assert!(svg.trim_end().ends_with("</svg>"));

        let png = fs::read(with_suffix(stem, ".png")).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let decoder = png::Decoder::new(std::io::Cursor::new(&png));
        let mut reader = decoder.read_info().unwrap();
        assert_eq!((reader.info().width, reader.info().height), (WIDTH, HEIGHT));
        let mut frame = vec![0; reader.output_buffer_size()];
        reader.next_frame(&mut frame).unwrap();
        // Not a blank page: at least the axes and text are darker than the background.
        assert!(frame.iter().any(|&b| b < 128));

        let dir = stem.parent().unwrap();
        let leftovers: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }

    fn chart<'a>(title: &'a str, series: &'a [Series]) -> Chart<'a> {
        Chart { title, x_label: "noise p", y_label: "mean return", series, x_log: false, y_range: None }
    }

    fn sweep(name: &str, offset: f64) -> Series {
        let xs = [0.0, 0.001, 0.003, 0.01, 0.03, 0.1];
        let points = xs
            .iter()
            .map(|&x| {
                let y = 200.0 - 1500.0 * x + offset;
                Point::with_interval(x, y, y - 15.0, y + 15.0)
            })
            .collect();
        Series::new(name, points)
    }

    #[test]
    fn a_long_title_shrinks_to_fit_and_a_short_one_keeps_its_size() {
        ensure_fonts().unwrap();
        let mut pixels = vec![0u8; WIDTH as usize * HEIGHT as usize * 3];
        let root = BitMapBackend::with_buffer(&mut pixels, (WIDTH, HEIGHT)).into_drawing_area();
        assert_eq!(caption_size(&root, "solved vs p"), CAPTION);
        let long = "seed003-cartpole-mlp2-tuned-eval-v0-exact-per-moment: return of the last 10 episodes, seed mean, \
                    95 % bootstrap band";
        let size = caption_size(&root, long);
        assert!((MIN_CAPTION..CAPTION).contains(&size), "{size}");
        let (w, _) = root.estimate_text_size(long, &(FONT, size).into_text_style(&root)).unwrap();
        assert!(w <= WIDTH - 40, "{w} px at {size} px");
    }

    #[test]
    fn line_chart_writes_both_files() {
        let dir = test_dir("line");
        let stem = dir.join("sweep");
        let series = [sweep("depolarizing", 0.0), sweep("amplitude damping", 20.0)];
        line_chart(&stem, &chart("Noise sweep", &series)).unwrap();
        check_outputs(&stem, "Noise sweep");
        // Rewriting replaces the files in place.
        line_chart(&stem, &chart("Noise sweep again", &series)).unwrap();
        check_outputs(&stem, "Noise sweep again");
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn symlog_axis_and_fixed_range() {
        let dir = test_dir("symlog");
        let stem = dir.join("sweep");
        let series = [sweep("a", 0.0), sweep("b", -100.0)];
        let c = Chart { x_log: true, y_range: Some((0.0, 150.0)), ..chart("Symlog sweep", &series) };
        line_chart(&stem, &c).unwrap();
        check_outputs(&stem, "Symlog sweep");
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn edge_cases_do_not_panic() {
        let dir = test_dir("edges");
        let nan = f64::NAN;
        let cases: Vec<(&str, Vec<Series>)> = vec![
            ("no series", vec![]),
            ("empty series", vec![Series::new("empty", vec![]), Series::new("", vec![])]),
            ("all nan", vec![Series::new("nan", vec![Point::new(nan, nan), Point::new(1.0, nan)])]),
            ("single point", vec![Series::new("one", vec![Point::with_interval(0.5, 3.0, 2.0, 4.0)])]),
            ("single zero", vec![Series::new("zero", vec![Point::new(0.0, 0.0)])]),
            ("flat", vec![Series::new("flat", (0..5).map(|i| Point::new(i as f64, 7.0)).collect())]),
            (
                "gaps",
                vec![Series::new(
                    "gaps",
                    vec![
                        Point::new(0.0, 1.0),
                        Point::new(1.0, nan),
                        Point::new(2.0, 2.0),
                        Point::new(3.0, f64::INFINITY),
                        Point::new(f64::NAN, 5.0),
                        Point::with_interval(4.0, 1.5, nan, 2.0),
                        Point::with_interval(5.0, 1.0, 2.0, 0.5),
                    ],
                )],
            ),
            (
                "many series",
                (0..25)
                    .map(|i| {
                        Series::new(
                            format!("series {i}"),
                            (0..8).map(|x| Point::new(x as f64, (x * i) as f64)).collect(),
                        )
                    })
                    .collect(),
            ),
            (
                "dense band",
                vec![Series::new(
                    "dense",
                    (0..500)
                        .map(|i| {
                            let y = (i as f64 / 30.0).sin();
                            Point::with_interval(i as f64, y, y - 0.2, y + 0.2)
                        })
                        .collect(),
                )],
            ),
        ];
        for (title, series) in &cases {
            for x_log in [false, true] {
                for y_range in [None, Some((-1.0, 1.5))] {
                    let stem = dir.join(format!("{}-{x_log}-{}", title.replace(' ', "_"), y_range.is_some()));
                    let c = Chart { x_log, y_range, ..chart(title, series) };
                    line_chart(&stem, &c).unwrap_or_else(|e| panic!("{title}: {e}"));
                    check_outputs(&stem, title);
                }
            }
        }
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn bad_y_range_is_an_error() {
        let dir = test_dir("badrange");
        let series = [sweep("a", 0.0)];
        for range in [(1.0, 1.0), (2.0, 1.0), (f64::NAN, 1.0), (0.0, f64::INFINITY)] {
            let c = Chart { y_range: Some(range), ..chart("bad", &series) };
            assert!(line_chart(&dir.join("bad"), &c).is_err());
        }
        assert_eq!(fs::read_dir(&dir).unwrap().count(), 0);
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn stem_keeps_dots_and_drops_image_extensions() {
        let dir = test_dir("stem");
        let series = [sweep("a", 0.0)];
        line_chart(&dir.join("p0.01"), &chart("dots", &series)).unwrap();
        check_outputs(&dir.join("p0.01"), "dots");
        line_chart(&dir.join("nested/deeper/plot.png"), &chart("nested", &series)).unwrap();
        check_outputs(&dir.join("nested/deeper/plot"), "nested");
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn learning_curves_write_both_files() {
        let dir = test_dir("curves");
        let runs: Vec<(String, Vec<f64>)> = (0..3)
            .map(|seed| {
                let returns = (0..300)
                    .map(|e| (e as f64 * 0.5 + seed as f64 * 10.0) + ((e * 7 + seed) % 13) as f64 * 5.0)
                    .collect();
                (format!("seed {seed}"), returns)
            })
            .collect();
        let stem = dir.join("curves");
        learning_curves(&stem, "CartPole learning curves", &runs, 20).unwrap();
        check_outputs(&stem, "CartPole learning curves");
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn learning_curve_edge_cases_do_not_panic() {
        let dir = test_dir("curve-edges");
        let nan = f64::NAN;
        type Runs = Vec<(String, Vec<f64>)>;
        let cases: Vec<(&str, Runs, usize)> = vec![
            ("no runs", vec![], 10),
            ("empty run", vec![("empty".into(), vec![])], 10),
            ("window zero", vec![("a".into(), vec![1.0, 2.0, 3.0])], 0),
            ("window too long", vec![("a".into(), vec![1.0, 2.0, 3.0])], 100),
            ("single episode", vec![("a".into(), vec![5.0])], 10),
            ("flat", vec![("a".into(), vec![9.0; 50])], 10),
            ("nan", vec![("a".into(), vec![nan, 1.0, nan, f64::INFINITY, 2.0, nan, nan, nan])], 2),
            ("all nan", vec![("a".into(), vec![nan; 5])], 2),
            (
                "many runs",
                (0..14).map(|i| (format!("run {i}"), (0..40).map(|e| (e * i) as f64).collect())).collect(),
                5,
            ),
        ];
        for (title, runs, window) in &cases {
            let stem = dir.join(title.replace(' ', "_"));
            learning_curves(&stem, title, runs, *window).unwrap_or_else(|e| panic!("{title}: {e}"));
            check_outputs(&stem, title);
        }
        fs::remove_dir_all(dir).unwrap();
    }

    #[test]
    fn moving_average_uses_full_windows_and_skips_non_finite() {
        assert_eq!(moving_average(&[1.0, 2.0, 3.0, 4.0], 2), vec![(2.0, 1.5), (3.0, 2.5), (4.0, 3.5)]);
        assert_eq!(moving_average(&[1.0, 2.0, 3.0], 10), vec![(3.0, 2.0)]);
        assert_eq!(moving_average(&[1.0, 2.0], 0), vec![(1.0, 1.0), (2.0, 2.0)]);
        assert!(moving_average(&[], 3).is_empty());
        let avg = moving_average(&[1.0, f64::NAN, 3.0, f64::INFINITY, f64::NAN, 5.0], 2);
        assert_eq!(avg[0], (2.0, 1.0));
        assert_eq!(avg[1], (3.0, 3.0));
        assert_eq!(avg[2], (4.0, 3.0));
        assert!(avg[3].1.is_nan());
        assert_eq!(avg[4], (6.0, 5.0));
    }

    #[test]
    fn ranges_are_padded() {
        assert_eq!(padded_range(std::iter::empty(), 0.05), (0.0, 1.0));
        assert_eq!(padded_range([0.0].into_iter(), 0.05), (-1.0, 1.0));
        assert_eq!(padded_range([10.0, 10.0].into_iter(), 0.05), (9.0, 11.0));
        assert_eq!(padded_range([0.0, 10.0].into_iter(), 0.05), (-0.5, 10.5));
    }

    #[test]
    fn symlog_keeps_zero_and_is_monotone() {
        let s = XScale::SymLog { c: 0.001 };
        assert_eq!(s.forward(0.0), 0.0);
        let xs = [-0.1, -0.001, 0.0, 0.001, 0.003, 0.01, 0.1];
        assert!(xs.windows(2).all(|w| s.forward(w[0]) < s.forward(w[1])));
        assert!((s.forward(0.001) - 2f64.log10()).abs() < 1e-12);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(format_together(&[0.0, 0.25, 0.5, 0.75]), ["0", "0.25", "0.50", "0.75"]);
        assert_eq!(format_together(&[-100.0, 0.0, 100.0]), ["-100", "0", "100"]);
        assert_eq!(format_together(&[-1e-17, 0.1, 0.2]), ["0", "0.1", "0.2"]);
        assert_eq!(format_together(&[0.0, 2e6, 4e6]), ["0", "2e6", "4e6"]);
        assert_eq!(format_value(0.001), "0.001");
        assert_eq!(format_value(0.1 * 3.0), "0.3");
        assert_eq!(format_value(1e-5), "1e-5");
        assert_eq!(format_value(0.0), "0");
    }

    #[test]
    fn clipping_keeps_inside_and_cuts_outside() {
        let r = Rect { x0: 0.0, x1: 10.0, y0: 0.0, y1: 1.0 };
        let pts = [(0.0, 0.5), (1.0, 0.5), (2.0, 2.0), (3.0, 0.5), (4.0, f64::NAN), (5.0, 0.5), (6.0, 0.6)];
        let lines = clip_polyline(&pts, &r);
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0][..2], [(0.0, 0.5), (1.0, 0.5)]);
        assert!(lines.iter().flatten().all(|&p| r.contains(p)));
        assert_eq!(lines[2], vec![(5.0, 0.5), (6.0, 0.6)]);
        assert_eq!(clip_segment((0.0, 2.0), (5.0, 3.0), &r), None);
        assert_eq!(isolated_points(&[(0.0, 0.5), (1.0, f64::NAN), (2.0, 0.5), (3.0, 0.6)], &r), vec![(0.0, 0.5)]);
    }

    /// Renders sample charts for eyeballing: `cargo test -p decohere --lib plot::tests::render_examples
    /// -- --ignored`, into `$PLOT_EXAMPLES_DIR` (default `/tmp/plot-examples`).
    #[test]
    #[ignore]
    fn render_examples() {
        let dir = PathBuf::from(std::env::var("PLOT_EXAMPLES_DIR").unwrap_or_else(|_| "/tmp/plot-examples".into()));
        let series = [sweep("depolarizing", 0.0), sweep("amplitude damping", 25.0), sweep("dephasing", -30.0)];
        let c = Chart { x_log: true, ..chart("CartPole-v1: mean return vs. noise (95 % CI)", &series) };
        line_chart(&dir.join("sweep-symlog"), &c).unwrap();
        let c = Chart { y_range: Some((0.0, 220.0)), ..chart("Same sweep, linear x, fixed y range", &series) };
        line_chart(&dir.join("sweep-linear"), &c).unwrap();
        let many: Vec<Series> = (0..14)
            .map(|i| Series::new(format!("series {i}"), (0..8).map(|x| Point::new(x as f64, (x * i) as f64)).collect()))
            .collect();
        line_chart(&dir.join("many-series"), &chart("Fourteen series", &many)).unwrap();
        let long = "seed003-cartpole-mlp2-tuned-eval-v0-exact-per-moment: return of the last 10 episodes, seed \
                    mean, 95 % bootstrap band";
        line_chart(&dir.join("long-title"), &chart(long, &series)).unwrap();
        let nan = f64::NAN;
        let edges = [
            Series::new("single point", vec![Point::with_interval(0.5, 3.0, 2.0, 4.0)]),
            Series::new(
                "flat with gaps",
                (0..6).map(|i| Point::new(i as f64 * 0.2, if i == 2 { nan } else { 3.0 })).collect(),
            ),
            Series::new("empty", vec![]),
        ];
        line_chart(&dir.join("edge-cases"), &chart("Edge cases: single point, NaN gap, empty", &edges)).unwrap();
        line_chart(&dir.join("edge-nothing"), &chart("No series at all", &[])).unwrap();

        // Noisy learning curves in the style of CartPole: rising towards 500 with heavy noise.
        let mut state = 12345u64;
        let mut noise = move || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let runs: Vec<(String, Vec<f64>)> = (0..3)
            .map(|seed| {
                let rate = 0.004 + 0.002 * seed as f64;
                let returns = (0..1000)
                    .map(|e| {
                        let mean = 10.0 + 490.0 * (1.0 - (-(e as f64) * rate).exp());
                        (mean * (0.4 + 0.8 * noise())).min(500.0)
                    })
                    .collect();
                (format!("seed {seed}"), returns)
            })
            .collect();
        learning_curves(&dir.join("learning-curves"), "CartPole-v1 learning curves", &runs, 50).unwrap();
    }
}
