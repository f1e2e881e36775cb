//! Figures of the analysis, written as PNG and SVG with the DejaVu Sans font shipped in
//! `assets/fonts` (no system fonts needed):
//!
//! - [`write_loglog`] / [`write_panels`] (`loglog.rs`): log–log panels of several series (data
//!   with markers and optional y error bars, fitted curves solid or dashed, vertical markers of a
//!   fitting window), one panel or several stacked;
//! - [`write_panel`] / [`write_panel_grid`] (`panel.rs`): the same series on panels whose axes are
//!   each linear or logarithmic, one panel or a grid of them, optionally sharing ranges;
//! - [`write_network`] (`network.rs`): coloured polylines in the plane (a ridge network on the
//!   flat reference disc, a projection of the ball) at equal aspect, with a colour bar;
//! - [`write_cross_section`] (`section.rs`): a picture of the void's cross-section.
//!
//! The pieces shared by the figures live here: the font's registration, the palette, the tick
//! positions and labels, the drawing of a [`Series`] and the writing of a PNG + SVG pair.

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;

mod loglog;
mod network;
mod panel;
mod section;

pub use loglog::{write_loglog, write_panels, LogLog};
pub use network::{
    equal_aspect_frame, viridis, write_network, ColorScale, Frame, Network, Polyline,
};
pub use panel::{write_panel, write_panel_grid, Grid, Panel, Share};
pub use section::write_cross_section;

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Data: markers (circles) joined by a thin line.
    Points,
    /// Data: markers (triangles) joined by a thin dashed line.
    Triangles,
    /// A fitted curve: thick solid line.
    Line,
    /// A fitted curve: thick dashed line.
    Dashed,
    /// A dense data curve: thin solid line, no markers.
    Thin,
}

/// One series of points (on a logarithmic axis only the positive values are drawn).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; empty: no legend entry.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette (series of one run share it).
    pub color: usize,
    /// Vertical error bars: for each point, the (lower, upper) ends of its bar as absolute y
    /// values (not offsets from the point's y). Empty: no bars; otherwise one pair per point.
    /// A bar end that is not finite leaves that point's bar out; on a log axis a lower end ≤ 0
    /// runs the bar to the bottom of the panel (without a cap).
    pub y_err: Vec<(f64, f64)>,
}

impl Series {
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: usize,
    ) -> Self {
        Series {
            label: label.into(),
            points,
            style,
            color,
            y_err: Vec::new(),
        }
    }

    /// The series with vertical error bars, `y_err[i]` = (lower, upper) end of point i's bar in
    /// absolute y values (see [`Series::y_err`]).
    pub fn with_y_err(mut self, y_err: Vec<(f64, f64)>) -> Self {
        self.y_err = y_err;
        self
    }

    /// The series with symmetric error bars y ± `spread[i]` (e.g. a standard deviation or a
    /// standard error over seeds).
    pub fn with_y_spread(self, spread: &[f64]) -> Self {
        let err = self
            .points
            .iter()
            .zip(spread)
            .map(|(&(_, y), &s)| (y - s, y + s))
            .collect();
        self.with_y_err(err)
    }
}

/// A vertical dotted line at x (the edge of a fitting window), in a palette colour.
#[derive(Debug, Clone, Copy)]
pub struct VLine {
    pub x: f64,
    pub color: usize,
}

/// Where a panel's legend goes (the corner the data leave empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    #[default]
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

impl Legend {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::UpperRight => SeriesLabelPosition::UpperRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
        }
    }
}

/// The palette of [`Series::color`] and [`VLine::color`] (taken modulo its length).
const COLORS: [RGBColor; 6] = [
    RGBColor(31, 90, 200),
    RGBColor(210, 40, 40),
    RGBColor(0, 140, 0),
    RGBColor(150, 60, 180),
    RGBColor(230, 140, 0),
    RGBColor(60, 60, 60),
];

fn palette(k: usize) -> RGBColor {
    COLORS[k % COLORS.len()]
}

