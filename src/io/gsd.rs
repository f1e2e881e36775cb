//! GSD trajectory output (HOOMD-blue's binary format), and a small reader for it.
//!
//! # What is written
//! Files follow the GSD **file layer version 2.0** with the **`hoomd` schema, version 1.4**, so
//! that OVITO, VMD's gsd plugin, freud and the official `gsd` Python package read them. Every
//! frame holds
//!
//! | chunk                          | type    | shape | when                      |
//! |--------------------------------|---------|-------|---------------------------|
//! | `configuration/step`           | uint64  | 1×1   | every frame               |
//! | `configuration/dimensions`     | uint8   | 1×1   | frame 0 (value 3)         |
//! | `configuration/box`            | float32 | 6×1   | every frame               |
//! | `particles/N`                  | uint32  | 1×1   | every frame               |
//! | `particles/types`              | int8    | 1×2   | topology frames (`["A"]`) |
//! | `particles/typeid`             | uint32  | N×1   | topology frames (zeros)   |
//! | `particles/diameter`           | float32 | N×1   | topology frames (h), when the frame has it |
//! | `particles/position`           | float32 | N×3   | every frame               |
//! | `bonds/N`, `bonds/types`, `bonds/typeid`, `bonds/group` (uint32 B×2) | | | topology frames |
//! | `log/particles/<field>`        | float64 | N×1   | every frame, each bead field |
//! | `log/crumple/time`, `log/crumple/r_wall` | float64 | 1×1 | every frame        |
//!
//! The box is the cube of side L = 2·r_wall·1.05 + 2 centred at the origin, written every
//! frame because the wall shrinks. "Topology frames" are frame 0 and any later frame whose bead
//! or bond count differs from frame 0's: the schema defines a chunk missing from frame *i* as
//! frame 0's chunk when *N* agrees, so a fixed topology costs nothing after frame 0.
//!
//! After every [`GsdWriter::write_frame`] the file is complete and synced to disk. A frame's data
//! is written before the index entries that make it visible, so a crash mid-frame leaves the
//! earlier frames readable (the official reader ignores data no index entry points at).
//!
//! # Known limits
//! * The hoomd schema has no triangles, so the sheet's triangles and per-triangle fields are not
//!   written; the VTK output is the place for them.
//! * Positions and the box are float32 (about 7 significant digits): GSD output is for viewing
//!   and analysis, not for restarting (that is the state file's job).
//! * The reader reads only file layer 2.x (not 1.0), little-endian files. It returns raw chunks:
//!   it does not apply the schema's frame-0 and default-value rules.
//! * Resuming assumes `configuration/step` increases frame to frame: it keeps the frames before
//!   the first one whose step exceeds `last_step`.
//! * At most 65535 distinct chunk names per file (16-bit name ids). One writer per file, no
//!   locking. Data chunks are packed without alignment padding (the spec asks for none).

use std::collections::HashMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::frame::Frame;

/// GSD element type ids (file layer spec, `gsd_type`).
pub mod type_id {
    pub const UINT8: u8 = 1;
    pub const UINT16: u8 = 2;
    pub const UINT32: u8 = 3;
    pub const UINT64: u8 = 4;
    pub const INT8: u8 = 5;
    pub const INT16: u8 = 6;
    pub const INT32: u8 = 7;
    pub const INT64: u8 = 8;
    pub const FLOAT: u8 = 9;
    pub const DOUBLE: u8 = 10;
    /// Added in file layer 2.1; read, never written.
    pub const CHARACTER: u8 = 11;

    /// Bytes per element, or `None` for an unknown id.
    pub fn size(t: u8) -> Option<u64> {
        match t {
            UINT8 | INT8 | CHARACTER => Some(1),
            UINT16 | INT16 => Some(2),
            UINT32 | INT32 | FLOAT => Some(4),
            UINT64 | INT64 | DOUBLE => Some(8),
            _ => None,
        }
    }
}

/// The file layer's magic number, the first 8 bytes of every GSD file (little-endian).
pub const MAGIC: u64 = 0x65DF_65DF_65DF_65DF;
const HEADER_SIZE: u64 = 256;
const ENTRY_SIZE: u64 = 32;
/// The namelist is allocated in units of this many bytes (the header counts units, not bytes).
const NAME_UNIT: u64 = 64;
const INITIAL_INDEX_ENTRIES: u64 = 128;
const INITIAL_NAMELIST_UNITS: u64 = 16;
const FILE_VERSION: u32 = 2 << 16;
const SCHEMA_VERSION: u32 = (1 << 16) | 4;
/// The C library uses 0xFFFF as "no such name", so ids stop one short of it.
const MAX_NAMES: usize = u16::MAX as usize;

