//! VTK XML output for ParaView, PyVista and VTK itself: one PolyData file (`.vtp`) per snapshot,
//! and a ParaView collection file (`.pvd`) that indexes the snapshots by time.
//!
//! # The `.vtp` file
//! A `VTKFile` of `type="PolyData"`, file-format `version="1.0"` (read by VTK ≥ 6, so by every
//! ParaView and PyVista in use), `byte_order="LittleEndian"`, `header_type="UInt64"`, with no
//! compressor. It holds one `Piece`:
//! * `Points`: the bead positions, `Float64`, three components;
//! * `Polys`: the triangles, as `connectivity` (three bead indices per triangle) and `offsets`
//!   (3, 6, 9, …), both `Int64`; no verts, lines or strips (the bonds are not written);
//! * `PointData`: every bead field, `Float64`, under its own name, and `id`, the 0-based bead
//!   index, `Int64` (handy after a filter such as Clip or Threshold has dropped beads);
//! * `CellData`: every triangle field, `Float64`, in triangle order;
//! * and, on the `PolyData` element, `FieldData` with one tuple each of `TimeValue` (`Float64`,
//!   the simulation time — VTK's readers take it as the data set's time), `step` (`Int64`) and
//!   `r_wall` (`Float64`).
//!
//! Every `DataArray` is `format="appended"`: the XML header is followed by one
//! `<AppendedData encoding="raw">` element whose content begins with a `_` marker. After the
//! marker the arrays follow one another without separators, each as an 8-byte little-endian
//! `UInt64` count of its payload bytes and then the payload itself; a `DataArray`'s `offset`
//! attribute is the position of its count, in bytes from the first byte after the `_`. Values
//! are written bit for bit: a reader gets back exactly the `f64`s of the [`Frame`].
//!
//! Raw bytes inside an XML element make the file not well-formed XML. VTK's own readers (and so
//! ParaView and PyVista) read it — it is what VTK's writers produce by default — but generic XML
//! parsers, and readers built on one, do not. In particular meshio (5.3.5, checked) reads neither
//! `.vtp` files nor raw appended data.
//!
//! # The `.pvd` file
//! A `VTKFile` of `type="Collection"`, `version="0.1"`, one
//! `<DataSet timestep="…" group="" part="0" file="…" step="…"/>` per snapshot, in step order.
//! `file` is relative to the directory of the `.pvd`, with `/` separators. `step` is an extra
//! attribute of ours that readers ignore; [`Pvd::resume`] uses it to cut the collection back to
//! a checkpoint. `timestep` is written in Rust's shortest round-trip form, so it parses back to
//! the exact `f64`. [`Pvd`] rewrites the whole file (atomically, through
//! [`super::write_atomic`]) after each change, so it is always a valid collection of the
//! snapshots written so far.
//!
//! # Opening the files
//! * ParaView: File → Open, pick the `.pvd`: the snapshots become one time series (the time bar
//!   shows the simulation times). A single `.vtp` opens the same way. Colour by any bead field
//!   (point data) or triangle field (cell data).
//! * PyVista: `pyvista.read("snap.vtp")` for one snapshot; `r = pyvista.get_reader("sheet.pvd")`,
//!   then `r.time_values`, `r.set_active_time_value(t)` and `r.read()` for the series.
//! * VTK in Python: `vtkXMLPolyDataReader` for a `.vtp`.
//!
//! # Why by hand
//! The Rust crate for VTK files, `vtkio` (0.6.3, and the pre-release 0.7.0-rc2; its description
//! still reads "Parser and writer for the legacy VTK file format"), writes XML arrays only as
//! base64 inline in the XML (`format="binary"`). Its raw appended encoding is compiled only under
//! a `binary` feature that is commented out of its manifest, so it cannot be switched on. The
//! format needed here is small, and the writer below has no dependency beyond `std`.

use std::fmt::Write as _;
use std::io;
use std::path::{Component, Path, PathBuf};

use super::frame::{Field, Frame};
use super::{write_atomic, write_atomic_with};

/// Name of the bead-index array in the point data.
pub const ID_ARRAY: &str = "id";

/// The `.vtp` file for `frame`.
///
/// # Panics
/// If the frame is inconsistent (a field of the wrong length, a triangle naming a bead that does
/// not exist, an empty or repeated array name); [`write_vtp`] returns those as errors instead.
pub fn vtp_bytes(frame: &Frame) -> Vec<u8> {
    let mut out = Vec::new();
    match encode(frame, &mut out) {
        Ok(()) => out,
        Err(e) => panic!("vtp_bytes: {e}"),
    }
}