fn register() -> Result<(), String> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the embedded DejaVu Sans is not a valid font".to_string())
}

/// A figure drawn the same way on any backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// `stem` with `.ext` appended (not `with_extension`, which would take a dot inside the name,
/// as in `fold_0.03`, for an extension to replace).
pub fn with_suffix(stem: &Path, ext: &str) -> std::path::PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    s.into()
}

/// Writes `stem.png` and `stem.svg` of `fig`, `size` pixels.
fn write_stem(stem: &Path, size: (u32, u32), fig: &impl Figure) -> Result<(), String> {
    register()?;
    let png = with_suffix(stem, "png");
    let svg = with_suffix(stem, "svg");
    fig.draw(BitMapBackend::new(&png, size).into_drawing_area())?;
    fig.draw(SVGBackend::new(&svg, size).into_drawing_area())?;
    Ok(())
}

fn drawing_err<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> String {
    format!("drawing: {e:?}")
}

/// Tick values m·10^k inside [lo, hi]: every m = 1…9 when that gives at most 12, else 1, 2, 5,
/// else powers of ten, thinned to at most 10 (plotters' own log ticks are powers of ten only,
/// so a range narrower than a decade, as densities often are, would get no label).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    log_ticks_spaced(lo, hi, 0.0)
}

/// [`log_ticks`] with neighbouring ticks at least `min_gap` decades apart (a set of m that
/// crowds is passed over, powers of ten are thinned further); `min_gap` = 0: [`log_ticks`].
fn log_ticks_spaced(lo: f64, hi: f64, min_gap: f64) -> Vec<f64> {
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let pick = |ms: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| ms.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo && *v <= hi)
            .collect()
    };
    let spaced = |t: &[f64]| t.windows(2).all(|w| (w[1] / w[0]).log10() >= min_gap);
    for ms in [
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0][..],
        &[1.0, 2.0, 5.0],
    ] {
        let t = pick(ms);
        if t.len() <= 12 && t.len() >= 2 && spaced(&t) {
            return t;
        }
    }
    let t = pick(&[1.0]);
    let every = t.len().div_ceil(10).max(1).max(min_gap.ceil() as usize);
    t.into_iter().step_by(every).collect()
}

/// The step of [`linear_ticks`]: 1, 2 or 5 × 10^n, the smallest at least a seventh of the span
/// (None for an empty or non-finite span).
fn linear_step(lo: f64, hi: f64) -> Option<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return None;
    }
    let raw = span / 7.0;
    let mag = 10f64.powf(raw.log10().floor());
    Some(
        [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw * (1.0 - 1e-9))
            .unwrap_or(10.0 * mag),
    )
}

/// Tick values k·step inside [lo, hi] for a linear axis, the step 1, 2 or 5 × 10^n giving 3 to
/// 8 ticks (values within 10⁻⁹ step of zero are written as zero).
fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let Some(step) = linear_step(lo, hi) else {
        return if lo.is_finite() { vec![lo] } else { Vec::new() };
    };
    let (k0, k1) = (
        (lo / step - 1e-9).ceil() as i64,
        (hi / step + 1e-9).floor() as i64,
    );
    (k0..=k1)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < 1e-9 * step {
                0.0
            } else {
                v
            }
        })
        .collect()
}

/// A linear axis' tick label: [`tick_label`], unless its three decimals cannot tell ticks
/// `step` apart (a narrow range far from zero), then as many decimals as the step needs.
fn linear_tick_label(v: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    if decimals > 3 && (0.01..1e4).contains(&v.abs()) {
        let s = format!("{v:.decimals$}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        tick_label(v)
    }
}

/// A tick label: zero as "0", plain decimals between 0.01 and 10⁴, else scientific.
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".to_string()
    } else if (0.01..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    }
}

/// One axis of a panel: its scale and its range in data values.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
}

impl Axis {
    /// The chart coordinate of a data value (log10 on a log axis); None: not drawable.
    fn to_chart(self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if self.log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    }

