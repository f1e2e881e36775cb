//! Tests of the data and dump readers.

use super::*;
use crate::Vec3;
use std::io::Cursor;

const MOLECULAR: &str = "\
LAMMPS data file, hand-written for tests
4 atoms
2 atom types
5 bonds
1 bond types
1 angles
1 angle types
1 dihedrals
1 dihedral types
0 10 xlo xhi
-5 5 ylo yhi
-2 2 zlo zhi

Masses

1 1.0
2 2.0

Pair Coeffs # lj/cut

1 1.0 1.0
2 1.0 1.0

PairIJ Coeffs

1 1 1.0 1.0
1 2 1.0 1.0
2 2 1.0 1.0

Bond Coeffs # harmonic

1 100.0 1.0

Angle Coeffs

1 10 60

Dihedral Coeffs

1 5.0 1 1

Atoms # molecular

3 1 2 0.5 0.75 0.0 1 0 -1
1 1 1 0.0 0.0 0.0 0 0 0
4 1 2 1.5 0.75 0.25 0 0 0
2 1 1 1.0 0.0 0.0 0 0 0

Velocities

2 0.5 0 0
1 0 0 0
4 0 0 -0.25
3 0 1.5 0

Bonds

1 1 1 2
2 1 2 3
3 1 3 1
4 1 2 4
5 1 3 4

Angles

1 1 1 2 3

Dihedrals

1 1 1 2 3 4
";

const DUMP: &str = "\
ITEM: TIMESTEP
0
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp pp pp
-5 5
-5 5
-5 5
ITEM: ATOMS id type x y z ix iy iz
2 1 1.0 2.0 3.0 1 0 0
1 1 0.5 0.5 0.5 0 -1 0
3 1 0.0 0.0 0.0 0 0 2
ITEM: TIMESTEP
10
ITEM: NUMBER OF ATOMS
3
ITEM: BOX BOUNDS pp pp pp
-5 5
-5 5
-5 5
ITEM: ATOMS id type x y z ix iy iz
1 1 0.5 0.5 0.5 0 0 0
2 1 1.0 2.0 3.0 0 0 0
3 1 0.0 0.0 0.0 0 0 0
";

fn data_err(text: &str) -> String {
    parse_data(text, "t.data").unwrap_err().to_string()
}

fn dump_frames(text: &str) -> Vec<Result<DumpFrame, LammpsError>> {
    DumpReader::from_reader("t.dump", Cursor::new(text.as_bytes().to_vec()))
        .unwrap()
        .collect()
}

#[test]
fn molecular_data() {
    let d = parse_data(MOLECULAR, "t.data").unwrap();
    assert_eq!(d.ids, vec![1, 2, 3, 4]);
    assert_eq!(
        d.positions,
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(10.5, 0.75, -4.0),
            Vec3::new(1.5, 0.75, 0.25),
        ]
    );
    assert_eq!(
        d.velocities.unwrap(),
        vec![
            Vec3::ZERO,
            Vec3::new(0.5, 0.0, 0.0),
            Vec3::new(0.0, 1.5, 0.0),
            Vec3::new(0.0, 0.0, -0.25),
        ]
    );
    assert_eq!(d.bonds, vec![[1, 2], [2, 3], [3, 1], [2, 4], [3, 4]]);
    assert_eq!(d.dihedrals, vec![[1, 2, 3, 4]]);
    assert_eq!(d.box_lo, Vec3::new(0.0, -5.0, -2.0));
    assert_eq!(d.box_hi, Vec3::new(10.0, 5.0, 2.0));
    assert_eq!(d.tilt, None);
}

