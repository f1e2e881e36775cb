//! LAMMPS data files (`read_data` / `write_data` format).

use std::collections::HashMap;
use std::path::Path;

use super::common::*;
use crate::Vec3;

/// The contents of a LAMMPS data file that crumple uses.
#[derive(Debug, Clone, PartialEq)]
pub struct DataFile {
    /// Atom ids, ascending.
    pub ids: Vec<u64>,
    /// Positions in id order, unwrapped with the image flags when the file has them.
    pub positions: Vec<Vec3>,
    /// Velocities in id order, when the file has a `Velocities` section.
    pub velocities: Option<Vec<Vec3>>,
    /// Bonds as pairs of atom ids, in file order.
    pub bonds: Vec<[u64; 2]>,
    /// Dihedrals as quadruples of atom ids, in file order.
    pub dihedrals: Vec<[u64; 4]>,
    /// Angles as triples of atom ids, in file order.
    pub angles: Vec<[u64; 3]>,
    /// The line numbers (1-based) of `bonds`, `angles` and `dihedrals`, for messages.
    pub bond_lines: Vec<usize>,
    pub angle_lines: Vec<usize>,
    pub dihedral_lines: Vec<usize>,
    /// Box origin (xlo, ylo, zlo).
    pub box_lo: Vec3,
    /// (xhi, yhi, zhi).
    pub box_hi: Vec3,
    /// Tilt factors (xy, xz, yz) of a restricted triclinic box, when the header has them.
    pub tilt: Option<Vec3>,
}

struct Header {
    atoms: u64,
    bonds: u64,
    angles: u64,
    dihedrals: u64,
    impropers: u64,
    atom_types: u64,
    bond_types: u64,
    angle_types: u64,
    dihedral_types: u64,
    improper_types: u64,
    ellipsoids: u64,
    lines: u64,
    triangles: u64,
    bodies: u64,
    lo: Vec3,
    hi: Vec3,
    tilt: Option<Vec3>,
}

impl Header {
    fn new() -> Self {
        Header {
            atoms: 0,
            bonds: 0,
            angles: 0,
            dihedrals: 0,
            impropers: 0,
            atom_types: 0,
            bond_types: 0,
            angle_types: 0,
            dihedral_types: 0,
            improper_types: 0,
            ellipsoids: 0,
            lines: 0,
            triangles: 0,
            bodies: 0,
            lo: Vec3::splat(-0.5),
            hi: Vec3::splat(0.5),
            tilt: None,
        }
    }