    /// The data value of a chart coordinate.
    fn to_data(self, t: f64) -> f64 {
        if self.log {
            10f64.powf(t)
        } else {
            t
        }
    }

    /// The range in chart coordinates.
    fn chart_range(self) -> (f64, f64) {
        if self.log {
            (self.lo.log10(), self.hi.log10())
        } else {
            (self.lo, self.hi)
        }
    }

    /// Tick positions in chart coordinates, on a log axis at least `min_frac` of the axis
    /// apart (a label's size over the axis' length in pixels).
    fn ticks(self, min_frac: f64) -> Vec<f64> {
        if self.log {
            let decades = (self.hi / self.lo).log10();
            log_ticks_spaced(self.lo, self.hi, min_frac * decades)
                .into_iter()
                .map(f64::log10)
                .collect()
        } else {
            linear_ticks(self.lo, self.hi)
        }
    }

    /// The label of the tick at chart coordinate t.
    fn label(self, t: f64) -> String {
        if self.log {
            tick_label(self.to_data(t))
        } else {
            linear_tick_label(t, linear_step(self.lo, self.hi).unwrap_or(1.0))
        }
    }

    /// The axis over [lo, hi] (drawable data values) with a margin: 5% of the span (in log on a
    /// log axis), a decade (log) or ±10% (linear, ±0.5 around zero) split around a single value.
    fn padded(log: bool, lo: f64, hi: f64) -> Axis {
        if log {
            let span = (hi / lo).ln();
            let pad = if span < 1e-6 {
                10f64.ln() / 2.0
            } else {
                0.05 * span
            };
            Axis {
                log,
                lo: lo / pad.exp(),
                hi: hi * pad.exp(),
            }
        } else {
            let span = hi - lo;
            let pad = if span > 1e-12 * lo.abs().max(hi.abs()) && span > 0.0 {
                0.05 * span
            } else if lo == 0.0 {
                0.5
            } else {
                0.1 * lo.abs()
            };
            Axis {
                log,
                lo: lo - pad,
                hi: hi + pad,
            }
        }
    }
}

/// The extent (min, max) of some values; None when there is none.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((a, b)) => Some((a.min(v), b.max(v))),
    })
}

