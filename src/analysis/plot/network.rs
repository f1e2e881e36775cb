//! Coloured polylines in the plane (a ridge network on the flat reference disc, or a projection
//! of the crumpled ball), drawn at equal aspect over optional grey background dots, coloured by
//! a value through a viridis-like map, with a colour bar.

use super::{
    draw_mesh, drawing_err, extent, keyed, linear_step, linear_tick_label, linear_ticks, log_ticks,
    tick_label, write_stem, Axis, Figure, Keyed,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// A polyline, coloured by its `value` (e.g. a ridge's energy or length).
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pub points: Vec<(f64, f64)>,
    pub value: f64,
}

/// A network figure: see [`write_network`].
#[derive(Debug, Clone)]
pub struct Network<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub polylines: &'a [Polyline],
    /// Drawn first, small light-grey dots (e.g. beads, or a subsample of them); may be empty.
    pub background: &'a [(f64, f64)],
    /// Colour bar label, e.g. "ridge energy E"; colours by `value` with a perceptual map
    /// (viridis-like), log scale if `log_color`.
    pub color_label: &'a str,
    pub log_color: bool,
}

/// Width of a network figure, pixels (the height follows the data's aspect).
const WIDTH: u32 = 1000;
/// The band of the title above the chart, pixels.
const TITLE: u32 = 50;
/// Margins of the chart, pixels: top, bottom, left; the right one holds the colour bar.
const MARGIN: (u32, u32, u32) = (10, 20, 20);
const COLOR_BAR: u32 = 170;
const X_AREA: u32 = 70;
const Y_AREA: u32 = 90;
/// The polylines' width, pixels.
const LINE: u32 = 2;

/// Writes `stem.png` and `stem.svg`: the background dots, then the polylines coloured by value
/// (the highest on top), at equal aspect (a disc is round), with a colour bar. 1000 px wide,
/// the height after the data's aspect (between half and 1.5 times the plot's width). Points
/// that are not finite are skipped (a polyline is broken there), as are polylines whose value
/// is not finite (or ≤ 0 with `log_color`); an empty network draws its axes.
pub fn write_network(stem: &Path, fig: &Network) -> Result<(), String> {
    let prep = Prepared::of(fig);
    write_stem(stem, prep.size, &NetworkFigure { fig, prep: &prep })
}

