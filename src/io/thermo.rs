//! CSV tables of a run (`thermo.csv`, `holds.csv`): a header line, one row per output step,
//! floats in shortest round-trip form (bit-exact when read back by numpy or pandas).
//!
//! [`parse_table`] reads one back, checked: every row has the header's columns, every number
//! is a number and finite (NaN only in the columns of [`UNKNOWN_COLUMNS`], where it means
//! "unknown"), `step` is a non-negative integer rising from row to row. A last line without
//! its line end (a write cut short by a kill) is reported apart, not taken for a row.

use serde::Serialize;
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

/// One row of `thermo.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct ThermoRow {
    pub step: u64,
    pub time: f64,
    pub r_wall: f64,
    /// Wall pressure averaged over the steps since the previous row.
    pub pressure: f64,
    pub p_star: f64,
    pub d1: f64,
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_wca: f64,
    pub e_wall: f64,
    /// Energy of the triangle barrier (zero unless a triangle is squashed).
    pub e_barrier: f64,
    /// Kinetic energy of the on-site velocities (conserved with the potential in NVE).
    pub e_kin: f64,
    pub e_total: f64,
    /// Kinetic temperature from the half-step velocities of the last step.
    pub temperature: f64,
    /// Bead-steps slowed by the displacement limit since the previous row (0 in ordinary runs).
    pub limited: u64,
    pub phase: &'static str,
    /// Work done by the wall on the sheet since step 0, Σ ½(F_n + F_{n+1})(R_n − R_{n+1}),
    /// F = 4πR²P the beads' total normal force on the wall (positive when compressing).
    pub w_wall: f64,
    /// Energy the Langevin thermostat took out of the sheet since step 0 (friction minus noise).
    pub q_bath: f64,
    /// Kinetic energy removed by the displacement limit since step 0.
    pub q_limit: f64,
    /// Energy dissipated by plastic flow of the hinges since step 0 (0 for an elastic sheet).
    pub q_plastic: f64,
    /// The time step of the last step (it changes with `dynamics.adaptive_dt`).
    pub dt: f64,
}

/// The columns of `thermo.csv`, in order.
pub const THERMO_COLUMNS: [&str; 21] = [
    "step",
    "time",
    "r_wall",
    "pressure",
    "p_star",
    "d1",
    "e_stretch",
    "e_bend",
    "e_wca",
    "e_wall",
    "e_barrier",
    "e_kin",
    "e_total",
    "temperature",
    "limited",
    "phase",
    "w_wall",
    "q_bath",
    "q_limit",
    "q_plastic",
    "dt",
];

/// One row of `holds.csv`: the relaxed state at the end of a hold.
#[derive(Debug, Clone, Serialize)]
pub struct HoldRow {
    pub stage: usize,
    pub step: u64,
    pub r_wall: f64,
    pub d1: f64,
    pub steps_held: u64,
    pub ke_per_bead: f64,
    pub pressure: f64,
    pub p_star: f64,
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_wca: f64,
    pub e_wall: f64,
    pub e_barrier: f64,
}

/// One row of `levels.csv` (pressure mode): the relaxed state at the end of a pressure level.
#[derive(Debug, Clone, Serialize)]
pub struct LevelRow {
    pub level: usize,
    pub step: u64,
    /// The level's target P*.
    pub p_star_target: f64,
    /// Mean wall pressure over the level's averaging window, and its P*.
    pub pressure: f64,
    pub p_star: f64,
    /// Mean radius over the averaging window and D1 at that radius.
    pub r_mean: f64,
    pub d1_mean: f64,
    /// Radius and D1 at the level's last step (those of its snapshot).
    pub r_wall: f64,
    pub d1: f64,
    pub steps_held: u64,
    pub average_steps: u64,
    /// Steps of the level in which the wall's speed was capped at `wall.speed`.
    pub capped: u64,
    pub ke_per_bead: f64,
    pub e_stretch: f64,
    pub e_bend: f64,
    pub e_wca: f64,
    pub e_wall: f64,
    pub e_barrier: f64,
}

