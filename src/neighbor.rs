//! Verlet neighbour lists built from a hashed cell grid, O(N) in time and memory.
//!
//! Cells have edge `cutoff + skin`. Instead of a dense grid over the wall sphere (whose size
//! grows as R³ while a flat sheet fills only a plane), cell coordinates are hashed into a table
//! of about 2N buckets: distinct cells sharing a bucket only add candidates that the distance
//! test rejects. Each bead's list is sorted by neighbour index, so the order of the force sum,
//! and therefore every bit of the result, does not depend on when the list was last rebuilt: a
//! run resumed from a checkpoint rebuilds its list at a different step and still reproduces the
//! uninterrupted run exactly.

use crate::sheet::Topology;
use crate::Vec3;
use rayon::prelude::*;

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
    /// Number of builds so far.
    pub builds: u64,
}

#[inline(always)]
fn cell_of(x: Vec3, inv: f64) -> [i64; 3] {
    [
        (x.x * inv).floor() as i64,
        (x.y * inv).floor() as i64,
        (x.z * inv).floor() as i64,
    ]
}

#[inline(always)]
fn bucket(c: [i64; 3], mask: u64) -> usize {
    let h = (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
    ((h ^ (h >> 29)) & mask) as usize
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
            builds: 0,
        }
    }

    /// Neighbours of bead i, sorted by index.
    #[inline(always)]
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.list[self.start[i] as usize..self.start[i + 1] as usize]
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
        let lim = 0.25 * self.skin * self.skin;
        let xr = &self.x_ref;
        crate::par::par_max(x.len(), |i| (x[i] - xr[i]).length_squared()) > lim
    }

    /// Rebuilds if needed; returns whether it did.
    pub fn update(&mut self, topo: &Topology, x: &[Vec3]) -> bool {
        if self.needs_rebuild(x) {
            self.build(topo, x);
            true
        } else {
            false
        }
    }

    pub fn build(&mut self, topo: &Topology, x: &[Vec3]) {
        let n = x.len();
        let reach = self.cutoff + self.skin;
        let inv = 1.0 / reach;
        let table = (2 * n).next_power_of_two().max(16);
        let mask = (table - 1) as u64;

        // Counting sort of beads by bucket.
        self.bucket_of.resize(n, 0);
        self.bucket_of
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, b)| *b = bucket(cell_of(x[i], inv), mask) as u32);
        self.bucket_start.clear();
        self.bucket_start.resize(table + 1, 0);
        for &b in &self.bucket_of {
            self.bucket_start[b as usize + 1] += 1;
        }
        for k in 0..table {
            self.bucket_start[k + 1] += self.bucket_start[k];
        }
        self.order.resize(n, 0);
        let mut fill = self.bucket_start.clone();
        for (i, &b) in self.bucket_of.iter().enumerate() {
            self.order[fill[b as usize] as usize] = i as u32;
            fill[b as usize] += 1;
        }

        let reach2 = reach * reach;
        let (bstart, order) = (&self.bucket_start, &self.order);
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(crate::par::CHUNK))
            .into_par_iter()
            .map(|c| {
                let lo = c * crate::par::CHUNK;
                let hi = (lo + crate::par::CHUNK).min(n);
                let mut counts = Vec::with_capacity(hi - lo);
                let mut out = Vec::with_capacity((hi - lo) * 12);
                let mut seen = [usize::MAX; 27];
                for i in lo..hi {
                    let xi = x[i];
                    let ci = cell_of(xi, inv);
                    let before = out.len();
                    let mut nseen = 0;
                    for dx in -1..=1 {
                        for dy in -1..=1 {
                            for dz in -1..=1 {
                                let b = bucket([ci[0] + dx, ci[1] + dy, ci[2] + dz], mask);
                                // Two neighbouring cells may share a bucket: visit it once.
                                if seen[..nseen].contains(&b) {
                                    continue;
                                }
                                seen[nseen] = b;
                                nseen += 1;
                                for &j in &order[bstart[b] as usize..bstart[b + 1] as usize] {
                                    if j as usize != i
                                        && (x[j as usize] - xi).length_squared() < reach2
                                        && !topo.is_bonded(i, j)
                                    {
                                        out.push(j);
                                    }
                                }
                            }
                        }
                    }
                    out[before..].sort_unstable();
                    counts.push((out.len() - before) as u32);
                }
                (counts, out)
            })
            .collect();

        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        self.list.clear();
        let mut acc = 0u32;
        for (counts, out) in &chunks {
            for &c in counts {
                acc += c;
                self.start.push(acc);
            }
            self.list.extend_from_slice(out);
        }
        self.x_ref.clear();
        self.x_ref.extend_from_slice(x);
        self.builds += 1;
    }

    /// Bytes held, for memory estimates.
    pub fn bytes(&self) -> usize {
        self.x_ref.capacity() * 24
            + (self.start.capacity() + self.list.capacity()) * 4
            + (self.bucket_of.capacity() + self.bucket_start.capacity() + self.order.capacity()) * 4
    }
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
}
