//! File formats: the binary state file (checkpoints and snapshots), the thermo table, the
//! viewer formats, LAMMPS files, one loader of a state from any of them, and atomic writes.

pub mod frame;
pub mod gsd;
pub mod lammps;
pub mod lammps_read;
pub mod load;
pub mod state;
pub mod thermo;
pub mod vtk;

use std::io::{Read, Write};
use std::path::Path;

/// The largest file each reader reads whole into memory (reads stop there: a device such as
/// `/dev/zero`, or a file growing while it is read, cannot exhaust memory). A file larger than
/// its kind's limit is refused before it is read, naming the limit.
pub mod limits {
    /// A config (TOML written by hand or by crumple): 1 MiB.
    pub const CONFIG: u64 = 1 << 20;
    /// A crumple state file: 1 GiB, above the 0.79 GB of the largest sheet a config allows
    /// (`sheet.r0` = 1500, 8.2 × 10⁶ beads, plastic).
    pub const STATE: u64 = 1 << 30;
    /// A CSV table of a run (`thermo.csv`, `holds.csv`, `levels.csv`): 1 GiB (a row is about
    /// 300 bytes; a run writing a row every step for 3 × 10⁶ steps stays below it).
    pub const TABLE: u64 = 1 << 30;
    /// A LAMMPS data file: 4 GiB (the largest sheet's atoms, bonds and dihedrals take about
    /// 2.5 GB as text).
    pub const LAMMPS_DATA: u64 = 4 << 30;
    /// One line of a LAMMPS dump (read a line at a time): 1 MiB.
    pub const DUMP_LINE: u64 = 1 << 20;
    /// A ParaView collection (`sheet.pvd`): 256 MiB.
    pub const PVD: u64 = 256 << 20;
}

/// Reads the regular file at `path` whole, refusing anything else (a directory, a device such
/// as `/dev/zero`, a FIFO) and any file larger than `limit` bytes (one of [`limits`]); `kind`
/// names the file's kind in the message ("a config"). The error's message does not repeat the
/// path (callers put it in front).
pub fn read_capped(path: &Path, limit: u64, kind: &str) -> std::io::Result<Vec<u8>> {
    let f = std::fs::File::open(path)?;
    check_regular(&f, limit, kind)?;
    let mut b = Vec::new();
    f.take(limit + 1).read_to_end(&mut b)?;
    if b.len() as u64 > limit {
        return Err(too_large(kind, limit));
    }
    Ok(b)
}

/// [`read_capped`] as UTF-8 text.
pub fn read_capped_text(path: &Path, limit: u64, kind: &str) -> std::io::Result<String> {
    String::from_utf8(read_capped(path, limit, kind)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (byte {} is not; {kind} is a text file)",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// An error unless `f` is a regular file of at most `limit` bytes.
pub fn check_regular(f: &std::fs::File, limit: u64, kind: &str) -> std::io::Result<()> {
    let m = f.metadata()?;
    if !m.is_file() {
        let what = if m.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}; {kind} is read only from a regular file"),
        ));
    }
    if m.len() > limit {
        return Err(too_large(kind, limit));
    }
    Ok(())
}

fn too_large(kind: &str, limit: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!(
            "larger than {} MiB, the most crumple reads as {kind} (is it the right file?)",
            limit >> 20
        ),
    )
}

/// Debug hooks of the crash tests (`tests/crash.rs`, docs/reliability.md), read once from the
/// environment; they act on the atomic writes ([`write_atomic`]) of files whose name ends with
/// a given suffix, counted from 1 in each process:
/// * `CRUMPLE_DEBUG_ABORT_WRITE=SUFFIX:N` aborts the process in the N-th such write, with half
///   of the file in its temporary file (as a SIGKILL then would leave it: nothing flushed,
///   nothing cleaned up);
/// * `CRUMPLE_DEBUG_FAIL_WRITE=SUFFIX:N` makes the N-th such write and every later one fail
///   with "No space left on device" after half of the file is written, as a full disk would.
///
/// Unset (as in any ordinary run), they cost one check of a cached `None` per atomic write.
pub mod debug_hook {
    use std::sync::atomic::{AtomicU64, Ordering};
    use std::sync::OnceLock;

    /// What an atomic write does.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub enum Act {
        None,
        Abort,
        Fail,
    }

    struct Hook {
        suffix: String,
        n: u64,
        count: AtomicU64,
    }

    fn parse(var: &str) -> Option<Hook> {
        let v = std::env::var(var).ok()?;
        let (suffix, n) = v.rsplit_once(':')?;
        Some(Hook {
            suffix: suffix.to_string(),
            n: n.parse().ok()?,
            count: AtomicU64::new(0),
        })
    }

    /// The act for an atomic write of the file `name`.
    pub fn at(name: &str) -> Act {
        static HOOKS: OnceLock<[Option<Hook>; 2]> = OnceLock::new();
        let hooks = HOOKS.get_or_init(|| {
            [
                parse("CRUMPLE_DEBUG_ABORT_WRITE"),
                parse("CRUMPLE_DEBUG_FAIL_WRITE"),
            ]
        });
        for (k, h) in hooks.iter().enumerate() {
            let Some(h) = h else { continue };
            if !name.ends_with(&h.suffix) {
                continue;
            }
            let c = h.count.fetch_add(1, Ordering::Relaxed) + 1;
            match k {
                0 if c == h.n => return Act::Abort,
                1 if c >= h.n => return Act::Fail,
                _ => {}
            }
        }
        Act::None
    }
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, flushed to disk,
/// then renamed over the target. A crash leaves either the old file or the new one.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// [`write_atomic`] for content that `write` streams out (through a buffer), so that a large
/// file never needs to be held in memory whole.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let tmp = dir.join(format!(".{name}.tmp"));
    let hook = debug_hook::at(name);
    let written = (|| {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&tmp)?);
        write(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        if hook != debug_hook::Act::None {
            // Half of the file is written when the process dies or the disk fills.
            f.set_len(f.metadata()?.len() / 2)?;
            f.sync_all()?;
            if hook == debug_hook::Act::Abort {
                std::process::abort();
            }
            return Err(std::io::Error::from_raw_os_error(28));
        }
        f.sync_all()
    })();
    if let Err(e) = written {
        // A failed write (a full disk) leaves no temporary file behind.
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path)?;
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
