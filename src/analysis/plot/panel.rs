//! Panels whose axes are each linear or logarithmic (linear, semi-log, log–log): one panel, or
//! a grid of them that may share their ranges by row, by column or all together.

use super::{
    draw_mesh, draw_series, drawing_err, extent, keyed, palette, write_stem, Axis, Figure, Legend,
    Placement, Series, VLine,
};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// A panel with a linear or a logarithmic scale on each axis. On a log axis the values ≤ 0 are
/// left out; values that are not finite are left out everywhere.
#[derive(Debug, Clone, Default)]
pub struct Panel<'a> {
    pub title: &'a str,
    pub x_label: &'a str,
    pub y_label: &'a str,
    pub x_log: bool,
    pub y_log: bool,
    pub series: &'a [Series],
    pub vlines: &'a [VLine],
    pub legend: Legend,
    /// The x range drawn (lo < hi, both > 0 on a log axis); None: the data's, with a margin.
    /// Lines beyond it are cut at the panel's edge and markers beyond it left out.
    pub x_range: Option<(f64, f64)>,
    /// The y range drawn, as `x_range`.
    pub y_range: Option<(f64, f64)>,
}

/// Which panels of a [`Grid`] share an axis' range (the union of their ranges). Sharing panels
/// must agree on that axis' scale (linear or log).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Share {
    /// Each panel its own range.
    #[default]
    None,
    /// The panels of one row.
    Row,
    /// The panels of one column.
    Column,
    /// All panels.
    All,
}

/// The layout of [`write_panel_grid`]: panels fill the rows left to right, `columns` per row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    pub columns: usize,
    pub share_x: Share,
    pub share_y: Share,
}

impl Grid {
    /// `columns` panels per row, no shared ranges.
    pub fn new(columns: usize) -> Self {
        Grid {
            columns,
            share_x: Share::None,
            share_y: Share::None,
        }
    }
}

/// Size of a single panel's figure, pixels (as a log–log panel's).
const SINGLE: (u32, u32) = (1200, 850);
/// Size of one cell of a grid, pixels.
const CELL: (u32, u32) = (720, 560);

/// Writes `stem.png` and `stem.svg` of one panel (1200 × 850 px). A panel with no drawable point
/// and no given ranges is an error.
pub fn write_panel(stem: &Path, panel: &Panel) -> Result<(), String> {
    let axes = vec![panel_axes(panel)?];
    let axes = resolve(std::slice::from_ref(panel), axes, &Grid::new(1))?;
    write_stem(
        stem,
        SINGLE,
        &Cells {
            panels: std::slice::from_ref(panel),
            axes,
            columns: 1,
        },
    )
}

/// Writes `stem.png` and `stem.svg` of the panels in a grid of `grid.columns` columns (720 ×
/// 560 px a cell; the last row may be partly empty). A panel with no drawable point and no
/// range (its own or shared) is an error.
pub fn write_panel_grid(stem: &Path, panels: &[Panel], grid: &Grid) -> Result<(), String> {
    if panels.is_empty() || grid.columns == 0 {
        return Err(format!(
            "{} panels in {} columns: give at least one of each",
            panels.len(),
            grid.columns
        ));
    }
    let columns = grid.columns.min(panels.len());
    let rows = panels.len().div_ceil(columns);
    let axes = panels.iter().map(panel_axes).collect::<Result<_, _>>()?;
    let axes = resolve(panels, axes, grid)?;
    write_stem(
        stem,
        (CELL.0 * columns as u32, CELL.1 * rows as u32),
        &Cells {
            panels,
            axes,
            columns,
        },
    )
}

/// A panel's (x, y) axes from its ranges or its data; None where it has neither.
type MaybeAxes = (Option<Axis>, Option<Axis>);

