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

use crate::par::{chunk, piece_share, team_chunks, team_fill, team_map, SharedMut, Team, CHUNK};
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
    sort: BucketSort,
    /// Positions in bucket order, one array per coordinate (the AVX-512 candidate test reads
    /// eight at a time).
    sorted_x: [Vec<f64>; 3],
    /// Per chunk of beads in bucket order: their list lengths and their lists, as the build
    /// finds them.
    chunk_lists: Vec<(Vec<u32>, Vec<u32>)>,
    /// Per chunk of beads: the list lengths before it (the starts' prefix sum).
    chunk_sums: Vec<u32>,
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

/// Fine buckets per coarse bin of [`sort_by_bucket`]: a bin's cursors (4 KB) stay in L1.
const BIN_BITS: u32 = 10;

/// Scratch of [`sort_by_bucket`], kept from build to build.
#[derive(Debug, Clone, Default)]
struct BucketSort {
    /// Per piece of the team's sweep, its beads per coarse bin; then where they go.
    coarse: Vec<u32>,
    /// Where each coarse bin's beads start in `by_bin` (bins + 1 entries).
    bin_start: Vec<u32>,
    /// The beads ordered by coarse bin (by index within a bin).
    by_bin: Vec<u32>,
    /// Per piece: the cursors of one bin's buckets.
    cursors: Vec<Vec<u32>>,
}

impl BucketSort {
    fn bytes(&self) -> usize {
        (self.coarse.capacity() + self.bin_start.capacity() + self.by_bin.capacity()) * 4
            + self.cursors.iter().map(Vec::capacity).sum::<usize>() * 4
    }
}