/// The columns in which crumple writes NaN for "unknown": the energy accounting of a run
/// resumed from a version-2 checkpoint, and the columns a table of an older crumple gains
/// ([`upgrade_header`]).
pub const UNKNOWN_COLUMNS: [&str; 5] = ["w_wall", "q_bath", "q_limit", "q_plastic", "dt"];
/// The text columns of crumple's tables.
pub const TEXT_COLUMNS: [&str; 1] = ["phase"];

/// An error reading a run's table back; every message names the file, and the line when it is
/// about one.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{file}: {err}")]
    Io { file: String, err: std::io::Error },
    #[error("{file}:{line}: {msg}")]
    Line {
        file: String,
        line: usize,
        msg: String,
    },
    #[error("{file}: {msg}")]
    Invalid { file: String, msg: String },
}

/// A table read back by [`parse_table`].
#[derive(Debug, Clone, PartialEq)]
pub struct RunTable {
    pub header: Vec<String>,
    /// The rows: their line number (1-based) and fields.
    pub rows: Vec<(usize, Vec<String>)>,
    /// The line number of a last line without a line end (not among `rows`): a row cut short.
    pub torn_tail: Option<usize>,
}

impl RunTable {
    /// The index of column `name`.
    pub fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The `step` of every row (0 for every row if the table has no `step` column).
    pub fn steps(&self) -> Vec<u64> {
        match self.col("step") {
            Some(c) => self
                .rows
                .iter()
                .map(|(_, r)| r[c].parse().unwrap_or(0))
                .collect(),
            None => vec![0; self.rows.len()],
        }
    }
}

/// Why one line of a table is not a row, or `None` when it is one.
fn row_problem(header: &[String], fields: &[&str], last_step: Option<u64>) -> Option<String> {
    if fields.len() != header.len() {
        return Some(format!(
            "{} fields, the header has {} (a torn or garbage line)",
            fields.len(),
            header.len()
        ));
    }
    for (name, v) in header.iter().zip(fields) {
        if TEXT_COLUMNS.contains(&name.as_str()) {
            if v.is_empty() || !v.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_') {
                return Some(format!("column {name} = {}: not a name", show(v)));
            }
        } else if name == "step" {
            let Ok(s) = v.parse::<u64>() else {
                return Some(format!(
                    "column step = {}: not a non-negative integer",
                    show(v)
                ));
            };
            if let Some(prev) = last_step.filter(|&p| s <= p) {
                return Some(format!(
                    "step {s} after step {prev}: the rows must rise (two runs' rows mixed?)"
                ));
            }
        } else {
            match v.parse::<f64>() {
                Err(_) => return Some(format!("column {name} = {}: not a number", show(v))),
                Ok(x) if x.is_nan() && UNKNOWN_COLUMNS.contains(&name.as_str()) => {}
                Ok(x) if !x.is_finite() => {
                    return Some(format!(
                        "column {name} = {}: not a finite number (crumple writes none here: \
                         the file was damaged or edited)",
                        show(v)
                    ))
                }
                Ok(_) => {}
            }
        }
    }
    None
}

/// A field quoted for a message, cut to a readable length.
fn show(s: &str) -> String {
    let mut out: String = s.chars().take(40).collect();
    if s.chars().nth(40).is_some() {
        out.push_str("...");
    }
    format!("{out:?}")
}

