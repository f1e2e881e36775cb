//! LAMMPS text dumps (`dump custom` and `dump atom`).

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use super::common::*;
use crate::Vec3;

/// One frame of a `dump custom` file.
#[derive(Debug, Clone, PartialEq)]
pub struct DumpFrame {
    /// The timestep.
    pub step: u64,
    /// Atom ids, ascending.
    pub ids: Vec<u64>,
    /// Cartesian positions in id order: unwrapped when the dump has unwrapped coordinates or
    /// image flags, otherwise as wrapped by LAMMPS.
    pub positions: Vec<Vec3>,
    /// Box origin (xlo, ylo, zlo); for a triclinic box the true origin, not the bounding box.
    pub box_lo: Vec3,
    /// (xhi, yhi, zhi); for a triclinic box the true bounds, not the bounding box.
    pub box_hi: Vec3,
    /// Tilt factors (xy, xz, yz) of a triclinic box.
    pub tilt: Option<Vec3>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CoordKind {
    Unwrapped,
    ScaledUnwrapped,
    Wrapped,
    Scaled,
}

/// Where one frame started and what was read of it.
struct FrameRead {
    step: u64,
    start_line: usize,
    start_offset: u64,
    frame: Option<DumpFrame>,
}

/// Reads the frames of a text `dump custom` (or `dump atom`) file one at a time. It is an
/// [`Iterator`] of `Result<DumpFrame, LammpsError>`; after an error it yields nothing more.
pub struct DumpReader {
    file: String,
    reader: Box<dyn BufRead + Send>,
    /// Lines consumed so far (the number of the last line read).
    line_no: usize,
    /// Bytes consumed so far.
    offset: u64,
    /// Byte offset of the start of the last line read.
    line_offset: u64,
    done: bool,
}

impl std::fmt::Debug for DumpReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DumpReader")
            .field("file", &self.file)
            .field("line_no", &self.line_no)
            .field("done", &self.done)
            .finish()
    }
}

/// Tokens of a line joined by single spaces, for comparing `ITEM:` lines.
fn normalized(line: &str) -> String {
    line.split_whitespace().collect::<Vec<_>>().join(" ")
}

impl DumpReader {
    /// Opens a dump file.
    pub fn open(path: &Path) -> Result<Self, LammpsError> {
        let file = path.display().to_string();
        let f = File::open(path).map_err(|e| io_err(&file, e))?;
        crate::io::check_regular(&f, u64::MAX, "a LAMMPS dump").map_err(|e| io_err(&file, e))?;
        Self::from_reader(&file, BufReader::new(f))
    }

