//! Bonds, triangles and hinges of the lattice, plus the index structures the force loops use.
//!
//! A hinge is a pair of triangles sharing an edge, stored as beads (a, b, c, d): b–c is the
//! shared edge, triangle (a, b, c) and triangle (d, c, b) are both counter-clockwise in the flat
//! sheet. Hinges are sorted into colours such that no two hinges of a colour share a bead, so
//! each colour can be processed in parallel, scattering forces without atomics; every bead then
//! receives its hinge forces in the same (colour) order whatever the thread count.

use std::collections::{BTreeMap, HashMap};
use std::ops::Range;

/// Beads (a, b, c, d) of one hinge; b–c is the shared edge.
pub type Hinge = [u32; 4];

#[derive(Debug, Clone)]
pub struct Topology {
    /// Nearest-neighbour pairs (i < j).
    pub bonds: Vec<[u32; 2]>,
    /// Counter-clockwise triangles of the flat sheet, grouped by colour.
    pub triangles: Vec<[u32; 3]>,
    /// Index ranges into `triangles`, one per colour; no bead appears twice within a range.
    pub triangle_colors: Vec<Range<usize>>,
    /// Hinges, grouped by colour (see [`Topology::hinge_colors`]).
    pub hinges: Vec<Hinge>,
    /// Index ranges into `hinges`, one per colour; no bead appears twice within a range.
    pub hinge_colors: Vec<Range<usize>>,
    /// CSR adjacency: bonded neighbours of bead i are `adj[adj_start[i]..adj_start[i+1]]`, sorted.
    pub adj_start: Vec<u32>,
    pub adj: Vec<u32>,
}

impl Topology {
    /// Topology of the sites with lattice coordinates `ij` (as produced by `disc_sites`).
    pub fn from_lattice(ij: &[(i32, i32)]) -> Self {
        let index: HashMap<(i32, i32), u32> =
            ij.iter().enumerate().map(|(k, &p)| (p, k as u32)).collect();
        let at = |i: i32, j: i32| index.get(&(i, j)).copied();

        let mut bonds = Vec::new();
        let mut triangles = Vec::new();
        for &(i, j) in ij {
            let s = at(i, j).unwrap();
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
        bonds.sort_unstable();

        // Directed edges of each counter-clockwise triangle, keyed by the undirected edge.
        let mut edges: BTreeMap<(u32, u32), Vec<(u32, u32, u32)>> = BTreeMap::new();
        for t in &triangles {
            for k in 0..3 {
                let (p, q, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                edges
                    .entry((p.min(q), p.max(q)))
                    .or_default()
                    .push((p, q, o));
            }
        }
        let mut raw_hinges = Vec::new();
        for list in edges.values() {
            if let [(b, c, a), (_, _, d)] = list[..] {
                raw_hinges.push([a, b, c, d]);
            }
        }
        let (hinges, hinge_colors) = color(raw_hinges, ij.len());
        let (triangles, triangle_colors) = color(triangles, ij.len());

        let n = ij.len();
        let mut nb: Vec<Vec<u32>> = vec![Vec::new(); n];
        for &[i, j] in &bonds {
            nb[i as usize].push(j);
            nb[j as usize].push(i);
        }
        let mut adj_start = Vec::with_capacity(n + 1);
        let mut adj = Vec::with_capacity(2 * bonds.len());
        adj_start.push(0);
        for list in &mut nb {
            list.sort_unstable();
            adj.extend_from_slice(list);
            adj_start.push(adj.len() as u32);
        }
        Topology {
            bonds,
            triangles,
            triangle_colors,
            hinges,
            hinge_colors,
            adj_start,
            adj,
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

/// Greedy colouring of bead tuples (hinges, triangles) so that no two tuples of one colour share
/// a bead; returns the tuples reordered by colour and the colour ranges.
fn color<const K: usize>(items: Vec<[u32; K]>, beads: usize) -> (Vec<[u32; K]>, Vec<Range<usize>>) {
    let mut used = vec![0u128; beads];
    let mut by_color: Vec<Vec<[u32; K]>> = Vec::new();
    for h in items {
        let mask = h.iter().fold(0u128, |m, &b| m | used[b as usize]);
        let c = (!mask).trailing_zeros() as usize;
        assert!(c < 128, "colouring needs more than 128 colours");
        for &b in &h {
            used[b as usize] |= 1 << c;
        }
        if by_color.len() <= c {
            by_color.resize(c + 1, Vec::new());
        }
        by_color[c].push(h);
    }
    let mut out = Vec::new();
    let mut ranges = Vec::new();
    for list in by_color {
        let start = out.len();
        out.extend(list);
        ranges.push(start..out.len());
    }
    (out, ranges)
}

#[cfg(test)]
mod tests {
    use crate::sheet::Sheet;

    fn conflict_free<const K: usize>(items: &[[u32; K]], colors: &[std::ops::Range<usize>]) {
        let mut total = 0;
        for r in colors {
            let mut seen = std::collections::HashSet::new();
            for h in &items[r.clone()] {
                for &b in h {
                    assert!(seen.insert(b), "bead {b} twice in one colour");
                }
            }
            total += r.len();
        }
        assert_eq!(total, items.len());
    }

    #[test]
    fn colours_are_conflict_free_and_cover_all() {
        let s = Sheet::disc(8.5);
        let t = &s.topology;
        conflict_free(&t.hinges, &t.hinge_colors);
        conflict_free(&t.triangles, &t.triangle_colors);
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