/// Writes the `.vtp` file for `frame` to `path`, atomically.
///
/// Errors with [`io::ErrorKind::InvalidInput`] (and writes nothing) if a bead field's length is
/// not the bead count, a triangle field's not the triangle count, a triangle names a bead that
/// does not exist, or an array name is empty or repeated within its section (`id` is taken in
/// the point data).
pub fn write_vtp(path: &Path, frame: &Frame) -> io::Result<()> {
    check(frame)?;
    write_atomic_with(path, |w| encode(frame, w))
}

fn invalid(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

fn check(frame: &Frame) -> io::Result<()> {
    let n = frame.positions.len();
    let nt = frame.triangles.len();
    if let Some((k, t)) = frame
        .triangles
        .iter()
        .enumerate()
        .find(|(_, t)| t.iter().any(|&b| b as usize >= n))
    {
        return Err(invalid(format!(
            "triangle {k} = {t:?} names a bead beyond the {n} beads"
        )));
    }
    i64::try_from(frame.step)
        .map_err(|_| invalid(format!("step {} does not fit in Int64", frame.step)))?;
    let sections: [(&str, &[Field], usize, &[&str]); 2] = [
        ("bead", frame.bead_fields, n, &[ID_ARRAY]),
        ("triangle", frame.triangle_fields, nt, &[]),
    ];
    for (kind, fields, len, reserved) in sections {
        for (k, f) in fields.iter().enumerate() {
            if f.values.len() != len {
                return Err(invalid(format!(
                    "{kind} field '{}' has {} values, expected {len}",
                    f.name,
                    f.values.len()
                )));
            }
            if f.name.is_empty() {
                return Err(invalid(format!("{kind} field {k} has an empty name")));
            }
            if reserved.contains(&f.name.as_str()) || fields[..k].iter().any(|g| g.name == f.name) {
                return Err(invalid(format!(
                    "{kind} field name '{}' is repeated or reserved",
                    f.name
                )));
            }
        }
    }
    Ok(())
}

/// The payload of one appended array.
enum Payload<'a> {
    F64(&'a [f64]),
    Points(&'a [crate::Vec3]),
    Connectivity(&'a [[u32; 3]]),
    /// 3, 6, …, 3·n.
    Offsets(usize),
    /// 0, 1, …, n − 1.
    Ids(usize),
    OneF64(f64),
    OneI64(i64),
}

impl Payload<'_> {
    fn bytes(&self) -> usize {
        8 * match self {
            Payload::F64(v) => v.len(),
            Payload::Points(p) => 3 * p.len(),
            Payload::Connectivity(t) => 3 * t.len(),
            Payload::Offsets(n) | Payload::Ids(n) => *n,
            Payload::OneF64(_) | Payload::OneI64(_) => 1,
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            Payload::F64(_) | Payload::Points(_) | Payload::OneF64(_) => "Float64",
            _ => "Int64",
        }
    }

    fn write(&self, out: &mut impl io::Write) -> io::Result<()> {
        match self {
            Payload::F64(v) => v.iter().try_for_each(|x| out.write_all(&x.to_le_bytes())),
            Payload::Points(p) => p.iter().try_for_each(|q| {
                q.to_array()
                    .iter()
                    .try_for_each(|x| out.write_all(&x.to_le_bytes()))
            }),
            Payload::Connectivity(t) => t
                .iter()
                .flatten()
                .try_for_each(|&b| out.write_all(&i64::from(b).to_le_bytes())),
            Payload::Offsets(n) => {
                (1..=*n).try_for_each(|k| out.write_all(&(3 * k as i64).to_le_bytes()))
            }
            Payload::Ids(n) => (0..*n).try_for_each(|k| out.write_all(&(k as i64).to_le_bytes())),
            Payload::OneF64(x) => out.write_all(&x.to_le_bytes()),
            Payload::OneI64(x) => out.write_all(&x.to_le_bytes()),
        }
    }
}

/// Escapes text for an XML attribute value in double quotes.
fn escape_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\t' => out.push_str("&#9;"),
            c => out.push(c),
        }
    }
    out
}