#[test]
fn inferred_layouts_and_triclinic_unwrap() {
    // full style with image flags, no style comment: 10 columns.
    let text = "title\n2 atoms\n0 4 xlo xhi\n0 2 ylo yhi\n0 1 zlo zhi\n\
                    1 0.5 0.25 xy xz yz\n\nAtoms\n\n\
                    1 1 1 -0.5 0.5 0.5 0.5 1 1 1\n2 1 1 0.5 1 1 0.5 0 0 0\n";
    let d = parse_data(text, "t.data").unwrap();
    assert_eq!(d.tilt, Some(Vec3::new(1.0, 0.5, 0.25)));
    // A + B + C = (4,0,0) + (1,2,0) + (0.5,0.25,1)
    assert_eq!(d.positions[0], Vec3::new(6.0, 2.75, 1.5));
    assert_eq!(d.positions[1], Vec3::new(1.0, 1.0, 0.5));
    // 6 columns: molecular or charge, coordinates are columns 4-6 either way.
    let text = "title\n1 atoms\n\nAtoms\n\n7 0 1 0.1 0.2 0.3\n";
    let d = parse_data(text, "t.data").unwrap();
    assert_eq!(d.ids, vec![7]);
    assert_eq!(d.positions, vec![Vec3::new(0.1, 0.2, 0.3)]);
    assert_eq!(d.box_lo, Vec3::splat(-0.5));
    assert_eq!(d.box_hi, Vec3::splat(0.5));
}

#[test]
fn lenient_blank_and_comment_lines_inside_sections() {
    let text = "t\n2 atoms # n\n# comment\n\nAtoms # atomic\n# first comes a comment\n\n\
                    1 1 0 0 0 # one\n\n   # gap\n2 1 1 1 1\n";
    let d = parse_data(text, "t.data").unwrap();
    assert_eq!(d.ids, vec![1, 2]);
    assert_eq!(d.positions[1], Vec3::ONE);
}

