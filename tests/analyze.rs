//! `crumple analyze` on a real run: density.csv has a row per state snapshot with the columns
//! the issue names, D2 follows its definition from the row's own volumes, the work table is the
//! integral of the run's own thermo.csv, the fit tables and figures exist, bad options are
//! refused.

mod common;

use std::collections::HashMap;
use std::process::Command;

/// The numeric cells of a CSV file by column name (text cells left out).
fn read_table(path: &std::path::Path) -> Vec<HashMap<String, f64>> {
    let mut rd = csv::Reader::from_path(path).unwrap();
    let head = rd.headers().unwrap().clone();
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            head.iter()
                .zip(r.iter())
                .filter_map(|(h, v)| v.parse::<f64>().ok().map(|x| (h.to_string(), x)))
                .collect()
        })
        .collect()
}

#[test]
fn analyze_writes_density_table_and_figures() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_crumple");
    let run = common::run_cli(
        bin,
        dir.path(),
        "[sheet]\nr0 = 8.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.3\n[output]\nthermo_every = 250\nsnapshot_every = 0\nsnapshot_d1 = [0.1, 0.2]\n",
    );
    let out = Command::new(bin).arg("analyze").arg(&run).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let mut rd = csv::Reader::from_path(run.join("analysis/density.csv")).unwrap();
    let head = rd.headers().unwrap().clone();
    for k in [
        "step",
        "r_wall",
        "p_star",
        "d1",
        "d2",
        "v_void_frac",
        "v_wedged_frac",
    ] {
        assert!(head.iter().any(|h| h == k), "column {k}");
    }
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    // Step 0, D1 = 0.1, 0.2 and the last step (D1 = 0.3).
    assert_eq!(rows.len(), 4);
    let get = |r: &csv::StringRecord, k: &str| -> f64 {
        r[head.iter().position(|h| h == k).unwrap()]
            .parse()
            .unwrap()
    };
    let (r0, h) = (8.0f64, 0.9f64);
    let mut last_d1 = 0.0;
    for r in &rows {
        let v = 4.0 / 3.0 * std::f64::consts::PI * get(r, "r_wall").powi(3);
        let d2 = std::f64::consts::PI * r0 * r0 * h
            / (v - get(r, "void_volume") + get(r, "wedged_volume"));
        assert!((get(r, "d2") - d2).abs() < 1e-9 * d2);
        assert!(get(r, "d1") > last_d1);
        last_d1 = get(r, "d1");
        let f = get(r, "v_void_frac");
        assert!((0.0..1.0).contains(&f));
    }
    // Compression squeezes the void out.
    assert!(get(&rows[3], "v_void_frac") < get(&rows[1], "v_void_frac"));
    assert!((get(&rows[3], "d1") - 0.3).abs() < 1e-9);
    for f in [
        "d1_vs_pstar.png",
        "d1_vs_pstar.svg",
        "d2_vs_pstar.png",
        "d2_vs_pstar.svg",
        "work_vs_r.png",
        "work_vs_r.svg",
        "void_cross_section.png",
        "fits.csv",
        "whole_range.csv",
        "work.csv",
        "work_fit.csv",
    ] {
        assert!(run.join("analysis").join(f).exists(), "{f}");
    }
    // The overlay figures have the volume-fraction panel below: taller than one panel.
    let png = std::fs::read(run.join("analysis/d1_vs_pstar.png")).unwrap();
    let height = u32::from_be_bytes([png[20], png[21], png[22], png[23]]);
    assert!(height > 850, "height {height}");

    // work.csv: W is Σ P ΔV over the run's own thermo rows, E_stored the sum of its terms.
    let thermo = read_table(&run.join("thermo.csv"));
    let work = read_table(&run.join("analysis/work.csv"));
    assert_eq!(work.len(), thermo.len());
    let mut w = 0.0;
    for k in 0..thermo.len() {
        if k > 0 {
            let (ra, rb) = (thermo[k - 1]["r_wall"], thermo[k]["r_wall"]);
            w += thermo[k]["pressure"] * 4.0 / 3.0
                * std::f64::consts::PI
                * (ra.powi(3) - rb.powi(3));
        }
        assert_eq!(work[k]["step"], thermo[k]["step"]);
        assert!((work[k]["w_integral"] - w).abs() <= 1e-9 * w.abs().max(1.0));
        let stored = thermo[k]["e_stretch"] + thermo[k]["e_bend"] + thermo[k]["e_wca"];
        assert!((work[k]["e_stored"] - stored).abs() <= 1e-9 * stored.abs().max(1.0));
    }
    assert!(w > 0.0, "the wall did work");
    // Without the engine's w_wall column the integral is the W used.
    if !thermo[0].contains_key("w_wall") {
        assert_eq!(
            work.last().unwrap()["w"],
            work.last().unwrap()["w_integral"]
        );
    }

    // The fit tables: every whole-range row names a known form, the best has ΔAICc = 0 and
    // the Akaike weights of a density series sum to 1.
    let mut rd = csv::Reader::from_path(run.join("analysis/whole_range.csv")).unwrap();
    let head = rd.headers().unwrap().clone();
    let col = |k: &str| head.iter().position(|h| h == k).unwrap();
    let mut weights: std::collections::BTreeMap<String, f64> = Default::default();
    for r in rd.records() {
        let r = r.unwrap();
        assert!(
            ["power_law", "free_volume", "divergent", "doolittle"].contains(&&r[col("form")]),
            "{r:?}"
        );
        if &r[col("best")] == "true" {
            assert_eq!(r[col("delta_aicc")].parse::<f64>().unwrap(), 0.0);
        }
        *weights.entry(r[col("density")].to_string()).or_default() +=
            r[col("weight")].parse::<f64>().unwrap();
    }
    assert!(weights.contains_key("d1_thermo"), "{weights:?}");
    for (d, w) in &weights {
        assert!((w - 1.0).abs() < 1e-9, "{d}: weights sum to {w}");
    }
    let fits = std::fs::read_to_string(run.join("analysis/fits.csv")).unwrap();
    assert!(fits.starts_with("run,density,s,"), "{fits}");
    let work_fit = std::fs::read_to_string(run.join("analysis/work_fit.csv")).unwrap();
    assert!(work_fit.starts_with("run,e,e_lo,e_hi,"), "{work_fit}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("work: W = "), "{stdout}");

    // The voxel check: the void again at half the voxel, a row per snapshot.
    let fig = dir.path().join("figs");
    let out = Command::new(bin)
        .arg("analyze")
        .arg(&run)
        .args(["--voxel-check", "--whole-range", "1e-3:1e3", "--figures"])
        .arg(&fig)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let check = read_table(&run.join("analysis/voxel_check.csv"));
    let density = read_table(&run.join("analysis/density.csv"));
    assert_eq!(check.len(), 4);
    for (c, d) in check.iter().zip(&density) {
        assert_eq!(c["step"], d["step"]);
        assert_eq!(c["voxel"], d["voxel"]);
        assert_eq!(c["void_volume"], d["void_volume"]);
        // (A dense ball fills the wall at the envelope's resolution: no void, no relative change.)
        if c["void_volume"] > 0.0 {
            let rel = (c["void_volume_half"] - c["void_volume"]) / c["void_volume"];
            assert!((c["void_rel_change"] - rel).abs() < 1e-12, "{c:?}");
        }
        // The void of the finer grid, with the row's own wall and wedged volume, gives d2_half.
        let v = 4.0 / 3.0 * std::f64::consts::PI * d["r_wall"].powi(3);
        let d2 =
            std::f64::consts::PI * r0 * r0 * h / (v - c["void_volume_half"] + d["wedged_volume"]);
        assert!((c["d2_half"] - d2).abs() < 1e-9 * d2, "{c:?}");
    }
    assert!(fig.join("whole_range.csv").exists() && fig.join("d2_vs_pstar.svg").exists());

    // The envelope probe is a fixed fraction of each snapshot's wall radius; a fixed probe with
    // the open pores at the same radius computes the same void twice; the envelope (a larger
    // probe, 0.35 R ≥ 1.5 here) reaches less than a probe of 0.5: an opening by a larger ball
    // lies inside the opening by a smaller one.
    for d in &density {
        let f = crumple::analysis::density::ENVELOPE_FRACTION;
        assert!((d["probe_radius"] - f * d["r_wall"]).abs() < 1e-12, "{d:?}");
        assert!((d["voxel"] - (0.9f64).min(d["probe_radius"] / 4.0)).abs() < 1e-12);
        assert!(
            !d.contains_key("d2_pores"),
            "no pores column without --pores"
        );
    }
    let envelope = density.clone();
    let out = Command::new(bin)
        .arg("analyze")
        .arg(&run)
        .args(["--probe", "0.5", "--pores", "0.5"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fixed = read_table(&run.join("analysis/density.csv"));
    for (f, e) in fixed.iter().zip(&envelope) {
        assert_eq!(f["probe_radius"], 0.5);
        assert!(e["probe_radius"] > 0.5);
        assert_eq!(f["voxel"], 0.225);
        assert_eq!(f["pore_volume"], f["void_volume"]);
        assert_eq!(f["d2_pores"], f["d2"]);
        assert!(
            e["void_volume"] <= 1.02 * f["void_volume"] + 1.0,
            "envelope {e:?} against probe 0.5 {f:?}"
        );
    }
    // Bad options are refused with exit code 2, naming the option, its value and what is
    // allowed.
    for (opt, v, says) in [
        ("--probe-fraction", "1.5", "(0, 1)"),
        ("--probe", "0", "must be > 0"),
        ("--pores", "0", "must be > 0"),
        ("--fit-range", "0.5:0.1", "0 < LO < HI"),
        ("--whole-range", "x:1", "0 < LO < HI"),
        ("--whole-range", "0:1", "0 < LO < HI"),
    ] {
        let out = Command::new(bin)
            .arg("analyze")
            .arg(&run)
            .args([opt, v])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{opt} {v}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(opt) && err.contains(says) && err.contains(v),
            "{err}"
        );
    }

    // A directory that is no run: a clear error, exit code 2, no panic.
    let out = Command::new(bin)
        .arg("analyze")
        .arg(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        err.contains("config.toml") && !err.contains("panicked"),
        "{err}"
    );
}
