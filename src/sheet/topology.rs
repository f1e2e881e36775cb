//! Bonds, triangles and hinges of the lattice, plus the index structures the force loops use.
//!
//! A hinge is a pair of triangles sharing an edge, stored as beads (a, b, c, d): b–c is the
//! shared edge, triangle (a, b, c) and triangle (d, c, b) are both counter-clockwise in the flat
//! sheet. Hinges and triangles are grouped into [`Blocks`]: strips of lattice rows in two
//! classes, such that no two blocks of a class share a bead. A class's blocks run in parallel,
//! each block's items in order, scattering forces without atomics; every bead then receives its
//! forces in the same order whatever the thread count. Beads are numbered row by row, so a block
//! is a contiguous stretch of memory and the scatter sweeps the arrays once per class.

use std::ops::Range;

/// Beads (a, b, c, d) of one hinge; b–c is the shared edge.
pub type Hinge = [u32; 4];

/// Hinges of one lattice direction along one row, whose four beads advance together: hinge
/// `first + k·stride` (k < `len`) has beads `beads[r] + k`. The bonded loop reads and writes
/// eight such hinges' beads as contiguous memory instead of gathering them one by one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HingeRun {
    pub first: u32,
    pub stride: u32,
    pub len: u32,
    pub beads: [u32; 4],
}

impl HingeRun {
    /// Index of the k-th hinge of the run.
    #[inline(always)]
    pub fn hinge(&self, k: u32) -> usize {
        (self.first + k * self.stride) as usize
    }
}

#[derive(Debug, Clone)]
pub struct Topology {
    /// Nearest-neighbour pairs (i < j).
    pub bonds: Vec<[u32; 2]>,
    /// Counter-clockwise triangles of the flat sheet, in block order.
    pub triangles: Vec<[u32; 3]>,
    /// The blocks of `triangles`.
    pub triangle_blocks: Blocks,
    /// Hinges, in block order.
    pub hinges: Vec<Hinge>,
    /// The blocks of `hinges`.
    pub hinge_blocks: Blocks,
    /// Per class, the prefix sums of its blocks' hinge counts (`[c][k]`: the hinges of blocks
    /// 0..k), by which a sweep divides a class's blocks between threads.
    pub hinge_block_prefix: [Vec<u64>; 2],
    /// The order in which the bonded loop visits the hinges: each block of `hinge_blocks` as
    /// runs (see [`HingeRun`]; a hinge in no run of two or more is a run of one), in the order
    /// of their first bead b, so that a block still sweeps memory once.
    pub hinge_runs: Vec<HingeRun>,
    /// The runs of each block: `hinge_run_blocks.classes[c][k]` indexes `hinge_runs` for block
    /// `hinge_blocks.classes[c][k]`.
    pub hinge_run_blocks: Blocks,
    /// Per hinge, which of its triangles the fused bonded loop evaluates there (each triangle at
    /// its first hinge in hinge order): bit 0 triangle (a, b, c), bit 1 triangle (d, c, b).
    pub hinge_owns: Vec<u8>,
    /// Bonds that are no hinge's shared edge (the rim): every other bond is exactly one hinge's.
    pub rim_bonds: Vec<[u32; 2]>,
    /// Triangles in no hinge (an isolated rim triangle).
    pub lone_triangles: Vec<[u32; 3]>,
    /// CSR adjacency: bonded neighbours of bead i are `adj[adj_start[i]..adj_start[i+1]]`, sorted.
    pub adj_start: Vec<u32>,
    pub adj: Vec<u32>,
}