/// Reads a run's table from `bytes` (`file` names it in messages), checking every row (see the
/// module documentation). Any line that is not a row is an error, but for a last line without
/// a line end, which is left out and reported in [`RunTable::torn_tail`].
pub fn parse_table(bytes: &[u8], file: &str) -> Result<RunTable, TableError> {
    let line_err = |line: usize, msg: String| TableError::Line {
        file: file.to_string(),
        line,
        msg,
    };
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let line = bytes[..e.valid_up_to()]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1;
            return Err(line_err(
                line,
                "not UTF-8 text (a binary or damaged file)".into(),
            ));
        }
    };
    let complete = text.ends_with('\n');
    let mut lines: Vec<&str> = text.lines().collect();
    let Some(first) = lines.first() else {
        return Err(TableError::Invalid {
            file: file.to_string(),
            msg: "empty (no header line)".into(),
        });
    };
    let header: Vec<String> = first.split(',').map(str::to_string).collect();
    if header
        .iter()
        .any(|h| h.is_empty() || !h.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_'))
    {
        return Err(line_err(
            1,
            format!("not a header of column names: {}", show(first)),
        ));
    }
    for (k, h) in header.iter().enumerate() {
        if header[..k].contains(h) {
            return Err(line_err(1, format!("column {h} twice")));
        }
    }
    let mut torn_tail = None;
    if !complete && lines.len() > 1 {
        torn_tail = Some(lines.len());
        lines.pop();
    }
    let step_col = header.iter().position(|h| h == "step");
    let mut rows = Vec::with_capacity(lines.len().saturating_sub(1));
    let mut last_step = None;
    for (k, line) in lines.iter().enumerate().skip(1) {
        let line = line.strip_suffix('\r').unwrap_or(line);
        let fields: Vec<&str> = line.split(',').collect();
        if let Some(msg) = row_problem(&header, &fields, last_step) {
            return Err(line_err(k + 1, msg));
        }
        if let Some(c) = step_col {
            last_step = fields[c].parse().ok();
        }
        rows.push((k + 1, fields.into_iter().map(str::to_string).collect()));
    }
    Ok(RunTable {
        header,
        rows,
        torn_tail,
    })
}

/// [`parse_table`] of the file at `path`, read up to [`super::limits::TABLE`].
pub fn read_table(path: &Path) -> Result<RunTable, TableError> {
    let file = path.display().to_string();
    let b = super::read_capped(path, super::limits::TABLE, "a run's table").map_err(|err| {
        TableError::Io {
            file: file.clone(),
            err,
        }
    })?;
    parse_table(&b, &file)
}

/// What [`truncate_checked`] did to a table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Truncation {
    /// Steps of the rows kept (those at or before the checkpoint).
    pub kept: Vec<u64>,
    /// Whole rows dropped (after the checkpoint).
    pub dropped: usize,
    /// Line numbers of the lines dropped after the checkpoint's rows that were not whole rows
    /// (a row cut short by a kill, or garbage).
    pub torn: Vec<usize>,
}

/// Keeps the rows of the table at `path` whose `step` is at most `last` (a checkpoint's step)
/// and drops the rest, atomically, so that a resumed run appends exactly the rows the
/// uninterrupted run would have written. Every line before the last kept row must be a whole
/// row (an error names the first that is not); lines after it are dropped whole or not, and
/// those that were not whole rows are listed in the result. A missing file gives `Ok(None)`.
pub fn truncate_checked(path: &Path, last: u64) -> Result<Option<Truncation>, TableError> {
    let file = path.display().to_string();
    let b = match super::read_capped(path, super::limits::TABLE, "a run's table") {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(err) => return Err(TableError::Io { file, err }),
    };
    let (out, t) = truncate_bytes(&b, &file, last)?;
    super::write_atomic(path, out.as_bytes()).map_err(|err| TableError::Io { file, err })?;
    Ok(Some(t))
}