    /// Applies one header line: `vals` are the leading numbers, `kw` the keyword after them.
    fn apply(&mut self, kw: &str, vals: &[&str]) -> Result<(), String> {
        let count = |vals: &[&str]| -> Result<u64, String> {
            if vals.len() != 1 {
                return Err(format!("header '{kw}' takes 1 value, found {}", vals.len()));
            }
            parse_u64(vals[0], &format!("header '{kw}'"))
        };
        let floats = |n: usize, vals: &[&str]| -> Result<Vec<f64>, String> {
            if vals.len() != n {
                return Err(format!(
                    "header '{kw}' takes {n} values, found {}",
                    vals.len()
                ));
            }
            vals.iter()
                .map(|t| parse_f64(t, &format!("header '{kw}'")))
                .collect()
        };
        let bounds = |vals: &[&str]| -> Result<(f64, f64), String> {
            let v = floats(2, vals)?;
            if v[1] <= v[0] {
                return Err(format!(
                    "header '{kw}': the upper bound {} must exceed the lower bound {}",
                    v[1], v[0]
                ));
            }
            Ok((v[0], v[1]))
        };
        match kw {
            "atoms" => self.atoms = count(vals)?,
            "bonds" => self.bonds = count(vals)?,
            "angles" => self.angles = count(vals)?,
            "dihedrals" => self.dihedrals = count(vals)?,
            "impropers" => self.impropers = count(vals)?,
            "atom types" => self.atom_types = count(vals)?,
            "bond types" => self.bond_types = count(vals)?,
            "angle types" => self.angle_types = count(vals)?,
            "dihedral types" => self.dihedral_types = count(vals)?,
            "improper types" => self.improper_types = count(vals)?,
            "ellipsoids" => self.ellipsoids = count(vals)?,
            "lines" => self.lines = count(vals)?,
            "triangles" => self.triangles = count(vals)?,
            "bodies" => self.bodies = count(vals)?,
            "extra bond per atom"
            | "extra angle per atom"
            | "extra dihedral per atom"
            | "extra improper per atom"
            | "extra special per atom" => {
                count(vals)?;
            }
            "xlo xhi" => (self.lo.x, self.hi.x) = bounds(vals)?,
            "ylo yhi" => (self.lo.y, self.hi.y) = bounds(vals)?,
            "zlo zhi" => (self.lo.z, self.hi.z) = bounds(vals)?,
            "xy xz yz" => {
                let v = floats(3, vals)?;
                self.tilt = Some(Vec3::new(v[0], v[1], v[2]));
            }
            "avec" | "bvec" | "cvec" | "abc origin" => {
                return Err(format!(
                    "general triclinic boxes ('{kw}') are not supported; write the data file \
                     with a restricted triclinic box (xlo xhi ... xy xz yz) instead"
                ))
            }
            _ => return Err(format!("unknown header keyword {}", show(kw))),
        }
        Ok(())
    }