impl Topology {
    /// Topology of the sites with lattice coordinates `ij` (as produced by `disc_sites`).
    ///
    /// Built with flat arrays and sorts only (no maps of small vectors), so that building the
    /// sheet never needs more memory than running it: about 100 bytes per bead at the peak.
    pub fn from_lattice(ij: &[(i32, i32)]) -> Self {
        let n = ij.len();
        // Dense index over the sites' bounding box (a disc fills π/4 of it).
        let (imin, imax, jmin, jmax) = ij.iter().fold(
            (i32::MAX, i32::MIN, i32::MAX, i32::MIN),
            |(a, b, c, d), &(i, j)| (a.min(i), b.max(i), c.min(j), d.max(j)),
        );
        let width = (imax - imin + 1).max(0) as usize;
        let height = (jmax - jmin + 1).max(0) as usize;
        let mut grid = vec![u32::MAX; width * height];
        for (k, &(i, j)) in ij.iter().enumerate() {
            grid[(j - jmin) as usize * width + (i - imin) as usize] = k as u32;
        }
        let at = |i: i32, j: i32| {
            if i < imin || i > imax || j < jmin || j > jmax {
                return None;
            }
            let k = grid[(j - jmin) as usize * width + (i - imin) as usize];
            (k != u32::MAX).then_some(k)
        };

        let mut bonds = Vec::with_capacity(3 * n);
        let mut triangles = Vec::with_capacity(2 * n);
        for &(i, j) in ij {
            let s = at(i, j).expect("every site is in the grid");
            for (di, dj) in [(1, 0), (0, 1), (-1, 1)] {
                if let Some(t) = at(i + di, j + dj) {
                    bonds.push([s.min(t), s.max(t)]);
                }
            }
            // The two triangles whose lowest-left vertex is this site, counter-clockwise:
            // up (i,j),(i+1,j),(i,j+1) and down (i,j),(i,j+1),(i−1,j+1).
            if let (Some(b), Some(c)) = (at(i + 1, j), at(i, j + 1)) {
                triangles.push([s, b, c]);
            }
            if let (Some(b), Some(c)) = (at(i, j + 1), at(i - 1, j + 1)) {
                triangles.push([s, b, c]);
            }
        }
        drop(grid);
        bonds.sort_unstable();

        // The directed edges of every counter-clockwise triangle, sorted by undirected edge and
        // then by triangle: an edge of two triangles is a hinge, (b, c, a) from the first.
        let edge_key = |p: u32, q: u32| (u64::from(p.min(q)) << 32) | u64::from(p.max(q));
        let mut edges: Vec<(u64, u32, u8)> = Vec::with_capacity(3 * triangles.len());
        for (t, tri) in triangles.iter().enumerate() {
            for k in 0..3 {
                edges.push((edge_key(tri[k], tri[(k + 1) % 3]), t as u32, k as u8));
            }
        }
        edges.sort_unstable();
        // Each hinge with its two triangles (indices into `triangles`), in edge order.
        let mut raw_hinges: Vec<(Hinge, [u32; 2])> = Vec::with_capacity(edges.len() / 2);
        for group in edges.chunk_by(|e, f| e.0 == f.0) {
            if let [(_, t1, k1), (_, t2, k2)] = *group {
                let (u, v) = (triangles[t1 as usize], triangles[t2 as usize]);
                let k1 = k1 as usize;
                let (b, c, a) = (u[k1], u[(k1 + 1) % 3], u[(k1 + 2) % 3]);
                let d = v[(k2 as usize + 2) % 3];
                raw_hinges.push(([a, b, c, d], [t1, t2]));
            }
        }
        drop(edges);
        let rows: Vec<i32> = ij.iter().map(|&(_, j)| j).collect();
        let (hinges, hinge_blocks) = strip_blocks(raw_hinges, |h| &h.0, &rows);
        let (hinge_runs, hinge_run_blocks) = find_runs(&hinges, &hinge_blocks);
        let numbered = triangles.iter().enumerate().map(|(t, &x)| (x, t as u32));
        let (triangles, triangle_blocks) = strip_blocks(numbered.collect(), |t| &t.0, &rows);
        // Each triangle is evaluated at its first hinge in hinge order.
        let mut owned = vec![false; triangles.len()];
        let mut own = |t: u32| !std::mem::replace(&mut owned[t as usize], true);
        let hinge_owns: Vec<u8> = hinges
            .iter()
            .map(|&(_, [t1, t2])| u8::from(own(t1)) | (u8::from(own(t2)) << 1))
            .collect();
        let lone_triangles = triangles
            .iter()
            .filter(|t| !owned[t.1 as usize])
            .map(|t| t.0)
            .collect();
        let mut hinge_edges: Vec<[u32; 2]> = hinges
            .iter()
            .map(|(h, _)| [h[1].min(h[2]), h[1].max(h[2])])
            .collect();
        hinge_edges.sort_unstable();
        let rim_bonds = bonds
            .iter()
            .filter(|b| hinge_edges.binary_search(b).is_err())
            .copied()
            .collect();
        drop(hinge_edges);

        // CSR adjacency by counting, each bead's neighbours sorted.
        let mut adj_start = vec![0u32; n + 1];
        for &[i, j] in &bonds {
            adj_start[i as usize + 1] += 1;
            adj_start[j as usize + 1] += 1;
        }
        for i in 0..n {
            adj_start[i + 1] += adj_start[i];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![0u32; 2 * bonds.len()];
        for &[i, j] in &bonds {
            adj[fill[i as usize] as usize] = j;
            fill[i as usize] += 1;
            adj[fill[j as usize] as usize] = i;
            fill[j as usize] += 1;
        }
        for i in 0..n {
            adj[adj_start[i] as usize..adj_start[i + 1] as usize].sort_unstable();
        }
        Topology {
            hinge_owns,
            rim_bonds,
            lone_triangles,
            bonds,
            triangles: triangles.into_iter().map(|t| t.0).collect(),
            triangle_blocks,
            hinges: hinges.into_iter().map(|h| h.0).collect(),
            hinge_block_prefix: hinge_blocks.prefix_counts(),
            hinge_blocks,
            hinge_runs,
            hinge_run_blocks,
            adj_start,
            adj,
        }
    }

    /// This topology with hinge `h` as its only hinge (owning no triangle), in one block: what
    /// a test of one hinge's force needs, with every index structure consistent.
    #[allow(clippy::single_range_in_vec_init)] // one block, holding hinge 0
    pub fn with_only_hinge(&self, h: usize) -> Topology {
        let hinge = self.hinges[h];
        Topology {
            hinges: vec![hinge],
            hinge_blocks: Blocks {
                classes: [vec![0..1], Vec::new()],
            },
            hinge_block_prefix: [vec![0, 1], vec![0]],
            hinge_runs: vec![HingeRun {
                first: 0,
                stride: 1,
                len: 1,
                beads: hinge,
            }],
            hinge_run_blocks: Blocks {
                classes: [vec![0..1], Vec::new()],
            },
            hinge_owns: vec![0],
            ..self.clone()
        }
    }

    /// Bonded neighbours of bead i.
    #[inline(always)]
    pub fn bonded(&self, i: usize) -> &[u32] {
        &self.adj[self.adj_start[i] as usize..self.adj_start[i + 1] as usize]
    }

    /// Whether beads i and j share a bond.
    #[inline(always)]
    pub fn is_bonded(&self, i: usize, j: u32) -> bool {
        self.bonded(i).contains(&j)
    }
}

/// Rows per strip. A hinge spans three lattice rows, so strips of W ≥ 2 rows that are two apart
/// share no bead. W = 2 gives the paper's sheet ≈ 75 strips of ≈ 1500 hinges: on two threads the
/// last block of a class leaves half the time idle that W = 4's blocks did (the R0 = 130 state at
/// D1 = 0.3: 1 → 2 threads 1.76 → 1.84 in the best of three, 2026-12-13), while the hinge runs,
/// which go along rows, stay as long.
const STRIP_ROWS: i32 = 2;

/// Index ranges of items (hinges or triangles) in two classes; no bead belongs to two blocks of
/// one class, so a class's blocks may run in parallel.
#[derive(Debug, Clone, Default)]
pub struct Blocks {
    pub classes: [Vec<Range<usize>>; 2],
}

impl Blocks {
    pub fn count(&self) -> usize {
        self.classes[0].len() + self.classes[1].len()
    }