#[test]
fn data_errors_name_line_and_expectation() {
    let base = "t\n2 atoms\n1 bonds\n\nAtoms # atomic\n\n1 1 0 0 0\n2 1 1 1 1\n\nBonds\n\n";
    assert_eq!(
        data_err(&format!("{base}1 1 1\n")),
        "t.data:12: Bonds: expected 4 columns (id type atom1 atom2), found 3"
    );
    assert_eq!(
        data_err(&format!("{base}1 1 1 x\n")),
        "t.data:12: Bonds: column 4 (atom2): expected a non-negative integer, found 'x'"
    );
    assert_eq!(
        data_err(&format!("{base}1 1 1 9\n")),
        "t.data:12: Bonds: atom id 9 is not in the Atoms section"
    );
    assert_eq!(
        data_err(base),
        "t.data: truncated: header says 1 bonds, Bonds section (line 10) has 0"
    );
    assert_eq!(
        data_err("t\n3 atoms\n\nAtoms\n\n1 1 0 0 0\n2 1 1 1 1\n\nVelocities\n\n"),
        "t.data:9: header says 3 atoms, Atoms section (line 4) has only 2 before this \
             Velocities section"
    );
    assert_eq!(
        data_err("t\n1 atoms\n\nAtoms\n\n1 1 0 0 0\n2 1 1 1 1\n"),
        "t.data:7: expected a section keyword, found the data line '2 1 1 1 1'; the Atoms \
             section (line 4) should have 1 lines (header: 1 atoms)"
    );
    assert_eq!(
        data_err("t\n2 atoms\n\nAtoms # atomic\n\n1 1 0 0 0\n2 1 1 1\n"),
        "t.data:7: Atoms (atom style atomic): expected 5 columns (id type x y z), found 4"
    );
    assert_eq!(
        data_err("t\n2 atoms\n\nAtoms\n\n1 1 0 0 0 0 0 0\n2 1 1 1 1\n"),
        "t.data:7: Atoms (layout inferred from line 6, with image flags): expected 8 \
             columns (id type x y z ix iy iz), found 5"
    );
    assert_eq!(
        data_err("t\n1 atoms\n\nAtoms\n\n1 1 0 0 0 0.5 0 0\n"),
        "t.data:6: Atoms: cannot infer the atom style: 8 columns but the last 3 are not \
             integer image flags; name the style with a comment after the section keyword, \
             e.g. 'Atoms # full'"
    );
    assert!(data_err("t\n1 atoms\n\nAtoms\n\n1 1 0 0\n")
        .starts_with("t.data:6: Atoms: cannot infer the atom style from 4 columns"));
    assert_eq!(
        data_err("t\n1 atoms\n\nAtoms # sphere\n\n1 1 1 1 0 0 0\n"),
        "t.data:4: atom style 'sphere' is not supported (supported: atomic, charge, bond, \
             angle, molecular, full)"
    );
    assert_eq!(
        data_err("t\n1 atoms\n\nAtoms # full\n\n1 1 1 0 0 nan 0\n"),
        "t.data:6: Atoms: column 6 (y): expected a finite number, found 'nan'"
    );
    assert_eq!(
        data_err("t\n2 atoms\n\nAtoms\n\n1 1 0 0 0\n1 1 1 1 1\n"),
        "t.data:7: Atoms: duplicate atom id 1 (also on line 6)"
    );
    assert_eq!(
        data_err("t\n2.5 atoms\n"),
        "t.data:2: header 'atoms': expected a non-negative integer, found '2.5'"
    );
    assert_eq!(
        data_err("t\n2 atoms\n0 1 2 xlo xhi\n"),
        "t.data:3: header 'xlo xhi' takes 2 values, found 3"
    );
    assert_eq!(
        data_err("t\n2 atoms\n1 0 xlo xhi\n"),
        "t.data:3: header 'xlo xhi': the upper bound 0 must exceed the lower bound 1"
    );
    assert_eq!(
        data_err("t\n2 atomz\n"),
        "t.data:2: unknown header keyword 'atomz'"
    );
    assert_eq!(
        data_err("t\n2 atoms\n\nAtomz\n"),
        "t.data:4: unknown section keyword 'Atomz'"
    );
    assert_eq!(
        data_err("t\n2 atoms\n"),
        "t.data: truncated: header says 2 atoms, but the file has no Atoms section"
    );
    assert_eq!(
        data_err("t\n2 atom types\n\nMasses\n\n1 1\n\nMasses\n\n1 1\n2 1\n"),
        "t.data:8: header says 2 atom types, Masses section (line 4) has only 1 before \
             this Masses section"
    );
    assert_eq!(
        data_err("t\n1 atom types\n\nMasses\n\n1 1\n\nMasses\n\n1 1\n"),
        "t.data:8: a second Masses section (the first is at line 4)"
    );
    assert_eq!(
        data_err("t\n2 atom types\n\nPairIJ Coeffs\n\n1 1 1 1\n1 2 1 1\n"),
        "t.data: truncated: header says 2 atom types (3 lines), PairIJ Coeffs section \
             (line 4) has 2"
    );
    assert_eq!(
        data_err("t\n2 atoms\n\nAtoms\n\n1 1 0 0 0\n2 1 0 0 0\n\nVelocities\n\n1 0 0 0\n1 0 0 0\n"),
        "t.data:12: Velocities: a second velocity for atom id 1 (the first is on line 11)"
    );
    assert_eq!(
        data_err(""),
        "t.data: empty file (a data file starts with a title line, then the header)"
    );
    assert!(data_err("t\n1 0 0 avec\n").contains("general triclinic"));
}

#[test]
fn dump_frames_with_images() {
    let frames: Vec<DumpFrame> = dump_frames(DUMP).into_iter().map(|f| f.unwrap()).collect();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].step, 0);
    assert_eq!(frames[0].ids, vec![1, 2, 3]);
    assert_eq!(
        frames[0].positions,
        vec![
            Vec3::new(0.5, -9.5, 0.5),
            Vec3::new(11.0, 2.0, 3.0),
            Vec3::new(0.0, 0.0, 20.0)
        ]
    );
    assert_eq!(frames[1].step, 10);
    assert_eq!(frames[1].positions[2], Vec3::ZERO);
    assert_eq!(frames[0].box_lo, Vec3::splat(-5.0));
    assert_eq!(frames[0].tilt, None);
}