/// What [`truncate_checked`] does, on the bytes `b` of a table (`file` names it in
/// messages): the text to write back, and what was kept and dropped.
pub fn truncate_bytes(b: &[u8], file: &str, last: u64) -> Result<(String, Truncation), TableError> {
    let file = file.to_string();
    let line_err = |line: usize, msg: String| TableError::Line {
        file: file.clone(),
        line,
        msg,
    };
    let text = String::from_utf8_lossy(b);
    let mut lines = text.split_inclusive('\n');
    let Some(first) = lines.next() else {
        return Ok((String::new(), Truncation::default()));
    };
    let header: Vec<String> = first.trim_end().split(',').map(str::to_string).collect();
    let Some(col) = header.iter().position(|c| c == "step") else {
        return Err(line_err(
            1,
            format!("no step column in the header {}", show(first.trim_end())),
        ));
    };
    // (line number, the line, its step if it is a whole row).
    let mut parsed = Vec::new();
    let mut last_step = None;
    for (k, line) in lines.enumerate() {
        let whole = line.ends_with('\n');
        let body = line.trim_end_matches('\n').trim_end_matches('\r');
        let fields: Vec<&str> = body.split(',').collect();
        let problem = if whole {
            row_problem(&header, &fields, last_step)
        } else {
            Some("no line end: a row cut short".to_string())
        };
        let step = match problem {
            None => fields[col].parse::<u64>().ok(),
            Some(msg) => {
                parsed.push((k + 2, body, None, msg));
                continue;
            }
        };
        last_step = step;
        parsed.push((k + 2, body, step, String::new()));
    }
    let keep_to = parsed
        .iter()
        .rposition(|(_, _, s, _)| s.is_some_and(|s| s <= last))
        .map_or(0, |k| k + 1);
    if let Some((line, _, _, msg)) = parsed[..keep_to].iter().find(|p| p.2.is_none()) {
        return Err(line_err(
            *line,
            format!(
                "{msg}, among the rows up to the checkpoint's step {last}: the table is \
                 damaged; restore it, or delete the line to resume with a gap in it"
            ),
        ));
    }
    let mut out = String::with_capacity(b.len());
    out.push_str(first.trim_end_matches(['\n', '\r']));
    out.push('\n');
    let mut t = Truncation::default();
    for (_, body, step, _) in &parsed[..keep_to] {
        out.push_str(body);
        out.push('\n');
        t.kept.push(step.unwrap());
    }
    for (line, _, step, _) in &parsed[keep_to..] {
        match step {
            Some(_) => t.dropped += 1,
            None => t.torn.push(*line),
        }
    }
    Ok((out, t))
}

/// Checks the steps `kept` of a thermo table after [`truncate_checked`] against a checkpoint
/// at step `last`, with a row every `every` steps: the uninterrupted run wrote exactly the
/// multiples of `every` up to `last` (and a row at `last` when the run had finished there).
/// The message lists what is missing or extra.
pub fn check_thermo_steps(kept: &[u64], every: u64, last: u64) -> Result<(), String> {
    let expected: Vec<u64> = (0..=last / every.max(1))
        .map(|k| k * every.max(1))
        .collect();
    let extra_last = kept.last() == Some(&last) && !last.is_multiple_of(every.max(1));
    let have = if extra_last {
        &kept[..kept.len() - 1]
    } else {
        kept
    };
    if have == expected.as_slice() {
        return Ok(());
    }
    let missing: Vec<u64> = expected
        .iter()
        .filter(|s| !have.contains(s))
        .copied()
        .collect();
    let extra: Vec<u64> = have
        .iter()
        .filter(|s| !expected.contains(s))
        .copied()
        .collect();
    let list = |v: &[u64]| {
        let mut s: Vec<String> = v.iter().take(5).map(u64::to_string).collect();
        if v.len() > 5 {
            s.push(format!("… ({} in all)", v.len()));
        }
        s.join(", ")
    };
    let mut msg = format!(
        "{} rows up to the checkpoint's step {last}, where the run wrote {} (a row every {every} \
         steps)",
        kept.len(),
        expected.len() + usize::from(extra_last)
    );
    if !missing.is_empty() {
        msg.push_str(&format!("; missing the rows of steps {}", list(&missing)));
    }
    if !extra.is_empty() {
        msg.push_str(&format!(
            "; rows of steps {} that the run did not write",
            list(&extra)
        ));
    }
    Err(msg)
}

/// An append-only CSV table.
pub struct Table {
    path: PathBuf,
    writer: csv::Writer<std::fs::File>,
}

impl Table {
    /// Opens `path` for appending; writes the header if the file is new or empty.
    pub fn open(path: &Path) -> std::io::Result<Table> {
        let exists = path.metadata().map(|m| m.len() > 0).unwrap_or(false);
        let file = OpenOptions::new().create(true).append(true).open(path)?;
        let writer = csv::WriterBuilder::new()
            .has_headers(!exists)
            .from_writer(file);
        Ok(Table {
            path: path.to_owned(),
            writer,
        })
    }

