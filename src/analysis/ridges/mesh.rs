//! The sheet as the ridge analysis sees it: triangles joined by hinges (the dual graph the
//! watershed floods), each hinge's shared edge, and the reference (flat) lattice on which ridge
//! lengths are measured.
//!
//! Everything the analysis decides by position uses the reference lattice, never bead or
//! triangle indices, so that its result does not depend on how the sheet is numbered.

use crate::Vec3;

/// The sheet's topology and reference geometry, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct Mesh<'a> {
    /// Reference (flat) positions, bond length 1: where lengths are measured.
    pub flat: &'a [Vec3],
    pub triangles: &'a [[u32; 3]],
    /// Beads (a, b, c, d): b–c is the shared edge of triangles (a, b, c) and (d, c, b).
    pub hinges: &'a [[u32; 4]],
    pub bonds: &'a [[u32; 2]],
}

impl<'a> Mesh<'a> {
    /// The mesh of a crumple sheet.
    pub fn of(sheet: &'a crate::sheet::Sheet) -> Mesh<'a> {
        let t = &sheet.topology;
        Mesh {
            flat: &sheet.flat,
            triangles: &t.triangles,
            hinges: &t.hinges,
            bonds: &t.bonds,
        }
    }
}

/// The root of i in the union–find forest `parent`, halving the path on the way.
pub fn find_root(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// The dual graph and the incidences the analysis needs, built once per sheet.
#[derive(Debug, Clone)]
pub struct Dual {
    /// Per hinge, its two triangles (those holding a, b, c and d, c, b).
    pub hinge_triangles: Vec<[u32; 2]>,
    /// CSR: the hinges of triangle t are `tri_hinges[tri_start[t]..tri_start[t + 1]]` (1 to 3).
    pub tri_start: Vec<u32>,
    pub tri_hinges: Vec<u32>,
    /// CSR: the triangles holding bead i.
    pub bead_start: Vec<u32>,
    pub bead_triangles: Vec<u32>,
    /// Whether a bead lies on the sheet's rim (on an edge of only one triangle).
    pub rim_bead: Vec<bool>,
    /// Reference centroid of each triangle: the canonical tie-breaker of every ordering.
    pub centroid: Vec<[f64; 2]>,
}

fn csr(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for (k, _) in pairs.clone() {
        start[k as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut out = vec![0u32; start[n] as usize];
    for (k, v) in pairs {
        out[fill[k as usize] as usize] = v;
        fill[k as usize] += 1;
    }
    (start, out)
}

impl Dual {
    /// The incidences of `mesh`. A hinge whose triangles are not both in `mesh.triangles` is an
    /// error naming it (the topology does not belong together).
    pub fn new(mesh: &Mesh) -> Result<Dual, String> {
        let nt = mesh.triangles.len();
        let key = |mut t: [u32; 3]| {
            t.sort_unstable();
            t
        };
        let mut sorted: Vec<([u32; 3], u32)> = mesh
            .triangles
            .iter()
            .enumerate()
            .map(|(k, &t)| (key(t), k as u32))
            .collect();
        sorted.sort_unstable();
        let find = |t: [u32; 3]| {
            let k = key(t);
            sorted
                .binary_search_by(|e| e.0.cmp(&k))
                .ok()
                .map(|i| sorted[i].1)
        };
        let mut hinge_triangles = Vec::with_capacity(mesh.hinges.len());
        for (h, &[a, b, c, d]) in mesh.hinges.iter().enumerate() {
            match (find([a, b, c]), find([d, c, b])) {
                (Some(t1), Some(t2)) => hinge_triangles.push([t1, t2]),
                _ => return Err(format!("hinge {h} ({a}, {b}, {c}, {d}): its triangles are not in the sheet's triangle list")),
            }
        }
        let (tri_start, tri_hinges) = csr(
            nt,
            hinge_triangles
                .iter()
                .enumerate()
                .flat_map(|(h, t)| [(t[0], h as u32), (t[1], h as u32)]),
        );
        let n = mesh.flat.len();
        let (bead_start, bead_triangles) = csr(
            n,
            mesh.triangles
                .iter()
                .enumerate()
                .flat_map(|(k, t)| t.map(|b| (b, k as u32))),
        );
        // A rim edge belongs to one triangle: count each edge's triangles.
        let mut edges: Vec<[u32; 2]> = mesh
            .triangles
            .iter()
            .flat_map(|&[a, b, c]| [[a, b], [b, c], [c, a]])
            .map(|[p, q]| [p.min(q), p.max(q)])
            .collect();
        edges.sort_unstable();
        let mut rim_bead = vec![false; n];
        let mut i = 0;
        while i < edges.len() {
            let mut j = i + 1;
            while j < edges.len() && edges[j] == edges[i] {
                j += 1;
            }
            if j - i == 1 {
                rim_bead[edges[i][0] as usize] = true;
                rim_bead[edges[i][1] as usize] = true;
            }
            i = j;
        }
        let centroid = mesh
            .triangles
            .iter()
            .map(|t| {
                let c = t.iter().fold(Vec3::ZERO, |s, &b| s + mesh.flat[b as usize]) / 3.0;
                [c.x, c.y]
            })
            .collect();
        Ok(Dual {
            hinge_triangles,
            tri_start,
            tri_hinges,
            bead_start,
            bead_triangles,
            rim_bead,
            centroid,
        })
    }

    pub fn triangles(&self) -> usize {
        self.centroid.len()
    }

    /// The hinges of triangle t.
    pub fn hinges_of(&self, t: usize) -> &[u32] {
        &self.tri_hinges[self.tri_start[t] as usize..self.tri_start[t + 1] as usize]
    }

    /// The triangle across hinge h from triangle t.
    pub fn across(&self, h: u32, t: u32) -> u32 {
        let [a, b] = self.hinge_triangles[h as usize];
        if a == t {
            b
        } else {
            a
        }
    }

    /// The triangles holding bead i.
    pub fn triangles_of(&self, i: usize) -> &[u32] {
        &self.bead_triangles[self.bead_start[i] as usize..self.bead_start[i + 1] as usize]
    }
}

/// Total order on (value, reference point): the tie-breaker that keeps every ordering of the
/// analysis independent of numbering.
pub fn cmp_key(a: (f64, [f64; 2]), b: (f64, [f64; 2])) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0)
        .then(a.1[0].total_cmp(&b.1[0]))
        .then(a.1[1].total_cmp(&b.1[1]))
}

/// Reference midpoint of the edge p–q.
pub fn midpoint(flat: &[Vec3], p: u32, q: u32) -> [f64; 2] {
    let m = (flat[p as usize] + flat[q as usize]) * 0.5;
    [m.x, m.y]
}
