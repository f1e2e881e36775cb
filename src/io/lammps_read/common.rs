//! What the data and dump readers share: the error type, tokens and numbers, the box.

use crate::Vec3;

/// An error from the LAMMPS readers. Every message starts with the file name; those about a
/// particular line carry its (1-based) number as `file:line:`.
#[derive(Debug, thiserror::Error)]
pub enum LammpsError {
    /// The file could not be opened or read.
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// A line is not what the format requires at that point.
    #[error("{file}:{line}: {msg}")]
    Parse {
        file: String,
        line: usize,
        msg: String,
    },
    /// The file ends before the data its headers announce.
    #[error("{file}: truncated: {msg}")]
    Truncated { file: String, msg: String },
    /// The file as a whole is unusable (compressed, empty, missing a section, no such frame, …).
    #[error("{file}: {msg}")]
    Invalid { file: String, msg: String },
}

impl LammpsError {
    /// The line number the error is about, if it is about one line.
    pub fn line(&self) -> Option<usize> {
        match self {
            LammpsError::Parse { line, .. } => Some(*line),
            _ => None,
        }
    }
}

pub(super) fn perr(file: &str, line: usize, msg: impl Into<String>) -> LammpsError {
    LammpsError::Parse {
        file: file.to_string(),
        line,
        msg: msg.into(),
    }
}

pub(super) fn invalid(file: &str, msg: impl Into<String>) -> LammpsError {
    LammpsError::Invalid {
        file: file.to_string(),
        msg: msg.into(),
    }
}

pub(super) fn truncated(file: &str, msg: impl Into<String>) -> LammpsError {
    LammpsError::Truncated {
        file: file.to_string(),
        msg: msg.into(),
    }
}

pub(super) fn io_err(file: &str, source: std::io::Error) -> LammpsError {
    LammpsError::Io {
        file: file.to_string(),
        source,
    }
}

/// Quotes a piece of input for an error message, cut to a readable length.
pub(super) fn show(s: &str) -> String {
    const MAX: usize = 60;
    let mut out: String = s.chars().take(MAX).collect();
    if s.chars().nth(MAX).is_some() {
        out.push_str("...");
    }
    format!("'{out}'")
}

/// The name of the compression format whose magic bytes start `head`, if any.
pub(super) fn compressed_kind(head: &[u8]) -> Option<&'static str> {
    if head.starts_with(&[0x1f, 0x8b]) {
        Some("gzip")
    } else if head.starts_with(&[0x28, 0xb5, 0x2f, 0xfd]) {
        Some("zstd")
    } else if head.starts_with(&[0xfd, b'7', b'z', b'X', b'Z', 0x00]) {
        Some("xz")
    } else {
        None
    }
}

pub(super) fn refuse_compressed(file: &str, kind: &str) -> LammpsError {
    invalid(
        file,
        format!("{kind}-compressed file; only plain text is read (decompress it first)"),
    )
}

/// Splits a line at the first `#`: (content, comment).
pub(super) fn split_comment(s: &str) -> (&str, Option<&str>) {
    match s.find('#') {
        Some(k) => (&s[..k], Some(&s[k + 1..])),
        None => (s, None),
    }
}

/// Parses a column value; `what` names the column in messages (`"column 3 (atom1)"`).
pub(super) fn parse_u64(tok: &str, what: &str) -> Result<u64, String> {
    tok.parse::<u64>().map_err(|_| {
        format!(
            "{what}: expected a non-negative integer, found {}",
            show(tok)
        )
    })
}

pub(super) fn parse_i64(tok: &str, what: &str) -> Result<i64, String> {
    tok.parse::<i64>()
        .map_err(|_| format!("{what}: expected an integer, found {}", show(tok)))
}

pub(super) fn parse_f64(tok: &str, what: &str) -> Result<f64, String> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!(
            "{what}: expected a finite number, found {}",
            show(tok)
        )),
        Err(_) => Err(format!("{what}: expected a number, found {}", show(tok))),
    }
}

/// A restricted triclinic (or orthogonal, tilt 0) box: origin `lo`, edge vectors
/// A = (hi.x−lo.x, 0, 0), B = (xy, hi.y−lo.y, 0), C = (xz, yz, hi.z−lo.z).
#[derive(Debug, Clone, Copy)]
pub(super) struct BoxGeom {
    pub(super) lo: Vec3,
    pub(super) hi: Vec3,
    pub(super) tilt: Vec3,
}

impl BoxGeom {
    pub(super) fn edges(&self) -> [Vec3; 3] {
        let l = self.hi - self.lo;
        [
            Vec3::new(l.x, 0.0, 0.0),
            Vec3::new(self.tilt.x, l.y, 0.0),
            Vec3::new(self.tilt.y, self.tilt.z, l.z),
        ]
    }

    /// Cartesian position of the fractional (scaled) coordinates `s`.
    pub(super) fn fractional_to_cartesian(&self, s: Vec3) -> Vec3 {
        let [a, b, c] = self.edges();
        self.lo + s.x * a + s.y * b + s.z * c
    }

    /// The displacement of periodic image `img`.
    pub(super) fn image_shift(&self, img: [i64; 3]) -> Vec3 {
        let [a, b, c] = self.edges();
        img[0] as f64 * a + img[1] as f64 * b + img[2] as f64 * c
    }
}