/// Everything that can go wrong reading or writing a GSD file; every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum GsdError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a GSD file (bad magic number)", path.display())]
    NotGsd { path: PathBuf },
    #[error("{}: GSD file layer version {major}.{minor} is not supported (only 2.x)", path.display())]
    Version {
        path: PathBuf,
        major: u16,
        minor: u16,
    },
    #[error("{}: corrupt or truncated GSD file: {what}", path.display())]
    Corrupt { path: PathBuf, what: String },
    #[error("{}: bead field '{name}' has {got} values, expected one per bead ({expected})", path.display())]
    FieldLength {
        path: PathBuf,
        name: String,
        expected: usize,
        got: usize,
    },
    #[error("{}: {what}", path.display())]
    Invalid { path: PathBuf, what: String },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> GsdError + '_ {
    move |source| GsdError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn corrupt(path: &Path, what: impl Into<String>) -> GsdError {
    GsdError::Corrupt {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

fn invalid(path: &Path, what: impl Into<String>) -> GsdError {
    GsdError::Invalid {
        path: path.to_path_buf(),
        what: what.into(),
    }
}

/// The 256-byte file header, minus the magic number and the reserved bytes.
#[derive(Debug, Clone, Copy)]
struct Header {
    index_location: u64,
    index_allocated: u64,
    namelist_location: u64,
    namelist_units: u64,
    schema_version: u32,
    gsd_version: u32,
    application: [u8; 64],
    schema: [u8; 64],
}

fn fixed_str(s: &str) -> [u8; 64] {
    // 63 bytes at most, so the field stays 0-terminated as C readers expect.
    let mut out = [0u8; 64];
    let mut n = s.len().min(63);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    out[..n].copy_from_slice(&s.as_bytes()[..n]);
    out
}

fn c_str(b: &[u8]) -> String {
    let end = b.iter().position(|&c| c == 0).unwrap_or(b.len());
    String::from_utf8_lossy(&b[..end]).into_owned()
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

impl Header {
    fn encode(&self) -> [u8; HEADER_SIZE as usize] {
        let mut b = [0u8; HEADER_SIZE as usize];
        b[0..8].copy_from_slice(&MAGIC.to_le_bytes());
        b[8..16].copy_from_slice(&self.index_location.to_le_bytes());
        b[16..24].copy_from_slice(&self.index_allocated.to_le_bytes());
        b[24..32].copy_from_slice(&self.namelist_location.to_le_bytes());
        b[32..40].copy_from_slice(&self.namelist_units.to_le_bytes());
        b[40..44].copy_from_slice(&self.schema_version.to_le_bytes());
        b[44..48].copy_from_slice(&self.gsd_version.to_le_bytes());
        b[48..112].copy_from_slice(&self.application);
        b[112..176].copy_from_slice(&self.schema);
        b
    }

    fn decode(b: &[u8; HEADER_SIZE as usize]) -> (u64, Header) {
        let header = Header {
            index_location: u64_at(b, 8),
            index_allocated: u64_at(b, 16),
            namelist_location: u64_at(b, 24),
            namelist_units: u64_at(b, 32),
            schema_version: u32_at(b, 40),
            gsd_version: u32_at(b, 44),
            application: b[48..112].try_into().unwrap(),
            schema: b[112..176].try_into().unwrap(),
        };
        (u64_at(b, 0), header)
    }
}

/// One index entry: where a chunk of a frame lives and what it holds.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry {
    frame: u64,
    n: u64,
    location: u64,
    m: u32,
    id: u16,
    type_id: u8,
}

impl Entry {
    fn encode(&self, out: &mut Vec<u8>) {
        out.extend_from_slice(&self.frame.to_le_bytes());
        out.extend_from_slice(&self.n.to_le_bytes());
        out.extend_from_slice(&self.location.to_le_bytes());
        out.extend_from_slice(&self.m.to_le_bytes());
        out.extend_from_slice(&self.id.to_le_bytes());
        out.push(self.type_id);
        out.push(0); // flags: reserved
    }

    fn decode(b: &[u8]) -> Entry {
        Entry {
            frame: u64_at(b, 0),
            n: u64_at(b, 8),
            location: u64_at(b, 16),
            m: u32_at(b, 24),
            id: u16::from_le_bytes([b[28], b[29]]),
            type_id: b[30],
        }
    }
}

/// A chunk of one frame as stored: `n × m` elements of type `type_id` (see [`type_id`]),
/// little-endian, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    pub type_id: u8,
    pub n: u64,
    pub m: u32,
    pub bytes: Vec<u8>,
}

impl Chunk {
    fn decode<const K: usize, T>(&self, want: u8, f: impl Fn([u8; K]) -> T) -> Option<Vec<T>> {
        (self.type_id == want).then(|| {
            self.bytes
                .chunks_exact(K)
                .map(|c| f(c.try_into().unwrap()))
                .collect()
        })
    }

    /// The values if the chunk is float32, else `None`.
    pub fn to_f32(&self) -> Option<Vec<f32>> {
        self.decode(type_id::FLOAT, f32::from_le_bytes)
    }

    /// The values if the chunk is float64, else `None`.
    pub fn to_f64(&self) -> Option<Vec<f64>> {
        self.decode(type_id::DOUBLE, f64::from_le_bytes)
    }

    /// The values if the chunk is uint32, else `None`.
    pub fn to_u32(&self) -> Option<Vec<u32>> {
        self.decode(type_id::UINT32, u32::from_le_bytes)
    }

    /// The values if the chunk is uint64, else `None`.
    pub fn to_u64(&self) -> Option<Vec<u64>> {
        self.decode(type_id::UINT64, u64::from_le_bytes)
    }
}

/// Read access to a GSD file (file layer 2.x, any schema).
#[derive(Debug)]
pub struct GsdReader {
    path: PathBuf,
    file: Mutex<File>,
    file_size: u64,
    header: Header,
    names: Vec<String>,
    /// Bytes of the namelist block in use, terminators included.
    namelist_used: u64,
    ids: HashMap<String, u16>,
    entries: Vec<Entry>,
    /// Entries of frame f are `entries[frame_start[f]..frame_start[f + 1]]`.
    frame_start: Vec<usize>,
}

fn read_at(file: &mut File, path: &Path, at: u64, len: u64) -> Result<Vec<u8>, GsdError> {
    let mut buf = vec![0u8; len as usize];
    file.seek(SeekFrom::Start(at)).map_err(io_err(path))?;
    file.read_exact(&mut buf).map_err(|e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            corrupt(
                path,
                format!("{len} bytes at offset {at} run past the end of the file"),
            )
        } else {
            io_err(path)(e)
        }
    })?;
    Ok(buf)
}

/// Whether `len` bytes from `at` (`None`: the length overflowed) fit in a file of `size` bytes.
fn inside(at: u64, len: Option<u64>, size: u64) -> bool {
    len.and_then(|l| at.checked_add(l))
        .is_some_and(|end| end <= size)
}