    fn geom(&self) -> BoxGeom {
        BoxGeom {
            lo: self.lo,
            hi: self.hi,
            tilt: self.tilt.unwrap_or(Vec3::ZERO),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SecKind {
    Atoms,
    Velocities,
    Bonds,
    Angles,
    Dihedrals,
    Impropers,
    Bodies,
    Skip,
}

/// A section keyword's kind and the number of lines the header implies for it.
struct SecInfo {
    kind: SecKind,
    /// Lines the section must have.
    expected: u64,
    /// The header count it derives from, and that count's name ("atoms", "bond types").
    header_count: u64,
    noun: &'static str,
}

impl SecInfo {
    /// "4 atoms", or "3 atom types (6 lines)" when the line count is derived.
    fn need(&self) -> String {
        if self.expected == self.header_count {
            format!("{} {}", self.header_count, self.noun)
        } else {
            format!(
                "{} {} ({} lines)",
                self.header_count, self.noun, self.expected
            )
        }
    }
}

fn section_info(kw: &str, h: &Header) -> Option<SecInfo> {
    use SecKind::*;
    let (kind, header_count, noun) = match kw {
        "Atoms" => (Atoms, h.atoms, "atoms"),
        "Velocities" => (Velocities, h.atoms, "atoms"),
        "Bonds" => (Bonds, h.bonds, "bonds"),
        "Angles" => (Angles, h.angles, "angles"),
        "Dihedrals" => (Dihedrals, h.dihedrals, "dihedrals"),
        "Impropers" => (Impropers, h.impropers, "impropers"),
        "Bodies" => (Bodies, h.bodies, "bodies"),
        "Ellipsoids" => (Skip, h.ellipsoids, "ellipsoids"),
        "Lines" => (Skip, h.lines, "lines"),
        "Triangles" => (Skip, h.triangles, "triangles"),
        "Masses" | "Pair Coeffs" | "Atom Type Labels" => (Skip, h.atom_types, "atom types"),
        "PairIJ Coeffs" => {
            let n = h.atom_types;
            let pairs = n
                .checked_mul(n.saturating_add(1))
                .map(|p| p / 2)
                .unwrap_or(u64::MAX);
            return Some(SecInfo {
                kind: Skip,
                expected: pairs,
                header_count: n,
                noun: "atom types",
            });
        }
        "Bond Coeffs" | "Bond Type Labels" => (Skip, h.bond_types, "bond types"),
        "Angle Coeffs" | "BondBond Coeffs" | "BondAngle Coeffs" | "Angle Type Labels" => {
            (Skip, h.angle_types, "angle types")
        }
        "Dihedral Coeffs"
        | "MiddleBondTorsion Coeffs"
        | "EndBondTorsion Coeffs"
        | "AngleTorsion Coeffs"
        | "AngleAngleTorsion Coeffs"
        | "BondBond13 Coeffs"
        | "Dihedral Type Labels" => (Skip, h.dihedral_types, "dihedral types"),
        "Improper Coeffs" | "AngleAngle Coeffs" | "Improper Type Labels" => {
            (Skip, h.improper_types, "improper types")
        }
        _ => return None,
    };
    Some(SecInfo {
        kind,
        expected: header_count,
        header_count,
        noun,
    })
}

/// One non-blank line of a section: its number and its tokens (comment removed).
type Row<'a> = (usize, Vec<&'a str>);

/// Column layout of an `Atoms` line without image flags: column count and names.
fn atom_style_layout(style: &str) -> Option<(usize, &'static str)> {
    match style {
        "atomic" => Some((5, "id type x y z")),
        "charge" => Some((6, "id type q x y z")),
        "bond" | "angle" | "molecular" => Some((6, "id mol type x y z")),
        "full" => Some((7, "id mol type q x y z")),
        _ => None,
    }
}

struct AtomRec {
    id: u64,
    pos: Vec3,
    line: usize,
}

/// Parses the rows of an `Atoms` section into (id, unwrapped position, line).
fn parse_atoms(
    file: &str,
    section_line: usize,
    style: Option<&str>,
    rows: &[Row],
    geom: &BoxGeom,
) -> Result<Vec<AtomRec>, LammpsError> {
    let Some((first_line, first)) = rows.first() else {
        return Ok(Vec::new());
    };
    let n = first.len();
    let (base, names, desc) = match style {
        Some(style) => {
            let Some((base, names)) = atom_style_layout(style) else {
                return Err(perr(
                    file,
                    section_line,
                    format!(
                        "atom style {} is not supported (supported: atomic, charge, bond, \
                         angle, molecular, full)",
                        show(style)
                    ),
                ));
            };
            if n != base && n != base + 3 {
                return Err(perr(
                    file,
                    *first_line,
                    format!(
                        "Atoms (atom style {style}): expected {base} columns ({names}) or {} \
                         with image flags ({names} ix iy iz), found {n}",
                        base + 3
                    ),
                ));
            }
            (base, names, format!("atom style {style}"))
        }
        None => {
            let images_ok = n >= 3 && first[n - 3..].iter().all(|t| t.parse::<i64>().is_ok());
            let base = match n {
                5..=7 => n,
                8..=10 if images_ok => n - 3,
                8..=10 => {
                    return Err(perr(
                        file,
                        *first_line,
                        format!(
                            "Atoms: cannot infer the atom style: {n} columns but the last 3 are \
                             not integer image flags; name the style with a comment after the \
                             section keyword, e.g. 'Atoms # full'"
                        ),
                    ))
                }
                _ => {
                    return Err(perr(
                        file,
                        *first_line,
                        format!(
                            "Atoms: cannot infer the atom style from {n} columns (atomic has 5, \
                             bond/angle/molecular/charge 6, full 7, each +3 with image flags); \
                             name the style with a comment after the section keyword, e.g. \
                             'Atoms # molecular'"
                        ),
                    ))
                }
            };
            let names = match base {
                5 => "id type x y z",
                6 => "id mol type x y z",
                _ => "id mol type q x y z",
            };
            (
                base,
                names,
                format!("layout inferred from line {first_line}"),
            )
        }
    };
    let images = n == base + 3;
    let (names, desc) = if images {
        (
            format!("{names} ix iy iz"),
            format!("{desc}, with image flags"),
        )
    } else {
        (names.to_string(), desc)
    };
    let col_names: Vec<&str> = names.split(' ').collect();
    let what = |c: usize| {
        format!(
            "Atoms: column {} ({})",
            c + 1,
            col_names.get(c).copied().unwrap_or("?")
        )
    };
    let xcol = base - 3;
    let mut out = Vec::with_capacity(rows.len());
    for (line, toks) in rows {
        let line = *line;
        if toks.len() != n {
            return Err(perr(
                file,
                line,
                format!(
                    "Atoms ({desc}): expected {n} columns ({names}), found {}",
                    toks.len()
                ),
            ));
        }
        let e = |m: String| perr(file, line, m);
        let id = parse_u64(toks[0], &what(0)).map_err(e)?;
        let mut p = [0.0; 3];
        for (d, v) in p.iter_mut().enumerate() {
            *v = parse_f64(toks[xcol + d], &what(xcol + d)).map_err(e)?;
        }
        let mut pos = Vec3::from_array(p);
        if images {
            let mut img = [0i64; 3];
            for (d, v) in img.iter_mut().enumerate() {
                *v = parse_i64(toks[base + d], &what(base + d)).map_err(e)?;
            }
            pos += geom.image_shift(img);
        }
        out.push(AtomRec { id, pos, line });
    }
    Ok(out)
}

/// Parses topology rows (`id type atom1 ... atomK`) into atom-id tuples with their lines.
fn parse_topology<const K: usize>(
    file: &str,
    section: &str,
    rows: &[Row],
) -> Result<Vec<([u64; K], usize)>, LammpsError> {
    let names: Vec<String> = ["id".to_string(), "type".to_string()]
        .into_iter()
        .chain((1..=K).map(|k| format!("atom{k}")))
        .collect();
    let mut out = Vec::with_capacity(rows.len());
    for (line, toks) in rows {
        if toks.len() != K + 2 {
            return Err(perr(
                file,
                *line,
                format!(
                    "{section}: expected {} columns ({}), found {}",
                    K + 2,
                    names.join(" "),
                    toks.len()
                ),
            ));
        }
        let mut ids = [0u64; K];
        for (k, v) in ids.iter_mut().enumerate() {
            let what = format!("{section}: column {} ({})", k + 3, names[k + 2]);
            *v = parse_u64(toks[k + 2], &what).map_err(|m| perr(file, *line, m))?;
        }
        out.push((ids, *line));
    }
    Ok(out)
}

/// Reads a LAMMPS data file. See the module documentation for what is read and checked.
pub fn read_data(path: &Path) -> Result<DataFile, LammpsError> {
    let file = path.display().to_string();
    let bytes = crate::io::read_capped(path, crate::io::limits::LAMMPS_DATA, "a LAMMPS data file")
        .map_err(|e| io_err(&file, e))?;
    if let Some(kind) = compressed_kind(&bytes) {
        return Err(refuse_compressed(&file, kind));
    }
    let text = String::from_utf8(bytes).map_err(|e| {
        let valid = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..valid]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        perr(
            &file,
            line,
            "not valid UTF-8 text (a binary file? only text data files are read)",
        )
    })?;
    parse_data(&text, &file)
}

/// Parses the text of a LAMMPS data file; `file` is the name used in error messages.
pub fn parse_data(text: &str, file: &str) -> Result<DataFile, LammpsError> {
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        return Err(invalid(
            file,
            "empty file (a data file starts with a title line, then the header)",
        ));
    }

