//! Facets from basins: basins whose common boundary is weak are merged, then basins too small
//! to be facets go to the neighbour they are most weakly parted from.
//!
//! A boundary's strength is the mean |θ| of the hinges between the two basins (the raw angles,
//! not the smoothed field). Merges go weakest first (ties by the basins' labels, which follow
//! the flooding order and so the reference lattice), and the strengths of a merged basin's
//! boundaries are the sums of its parts', so the result does not depend on the numbering.

use super::mesh::{find_root, Dual};
use std::collections::{BTreeMap, BinaryHeap};

#[derive(Clone, Copy, Default, Debug)]
struct Boundary {
    sum: f64,
    count: u32,
}

impl Boundary {
    fn mean(&self) -> f64 {
        self.sum / self.count as f64
    }
}

struct Facets {
    parent: Vec<u32>,
    size: Vec<u32>,
    adj: Vec<BTreeMap<u32, Boundary>>,
    version: Vec<u32>,
}

impl Facets {
    fn find(&mut self, i: u32) -> u32 {
        find_root(&mut self.parent, i)
    }

    /// Merges facet `a` into `b` (both roots), boundaries added up.
    fn merge(&mut self, a: u32, b: u32) {
        let (a, b) = (a.min(b), a.max(b)); // the lower label survives
        let moved = std::mem::take(&mut self.adj[b as usize]);
        for (n, s) in moved {
            self.adj[n as usize].remove(&b);
            if n == a {
                continue;
            }
            let e = self.adj[a as usize].entry(n).or_default();
            e.sum += s.sum;
            e.count += s.count;
            let e2 = self.adj[n as usize].entry(a).or_default();
            e2.sum += s.sum;
            e2.count += s.count;
        }
        self.adj[a as usize].remove(&b);
        self.parent[b as usize] = a;
        self.size[a as usize] += self.size[b as usize];
        self.version[a as usize] += 1;
        self.version[b as usize] += 1;
    }
}

#[derive(PartialEq)]
struct Candidate {
    mean: f64,
    a: u32,
    b: u32,
    va: u32,
    vb: u32,
}
impl Eq for Candidate {}
impl Ord for Candidate {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.mean
            .total_cmp(&self.mean)
            .then(o.a.cmp(&self.a))
            .then(o.b.cmp(&self.b))
    }
}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

/// Facet label per triangle (0…, in order of each facet's lowest basin label) from the basin
/// labels `basin`: boundaries with mean |θ| below `merge_angle` dissolved, then facets of fewer
/// than `min_triangles` triangles merged into their weakest-bounded neighbour. Returns the
/// labels and the number of facets.
pub fn facets(
    dual: &Dual,
    theta: &[f64],
    basin: &[u32],
    merge_angle: f64,
    min_triangles: u32,
) -> (Vec<u32>, usize) {
    let nb = basin.iter().map(|&l| l as usize + 1).max().unwrap_or(0);
    let mut fs = Facets {
        parent: (0..nb as u32).collect(),
        size: vec![0; nb],
        adj: vec![BTreeMap::new(); nb],
        version: vec![0; nb],
    };
    for &l in basin {
        fs.size[l as usize] += 1;
    }
    for (h, &[t1, t2]) in dual.hinge_triangles.iter().enumerate() {
        let (a, b) = (basin[t1 as usize], basin[t2 as usize]);
        if a != b {
            for (p, q) in [(a, b), (b, a)] {
                let e = fs.adj[p as usize].entry(q).or_default();
                e.sum += theta[h].abs();
                e.count += 1;
            }
        }
    }
    let mut heap = BinaryHeap::new();
    let push = |heap: &mut BinaryHeap<Candidate>, fs: &Facets, a: u32| {
        for (&b, s) in &fs.adj[a as usize] {
            if s.mean() < merge_angle {
                let (p, q) = (a.min(b), a.max(b));
                heap.push(Candidate {
                    mean: s.mean(),
                    a: p,
                    b: q,
                    va: fs.version[p as usize],
                    vb: fs.version[q as usize],
                });
            }
        }
    };
    for a in 0..nb as u32 {
        push(&mut heap, &fs, a);
    }
    while let Some(c) = heap.pop() {
        if fs.parent[c.a as usize] != c.a
            || fs.parent[c.b as usize] != c.b
            || fs.version[c.a as usize] != c.va
            || fs.version[c.b as usize] != c.vb
        {
            continue; // stale: one side has merged since
        }
        fs.merge(c.a, c.b);
        push(&mut heap, &fs, c.a);
    }
    // Small facets, smallest first (ties by label), into the neighbour of weakest boundary.
    loop {
        let small = (0..nb as u32)
            .filter(|&a| {
                fs.parent[a as usize] == a
                    && fs.size[a as usize] < min_triangles
                    && !fs.adj[a as usize].is_empty()
            })
            .min_by_key(|&a| (fs.size[a as usize], a));
        let Some(a) = small else { break };
        let b = fs.adj[a as usize]
            .iter()
            .min_by(|x, y| x.1.mean().total_cmp(&y.1.mean()).then(x.0.cmp(y.0)))
            .map(|(&b, _)| b)
            .unwrap();
        fs.merge(a, b);
    }
    let mut relabel = vec![u32::MAX; nb];
    let mut count = 0;
    for a in 0..nb as u32 {
        let r = fs.find(a);
        if relabel[r as usize] == u32::MAX {
            relabel[r as usize] = count;
            count += 1;
        }
    }
    let labels = basin
        .iter()
        .map(|&l| {
            let r = fs.find(l);
            relabel[r as usize]
        })
        .collect();
    (labels, count as usize)
}
