//! Verlet neighbour lists built from a hashed cell grid, O(N) in time and memory.
//!
//! Cells have edge `cutoff + skin`. Instead of a dense grid over the wall sphere (whose size
//! grows as R³ while a flat sheet fills only a plane), cell coordinates are hashed into a table
//! of about 4N buckets: distinct cells sharing a bucket only add candidates that the distance
//! test rejects. The low bits of the three cell coordinates are interleaved (Morton order) and
//! only the rest is hashed, so that beads, visited in bucket order, are visited along a
//! space-filling curve and a cell's 27 neighbours are mostly in cache already (with a plain hash,
//! the flat R0 = 260 sheet's build cost 2.2 times as much per bead). Each bead's list is sorted by neighbour index, so the order of the force sum,
//! and therefore every bit of the result, does not depend on when the list was last rebuilt: a
//! run resumed from a checkpoint rebuilds its list at a different step and still reproduces the
//! uninterrupted run exactly.

use crate::par::{chunk, team_chunks, team_fill, SharedMut, CHUNK};
use crate::sheet::Topology;
use crate::Vec3;

#[derive(Debug, Clone)]
pub struct NeighborList {
    pub cutoff: f64,
    pub skin: f64,
    /// Positions at the last build.
    x_ref: Vec<Vec3>,
    /// CSR: the non-bonded neighbours of bead i within cutoff + skin at the last build.
    start: Vec<u32>,
    list: Vec<u32>,
    /// Scratch of the cell sort, kept to avoid allocating on every build.
    bucket_of: Vec<u32>,
    bucket_start: Vec<u32>,
    order: Vec<u32>,
    /// Positions in bucket order, one array per coordinate (the AVX-512 candidate test reads
    /// eight at a time).
    sorted_x: [Vec<f64>; 3],
    /// Per chunk of beads in bucket order: their list lengths and their lists, as the build
    /// finds them.
    chunk_lists: Vec<(Vec<u32>, Vec<u32>)>,
    /// Number of builds so far.
    pub builds: u64,
    /// max |x − x_ref|² of the positions the next [`Self::update`] gets, when whoever moved the
    /// beads computed it on the way (the integrator's position update): saves the check's pass.
    moved2: Option<f64>,
}

/// ⌊v⌋ as an integer, without `f64::floor` (a library call on baseline x86-64, which has no
/// rounding instruction). Exact for |v| < 2⁶³, far beyond any cell coordinate.
#[inline(always)]
fn floor_i64(v: f64) -> i64 {
    let t = v as i64;
    t - i64::from((t as f64) > v)
}

#[inline(always)]
fn cell_of(x: Vec3, inv: f64) -> [i64; 3] {
    [
        floor_i64(x.x * inv),
        floor_i64(x.y * inv),
        floor_i64(x.z * inv),
    ]
}

const HASH: [u64; 3] = [
    0x9E37_79B9_7F4A_7C15,
    0xC2B2_AE3D_27D4_EB4F,
    0x1656_67B1_9E37_79F9,
];

/// One axis's part of a cell's bucket: the low `bits` bits of the coordinate spread to every
/// third bit (Morton order, so that neighbouring cells land in nearby buckets and the beads,
/// visited in bucket order, are visited along a space-filling curve), xored with a hash of the
/// rest (so that distant blocks of 2^bits cells spread over the table).
#[inline(always)]
fn axis_part(c: i64, d: usize, bits: u32) -> u64 {
    let low = (c as u64) & ((1u64 << bits) - 1);
    let mut m = 0u64;
    for k in 0..bits {
        m |= ((low >> k) & 1) << (3 * k + d as u32);
    }
    m ^ (((c >> bits) as u64).wrapping_mul(HASH[d]) >> 32)
}

/// The bucket of a cell from its three axis parts, xored.
#[inline(always)]
fn bucket_of_parts(h: u64, mask: u64) -> usize {
    (h & mask) as usize
}

#[inline(always)]
fn bucket(c: [i64; 3], mask: u64, bits: u32) -> usize {
    bucket_of_parts(
        axis_part(c[0], 0, bits) ^ axis_part(c[1], 1, bits) ^ axis_part(c[2], 2, bits),
        mask,
    )
}