    // Header: line 1 is the title; then header lines until the first section keyword.
    let mut h = Header::new();
    let mut i = 1;
    while let Some(raw) = lines.get(i) {
        let content = split_comment(raw).0.trim();
        if content.is_empty() {
            i += 1;
            continue;
        }
        let toks: Vec<&str> = content.split_whitespace().collect();
        let k = toks
            .iter()
            .position(|t| t.parse::<f64>().is_err())
            .unwrap_or(toks.len());
        if k == 0 {
            break;
        }
        if k == toks.len() {
            return Err(perr(
                file,
                i + 1,
                format!("header line has values but no keyword: {}", show(content)),
            ));
        }
        let kw = toks[k..].join(" ");
        h.apply(&kw, &toks[..k]).map_err(|m| perr(file, i + 1, m))?;
        i += 1;
    }
    let geom = h.geom();

    // Body: sections.
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut prev: Option<(String, usize, SecInfo)> = None;
    let mut atoms: Vec<AtomRec> = Vec::new();
    let mut vels: Option<Vec<(u64, Vec3, usize)>> = None;
    let mut bonds: Vec<([u64; 2], usize)> = Vec::new();
    let mut angles: Vec<([u64; 3], usize)> = Vec::new();
    let mut dihedrals: Vec<([u64; 4], usize)> = Vec::new();
    let mut impropers: Vec<([u64; 4], usize)> = Vec::new();
    while let Some(raw) = lines.get(i) {
        let (content, comment) = split_comment(raw);
        let kw = content.trim();
        if kw.is_empty() {
            i += 1;
            continue;
        }
        let ln = i + 1;
        let Some(sec) = section_info(kw, &h) else {
            let looks_like_data = kw
                .split_whitespace()
                .next()
                .is_some_and(|t| t.parse::<f64>().is_ok());
            let msg = match (&prev, looks_like_data) {
                (Some((name, pl, info)), true) => format!(
                    "expected a section keyword, found the data line {}; the {name} section \
                     (line {pl}) should have {} lines (header: {})",
                    show(kw),
                    info.expected,
                    info.need()
                ),
                (None, true) => format!(
                    "expected a header line or a section keyword, found {}",
                    show(kw)
                ),
                (_, false) => format!("unknown section keyword {}", show(kw)),
            };
            return Err(perr(file, ln, msg));
        };
        if let Some(first) = seen.insert(kw.to_string(), ln) {
            return Err(perr(
                file,
                ln,
                format!("a second {kw} section (the first is at line {first})"),
            ));
        }
        if sec.kind == SecKind::Bodies {
            return Err(perr(
                file,
                ln,
                "Bodies sections (atom style body) are not supported",
            ));
        }
        i += 1;
        let cap = usize::try_from(sec.expected)
            .unwrap_or(usize::MAX)
            .min(lines.len().saturating_sub(i));
        let mut rows: Vec<Row> = Vec::with_capacity(cap);
        while (rows.len() as u64) < sec.expected {
            let Some(raw) = lines.get(i) else {
                return Err(truncated(
                    file,
                    format!(
                        "header says {}, {kw} section (line {ln}) has {}",
                        sec.need(),
                        rows.len()
                    ),
                ));
            };
            let c = split_comment(raw).0.trim();
            if c.is_empty() {
                i += 1;
                continue;
            }
            if section_info(c, &h).is_some() {
                return Err(perr(
                    file,
                    i + 1,
                    format!(
                        "header says {}, {kw} section (line {ln}) has only {} before this {c} \
                         section",
                        sec.need(),
                        rows.len()
                    ),
                ));
            }
            rows.push((i + 1, c.split_whitespace().collect()));
            i += 1;
        }
        match sec.kind {
            SecKind::Atoms => {
                let style = comment.and_then(|c| c.split_whitespace().next());
                atoms = parse_atoms(file, ln, style, &rows, &geom)?;
            }
            SecKind::Velocities => {
                let mut v = Vec::with_capacity(rows.len());
                for (line, toks) in &rows {
                    if toks.len() != 4 {
                        return Err(perr(
                            file,
                            *line,
                            format!(
                                "Velocities: expected 4 columns (id vx vy vz), found {}",
                                toks.len()
                            ),
                        ));
                    }
                    let e = |m: String| perr(file, *line, m);
                    let id = parse_u64(toks[0], "Velocities: column 1 (id)").map_err(e)?;
                    let mut c = [0.0; 3];
                    for (d, name) in ["vx", "vy", "vz"].iter().enumerate() {
                        let what = format!("Velocities: column {} ({name})", d + 2);
                        c[d] = parse_f64(toks[d + 1], &what).map_err(e)?;
                    }
                    v.push((id, Vec3::from_array(c), *line));
                }
                vels = Some(v);
            }
            SecKind::Bonds => bonds = parse_topology::<2>(file, kw, &rows)?,
            SecKind::Angles => angles = parse_topology::<3>(file, kw, &rows)?,
            SecKind::Dihedrals => dihedrals = parse_topology::<4>(file, kw, &rows)?,
            SecKind::Impropers => impropers = parse_topology::<4>(file, kw, &rows)?,
            SecKind::Bodies | SecKind::Skip => {}
        }
        prev = Some((kw.to_string(), ln, sec));
    }