/// Sorts the beads 0..n by bucket (`bucket_of`, each below `table`, a power of two), stably:
/// `order` lists the beads bucket by bucket and by index within a bucket, and bucket b is
/// `order[start[b]..start[b + 1]]` (`start` gets table + 1 entries). Two passes on the team: by
/// the bucket's high bits into coarse bins, then by the low bits within each bin. A stable
/// sort's result is unique, so it does not depend on how the passes are split between threads
/// (a serial counting sort took a tenth of a flat sheet's build on two threads).
fn sort_by_bucket(
    bucket_of: &[u32],
    table: usize,
    s: &mut BucketSort,
    order: &mut Vec<u32>,
    start: &mut Vec<u32>,
) {
    let n = bucket_of.len();
    assert!(table.is_power_of_two() && n < u32::MAX as usize);
    let shift = BIN_BITS.min(table.trailing_zeros());
    let bins = table >> shift;
    let width = 1usize << shift;
    let team = Team::current();
    let pieces = team.pieces();
    s.coarse.resize(pieces * bins, 0);
    let coarse = SharedMut(s.coarse.as_mut_ptr());
    team.run(|p| {
        // SAFETY: piece p's row of the histograms is this call's only.
        let h = unsafe { coarse.slice(p * bins..(p + 1) * bins) };
        h.fill(0);
        for &b in &bucket_of[piece_share(n, p, pieces)] {
            h[(b >> shift) as usize] += 1;
        }
    });
    // Offsets bin by bin and, within a bin, piece by piece (the pieces hold the beads in order).
    s.bin_start.resize(bins + 1, 0);
    let mut acc = 0u32;
    for bin in 0..bins {
        s.bin_start[bin] = acc;
        for p in 0..pieces {
            let c = &mut s.coarse[p * bins + bin];
            (*c, acc) = (acc, acc + *c);
        }
    }
    s.bin_start[bins] = acc;
    s.by_bin.resize(n, 0);
    let by_bin = SharedMut(s.by_bin.as_mut_ptr());
    team.run(|p| {
        // SAFETY: piece p's row is this call's only; the offsets of distinct (bin, piece) pairs
        // are disjoint stretches of `by_bin`, inside it.
        let next = unsafe { coarse.slice(p * bins..(p + 1) * bins) };
        let beads = piece_share(n, p, pieces);
        for (i, &b) in beads.clone().zip(&bucket_of[beads]) {
            let slot = &mut next[(b >> shift) as usize];
            unsafe { *by_bin.get(*slot as usize) = i as u32 };
            *slot += 1;
        }
    });
    order.resize(n, 0);
    start.resize(table + 1, 0);
    s.cursors.resize_with(pieces, Vec::new);
    let (by_bin, bin_start) = (&s.by_bin, &s.bin_start);
    let (cursors, dst, starts) = (
        SharedMut(s.cursors.as_mut_ptr()),
        SharedMut(order.as_mut_ptr()),
        SharedMut(start.as_mut_ptr()),
    );
    team.run(|p| {
        // SAFETY: piece p's cursors are this call's only.
        let cur = unsafe { cursors.get(p) };
        cur.resize(width, 0);
        for bin in piece_share(bins, p, pieces) {
            let lo = bin * width;
            let beads = &by_bin[bin_start[bin] as usize..bin_start[bin + 1] as usize];
            cur.fill(0);
            for &i in beads {
                cur[bucket_of[i as usize] as usize - lo] += 1;
            }
            // SAFETY: bin `bin`'s buckets lo..lo + width are this piece's only, inside `start`.
            let st = unsafe { starts.slice(lo..lo + width) };
            let mut acc = bin_start[bin];
            for (s, c) in st.iter_mut().zip(cur.iter_mut()) {
                *s = acc;
                (*c, acc) = (acc, acc + *c);
            }
            for &i in beads {
                let c = &mut cur[bucket_of[i as usize] as usize - lo];
                // SAFETY: the bin's beads go to its own stretch of `order`, one slot each.
                unsafe { *dst.get(*c as usize) = i };
                *c += 1;
            }
        }
    });
    start[table] = n as u32;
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
            sort: BucketSort::default(),
            sorted_x: [Vec::new(), Vec::new(), Vec::new()],
            chunk_lists: Vec::new(),
            chunk_sums: Vec::new(),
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
        sort_by_bucket(
            &self.bucket_of,
            table,
            &mut self.sort,
            &mut self.order,
            &mut self.bucket_start,
        );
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
        // Each bead's list length at start[i + 1], written as its chunk finds it.
        self.start.resize(n + 1, 0);
        self.start[0] = 0;
        let starts = SharedMut(self.start.as_mut_ptr());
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
            for (k, &cnt) in counts.iter().enumerate() {
                // SAFETY: `order` is a permutation: each bead's entry is written once.
                unsafe { *starts.get(order[lo + k] as usize + 1) = cnt };
            }
        });
        let chunks = &self.chunk_lists;

        // Lists in bead order: each bead's start (a prefix sum, chunk by chunk of beads), then
        // every chunk copies its lists in place.
        self.chunk_sums.resize(nchunks, 0);
        let beads_of = |c: usize| {
            let r = chunk(c, n);
            r.start + 1..r.end + 1
        };
        // SAFETY: the starts are only read in this sweep.
        team_map(&mut self.chunk_sums, |c| {
            unsafe { starts.slice(beads_of(c)) }.iter().sum()
        });
        let mut acc = 0u32;
        for s in &mut self.chunk_sums {
            (*s, acc) = (acc, acc + *s);
        }
        let sums = &self.chunk_sums;
        team_chunks(nchunks, |c| {
            let mut acc = sums[c];
            // SAFETY: chunk c's entries are this call's only.
            for s in unsafe { starts.slice(beads_of(c)) } {
                acc += *s;
                *s = acc;
            }
        });
        // Every entry is overwritten below: only a longer list is extended (zeroed).
        let total = self.start[n] as usize;
        if self.list.len() > total {
            self.list.truncate(total);
        } else {
            self.list.resize(total, 0);
        }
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
            + self.sort.bytes()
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

    /// The parallel counting sort is the stable sort by bucket, on any number of threads, for
    /// tables of one coarse bin and of many, empty buckets and crowded ones included.
    #[test]
    fn bucket_sort_is_the_stable_sort() {
        let mut seed = 99u64;
        let mut rnd = |m: u64| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) % m
        };
        for (n, table) in [
            (0, 16),
            (1, 16),
            (37, 64),
            (3000, 1024),
            (5000, 1 << 14),
            (20000, 1 << 16),
        ] {
            // Half the beads in a few crowded buckets, the rest anywhere.
            let bucket_of: Vec<u32> = (0..n)
                .map(|i| if i % 2 == 0 { rnd(table as u64) } else { rnd(5) * 7 } as u32)
                .collect();
            let mut want: Vec<u32> = (0..n as u32).collect();
            want.sort_by_key(|&i| bucket_of[i as usize]);
            let want_start: Vec<u32> = (0..=table)
                .map(|b| bucket_of.iter().filter(|&&k| (k as usize) < b).count() as u32)
                .collect();
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let (order, start) = pool.install(|| {
                    let (mut s, mut order, mut start) = (BucketSort::default(), vec![], vec![]);
                    // Twice: the kept scratch of the first call must not leak into the second.
                    sort_by_bucket(&bucket_of, table, &mut s, &mut order, &mut start);
                    sort_by_bucket(&bucket_of, table, &mut s, &mut order, &mut start);
                    (order, start)
                });
                assert_eq!(order, want, "n {n}, table {table}, {threads} threads");
                assert_eq!(start, want_start, "n {n}, table {table}, {threads} threads");
            }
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