/// Cuts a polyline (chart coordinates) to the rectangle [x0, x1] × [y0, y1]: the pieces inside,
/// each of at least two points (Liang–Barsky per segment).
fn clip_polyline(points: &[(f64, f64)], [x0, x1, y0, y1]: [f64; 4]) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in points.windows(2) {
        let ((ax, ay), (bx, by)) = (w[0], w[1]);
        let (dx, dy) = (bx - ax, by - ay);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        let mut inside = true;
        for (p, q) in [(-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)] {
            if p == 0.0 {
                if q < 0.0 {
                    inside = false;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        if !inside || t0 > t1 {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        }
        let a = (ax + t0 * dx, ay + t0 * dy);
        let b = (ax + t1 * dx, ay + t1 * dy);
        if t0 > 0.0 || cur.is_empty() {
            if cur.len() >= 2 {
                runs.push(std::mem::take(&mut cur));
            }
            cur = vec![a];
        }
        cur.push(b);
        if t1 < 1.0 {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

/// How [`draw_series`] places the data on the chart.
struct Placement<'a> {
    /// A data point's chart coordinates; None: left out.
    point: &'a dyn Fn((f64, f64)) -> Option<(f64, f64)>,
    /// A y value's chart coordinate (bar ends); None: not drawable (≤ 0 on a log axis or not
    /// finite).
    y: &'a dyn Fn(f64) -> Option<f64>,
    /// The chart's [x0, x1, y0, y1]; lines are cut to it and markers and bars outside it left
    /// out when `clip` (else the data are assumed inside and drawn as they are).
    bounds: [f64; 4],
    clip: bool,
}

/// Draws the series (lines, then their legend entries, error bars, markers) on a chart.
fn draw_series<'c, DB, X, Y>(
    chart: &mut ChartContext<'c, DB, Cartesian2d<X, Y>>,
    series: &[Series],
    at: &Placement,
) -> Result<(), String>
where
    DB: DrawingBackend + 'c,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let err = drawing_err::<DB::ErrorType>;
    let [bx0, bx1, by0, by1] = at.bounds;
    let inside = |&(x, y): &(f64, f64)| !at.clip || (x >= bx0 && x <= bx1 && y >= by0 && y <= by1);
    for s in series {
        if !s.y_err.is_empty() && s.y_err.len() != s.points.len() {
            return Err(format!(
                "series {:?}: {} points and {} error bars",
                s.label,
                s.points.len(),
                s.y_err.len()
            ));
        }
        let c = palette(s.color);
        let pts: Vec<(f64, f64)> = s.points.iter().filter_map(|&p| (at.point)(p)).collect();
        let (width, dashed) = match s.style {
            Style::Points => (1, false),
            Style::Triangles => (1, true),
            Style::Line => (3, false),
            Style::Dashed => (3, true),
            Style::Thin => (1, false),
        };
        let line = c.stroke_width(width);
        let runs = if at.clip {
            clip_polyline(&pts, at.bounds)
        } else {
            vec![pts.clone()]
        };
        let no_run = Vec::new();
        for (k, run) in runs
            .iter()
            .chain(runs.is_empty().then_some(&no_run))
            .enumerate()
        {
            let ann = if dashed {
                chart
                    .draw_series(DashedLineSeries::new(run.iter().copied(), 10, 6, line))
                    .map_err(err)?
            } else {
                chart
                    .draw_series(LineSeries::new(run.iter().copied(), line))
                    .map_err(err)?
            };
            let style = s.style;
            if k == 0 && !s.label.is_empty() {
                // The legend's sample: the line, and the marker (a transparent one for curves).
                let (circle, triangle) = match style {
                    Style::Points => (c.filled(), c.mix(0.0).filled()),
                    Style::Triangles => (c.mix(0.0).filled(), c.filled()),
                    _ => (c.mix(0.0).filled(), c.mix(0.0).filled()),
                };
                ann.label(s.label.clone()).legend(move |(x, y)| {
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (30, 0)], c.stroke_width(width))
                        + Circle::new((15, 0), 4, circle)
                        + TriangleMarker::new((15, 0), 5, triangle)
                });
            }
        }
        if !s.y_err.is_empty() {
            draw_error_bars(chart, s, c, at)?;
        }
        match s.style {
            Style::Points => {
                chart
                    .draw_series(
                        pts.iter()
                            .filter(|p| inside(p))
                            .map(|&p| Circle::new(p, 4, c.filled())),
                    )
                    .map_err(err)?;
            }
            Style::Triangles => {
                chart
                    .draw_series(
                        pts.iter()
                            .filter(|p| inside(p))
                            .map(|&p| TriangleMarker::new(p, 5, c.filled())),
                    )
                    .map_err(err)?;
            }
            _ => {}
        }
    }
    Ok(())
}

/// Half the width of an error bar's cap, pixels.
const CAP: i32 = 5;

/// A series' error bars: a vertical line from the lower to the upper end, a cap at each end
/// inside the panel (an end beyond the panel is cut at its edge, without a cap).
fn draw_error_bars<DB, X, Y>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    s: &Series,
    c: RGBColor,
    at: &Placement,
) -> Result<(), String>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let [bx0, bx1, by0, by1] = at.bounds;
    let style = c.stroke_width(if s.style == Style::Points || s.style == Style::Triangles {
        1
    } else {
        2
    });
    let mut bars = Vec::new();
    for (&p, &(lo, hi)) in s.points.iter().zip(&s.y_err) {
        let Some((x, _)) = (at.point)(p) else {
            continue;
        };
        if !(lo.is_finite() && hi.is_finite()) || x < bx0 || x > bx1 {
            continue;
        }
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let Some(top) = (at.y)(hi) else {
            // On a log axis a bar wholly ≤ 0 is not drawn.
            continue;
        };
        let bottom = (at.y)(lo).unwrap_or(f64::NEG_INFINITY);
        if top < by0 || bottom > by1 {
            continue;
        }
        let (b, t) = (bottom.max(by0), top.min(by1));
        bars.push((x, b, bottom >= by0, t, top <= by1));
    }
    chart
        .draw_series(
            bars.iter()
                .map(|&(x, b, _, t, _)| PathElement::new(vec![(x, b), (x, t)], style)),
        )
        .map_err(drawing_err::<DB::ErrorType>)?;
    let caps = bars.iter().flat_map(|&(x, b, cap_b, t, cap_t)| {
        [(cap_b, b), (cap_t, t)]
            .into_iter()
            .filter(|e| e.0)
            .map(move |(_, y)| {
                EmptyElement::at((x, y)) + PathElement::new(vec![(-CAP, 0), (CAP, 0)], style)
            })
    });
    chart
        .draw_series(caps)
        .map_err(drawing_err::<DB::ErrorType>)?;
    Ok(())
}