/// Viridis-like colour of t ∈ [0, 1] (clamped; NaN as 0): dark purple → blue → green →
/// yellow, the lightness increasing with t (matplotlib's viridis at nine points, interpolated
/// linearly).
pub fn viridis(t: f64) -> (u8, u8, u8) {
    const V: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (72.0, 40.0, 120.0),
        (62.0, 73.0, 137.0),
        (49.0, 104.0, 142.0),
        (38.0, 130.0, 142.0),
        (31.0, 158.0, 137.0),
        (53.0, 183.0, 121.0),
        (110.0, 206.0, 88.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (V.len() - 1) as f64;
    let i = (x.floor() as usize).min(V.len() - 2);
    let f = x - i as f64;
    let (a, b) = (V[i], V[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    (mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The range of values the colour map spans, linear or logarithmic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ColorScale {
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
}

impl ColorScale {
    /// The scale over the drawable values (finite, and > 0 if `log`): their range, widened
    /// around a single value (×/÷ √10 in log, ±10% or ±0.5 around zero linear); (0, 1) or
    /// (1, 10) when there is none.
    pub fn of_values(values: impl Iterator<Item = f64>, log: bool) -> ColorScale {
        let drawable = values.filter(|v| v.is_finite() && (!log || *v > 0.0));
        let (lo, hi) = match extent(drawable) {
            None if log => (1.0, 10.0),
            None => (0.0, 1.0),
            Some((lo, hi)) if hi > lo => (lo, hi),
            Some((v, _)) if log => (v / 10f64.sqrt(), v * 10f64.sqrt()),
            Some((v, _)) => {
                let d = if v == 0.0 { 0.5 } else { 0.1 * v.abs() };
                (v - d, v + d)
            }
        };
        ColorScale { lo, hi, log }
    }

    /// Where v lies on the scale, in [0, 1] (clamped); None if v is not drawable (not finite,
    /// or ≤ 0 on a log scale).
    pub fn fraction(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return None;
        }
        let f = if self.log {
            (v / self.lo).ln() / (self.hi / self.lo).ln()
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        Some(if f.is_nan() { 0.0 } else { f.clamp(0.0, 1.0) })
    }

    /// The colour of v; None if v is not drawable.
    pub fn color(&self, v: f64) -> Option<(u8, u8, u8)> {
        self.fraction(v).map(viridis)
    }

    /// Tick values of the colour bar.
    fn ticks(&self) -> Vec<f64> {
        if self.log {
            log_ticks(self.lo, self.hi)
        } else {
            linear_ticks(self.lo, self.hi)
        }
    }
}

/// Data ranges placed on a plot's pixels at equal aspect (one data unit the same number of
/// pixels in x and y), as plotters maps them: x from `px.0` (at `x.0`) to `px.1` (at `x.1`),
/// y from `py.1` (at `y.0`, the bottom) up to `py.0` (at `y.1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub px: (i32, i32),
    pub py: (i32, i32),
}

impl Frame {
    /// The pixel position of a data point.
    pub fn to_pixel(&self, (x, y): (f64, f64)) -> (f64, f64) {
        let sx = (self.px.1 - self.px.0) as f64 / (self.x.1 - self.x.0);
        let sy = (self.py.1 - self.py.0) as f64 / (self.y.1 - self.y.0);
        (
            self.px.0 as f64 + (x - self.x.0) * sx,
            self.py.1 as f64 - (y - self.y.0) * sy,
        )
    }
}

/// The frame showing at least x × y on the pixels px × py at equal aspect: the range that
/// would be drawn coarser sets the scale and the other is widened about its centre.
pub fn equal_aspect_frame(x: (f64, f64), y: (f64, f64), px: (i32, i32), py: (i32, i32)) -> Frame {
    let (w, h) = (((px.1 - px.0).max(1)) as f64, ((py.1 - py.0).max(1)) as f64);
    let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
    let around = |(lo, hi): (f64, f64), n: f64| {
        let c = 0.5 * (lo + hi);
        (c - 0.5 * per_px * n, c + 0.5 * per_px * n)
    };
    Frame {
        x: around(x, w),
        y: around(y, h),
        px,
        py,
    }
}

/// The stretches of consecutive finite points (of at least two) of a polyline.
fn finite_runs(points: &[(f64, f64)]) -> impl Iterator<Item = &[(f64, f64)]> {
    points
        .split(|(x, y)| !(x.is_finite() && y.is_finite()))
        .filter(|r| r.len() >= 2)
}

/// What the drawing needs, worked out once for both files.
struct Prepared {
    scale: ColorScale,
    /// The data's bounding box with a margin: (x0, x1), (y0, y1).
    bbox: ((f64, f64), (f64, f64)),
    size: (u32, u32),
    /// Indices of the drawn polylines, lowest value first.
    order: Vec<usize>,
}

impl Prepared {
    fn of(fig: &Network) -> Prepared {
        let scale = ColorScale::of_values(fig.polylines.iter().map(|p| p.value), fig.log_color);
        let mut order: Vec<usize> = (0..fig.polylines.len())
            .filter(|&k| scale.fraction(fig.polylines[k].value).is_some())
            .collect();
        order.sort_by(|&a, &b| fig.polylines[a].value.total_cmp(&fig.polylines[b].value));
        let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
        let points = || {
            order
                .iter()
                .flat_map(|&k| fig.polylines[k].points.iter())
                .chain(fig.background)
                .filter(finite)
        };
        let xs = extent(points().map(|p| p.0));
        let ys = extent(points().map(|p| p.1));
        let bbox = match (xs, ys) {
            (Some(x), Some(y)) => {
                let pad = 0.04 * (x.1 - x.0).max(y.1 - y.0);
                let pad = if pad > 0.0 {
                    pad
                } else {
                    1.0_f64.max(0.1 * x.0.abs().max(y.0.abs()))
                };
                ((x.0 - pad, x.1 + pad), (y.0 - pad, y.1 + pad))
            }
            _ => ((-1.0, 1.0), (-1.0, 1.0)),
        };
        let plot_w = WIDTH - MARGIN.2 - Y_AREA - COLOR_BAR;
        let aspect = (bbox.1 .1 - bbox.1 .0) / (bbox.0 .1 - bbox.0 .0);
        let plot_h = (plot_w as f64 * aspect.clamp(0.5, 1.5)).round() as u32;
        let size = (WIDTH, TITLE + MARGIN.0 + plot_h + X_AREA + MARGIN.1);
        Prepared {
            scale,
            bbox,
            size,
            order,
        }
    }
}

struct NetworkFigure<'f, 'a> {
    fig: &'f Network<'a>,
    prep: &'f Prepared,
}

impl Figure for NetworkFigure<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_network(root, self.fig, self.prep).map(|_| ())
    }
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<Keyed, Keyed>>;

fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    x: (f64, f64),
    y: (f64, f64),
) -> Result<Chart<'a, DB>, String> {
    ChartBuilder::on(area)
        .margin_top(MARGIN.0)
        .margin_bottom(MARGIN.1)
        .margin_left(MARGIN.2)
        .margin_right(COLOR_BAR)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(
            keyed(x, linear_ticks(x.0, x.1)),
            keyed(y, linear_ticks(y.0, y.1)),
        )
        .map_err(drawing_err::<DB::ErrorType>)
}

/// Draws the figure; returns the frame of its plot (for the tests).
fn draw_network<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Network,
    prep: &Prepared,
) -> Result<Frame, String> {
    let err = drawing_err::<DB::ErrorType>;
    root.fill(&WHITE).map_err(err)?;
    let (top, body) = root.split_vertically(TITLE);
    if !fig.title.is_empty() {
        let style = ("sans-serif", 28)
            .into_text_style(&top)
            .pos(Pos::new(HPos::Center, VPos::Center));
        top.draw_text(fig.title, &style, (WIDTH as i32 / 2, TITLE as i32 / 2 + 4))
            .map_err(err)?;
    }
    // The plot's pixels (those of a chart of the same layout), then the equal-aspect ranges.
    let (xr, yr) = chart_on(&body, (0.0, 1.0), (0.0, 1.0))?
        .plotting_area()
        .get_pixel_range();
    let frame = equal_aspect_frame(
        prep.bbox.0,
        prep.bbox.1,
        (xr.start, xr.end),
        (yr.start, yr.end),
    );
    let mut chart = chart_on(&body, frame.x, frame.y)?;
    let axis = |(lo, hi): (f64, f64)| Axis { log: false, lo, hi };
    let (xa, ya) = (axis(frame.x), axis(frame.y));
    let x_fmt = |t: &f64| xa.label(*t);
    let y_fmt = |t: &f64| ya.label(*t);
    draw_mesh(&mut chart, fig.x_label, fig.y_label, &x_fmt, &y_fmt, false)?;
    let grey = RGBColor(200, 200, 200).filled();
    chart
        .draw_series(
            fig.background
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&p| Circle::new(p, 1, grey)),
        )
        .map_err(err)?;
    let lines = prep.order.iter().flat_map(|&k| {
        let p = &fig.polylines[k];
        let (r, g, b) = prep.scale.color(p.value).unwrap_or((0, 0, 0));
        let style = RGBColor(r, g, b).stroke_width(LINE);
        finite_runs(&p.points).map(move |run| PathElement::new(run.to_vec(), style))
    });
    chart.draw_series(lines).map_err(err)?;
    let plot = chart.plotting_area().get_pixel_range();
    draw_color_bar(&root, fig.color_label, &prep.scale, plot)?;
    root.present().map_err(err)?;
    Ok(frame)
}

