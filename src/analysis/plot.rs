//! Figures of the analysis: log–log panels of several series (data with markers, fitted curves
//! solid or dashed, vertical markers of a fitting window), one panel or several stacked, written
//! as PNG and SVG with the DejaVu Sans font shipped in `assets/fonts` (no system fonts needed).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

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

/// One series of points (x, y > 0).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; empty: no legend entry.
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// Index into the palette (series of one run share it).
    pub color: usize,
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
        }
    }
}

/// A vertical dotted line at x (the edge of a fitting window), in a palette colour.
#[derive(Debug, Clone, Copy)]
pub struct VLine {
    pub x: f64,
    pub color: usize,
}

/// Where a panel's legend goes (the corner the data leave empty).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Legend {
    UpperLeft,
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// A log–log panel.
#[derive(Debug, Clone)]
pub struct LogLog<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub series: &'a [Series],
    pub vlines: &'a [VLine],
    pub legend: Legend,
}

fn register() -> Result<(), String> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| "the embedded DejaVu Sans is not a valid font".to_string())
}

/// Writes `stem.png` and `stem.svg` of one panel. Points with x or y ≤ 0 (or not finite) are
/// left out; a figure with no point left is an error.
pub fn write_loglog(stem: &Path, fig: &LogLog) -> Result<(), String> {
    write_panels(stem, std::slice::from_ref(fig), &[1.0])
}

/// Writes `stem.png` and `stem.svg` with the panels stacked top to bottom, each given its share
/// `heights[i]` of the height (1200 px wide, 850 px for a single panel, more for several).
/// A panel with no positive point is an error.
pub fn write_panels(stem: &Path, panels: &[LogLog], heights: &[f64]) -> Result<(), String> {
    if panels.is_empty()
        || panels.len() != heights.len()
        || heights.iter().any(|h| h.is_nan() || *h <= 0.0)
    {
        return Err(format!(
            "{} panels with {} heights: give one positive height per panel",
            panels.len(),
            heights.len()
        ));
    }
    register()?;
    let total: f64 = heights.iter().sum();
    let h_px = if panels.len() == 1 {
        850
    } else {
        850 + 350 * (panels.len() as u32 - 1)
    };
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    draw_panels(
        BitMapBackend::new(&png, (1200, h_px)).into_drawing_area(),
        panels,
        heights,
        total,
    )?;
    draw_panels(
        SVGBackend::new(&svg, (1200, h_px)).into_drawing_area(),
        panels,
        heights,
        total,
    )?;
    Ok(())
}

fn draw_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[LogLog],
    heights: &[f64],
    total: f64,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let mut rest = root.clone();
    let full = root.dim_in_pixel().1 as f64;
    for (k, (p, h)) in panels.iter().zip(heights).enumerate() {
        let area = if k + 1 == panels.len() {
            rest.clone()
        } else {
            let (top, bottom) = rest.split_vertically((full * h / total).round() as u32);
            rest = bottom;
            top
        };
        draw(&area, p)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

/// Tick values m·10^k inside [lo, hi]: every m = 1…9 when that gives at most 12, else 1, 2, 5,
/// else powers of ten, thinned to at most 10 (plotters' own log ticks are powers of ten only,
/// so a range narrower than a decade, as densities often are, would get no label).
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    let pick = |ms: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| ms.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| *v >= lo && *v <= hi)
            .collect()
    };
    for ms in [
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0][..],
        &[1.0, 2.0, 5.0],
    ] {
        let t = pick(ms);
        if t.len() <= 12 && t.len() >= 2 {
            return t;
        }
    }
    let t = pick(&[1.0]);
    let every = t.len().div_ceil(10).max(1);
    t.into_iter().step_by(every).collect()
}

/// A tick label: plain decimals between 0.01 and 10⁴, else scientific.
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if (0.01..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let s = format!("{v:.1e}");
        s.replace(".0e", "e")
    }
}