fn panel_axes(p: &Panel) -> Result<MaybeAxes, String> {
    let given = |r: Option<(f64, f64)>, log: bool, name: &str| -> Result<Option<Axis>, String> {
        match r {
            None => Ok(None),
            Some((lo, hi)) if lo < hi && lo.is_finite() && hi.is_finite() && (!log || lo > 0.0) => {
                Ok(Some(Axis { log, lo, hi }))
            }
            Some(r) => Err(format!(
                "{}: {name} range {r:?} is not lo < hi{}",
                p.title,
                if log { ", lo > 0 (log axis)" } else { "" }
            )),
        }
    };
    let probe_x = Axis {
        log: p.x_log,
        lo: 1.0,
        hi: 2.0,
    };
    let probe_y = Axis {
        log: p.y_log,
        ..probe_x
    };
    let drawn =
        |&(x, y): &(f64, f64)| probe_x.to_chart(x).is_some() && probe_y.to_chart(y).is_some();
    let xs = p
        .series
        .iter()
        .flat_map(|s| s.points.iter().filter(|q| drawn(q)).map(|q| q.0));
    let ys = p.series.iter().flat_map(|s| {
        let ends = s
            .points
            .iter()
            .zip(&s.y_err)
            .filter(|(q, _)| drawn(q))
            .flat_map(|(_, &(lo, hi))| [lo, hi])
            .filter(|v| probe_y.to_chart(*v).is_some());
        s.points
            .iter()
            .filter(|q| drawn(q))
            .map(|q| q.1)
            .chain(ends)
    });
    let x = match given(p.x_range, p.x_log, "x")? {
        Some(a) => Some(a),
        None => extent(xs).map(|(lo, hi)| Axis::padded(p.x_log, lo, hi)),
    };
    let y = match given(p.y_range, p.y_log, "y")? {
        Some(a) => Some(a),
        None => extent(ys).map(|(lo, hi)| Axis::padded(p.y_log, lo, hi)),
    };
    Ok((x, y))
}

/// Applies the grid's sharing (each group's range the union of its members') and checks that
/// every panel has both axes.
fn resolve(
    panels: &[Panel],
    axes: Vec<MaybeAxes>,
    grid: &Grid,
) -> Result<Vec<(Axis, Axis)>, String> {
    let columns = grid.columns.max(1);
    let group = |share: Share, k: usize| match share {
        Share::None => k,
        Share::Row => k / columns,
        Share::Column => k % columns,
        Share::All => 0,
    };
    let share = |share: Share, pick: &dyn Fn(&MaybeAxes) -> Option<Axis>, what: &str| {
        let mut out: Vec<Option<Axis>> = axes.iter().map(pick).collect();
        if share == Share::None {
            return Ok(out);
        }
        for g in 0..panels.len() {
            let members: Vec<usize> = (0..panels.len())
                .filter(|&k| group(share, k) == g)
                .collect();
            let mut union: Option<Axis> = None;
            for &k in &members {
                if let Some(a) = out[k] {
                    union = Some(match union {
                        None => a,
                        Some(u) if u.log != a.log => {
                            return Err(format!(
                                "{} and {}: a shared {what} axis must be all linear or all log",
                                panels[members[0]].title, panels[k].title
                            ))
                        }
                        Some(u) => Axis {
                            log: u.log,
                            lo: u.lo.min(a.lo),
                            hi: u.hi.max(a.hi),
                        },
                    });
                }
            }
            for &k in &members {
                out[k] = union.or(out[k]);
            }
        }
        Ok(out)
    };
    let xs = share(grid.share_x, &|a: &MaybeAxes| a.0, "x")?;
    let ys = share(grid.share_y, &|a: &MaybeAxes| a.1, "y")?;
    panels
        .iter()
        .zip(xs.into_iter().zip(ys))
        .map(|(p, axes)| match axes {
            (Some(x), Some(y)) => Ok((x, y)),
            _ => Err(format!(
                "{}: no point to plot (give x_range and y_range for an empty panel)",
                p.title
            )),
        })
        .collect()
}

struct Cells<'p, 'a> {
    panels: &'p [Panel<'a>],
    axes: Vec<(Axis, Axis)>,
    columns: usize,
}