    pub fn write<T: Serialize>(&mut self, row: &T) -> std::io::Result<()> {
        self.writer.serialize(row).map_err(std::io::Error::other)
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()?;
        self.writer.get_ref().sync_data()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Drops every row whose `column` (an integer step) exceeds `last`, atomically: a resumed run
/// then appends exactly the rows the uninterrupted run would have written.
pub fn truncate_after(path: &Path, column: &str, last: u64) -> std::io::Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return Ok(());
    };
    let Some(col) = header.split(',').position(|c| c == column) else {
        return Ok(());
    };
    let mut out = String::with_capacity(text.len());
    out.push_str(header);
    out.push('\n');
    for line in lines {
        let keep = line
            .split(',')
            .nth(col)
            .and_then(|s| s.parse::<u64>().ok())
            .is_some_and(|s| s <= last);
        if keep {
            out.push_str(line);
            out.push('\n');
        }
    }
    super::write_atomic(path, out.as_bytes())
}

/// Brings the header of an existing table to `columns` when its columns are a prefix of them
/// (a table written by an older crumple): the missing columns are appended, and filled with
/// `NaN` in the old rows. Does nothing to a missing or empty file, or one already with
/// `columns`; any other header is an error (the rows appended would not match it).
pub fn upgrade_header(path: &Path, columns: &[&str]) -> std::io::Result<()> {
    let text = match super::read_capped(path, super::limits::TABLE, "a run's table") {
        Ok(b) => String::from_utf8_lossy(&b).into_owned(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(e),
    };
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return Ok(());
    };
    let have: Vec<&str> = header.split(',').collect();
    if have == columns {
        return Ok(());
    }
    if have.len() >= columns.len() || have[..] != columns[..have.len()] {
        return Err(std::io::Error::other(format!(
            "its columns are {header}; this crumple writes {}",
            columns.join(",")
        )));
    }
    let pad = ",NaN".repeat(columns.len() - have.len());
    let mut out = String::with_capacity(text.len() + text.len() / 4);
    out.push_str(&columns.join(","));
    out.push('\n');
    for line in lines {
        out.push_str(line);
        out.push_str(&pad);
        out.push('\n');
    }
    super::write_atomic(path, out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Row {
        step: u64,
        v: f64,
    }

    #[test]
    fn append_truncate_append() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        let mut t = Table::open(&p).unwrap();
        for s in 0..5 {
            t.write(&Row {
                step: s * 10,
                v: 0.1 * s as f64,
            })
            .unwrap();
        }
        t.flush().unwrap();
        drop(t);
        truncate_after(&p, "step", 20).unwrap();
        let mut t = Table::open(&p).unwrap();
        t.write(&Row { step: 30, v: 9.0 }).unwrap();
        t.flush().unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text, "step,v\n0,0.0\n10,0.1\n20,0.2\n30,9.0\n");
    }

    #[test]
    fn old_header_is_upgraded_and_others_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.csv");
        std::fs::write(&p, "step,v\n0,0.5\n10,1.5\n").unwrap();
        upgrade_header(&p, &["step", "v", "w", "q"]).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text, "step,v,w,q\n0,0.5,NaN,NaN\n10,1.5,NaN,NaN\n");
        upgrade_header(&p, &["step", "v", "w", "q"]).unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), text);
        assert!(upgrade_header(&p, &["step", "x"]).is_err());
        upgrade_header(&dir.path().join("none.csv"), &["step"]).unwrap();
    }

    #[test]
    fn thermo_columns_are_the_row_fields() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("thermo.csv");
        let mut t = Table::open(&p).unwrap();
        t.write(&ThermoRow {
            step: 0,
            time: 0.0,
            r_wall: 1.0,
            pressure: 0.0,
            p_star: 0.0,
            d1: 0.0,
            e_stretch: 0.0,
            e_bend: 0.0,
            e_wca: 0.0,
            e_wall: 0.0,
            e_barrier: 0.0,
            e_kin: 0.0,
            e_total: 0.0,
            temperature: 0.0,
            limited: 0,
            phase: "compress",
            w_wall: 0.0,
            q_bath: 0.0,
            q_limit: 0.0,
            q_plastic: 0.0,
            dt: 0.0,
        })
        .unwrap();
        t.flush().unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(text.lines().next().unwrap(), THERMO_COLUMNS.join(","));
    }
}
