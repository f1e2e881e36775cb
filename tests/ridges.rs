//! The ridge analysis against sheets whose ridges are known (scores with stated tolerances),
//! its independence of bead numbering and of a rigid rotation, and `crumple ridges` on a state
//! from elsewhere (a GSD frame of a synthetic sheet, beads outside the config's wall).

use crumple::analysis::ridges::synthetic::{
    crossing, dcone, fold, random_polyhedron, score, Synthetic,
};
use crumple::analysis::ridges::{
    find_ridges, Dual, Mesh, Moduli, RidgeNetwork, RidgeOptions, SheetFields,
};
use crumple::sheet::Sheet;
use crumple::Vec3;

mod common;

const R: f64 = 40.0;

fn disc() -> Sheet {
    Sheet::disc(R + 0.9)
}

fn moduli() -> Moduli {
    Moduli::paper(1000.0, 0.9)
}

fn network_of(mesh: &Mesh, x: &[Vec3], theta_p: Option<&[f64]>) -> RidgeNetwork {
    let dual = Dual::new(mesh).unwrap();
    let fields = SheetFields::new(mesh, x, moduli(), theta_p);
    find_ridges(mesh, &dual, &fields, x, &RidgeOptions::default())
}

fn mesh_of(s: &Sheet) -> Mesh<'_> {
    Mesh::of(s)
}

/// Every case, clean and with noise of 0.03 per coordinate (hinge angles of a few degrees
/// everywhere): the tolerances the detector is held to (docs/ridges.md shows the scores).
#[test]
fn known_ridges_are_found() {
    let s = disc();
    let mesh = mesh_of(&s);
    for noise in [0.0, 0.03] {
        let cases: Vec<(Synthetic, usize)> = vec![
            (fold(&s.flat, R, 7.3, 40.0, noise), 0),
            (crossing(&s.flat, R, 40.0, noise), 0),
            (dcone(&s.flat, R, 30.0, 35.0, noise), 0),
            (random_polyhedron(&s.flat, R, 14, 14.0, 25.0, noise, 5), 2),
        ];
        for (syn, count_tol) in cases {
            let net = network_of(&mesh, &syn.x, None);
            let sc = score(&mesh, &net, &syn, 1.0);
            let msg = format!("{} noise {noise}: {sc:?}", syn.name);
            assert!(sc.precision >= 0.97, "{msg}");
            assert!(sc.recall >= 0.97, "{msg}");
            assert!(sc.worst_coverage >= 0.9, "{msg}");
            assert!(
                sc.found_ridges.abs_diff(sc.true_ridges) <= count_tol,
                "{msg}"
            );
            let rel = (sc.found_length - sc.true_length).abs() / sc.true_length;
            assert!(rel <= 0.1, "{msg}");
        }
    }
}

/// A smoothly bent sheet (the cylinder crumple starts from, and a gentle cone) has no ridge.
#[test]
fn smooth_sheets_have_no_ridges() {
    let s = disc();
    let mesh = mesh_of(&s);
    let cyl = crumple::system::initial_sheet(&s.flat, 0.0, 0.0, 60f64.to_radians(), 3);
    assert_eq!(network_of(&mesh, &cyl, None).ridges.len(), 0);
    let cone: Vec<Vec3> = s
        .flat
        .iter()
        .map(|p| Vec3::new(p.x, p.y, -0.2 * (p.x * p.x + p.y * p.y + 25.0).sqrt()))
        .collect();
    assert_eq!(network_of(&mesh, &cone, None).ridges.len(), 0);
}

/// The ridges as a numbering-free description: per ridge, its length and the reference
/// positions of its ends, sorted.
fn description(net: &RidgeNetwork, flat: &[Vec3]) -> Vec<(i64, [i64; 4])> {
    let q = |v: f64| (v * 1e6).round() as i64;
    let mut d: Vec<(i64, [i64; 4])> = net
        .ridges
        .iter()
        .map(|r| {
            let (a, b) = (
                flat[r.beads[0] as usize],
                flat[*r.beads.last().unwrap() as usize],
            );
            (q(r.length), [q(a.x), q(a.y), q(b.x), q(b.y)])
        })
        .collect();
    d.sort();
    d
}