#[test]
fn triclinic_scaled_dump() {
    // xlo..xhi = 0..10, ylo..yhi = 0..8, zlo..zhi = 0..6, xy = 1, xz = -0.5, yz = 0.5.
    let text = "ITEM: UNITS\nlj\nITEM: TIME\n0.5\nITEM: TIMESTEP\n7\nITEM: NUMBER OF ATOMS\n2\n\
                    ITEM: BOX BOUNDS xy xz yz pp pp pp\n-0.5 11 1\n0 8.5 -0.5\n0 6 0.5\n\
                    ITEM: ATOMS id xs ys zs iz ix iy\n5 0.5 0.5 0.5 0 1 0\n4 0.5 0.5 0.5 1 0 1\n";
    let f = dump_frames(text).remove(0).unwrap();
    assert_eq!(f.step, 7);
    assert_eq!(f.box_lo, Vec3::ZERO);
    assert_eq!(f.box_hi, Vec3::new(10.0, 8.0, 6.0));
    assert_eq!(f.tilt, Some(Vec3::new(1.0, -0.5, 0.5)));
    assert_eq!(f.ids, vec![4, 5]);
    // Fractional (0.5,0.5,0.5) is (5.25, 4.25, 3); B + C = (0.5, 8.5, 6); A = (10, 0, 0).
    assert_eq!(f.positions[0], Vec3::new(5.75, 12.75, 9.0));
    assert_eq!(f.positions[1], Vec3::new(15.25, 4.25, 3.0));
}

#[test]
fn dump_errors() {
    let one = |text: &str| -> String {
        match dump_frames(text).into_iter().find_map(|f| f.err()) {
            Some(e) => e.to_string(),
            None => "no error".into(),
        }
    };
    let head = "ITEM: TIMESTEP\n3\nITEM: NUMBER OF ATOMS\n2\n\
                    ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\n";
    assert_eq!(
        one(&format!("{head}ITEM: ATOMS id type x y z\n1 1 0 0 0\n")),
        "t.dump: truncated: the frame at line 1 (step 3) says 2 atoms, the file ends after 1"
    );
    assert_eq!(
        one(&format!(
            "{head}ITEM: ATOMS id type x y z\n1 1 0 0 0\n2 1 0\n"
        )),
        "t.dump:11: expected 5 columns (id type x y z), found 3"
    );
    assert_eq!(
        one(&format!(
            "{head}ITEM: ATOMS id type x y z vx vy vz\n1 1 0 0 0 0 0 0\n2 1 0\n"
        )),
        "t.dump:11: expected 8 columns (id type x y z ...), found 3"
    );
    assert_eq!(
        one(&format!(
            "{head}ITEM: ATOMS id type x y z\n1 1 0 0 0\n{head}"
        )),
        "t.dump:11: the frame at line 1 (step 3) says 2 atoms, found 1 before this ITEM line"
    );
    assert_eq!(
        one(&format!(
            "{head}ITEM: ATOMS id type x y z\n1 1 0 0 0\n1 1 0 0 0\n"
        )),
        "t.dump:11: duplicate atom id 1 in the frame at line 1 (step 3); also on line 10"
    );
    assert_eq!(
        one(&format!(
            "{head}ITEM: ATOMS id type x y z\n1 1 0 0 0\n2 1 0 a 0\n"
        )),
        "t.dump:11: column 4 (y): expected a number, found 'a'"
    );
    assert_eq!(
        one(&format!("{head}ITEM: ATOMS type x y z\n")),
        "t.dump:9: ITEM: ATOMS has no 'id' column (columns: type x y z)"
    );
    assert_eq!(
        one(&format!("{head}ITEM: ATOMS id type x y zs\n")),
        "t.dump:9: ITEM: ATOMS has no complete set of coordinate columns (x y z, xu yu zu, \
             xs ys zs or xsu ysu zsu; columns: id type x y zs)"
    );
    assert_eq!(
        one("ITEM: TIMESTEP\n3\nITEM: NUMBER OF ATOMS\n2\n\
                 ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1 2\n"),
        "t.dump:7: box bounds: expected 2 numbers (ylo yhi), found 3"
    );
    assert_eq!(
        one("ITEM: TIMESTEP\n3\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 1\n"),
        "t.dump: truncated: the frame starting at line 1 ends before the end of the box bounds"
    );
    assert_eq!(
        one("ITEM: TIMESTEP\n-3\n"),
        "t.dump:2: expected the timestep (a non-negative integer), found '-3'"
    );
    assert_eq!(
        one("ITEM: TIMESTEP\n3\nITEM: NUMBER OF ATOM\n"),
        "t.dump:3: expected 'ITEM: NUMBER OF ATOMS', found 'ITEM: NUMBER OF ATOM'"
    );
    assert_eq!(
        one("hello\n"),
        "t.dump:1: expected 'ITEM: TIMESTEP' (the start of a frame), found 'hello'"
    );
    assert_eq!(one(""), "no error");
    // Binary garbage and compressed data.
    let bin = DumpReader::from_reader("b.dump", Cursor::new(vec![0u8, 0xff, 0xfe, b'\n']))
        .unwrap()
        .next()
        .unwrap()
        .unwrap_err();
    assert_eq!(
        bin.to_string(),
        "b.dump:1: not valid UTF-8 text (a binary dump? only text dumps are read)"
    );
    let gz = DumpReader::from_reader("c.dump.gz", Cursor::new(vec![0x1f, 0x8b, 8, 0])).unwrap_err();
    assert_eq!(
        gz.to_string(),
        "c.dump.gz: gzip-compressed file; only plain text is read (decompress it first)"
    );
}

