use crumple::config::Config;
use crumple::io::state::SavedState;
use crumple::run::Simulation;
use std::path::Path;
fn main() {
    let dir = std::env::args().nth(1).unwrap();
    let ck = std::env::args().nth(2).unwrap();
    let cfg =
        Config::from_toml(&std::fs::read_to_string(Path::new(&dir).join("config.toml")).unwrap())
            .unwrap()
            .resolve()
            .unwrap();
    let saved = SavedState::read(Path::new(&ck)).unwrap();
    let mut sim = Simulation::from_saved(&cfg, saved, Path::new(&ck)).unwrap();
    let topo = sim.sys.sheet.topology.clone();
    loop {
        let r = sim.step();
        let s = sim.sys.step;
        if s % 50 == 0 || r.is_err() || s > 121780 {
            let x = &sim.sys.x;
            let v = &sim.sys.v;
            let (mut vmax, mut iv) = (0.0, 0);
            for (i, vi) in v.iter().enumerate() {
                if vi.length() > vmax {
                    vmax = vi.length();
                    iv = i;
                }
            }
            let mut hmin = f64::MAX;
            let mut th = 0;
            for (k, t) in topo.triangles.iter().enumerate() {
                let [a, b, c] = t.map(|i| x[i as usize]);
                let area2 = (b - a).cross(c - a).length();
                let lmax = (b - a).length().max((c - b).length()).max((a - c).length());
                let h = area2 / lmax;
                if h < hmin {
                    hmin = h;
                    th = k;
                }
            }
            let mut bmin = f64::MAX;
            for b in &topo.bonds {
                bmin = bmin.min(x[b[0] as usize].distance(x[b[1] as usize]));
            }
            let mut rmin = f64::MAX;
            let mut pr = (0, 0);
            for i in 0..x.len() {
                for &j in sim.sys.model.wca.nlist.neighbors(i) {
                    let d = x[i].distance(x[j as usize]);
                    if d < rmin {
                        rmin = d;
                        pr = (i, j);
                    }
                }
            }
            let ke = sim.sys.kinetic_energy();
            println!("{s} ke {ke:.1} vmax {vmax:.2} @{iv} tri_hmin {hmin:.3} @tri{th} {:?} bond_min {bmin:.3} pair_min {rmin:.3} {pr:?}", topo.triangles[th]);
        }
        if r.is_err() {
            println!("{:?}", r);
            break;
        }
    }
}