impl NeighborList {
    pub fn new(cutoff: f64, skin: f64) -> Self {
        NeighborList {
            cutoff,
            skin,
            x_ref: Vec::new(),
            start: Vec::new(),
            list: Vec::new(),
            bucket_of: Vec::new(),
            bucket_start: Vec::new(),
            order: Vec::new(),
            sorted_x: [Vec::new(), Vec::new(), Vec::new()],
            chunk_lists: Vec::new(),
            builds: 0,
            moved2: None,
        }
    }

    /// Neighbours of bead i, sorted by index.
    #[inline(always)]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.list[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// The number of stored pairs of the beads before bead i (`i` up to the bead count).
    #[inline(always)]
    pub fn offset(&self, i: usize) -> usize {
        self.start[i] as usize
    }

    /// Total number of stored (directed) pairs.
    pub fn pairs(&self) -> usize {
        self.list.len()
    }

    /// Whether some bead moved more than half the skin since the last build (or none exists).
    pub fn needs_rebuild(&self, x: &[Vec3]) -> bool {
        if self.x_ref.len() != x.len() {
            return true;
        }
        let xr = &self.x_ref;
        self.too_far(crate::par::par_max(x.len(), |i| {
            (x[i] - xr[i]).length_squared()
        }))
    }

    fn too_far(&self, moved2: f64) -> bool {
        moved2 > 0.25 * self.skin * self.skin
    }

    /// The positions of the last build, for [`Self::set_moved`]; `None` before the first.
    pub fn reference(&self) -> Option<&[Vec3]> {
        (!self.x_ref.is_empty()).then_some(&self.x_ref[..])
    }

    /// Tells the next [`Self::update`] the largest |x − x_ref|² of the positions it will get
    /// (computed exactly as [`Self::needs_rebuild`] does, so the decision is the same).
    pub fn set_moved(&mut self, moved2: f64) {
        self.moved2 = Some(moved2);
    }

    /// Rebuilds if needed; returns whether it did.
    pub fn update(&mut self, topo: &Topology, x: &[Vec3]) -> bool {
        let rebuild = match self.moved2.take() {
            Some(m) if self.x_ref.len() == x.len() => self.too_far(m),
            _ => self.needs_rebuild(x),
        };
        if rebuild {
            self.build(topo, x);
            true
        } else {
            false
        }
    }