    /// Reads a dump from any buffered reader; `name` is the file name used in error messages.
    pub fn from_reader<R: BufRead + Send + 'static>(
        name: &str,
        mut reader: R,
    ) -> Result<Self, LammpsError> {
        let head = reader.fill_buf().map_err(|e| io_err(name, e))?;
        if let Some(kind) = compressed_kind(head) {
            return Err(refuse_compressed(name, kind));
        }
        Ok(DumpReader {
            file: name.to_string(),
            reader: Box::new(reader),
            line_no: 0,
            offset: 0,
            line_offset: 0,
            done: false,
        })
    }

    /// Opens `path` positioned at byte `offset`, which is the start of line `line + 1`.
    fn open_at(path: &Path, offset: u64, line: usize) -> Result<Self, LammpsError> {
        let file = path.display().to_string();
        let mut f = File::open(path).map_err(|e| io_err(&file, e))?;
        f.seek(SeekFrom::Start(offset))
            .map_err(|e| io_err(&file, e))?;
        Ok(DumpReader {
            file,
            reader: Box::new(BufReader::new(f)),
            line_no: line,
            offset,
            line_offset: offset,
            done: false,
        })
    }

    /// The file name used in error messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The next frame, `None` at the end of the file (or after an error).
    pub fn next_frame(&mut self) -> Option<Result<DumpFrame, LammpsError>> {
        if self.done {
            return None;
        }
        match self.read_frame(&mut |_| true) {
            Ok(Some(FrameRead { frame: Some(f), .. })) => Some(Ok(f)),
            Ok(_) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }

    /// Reads one line (without its line terminator) and returns its number.
    fn read_line(&mut self) -> Result<Option<(usize, String)>, LammpsError> {
        let mut buf = Vec::new();
        let limit = crate::io::limits::DUMP_LINE;
        let n = (&mut self.reader)
            .take(limit + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| io_err(&self.file, e))?;
        if n == 0 {
            return Ok(None);
        }
        if n as u64 > limit {
            return Err(perr(
                &self.file,
                self.line_no + 1,
                format!(
                    "a line longer than {} MiB (a dump's lines are short: is it a text dump?)",
                    limit >> 20
                ),
            ));
        }
        self.line_offset = self.offset;
        self.offset += n as u64;
        self.line_no += 1;
        if buf.last() == Some(&b'\n') {
            buf.pop();
            if buf.last() == Some(&b'\r') {
                buf.pop();
            }
        }
        let line = String::from_utf8(buf).map_err(|_| {
            perr(
                &self.file,
                self.line_no,
                "not valid UTF-8 text (a binary dump? only text dumps are read)",
            )
        })?;
        Ok(Some((self.line_no, line)))
    }

    /// Reads a line that must exist: the end of the file here means the frame is truncated.
    fn expect_line(
        &mut self,
        frame_line: usize,
        what: &str,
    ) -> Result<(usize, String), LammpsError> {
        match self.read_line()? {
            Some(l) => Ok(l),
            None => Err(truncated(
                &self.file,
                format!("the frame starting at line {frame_line} ends before {what}"),
            )),
        }
    }

    /// Reads an `ITEM:` line that must be exactly `item`.
    fn expect_item(&mut self, frame_line: usize, item: &str) -> Result<(), LammpsError> {
        let (ln, l) = self.expect_line(frame_line, &format!("'{item}'"))?;
        if normalized(&l) != item {
            return Err(perr(
                &self.file,
                ln,
                format!("expected '{item}', found {}", show(l.trim())),
            ));
        }
        Ok(())
    }

    /// Reads the next frame. The atom lines are parsed only if `want(step)`; otherwise they are
    /// only counted. `Ok(None)` at a clean end of the file.
    fn read_frame(
        &mut self,
        want: &mut dyn FnMut(u64) -> bool,
    ) -> Result<Option<FrameRead>, LammpsError> {
        let (start, mut line) = loop {
            match self.read_line()? {
                None => return Ok(None),
                Some((_, l)) if l.trim().is_empty() => continue,
                Some(x) => break x,
            }
        };
        let start_offset = self.line_offset;
        let mut ln = start;
        // Optional items that dump_modify puts before the timestep.
        loop {
            match normalized(&line).as_str() {
                "ITEM: TIMESTEP" => break,
                item @ ("ITEM: UNITS" | "ITEM: TIME") => {
                    self.expect_line(start, &format!("the value of '{item}'"))?;
                    (ln, line) = self.expect_line(start, "'ITEM: TIMESTEP'")?;
                }
                _ => {
                    return Err(perr(
                        &self.file,
                        ln,
                        format!(
                            "expected 'ITEM: TIMESTEP' (the start of a frame), found {}",
                            show(line.trim())
                        ),
                    ))
                }
            }
        }

        let (ln, l) = self.expect_line(start, "the timestep value")?;
        let step = l.trim().parse::<u64>().map_err(|_| {
            perr(
                &self.file,
                ln,
                format!(
                    "expected the timestep (a non-negative integer), found {}",
                    show(l.trim())
                ),
            )
        })?;

        self.expect_item(start, "ITEM: NUMBER OF ATOMS")?;
        let (ln, l) = self.expect_line(start, "the number of atoms")?;
        let natoms = l
            .trim()
            .parse::<u64>()
            .ok()
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| {
                perr(
                    &self.file,
                    ln,
                    format!(
                        "expected the number of atoms (a non-negative integer), found {}",
                        show(l.trim())
                    ),
                )
            })?;

        // Box.
        let (ln, l) = self.expect_line(start, "'ITEM: BOX BOUNDS'")?;
        let toks: Vec<&str> = l.split_whitespace().collect();
        if toks.len() < 3 || toks[..3] != ["ITEM:", "BOX", "BOUNDS"] {
            return Err(perr(
                &self.file,
                ln,
                format!("expected 'ITEM: BOX BOUNDS ...', found {}", show(l.trim())),
            ));
        }
        if toks[3..].contains(&"abc") {
            return Err(perr(
                &self.file,
                ln,
                "general triclinic boxes ('ITEM: BOX BOUNDS abc origin') are not supported",
            ));
        }
        let triclinic = toks[3..].contains(&"xy");
        let mut bounds = [[0.0f64; 3]; 3];
        for (d, axis) in ["x", "y", "z"].iter().enumerate() {
            let (bl, b) = self.expect_line(start, "the end of the box bounds")?;
            let vals: Vec<&str> = b.split_whitespace().collect();
            let (k, desc) = if triclinic {
                let tilt = ["xy", "xz", "yz"][d];
                (3, format!("{axis}lo_bound {axis}hi_bound {tilt}"))
            } else {
                (2, format!("{axis}lo {axis}hi"))
            };
            if vals.len() != k {
                return Err(perr(
                    &self.file,
                    bl,
                    format!(
                        "box bounds: expected {k} numbers ({desc}), found {}",
                        vals.len()
                    ),
                ));
            }
            for (j, v) in vals.iter().enumerate() {
                bounds[d][j] = parse_f64(v, "box bounds").map_err(|m| perr(&self.file, bl, m))?;
            }
            if bounds[d][1] <= bounds[d][0] {
                return Err(perr(
                    &self.file,
                    bl,
                    format!(
                        "box bounds: {axis}hi {} must exceed {axis}lo {}",
                        bounds[d][1], bounds[d][0]
                    ),
                ));
            }
        }
        let geom = if triclinic {
            let (xy, xz, yz) = (bounds[0][2], bounds[1][2], bounds[2][2]);
            let xmin = 0.0f64.min(xy).min(xz).min(xy + xz);
            let xmax = 0.0f64.max(xy).max(xz).max(xy + xz);
            BoxGeom {
                lo: Vec3::new(
                    bounds[0][0] - xmin,
                    bounds[1][0] - 0.0f64.min(yz),
                    bounds[2][0],
                ),
                hi: Vec3::new(
                    bounds[0][1] - xmax,
                    bounds[1][1] - 0.0f64.max(yz),
                    bounds[2][1],
                ),
                tilt: Vec3::new(xy, xz, yz),
            }
        } else {
            BoxGeom {
                lo: Vec3::new(bounds[0][0], bounds[1][0], bounds[2][0]),
                hi: Vec3::new(bounds[0][1], bounds[1][1], bounds[2][1]),
                tilt: Vec3::ZERO,
            }
        };

        // Columns.
        let (aln, l) = self.expect_line(start, "'ITEM: ATOMS'")?;
        let toks: Vec<&str> = l.split_whitespace().collect();
        if toks.len() < 2 || toks[..2] != ["ITEM:", "ATOMS"] {
            return Err(perr(
                &self.file,
                aln,
                format!("expected 'ITEM: ATOMS <columns>', found {}", show(l.trim())),
            ));
        }
        let names: Vec<String> = toks[2..].iter().map(|s| s.to_string()).collect();
        let col = |name: &str| names.iter().position(|n| n == name);
        let listing = names.join(" ");
        let Some(id_col) = col("id") else {
            return Err(perr(
                &self.file,
                aln,
                format!("ITEM: ATOMS has no 'id' column (columns: {listing})"),
            ));
        };
        let sets = [
            (["xu", "yu", "zu"], CoordKind::Unwrapped),
            (["xsu", "ysu", "zsu"], CoordKind::ScaledUnwrapped),
            (["x", "y", "z"], CoordKind::Wrapped),
            (["xs", "ys", "zs"], CoordKind::Scaled),
        ];
        let Some((xyz_cols, kind)) = sets.iter().find_map(|(set, kind)| {
            let c = [col(set[0])?, col(set[1])?, col(set[2])?];
            Some((c, *kind))
        }) else {
            return Err(perr(
                &self.file,
                aln,
                format!(
                    "ITEM: ATOMS has no complete set of coordinate columns (x y z, xu yu zu, \
                     xs ys zs or xsu ysu zsu; columns: {listing})"
                ),
            ));
        };
        let image_cols = match kind {
            CoordKind::Wrapped | CoordKind::Scaled => match (col("ix"), col("iy"), col("iz")) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                _ => None,
            },
            _ => None,
        };
        let ncols = names.len();
        let summary = if ncols <= 6 {
            listing.clone()
        } else {
            format!("{} ...", names[..5].join(" "))
        };

        // Atom lines.
        let parse = want(step);
        let mut recs: Vec<(u64, Vec3, usize)> = if parse {
            Vec::with_capacity(natoms.min(1 << 20))
        } else {
            Vec::new()
        };
        for k in 0..natoms {
            let Some((ln, l)) = self.read_line()? else {
                return Err(truncated(
                    &self.file,
                    format!(
                        "the frame at line {start} (step {step}) says {natoms} atoms, the file \
                         ends after {k}"
                    ),
                ));
            };
            if l.trim_start().starts_with("ITEM:") {
                return Err(perr(
                    &self.file,
                    ln,
                    format!(
                        "the frame at line {start} (step {step}) says {natoms} atoms, found {k} \
                         before this ITEM line"
                    ),
                ));
            }
            if !parse {
                continue;
            }
            let toks: Vec<&str> = l.split_whitespace().collect();
            if toks.len() != ncols {
                return Err(perr(
                    &self.file,
                    ln,
                    format!("expected {ncols} columns ({summary}), found {}", toks.len()),
                ));
            }
            let what = |c: usize| format!("column {} ({})", c + 1, names[c]);
            let e = |m: String| perr(&self.file, ln, m);
            let id = parse_u64(toks[id_col], &what(id_col)).map_err(e)?;
            let mut r = [0.0; 3];
            for (d, &c) in xyz_cols.iter().enumerate() {
                r[d] = parse_f64(toks[c], &what(c)).map_err(e)?;
            }
            let r = Vec3::from_array(r);
            let mut pos = match kind {
                CoordKind::Unwrapped | CoordKind::Wrapped => r,
                CoordKind::Scaled | CoordKind::ScaledUnwrapped => geom.fractional_to_cartesian(r),
            };
            if let Some(ic) = image_cols {
                let mut img = [0i64; 3];
                for (d, &c) in ic.iter().enumerate() {
                    img[d] = parse_i64(toks[c], &what(c)).map_err(e)?;
                }
                pos += geom.image_shift(img);
            }
            recs.push((id, pos, ln));
        }

        let frame = if parse {
            recs.sort_by_key(|r| (r.0, r.2));
            for w in recs.windows(2) {
                if w[0].0 == w[1].0 {
                    return Err(perr(
                        &self.file,
                        w[1].2,
                        format!(
                            "duplicate atom id {} in the frame at line {start} (step {step}); \
                             also on line {}",
                            w[0].0, w[0].2
                        ),
                    ));
                }
            }
            Some(DumpFrame {
                step,
                ids: recs.iter().map(|r| r.0).collect(),
                positions: recs.iter().map(|r| r.1).collect(),
                box_lo: geom.lo,
                box_hi: geom.hi,
                tilt: triclinic.then_some(geom.tilt),
            })
        } else {
            None
        };
        Ok(Some(FrameRead {
            step,
            start_line: start,
            start_offset,
            frame,
        }))
    }
}

