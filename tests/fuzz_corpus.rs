//! Replays the inputs the fuzzers found (crashes, hangs, and the seeds they started from),
//! kept under `tests/data/fuzz_corpus/<target>/`, through the same entry points as the fuzz
//! targets (`crumple::fuzzing`, `fuzz/`): none may panic, and each must finish in a second.
//! So CI covers what was found without cargo-fuzz (docs/reliability.md).

use std::path::Path;
use std::time::{Duration, Instant};

#[test]
fn every_kept_fuzz_input_is_read_without_a_panic() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz_corpus");
    let mut n = 0;
    for target in crumple::fuzzing::TARGETS {
        let dir = root.join(target);
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        assert!(!files.is_empty(), "{}: no inputs", dir.display());
        for f in files {
            let data = std::fs::read(&f).unwrap();
            let t0 = Instant::now();
            let r = std::panic::catch_unwind(|| crumple::fuzzing::run(target, &data));
            assert!(r.is_ok(), "{}: panicked", f.display());
            assert!(r.unwrap(), "unknown target {target}");
            assert!(
                t0.elapsed() < Duration::from_secs(1),
                "{}: took {:?}",
                f.display(),
                t0.elapsed()
            );
            n += 1;
        }
    }
    assert!(n >= 5);
}
