#![no_main]
//! Fuzz target: crumple::fuzzing::lammps_data (the entry point the corpus replay test uses too).
libfuzzer_sys::fuzz_target!(|data: &[u8]| crumple::fuzzing::lammps_data(data));