impl GsdReader {
    /// Opens and validates `path`: header, namelist and every index entry are checked against
    /// the file, so later reads cannot run off its end.
    pub fn open(path: &Path) -> Result<GsdReader, GsdError> {
        let mut file = File::open(path).map_err(io_err(path))?;
        let file_size = file.metadata().map_err(io_err(path))?.len();
        if file_size < HEADER_SIZE {
            return Err(corrupt(
                path,
                format!("{file_size} bytes, shorter than the 256-byte header"),
            ));
        }
        let raw: [u8; HEADER_SIZE as usize] = read_at(&mut file, path, 0, HEADER_SIZE)?
            .try_into()
            .unwrap();
        let (magic, header) = Header::decode(&raw);
        if magic != MAGIC {
            return Err(GsdError::NotGsd {
                path: path.to_path_buf(),
            });
        }
        if header.gsd_version >> 16 != 2 {
            return Err(GsdError::Version {
                path: path.to_path_buf(),
                major: (header.gsd_version >> 16) as u16,
                minor: header.gsd_version as u16,
            });
        }

        let namelist_len = header.namelist_units.checked_mul(NAME_UNIT);
        if !inside(header.namelist_location, namelist_len, file_size) {
            return Err(corrupt(
                path,
                "the name list extends past the end of the file",
            ));
        }
        let namelist = read_at(
            &mut file,
            path,
            header.namelist_location,
            namelist_len.unwrap(),
        )?;
        let mut names = Vec::new();
        let mut at = 0;
        // Names are 0-terminated, back to back; the first empty name ends the list.
        // A name that is not text, a repeated name or one without its terminator would be
        // carried into every frame a resumed run appends, and the official reader refuses them.
        let mut seen = std::collections::HashSet::new();
        while at < namelist.len() && namelist[at] != 0 {
            let bad = |what: &str| {
                corrupt(
                    path,
                    format!(
                        "the name list (at offset {}) is damaged: name {} {what}",
                        header.namelist_location,
                        names.len()
                    ),
                )
            };
            let Some(len) = namelist[at..].iter().position(|&c| c == 0) else {
                return Err(bad("runs to the end of the list without its terminator"));
            };
            let name = std::str::from_utf8(&namelist[at..at + len])
                .map_err(|_| bad("is not UTF-8 text"))?;
            if name.chars().any(char::is_control) {
                return Err(bad("holds control characters"));
            }
            if !seen.insert(name) {
                return Err(bad(&format!("repeats the name {name:?}")));
            }
            if names.len() >= MAX_NAMES {
                return Err(bad("is beyond the 65535 names a GSD file can have"));
            }
            names.push(name.to_owned());
            at += len + 1;
        }
        let namelist_used = at.min(namelist.len()) as u64;
        let ids = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i.min(MAX_NAMES) as u16))
            .collect();

        let index_len = header.index_allocated.checked_mul(ENTRY_SIZE);
        if !inside(header.index_location, index_len, file_size) {
            return Err(corrupt(path, "the index extends past the end of the file"));
        }
        let index = read_at(&mut file, path, header.index_location, index_len.unwrap())?;
        let mut entries = Vec::new();
        let mut frame_start = vec![0];
        for (k, raw) in index.chunks_exact(ENTRY_SIZE as usize).enumerate() {
            let e = Entry::decode(raw);
            // A location of 0 marks the end of the used part of the index.
            if e.location == 0 {
                break;
            }
            let bad = |what: String| corrupt(path, format!("index entry {k}: {what}"));
            let Some(size) = type_id::size(e.type_id) else {
                return Err(bad(format!("unknown type id {}", e.type_id)));
            };
            let bytes =
                e.n.checked_mul(e.m as u64)
                    .and_then(|c| c.checked_mul(size));
            if !inside(e.location, bytes, file_size) {
                return Err(bad(format!(
                    "its {}×{} chunk at offset {} runs past the end of the file ({file_size} \
                     bytes)",
                    e.n, e.m, e.location
                )));
            }
            if e.id as usize >= names.len() {
                return Err(bad(format!("name id {} not in the name list", e.id)));
            }
            let current = frame_start.len() as u64 - 1;
            if e.frame < current {
                return Err(bad(format!("frame {} after frame {current}", e.frame)));
            }
            if e.frame >= header.index_allocated {
                return Err(bad(format!("frame {} out of range", e.frame)));
            }
            while (frame_start.len() as u64 - 1) < e.frame {
                frame_start.push(entries.len());
            }
            entries.push(e);
        }
        if !entries.is_empty() {
            frame_start.push(entries.len());
        }
        Ok(GsdReader {
            path: path.to_path_buf(),
            file: Mutex::new(file),
            file_size,
            header,
            names,
            namelist_used,
            ids,
            entries,
            frame_start,
        })
    }

    pub fn frames(&self) -> usize {
        self.frame_start.len() - 1
    }

    pub fn application(&self) -> String {
        c_str(&self.header.application)
    }

    pub fn schema(&self) -> String {
        c_str(&self.header.schema)
    }

    /// (major, minor).
    pub fn schema_version(&self) -> (u16, u16) {
        (
            (self.header.schema_version >> 16) as u16,
            self.header.schema_version as u16,
        )
    }

    fn frame_entries(&self, frame: usize) -> &[Entry] {
        if frame >= self.frames() {
            return &[];
        }
        &self.entries[self.frame_start[frame]..self.frame_start[frame + 1]]
    }

    /// Names of the chunks stored in `frame` (not those it inherits from frame 0).
    pub fn chunk_names(&self, frame: usize) -> Vec<&str> {
        self.frame_entries(frame)
            .iter()
            .map(|e| self.names[e.id as usize].as_str())
            .collect()
    }

    /// The chunk `name` as stored in `frame`, or `None` if it is absent (or unreadable: see
    /// [`GsdReader::try_chunk`] for the error).
    pub fn chunk(&self, frame: usize, name: &str) -> Option<Chunk> {
        self.try_chunk(frame, name).ok().flatten()
    }

    /// As [`GsdReader::chunk`], telling an absent chunk from a failed read.
    pub fn try_chunk(&self, frame: usize, name: &str) -> Result<Option<Chunk>, GsdError> {
        let Some(&id) = self.ids.get(name) else {
            return Ok(None);
        };
        let Some(e) = self.frame_entries(frame).iter().find(|e| e.id == id) else {
            return Ok(None);
        };
        Ok(Some(self.read_entry(e)?))
    }

    fn read_entry(&self, e: &Entry) -> Result<Chunk, GsdError> {
        let len = e.n * e.m as u64 * type_id::size(e.type_id).unwrap();
        let mut file = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let bytes = read_at(&mut file, &self.path, e.location, len)?;
        Ok(Chunk {
            type_id: e.type_id,
            n: e.n,
            m: e.m,
            bytes,
        })
    }

    /// `configuration/step` of `frame` under the schema's rule: this frame's chunk, else frame
    /// 0's, else 0.
    pub fn step(&self, frame: usize) -> Result<u64, GsdError> {
        for f in [frame, 0] {
            if let Some(c) = self.try_chunk(f, "configuration/step")? {
                return c
                    .to_u64()
                    .and_then(|v| v.first().copied())
                    .ok_or_else(|| corrupt(&self.path, "configuration/step is not a uint64"));
            }
        }
        Ok(0)
    }

    /// A scalar uint32 chunk of frame 0 (`particles/N`, `bonds/N`), 0 if absent.
    fn count0(&self, name: &str) -> Result<u32, GsdError> {
        match self.try_chunk(0, name)? {
            None => Ok(0),
            Some(c) => c
                .to_u32()
                .and_then(|v| v.first().copied())
                .ok_or_else(|| corrupt(&self.path, format!("{name} is not a uint32"))),
        }
    }
}

