//! The moment–angle curve of one plastic hinge, load → unload → reload → further load → reverse,
//! computed with crumple's `Bending` term and compared with the analytic bilinear law.
//!
//!     cargo run --release --example plasticity_curve
//!
//! writes docs/figures/plasticity_moment_angle.{csv,png,svg}; see docs/plasticity.md. The same
//! drive is checked point by point in tests/plasticity_hinge.rs.

use anyhow::{anyhow, Context, Result};
use crumple::energy::bending::Bending;
use crumple::energy::plasticity::PlasticLaw;
use crumple::moduli::{k_stretch_from_k_bend, Moduli};
use crumple::sheet::Sheet;
use crumple::Vec3;
use glam::DQuat;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::fmt::Write as _;
use std::path::PathBuf;

/// DejaVu Sans, shipped in the repository so the figure does not depend on system fonts.
const FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// The paper's law: yield at 10°, stiffness halved beyond it.
const YIELD_DEG: f64 = 10.0;
const HARDENING: f64 = 0.5;
/// Turning points of the drive (degrees), starting from a flat virgin hinge.
const PATH_DEG: [f64; 5] = [40.0, 0.0, 40.0, 60.0, -30.0];
const STEP_DEG: f64 = 0.25;
/// Central-difference half-step for M = dE/dθ (radians).
const DELTA: f64 = 1e-5;

struct Row {
    theta_deg: f64,
    moment: f64,
    moment_analytic: f64,
    theta_p_deg: f64,
}

fn main() -> Result<()> {
    // κ̃ of the paper's k_B = 1000 (the curve is plotted as M/κ̃, so this only sets the scale).
    let kappa =
        Moduli::from_continuum(1000.0, k_stretch_from_k_bend(1000.0, 0.9), 0.9).kappa_lattice;
    let law = PlasticLaw {
        yield_angle: YIELD_DEG.to_radians(),
        hardening: HARDENING,
    };

    // The smallest disc (7 beads); hinge 0 is driven by rotating its wing d about b→c, which
    // sets its angle exactly. Other hinges touching d bend too; only hinge 0 is measured.
    let sheet = Sheet::disc(1.0);
    let topo = &sheet.topology;
    let h = 0;
    let [_, ib, ic, id] = topo.hinges[h].map(|k| k as usize);
    let b = sheet.flat[ib];
    let axis = (sheet.flat[ic] - b).normalize();
    let positions = |theta: f64| {
        let mut x = sheet.flat.clone();
        x[id] = b + DQuat::from_axis_angle(axis, theta) * (sheet.flat[id] - b);
        x
    };

    let mut bend = Bending::new(kappa, Some(law), topo.hinges.len());
    let mut rows = Vec::new();
    let mut turning: Vec<f64> = Vec::new();
    let mut from = 0.0f64;
    let mut f = vec![Vec3::ZERO; sheet.beads()];
    // Segment 0 also records the flat start, θ = 0.
    for (seg, &to) in PATH_DEG.iter().enumerate() {
        let n = ((to - from).abs() / STEP_DEG).round() as usize;
        let first = if seg == 0 { 0 } else { 1 };
        for k in first..=n {
            let theta_deg = from + (to - from) * k as f64 / n as f64;
            let theta = theta_deg.to_radians();
            let x = positions(theta);
            // One "step": the return map at the new positions, then the forces.
            f.iter_mut().for_each(|v| *v = Vec3::ZERO);
            bend.add_forces_checked(topo, &x, &mut f, true)
                .map_err(|e| anyhow!("{e:?}"))?;
            // M = dE/dθ of hinge h at the frozen plastic state.
            let ep = bend.hinge_energy(topo, &positions(theta + DELTA), h);
            let em = bend.hinge_energy(topo, &positions(theta - DELTA), h);
            let mut hist = turning.clone();
            hist.push(theta);
            rows.push(Row {
                theta_deg,
                moment: (ep - em) / (2.0 * DELTA),
                moment_analytic: kappa * law.analytic_elastic_angle(&hist).sin(),
                theta_p_deg: bend.theta_p[h].to_degrees(),
            });
        }
        turning.push(to.to_radians());
        from = to;
    }
    let worst = rows
        .iter()
        .map(|r| (r.moment - r.moment_analytic).abs() / kappa)
        .fold(0.0f64, f64::max);

    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("docs/figures");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let csv = dir.join("plasticity_moment_angle.csv");
    let mut text = String::from("theta_deg,moment,moment_analytic,theta_p_deg\n");
    for r in &rows {
        writeln!(
            text,
            "{},{:.12e},{:.12e},{}",
            r.theta_deg, r.moment, r.moment_analytic, r.theta_p_deg
        )?;
    }
    std::fs::write(&csv, text).with_context(|| format!("writing {}", csv.display()))?;

    // The analytic line, densely along the same path.
    let mut line = vec![(0.0, 0.0)];
    let mut turning: Vec<f64> = Vec::new();
    let mut from = 0.0f64;
    for &to in &PATH_DEG {
        let n = ((to - from).abs() / 0.05).round() as usize;
        for k in 1..=n {
            let t = from + (to - from) * k as f64 / n as f64;
            let mut hist = turning.clone();
            hist.push(t.to_radians());
            line.push((t, law.analytic_elastic_angle(&hist).sin()));
        }
        turning.push(to.to_radians());
        from = to;
    }
    // Simulated points every 1° (every 4th increment) keep the markers apart.
    let sim: Vec<(f64, f64)> = rows
        .iter()
        .step_by(4)
        .map(|r| (r.theta_deg, r.moment / kappa))
        .collect();

    // Where plastic flow starts on each branch: the last increment before θ_p moves.
    let mut onsets = Vec::new();
    let (mut prev_tp, mut prev, mut was_flowing) = (0.0, (0.0, 0.0), false);
    for r in &rows {
        let flowing = (r.theta_p_deg - prev_tp).abs() > 1e-9;
        if flowing && !was_flowing {
            onsets.push(prev);
        }
        (prev_tp, prev, was_flowing) = (r.theta_p_deg, (r.theta_deg, r.moment / kappa), flowing);
    }

    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
        .map_err(|_| anyhow!("the embedded DejaVu Sans is not a valid font"))?;
    let png = dir.join("plasticity_moment_angle.png");
    let svg = dir.join("plasticity_moment_angle.svg");
    plot(
        BitMapBackend::new(&png, (1200, 800)).into_drawing_area(),
        &line,
        &sim,
        &onsets,
    )?;
    plot(
        SVGBackend::new(&svg, (1200, 800)).into_drawing_area(),
        &line,
        &sim,
        &onsets,
    )?;
    println!(
        "{} points, max |M − M_analytic|/κ̃ = {worst:.2e}; wrote {}, {}, {}",
        rows.len(),
        csv.display(),
        png.display(),
        svg.display()
    );
    Ok(())
}

