//! CSV tables of a run (`thermo.csv`, `holds.csv`): a header line, one row per output step,
//! floats in shortest round-trip form (bit-exact when read back by numpy or pandas).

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
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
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
