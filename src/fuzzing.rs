//! The entry points of the fuzz targets (`fuzz/`, docs/reliability.md): each takes arbitrary
//! bytes, feeds them to one reader as its file, and must return (with an error or a value)
//! without panicking or hanging. `tests/fuzz_corpus.rs` replays the inputs kept under
//! `tests/data/fuzz_corpus/<target>/` through the same functions.

use crate::config::Config;
use crate::io::lammps_read::{parse_data, DumpReader};
use crate::io::state::SavedState;
use crate::io::thermo::{check_thermo_steps, parse_table, truncate_bytes};
use sha2::{Digest, Sha256};

/// The names of the targets, as in `fuzz/Cargo.toml`.
pub const TARGETS: [&str; 5] = ["config", "lammps_data", "lammps_dump", "state", "thermo"];

/// Runs target `name` on `data`; false for an unknown name.
pub fn run(name: &str, data: &[u8]) -> bool {
    match name {
        "config" => config(data),
        "lammps_data" => lammps_data(data),
        "lammps_dump" => lammps_dump(data),
        "state" => state(data),
        "thermo" => thermo(data),
        _ => return false,
    }
    true
}

/// A config file: parsed and resolved; a resolved config written out (`config.toml` of a run)
/// must parse and resolve again, as a resume does. Sheets above r0 = 40 are not built (a
/// valid large sheet takes seconds, which is not a hang but slows the fuzzer).
pub fn config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(cfg) = Config::from_toml(text) else {
        return;
    };
    if cfg.sheet.r0.is_nan() || cfg.sheet.r0 > 40.0 {
        return;
    }
    let Ok(resolved) = cfg.resolve() else {
        return;
    };
    let written = resolved.to_toml();
    let again = Config::from_toml(&written)
        .unwrap_or_else(|e| panic!("a resolved config does not parse back: {e}\n{written}"));
    if let Err(e) = again.resolve() {
        panic!("a resolved config does not resolve again: {e}\n{written}");
    }
}

/// A LAMMPS data file.
pub fn lammps_data(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = parse_data(text, "fuzz.data");
    }
}

/// A LAMMPS dump: every frame, at most 10 000.
pub fn lammps_dump(data: &[u8]) {
    let Ok(r) = DumpReader::from_reader("fuzz.dump", std::io::Cursor::new(data.to_vec())) else {
        return;
    };
    for _ in r.take(10_000) {}
}

/// A crumple state file, as given and with its checksum made right (so that the fuzzer
/// reaches the fields behind it); a state read back must write the same bytes.
pub fn state(data: &[u8]) {
    let _ = SavedState::from_bytes(data, "fuzz.state");
    let mut fixed = data.to_vec();
    fixed.extend_from_slice(&Sha256::digest(data));
    if let Ok(s) = SavedState::from_bytes(&fixed, "fuzz.state") {
        let back = SavedState::from_bytes(&s.to_bytes(), "fuzz.state")
            .expect("a state written from a state read reads back");
        assert!(
            back.to_bytes() == s.to_bytes(),
            "a state changes through a write and read"
        );
    }
}

/// A run's table (`thermo.csv`): read, and truncated for a resume at a step taken from the
/// bytes themselves, the steps kept checked against a row every 100 steps.
pub fn thermo(data: &[u8]) {
    let _ = parse_table(data, "fuzz.csv");
    let last = data.iter().map(|&b| b as u64).sum::<u64>() % 10_000;
    if let Ok((_, t)) = truncate_bytes(data, "fuzz.csv", last) {
        let _ = check_thermo_steps(&t.kept, 100, last);
    }
}
