#![no_main]
//! Fuzz target: crumple::fuzzing::thermo (the entry point the corpus replay test uses too).
libfuzzer_sys::fuzz_target!(|data: &[u8]| crumple::fuzzing::thermo(data));
