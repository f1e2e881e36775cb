//! Scans and updates of rows of the byte grid, a word or a vector at a time: the fill's search
//! for open voxels, the bead and corner balls' runs, and the distance transform's passes and
//! count.

use super::BLOCKED;

/// The first index ≥ `i` of `row` that is not [`BLOCKED`] (zero), or `row.len()`: eight bytes
/// at a time, since most of a row's blocked voxels come in long stretches (beyond the wall,
/// inside the beads).
pub(super) fn next_open(row: &[u8], mut i: usize) -> usize {
    const _: () = assert!(BLOCKED == 0);
    while let Some(w) = row.get(i..i + 8) {
        let w = u64::from_le_bytes(w.try_into().expect("8 bytes"));
        if w != 0 {
            return i + (w.trailing_zeros() / 8) as usize;
        }
        i += 8;
    }
    while i < row.len() && row[i] == BLOCKED {
        i += 1;
    }
    i
}

/// The number of bytes of `cells` that are ≤ `kmax`: for kmax < 128 (the default is 22) eight
/// at a time, the high bit of ((d & 0x7f) + 127 − kmax) | d being set exactly when d > kmax (no
/// carry leaves a byte), then one population count.
pub(super) fn count_at_most(cells: &[u8], kmax: u8) -> u64 {
    if kmax >= 128 {
        return cells.iter().filter(|&&d| d <= kmax).count() as u64;
    }
    let low = u64::from_ne_bytes([0x7f; 8]);
    let high = u64::from_ne_bytes([0x80; 8]);
    let lift = u64::from_ne_bytes([127 - kmax; 8]);
    let words = cells.chunks_exact(8);
    let rest = words.remainder();
    let above: u64 = words
        .map(|w| {
            let w = u64::from_ne_bytes(w.try_into().expect("8 bytes"));
            u64::from(((((w & low) + lift) | w) & high).count_ones())
        })
        .sum();
    (cells.len() - rest.len()) as u64 - above + rest.iter().filter(|&&d| d <= kmax).count() as u64
}

/// Zeroes `buf[start..start + len]`. The runs of the bead and corner balls are short (at most
/// 2(r_p + h/2)/voxel + 1 cells): one 16-byte masked store where `buf` has 16 bytes from `start`
/// (the corner painting's buffer is padded so that it always has), instead of a call to memset.
pub(super) fn clear_run(buf: &mut [u8], start: usize, len: usize) {
    if len < 16 {
        if let Some(w) = buf.get_mut(start..start + 16) {
            let keep = !((1u128 << (8 * len)) - 1);
            let x = u128::from_le_bytes((&*w).try_into().expect("16 bytes")) & keep;
            w.copy_from_slice(&x.to_le_bytes());
            return;
        }
    }
    buf[start..start + len].fill(0);
}

/// Whether every byte of `buf[start..start + len]` is at most `t`: one 16-byte load where the
/// run is no longer and `buf` has 16 bytes from `start` (a row of a bead or corner ball), the
/// high bit of ((d & 0x7f) + 127 − t) | d being set exactly when d > t (t < 128, see
/// [`count_at_most`]).
pub(super) fn all_at_most(buf: &[u8], start: usize, len: usize, t: u8) -> bool {
    if (1..=16).contains(&len) && t < 128 {
        if let Some(w) = buf.get(start..start + 16) {
            let w = u128::from_le_bytes(w.try_into().expect("16 bytes"));
            let low = u128::from_le_bytes([0x7f; 16]);
            let high = u128::from_le_bytes([0x80; 16]);
            let lift = u128::from_le_bytes([127 - t; 16]);
            let mask = if len == 16 {
                !0
            } else {
                (1u128 << (8 * len)) - 1
            };
            return (((w & low) + lift) | w) & high & mask == 0;
        }
    }
    buf[start..start + len].iter().all(|&d| d <= t)
}

/// Whether `cells` holds the byte `b`: eight bytes at a time (the word w ^ b·0x01…01 has a zero
/// byte exactly when (x − 0x01…01) & !x & 0x80…80 ≠ 0), where `contains` calls memchr once per
/// short slice (the exposure blocks' 8-byte chunks).
pub(super) fn contains_byte(cells: &[u8], b: u8) -> bool {
    let ones = u64::from_ne_bytes([1; 8]);
    let high = u64::from_ne_bytes([0x80; 8]);
    let pat = u64::from(b) * ones;
    let mut words = cells.chunks_exact(8);
    for w in &mut words {
        let x = u64::from_ne_bytes(w.try_into().expect("8 bytes")) ^ pat;
        if x.wrapping_sub(ones) & !x & high != 0 {
            return true;
        }
    }
    // The tail is shorter than a word: a loop, not a memchr call.
    let mut found = false;
    for &c in words.remainder() {
        found |= c == b;
    }
    found
}