    /// Per class, the prefix sums of the blocks' lengths (`[c][k]`: the items of blocks 0..k).
    pub fn prefix_counts(&self) -> [Vec<u64>; 2] {
        self.classes.clone().map(|class| {
            std::iter::once(0)
                .chain(class.iter().scan(0u64, |sum, b| {
                    *sum += b.len() as u64;
                    Some(*sum)
                }))
                .collect()
        })
    }
}

/// Splits every block of `hinges` into runs (see [`HingeRun`]): the hinges of a block with the
/// same bead offsets (a − b, c − b, d − b), that is of one lattice direction between the same
/// rows, taken by increasing b, form a run while b grows by one and the hinge index by a constant
/// stride.
fn find_runs<T>(hinges: &[(Hinge, T)], blocks: &Blocks) -> (Vec<HingeRun>, Blocks) {
    let mut runs = Vec::new();
    let mut run_blocks = Blocks::default();
    for (class, ranges) in blocks.classes.iter().enumerate() {
        for r in ranges {
            let offset = |h: &Hinge, k: usize| i64::from(h[k]) - i64::from(h[1]);
            let mut items: Vec<([i64; 3], u32, u32)> = r
                .clone()
                .map(|i| {
                    let h = &hinges[i].0;
                    ([offset(h, 0), offset(h, 2), offset(h, 3)], h[1], i as u32)
                })
                .collect();
            items.sort_unstable();
            let start = runs.len();
            let mut k = 0;
            while k < items.len() {
                let (sig, b, first) = items[k];
                let mut len = 1;
                let mut stride = 1;
                while let Some(&(s, bn, hn)) = items.get(k + len) {
                    let step = i64::from(hn) - i64::from(first);
                    let fits = s == sig
                        && bn == b + len as u32
                        && step > 0
                        && (len > 1 && step == i64::from(stride) * len as i64
                            || len == 1 && step <= i64::from(u32::MAX));
                    if !fits {
                        break;
                    }
                    if len == 1 {
                        stride = step as u32;
                    }
                    len += 1;
                }
                let h = &hinges[first as usize].0;
                runs.push(HingeRun {
                    first,
                    stride,
                    len: len as u32,
                    beads: *h,
                });
                k += len;
            }
            runs[start..].sort_unstable_by_key(|run| (run.beads[1], run.first));
            run_blocks.classes[class].push(start..runs.len());
        }
    }
    (runs, run_blocks)
}

/// Groups `items` (whose beads `beads` gives) by the strip of their lowest row, stable within a
/// strip, and puts even strips in class 0, odd strips in class 1.
fn strip_blocks<T>(
    mut items: Vec<T>,
    beads: impl Fn(&T) -> &[u32],
    rows: &[i32],
) -> (Vec<T>, Blocks) {
    let base = rows.iter().copied().min().unwrap_or(0);
    let strip = |t: &T| {
        let lowest = beads(t)
            .iter()
            .map(|&b| rows[b as usize])
            .min()
            .unwrap_or(0);
        ((lowest - base) / STRIP_ROWS) as usize
    };
    items.sort_by_key(|t| strip(t));
    let mut blocks = Blocks::default();
    let mut start = 0;
    while start < items.len() {
        let s = strip(&items[start]);
        let end = start + items[start..].iter().take_while(|t| strip(t) == s).count();
        blocks.classes[s % 2].push(start..end);
        start = end;
    }
    (items, blocks)
}

#[cfg(test)]
mod tests {
    use crate::sheet::Sheet;