/// Cuts `text` at every line boundary and every byte, and corrupts single bytes: the readers
/// must return a clean error or a valid result, never panic.
#[test]
fn truncations_and_corruptions_never_panic() {
    fn check_data(text: &str) {
        match parse_data(text, "t.data") {
            Ok(d) => {
                assert_eq!(d.ids.len(), d.positions.len());
                assert!(d.ids.windows(2).all(|w| w[0] < w[1]));
            }
            Err(e) => assert!(e.to_string().starts_with("t.data")),
        }
    }
    fn check_dump(text: &str) {
        let r = DumpReader::from_reader("t.dump", Cursor::new(text.as_bytes().to_vec()));
        for f in r.unwrap().take(100) {
            match f {
                Ok(f) => {
                    assert_eq!(f.ids.len(), f.positions.len());
                    assert!(f.ids.windows(2).all(|w| w[0] < w[1]));
                }
                Err(e) => assert!(e.to_string().starts_with("t.dump")),
            }
        }
    }
    let mut full_cuts_ok = 0;
    for text in [MOLECULAR, DUMP] {
        let is_data = text == MOLECULAR;
        for cut in 0..=text.len() {
            let t = &text[..cut];
            if is_data {
                check_data(t);
                if parse_data(t, "t.data").is_ok() {
                    full_cuts_ok += 1;
                }
            } else {
                check_dump(t);
            }
        }
        // Deterministic single-byte corruptions.
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let bytes = text.as_bytes();
        for _ in 0..3000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let pos = (state % bytes.len() as u64) as usize;
            let junk = b" \n#-.e9xAI:0"[(state >> 32) as usize % 12];
            let mut b = bytes.to_vec();
            b[pos] = junk;
            let t = String::from_utf8(b).unwrap();
            if is_data {
                check_data(&t);
            } else {
                check_dump(&t);
            }
        }
    }
    // Cutting the data file inside the header (before any count) gives a valid empty file;
    // the complete file (and cuts in its final newline) parse too.
    assert!(full_cuts_ok >= 2);
}

#[test]
fn huge_counts_do_not_allocate() {
    let e = data_err("t\n18446744073709551615 atoms\n\nAtoms\n\n1 1 0 0 0\n");
    assert!(e.starts_with("t.data: truncated: header says 18446744073709551615 atoms"));
    let e = data_err("t\n4294967296 atom types\n\nPairIJ Coeffs\n\n1 1 1\n");
    assert!(e.starts_with("t.data: truncated: header says 4294967296 atom types"));
    let frames = dump_frames(
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n18446744073709551615\n\
             ITEM: BOX BOUNDS pp pp pp\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z\n1 0 0 0\n",
    );
    assert!(frames[0].as_ref().is_err());
}