/// Collects the arrays in file order and writes their `DataArray` elements.
struct Layout<'a> {
    xml: String,
    payloads: Vec<Payload<'a>>,
    offset: usize,
}

impl<'a> Layout<'a> {
    fn array(&mut self, indent: &str, name: &str, extra: &str, p: Payload<'a>) {
        let _ = writeln!(
            self.xml,
            "{indent}<DataArray type=\"{}\" Name=\"{}\"{extra} format=\"appended\" offset=\"{}\"/>",
            p.type_name(),
            escape_attr(name),
            self.offset
        );
        self.offset += 8 + p.bytes();
        self.payloads.push(p);
    }
}

/// Streams the file to `out`, the XML header first, then the appended arrays.
fn encode(frame: &Frame, out: &mut impl io::Write) -> io::Result<()> {
    check(frame)?;
    let n = frame.positions.len();
    let nt = frame.triangles.len();
    let mut l = Layout {
        xml: String::new(),
        payloads: Vec::new(),
        offset: 0,
    };
    l.xml.push_str("<?xml version=\"1.0\"?>\n");
    l.xml.push_str(
        "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n",
    );
    l.xml.push_str("  <PolyData>\n    <FieldData>\n");
    let one = " NumberOfTuples=\"1\"";
    l.array("      ", "TimeValue", one, Payload::OneF64(frame.time));
    l.array("      ", "step", one, Payload::OneI64(frame.step as i64));
    l.array("      ", "r_wall", one, Payload::OneF64(frame.r_wall));
    l.xml.push_str("    </FieldData>\n");
    let _ = writeln!(
        l.xml,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{nt}\">"
    );
    l.xml.push_str("      <PointData>\n");
    for f in frame.bead_fields {
        l.array("        ", &f.name, "", Payload::F64(&f.values));
    }
    l.array("        ", ID_ARRAY, "", Payload::Ids(n));
    l.xml.push_str("      </PointData>\n      <CellData>\n");
    for f in frame.triangle_fields {
        l.array("        ", &f.name, "", Payload::F64(&f.values));
    }
    l.xml.push_str("      </CellData>\n      <Points>\n");
    l.array(
        "        ",
        "Points",
        " NumberOfComponents=\"3\"",
        Payload::Points(frame.positions),
    );
    l.xml.push_str("      </Points>\n      <Polys>\n");
    l.array(
        "        ",
        "connectivity",
        "",
        Payload::Connectivity(frame.triangles),
    );
    l.array("        ", "offsets", "", Payload::Offsets(nt));
    l.xml
        .push_str("      </Polys>\n    </Piece>\n  </PolyData>\n");
    l.xml.push_str("  <AppendedData encoding=\"raw\">\n   _");

    out.write_all(l.xml.as_bytes())?;
    for p in &l.payloads {
        out.write_all(&(p.bytes() as u64).to_le_bytes())?;
        p.write(out)?;
    }
    out.write_all(b"\n  </AppendedData>\n</VTKFile>\n")
}

/// One snapshot listed in a [`Pvd`].
#[derive(Debug, Clone, PartialEq)]
pub struct PvdEntry {
    pub time: f64,
    pub step: u64,
    /// Relative to the `.pvd`'s directory, `/`-separated.
    pub file: String,
}

/// A ParaView collection file (`.pvd`) listing the snapshots of one run by time; see the module
/// doc for its format. Steps are strictly increasing.
#[derive(Debug, Clone)]
pub struct Pvd {
    path: PathBuf,
    entries: Vec<PvdEntry>,
}

impl Pvd {
    /// A new, empty collection at `path`. Nothing is written until the first
    /// [`push`](Pvd::push); an existing file there is then replaced.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Pvd {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// Reopens the collection at `path`, written earlier by a [`Pvd`], keeping the entries with
    /// step ≤ `last_step` (those of the checkpoint being resumed from) and dropping the later
    /// ones, and rewrites the file so. A missing file gives an empty collection (the run may
    /// have stopped before its first snapshot); a file that is not one of ours is an
    /// [`io::ErrorKind::InvalidData`] error.
    pub fn resume(path: impl Into<PathBuf>, last_step: u64) -> io::Result<Self> {
        let path = path.into();
        let mut entries =
            match super::read_capped_text(&path, super::limits::PVD, "a ParaView collection") {
                Ok(text) => parse_pvd(&text).map_err(|e| {
                    io::Error::new(io::ErrorKind::InvalidData, format!("{path:?}: {e}"))
                })?,
                Err(e) if e.kind() == io::ErrorKind::NotFound => Vec::new(),
                Err(e) => return Err(e),
            };
        entries.retain(|e| e.step <= last_step);
        let pvd = Pvd { path, entries };
        pvd.write()?;
        Ok(pvd)
    }