    /// Builds the list. Beads are sorted by bucket and visited in that order, so that beads of
    /// one cell follow each other: the 27 neighbouring buckets are looked up once per cell, and
    /// the candidates are read from a copy of the positions in the same order, contiguous in
    /// memory. The lists are then moved to bead order.
    pub fn build(&mut self, topo: &Topology, x: &[Vec3]) {
        let n = x.len();
        let reach = self.cutoff + self.skin;
        let inv = 1.0 / reach;
        let table = (4 * n).next_power_of_two().max(16);
        let mask = (table - 1) as u64;
        // Morton bits per axis: as many as the table holds.
        let bits = (table.trailing_zeros() / 3).min(10);

        // Counting sort of beads by bucket.
        self.bucket_of.resize(n, 0);
        team_fill(&mut self.bucket_of, |i| {
            bucket(cell_of(x[i], inv), mask, bits) as u32
        });
        // Counts at b + 2, prefix sums, then a fill that advances bucket_start[b + 1] from the
        // start of bucket b to its end: bucket b ends up as bucket_start[b]..bucket_start[b + 1]
        // with no second array of cursors.
        self.bucket_start.clear();
        self.bucket_start.resize(table + 2, 0);
        for &b in &self.bucket_of {
            self.bucket_start[b as usize + 2] += 1;
        }
        for k in 0..=table {
            self.bucket_start[k + 1] += self.bucket_start[k];
        }
        self.order.resize(n, 0);
        for (i, &b) in self.bucket_of.iter().enumerate() {
            let slot = &mut self.bucket_start[b as usize + 1];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        let order = &self.order;
        for col in &mut self.sorted_x {
            col.resize(n, 0.0);
        }
        // One gather of each bead for its three coordinates (three passes cost three random
        // reads of every bead, and did not scale with threads).
        let cols = self.sorted_x.each_mut().map(|c| SharedMut(c.as_mut_ptr()));
        team_chunks(n.div_ceil(CHUNK), |c| {
            for k in chunk(c, n) {
                let p = x[order[k] as usize];
                // SAFETY: chunk c's stretch of the columns is this call's only, inside them.
                unsafe {
                    *cols[0].get(k) = p.x;
                    *cols[1].get(k) = p.y;
                    *cols[2].get(k) = p.z;
                }
            }
        });

        let reach2 = reach * reach;
        let (bstart, [sx, sy, sz]) = (&self.bucket_start, &self.sorted_x);
        #[cfg(target_arch = "x86_64")]
        let avx512 = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl");
        // Per chunk of sorted positions: the list length of each, and the lists (buffers kept
        // from build to build).
        let nchunks = n.div_ceil(CHUNK);
        self.chunk_lists.resize_with(nchunks, Default::default);
        let bufs = SharedMut(self.chunk_lists.as_mut_ptr());
        team_chunks(nchunks, |c| {
            // SAFETY: chunk c's buffers are this call's only.
            let (counts, out) = unsafe { bufs.get(c) };
            counts.clear();
            out.clear();
            let lo = c * CHUNK;
            let hi = (lo + CHUNK).min(n);
            let mut ranges = [(0u32, 0u32); 27];
            let mut nranges = 0;
            let mut cell = None;
            for k in lo..hi {
                let i = order[k] as usize;
                let xi = Vec3::new(sx[k], sy[k], sz[k]);
                let ci = cell_of(xi, inv);
                if cell != Some(ci) {
                    cell = Some(ci);
                    nranges = 0;
                    let part = |d: usize| [-1, 0, 1].map(|o: i64| axis_part(ci[d] + o, d, bits));
                    let (px, py, pz) = (part(0), part(1), part(2));
                    for hx in px {
                        for hy in py {
                            for hz in pz {
                                let b = bucket_of_parts(hx ^ hy ^ hz, mask);
                                let r = (bstart[b], bstart[b + 1]);
                                // Two neighbouring cells may share a bucket (rarely: the
                                // table has 4N buckets); its beads then come twice, and
                                // the list is deduplicated after sorting.
                                ranges[nranges] = r;
                                nranges += usize::from(r.0 < r.1);
                            }
                        }
                    }
                }
                let before = out.len();
                // Every candidate is written and kept only if within reach: no branch on
                // the distance test, which fails for most candidates in no predictable
                // pattern. Self and bonded partners (a few of the kept) go afterwards.
                let total: usize = ranges[..nranges]
                    .iter()
                    .map(|&(s, e)| (e - s) as usize)
                    .sum();
                out.reserve(total);
                let mut len = before;
                let dst = out.spare_capacity_mut().as_mut_ptr();
                let cand = &ranges[..nranges];
                let pos = [&sx[..], &sy[..], &sz[..]];
                let dst = dst as *mut u32;
                // SAFETY: every range lies in the arrays (a bucket's); at most `total`
                // writes, reserved; the AVX-512 path only where the CPU has it.
                len += unsafe {
                    #[cfg(target_arch = "x86_64")]
                    if avx512 {
                        within_reach_avx512(cand, pos, order, xi, reach2, dst)
                    } else {
                        within_reach(cand, pos, order, xi, reach2, dst)
                    }
                    #[cfg(not(target_arch = "x86_64"))]
                    within_reach(cand, pos, order, xi, reach2, dst)
                };
                // SAFETY: the first `len - before` spare slots were written.
                unsafe { out.set_len(len) };
                // The bead and its bonded partners (six at most on the lattice), padded:
                // one vector compare per kept candidate instead of a search.
                let bonded = topo.bonded(i);
                let mut skip = [u32::MAX; 8];
                skip[0] = i as u32;
                let few = bonded.len() < skip.len();
                if few {
                    // Element by element (a slice copy here became a memcpy call per bead,
                    // a tenth of a flat sheet's step).
                    for k in 0..skip.len() - 1 {
                        if k < bonded.len() {
                            skip[k + 1] = bonded[k];
                        }
                    }
                }
                let mut kept = before;
                for m in before..len {
                    let j = out[m];
                    out[kept] = j;
                    let drop = if few {
                        skip.iter().fold(false, |d, &s| d | (s == j))
                    } else {
                        j as usize == i || topo.is_bonded(i, j)
                    };
                    kept += usize::from(!drop);
                }
                out.truncate(kept);
                out[before..].sort_unstable();
                let mut len = before;
                for m in before..out.len() {
                    if len == before || out[m] != out[len - 1] {
                        out[len] = out[m];
                        len += 1;
                    }
                }
                out.truncate(len);
                counts.push((len - before) as u32);
            }
        });
        let chunks = &self.chunk_lists;

        // Lists in bead order: each bead's start, then every chunk copies its lists in place.
        self.start.clear();
        self.start.resize(n + 1, 0);
        for (c, (counts, _)) in chunks.iter().enumerate() {
            for (k, &cnt) in counts.iter().enumerate() {
                self.start[order[c * CHUNK + k] as usize + 1] = cnt;
            }
        }
        for i in 0..n {
            self.start[i + 1] += self.start[i];
        }
        self.list.clear();
        self.list.resize(self.start[n] as usize, 0);
        let (start, dst) = (&self.start, SharedMut(self.list.as_mut_ptr()));
        team_chunks(nchunks, |c| {
            let (counts, out) = &chunks[c];
            let mut src = 0;
            for (k, &cnt) in counts.iter().enumerate() {
                let i = order[c * CHUNK + k] as usize;
                let at = start[i] as usize;
                for (m, &j) in out[src..src + cnt as usize].iter().enumerate() {
                    // SAFETY: bead i's range start[i]..start[i+1] is written by this task only.
                    unsafe { *dst.get(at + m) = j };
                }
                src += cnt as usize;
            }
        });
        self.x_ref.resize(n, Vec3::ZERO);
        team_fill(&mut self.x_ref, |i| x[i]);
        self.builds += 1;
    }

    /// Bytes held, for memory estimates.
    pub fn bytes(&self) -> usize {
        self.x_ref.capacity() * 24
            + (self.start.capacity() + self.list.capacity()) * 4
            + (self.bucket_of.capacity() + self.bucket_start.capacity() + self.order.capacity()) * 4
            + self.sorted_x.iter().map(Vec::capacity).sum::<usize>() * 8
    }
}

/// Writes to `dst`, in order, the `order` entries of the candidates `ranges` (index ranges into
/// `pos`, one slice per coordinate, and `order`) within √`reach2` of `xi`, and returns how
/// many. Every candidate is written and kept only if within reach: no branch on the distance
/// test, which fails for most candidates in no predictable pattern.
///
/// # Safety
/// `dst` must have room for all the ranges' candidates.
#[inline(always)]
unsafe fn within_reach(
    ranges: &[(u32, u32)],
    pos: [&[f64]; 3],
    order: &[u32],
    xi: Vec3,
    reach2: f64,
    dst: *mut u32,
) -> usize {
    let [px, py, pz] = pos;
    let mut written = 0;
    for &(s, e) in ranges {
        for q in s as usize..e as usize {
            // SAFETY: one write per candidate, within the caller's room.
            unsafe { *dst.add(written) = order[q] };
            let d = Vec3::new(px[q], py[q], pz[q]) - xi;
            written += usize::from(d.length_squared() < reach2);
        }
    }
    written
}

/// [`within_reach`] eight candidates per vector: its result exactly (the same subtractions,
/// products and sums, unfused, and the same ordered comparison).
///
/// # Safety
/// As for [`within_reach`]; the CPU must have AVX-512F and AVX-512VL.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
unsafe fn within_reach_avx512(
    ranges: &[(u32, u32)],
    pos: [&[f64]; 3],
    order: &[u32],
    xi: Vec3,
    reach2: f64,
    dst: *mut u32,
) -> usize {
    use std::arch::x86_64::*;
    let (cx, cy, cz) = (
        _mm512_set1_pd(xi.x),
        _mm512_set1_pd(xi.y),
        _mm512_set1_pd(xi.z),
    );
    let r2 = _mm512_set1_pd(reach2);
    let mut written = 0;
    for &(s, e) in ranges {
        let (s, e) = (s as usize, e as usize);
        let (px, py, pz, jr) = (&pos[0][s..e], &pos[1][s..e], &pos[2][s..e], &order[s..e]);
        let n = jr.len();
        let mut p = 0;
        while p < n {
            let valid: __mmask8 = if n - p >= 8 {
                0xff
            } else {
                (1u8 << (n - p)) - 1
            };
            // SAFETY: masked loads touch only the valid lanes, inside the slices; the stores
            // go to the caller's room (one entry at most per candidate).
            unsafe {
                let load = |c: &[f64]| _mm512_maskz_loadu_pd(valid, c.as_ptr().add(p));
                let dx = _mm512_sub_pd(load(px), cx);
                let dy = _mm512_sub_pd(load(py), cy);
                let dz = _mm512_sub_pd(load(pz), cz);
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                let near = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(valid, d2, r2);
                let j = _mm256_maskz_loadu_epi32(valid, jr.as_ptr().add(p) as *const i32);
                _mm256_mask_compressstoreu_epi32(dst.add(written) as *mut i32, near, j);
                written += near.count_ones() as usize;
            }
            p += 8;
        }
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sheet::Sheet;

    /// The list holds exactly the non-bonded pairs within cutoff + skin (brute force check).
    #[test]
    fn matches_brute_force_on_a_random_cloud() {
        let s = Sheet::disc(5.5);
        let n = s.beads();
        let mut x = s.flat.clone();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for p in &mut x {
            *p = Vec3::new(rnd() * 8.0, rnd() * 8.0, rnd() * 8.0);
        }
        let mut nl = NeighborList::new(1.0, 0.3);
        nl.build(&s.topology, &x);
        for i in 0..n {
            let brute: Vec<u32> = (0..n as u32)
                .filter(|&j| {
                    j as usize != i
                        && (x[j as usize] - x[i]).length() < 1.3
                        && !s.topology.is_bonded(i, j)
                })
                .collect();
            assert_eq!(nl.neighbors(i), &brute[..], "bead {i}");
        }
    }

    /// The AVX-512 candidate test (where the CPU has it) keeps exactly what the portable one
    /// keeps, for ranges of every length around the vector width, candidates on the boundary
    /// included.
    #[test]
    fn vector_candidate_test_matches_the_portable_one() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let xi = Vec3::new(0.1, -0.2, 0.05);
        for len in 0..40 {
            let mut pos = [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
            for q in 0..len {
                for c in &mut pos {
                    c[q] = rnd() * 3.0;
                }
            }
            if len > 3 {
                // Exactly at reach: not kept (strict comparison).
                pos[0][3] = xi.x + 1.25;
                pos[1][3] = xi.y;
                pos[2][3] = xi.z;
            }
            let order: Vec<u32> = (0..len as u32).map(|q| 1000 + 3 * q).collect();
            let reach2 = 1.25f64 * 1.25;
            let view = [&pos[0][..], &pos[1][..], &pos[2][..]];
            let mut a = vec![0u32; len];
            // SAFETY: room for len entries.
            let ranges = [(0, len as u32 / 3), (len as u32 / 3, len as u32)];
            let na = unsafe { within_reach(&ranges, view, &order, xi, reach2, a.as_mut_ptr()) };
            let brute: Vec<u32> = (0..len)
                .filter(|&q| {
                    (Vec3::new(pos[0][q], pos[1][q], pos[2][q]) - xi).length_squared() < reach2
                })
                .map(|q| order[q])
                .collect();
            assert_eq!(&a[..na], &brute[..]);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
            {
                let mut b = vec![0u32; len];
                // SAFETY: room for len entries; the CPU has the features.
                let nb = unsafe {
                    within_reach_avx512(&ranges, view, &order, xi, reach2, b.as_mut_ptr())
                };
                assert_eq!(&b[..nb], &brute[..], "length {len}");
            }
        }
    }
}
