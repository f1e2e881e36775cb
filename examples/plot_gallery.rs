//! One figure of each kind added to `crumple::analysis::plot`, drawn from made-up data so a reader
//! can look at them: `cargo run --release --example plot_gallery -- OUTDIR`.
//!
//! - `network_disc`: 1200 random short ridges on a disc of radius 20 over a grid of "beads",
//!   coloured by length (log colour scale);
//! - `network_chords`: 5000 chords of the disc, linear colour scale (timed);
//! - `network_empty`: an empty network (axes and colour bar only);
//! - `panel_errorbars`: a linear panel of means with error bars and a fitted line;
//! - `loglog_errorbars`: a log–log panel with error bars;
//! - `grid_fig4`: two linear panels side by side sharing the x range (γ and E_B/E_S vs 1/D2);
//! - `grid_fig5`: three log–log panels vs D2 in a 2 × 2 grid sharing x by column.

use crumple::analysis::plot::{
    write_loglog, write_network, write_panel, write_panel_grid, Grid, Legend, LogLog, Network,
    Panel, Polyline, Series, Share, Style, VLine,
};
use std::path::PathBuf;
use std::time::Instant;

/// A small deterministic generator (xorshift64*), uniform in [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn main() -> Result<(), String> {
    let out = PathBuf::from(
        std::env::args()
            .nth(1)
            .ok_or("usage: plot_gallery OUTDIR")?,
    );
    std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    let mut rng = Lcg(0x9E37_79B9_7F4A_7C15);

    // The reference disc of radius 20: random short "ridges" (three-point polylines, bent a
    // little) coloured by length on a log scale, over a square grid of "beads".
    let r = 20.0;
    let mut ridges = Vec::new();
    while ridges.len() < 1200 {
        let (x, y) = (r * (2.0 * rng.next() - 1.0), r * (2.0 * rng.next() - 1.0));
        let (a, len) = (
            rng.next() * std::f64::consts::TAU,
            0.5 * 40f64.powf(rng.next()),
        );
        let q = (x + len * a.cos(), y + len * a.sin());
        if x * x + y * y > r * r || q.0 * q.0 + q.1 * q.1 > r * r {
            continue;
        }
        let bend = 0.15 * len * (rng.next() - 0.5);
        let m = (
            0.5 * (x + q.0) - bend * a.sin(),
            0.5 * (y + q.1) + bend * a.cos(),
        );
        ridges.push(Polyline {
            points: vec![(x, y), m, q],
            value: len,
        });
    }
    let beads: Vec<(f64, f64)> = (-40..=40)
        .flat_map(|i| (-40..=40).map(move |j| (0.5 * i as f64, 0.5 * j as f64)))
        .filter(|(x, y)| x * x + y * y <= r * r)
        .collect();
    write_network(
        &out.join("network_disc"),
        &Network {
            title: "1200 random ridges on the reference disc",
            x_label: "x",
            y_label: "y",
            polylines: &ridges,
            background: &beads,
            color_label: "ridge length",
            log_color: true,
        },
    )?;
    // Timing: 5000 chords of the disc, linear colour scale.
    let chords: Vec<Polyline> = (0..5000)
        .map(|_| {
            let (a, b) = (
                rng.next() * std::f64::consts::TAU,
                rng.next() * std::f64::consts::TAU,
            );
            let (p, q) = ((r * a.cos(), r * a.sin()), (r * b.cos(), r * b.sin()));
            let len = ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
            Polyline {
                points: vec![p, q],
                value: len,
            }
        })
        .collect();
    let t = Instant::now();
    write_network(
        &out.join("network_chords"),
        &Network {
            title: "5000 chords",
            x_label: "x",
            y_label: "y",
            polylines: &chords,
            background: &beads,
            color_label: "chord length",
            log_color: false,
        },
    )?;
    println!(
        "network_chords (5000 polylines, {} beads): {:.3} s for PNG + SVG",
        beads.len(),
        t.elapsed().as_secs_f64()
    );
    write_network(
        &out.join("network_empty"),
        &Network {
            title: "empty network",
            x_label: "x",
            y_label: "y",
            polylines: &[],
            background: &[],
            color_label: "ridge energy E",
            log_color: false,
        },
    )?;

    // Means over seeds with error bars, and a fit.
    let inv_d2: Vec<f64> = (0..8).map(|k| 1.2 + 0.25 * k as f64).collect();
    let mean: Vec<(f64, f64)> = inv_d2
        .iter()
        .map(|&x| (x, 0.6 * x - 0.3 + 0.05 * (rng.next() - 0.5)))
        .collect();
    let sd: Vec<f64> = (0..8).map(|_| 0.03 + 0.05 * rng.next()).collect();
    let gamma = [
        Series::new("mean over 5 seeds", mean.clone(), Style::Points, 0).with_y_spread(&sd),
        Series::new(
            "fit 0.6 x − 0.3",
            vec![(1.2, 0.42), (2.95, 1.47)],
            Style::Dashed,
            1,
        ),
    ];
    write_panel(
        &out.join("panel_errorbars"),
        &Panel {
            title: "γ vs 1/D2 (linear)",
            x_label: "1/D2",
            y_label: "γ",
            series: &gamma,
            vlines: &[VLine { x: 2.0, color: 2 }],
            legend: Legend::UpperLeft,
            ..Default::default()
        },
    )?;
    let pts: Vec<(f64, f64)> = (0..10)
        .map(|k| (1.5f64.powi(k), 2.0 * 1.5f64.powf(0.7 * k as f64)))
        .collect();
    let rel: Vec<(f64, f64)> = pts.iter().map(|&(_, y)| (y / 1.3, y * 1.3)).collect();
    write_loglog(
        &out.join("loglog_errorbars"),
        &LogLog {
            title: "log–log with error bars",
            x_label: "R",
            y_label: "W",
            series: &[Series::new("data ×/÷ 1.3", pts, Style::Triangles, 3).with_y_err(rel)],
            vlines: &[],
            legend: Legend::UpperLeft,
        },
    )?;

    // Fig. 4b,c: two linear panels sharing the x axis.
    let eb: Vec<(f64, f64)> = inv_d2.iter().map(|&x| (x, 0.2 + 0.1 * x * x)).collect();
    let eb_sd: Vec<f64> = (0..8).map(|k| 0.02 + 0.01 * k as f64).collect();
    let ratio = [Series::new("E_B/E_S", eb, Style::Triangles, 1).with_y_spread(&eb_sd)];
    let fig4 = [
        Panel {
            title: "(b) γ",
            x_label: "1/D2",
            y_label: "γ",
            series: &gamma,
            legend: Legend::UpperLeft,
            ..Default::default()
        },
        Panel {
            title: "(c) E_B/E_S",
            x_label: "1/D2",
            y_label: "E_B/E_S",
            series: &ratio,
            legend: Legend::UpperLeft,
            y_range: Some((0.0, 1.2)),
            ..Default::default()
        },
    ];
    write_panel_grid(
        &out.join("grid_fig4"),
        &fig4,
        &Grid {
            columns: 2,
            share_x: Share::Row,
            share_y: Share::None,
        },
    )?;

    // Fig. 5: N ℓ0², ℓ0, ε vs D2 on log–log axes.
    let d2: Vec<f64> = (0..7).map(|k| 0.08 * 1.4f64.powi(k)).collect();
    let mk = |f: &dyn Fn(f64) -> f64, label: &str, c: usize| {
        let pts: Vec<(f64, f64)> = d2.iter().map(|&x| (x, f(x))).collect();
        let err: Vec<(f64, f64)> = pts.iter().map(|&(_, y)| (0.85 * y, 1.15 * y)).collect();
        vec![Series::new(label, pts, Style::Points, c).with_y_err(err)]
    };
    let nl = mk(&|x| 30.0 * x.powf(0.8), "N ℓ0²", 0);
    let l0 = mk(&|x| 4.0 * x.powf(-0.3), "ℓ0", 1);
    let eps = mk(&|x| 0.02 * x.powf(1.5), "ε", 2);
    let log = |title, y_label, series| Panel {
        title,
        x_label: "D2",
        y_label,
        x_log: true,
        y_log: true,
        series,
        legend: Legend::LowerRight,
        ..Default::default()
    };
    let fig5 = [
        log("(a) N ℓ0²", "N ℓ0²", &nl),
        log("(b) ℓ0", "ℓ0", &l0),
        log("(c) ε", "ε", &eps),
    ];
    write_panel_grid(
        &out.join("grid_fig5"),
        &fig5,
        &Grid {
            columns: 2,
            share_x: Share::Column,
            share_y: Share::None,
        },
    )?;
    println!("figures -> {}", out.display());
    Ok(())
}
