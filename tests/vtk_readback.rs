//! The VTK writer read back by an independent reader: VTK's own `vtkXMLPolyDataReader`, through
//! the official `vtk` wheel from PyPI, driven by `tests/python/check_vtp.py`. (meshio cannot be
//! used: it reads no `.vtp` files, and no raw appended data in any format.)
//!
//! Three snapshots of a small jiggled disc are written with a `.pvd`, the collection is then
//! resumed at the second snapshot's step (so the third is dropped), and the checker compares
//! points (bit for bit), triangles, point and cell fields, field data and the `.pvd`'s times
//! against the values put in `expected.json`.
//!
//! When `python3` or its `vtk` module is missing the test prints `skipped: …` and passes, unless
//! `CRUMPLE_REQUIRE_PEERS=1` (as in CI), when it fails. Set `CRUMPLE_VTK_TEST_DIR` to write the
//! files into that directory (kept) instead of a temporary one.

use std::path::{Path, PathBuf};
use std::process::Command;

use crumple::io::frame::{Field, Frame};
use crumple::io::vtk::{write_vtp, Pvd};
use crumple::sheet::Sheet;
use crumple::system::jiggled;
use serde_json::json;

/// Exit code with which the checker says its reader is not installed.
const SKIP: i32 = 77;
const DT: f64 = 0.0037;

/// Says why the test is skipped, straight to stderr so that it shows even when libtest captures
/// the test's output.
fn skip(msg: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "{msg}");
}

fn require_peers() -> bool {
    std::env::var("CRUMPLE_REQUIRE_PEERS").is_ok_and(|v| v == "1")
}

/// Writes snapshot `k` into `dir`/vtk and returns its expected values.
fn snapshot(dir: &Path, sheet: &Sheet, k: u64) -> serde_json::Value {
    let t = &sheet.topology;
    let positions = jiggled(&sheet.flat, 0.1, 17 + k);
    let energy: Vec<f64> = (0..positions.len())
        .map(|i| 0.37 * i as f64 + k as f64 + 0.1)
        .collect();
    let height: Vec<f64> = positions
        .iter()
        .enumerate()
        .map(|(i, p)| 3.0 * p.z - 1.0 / (i as f64 + 1.0))
        .collect();
    let area: Vec<f64> = t
        .triangles
        .iter()
        .map(|&[a, b, c]| {
            let (a, b, c) = (
                positions[a as usize],
                positions[b as usize],
                positions[c as usize],
            );
            0.5 * (b - a).cross(c - a).length() + 10.0 * k as f64
        })
        .collect();
    let bead_fields = [
        Field::new("energy", energy.clone()),
        Field::new("height", height.clone()),
    ];
    let triangle_fields = [Field::new("area", area.clone())];
    let step = 250 * k;
    let time = step as f64 * DT;
    let r_wall = 20.0 - 1.5 * k as f64;
    let frame = Frame {
        step,
        time,
        r_wall,
        positions: &positions,
        bonds: &t.bonds,
        triangles: &t.triangles,
        bead_fields: &bead_fields,
        triangle_fields: &triangle_fields,
        bead_diameter: None,
    };
    let file = format!("vtk/snap_{step:09}.vtp");
    write_vtp(&dir.join(&file), &frame).unwrap();
    json!({
        "file": file,
        "time": time,
        "step": step,
        "r_wall": r_wall,
        "points": positions.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
        "triangles": t.triangles,
        "point_fields": { "energy": energy, "height": height },
        "cell_fields": { "area": area },
    })
}

#[test]
fn vtp_and_pvd_read_back_through_vtk() {
    let tmp = tempfile::tempdir().unwrap();
    let dir: PathBuf = match std::env::var_os("CRUMPLE_VTK_TEST_DIR") {
        Some(d) => PathBuf::from(d),
        None => tmp.path().to_path_buf(),
    };
    std::fs::create_dir_all(dir.join("vtk")).unwrap();

    let sheet = Sheet::disc(5.9);
    assert!(sheet.beads() > 50 && !sheet.topology.triangles.is_empty());
    let pvd_path = dir.join("sheet.pvd");
    let mut pvd = Pvd::new(&pvd_path);
    let mut expected = Vec::new();
    for k in 0..3 {
        let e = snapshot(&dir, &sheet, k);
        pvd.push(
            e["time"].as_f64().unwrap(),
            e["step"].as_u64().unwrap(),
            e["file"].as_str().unwrap(),
        )
        .unwrap();
        expected.push(e);
    }
    // A restart from the checkpoint at the second snapshot drops the third from the collection.
    let kept_step = expected[1]["step"].as_u64().unwrap();
    let pvd = Pvd::resume(&pvd_path, kept_step).unwrap();
    assert_eq!(pvd.entries().len(), 2);
    expected.truncate(2);

    let expected_path = dir.join("expected.json");
    let doc = json!({ "pvd": "sheet.pvd", "snapshots": expected });
    std::fs::write(&expected_path, serde_json::to_vec(&doc).unwrap()).unwrap();

    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_vtp.py");
    let out = match Command::new("python3")
        .arg(&script)
        .arg(&dir)
        .arg(&expected_path)
        .output()
    {
        Ok(out) => out,
        Err(e) => {
            let msg = format!("skipped: cannot run python3 ({e}); the VTK read-back needs it");
            assert!(!require_peers(), "{msg} (CRUMPLE_REQUIRE_PEERS=1)");
            skip(&msg);
            return;
        }
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(SKIP) {
        assert!(
            !require_peers(),
            "CRUMPLE_REQUIRE_PEERS=1 but the checker's reader is missing:\n{stdout}{stderr}"
        );
        skip(stdout.trim());
        return;
    }
    assert!(
        out.status.success(),
        "check_vtp.py failed ({}):\n{stdout}\n{stderr}",
        out.status
    );
    println!("{}", stdout.trim());
}