    for (count, name, noun) in [
        (h.atoms, "Atoms", "atoms"),
        (h.bonds, "Bonds", "bonds"),
        (h.angles, "Angles", "angles"),
        (h.dihedrals, "Dihedrals", "dihedrals"),
        (h.impropers, "Impropers", "impropers"),
    ] {
        if count > 0 && !seen.contains_key(name) {
            return Err(truncated(
                file,
                format!("header says {count} {noun}, but the file has no {name} section"),
            ));
        }
    }

    atoms.sort_by_key(|a| (a.id, a.line));
    for w in atoms.windows(2) {
        if w[0].id == w[1].id {
            return Err(perr(
                file,
                w[1].line.max(w[0].line),
                format!(
                    "Atoms: duplicate atom id {} (also on line {})",
                    w[0].id,
                    w[1].line.min(w[0].line)
                ),
            ));
        }
    }
    let index: HashMap<u64, usize> = atoms.iter().enumerate().map(|(k, a)| (a.id, k)).collect();
    let check = |section: &str, ids: &[u64], line: usize| -> Result<(), LammpsError> {
        match ids.iter().find(|id| !index.contains_key(id)) {
            Some(id) => Err(perr(
                file,
                line,
                format!("{section}: atom id {id} is not in the Atoms section"),
            )),
            None => Ok(()),
        }
    };
    let velocities = match vels {
        None => None,
        Some(v) => {
            let mut out = vec![Vec3::ZERO; atoms.len()];
            let mut from: Vec<Option<usize>> = vec![None; atoms.len()];
            for (id, vel, line) in v {
                check("Velocities", &[id], line)?;
                let k = index[&id];
                if let Some(first) = from[k] {
                    return Err(perr(
                        file,
                        line,
                        format!(
                            "Velocities: a second velocity for atom id {id} (the first is on \
                             line {first})"
                        ),
                    ));
                }
                from[k] = Some(line);
                out[k] = vel;
            }
            // The count equals the atom count and there are no repeats, so every atom has one.
            Some(out)
        }
    };
    for (ids, line) in &bonds {
        check("Bonds", ids, *line)?;
    }
    for (ids, line) in &angles {
        check("Angles", ids, *line)?;
    }
    for (ids, line) in &dihedrals {
        check("Dihedrals", ids, *line)?;
    }
    for (ids, line) in &impropers {
        check("Impropers", ids, *line)?;
    }

    Ok(DataFile {
        ids: atoms.iter().map(|a| a.id).collect(),
        positions: atoms.iter().map(|a| a.pos).collect(),
        velocities,
        bond_lines: bonds.iter().map(|b| b.1).collect(),
        angle_lines: angles.iter().map(|a| a.1).collect(),
        dihedral_lines: dihedrals.iter().map(|d| d.1).collect(),
        bonds: bonds.into_iter().map(|(b, _)| b).collect(),
        angles: angles.into_iter().map(|(a, _)| a).collect(),
        dihedrals: dihedrals.into_iter().map(|(d, _)| d).collect(),
        box_lo: h.lo,
        box_hi: h.hi,
        tilt: h.tilt,
    })
}
