//! Log–log panels: one, or several stacked top to bottom.

use super::{
    draw_mesh, draw_series, drawing_err, log_ticks, palette, tick_label, write_stem, Figure,
    Legend, Placement, Series, VLine,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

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
    let total: f64 = heights.iter().sum();
    let h_px = if panels.len() == 1 {
        850
    } else {
        850 + 350 * (panels.len() as u32 - 1)
    };
    write_stem(
        stem,
        (1200, h_px),
        &Stacked {
            panels,
            heights,
            total,
        },
    )
}

struct Stacked<'p, 'a> {
    panels: &'p [LogLog<'a>],
    heights: &'p [f64],
    total: f64,
}

impl Figure for Stacked<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        draw_panels(root, self.panels, self.heights, self.total)
    }
}

fn draw_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[LogLog],
    heights: &[f64],
    total: f64,
) -> Result<(), String> {
    let err = drawing_err::<DB::ErrorType>;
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

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &LogLog) -> Result<(), String> {
    let err = drawing_err::<DB::ErrorType>;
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
    // The error bars' positive ends (of drawn points) widen the y range.
    for s in fig.series {
        for (p, &(lo, hi)) in s.points.iter().zip(&s.y_err) {
            if ok(p) {
                for v in [lo, hi] {
                    if v > 0.0 && v.is_finite() {
                        (y0, y1) = (y0.min(v), y1.max(v));
                    }
                }
            }
        }
    }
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
    let fmt = |v: &f64| tick_label(*v);
    draw_mesh(&mut chart, fig.x_label, fig.y_label, &fmt, &fmt, true)?;
    for v in fig.vlines {
        if !(v.x > x0 && v.x < x1) {
            continue;
        }
        let c = palette(v.color);
        chart
            .draw_series(DashedLineSeries::new(
                [(v.x, y0), (v.x, y1)],
                6,
                6,
                c.mix(0.7).stroke_width(2),
            ))
            .map_err(err)?;
    }
    let point = |p: (f64, f64)| ok(&p).then_some(p);
    let y = |v: f64| (v > 0.0 && v.is_finite()).then_some(v);
    let at = Placement {
        point: &point,
        y: &y,
        bounds: [x0, x1, y0, y1],
        clip: false,
    };
    draw_series(&mut chart, fig.series, &at)?;
    if fig.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .position(fig.legend.position())
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::Style;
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
    fn error_bars_draw_and_widen_the_range() {
        let dir = tempfile::tempdir().unwrap();
        let pts: Vec<(f64, f64)> = (1..8).map(|k| (k as f64, (k * k) as f64)).collect();
        let err: Vec<(f64, f64)> = pts.iter().map(|&(_, y)| (0.5 * y, 2.0 * y)).collect();
        let plain = [Series::new("mean", pts.clone(), Style::Points, 0)];
        let mut bars = [Series::new("mean", pts.clone(), Style::Points, 0).with_y_err(err)];
        fn fig(s: &[Series]) -> LogLog<'_> {
            LogLog {
                title: "bars",
                x_label: "x",
                y_label: "y",
                series: s,
                vlines: &[],
                legend: Legend::UpperLeft,
            }
        }
        let (a, b) = (dir.path().join("plain"), dir.path().join("bars"));
        write_loglog(&a, &fig(&plain)).unwrap();
        write_loglog(&b, &fig(&bars)).unwrap();
        assert_eq!(
            super::super::tests::png_size(&b.with_extension("png")),
            (1200, 850)
        );
        // The bars (a line and two caps each) are in the SVG: more paths than without.
        let svg = |p: &Path| super::super::tests::svg_text(&p.with_extension("svg"));
        let count = |p: &Path| svg(p).matches("<polyline").count();
        assert!(
            count(&b) >= count(&a) + 7 * 3,
            "{} vs {}",
            count(&b),
            count(&a)
        );
        // The bars reach 98 and 0.5: ticks at 100 and 0.5 only with them (the data: 1 … 49).
        use super::super::tests::has_text;
        assert!(has_text(&svg(&b), "100") && has_text(&svg(&b), "0.5"));
        assert!(!has_text(&svg(&a), "100") && !has_text(&svg(&a), "0.5"));
        // A lower end ≤ 0 (clipped to the axis) or a non-finite end (left out) is no error.
        bars[0].y_err[0] = (-1.0, 2.0);
        bars[0].y_err[1] = (f64::NAN, 2.0);
        write_loglog(&b, &fig(&bars)).unwrap();
        // One bar per point, or none.
        bars[0].y_err.pop();
        assert!(write_loglog(&b, &fig(&bars)).is_err());
    }
}
