//! Watershed of the curvature field on the triangle graph, seeded from its h-minima.
//!
//! **Markers.** The triangles are flooded in order of rising field (ties by reference centroid)
//! with a union–find: a triangle with no flooded neighbour starts a basin at its value; one that
//! touches several basins joins them, and each basin but the one with the lowest minimum dies
//! there. A basin's *depth* is the level at which it died minus its minimum. Basins at least
//! `h` deep (and the deepest one, which never dies) are the markers: the regional minima of the
//! field after an h-minima transform, the standard cure for the over-segmentation that every
//! small dip of a noisy field would cause.
//!
//! **Flood.** From each marker's minimum, a priority flood (Meyer's algorithm): the queue holds
//! triangles keyed by (field, reference centroid); a triangle takes the label of the flood that
//! reaches it first. The result is a partition of the sheet into basins (facets-to-be) whose
//! boundaries follow the crests of the field: the ridges.

use super::mesh::{cmp_key, find_root, Dual};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    fn find(&mut self, i: u32) -> u32 {
        find_root(&mut self.parent, i)
    }
}

/// The triangles in flooding order: rising field, ties by reference centroid.
fn order(dual: &Dual, f: &[f64]) -> Vec<u32> {
    let mut o: Vec<u32> = (0..f.len() as u32).collect();
    o.sort_unstable_by(|&a, &b| {
        cmp_key(
            (f[a as usize], dual.centroid[a as usize]),
            (f[b as usize], dual.centroid[b as usize]),
        )
    });
    o
}

/// The minimum triangle of every basin at least `h` deep (the deepest basin included), in
/// flooding order.
pub fn h_minima(dual: &Dual, f: &[f64], h: f64) -> Vec<u32> {
    let n = f.len();
    let order = order(dual, f);
    let mut rank = vec![0u32; n];
    for (r, &t) in order.iter().enumerate() {
        rank[t as usize] = r as u32;
    }
    let mut uf = UnionFind {
        parent: (0..n as u32).collect(),
    };
    let mut done = vec![false; n];
    // Per root: the rank of its basin's minimum (the root itself is that minimum).
    let mut markers = Vec::new();
    let mut roots = Vec::with_capacity(3);
    for &t in &order {
        roots.clear();
        for &hg in dual.hinges_of(t as usize) {
            let u = dual.across(hg, t);
            if done[u as usize] {
                let r = uf.find(u);
                if !roots.contains(&r) {
                    roots.push(r);
                }
            }
        }
        done[t as usize] = true;
        if roots.is_empty() {
            continue; // t starts a basin and is its own root
        }
        // The survivor is the basin whose minimum came first; the others die at level f[t].
        roots.sort_unstable_by_key(|&r| rank[r as usize]);
        let survivor = roots[0];
        for &r in &roots[1..] {
            if f[t as usize] - f[r as usize] >= h {
                markers.push(r);
            }
            uf.parent[r as usize] = survivor;
        }
        uf.parent[t as usize] = survivor;
    }
    // The basins never merged into an earlier one: the global minimum of each connected part.
    for &t in &order {
        if uf.parent[t as usize] == t {
            markers.push(t);
        }
    }
    markers.sort_unstable_by_key(|&r| rank[r as usize]);
    markers
}

#[derive(PartialEq)]
struct Item {
    f: f64,
    c: [f64; 2],
    t: u32,
}
impl Eq for Item {}
impl Ord for Item {
    fn cmp(&self, o: &Self) -> Ordering {
        // BinaryHeap is a max-heap: the lowest key first.
        cmp_key((o.f, o.c), (self.f, self.c))
    }
}
impl PartialOrd for Item {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Labels 0… per triangle: the basin of the flood from `markers[k]` gets label k.
pub fn flood(dual: &Dual, f: &[f64], markers: &[u32]) -> Vec<u32> {
    const NONE: u32 = u32::MAX;
    let n = f.len();
    let mut label = vec![NONE; n];
    let mut heap = BinaryHeap::new();
    for (k, &m) in markers.iter().enumerate() {
        label[m as usize] = k as u32;
        heap.push(Item {
            f: f[m as usize],
            c: dual.centroid[m as usize],
            t: m,
        });
    }
    while let Some(Item { t, .. }) = heap.pop() {
        let l = label[t as usize];
        for &h in dual.hinges_of(t as usize) {
            let u = dual.across(h, t);
            if label[u as usize] == NONE {
                label[u as usize] = l;
                heap.push(Item {
                    f: f[u as usize],
                    c: dual.centroid[u as usize],
                    t: u,
                });
            }
        }
    }
    label
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::ridges::mesh::Mesh;
    use crate::sheet::Sheet;

    fn dual_of(sheet: &Sheet) -> Dual {
        Dual::new(&Mesh::of(sheet)).unwrap()
    }

    #[test]
    fn two_valleys_make_two_basins_split_at_the_crest() {
        let sheet = Sheet::disc(12.5);
        let dual = dual_of(&sheet);
        // Two valleys at x = ±6 separated by a crest at x = 0 of height 1; a shallow dip (depth
        // 0.05) on the left valley's flank.
        let f: Vec<f64> = dual
            .centroid
            .iter()
            .map(|c| {
                let x = c[0];
                let base = 1.0 - ((x.abs() - 6.0) / 6.0).powi(2).min(1.0);
                let dip = if (x + 9.0).abs() < 1.0 && c[1].abs() < 1.0 {
                    -0.05
                } else {
                    0.0
                };
                (1.0 - base) + dip
            })
            .collect();
        let m = h_minima(&dual, &f, 0.2);
        assert_eq!(
            m.len(),
            2,
            "the 0.05 dip is shallower than h and makes no basin"
        );
        let all = h_minima(&dual, &f, 0.0);
        assert!(all.len() > 2, "with h = 0 the dip is a basin of its own");
        let label = flood(&dual, &f, &m);
        for (t, c) in dual.centroid.iter().enumerate() {
            if c[0].abs() > 0.6 {
                let left = label[m[0] as usize] == label[t];
                let same_side = (dual.centroid[m[0] as usize][0] < 0.0) == (c[0] < 0.0);
                assert_eq!(left, same_side, "triangle at {c:?}");
            }
        }
    }
}