/// The colour bar right of the plot, as tall as it, with ticks and labels on its right and the
/// label along it.
fn draw_color_bar<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    label: &str,
    scale: &ColorScale,
    (xr, yr): (std::ops::Range<i32>, std::ops::Range<i32>),
) -> Result<(), String> {
    let err = drawing_err::<DB::ErrorType>;
    let (x0, x1) = (xr.end + 30, xr.end + 54);
    let (top, bottom) = (yr.start, yr.end - 1);
    let h = bottom - top;
    let n = h.clamp(1, 256);
    for k in 0..n {
        let (ya, yb) = (bottom - (k + 1) * h / n, bottom - k * h / n);
        let (r, g, b) = viridis((k as f64 + 0.5) / n as f64);
        root.draw(&Rectangle::new(
            [(x0, ya), (x1, yb)],
            RGBColor(r, g, b).filled(),
        ))
        .map_err(err)?;
    }
    root.draw(&Rectangle::new(
        [(x0, top), (x1, bottom)],
        BLACK.stroke_width(1),
    ))
    .map_err(err)?;
    let font = ("sans-serif", 20).into_text_style(root);
    let text = font.pos(Pos::new(HPos::Left, VPos::Center));
    let mut widest = 0;
    for v in scale.ticks() {
        let Some(f) = scale.fraction(v) else { continue };
        let y = bottom - (f * h as f64).round() as i32;
        root.draw(&PathElement::new(vec![(x1, y), (x1 + 6, y)], BLACK))
            .map_err(err)?;
        let s = if scale.log {
            tick_label(v)
        } else {
            linear_tick_label(v, linear_step(scale.lo, scale.hi).unwrap_or(1.0))
        };
        widest = widest.max(root.estimate_text_size(&s, &font).map_err(err)?.0 as i32);
        root.draw_text(&s, &text, (x1 + 10, y)).map_err(err)?;
    }
    if !label.is_empty() {
        let style = ("sans-serif", 24)
            .into_text_style(root)
            .transform(FontTransform::Rotate270)
            .pos(Pos::new(HPos::Center, VPos::Top));
        root.draw_text(label, &style, (x1 + 10 + widest + 12, (top + bottom) / 2))
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::register;
    use super::super::tests::{has_text, png_size, svg_text};
    use super::*;

    fn luminance((r, g, b): (u8, u8, u8)) -> f64 {
        0.2126 * r as f64 + 0.7152 * g as f64 + 0.0722 * b as f64
    }

    #[test]
    fn the_color_map_is_monotone_and_clamps() {
        // Lighter with t: strictly at steps of 0.01, and at fine steps up to the rounding of a
        // channel to a byte.
        let lum: Vec<f64> = (0..=100)
            .map(|k| luminance(viridis(k as f64 / 100.0)))
            .collect();
        assert!(
            lum.windows(2).all(|w| w[1] > w[0]),
            "lightness not monotone"
        );
        assert!(lum[100] - lum[0] > 150.0);
        let fine: Vec<f64> = (0..=5000)
            .map(|k| luminance(viridis(k as f64 / 5000.0)))
            .collect();
        assert!(
            fine.windows(2).all(|w| w[1] > w[0] - 0.75),
            "lightness not monotone"
        );
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.0), (68, 1, 84));
        assert_eq!(viridis(1.0), (253, 231, 37));
        // A scale: monotone in the value, clamped beyond its ends, None for undrawable values.
        for log in [false, true] {
            let s = ColorScale::of_values([2.0, 50.0, f64::NAN, -1.0].into_iter(), log);
            if log {
                assert_eq!((s.lo, s.hi), (2.0, 50.0));
                assert_eq!(s.fraction(-1.0), None);
                assert_eq!(s.fraction(0.0), None);
                assert!((s.fraction(10.0).unwrap() - 0.5).abs() < 1e-12);
            } else {
                assert_eq!((s.lo, s.hi), (-1.0, 50.0));
            }
            let f: Vec<f64> = (1..=60).map(|v| s.fraction(v as f64).unwrap()).collect();
            assert!(f.windows(2).all(|w| w[1] >= w[0]));
            assert_eq!(s.fraction(1e9), Some(1.0));
            assert_eq!(s.fraction(1e-9).map(|f| f <= 0.0 || !log), Some(true));
            assert_eq!(s.fraction(f64::NAN), None);
            assert_eq!(s.fraction(f64::INFINITY), None);
            assert_eq!(s.color(1e9), Some(viridis(1.0)));
        }
        let one = ColorScale::of_values([5.0].into_iter(), false);
        assert_eq!((one.lo, one.hi), (4.5, 5.5));
        assert_eq!(one.fraction(5.0), Some(0.5));
        let none = ColorScale::of_values(std::iter::empty(), true);
        assert_eq!((none.lo, none.hi), (1.0, 10.0));
    }

    #[test]
    fn the_frame_has_equal_aspect() {
        let f = equal_aspect_frame((-3.0, 3.0), (-1.0, 1.0), (100, 820), (60, 420));
        let circle: Vec<(f64, f64)> = (0..360)
            .map(|k| (k as f64).to_radians())
            .map(|t| f.to_pixel((t.cos(), t.sin())))
            .collect();
        let (x0, x1) = extent(circle.iter().map(|p| p.0)).unwrap();
        let (y0, y1) = extent(circle.iter().map(|p| p.1)).unwrap();
        assert!(((x1 - x0) - (y1 - y0)).abs() < 1e-6, "{x0} {x1} {y0} {y1}");
        // The data fit: the wide x range spans the pixels, y is widened.
        assert!((f.x.0 + 3.0).abs() < 1e-12 && (f.x.1 - 3.0).abs() < 1e-12);
        assert!(f.y.0 < -1.0 && f.y.1 > 1.0);
        assert_eq!(f.to_pixel((-3.0, f.y.1)), (100.0, 60.0));
    }

    /// A circle polyline over a wide background, drawn into memory: the circle's coloured
    /// pixels span the same extent in x and y.
    #[test]
    fn a_circle_is_drawn_round() {
        register().unwrap();
        let circle = Polyline {
            points: (0..=200)
                .map(|k| k as f64 * std::f64::consts::TAU / 200.0)
                .map(|t| (t.cos(), t.sin()))
                .collect(),
            value: 1.0,
        };
        let background = [(-4.0, 0.0), (4.0, 0.0), (0.0, 0.5)];
        let fig = Network {
            title: "circle",
            x_label: "x",
            y_label: "y",
            polylines: std::slice::from_ref(&circle),
            background: &background,
            color_label: "value",
            log_color: false,
        };
        let prep = Prepared::of(&fig);
        let (w, h) = prep.size;
        let mut buf = vec![0u8; (w * h * 3) as usize];
        let frame = draw_network(
            BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area(),
            &fig,
            &prep,
        )
        .unwrap();
        let (mut x0, mut x1, mut y0, mut y1) = (i32::MAX, i32::MIN, i32::MAX, i32::MIN);
        for y in frame.py.0..frame.py.1 {
            for x in frame.px.0..frame.px.1 {
                let i = ((y as u32 * w + x as u32) * 3) as usize;
                let (r, g, b) = (buf[i], buf[i + 1], buf[i + 2]);
                if r.max(g).max(b) - r.min(g).min(b) > 40 {
                    (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
                }
            }
        }
        let (dx, dy) = (x1 - x0, y1 - y0);
        assert!(dx > 100, "circle not found: {dx} × {dy}");
        assert!((dx - dy).abs() <= 2, "circle drawn {dx} × {dy} px");
        // And where the frame says.
        let (cx, cy) = frame.to_pixel((0.0, 0.0));
        assert!((0.5 * (x0 + x1) as f64 - cx).abs() <= 2.0);
        assert!((0.5 * (y0 + y1) as f64 - cy).abs() <= 2.0);
        // Line width ~2 px: the centre column crosses the circle twice, 1-4 rows each.
        let thick = (frame.py.0..frame.py.1)
            .filter(|&y| {
                let i = ((y as u32 * w + cx.round() as u32) * 3) as usize;
                buf[i].max(buf[i + 1]).max(buf[i + 2]) - buf[i].min(buf[i + 1]).min(buf[i + 2]) > 40
            })
            .count();
        assert!(
            (2..=8).contains(&thick),
            "{thick} coloured rows at the centre column"
        );
    }

    #[test]
    fn writes_files_and_skips_what_cannot_be_drawn() {
        let dir = tempfile::tempdir().unwrap();
        let lines = vec![
            Polyline {
                points: vec![
                    (0.0, 0.0),
                    (1.0, 1.0),
                    (f64::NAN, 2.0),
                    (2.0, 0.0),
                    (3.0, 1.0),
                ],
                value: 2.0,
            },
            Polyline {
                points: vec![(0.0, 1.0), (f64::INFINITY, 0.0)],
                value: 1.0,
            },
            Polyline {
                points: vec![(0.0, 1.0), (1.0, 0.0)],
                value: f64::NAN,
            },
            Polyline {
                points: vec![(1e9, 1.0), (1.0, 0.0)],
                value: -1.0,
            },
            Polyline {
                points: vec![],
                value: 3.0,
            },
        ];
        let bg = [(0.5, 0.5), (f64::NAN, 0.0)];
        let fig = Network {
            title: "net",
            x_label: "x",
            y_label: "y",
            polylines: &lines,
            background: &bg,
            color_label: "E",
            log_color: true,
        };
        let stem = dir.path().join("net");
        write_network(&stem, &fig).unwrap();
        let (w, h) = png_size(&stem.with_extension("png"));
        assert_eq!((w, h), Prepared::of(&fig).size);
        assert_eq!(w, WIDTH);
        // The value −1 is not drawable on a log colour scale: its far point (1e9) is left out
        // of the range, so the axes stay those of the other lines.
        let prep = Prepared::of(&fig);
        assert!(prep.bbox.0 .1 < 10.0, "{:?}", prep.bbox);
        assert_eq!(prep.order, [1, 0, 4]);
        let svg = svg_text(&stem.with_extension("svg"));
        assert!(has_text(&svg, "E"), "no colour bar label");
        // An empty network still draws its axes (ticks of the default range −1 … 1).
        let empty = Network {
            polylines: &[],
            background: &[],
            ..fig
        };
        write_network(&stem, &empty).unwrap();
        let svg = svg_text(&stem.with_extension("svg"));
        assert!(
            has_text(&svg, "0.5") && has_text(&svg, "-0.5"),
            "no axis ticks"
        );
        assert!(png_size(&stem.with_extension("png")).1 > 400);
    }
}
