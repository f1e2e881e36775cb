//! Readers for files written by LAMMPS, so that runs done in LAMMPS can be analysed by crumple.
//!
//! # What is read
//! * [`read_data`] (and [`parse_data`] for text already in memory): a LAMMPS data file, as read by
//!   `read_data` and written by `write_data`.
//!   * Header: the first line (the title) is always skipped, as LAMMPS does. Then the counts
//!     `atoms`, `bonds`, `angles`, `dihedrals`, `impropers`, `atom types`, `bond types`,
//!     `angle types`, `dihedral types`, `improper types`, `ellipsoids`, `lines`, `triangles`,
//!     `bodies`; the `extra bond/angle/dihedral/improper/special per atom` lines (checked,
//!     ignored); the box `xlo xhi`, `ylo yhi`, `zlo zhi` (each −0.5 0.5 when absent, as in
//!     LAMMPS) and the tilt factors `xy xz yz` of a restricted triclinic box.
//!   * Sections parsed: `Atoms`, `Velocities`, `Bonds`, `Angles`, `Dihedrals`, `Impropers` (angles
//!     and impropers are checked, not returned). Sections skipped but with their line count checked
//!     against the header: `Masses`, `Pair Coeffs`, `PairIJ Coeffs` (N(N+1)/2 lines for N atom
//!     types), `Bond Coeffs`, `Angle Coeffs`, `Dihedral Coeffs`, `Improper Coeffs`, the class 2
//!     sections (`BondBond`, `BondAngle`, `MiddleBondTorsion`, `EndBondTorsion`, `AngleTorsion`,
//!     `AngleAngleTorsion`, `BondBond13`, `AngleAngle Coeffs`), the `… Type Labels` sections,
//!     `Ellipsoids`, `Lines`, `Triangles`.
//!   * The `Atoms` layout is taken from the style comment (`Atoms # molecular`) when present:
//!     `atomic` (id type x y z), `charge` (id type q x y z), `bond`, `angle`, `molecular` (id mol
//!     type x y z) and `full` (id mol type q x y z). Without the comment it is inferred from the
//!     column count of the first line: 5 atomic, 6 bond/angle/molecular/charge (the coordinates
//!     are the same columns either way), 7 full; 8–10 are the same plus image flags, which must
//!     then be integers, otherwise the layout is ambiguous and the reader asks for the style
//!     comment. All lines or none carry the 3 trailing image flags (nx ny nz); positions are
//!     unwrapped with them (x + nx·A + ny·B + nz·C for the box edge vectors A, B, C).
//!   * Counts are checked against the header, atom ids must be unique, and every atom id named in
//!     `Velocities`, `Bonds`, `Angles`, `Dihedrals` and `Impropers` must be in `Atoms`.
//! * [`DumpReader`] (an iterator of frames) and [`read_dump_frame`]: text dumps of style `custom`
//!   (and `atom`, which has the same layout). Each frame is `ITEM: TIMESTEP`, `ITEM: NUMBER OF
//!   ATOMS`, `ITEM: BOX BOUNDS` (orthogonal, `pp pp pp` and friends, or triclinic with `xy xz yz`,
//!   whose lines are the bounding box plus a tilt factor, converted back to xlo…zhi) and
//!   `ITEM: ATOMS <columns>`; the optional `ITEM: UNITS` and `ITEM: TIME` items (from
//!   `dump_modify units/time yes`) are skipped. Columns come in any order and extra columns are
//!   ignored; an `id` column is required, and the coordinates are taken from the first complete set
//!   of `xu yu zu` (unwrapped), `xsu ysu zsu` (scaled unwrapped), `x y z` (wrapped) or `xs ys zs`
//!   (scaled wrapped). Scaled coordinates are unscaled with the frame's box
//!   (x = lo + s_x·A + s_y·B + s_z·C); wrapped ones are unwrapped with `ix iy iz` when all three
//!   columns are present. Atoms may come in any order.
//!
//! # What is not read
//! Binary dumps (`dump_modify binary`, or `.bin` files: they are not UTF-8 text and fail on the
//! first line), compressed files (gzip, zstd and xz are recognised by their magic bytes and
//! refused: decompress first), general triclinic boxes (`avec`/`bvec`/`cvec`/`abc origin` header
//! lines, `ITEM: BOX BOUNDS abc origin`), the other dump styles (xyz, dcd, xtc, yaml, cfg, local),
//! `Bodies` sections, and atom styles other than the six above (naming one is an error). Atom
//! types, masses, charges, molecule ids, type labels and coefficients are not returned.
//!
//! # Leniency and strictness
//! Comments (`#` to the end of the line) and blank lines are allowed anywhere in a data file,
//! including inside sections (LAMMPS itself skips exactly one line after a section keyword and
//! then reads the section's lines verbatim). Everything else is strict: a line with the wrong
//! number of columns, a value that is not a number (or not finite), a count that disagrees with
//! the header, a duplicate id or a reference to an unknown atom is an error naming the file, the
//! line number and what was expected, e.g. `run.dump:1234: expected 5 columns (id type x y z),
//! found 3` or `data.lmp: truncated: header says 1585 atoms, Atoms section (line 30) has 1200`.
//! No input makes these readers panic.
//!
//! # Ids and crumple's bead order
//! Atoms are returned sorted by ascending LAMMPS atom id, and bonds and dihedrals name atom ids,
//! not indices. crumple's own LAMMPS export writes id = bead index + 1, so for such files (ids
//! exactly 1..=N) index i of `ids`/`positions` is bead i and bead = id − 1. For other files the
//! caller maps ids to beads; nothing here assumes the ids are contiguous.

mod common;
mod data;
mod dump;
#[cfg(test)]
mod tests;

pub use common::LammpsError;
pub use data::{parse_data, read_data, DataFile};
pub use dump::{read_dump_frame, DumpFrame, DumpReader};