/// Writes one chunk's bytes.
type ChunkWriter<'a> = Box<dyn FnOnce(&mut dyn Write) -> std::io::Result<()> + 'a>;

/// One frame's chunks: their index data, and writers that stream their bytes to the file in
/// [`GsdWriter::commit`] (a frame is never held in memory whole).
#[derive(Default)]
struct FrameBuf<'a> {
    /// (name, type id, n, m, offset in the frame's data, the bytes' writer).
    chunks: Vec<(String, u8, u64, u32, u64, ChunkWriter<'a>)>,
    /// Bytes of the frame's data.
    len: u64,
}

impl<'a> FrameBuf<'a> {
    fn add(
        &mut self,
        name: &str,
        type_id: u8,
        n: u64,
        m: u32,
        write: impl FnOnce(&mut dyn Write) -> std::io::Result<()> + 'a,
    ) {
        let offset = self.len;
        self.len += n * m as u64 * type_id::size(type_id).unwrap();
        self.chunks
            .push((name.to_owned(), type_id, n, m, offset, Box::new(write)));
    }

    fn add_u32s(&mut self, name: &str, n: usize, m: u32, it: impl Iterator<Item = u32> + 'a) {
        self.add(name, type_id::UINT32, n as u64, m, move |w| {
            it.into_iter()
                .try_for_each(|v| w.write_all(&v.to_le_bytes()))
        });
    }

    fn add_f64s(&mut self, name: &str, values: &'a [f64]) {
        self.add(name, type_id::DOUBLE, values.len() as u64, 1, move |w| {
            values
                .iter()
                .try_for_each(|v| w.write_all(&v.to_le_bytes()))
        });
    }

    /// A list of type names as the schema wants it: NT rows of M bytes, 0-padded.
    fn add_types(&mut self, name: &str, types: &[&str]) {
        let m = types.iter().map(|t| t.len()).max().unwrap_or(0) + 1;
        let mut d = Vec::new();
        for t in types {
            d.extend_from_slice(t.as_bytes());
            d.resize(d.len() + m - t.len(), 0);
        }
        self.add(
            name,
            type_id::INT8,
            types.len() as u64,
            m as u32,
            move |w| w.write_all(&d),
        );
    }
}

/// A writer that counts what passes through it (to check each chunk's size).
struct Counted<'a, W: Write> {
    inner: &'a mut W,
    bytes: u64,
}

impl<W: Write> Write for Counted<'_, W> {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let k = self.inner.write(b)?;
        self.bytes += k as u64;
        Ok(k)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Appends frames to a hoomd-schema GSD file; see the module documentation for the layout.
#[derive(Debug)]
pub struct GsdWriter {
    path: PathBuf,
    file: File,
    header: Header,
    names: Vec<String>,
    ids: HashMap<String, u16>,
    namelist_used: u64,
    index_used: u64,
    frames: u64,
    end: u64,
    /// Bead and bond counts of frame 0, once written.
    first: Option<(u32, u32)>,
}

impl GsdWriter {
    /// Creates (or overwrites) `path` as an empty hoomd-schema GSD file.
    pub fn create(path: &Path) -> Result<GsdWriter, GsdError> {
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(path)
            .map_err(io_err(path))?;
        let index_location = HEADER_SIZE;
        let namelist_location = index_location + INITIAL_INDEX_ENTRIES * ENTRY_SIZE;
        let end = namelist_location + INITIAL_NAMELIST_UNITS * NAME_UNIT;
        let header = Header {
            index_location,
            index_allocated: INITIAL_INDEX_ENTRIES,
            namelist_location,
            namelist_units: INITIAL_NAMELIST_UNITS,
            schema_version: SCHEMA_VERSION,
            gsd_version: FILE_VERSION,
            application: fixed_str(concat!("crumple ", env!("CARGO_PKG_VERSION"))),
            schema: fixed_str("hoomd"),
        };
        // Zeroed index and name list: a location of 0 and an empty name mark their ends.
        let mut bytes = header.encode().to_vec();
        bytes.resize(end as usize, 0);
        file.write_all(&bytes).map_err(io_err(path))?;
        file.sync_data().map_err(io_err(path))?;
        Ok(GsdWriter {
            path: path.to_path_buf(),
            file,
            header,
            names: Vec::new(),
            ids: HashMap::new(),
            namelist_used: 0,
            index_used: 0,
            frames: 0,
            end,
            first: None,
        })
    }

