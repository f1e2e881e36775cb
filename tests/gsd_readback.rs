//! GSD output read back by the official reader: `tests/python/check_gsd.py` opens the files
//! with `gsd.hoomd` and compares them with the values the test expects. Without python's `gsd`
//! package the tests print "skipped" and pass, unless `CRUMPLE_REQUIRE_PEERS=1` (as in CI).

mod common;

use std::path::Path;
use std::process::Command;

use crumple::io::frame::{Field, Frame};
use crumple::io::gsd::GsdWriter;
use crumple::sheet::Sheet;
use crumple::system::jiggled;
use crumple::Vec3;
use serde_json::{json, Value};

/// Whether the official reader can run; panics if it cannot but CI requires it.
fn official_reader() -> bool {
    common::peer_available(
        "python3",
        &["-c", "import gsd, gsd.hoomd"],
        "python's gsd (pip install gsd)",
    )
}

/// What the file must hold for one frame, in check_gsd.py's terms.
fn expected_frame(f: &Frame) -> Value {
    let l = (2.0 * f.r_wall * 1.05 + 2.0) as f32 as f64;
    let positions: Vec<[f64; 3]> = f
        .positions
        .iter()
        .map(|p| [p.x as f32 as f64, p.y as f32 as f64, p.z as f32 as f64])
        .collect();
    let fields: serde_json::Map<String, Value> = f
        .bead_fields
        .iter()
        .map(|fl| (fl.name.clone(), json!(fl.values)))
        .collect();
    json!({
        "step": f.step,
        "time": f.time,
        "r_wall": f.r_wall,
        "box": [l, l, l, 0.0, 0.0, 0.0],
        "positions": positions,
        "fields": fields,
        "diameter": f.bead_diameter.map(|d| d as f32 as f64),
    })
}

fn check_with_official_reader(gsd: &Path, bonds: &[[u32; 2]], frames: Vec<Value>) {
    let expected = gsd.with_extension("json");
    let doc = json!({ "bonds": bonds, "frames": frames });
    std::fs::write(&expected, serde_json::to_vec(&doc).unwrap()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_gsd.py");
    let out = Command::new("python3")
        .arg(&script)
        .arg(gsd)
        .arg(&expected)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_gsd.py failed ({}):\n{}{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

struct Snapshot {
    step: u64,
    r_wall: f64,
    x: Vec<Vec3>,
    fields: Vec<Field>,
}

impl Snapshot {
    fn frame<'a>(&'a self, sheet: &'a Sheet) -> Frame<'a> {
        Frame {
            step: self.step,
            time: self.step as f64 * 0.005,
            r_wall: self.r_wall,
            positions: &self.x,
            bonds: &sheet.topology.bonds,
            triangles: &sheet.topology.triangles,
            bead_fields: &self.fields,
            triangle_fields: &[],
            bead_diameter: Some(0.9),
        }
    }
}

#[test]
fn two_frames_read_by_official_reader() {
    if !official_reader() {
        return;
    }
    let sheet = Sheet::disc(5.9);
    let n = sheet.beads();
    let snaps: Vec<Snapshot> = (0..2u64)
        .map(|k| Snapshot {
            step: 1000 * k,
            r_wall: 20.0 - 1.5 * k as f64,
            x: jiggled(&sheet.flat, 0.2, 7 + k),
            fields: vec![
                Field::new(
                    "energy",
                    (0..n).map(|i| i as f64 * 0.25 + k as f64).collect(),
                ),
                Field::new(
                    "curvature",
                    (0..n)
                        .map(|i| -(i as f64).sqrt() / (k + 3) as f64)
                        .collect(),
                ),
            ],
        })
        .collect();

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("two.gsd");
    let mut w = GsdWriter::create(&path).unwrap();
    for s in &snaps {
        w.write_frame(&s.frame(&sheet)).unwrap();
    }
    drop(w);
    let frames = snaps
        .iter()
        .map(|s| expected_frame(&s.frame(&sheet)))
        .collect();
    check_with_official_reader(&path, &sheet.topology.bonds, frames);
}

/// Enough frames and long enough names that the index and the name list both outgrow their
/// first blocks, then a resume that drops frames (rewriting the file) and appends new ones.
#[test]
fn grown_and_resumed_file_read_by_official_reader() {
    if !official_reader() {
        return;
    }
    let sheet = Sheet::disc(1.5);
    let n = sheet.beads();
    let snap = |k: u64, seed: u64| Snapshot {
        step: 10 * k,
        r_wall: 10.0 - 0.01 * k as f64,
        x: jiggled(&sheet.flat, 0.3, seed),
        fields: (0..30)
            .map(|j| {
                Field::new(
                    format!("field_{j:02}_with_a_deliberately_long_name_to_fill_the_name_list"),
                    (0..n)
                        .map(|i| (i * 31 + j) as f64 + k as f64 * 1e-3)
                        .collect(),
                )
            })
            .collect(),
    };

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grown.gsd");
    let mut w = GsdWriter::create(&path).unwrap();
    let mut snaps: Vec<Snapshot> = (0..60).map(|k| snap(k, k)).collect();
    for s in &snaps {
        w.write_frame(&s.frame(&sheet)).unwrap();
    }
    drop(w);

    // Back to step 400 (frame 40); the later frames are replaced.
    let mut w = GsdWriter::resume(&path, 405).unwrap();
    assert_eq!(w.frames(), 41);
    snaps.truncate(41);
    snaps.extend((41..50).map(|k| snap(k, 1000 + k)));
    for s in &snaps[41..] {
        w.write_frame(&s.frame(&sheet)).unwrap();
    }
    drop(w);
    let frames = snaps
        .iter()
        .map(|s| expected_frame(&s.frame(&sheet)))
        .collect();
    check_with_official_reader(&path, &sheet.topology.bonds, frames);
}