impl Figure for Cells<'_, '_> {
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let err = drawing_err::<DB::ErrorType>;
        root.fill(&WHITE).map_err(err)?;
        let rows = self.panels.len().div_ceil(self.columns);
        let cells = root.split_evenly((rows, self.columns));
        for ((p, &(x, y)), area) in self.panels.iter().zip(&self.axes).zip(&cells) {
            draw_panel(area, p, x, y)?;
        }
        root.present().map_err(err)?;
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    xa: Axis,
    ya: Axis,
) -> Result<(), String> {
    let err = drawing_err::<DB::ErrorType>;
    let (x0, x1) = xa.chart_range();
    let (y0, y1) = ya.chart_range();
    // Log ticks no closer than a label's width (x) or height (y), the plot's size estimated
    // from the area's less the margins, label areas and caption.
    let (w, h) = area.dim_in_pixel();
    let x_frac = 60.0 / (w as f64 - 140.0).max(100.0);
    let y_frac = 26.0 / (h as f64 - 150.0).max(100.0);
    let mut chart = ChartBuilder::on(area)
        .caption(p.title, ("sans-serif", 28))
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(100)
        .build_cartesian_2d(
            keyed((x0, x1), xa.ticks(x_frac)),
            keyed((y0, y1), ya.ticks(y_frac)),
        )
        .map_err(err)?;
    let x_fmt = |t: &f64| xa.label(*t);
    let y_fmt = |t: &f64| ya.label(*t);
    draw_mesh(&mut chart, p.x_label, p.y_label, &x_fmt, &y_fmt, true)?;
    for v in p.vlines {
        let Some(t) = xa.to_chart(v.x) else { continue };
        if !(t > x0 && t < x1) {
            continue;
        }
        chart
            .draw_series(DashedLineSeries::new(
                [(t, y0), (t, y1)],
                6,
                6,
                palette(v.color).mix(0.7).stroke_width(2),
            ))
            .map_err(err)?;
    }
    let point = |(x, y): (f64, f64)| Some((xa.to_chart(x)?, ya.to_chart(y)?));
    let y = |v: f64| ya.to_chart(v);
    let at = Placement {
        point: &point,
        y: &y,
        bounds: [x0, x1, y0, y1],
        clip: true,
    };
    draw_series(&mut chart, p.series, &at)?;
    if p.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 18))
            .legend_area_size(40)
            .position(p.legend.position())
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::tests::{has_text, png_size, svg_text};
    use super::super::Style;
    use super::*;

    fn series() -> Vec<Series> {
        let pts: Vec<(f64, f64)> = (0..10).map(|k| (k as f64 * 0.1, 1.0 + k as f64)).collect();
        let spread: Vec<f64> = (0..10).map(|k| 0.1 * k as f64 + 0.2).collect();
        vec![
            Series::new("mean over seeds", pts.clone(), Style::Points, 0).with_y_spread(&spread),
            Series::new("fit", vec![(0.0, 1.0), (0.9, 10.0)], Style::Dashed, 1),
            // Not finite: left out.
            Series::new(
                "",
                vec![(f64::NAN, 1.0), (0.5, f64::INFINITY)],
                Style::Triangles,
                2,
            ),
        ]
    }

    #[test]
    fn a_linear_panel_with_error_bars() {
        let dir = tempfile::tempdir().unwrap();
        let s = series();
        let p = Panel {
            title: "γ vs 1/D2",
            x_label: "1/D2",
            y_label: "γ",
            series: &s,
            vlines: &[VLine { x: 0.5, color: 0 }],
            legend: Legend::LowerRight,
            ..Default::default()
        };
        let stem = dir.path().join("lin");
        write_panel(&stem, &p).unwrap();
        assert_eq!(png_size(&stem.with_extension("png")), SINGLE);
        let svg = svg_text(&stem.with_extension("svg"));
        assert!(svg.contains("mean over seeds") && svg.contains("γ"));
        // The linear ticks are labelled in the one style (0, 0.2, … on x).
        assert!(
            has_text(&svg, "0.2") && has_text(&svg, "0.4"),
            "no linear tick labels"
        );
        // Semi-log: the x = 0 point is left out on a log x axis, no error.
        let semi = Panel {
            x_log: true,
            y_log: false,
            ..p.clone()
        };
        write_panel(&stem, &semi).unwrap();
        // An empty panel with given ranges draws; without them it is an error.
        let empty = Panel {
            series: &[],
            x_range: Some((0.0, 1.0)),
            y_range: Some((1.0, 100.0)),
            y_log: true,
            ..p.clone()
        };
        write_panel(&stem, &empty).unwrap();
        assert!(write_panel(
            &stem,
            &Panel {
                series: &[],
                ..p.clone()
            }
        )
        .is_err());
        // A bad range is an error.
        let bad = Panel {
            y_range: Some((0.0, 10.0)),
            y_log: true,
            ..p.clone()
        };
        assert!(write_panel(&stem, &bad).is_err());
    }

    #[test]
    fn ranges_and_their_sharing() {
        let s = series();
        let a = Panel {
            title: "a",
            series: &s,
            ..Default::default()
        };
        let (x, y) = panel_axes(&a).unwrap();
        let (x, y) = (x.unwrap(), y.unwrap());
        // x: 0 … 0.9 with a 5% margin; y: the bars' ends (0.8 … 11.1) with a 5% margin.
        assert!(
            (x.lo + 0.045).abs() < 1e-12 && (x.hi - 0.945).abs() < 1e-12,
            "{x:?}"
        );
        assert!(
            (y.lo - 0.285).abs() < 1e-12 && (y.hi - 11.615).abs() < 1e-12,
            "{y:?}"
        );
        let other = [Series::new(
            "",
            vec![(5.0, 50.0), (6.0, 60.0)],
            Style::Points,
            0,
        )];
        let b = Panel {
            title: "b",
            series: &other,
            ..Default::default()
        };
        let c = Panel {
            title: "c",
            series: &[],
            ..Default::default()
        };
        let panels = [a.clone(), b.clone(), c.clone()];
        let axes: Vec<MaybeAxes> = panels.iter().map(|p| panel_axes(p).unwrap()).collect();
        // Unshared: the empty panel c has no range.
        assert!(resolve(&panels, axes.clone(), &Grid::new(3)).is_err());
        // Shared along the row: one x range, and c borrows it (and the y range).
        let grid = Grid {
            columns: 3,
            share_x: Share::Row,
            share_y: Share::All,
        };
        let r = resolve(&panels, axes.clone(), &grid).unwrap();
        assert_eq!(r[0].0, r[1].0);
        assert_eq!(r[0].0, r[2].0);
        assert!(r[0].0.lo < 0.0 && r[0].0.hi > 6.0);
        assert_eq!(r[0].1, r[2].1);
        // Shared by column in two columns: a and c share, b is alone.
        let grid = Grid {
            columns: 2,
            share_x: Share::Column,
            share_y: Share::Column,
        };
        let r = resolve(&panels, axes.clone(), &grid).unwrap();
        assert_eq!(r[0], r[2]);
        assert!(r[1].0.lo > 4.0);
        // A shared axis mixing linear and log: an error.
        let logged = Panel {
            x_log: true,
            ..b.clone()
        };
        let mixed = [a.clone(), logged];
        let axes: Vec<MaybeAxes> = mixed.iter().map(|p| panel_axes(p).unwrap()).collect();
        let all = Grid {
            columns: 2,
            share_x: Share::All,
            share_y: Share::None,
        };
        assert!(resolve(&mixed, axes, &all).is_err());
    }

    #[test]
    fn a_grid_writes_one_figure_of_all_cells() {
        let dir = tempfile::tempdir().unwrap();
        let s = series();
        let panels: Vec<Panel> = ["a", "b", "c"]
            .into_iter()
            .map(|title| Panel {
                title,
                x_label: "x",
                y_label: "y",
                series: &s,
                ..Default::default()
            })
            .collect();
        let stem = dir.path().join("grid");
        let grid = Grid {
            columns: 2,
            share_x: Share::Column,
            share_y: Share::Row,
        };
        write_panel_grid(&stem, &panels, &grid).unwrap();
        assert_eq!(
            png_size(&stem.with_extension("png")),
            (2 * CELL.0, 2 * CELL.1)
        );
        let svg = svg_text(&stem.with_extension("svg"));
        assert_eq!(svg.matches("mean over seeds").count(), 3);
        assert!(write_panel_grid(&stem, &panels, &Grid::new(0)).is_err());
        assert!(write_panel_grid(&stem, &[], &Grid::new(2)).is_err());
    }
}