/// The mesh (grid lines at the ticks, tick labels, axis titles) of a panel in one style.
fn draw_mesh<'b, DB: DrawingBackend, X, Y>(
    chart: &'b mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    x_label: &str,
    y_label: &str,
    x_fmt: &'b dyn Fn(&f64) -> String,
    y_fmt: &'b dyn Fn(&f64) -> String,
    grid_lines: bool,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(("sans-serif", 24))
        .label_style(("sans-serif", 20))
        .x_label_formatter(x_fmt)
        .y_label_formatter(y_fmt)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200));
    if !grid_lines {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(drawing_err::<DB::ErrorType>)
}

/// A linear chart coordinate range with the given key points (ticks), formatted by the mesh's
/// label formatters (plotters' own `WithKeyPoints` over an f64 range has no default formatting).
struct Keyed {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ranged for Keyed {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        // Grid lines and labels at the ticks only (no light lines between them).
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

fn keyed((lo, hi): (f64, f64), ticks: Vec<f64>) -> Keyed {
    Keyed {
        inner: (lo..hi).into(),
        ticks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Width and height of a PNG file, from its header (IHDR at bytes 16..24, big-endian).
    pub(super) fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert!(b.len() > 24 && &b[1..4] == b"PNG", "{path:?} is no PNG");
        (
            u32::from_be_bytes([b[16], b[17], b[18], b[19]]),
            u32::from_be_bytes([b[20], b[21], b[22], b[23]]),
        )
    }

    /// The SVG file's text, checked to be a non-empty SVG.
    pub(super) fn svg_text(path: &Path) -> String {
        let s = std::fs::read_to_string(path).unwrap();
        assert!(s.contains("<svg") && s.len() > 200, "{path:?} is no SVG");
        s
    }

    /// Whether the SVG has a text element reading exactly `t` (plotters writes the text on a
    /// line of its own).
    pub(super) fn has_text(svg: &str, t: &str) -> bool {
        svg.contains(&format!("\n{t}\n</text>"))
    }

    #[test]
    fn ticks_and_labels() {
        let t = log_ticks(0.25, 0.65);
        assert_eq!(t.len(), 4, "{t:?}");
        for (a, b) in t.iter().zip([0.3, 0.4, 0.5, 0.6]) {
            assert!((a - b).abs() < 1e-12, "{t:?}");
        }
        let wide = log_ticks(1e-12, 1.0);
        assert!(wide.len() <= 10 && wide.len() >= 5, "{wide:?}");
        // Spaced: 0.08, 0.09, 0.1 … crowd at 0.1 decade apart; 1, 2, 5 do not.
        assert_eq!(log_ticks_spaced(0.075, 0.66, 0.0).len(), 8);
        let t = log_ticks_spaced(0.075, 0.66, 0.1);
        assert_eq!(t.len(), 3, "{t:?}");
        assert_eq!(log_ticks_spaced(1e-12, 1.0, 3.0).len(), 5);
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(200.0), "200");
        assert_eq!(tick_label(2e-4), "2e-4");
        assert_eq!(tick_label(3e5), "3e5");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(-0.3), "-0.3");
    }

