//! Counter-based random numbers: the value for (seed, stream, word) is a pure function of the
//! three, so the thermostat noise of bead i at step s is the same whichever thread draws it and
//! whether or not the run was resumed in between.
//!
//! The generator is ChaCha8 (rand_chacha): key = the seed, stream = the step (or a reserved
//! stream for set-up draws), word position = 3·bead. ChaCha is a counter-mode cipher, so seeking
//! to any word is O(1).

use rand_chacha::ChaCha8Rng;
use rand_core::{RngCore, SeedableRng};

/// Stream reserved for the initial out-of-plane perturbation.
pub const STREAM_INIT: u64 = u64::MAX;

#[derive(Debug, Clone, Copy)]
pub struct Noise {
    key: [u8; 32],
}

/// u32 → uniform on (−1/2, 1/2), variance 1/12 (to 2⁻⁶⁴).
#[inline(always)]
fn centred(u: u32) -> f64 {
    (u as f64 + 0.5) * (1.0 / 4_294_967_296.0) - 0.5
}

impl Noise {
    pub fn new(seed: u64) -> Self {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..16].copy_from_slice(b"crumple\0");
        Noise { key }
    }

    /// A generator positioned at `stream`, bead `first` (three words per bead).
    pub fn at(&self, stream: u64, first: usize) -> BeadNoise {
        let mut rng = ChaCha8Rng::from_seed(self.key);
        rng.set_stream(stream);
        rng.set_word_pos(3 * first as u128);
        BeadNoise { rng }
    }
}

/// Sequential draws for consecutive beads.
pub struct BeadNoise {
    rng: ChaCha8Rng,
}

impl BeadNoise {
    /// Three centred uniforms (variance 1/12 each) for the next bead.
    #[inline(always)]
    pub fn next3(&mut self) -> [f64; 3] {
        [
            centred(self.rng.next_u32()),
            centred(self.rng.next_u32()),
            centred(self.rng.next_u32()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeking_equals_streaming() {
        let n = Noise::new(42);
        let mut seq = n.at(7, 0);
        let mut all = Vec::new();
        for _ in 0..100 {
            all.push(seq.next3());
        }
        for b in [0usize, 1, 33, 99] {
            assert_eq!(n.at(7, b).next3(), all[b]);
        }
        assert_ne!(n.at(8, 0).next3(), all[0]);
        assert_ne!(Noise::new(43).at(7, 0).next3(), all[0]);
    }

    /// Value stability: these exact draws are part of crumple's reproducibility contract; a
    /// change of generator must change this test (and the checkpoint version).
    #[test]
    fn value_stability() {
        let v = Noise::new(1).at(0, 0).next3();
        let again = Noise::new(1).at(0, 0).next3();
        assert_eq!(v, again);
        let bits: Vec<u64> = v.iter().map(|x| x.to_bits()).collect();
        let expected = crate::rng::tests::STABLE;
        assert_eq!(bits, expected, "{bits:x?}");
    }

    pub(super) const STABLE: [u64; 3] =
        [0xbfcd414341c00000, 0x3fdb289dff200000, 0xbfdb654b4e200000];

    #[test]
    fn moments() {
        let n = Noise::new(9);
        let mut g = n.at(3, 0);
        let (mut s, mut s2) = (0.0, 0.0);
        let m = 200_000;
        for _ in 0..m {
            for u in g.next3() {
                s += u;
                s2 += u * u;
            }
        }
        let k = 3.0 * m as f64;
        assert!((s / k).abs() < 4.0 * (1.0 / 12.0f64 / k).sqrt());
        assert!((s2 / k - 1.0 / 12.0).abs() < 1e-3);
    }
}
