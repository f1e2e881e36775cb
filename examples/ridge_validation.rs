//! The ridge detector on sheets whose ridges are known (docs/ridges.md): prints one score row
//! per case as CSV (`cargo run --release --example ridge_validation [-- OUT_DIR]`); with OUT_DIR
//! also writes each case's state as `CASE_NOISE.vtp` with the facet and ridge labels (ParaView)
//! and its network on the reference disc as `CASE_NOISE_network.png/.svg`.

use crumple::analysis::plot::{write_network, Network, Polyline};
use crumple::analysis::ridges::network::polyline;
use crumple::analysis::ridges::synthetic::{crossing, dcone, fold, random_polyhedron, score};
use crumple::analysis::ridges::{find_ridges, Dual, Mesh, Moduli, RidgeOptions, SheetFields};
use crumple::io::frame::{Field, Frame};
use crumple::sheet::Sheet;

fn main() {
    let out = std::env::args().nth(1).map(std::path::PathBuf::from);
    let r = 40.0;
    let sheet = Sheet::disc(r + 0.9);
    let t = &sheet.topology;
    let mesh = Mesh::of(&sheet);
    let dual = Dual::new(&mesh).expect("the disc's topology");
    let moduli = Moduli::paper(1000.0, 0.9);
    let opts = RidgeOptions::default();
    println!("case,noise,true_ridges,found_ridges,true_length,found_length,precision,recall,worst_coverage,median_length_error,worst_length_error,ms");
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
            println!(
                "{},{noise},{},{},{:.1},{:.1},{:.3},{:.3},{:.3},{:.3},{:.3},{ms:.1}",
                s.case,
                s.true_ridges,
                s.found_ridges,
                s.true_length,
                s.found_length,
                s.precision,
                s.recall,
                s.worst_coverage,
                s.median_length_error,
                s.worst_length_error
            );
            let Some(dir) = &out else { continue };
            std::fs::create_dir_all(dir).expect("the output directory");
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
                bead_diameter: Some(0.9),
            };
            let name = format!("{}_{noise}", s.case);
            crumple::io::vtk::write_vtp(&dir.join(format!("{name}.vtp")), &frame)
                .expect("the VTP file");
            let lines: Vec<Polyline> = net
                .ridges
                .iter()
                .map(|g| Polyline {
                    points: polyline(&g.beads, |b| sheet.flat[b as usize])
                        .iter()
                        .map(|p| (p.x, p.y))
                        .collect(),
                    value: g.mean_angle_deg,
                })
                .collect();
            let truth: Vec<(f64, f64)> = syn
                .segments
                .iter()
                .flat_map(|seg| {
                    (0..=40).map(move |k| {
                        let u = k as f64 / 40.0;
                        (
                            seg[0][0] + u * (seg[1][0] - seg[0][0]),
                            seg[0][1] + u * (seg[1][1] - seg[0][1]),
                        )
                    })
                })
                .collect();
            let title = format!(
                "{} (noise {noise}): {} ridges found, {} true (grey dots)",
                s.case, s.found_ridges, s.true_ridges
            );
            write_network(
                &dir.join(format!("{name}_network")),
                &Network {
                    title: &title,
                    x_label: "x (lattice units)",
                    y_label: "y (lattice units)",
                    polylines: &lines,
                    background: &truth,
                    color_label: "mean |hinge angle| (degrees)",
                    log_color: false,
                },
            )
            .expect("the network figure");
        }
    }
}