    #[test]
    fn linear_ticks_are_round_and_few() {
        let t = linear_ticks(-0.13, 1.07);
        let labels: Vec<String> = t.iter().map(|v| tick_label(*v)).collect();
        assert_eq!(labels, ["0", "0.2", "0.4", "0.6", "0.8", "1"], "{t:?}");
        for (lo, hi) in [
            (0.0, 1.0),
            (3.0, 3.001),
            (-250.0, 17.0),
            (1e-6, 7e-6),
            (12.0, 97.0),
        ] {
            let t = linear_ticks(lo, hi);
            assert!((3..=8).contains(&t.len()), "{lo}..{hi}: {t:?}");
            assert!(t.iter().all(|v| *v >= lo - 1e-12 && *v <= hi + 1e-12));
            assert!(t.windows(2).all(|w| w[1] > w[0]));
        }
        assert_eq!(linear_ticks(2.0, 2.0), [2.0]);
        // A narrow range far from zero: labels with the decimals its step needs.
        let a = Axis {
            log: false,
            lo: 3.0,
            hi: 3.001,
        };
        let labels: Vec<String> = a.ticks(0.0).iter().map(|t| a.label(*t)).collect();
        assert_eq!(
            labels,
            ["3", "3.0002", "3.0004", "3.0006", "3.0008", "3.001"]
        );
        let a = Axis {
            lo: -0.13,
            hi: 1.07,
            ..a
        };
        assert_eq!(a.label(0.4), "0.4");
        assert!(linear_ticks(f64::NAN, 1.0).is_empty());
    }

    #[test]
    fn clipping_cuts_lines_at_the_edges() {
        let b = [0.0, 1.0, 0.0, 1.0];
        // Inside: unchanged.
        let pts = [(0.1, 0.1), (0.5, 0.9), (0.9, 0.2)];
        let runs = clip_polyline(&pts, b);
        assert_eq!(runs.len(), 1);
        for (p, q) in runs[0].iter().zip(&pts) {
            assert!(
                (p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12,
                "{runs:?}"
            );
        }
        assert_eq!(runs[0].len(), 3);
        // Out and back in: two pieces, cut at x = 1.
        let runs = clip_polyline(&[(0.5, 0.5), (1.5, 0.5), (0.5, 0.25)], b);
        assert_eq!(runs.len(), 2, "{runs:?}");
        assert_eq!(runs[0], [(0.5, 0.5), (1.0, 0.5)]);
        assert_eq!(runs[1][0], (1.0, 0.375));
        assert_eq!(runs[1][1], (0.5, 0.25));
        // Wholly outside: nothing.
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 2.0)], b).is_empty());
        // Crossing the whole box.
        assert_eq!(
            clip_polyline(&[(-1.0, 0.5), (2.0, 0.5)], b),
            [vec![(0.0, 0.5), (1.0, 0.5)]]
        );
    }

    #[test]
    fn axes_pad_and_map() {
        let a = Axis::padded(true, 10.0, 10.0);
        assert!((a.hi / a.lo - 10.0).abs() < 1e-9);
        let l = Axis::padded(false, 0.0, 0.0);
        assert_eq!((l.lo, l.hi), (-0.5, 0.5));
        let l = Axis::padded(false, 0.0, 10.0);
        assert_eq!((l.lo, l.hi), (-0.5, 10.5));
        assert_eq!(a.to_chart(-1.0), None);
        assert_eq!(a.to_chart(f64::NAN), None);
        assert_eq!(l.to_chart(-1.0), Some(-1.0));
        assert!((a.to_data(a.to_chart(3.0).unwrap()) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn error_bar_builders() {
        let s = Series::new("", vec![(1.0, 2.0), (2.0, 4.0)], Style::Points, 0);
        assert!(s.y_err.is_empty());
        let s = s.with_y_spread(&[0.5, 1.0]);
        assert_eq!(s.y_err, [(1.5, 2.5), (3.0, 5.0)]);
    }
}