#[test]
fn independent_of_numbering_and_rotation() {
    let s = disc();
    let mesh = mesh_of(&s);
    let syn = random_polyhedron(&s.flat, R, 14, 14.0, 25.0, 0.03, 9);
    let base = network_of(&mesh, &syn.x, None);
    assert!(base.ridges.len() > 10);
    let want = description(&base, &s.flat);

    // A rigid rotation (and translation) of the state.
    let (c, sn) = (0.6f64.cos(), 0.6f64.sin());
    let rot: Vec<Vec3> = syn
        .x
        .iter()
        .map(|p| {
            let q = Vec3::new(c * p.x - sn * p.z, p.y, sn * p.x + c * p.z);
            Vec3::new(q.x, c * q.y - sn * q.z, sn * q.y + c * q.z) + Vec3::new(3.0, -7.0, 11.0)
        })
        .collect();
    assert_eq!(description(&network_of(&mesh, &rot, None), &s.flat), want);

    // The beads renumbered (a fixed pseudo-random permutation), triangles, hinges and bonds in
    // another order.
    let n = s.flat.len();
    let mut perm: Vec<u32> = (0..n as u32).collect();
    let mut st = 12345u64;
    for i in (1..n).rev() {
        st = st
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        perm.swap(i, (st >> 33) as usize % (i + 1));
    }
    let mut flat = vec![Vec3::ZERO; n];
    let mut x = vec![Vec3::ZERO; n];
    for i in 0..n {
        flat[perm[i] as usize] = s.flat[i];
        x[perm[i] as usize] = syn.x[i];
    }
    let t = &s.topology;
    let mut triangles: Vec<[u32; 3]> = t
        .triangles
        .iter()
        .map(|tr| tr.map(|b| perm[b as usize]))
        .collect();
    let mut hinges: Vec<[u32; 4]> = t
        .hinges
        .iter()
        .map(|h| h.map(|b| perm[b as usize]))
        .collect();
    let mut bonds: Vec<[u32; 2]> = t
        .bonds
        .iter()
        .map(|b| b.map(|i| perm[i as usize]))
        .collect();
    triangles.reverse();
    hinges.reverse();
    bonds.reverse();
    let mesh2 = Mesh {
        flat: &flat,
        triangles: &triangles,
        hinges: &hinges,
        bonds: &bonds,
    };
    let other = network_of(&mesh2, &x, None);
    assert_eq!(description(&other, &flat), want);
    // And the same energies per ridge (sums in another order: equal to rounding).
    let energies = |net: &RidgeNetwork, flat: &[Vec3]| {
        let mut e: Vec<(i64, f64)> = net
            .ridges
            .iter()
            .map(|r| {
                (
                    (flat[r.beads[0] as usize].x * 1e6).round() as i64 * 1_000_000
                        + (flat[r.beads[0] as usize].y * 1e3).round() as i64,
                    r.e_bend + r.e_stretch,
                )
            })
            .collect();
        e.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        e
    };
    for (a, b) in energies(&base, &s.flat).iter().zip(energies(&other, &flat)) {
        assert!(
            (a.1 - b.1).abs() <= 1e-9 * a.1.abs().max(1.0),
            "{a:?} vs {b:?}"
        );
    }
}

/// Energies: every hinge's and bond's energy is either a ridge's or the facets', never both.
#[test]
fn band_energies_add_up() {
    let s = disc();
    let mesh = mesh_of(&s);
    let syn = random_polyhedron(&s.flat, R, 14, 14.0, 25.0, 0.03, 5);
    let net = network_of(&mesh, &syn.x, None);
    let ridges: f64 = net.ridges.iter().map(|r| r.e_bend + r.e_stretch).sum();
    let total = net.total_energy.0 + net.total_energy.1;
    let facets = net.facet_energy.0 + net.facet_energy.1;
    assert!(ridges > 0.0 && facets > 0.0);
    assert!(
        ((ridges + facets) - total).abs() <= 1e-9 * total,
        "{ridges} + {facets} vs {total}"
    );
}

/// `crumple ridges` on a GSD frame of a synthetic sheet whose stored wall (radius 5) is far
/// inside the sheet: the wall plays no part; the outputs are written and the labelled frame
/// reads back.
#[test]
fn cli_on_a_gsd_frame_from_elsewhere() {
    let dir = tempfile::tempdir().unwrap();
    let s = Sheet::disc(20.0 + 0.9);
    let syn = crossing(&s.flat, 20.0, 40.0, 0.02);
    let t = &s.topology;
    let frame = crumple::io::frame::Frame {
        step: 7,
        time: 0.0,
        r_wall: 5.0,
        positions: &syn.x,
        bonds: &t.bonds,
        triangles: &t.triangles,
        bead_fields: &[],
        triangle_fields: &[],
        bead_diameter: Some(0.9),
    };
    let gsd = dir.path().join("sheet.gsd");
    let mut w = crumple::io::gsd::GsdWriter::create(&gsd).unwrap();
    w.write_frame(&frame).unwrap();
    drop(w);
    let cfg = dir.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[sheet]\nr0 = 20.0\n[material]\nk_bend = 1000.0\n[stop]\nd1 = 0.3\n",
    )
    .unwrap();
    let out = dir.path().join("out");
    // `crumple ridges GSD --config CFG ARGS…`.
    let ridges = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_crumple"))
            .args([
                "ridges",
                gsd.to_str().unwrap(),
                "--config",
                cfg.to_str().unwrap(),
            ])
            .args(args)
            .output()
            .unwrap()
    };
    let o = ridges(&["--json", "--no-d2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j[0]["n_ridges"], 4, "{j}");
    assert_eq!(j[0]["step"], 7);
    for f in [
        "ridges.csv",
        "vertices.csv",
        "ridges.json",
        "network.vtp",
        "network.gsd",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let head = std::fs::read_to_string(out.join("ridges.csv")).unwrap();
    assert!(head.starts_with("id,length,length_3d,e_bend,e_stretch,mean_angle_deg,max_angle_deg,n_hinges,vertex_a,vertex_b\n"));
    assert_eq!(head.lines().count(), 5);
    let r = crumple::io::gsd::GsdReader::open(&out.join("network.gsd")).unwrap();
    let ridge = r.chunk(0, "log/particles/ridge").unwrap().to_f64().unwrap();
    assert_eq!(ridge.len(), s.beads());
    let on: std::collections::BTreeSet<i64> = ridge.iter().map(|&v| v as i64).collect();
    assert_eq!(on, [-1, 0, 1, 2, 3].into_iter().collect());
    // The official reader sees the labels.
    if common::peer_available(
        "python3",
        &["-c", "import gsd.hoomd"],
        "the gsd Python package",
    ) {
        let script = "import sys, gsd.hoomd\nf = gsd.hoomd.open(sys.argv[1])[0]\nr = f.log['particles/ridge']\nprint(len(f.log['particles/facet']), int(r.max()) + 1)";
        let o = std::process::Command::new("python3")
            .args(["-c", script])
            .arg(out.join("network.gsd"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(
            String::from_utf8_lossy(&o.stdout).trim(),
            format!("{} 4", s.beads())
        );
    }
    // A bad option is refused by name.
    let o = ridges(&["--band=-1"]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("band = -1"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