    /// Continues a run: keeps the leading frames of `path` whose `configuration/step` is at most
    /// `last_step`, and appends after them. Dropping frames rewrites the file through a
    /// temporary file and a rename, so a crash leaves the old file or the new one; dropping
    /// frame 0 (or a missing file) is [`GsdWriter::create`].
    pub fn resume(path: &Path, last_step: u64) -> Result<GsdWriter, GsdError> {
        if !path.exists() {
            return Self::create(path);
        }
        let reader = GsdReader::open(path)?;
        let mut keep = 0;
        while keep < reader.frames() && reader.step(keep)? <= last_step {
            keep += 1;
        }
        if keep == 0 {
            drop(reader);
            return Self::create(path);
        }
        if keep == reader.frames() {
            return Self::append(reader);
        }

        let dir = path.parent().unwrap_or(Path::new("."));
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or("traj.gsd");
        let tmp = dir.join(format!(".{name}.tmp"));
        let copied = (|| {
            let mut w = Self::create(&tmp)?;
            // Copying chunk by chunk keeps memory at one frame, whatever the file size.
            for f in 0..keep {
                let mut buf = FrameBuf::default();
                for e in reader.frame_entries(f) {
                    let c = reader.read_entry(e)?;
                    let name = &reader.names[e.id as usize];
                    buf.add(name, c.type_id, c.n, c.m, move |w| w.write_all(&c.bytes));
                }
                w.commit(buf)?;
            }
            Ok(())
        })();
        drop(reader);
        if let Err(e) = copied {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        std::fs::rename(&tmp, path).map_err(io_err(path))?;
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Self::append(GsdReader::open(path)?)
    }

    /// Opens the file `reader` has validated for appending after its last frame.
    fn append(reader: GsdReader) -> Result<GsdWriter, GsdError> {
        let path = reader.path.clone();
        if reader.schema() != "hoomd" {
            return Err(invalid(
                &path,
                format!(
                    "cannot append: schema is '{}', not 'hoomd'",
                    reader.schema()
                ),
            ));
        }
        if reader.names.len() >= MAX_NAMES {
            return Err(invalid(&path, "cannot append: the name list is full"));
        }
        let first = if reader.frames() > 0 {
            Some((reader.count0("particles/N")?, reader.count0("bonds/N")?))
        } else {
            None
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(io_err(&path))?;
        let frames = reader.frames() as u64;
        Ok(GsdWriter {
            file,
            header: reader.header,
            ids: reader.ids,
            namelist_used: reader.namelist_used,
            index_used: reader.entries.len() as u64,
            frames,
            // Bytes past the last indexed chunk (a frame cut short by a crash) are dead; new
            // data goes after them, as the C library does.
            end: reader.file_size,
            first,
            names: reader.names,
            path,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames in the file so far.
    pub fn frames(&self) -> usize {
        self.frames as usize
    }

    /// Appends `frame` and ends it; on return the file is complete and on disk.
    pub fn write_frame(&mut self, frame: &Frame) -> Result<(), GsdError> {
        let n = frame.positions.len();
        for f in frame.bead_fields {
            if f.values.len() != n {
                return Err(GsdError::FieldLength {
                    path: self.path.clone(),
                    name: f.name.clone(),
                    expected: n,
                    got: f.values.len(),
                });
            }
        }
        let (Ok(n32), Ok(b32)) = (u32::try_from(n), u32::try_from(frame.bonds.len())) else {
            return Err(invalid(&self.path, "more than 2³² − 1 beads or bonds"));
        };
        let topology = self.first.is_none_or(|c| c != (n32, b32));

        let mut buf = FrameBuf::default();
        let step = frame.step;
        buf.add("configuration/step", type_id::UINT64, 1, 1, move |w| {
            w.write_all(&step.to_le_bytes())
        });
        if self.first.is_none() {
            buf.add("configuration/dimensions", type_id::UINT8, 1, 1, |w| {
                w.write_all(&[3])
            });
        }
        let l = (2.0 * frame.r_wall * 1.05 + 2.0) as f32;
        buf.add("configuration/box", type_id::FLOAT, 6, 1, move |w| {
            [l, l, l, 0.0, 0.0, 0.0]
                .iter()
                .try_for_each(|v| w.write_all(&v.to_le_bytes()))
        });
        buf.add_u32s("particles/N", 1, 1, [n32].into_iter());
        if topology {
            buf.add_types("particles/types", &["A"]);
            buf.add_u32s("particles/typeid", n, 1, std::iter::repeat_n(0, n));
            if let Some(d) = frame.bead_diameter {
                let d = d as f32;
                buf.add(
                    "particles/diameter",
                    type_id::FLOAT,
                    n as u64,
                    1,
                    move |w| (0..n).try_for_each(|_| w.write_all(&d.to_le_bytes())),
                );
            }
        }
        let positions = frame.positions;
        buf.add(
            "particles/position",
            type_id::FLOAT,
            n as u64,
            3,
            move |w| {
                positions.iter().try_for_each(|p| {
                    [p.x as f32, p.y as f32, p.z as f32]
                        .iter()
                        .try_for_each(|v| w.write_all(&v.to_le_bytes()))
                })
            },
        );
        if topology {
            let nb = frame.bonds.len();
            buf.add_u32s("bonds/N", 1, 1, [b32].into_iter());
            buf.add_types("bonds/types", &["sheet"]);
            buf.add_u32s("bonds/typeid", nb, 1, std::iter::repeat_n(0, nb));
            buf.add_u32s("bonds/group", nb, 2, frame.bonds.iter().flatten().copied());
        }
        for f in frame.bead_fields {
            buf.add_f64s(&format!("log/particles/{}", f.name), &f.values);
        }
        let (time, r_wall) = ([frame.time], [frame.r_wall]);
        buf.add_f64s("log/crumple/time", &time);
        buf.add_f64s("log/crumple/r_wall", &r_wall);

        self.commit(buf)?;
        if topology && self.first.is_none() {
            self.first = Some((n32, b32));
        }
        Ok(())
    }

    /// Writes one frame's chunks, then the new names, then the index entries, then the header
    /// if a block moved, and syncs. The in-memory state changes only once all of it succeeded,
    /// so a failed call leaves the writer consistent with the file's last complete frame.
    fn commit(&mut self, buf: FrameBuf) -> Result<(), GsdError> {
        let path = self.path.clone();
        let io = |e: std::io::Error| io_err(&path)(e);

        let mut new_names: Vec<&str> = Vec::new();
        let (chunks, writers): (Vec<_>, Vec<_>) = buf
            .chunks
            .into_iter()
            .map(|(name, t, n, m, offset, w)| ((name, t, n, m, offset), w))
            .unzip();
        let mut entries = Vec::with_capacity(chunks.len());
        for (name, type_id, n, m, offset) in &chunks {
            if name.is_empty() || name.contains('\0') {
                return Err(invalid(&path, format!("bad chunk name {name:?}")));
            }
            let id = match self.ids.get(name.as_str()) {
                Some(&id) => id,
                None => match new_names.iter().position(|s| s == name) {
                    Some(k) => (self.names.len() + k) as u16,
                    None => {
                        if self.names.len() + new_names.len() >= MAX_NAMES {
                            return Err(invalid(&path, "more than 65535 chunk names"));
                        }
                        new_names.push(name);
                        (self.names.len() + new_names.len() - 1) as u16
                    }
                },
            };
            entries.push(Entry {
                frame: self.frames,
                n: *n,
                location: self.end + offset,
                m: *m,
                id,
                type_id: *type_id,
            });
        }
        // The spec keeps the whole index sorted by frame, then name id; readers binary-search it.
        entries.sort_by_key(|e| e.id);
        if let Some(w) = entries.windows(2).find(|w| w[0].id == w[1].id) {
            let id = w[0].id as usize;
            let name = match id.checked_sub(self.names.len()) {
                Some(k) => new_names[k],
                None => self.names[id].as_str(),
            };
            return Err(invalid(
                &path,
                format!("chunk {name} written twice in one frame"),
            ));
        }

        let mut header = self.header;
        let mut end = self.end;
        self.file.seek(SeekFrom::Start(end)).map_err(io)?;
        {
            let mut w = std::io::BufWriter::with_capacity(1 << 16, &mut self.file);
            for ((name, type_id, n, m, _), write) in chunks.iter().zip(writers) {
                let mut counted = Counted {
                    inner: &mut w,
                    bytes: 0,
                };
                write(&mut counted).map_err(io)?;
                debug_assert_eq!(
                    counted.bytes,
                    n * *m as u64 * type_id::size(*type_id).unwrap(),
                    "{name}"
                );
            }
            w.flush().map_err(io)?;
        }
        end += buf.len;

        let mut namelist_used = self.namelist_used;
        if !new_names.is_empty() {
            let mut added = Vec::new();
            for s in &new_names {
                added.extend_from_slice(s.as_bytes());
                added.push(0);
            }
            namelist_used += added.len() as u64;
            // One spare 0 byte must remain: an empty name ends the list.
            let capacity = header.namelist_units * NAME_UNIT;
            if namelist_used < capacity {
                let at = header.namelist_location + self.namelist_used;
                self.file.seek(SeekFrom::Start(at)).map_err(io)?;
                self.file.write_all(&added).map_err(io)?;
            } else {
                // The block is full: a larger one goes at the end of the file, doubling so the
                // total copying stays linear in the file size.
                let units =
                    (2 * header.namelist_units).max((namelist_used + 1).div_ceil(NAME_UNIT));
                let mut block = Vec::with_capacity((units * NAME_UNIT) as usize);
                for s in self
                    .names
                    .iter()
                    .map(String::as_str)
                    .chain(new_names.iter().copied())
                {
                    block.extend_from_slice(s.as_bytes());
                    block.push(0);
                }
                block.resize((units * NAME_UNIT) as usize, 0);
                self.file.seek(SeekFrom::Start(end)).map_err(io)?;
                self.file.write_all(&block).map_err(io)?;
                header.namelist_location = end;
                header.namelist_units = units;
                end += block.len() as u64;
            }
        }

        let mut raw = Vec::with_capacity(entries.len() * ENTRY_SIZE as usize);
        entries.iter().for_each(|e| e.encode(&mut raw));
        let index_used = self.index_used + entries.len() as u64;
        if index_used <= header.index_allocated {
            let at = header.index_location + self.index_used * ENTRY_SIZE;
            self.file.seek(SeekFrom::Start(at)).map_err(io)?;
            self.file.write_all(&raw).map_err(io)?;
        } else {
            // As for the names: a new, doubled index at the end, all entries copied over.
            let allocated = (2 * header.index_allocated).max(index_used);
            let mut block = read_at(
                &mut self.file,
                &path,
                header.index_location,
                self.index_used * ENTRY_SIZE,
            )?;
            block.extend_from_slice(&raw);
            block.resize((allocated * ENTRY_SIZE) as usize, 0);
            self.file.seek(SeekFrom::Start(end)).map_err(io)?;
            self.file.write_all(&block).map_err(io)?;
            header.index_location = end;
            header.index_allocated = allocated;
            end += block.len() as u64;
        }

        if header.index_location != self.header.index_location
            || header.namelist_location != self.header.namelist_location
        {
            self.file.seek(SeekFrom::Start(0)).map_err(io)?;
            self.file.write_all(&header.encode()).map_err(io)?;
        }
        self.file.sync_data().map_err(io)?;

        for s in new_names {
            self.ids.insert(s.to_owned(), self.names.len() as u16);
            self.names.push(s.to_owned());
        }
        self.header = header;
        self.namelist_used = namelist_used;
        self.index_used = index_used;
        self.end = end;
        self.frames += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::frame::Field;
    use crate::Vec3;

    struct Data {
        x: Vec<Vec<Vec3>>,
        bonds: Vec<[u32; 2]>,
        tris: Vec<[u32; 3]>,
        fields: Vec<Vec<Field>>,
    }

    fn data(frames: usize) -> Data {
        let n = 5;
        let x = (0..frames)
            .map(|f| {
                (0..n)
                    .map(|i| {
                        Vec3::new(
                            i as f64 + 0.1 * f as f64,
                            -(i as f64) / 3.0,
                            1e-3 * f as f64,
                        )
                    })
                    .collect()
            })
            .collect();
        let fields = (0..frames)
            .map(|f| {
                vec![
                    Field::new(
                        "energy",
                        (0..n).map(|i| (i * 10 + f) as f64 / 7.0).collect(),
                    ),
                    Field::new("strain", (0..n).map(|i| -((i + f) as f64)).collect()),
                ]
            })
            .collect();
        Data {
            x,
            bonds: vec![[0, 1], [1, 2], [2, 3], [3, 4], [0, 2]],
            tris: vec![[0, 1, 2]],
            fields,
        }
    }

    fn frame(d: &Data, f: usize, step: u64) -> Frame<'_> {
        Frame {
            step,
            time: step as f64 * 0.005,
            r_wall: 30.0 - f as f64,
            positions: &d.x[f],
            bonds: &d.bonds,
            triangles: &d.tris,
            bead_fields: &d.fields[f],
            triangle_fields: &[],
            bead_diameter: None,
        }
    }

    fn check_frame(r: &GsdReader, f: usize, d: &Data, src: usize, step: u64) {
        let c = |name: &str| {
            r.chunk(f, name)
                .unwrap_or_else(|| panic!("frame {f}: no {name}"))
        };
        assert_eq!(c("configuration/step").to_u64().unwrap(), [step]);
        let l = (2.0 * (30.0 - src as f64) * 1.05 + 2.0) as f32;
        assert_eq!(
            c("configuration/box").to_f32().unwrap(),
            [l, l, l, 0.0, 0.0, 0.0]
        );
        let n = d.x[src].len();
        assert_eq!(c("particles/N").to_u32().unwrap(), [n as u32]);
        let pos = c("particles/position");
        assert_eq!((pos.n, pos.m), (n as u64, 3));
        let want: Vec<f32> = d.x[src]
            .iter()
            .flat_map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        assert_eq!(pos.to_f32().unwrap(), want);
        for fl in &d.fields[src] {
            let ch = c(&format!("log/particles/{}", fl.name));
            assert_eq!((ch.n, ch.m), (n as u64, 1));
            assert_eq!(ch.to_f64().unwrap(), fl.values);
        }
        assert_eq!(
            c("log/crumple/time").to_f64().unwrap(),
            [step as f64 * 0.005]
        );
        assert_eq!(
            c("log/crumple/r_wall").to_f64().unwrap(),
            [30.0 - src as f64]
        );
        let first_only = [
            "configuration/dimensions",
            "particles/types",
            "particles/typeid",
            "bonds/N",
            "bonds/types",
            "bonds/typeid",
            "bonds/group",
        ];
        for name in first_only {
            assert_eq!(r.chunk(f, name).is_some(), f == 0, "frame {f}: {name}");
        }
        assert!(!r.chunk_names(f).iter().any(|s| s.starts_with("triangles")));
        assert_eq!(r.chunk_names(f).len(), if f == 0 { 15 } else { 8 });
    }

    fn check_topology(r: &GsdReader, d: &Data) {
        let c = |name: &str| r.chunk(0, name).unwrap();
        let dims = c("configuration/dimensions");
        assert_eq!(
            (dims.type_id, dims.bytes.as_slice()),
            (type_id::UINT8, &[3u8][..])
        );
        let types = c("particles/types");
        assert_eq!((types.type_id, types.n, types.m), (type_id::INT8, 1, 2));
        assert_eq!(types.bytes, b"A\0");
        assert_eq!(c("particles/typeid").to_u32().unwrap(), [0; 5]);
        assert_eq!(c("bonds/N").to_u32().unwrap(), [5]);
        assert_eq!(c("bonds/types").bytes, b"sheet\0");
        assert_eq!(c("bonds/typeid").to_u32().unwrap(), [0; 5]);
        let g = c("bonds/group");
        assert_eq!((g.n, g.m), (5, 2));
        let want: Vec<u32> = d.bonds.iter().flatten().copied().collect();
        assert_eq!(g.to_u32().unwrap(), want);
        assert_eq!(r.schema(), "hoomd");
        assert_eq!(r.schema_version(), (1, 4));
        assert_eq!(
            r.application(),
            format!("crumple {}", env!("CARGO_PKG_VERSION"))
        );
    }

    fn write(path: &Path, d: &Data, steps: &[u64]) {
        let mut w = GsdWriter::create(path).unwrap();
        for (f, &s) in steps.iter().enumerate() {
            w.write_frame(&frame(d, f, s)).unwrap();
        }
    }

    #[test]
    fn three_frames_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.gsd");
        let d = data(3);
        write(&path, &d, &[0, 100, 200]);
        let r = GsdReader::open(&path).unwrap();
        assert_eq!(r.frames(), 3);
        check_topology(&r, &d);
        for (f, s) in [0, 100, 200].into_iter().enumerate() {
            check_frame(&r, f, &d, f, s);
        }
        assert!(r.chunk(3, "configuration/step").is_none());
        assert!(r.chunk(0, "no/such/chunk").is_none());
        assert!(r.chunk(0, "particles/position").unwrap().to_f64().is_none());
    }

    #[test]
    fn resume_drops_later_frames() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.gsd");
        let d = data(3);
        write(&path, &d, &[0, 100, 200]);

        // Everything is kept: plain append.
        let w = GsdWriter::resume(&path, 200).unwrap();
        assert_eq!(w.frames(), 3);
        drop(w);

        // The run restarts from step 100: frame 2 goes, and frame 2 is rewritten from new data.
        let mut w = GsdWriter::resume(&path, 150).unwrap();
        assert_eq!(w.frames(), 2);
        assert!(!dir.path().join(".t.gsd.tmp").exists());
        let d2 = data(4);
        w.write_frame(&frame(&d2, 3, 300)).unwrap();
        drop(w);
        let r = GsdReader::open(&path).unwrap();
        assert_eq!(r.frames(), 3);
        check_topology(&r, &d);
        check_frame(&r, 0, &d, 0, 0);
        check_frame(&r, 1, &d, 1, 100);
        check_frame(&r, 2, &d2, 3, 300);
        drop(r);

        let w = GsdWriter::resume(&path, 0).unwrap();
        assert_eq!(w.frames(), 1);
        drop(w);
        assert_eq!(GsdReader::open(&path).unwrap().frames(), 1);

        // Restarting before the first frame: a fresh file.
        write(&path, &d, &[10, 20, 30]);
        let mut w = GsdWriter::resume(&path, 5).unwrap();
        assert_eq!(w.frames(), 0);
        assert_eq!(GsdReader::open(&path).unwrap().frames(), 0);
        w.write_frame(&frame(&d, 0, 6)).unwrap();
        drop(w);
        let r = GsdReader::open(&path).unwrap();
        check_topology(&r, &d);
        check_frame(&r, 0, &d, 0, 6);

        let missing = dir.path().join("missing.gsd");
        assert_eq!(GsdWriter::resume(&missing, 10).unwrap().frames(), 0);
        assert_eq!(GsdReader::open(&missing).unwrap().frames(), 0);
    }

    #[test]
    fn index_and_name_list_grow() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("grow.gsd");
        let mut d = data(1);
        // About 2.5 kB of names: the name list moves at frame 0. 300 frames of ~35 chunks: the
        // index moves several times.
        d.fields[0] = (0..30)
            .map(|k| {
                Field::new(
                    format!("a_rather_long_field_name_{k:03}_{}", "x".repeat(40)),
                    vec![k as f64; 5],
                )
            })
            .collect();
        let mut w = GsdWriter::create(&path).unwrap();
        for s in 0..300 {
            w.write_frame(&frame(&d, 0, s)).unwrap();
        }
        drop(w);
        let mut w = GsdWriter::resume(&path, 149).unwrap();
        assert_eq!(w.frames(), 150);
        w.write_frame(&frame(&d, 0, 150)).unwrap();
        drop(w);
        let r = GsdReader::open(&path).unwrap();
        assert_eq!(r.frames(), 151);
        assert!(r.header.namelist_units > INITIAL_NAMELIST_UNITS);
        assert!(r.header.index_allocated > INITIAL_INDEX_ENTRIES);
        for f in [0, 1, 77, 149, 150] {
            assert_eq!(
                r.chunk(f, "configuration/step").unwrap().to_u64().unwrap(),
                [f as u64]
            );
            for fl in &d.fields[0] {
                let c = r.chunk(f, &format!("log/particles/{}", fl.name)).unwrap();
                assert_eq!(c.to_f64().unwrap(), fl.values);
            }
        }
    }

    #[test]
    fn bad_frames_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.gsd");
        let mut d = data(1);
        let mut w = GsdWriter::create(&path).unwrap();
        d.fields[0][1].values.pop();
        let e = w.write_frame(&frame(&d, 0, 0)).unwrap_err();
        assert!(
            matches!(
                e,
                GsdError::FieldLength {
                    expected: 5,
                    got: 4,
                    ..
                }
            ),
            "{e}"
        );
        assert!(
            e.to_string().contains("t.gsd") && e.to_string().contains("strain"),
            "{e}"
        );
        d.fields[0][1] = d.fields[0][0].clone();
        let e = w.write_frame(&frame(&d, 0, 0)).unwrap_err();
        assert!(e.to_string().contains("written twice"), "{e}");
        // The failed frames left nothing behind.
        let d = data(1);
        w.write_frame(&frame(&d, 0, 7)).unwrap();
        let r = GsdReader::open(&path).unwrap();
        assert_eq!(r.frames(), 1);
        check_frame(&r, 0, &d, 0, 7);
    }

    #[test]
    fn damaged_files_are_errors_not_panics() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.gsd");
        let d = data(3);
        write(&path, &d, &[0, 100, 200]);
        let full = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.gsd");
        // The header, index and name list sit at the front and the last chunk ends the file, so
        // any cut loses something the index needs. Every cut in the header and the last 64
        // bytes, a stride elsewhere.
        let n = full.len();
        let cuts = (0..300).chain((300..n).step_by(97)).chain(n - 64..n);
        for len in cuts {
            std::fs::write(&cut, &full[..len]).unwrap();
            match GsdReader::open(&cut) {
                Err(GsdError::Corrupt { path, .. }) => assert_eq!(path, cut),
                other => panic!("cut at {len}: {other:?}"),
            }
        }
        let e = GsdReader::open(&cut).unwrap_err().to_string();
        assert!(e.contains("cut.gsd") && e.contains("truncated"), "{e}");

        let mut bad = full.clone();
        bad[0] ^= 1;
        std::fs::write(&cut, &bad).unwrap();
        assert!(matches!(
            GsdReader::open(&cut),
            Err(GsdError::NotGsd { .. })
        ));

        let mut bad = full.clone();
        bad[44..48].copy_from_slice(&(1u32 << 16).to_le_bytes());
        std::fs::write(&cut, &bad).unwrap();
        let e = GsdReader::open(&cut).unwrap_err();
        assert!(
            matches!(
                e,
                GsdError::Version {
                    major: 1,
                    minor: 0,
                    ..
                }
            ),
            "{e}"
        );

        let mut bad = full.clone();
        bad[256 + 30] = 99; // type id of the first index entry
        std::fs::write(&cut, &bad).unwrap();
        assert!(matches!(
            GsdReader::open(&cut),
            Err(GsdError::Corrupt { .. })
        ));

        // Resuming a damaged file reports it rather than overwriting it.
        std::fs::write(&cut, &full[..full.len() - 1]).unwrap();
        assert!(GsdWriter::resume(&cut, 1000).is_err());
        assert_eq!(std::fs::read(&cut).unwrap().len(), full.len() - 1);

        let e = GsdReader::open(&dir.path().join("absent.gsd")).unwrap_err();
        assert!(matches!(e, GsdError::Io { .. }) && e.to_string().contains("absent.gsd"));
    }
}
