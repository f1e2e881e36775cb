//! The ridge detector on sheets whose ridges are known (docs/ridges.md): prints one score row
//! per case (`cargo run --release --example ridge_validation [-- OUT_DIR]`), and with OUT_DIR
//! writes each case's state as `CASE.vtp` with the facet and ridge labels for ParaView.

use crumple::analysis::ridges::synthetic::{crossing, dcone, fold, random_polyhedron, score};
use crumple::analysis::ridges::{find_ridges, Dual, Mesh, Moduli, RidgeOptions, SheetFields};
use crumple::io::frame::{Field, Frame};
use crumple::sheet::Sheet;

fn main() {
    let out = std::env::args().nth(1).map(std::path::PathBuf::from);
    let r = 40.0;
    let sheet = Sheet::disc(r + 0.9);
    let t = &sheet.topology;
    let mesh = Mesh {
        flat: &sheet.flat,
        triangles: &t.triangles,
        hinges: &t.hinges,
        bonds: &t.bonds,
    };
    let dual = Dual::new(&mesh).expect("the disc's topology");
    let m = crumple::moduli::Moduli::from_continuum(
        1000.0,
        crumple::moduli::k_stretch_from_k_bend(1000.0, 0.9),
        0.9,
    );
    let moduli = Moduli {
        kappa: m.kappa_lattice,
        k: m.k_lattice,
    };
    let opts = RidgeOptions::default();
    println!("case,noise,true_ridges,found_ridges,true_length,found_length,precision,recall,worst_coverage,ms");
    for noise in [0.0, 0.03] {
        let cases = [
            fold(&sheet.flat, r, 7.3, 40.0, noise),
            crossing(&sheet.flat, r, 40.0, noise),
            dcone(&sheet.flat, r, 30.0, 35.0, noise),
            random_polyhedron(&sheet.flat, r, 14, 14.0, 25.0, noise, 5),
        ];
        for syn in cases {
            let start = std::time::Instant::now();
            let fields = SheetFields::new(&mesh, &syn.x, moduli, None);
            let net = find_ridges(&mesh, &dual, &fields, &syn.x, &opts);
            let ms = start.elapsed().as_secs_f64() * 1e3;
            let s = score(&mesh, &net, &syn, 1.0);
            if std::env::var("DBG").is_ok() {
                let mut th: Vec<f64> = fields
                    .theta
                    .iter()
                    .map(|t| t.abs().to_degrees())
                    .filter(|&t| t > 0.5)
                    .collect();
                th.sort_by(f64::total_cmp);
                let fc =
                    crumple::analysis::ridges::fields::curvature(&dual, &fields.theta, opts.smooth);
                let fmax = fc.iter().cloned().fold(0.0, f64::max).to_degrees();
                for seg in &syn.segments {
                    println!(
                        "  seg {:?} len {:.1}",
                        seg,
                        (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1])
                    );
                }
                for r in &net.ridges {
                    println!(
                        "  ridge len {:.1} mean {:.1} from {:?} to {:?}",
                        r.length,
                        r.mean_angle_deg,
                        sheet.flat[r.beads[0] as usize],
                        sheet.flat[*r.beads.last().unwrap() as usize]
                    );
                }
                println!(
                    "{}: basins {} facets {} bent hinges {} (angles {:?}) fmax {fmax:.2}",
                    s.case,
                    net.n_basins,
                    net.n_facets,
                    th.len(),
                    &th[th.len().saturating_sub(8)..]
                );
            }
            println!(
                "{},{noise},{},{},{:.1},{:.1},{:.3},{:.3},{:.3},{ms:.1}",
                s.case,
                s.true_ridges,
                s.found_ridges,
                s.true_length,
                s.found_length,
                s.precision,
                s.recall,
                s.worst_coverage
            );
            if let Some(dir) = &out {
                std::fs::create_dir_all(dir).unwrap();
                let (facet, ridge) = net.bead_labels(&mesh, &dual);
                let fields = [Field::new("facet", facet), Field::new("ridge", ridge)];
                let frame = Frame {
                    step: 0,
                    time: 0.0,
                    r_wall: r,
                    positions: &syn.x,
                    bonds: &t.bonds,
                    triangles: &t.triangles,
                    bead_fields: &fields,
                    triangle_fields: &[],
                };
                let path = dir.join(format!("{}_{noise}.vtp", s.case));
                crumple::io::vtk::write_vtp(&path, &frame).unwrap();
            }
        }
    }
}