    use super::Blocks;

    /// No bead in two blocks of one class; every item in exactly one block.
    fn conflict_free<const K: usize>(items: &[[u32; K]], blocks: &Blocks) {
        let mut covered = vec![0; items.len()];
        for class in &blocks.classes {
            let mut owner = std::collections::HashMap::new();
            for (k, r) in class.iter().enumerate() {
                for (i, h) in items[r.clone()].iter().enumerate() {
                    covered[r.start + i] += 1;
                    for &b in h {
                        assert_eq!(
                            *owner.entry(b).or_insert(k),
                            k,
                            "bead {b} in two blocks of a class"
                        );
                    }
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
    }

    /// The fused bonded loop sees every bond once (as a hinge edge or a rim bond) and every
    /// triangle once (owned by one hinge, or lone).
    #[test]
    fn fused_loop_covers_every_bond_and_triangle_once() {
        let s = Sheet::disc(9.5);
        let t = &s.topology;
        let mut bonds: Vec<[u32; 2]> = t
            .hinges
            .iter()
            .map(|h| [h[1].min(h[2]), h[1].max(h[2])])
            .chain(t.rim_bonds.iter().copied())
            .collect();
        bonds.sort_unstable();
        assert_eq!(bonds, t.bonds);
        let key = |mut x: [u32; 3]| {
            x.sort_unstable();
            x
        };
        let mut tris: Vec<[u32; 3]> = Vec::new();
        for (h, &[a, b, c, d]) in t.hinges.iter().enumerate() {
            if t.hinge_owns[h] & 1 != 0 {
                tris.push(key([a, b, c]));
            }
            if t.hinge_owns[h] & 2 != 0 {
                tris.push(key([d, c, b]));
            }
        }
        tris.extend(t.lone_triangles.iter().map(|&x| key(x)));
        tris.sort_unstable();
        let mut all: Vec<[u32; 3]> = t.triangles.iter().map(|&x| key(x)).collect();
        all.sort_unstable();
        assert_eq!(tris, all);
        assert!(!t.rim_bonds.is_empty());
    }

    /// The runs of each block list exactly the block's hinges, with the beads the hinges have,
    /// and at the paper's size almost every hinge sits in a run of eight or more.
    #[test]
    fn hinge_runs_cover_each_block_exactly() {
        for r in [1.0, 2.5, 9.5, 30.9] {
            let s = Sheet::disc(r);
            let t = &s.topology;
            for (c, class) in t.hinge_blocks.classes.iter().enumerate() {
                assert_eq!(class.len(), t.hinge_run_blocks.classes[c].len());
                for (block, runs) in class.iter().zip(&t.hinge_run_blocks.classes[c]) {
                    let mut seen = Vec::new();
                    for run in &t.hinge_runs[runs.clone()] {
                        assert!(run.len >= 1);
                        for k in 0..run.len {
                            let h = run.hinge(k);
                            assert_eq!(t.hinges[h], run.beads.map(|b| b + k));
                            seen.push(h);
                        }
                    }
                    seen.sort_unstable();
                    assert_eq!(seen, block.clone().collect::<Vec<_>>());
                }
            }
        }
        let s = Sheet::disc(130.9);
        let t = &s.topology;
        let long: usize = t.hinge_runs.iter().map(|r| (r.len as usize / 8) * 8).sum();
        let share = long as f64 / t.hinges.len() as f64;
        assert!(share > 0.9, "{share} of the hinges in chunks of eight");
    }

    #[test]
    fn blocks_are_conflict_free_and_cover_all() {
        for r in [2.5, 8.5, 30.9] {
            let s = Sheet::disc(r);
            let t = &s.topology;
            conflict_free(&t.hinges, &t.hinge_blocks);
            conflict_free(&t.triangles, &t.triangle_blocks);
            if r > 8.0 {
                assert!(
                    t.hinge_blocks.classes.iter().all(|c| c.len() >= 2),
                    "both classes parallel"
                );
            }
        }
    }

    #[test]
    fn hinge_wings_lie_on_opposite_sides_of_the_edge() {
        let s = Sheet::disc(6.5);
        for h in &s.topology.hinges {
            let [a, b, c, d] = h.map(|k| s.flat[k as usize]);
            let e = c - b;
            let sa = e.x * (a - b).y - e.y * (a - b).x;
            let sd = e.x * (d - b).y - e.y * (d - b).x;
            assert!(sa * sd < 0.0);
            assert!((b.distance(c) - 1.0).abs() < 1e-12);
        }
    }
}
