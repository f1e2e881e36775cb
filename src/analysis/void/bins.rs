//! Points binned for the steps' searches: by the voxel offsets along one axis that their balls
//! reach (`Bins`: the beads per z slab in the marking of step 2, the corner balls per plane in
//! step 4) and in cubic cells (`CellList`: the neighbours of step 3b, the beads near the wall of
//! step 4b).

use super::grid::{fast_floor, offset_range, Span};
use crate::Vec3;

/// Points binned by the voxel offsets along one axis (within `span`) that their balls of radius
/// `r` reach: for offset d, `get(d)` lists the points with |p_axis − d·v| < r.
pub(super) struct Bins {
    span: Span,
    start: Vec<u32>,
    idx: Vec<u32>,
}

impl Bins {
    pub(super) fn new(points: &[Vec3], axis: usize, span: Span, r: f64, v: f64) -> Self {
        let range = |p: &Vec3| offset_range(p[axis], r, v, span);
        let mut start = vec![0u32; span.len() + 1];
        for p in points {
            let (lo, hi) = range(p);
            for d in lo..=hi {
                start[(d - span.lo) as usize + 1] += 1;
            }
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut idx = vec![0u32; *start.last().unwrap() as usize];
        for (k, p) in points.iter().enumerate() {
            let (lo, hi) = range(p);
            for d in lo..=hi {
                let b = (d - span.lo) as usize;
                idx[fill[b] as usize] = k as u32;
                fill[b] += 1;
            }
        }
        Bins { span, start, idx }
    }

    pub(super) fn get(&self, d: i64) -> &[u32] {
        if !self.span.contains(d) {
            return &[];
        }
        let b = (d - self.span.lo) as usize;
        &self.idx[self.start[b] as usize..self.start[b + 1] as usize]
    }
}

/// Points binned in a dense grid of cubic cells of edge `edge` over their bounding box.
pub(super) struct CellList {
    lo: Vec3,
    edge: f64,
    dims: [usize; 3],
    /// Start of each cell's points in `points` (CSR), one more entry than cells.
    start: Vec<u32>,
    points: Vec<Vec3>,
    /// The index in the input of each of `points`.
    ids: Vec<u32>,
}

impl CellList {
    pub(super) fn new(pts: Vec<Vec3>, edge: f64) -> Self {
        let lo = pts
            .iter()
            .fold(Vec3::splat(f64::INFINITY), |a, p| a.min(*p));
        let hi = pts
            .iter()
            .fold(Vec3::splat(f64::NEG_INFINITY), |a, p| a.max(*p));
        if pts.is_empty() {
            return CellList {
                lo: Vec3::ZERO,
                edge,
                dims: [0; 3],
                start: vec![0],
                points: pts,
                ids: Vec::new(),
            };
        }
        let dims: [usize; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / edge) as usize + 1);
        let cell = |p: &Vec3| -> usize {
            let i: [usize; 3] =
                std::array::from_fn(|a| (((p[a] - lo[a]) / edge) as usize).min(dims[a] - 1));
            (i[2] * dims[1] + i[1]) * dims[0] + i[0]
        };
        let mut start = vec![0u32; dims.iter().product::<usize>() + 1];
        for p in &pts {
            start[cell(p) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut points = vec![Vec3::ZERO; pts.len()];
        let mut ids = vec![0u32; pts.len()];
        for (k, p) in pts.iter().enumerate() {
            let c = cell(p);
            points[fill[c] as usize] = *p;
            ids[fill[c] as usize] = k as u32;
            fill[c] += 1;
        }
        CellList {
            lo,
            edge,
            dims,
            start,
            points,
            ids,
        }
    }

    /// Whether a point lies strictly within √`r2` of `c`.
    pub(super) fn any_within(&self, c: Vec3, r2: f64) -> bool {
        self.find_within(c, r2, |_, _| true)
    }

    /// Calls `f` on the points strictly within √`r2` of `c` (with their input index) until it
    /// returns true; returns whether it did.
    pub(super) fn find_within(
        &self,
        c: Vec3,
        r2: f64,
        mut f: impl FnMut(u32, Vec3) -> bool,
    ) -> bool {
        if self.points.is_empty() {
            return false;
        }
        let r = r2.sqrt();
        let mut range = [(0usize, 0usize); 3];
        for a in 0..3 {
            let lo = (fast_floor((c[a] - r - self.lo[a]) / self.edge) as f64).max(0.0);
            let hi = (fast_floor((c[a] + r - self.lo[a]) / self.edge) as f64)
                .min(self.dims[a] as f64 - 1.0);
            if lo > hi {
                return false;
            }
            range[a] = (lo as usize, hi as usize);
        }
        for k in range[2].0..=range[2].1 {
            for j in range[1].0..=range[1].1 {
                for i in range[0].0..=range[0].1 {
                    let cell = (k * self.dims[1] + j) * self.dims[0] + i;
                    let (s, e) = (self.start[cell] as usize, self.start[cell + 1] as usize);
                    for (&p, &id) in self.points[s..e].iter().zip(&self.ids[s..e]) {
                        if p.distance_squared(c) < r2 && f(id, p) {
                            return true;
                        }
                    }
                }
            }
        }
        false
    }
}