    /// Adds the snapshot at `relative_file` (relative to the `.pvd`'s directory) with its time
    /// and step, and rewrites the `.pvd`. Errors with [`io::ErrorKind::InvalidInput`] if `time`
    /// is not finite, `step` is not beyond the last entry's, or `relative_file` is absolute,
    /// empty, not UTF-8, or climbs with `..`.
    pub fn push(
        &mut self,
        time: f64,
        step: u64,
        relative_file: impl AsRef<Path>,
    ) -> io::Result<()> {
        if !time.is_finite() {
            return Err(invalid(format!("snapshot time {time} is not finite")));
        }
        if let Some(last) = self.entries.last() {
            if step <= last.step {
                return Err(invalid(format!(
                    "snapshot step {step} is not after the last one, {}",
                    last.step
                )));
            }
        }
        let rel = relative_file.as_ref();
        let mut parts = Vec::new();
        for c in rel.components() {
            match c {
                Component::Normal(s) => parts.push(
                    s.to_str()
                        .ok_or_else(|| invalid(format!("snapshot file {rel:?} is not UTF-8")))?,
                ),
                Component::CurDir => {}
                _ => {
                    return Err(invalid(format!(
                        "snapshot file {rel:?} must be relative, below the .pvd's directory"
                    )))
                }
            }
        }
        if parts.is_empty() {
            return Err(invalid("empty snapshot file name".into()));
        }
        self.entries.push(PvdEntry {
            time,
            step,
            file: parts.join("/"),
        });
        if let Err(e) = self.write() {
            self.entries.pop();
            return Err(e);
        }
        Ok(())
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn entries(&self) -> &[PvdEntry] {
        &self.entries
    }

    /// The text of the `.pvd` file.
    pub fn to_xml(&self) -> String {
        let mut s = String::from("<?xml version=\"1.0\"?>\n");
        s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        s.push_str("  <Collection>\n");
        for e in &self.entries {
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{:?}\" group=\"\" part=\"0\" file=\"{}\" step=\"{}\"/>",
                e.time,
                escape_attr(&e.file),
                e.step
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }

    fn write(&self) -> io::Result<()> {
        write_atomic(&self.path, self.to_xml().as_bytes())
    }
}

/// Reverses [`escape_attr`] (and the numeric references any XML writer may use).
fn unescape_attr(s: &str) -> Result<String, String> {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let j = rest[i..]
            .find(';')
            .ok_or_else(|| format!("unterminated entity in {s:?}"))?;
        let ent = &rest[i + 1..i + j];
        let c = match ent {
            "amp" => '&',
            "lt" => '<',
            "gt" => '>',
            "quot" => '"',
            "apos" => '\'',
            _ => {
                let code = if let Some(h) = ent.strip_prefix("#x") {
                    u32::from_str_radix(h, 16).ok()
                } else if let Some(d) = ent.strip_prefix('#') {
                    d.parse().ok()
                } else {
                    None
                };
                code.and_then(char::from_u32)
                    .ok_or_else(|| format!("unknown entity &{ent}; in {s:?}"))?
            }
        };
        out.push(c);
        rest = &rest[i + j + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

/// The attributes of one start tag's inside (`name="value" …`).
fn parse_attrs(tag: &str) -> Result<Vec<(String, String)>, String> {
    let mut attrs = Vec::new();
    let mut rest = tag.trim();
    while !rest.is_empty() {
        let eq = rest
            .find('=')
            .ok_or_else(|| format!("bad attributes {tag:?}"))?;
        let name = rest[..eq].trim().to_string();
        let after = rest[eq + 1..].trim_start();
        let quote = after
            .chars()
            .next()
            .filter(|&q| q == '"' || q == '\'')
            .ok_or_else(|| format!("unquoted attribute {name} in {tag:?}"))?;
        let end = after[1..]
            .find(quote)
            .ok_or_else(|| format!("unterminated attribute {name} in {tag:?}"))?;
        attrs.push((name, unescape_attr(&after[1..1 + end])?));
        rest = after[end + 2..].trim_start();
    }
    Ok(attrs)
}

/// The entries of a `.pvd` written by [`Pvd`].
fn parse_pvd(text: &str) -> Result<Vec<PvdEntry>, String> {
    if !text.contains("type=\"Collection\"") {
        return Err("not a VTK Collection file".into());
    }
    let mut entries = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("<DataSet") {
        let tail = &rest[i + "<DataSet".len()..];
        let end = tail
            .find('>')
            .ok_or_else(|| "unterminated DataSet element".to_string())?;
        let inside = tail[..end].trim_end().trim_end_matches('/');
        let attrs = parse_attrs(inside)?;
        let get = |k: &str| {
            attrs
                .iter()
                .find(|(n, _)| n == k)
                .map(|(_, v)| v.as_str())
                .ok_or_else(|| format!("DataSet without a {k} attribute (not written by crumple)"))
        };
        let time: f64 = get("timestep")?
            .parse()
            .map_err(|e| format!("bad timestep: {e}"))?;
        let step: u64 = get("step")?.parse().map_err(|e| format!("bad step: {e}"))?;
        entries.push(PvdEntry {
            time,
            step,
            file: get("file")?.to_string(),
        });
        rest = &tail[end..];
    }
    Ok(entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Vec3;

    /// One `DataArray` of a parsed header.
    #[derive(Debug)]
    struct Array {
        section: String,
        name: String,
        ty: String,
        components: usize,
        offset: usize,
    }

    /// Parses our own header: every `DataArray` with the section it is in, and the appended
    /// block (after the `_`, up to the closing tag).
    fn parse(bytes: &[u8]) -> (String, Vec<Array>, &[u8]) {
        let marker = b"<AppendedData encoding=\"raw\">\n   _";
        let at = bytes
            .windows(marker.len())
            .position(|w| w == marker)
            .expect("appended data marker");
        let header = std::str::from_utf8(&bytes[..at]).unwrap().to_string();
        let closing = b"\n  </AppendedData>\n</VTKFile>\n";
        assert!(bytes.ends_with(closing));
        let block = &bytes[at + marker.len()..bytes.len() - closing.len()];
        let mut arrays = Vec::new();
        let mut section = String::new();
        for line in header.lines() {
            let t = line.trim();
            for s in ["FieldData", "PointData", "CellData", "Points", "Polys"] {
                if t == format!("<{s}>") {
                    section = s.to_string();
                }
            }
            if let Some(inner) = t.strip_prefix("<DataArray") {
                let attrs = parse_attrs(inner.trim_end_matches("/>")).unwrap();
                let get = |k: &str| attrs.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone());
                assert_eq!(get("format").as_deref(), Some("appended"));
                arrays.push(Array {
                    section: section.clone(),
                    name: get("Name").unwrap(),
                    ty: get("type").unwrap(),
                    components: get("NumberOfComponents").map_or(1, |c| c.parse().unwrap()),
                    offset: get("offset").unwrap().parse().unwrap(),
                });
            }
        }
        (header, arrays, block)
    }

    fn f64s(b: &[u8]) -> Vec<f64> {
        b.chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    fn i64s(b: &[u8]) -> Vec<i64> {
        b.chunks_exact(8)
            .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    struct Owned {
        positions: Vec<Vec3>,
        bonds: Vec<[u32; 2]>,
        triangles: Vec<[u32; 3]>,
        beads: Vec<Field>,
        tris: Vec<Field>,
    }

    fn sample() -> Owned {
        // Values chosen to have every mantissa bit in play, and a NaN and a −0.
        let positions = vec![
            Vec3::new(0.1, -0.2, 1.0 / 3.0),
            Vec3::new(1e-300, 2.5e300, -0.0),
            Vec3::new(std::f64::consts::PI, -std::f64::consts::E, 7.0),
            Vec3::new(-1.25, 0.0, 1.0 + f64::EPSILON),
        ];
        Owned {
            positions,
            bonds: vec![[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            beads: vec![
                Field::new("energy", vec![1.5, -2.0, 1e-12, 0.3]),
                Field::new("a<b & \"c\"", vec![f64::NAN, 4.0, 5.0, f64::MIN_POSITIVE]),
            ],
            tris: vec![Field::new("strain", vec![0.125, -7.75])],
        }
    }

    fn frame(o: &Owned) -> Frame<'_> {
        Frame {
            step: 12345,
            time: 61.725,
            r_wall: 9.87654321,
            positions: &o.positions,
            bonds: &o.bonds,
            triangles: &o.triangles,
            bead_fields: &o.beads,
            triangle_fields: &o.tris,
            bead_diameter: None,
        }
    }

    #[test]
    fn header_offsets_match_the_appended_blocks_and_values_read_back_exactly() {
        let o = sample();
        let f = frame(&o);
        let bytes = vtp_bytes(&f);
        let (header, arrays, block) = parse(&bytes);
        assert!(header.contains(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
             header_type=\"UInt64\">"
        ));
        assert!(header.contains(
            "<Piece NumberOfPoints=\"4\" NumberOfVerts=\"0\" NumberOfLines=\"0\" \
             NumberOfStrips=\"0\" NumberOfPolys=\"2\">"
        ));
        assert!(header.contains("Name=\"a&lt;b &amp; &quot;c&quot;\""));

        // Walk the block: each array's offset is where its count starts, the arrays are
        // contiguous, and the last one ends where the block ends.
        let mut pos = 0;
        let mut payload = std::collections::HashMap::new();
        for a in &arrays {
            assert_eq!(a.offset, pos, "offset of {}", a.name);
            let count = u64::from_le_bytes(block[pos..pos + 8].try_into().unwrap()) as usize;
            pos += 8;
            payload.insert(
                (a.section.clone(), a.name.clone()),
                &block[pos..pos + count],
            );
            pos += count;
        }
        assert_eq!(pos, block.len());

        let names: Vec<(&str, &str, &str, usize)> = arrays
            .iter()
            .map(|a| {
                (
                    a.section.as_str(),
                    a.name.as_str(),
                    a.ty.as_str(),
                    a.components,
                )
            })
            .collect();
        assert_eq!(
            names,
            [
                ("FieldData", "TimeValue", "Float64", 1),
                ("FieldData", "step", "Int64", 1),
                ("FieldData", "r_wall", "Float64", 1),
                ("PointData", "energy", "Float64", 1),
                ("PointData", "a<b & \"c\"", "Float64", 1),
                ("PointData", "id", "Int64", 1),
                ("CellData", "strain", "Float64", 1),
                ("Points", "Points", "Float64", 3),
                ("Polys", "connectivity", "Int64", 1),
                ("Polys", "offsets", "Int64", 1),
            ]
        );
        let get = |s: &str, n: &str| payload[&(s.to_string(), n.to_string())];
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();

        let pts: Vec<f64> = o.positions.iter().flat_map(|p| p.to_array()).collect();
        assert_eq!(bits(&f64s(get("Points", "Points"))), bits(&pts));
        for fl in &o.beads {
            assert_eq!(bits(&f64s(get("PointData", &fl.name))), bits(&fl.values));
        }
        assert_eq!(
            bits(&f64s(get("CellData", "strain"))),
            bits(&o.tris[0].values)
        );
        assert_eq!(i64s(get("PointData", "id")), [0, 1, 2, 3]);
        assert_eq!(i64s(get("Polys", "connectivity")), [0, 1, 2, 0, 2, 3]);
        assert_eq!(i64s(get("Polys", "offsets")), [3, 6]);
        assert_eq!(f64s(get("FieldData", "TimeValue")), [61.725]);
        assert_eq!(i64s(get("FieldData", "step")), [12345]);
        assert_eq!(f64s(get("FieldData", "r_wall")), [9.87654321]);
    }

    #[test]
    fn an_empty_frame_is_well_formed() {
        let f = Frame {
            step: 0,
            time: 0.0,
            r_wall: 1.0,
            positions: &[],
            bonds: &[],
            triangles: &[],
            bead_fields: &[],
            triangle_fields: &[],
            bead_diameter: None,
        };
        let bytes = vtp_bytes(&f);
        let (_, arrays, block) = parse(&bytes);
        // 3 field-data values, then ids, points, connectivity, offsets with no payload.
        assert_eq!(arrays.len(), 7);
        assert_eq!(block.len(), 3 * 16 + 4 * 8);
    }

    #[test]
    fn bad_frames_are_invalid_input_and_write_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.vtp");
        let o = sample();
        let mut cases: Vec<(Owned, &str)> = Vec::new();
        let mut a = sample();
        a.beads[1].values.pop();
        cases.push((a, "bead field"));
        let mut b = sample();
        b.tris[0].values.push(1.0);
        cases.push((b, "triangle field"));
        let mut c = sample();
        c.triangles[1][2] = 4;
        cases.push((c, "triangle 1"));
        let mut d = sample();
        d.beads[1].name = "energy".into();
        cases.push((d, "repeated"));
        let mut e = sample();
        e.beads[0].name = "id".into();
        cases.push((e, "reserved"));
        for (owned, what) in &cases {
            let err = write_vtp(&path, &frame(owned)).unwrap_err();
            assert_eq!(err.kind(), io::ErrorKind::InvalidInput, "{what}");
            assert!(err.to_string().contains(what), "{err}");
            assert!(!path.exists());
        }
        write_vtp(&path, &frame(&o)).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), vtp_bytes(&frame(&o)));
    }

    #[test]
    #[should_panic(expected = "bead field")]
    fn vtp_bytes_panics_on_a_bad_frame() {
        let mut o = sample();
        o.beads[0].values.push(0.0);
        vtp_bytes(&frame(&o));
    }

    #[test]
    fn pvd_lists_entries_and_resume_drops_later_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sheet.pvd");
        let mut pvd = Pvd::new(&path);
        let times = [0.0, 0.1 + 0.2, 1e-7, 12345.678];
        for (k, &t) in times.iter().enumerate() {
            let step = 100 * k as u64;
            pvd.push(t, step, format!("vtk/snap_{step:09}.vtp"))
                .unwrap();
            // Rewritten each time: always the whole, valid list.
            let back = parse_pvd(&std::fs::read_to_string(&path).unwrap()).unwrap();
            assert_eq!(back, pvd.entries());
        }
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains(
            "<DataSet timestep=\"0.30000000000000004\" group=\"\" part=\"0\" \
             file=\"vtk/snap_000000100.vtp\" step=\"100\"/>"
        ));

        let resumed = Pvd::resume(&path, 150).unwrap();
        assert_eq!(resumed.entries(), &pvd.entries()[..2]);
        // Times come back bit for bit.
        assert_eq!(
            resumed.entries()[1].time.to_bits(),
            (0.1f64 + 0.2).to_bits()
        );
        // The file itself is cut back at once.
        let back = parse_pvd(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(back, resumed.entries());

        // Resuming at an existing step keeps that step; then the run goes on from it.
        let mut again = Pvd::resume(&path, 100).unwrap();
        assert_eq!(again.entries().len(), 2);
        assert_eq!(
            again.push(0.5, 100, "x.vtp").unwrap_err().kind(),
            io::ErrorKind::InvalidInput
        );
        again.push(0.5, 200, "x.vtp").unwrap();
        assert_eq!(Pvd::resume(&path, u64::MAX).unwrap().entries().len(), 3);

        // A missing file resumes empty.
        let fresh = Pvd::resume(dir.path().join("none.pvd"), 10).unwrap();
        assert!(fresh.entries().is_empty());
    }

    #[test]
    fn pvd_rejects_bad_input() {
        let dir = tempfile::tempdir().unwrap();
        let mut pvd = Pvd::new(dir.path().join("a.pvd"));
        for (t, f) in [
            (f64::NAN, "a.vtp"),
            (1.0, "/abs/a.vtp"),
            (1.0, "../a.vtp"),
            (1.0, ""),
        ] {
            assert_eq!(
                pvd.push(t, 1, f).unwrap_err().kind(),
                io::ErrorKind::InvalidInput,
                "{t} {f}"
            );
        }
        assert!(pvd.entries().is_empty());
        pvd.push(1.0, 1, "./sub/a & b.vtp").unwrap();
        assert_eq!(pvd.entries()[0].file, "sub/a & b.vtp");
        let back = Pvd::resume(dir.path().join("a.pvd"), 1).unwrap();
        assert_eq!(back.entries()[0].file, "sub/a & b.vtp");

        // Someone else's collection (no step attribute) is not silently mangled.
        let other = dir.path().join("other.pvd");
        std::fs::write(
            &other,
            "<VTKFile type=\"Collection\" version=\"0.1\"><Collection>\
             <DataSet timestep=\"0\" file=\"f.vtp\"/></Collection></VTKFile>",
        )
        .unwrap();
        let err = Pvd::resume(&other, 5).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::InvalidData);
    }
}