impl Iterator for DumpReader {
    type Item = Result<DumpFrame, LammpsError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_frame()
    }
}

/// Reads one frame of a dump file: the first frame with timestep `step`, or the last frame when
/// `step` is `None`. Frames before the wanted one are checked for structure (items, atom line
/// counts) but their atom lines are not parsed; any error in them, including a truncated last
/// frame, is returned rather than skipped (use [`DumpReader`] to take the frames before it).
pub fn read_dump_frame(path: &Path, step: Option<u64>) -> Result<DumpFrame, LammpsError> {
    let mut r = DumpReader::open(path)?;
    let mut nframes = 0usize;
    let mut steps: Option<(u64, u64)> = None;
    let mut last: Option<(usize, u64)> = None;
    let mut want = |s: u64| step == Some(s);
    while let Some(fr) = r.read_frame(&mut want)? {
        nframes += 1;
        steps = Some((steps.map_or(fr.step, |(a, _)| a), fr.step));
        if let Some(f) = fr.frame {
            return Ok(f);
        }
        last = Some((fr.start_line, fr.start_offset));
    }
    match (step, last) {
        (None, Some((line, offset))) => {
            // Parse the last frame, found in the first pass, by seeking back to it.
            let mut r = DumpReader::open_at(path, offset, line - 1)?;
            match r.read_frame(&mut |_| true)? {
                Some(FrameRead { frame: Some(f), .. }) => Ok(f),
                _ => Err(invalid(
                    &r.file,
                    format!("the last frame (line {line}) changed while it was read"),
                )),
            }
        }
        (None, None) => Err(invalid(&r.file, "no frames (an empty dump file)")),
        (Some(s), _) => Err(invalid(
            &r.file,
            match steps {
                Some((a, b)) => {
                    format!("no frame with step {s} ({nframes} frames, from step {a} to step {b})")
                }
                None => format!("no frame with step {s} (the file has no frames)"),
            },
        )),
    }
}