/// A picture of a [`super::void::CrossSection`] (the z = 0 plane): void blue, beads dark, the
/// rest of the wall's inside (the ball's interior the probe cannot reach) light, outside white.
/// PNG, `scale` pixels per cell.
pub fn write_cross_section(
    path: &Path,
    cs: &super::void::CrossSection,
    scale: u32,
) -> Result<(), String> {
    use super::void::{CELL_BEAD, CELL_OTHER, CELL_VOID};
    let (w, h) = (cs.width as u32 * scale, cs.height as u32 * scale);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| format!("drawing: {e:?}"))?;
    for j in 0..cs.height {
        for i in 0..cs.width {
            let c = match cs.cells[j * cs.width + i] {
                CELL_VOID => RGBColor(120, 170, 240),
                CELL_BEAD => RGBColor(40, 40, 40),
                CELL_OTHER => RGBColor(235, 225, 200),
                _ => continue,
            };
            // y up: row 0 at the bottom.
            let (x0, y0) = (
                i as i32 * scale as i32,
                (cs.height - 1 - j) as i32 * scale as i32,
            );
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + scale as i32, y0 + scale as i32)],
                c.filled(),
            ))
            .map_err(|e| format!("drawing: {e:?}"))?;
        }
    }
    root.present().map_err(|e| format!("drawing: {e:?}"))?;
    Ok(())
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 90, 200),
    RGBColor(210, 40, 40),
    RGBColor(0, 140, 0),
    RGBColor(150, 60, 180),
    RGBColor(230, 140, 0),
    RGBColor(60, 60, 60),
];

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &LogLog) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("drawing: {e:?}");
    let ok = |&(x, y): &(f64, f64)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite();
    let all: Vec<(f64, f64)> = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(ok)
        .collect();
    if all.is_empty() {
        return Err(format!("{}: no positive points to plot", fig.title));
    }
    let (mut x0, mut x1, mut y0, mut y1) = all.iter().fold(
        (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
        |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    // A decade's margin split around a single point, 5% (in log) otherwise.
    for (lo, hi) in [(&mut x0, &mut x1), (&mut y0, &mut y1)] {
        let span = (*hi / *lo).ln().max(1e-9);
        let pad = if span < 1e-6 {
            10f64.ln() / 2.0
        } else {
            0.05 * span
        };
        *lo /= pad.exp();
        *hi *= pad.exp();
    }
    let mut chart = ChartBuilder::on(root)
        .caption(fig.title, ("sans-serif", 28))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(100)
        .build_cartesian_2d(
            (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
            (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
        )
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(fig.x_label)
        .y_desc(fig.y_label)
        .axis_desc_style(("sans-serif", 24))
        .label_style(("sans-serif", 20))
        .x_label_formatter(&|v: &f64| tick_label(*v))
        .y_label_formatter(&|v: &f64| tick_label(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(err)?;
    for v in fig.vlines {
        if !(v.x > x0 && v.x < x1) {
            continue;
        }
        let c = COLORS[v.color % COLORS.len()];
        chart
            .draw_series(DashedLineSeries::new(
                [(v.x, y0), (v.x, y1)],
                6,
                6,
                c.mix(0.7).stroke_width(2),
            ))
            .map_err(err)?;
    }
    for s in fig.series {
        let c = COLORS[s.color % COLORS.len()];
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(ok).collect();
        let (width, dashed) = match s.style {
            Style::Points => (1, false),
            Style::Triangles => (1, true),
            Style::Line => (3, false),
            Style::Dashed => (3, true),
            Style::Thin => (1, false),
        };
        let line = c.stroke_width(width);
        let ann = if dashed {
            chart
                .draw_series(DashedLineSeries::new(pts.iter().copied(), 10, 6, line))
                .map_err(err)?
        } else {
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), line))
                .map_err(err)?
        };
        let style = s.style;
        if !s.label.is_empty() {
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
        match s.style {
            Style::Points => {
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(err)?;
            }
            Style::Triangles => {
                chart
                    .draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 5, c.filled())))
                    .map_err(err)?;
            }
            _ => {}
        }
    }
    if fig.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .position(match fig.legend {
                Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
                Legend::UpperRight => SeriesLabelPosition::UpperRight,
                Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
                Legend::LowerRight => SeriesLabelPosition::LowerRight,
            })
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg_and_refuses_an_empty_figure() {
        let dir = tempfile::tempdir().unwrap();
        let s = [
            Series::new(
                "y = x^0.5",
                (1..20).map(|k| (k as f64, (k as f64).sqrt())).collect(),
                Style::Points,
                0,
            ),
            Series::new(
                "fit",
                vec![(1.0, 1.0), (19.0, 19f64.sqrt())],
                Style::Dashed,
                0,
            ),
            Series::new("", vec![(2.0, 3.0), (5.0, 4.0)], Style::Triangles, 1),
        ];
        let fig = LogLog {
            title: "test",
            x_label: "x",
            y_label: "y",
            series: &s,
            vlines: &[VLine { x: 3.0, color: 0 }],
            legend: Legend::LowerRight,
        };
        let stem = dir.path().join("fig");
        write_loglog(&stem, &fig).unwrap();
        let png = std::fs::read(stem.with_extension("png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("y = x^0.5") && svg.contains("fit"));
        // Two panels.
        let two = dir.path().join("two");
        write_panels(&two, &[fig.clone(), fig.clone()], &[2.0, 1.0]).unwrap();
        let img = std::fs::read(two.with_extension("png")).unwrap();
        // PNG header: width and height, big-endian, at bytes 16..24.
        let hpx = u32::from_be_bytes([img[20], img[21], img[22], img[23]]);
        assert_eq!(hpx, 1200);
        assert!(write_panels(&two, std::slice::from_ref(&fig), &[1.0, 1.0]).is_err());
        let empty = [Series::new(
            "none",
            vec![(0.0, 1.0), (-1.0, 2.0)],
            Style::Points,
            0,
        )];
        let fig = LogLog {
            series: &empty,
            ..fig
        };
        assert!(write_loglog(&stem, &fig).is_err());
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
        assert_eq!(tick_label(0.5), "0.5");
        assert_eq!(tick_label(200.0), "200");
        assert_eq!(tick_label(2e-4), "2e-4");
        assert_eq!(tick_label(3e5), "3e5");
    }
}