fn plot<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    line: &[(f64, f64)],
    sim: &[(f64, f64)],
    onsets: &[(f64, f64)],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("drawing: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1, y0, y1) = (-35.0, 65.0, -0.8, 0.7);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "One plastic hinge: moment vs angle (yield at θy = 10°, stiffness × s = ½ beyond)",
            ("sans-serif", 30),
        )
        .margin(20)
        .x_label_area_size(70)
        .y_label_area_size(90)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("hinge angle θ (degrees)")
        // κ is the lattice dihedral constant κ̃: plotters lays text out glyph by glyph and would
        // misplace the combining tilde.
        .y_desc("moment M / κ")
        .axis_desc_style(("sans-serif", 26))
        .label_style(("sans-serif", 20))
        .x_labels(11)
        .y_labels(16)
        .x_label_formatter(&|v: &f64| format!("{v:.0}"))
        .y_label_formatter(&|v: &f64| {
            if v.abs() < 1e-9 {
                "0".into()
            } else {
                format!("{v:.1}")
            }
        })
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(err)?;

    // Axes through the origin.
    let grey = RGBColor(90, 90, 90);
    chart
        .draw_series(LineSeries::new(
            [(x0, 0.0), (x1, 0.0)],
            grey.stroke_width(1),
        ))
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, y0), (0.0, y1)],
            grey.stroke_width(1),
        ))
        .map_err(err)?;

    let blue = RGBColor(31, 90, 200);
    chart
        .draw_series(LineSeries::new(line.iter().copied(), blue.stroke_width(2)))
        .map_err(err)?
        .label("analytic bilinear law, M = κ sin φ(θ)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], blue.stroke_width(2)));
    let red = RGBColor(210, 40, 40);
    chart
        .draw_series(sim.iter().map(|&p| Circle::new(p, 5, red.stroke_width(2))))
        .map_err(err)?
        .label("crumple Bending term, one hinge: dE/dθ")
        .legend(move |(x, y)| Circle::new((x + 15, y), 5, red.stroke_width(2)));

    // The yield angle, and where each branch starts to yield.
    let green = RGBColor(0, 140, 0);
    chart
        .draw_series(DashedLineSeries::new(
            [(YIELD_DEG, y0), (YIELD_DEG, y1)],
            10,
            8,
            green.stroke_width(2),
        ))
        .map_err(err)?
        .label("initial yield angle θy = 10°")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 30, y)], green.stroke_width(2)));
    chart
        .draw_series(
            onsets
                .iter()
                .map(|&p| TriangleMarker::new(p, 9, green.filled())),
        )
        .map_err(err)?
        .label("onset of yield: |φ| = φc")
        .legend(move |(x, y)| TriangleMarker::new((x + 15, y), 9, green.filled()));

    // Branch labels, in drive order.
    let label = ("sans-serif", 22).into_font().color(&BLACK);
    let right = label.clone().pos(Pos::new(HPos::Right, VPos::Center));
    for (text, at, style) in [
        ("1: load 0→40°", (17.0, 0.40), &label),
        ("2: unload 40°→0, 3: reload 0→40°", (-1.5, -0.235), &right),
        ("4: load 40°→60°", (44.0, 0.62), &label),
        ("5: reverse 60°→−30°", (-11.5, -0.53), &right),
    ] {
        chart
            .draw_series(std::iter::once(Text::new(text, at, style.clone())))
            .map_err(err)?;
    }

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .margin(15)
        .label_font(("sans-serif", 22))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}