/// Whether a byte of `cells` is not zero: the OR of 64 bytes at a time (vectorised), where a
/// byte-by-byte search scans the all-zero rows of a loose ball to their end.
pub(super) fn any_nonzero(cells: &[u8]) -> bool {
    let mut chunks = cells.chunks_exact(64);
    for c in &mut chunks {
        if c.iter().fold(0u8, |a, &d| a | d) != 0 {
            return true;
        }
    }
    chunks.remainder().iter().any(|&d| d != 0)
}

/// `out[i] = min(out[i], src[i] + c)` (saturating) over the common length: the one operation of
/// the byte transform's passes. Picks the widest vector instructions the CPU has; the result is
/// the same byte for byte.
pub(super) fn min_add(out: &mut [u8], src: &[u8], c: u8) {
    #[inline(always)]
    fn lanes(out: &mut [u8], src: &[u8], c: u8) {
        for (o, &s) in out.iter_mut().zip(src) {
            *o = (*o).min(s.saturating_add(c));
        }
    }
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx512bw")]
        fn wide(out: &mut [u8], src: &[u8], c: u8) {
            lanes(out, src, c)
        }
        #[target_feature(enable = "avx2")]
        fn half(out: &mut [u8], src: &[u8], c: u8) {
            lanes(out, src, c)
        }
        if std::arch::is_x86_feature_detected!("avx512bw") {
            // SAFETY: the CPU has the feature.
            return unsafe { wide(out, src, c) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the feature.
            return unsafe { half(out, src, c) };
        }
    }
    lanes(out, src, c)
}

#[cfg(test)]
mod tests {
    use super::super::tests::SplitMix;
    use super::super::REACHED;
    use super::*;

    /// The byte helpers of the passes against their plain definitions.
    #[test]
    fn byte_helpers_match_plain_loops() {
        let mut rng = SplitMix(7);
        for len in 0..40 {
            let cells: Vec<u8> = (0..len).map(|_| (rng.next() * 256.0) as u8).collect();
            for kmax in [0u8, 5, 22, 127, 128, 200, 255] {
                let plain = cells.iter().filter(|&&d| d <= kmax).count() as u64;
                assert_eq!(count_at_most(&cells, kmax), plain, "{cells:?} {kmax}");
            }
            for b in [0u8, 1, 2, 0x80, 0xff] {
                assert_eq!(
                    contains_byte(&cells, b),
                    cells.contains(&b),
                    "{cells:?} {b}"
                );
            }
            let sparse: Vec<u8> = cells.iter().map(|&c| if c < 250 { 0 } else { c }).collect();
            assert_eq!(any_nonzero(&sparse), sparse.iter().any(|&d| d != 0));
            assert!(!any_nonzero(&vec![0u8; len]));
        }
        for len in [63usize, 64, 65, 130, 200] {
            for at in 0..len {
                let mut one = vec![0u8; len];
                one[at] = 1 + (at % 255) as u8;
                assert!(any_nonzero(&one), "{len} {at}");
                let mut row = vec![3u8; len];
                row[at] = REACHED;
                assert!(contains_byte(&row, REACHED) && !contains_byte(&row, 4));
            }
        }
        for len in 0..40 {
            let cells: Vec<u8> = (0..len).map(|_| (rng.next() * 256.0) as u8).collect();
            let states: Vec<u8> = cells.iter().map(|c| c % 4).collect();
            for i in 0..=len {
                let plain = (i..len).find(|&k| states[k] != BLOCKED).unwrap_or(len);
                assert_eq!(next_open(&states, i), plain);
            }
            for start in 0..len {
                for n in 0..=(len - start).min(17) {
                    let mut buf = cells.clone();
                    clear_run(&mut buf, start, n);
                    let mut want = cells.clone();
                    want[start..start + n].fill(0);
                    assert_eq!(buf, want);
                }
                // Runs of small values (mostly at most t) with a larger byte here and there.
                let low: Vec<u8> = cells
                    .iter()
                    .map(|&c| if c < 200 { c % 24 } else { c })
                    .collect();
                for n in 1..=(len - start).min(20) {
                    for t in [0u8, 21, 22, 127, 128, 255] {
                        let plain = low[start..start + n].iter().all(|&d| d <= t);
                        assert_eq!(
                            all_at_most(&low, start, n, t),
                            plain,
                            "{low:?} {start} {n} {t}"
                        );
                    }
                }
            }
        }
    }
}
