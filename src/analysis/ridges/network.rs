//! The ridge network from the facets: boundary hinges chained into lines, split where the fold
//! fades, bridged where a broken ridge continues, measured on the reference lattice and in 3D.
//!
//! 1. **Chains.** Every hinge whose two triangles lie in different facets is a boundary hinge;
//!    its shared edge is a piece of a line on the lattice. Lines are walked bead to bead between
//!    *nodes*: beads where three or more facets meet, beads on the sheet's rim, and beads where
//!    the line branches. A closed line with no node starts at its bead of lowest reference
//!    position.
//! 2. **Fading.** Along a chain, each edge's |θ| is averaged over ±2 edges; edges below
//!    `ridge_angle` are weak. A chain's strong stretches are ridges; a weak stretch of at most
//!    `max_gap` lattice units between two strong ones is kept inside the ridge (a ridge that
//!    dips but goes on), a longer one ends both (each end a free *end* vertex).
//! 3. **Bridging** (what the paper did by hand): two free ends at most `max_gap` apart, each
//!    ridge pointing at the other within `max_turn` degrees, with a mean |θ| of at least
//!    `bridge_angle` over the hinges along the straight gap, are joined into one ridge; closest
//!    pairs first. Then two ridges that are the only ones at a node and continue each other
//!    within `max_turn` are joined there (a ridge that crossed a dissolved facet boundary).
//!    A line that turns by more than `kink_angle` (the tip of a d-cone) is split there.
//! 4. Ridges shorter than `min_length` are dropped.
//!
//! Lengths are those of the polyline through the ridge's end beads and the midpoints of its
//! consecutive bead pairs, smoothed by a moving average over ±2 points ([`ridge_length`]): on
//! the reference lattice (lattice units, the paper's ℓ) and in 3D.

use super::mesh::{midpoint, Dual, Mesh};
use super::RidgeOptions;
use crate::Vec3;
use serde::Serialize;
use std::collections::HashMap;

/// What a vertex of the network is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum VertexKind {
    /// Three or more facets meet (or the boundary branches).
    Junction,
    /// The ridge reaches the sheet's rim.
    Rim,
    /// The ridge fades out inside the sheet.
    End,
    /// The line turns by more than `kink_angle` (the tip of a d-cone, a bent ridge).
    Kink,
}

#[derive(Debug, Clone, Serialize)]
pub struct Vertex {
    pub id: usize,
    pub bead: u32,
    pub kind: VertexKind,
    /// Ridges ending here.
    pub degree: usize,
    /// Reference position.
    pub x: f64,
    pub y: f64,
}

/// An end of a piece of ridge: (piece, whether it is the piece's last bead).
type End = (usize, bool);

/// A ridge before measurement: its beads in order and its boundary hinges.
#[derive(Debug, Clone)]
pub struct Path {
    pub beads: Vec<u32>,
    pub hinges: Vec<u32>,
}

/// One ridge, measured.
#[derive(Debug, Clone)]
pub struct Ridge {
    pub id: usize,
    pub beads: Vec<u32>,
    pub hinges: Vec<u32>,
    /// Length on the reference lattice (lattice units) and in 3D.
    pub length: f64,
    pub length_3d: f64,
    pub mean_angle_deg: f64,
    pub max_angle_deg: f64,
    pub vertex_a: usize,
    pub vertex_b: usize,
    /// Energies over the ridge's band (filled by the energy step).
    pub e_bend: f64,
    pub e_stretch: f64,
}

/// Polyline through the end beads and the midpoints of consecutive beads.
pub fn polyline(beads: &[u32], pos: impl Fn(u32) -> Vec3) -> Vec<Vec3> {
    let mut p = Vec::with_capacity(beads.len() + 1);
    if let Some(&b) = beads.first() {
        p.push(pos(b));
    }
    for w in beads.windows(2) {
        p.push((pos(w[0]) + pos(w[1])) * 0.5);
    }
    if beads.len() > 1 {
        p.push(pos(*beads.last().unwrap()));
    }
    p
}

pub fn polyline_length(p: &[Vec3]) -> f64 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// The length of a ridge's polyline after a moving average over ±2 points (the ends kept):
/// the staircase a line of lattice edges takes across the lattice, and the wandering of a
/// facet boundary within the width of its fold, are not length of the ridge.
pub fn ridge_length(p: &[Vec3]) -> f64 {
    let m = p.len();
    if m < 3 {
        return polyline_length(p);
    }
    let smooth: Vec<Vec3> = (0..m)
        .map(|i| {
            if i == 0 || i + 1 == m {
                return p[i];
            }
            let k = i.min(m - 1 - i).min(2);
            let s = p[i - k..=i + k].iter().fold(Vec3::ZERO, |a, &q| a + q);
            s / (2 * k + 1) as f64
        })
        .collect();
    polyline_length(&smooth)
}

fn ref_less(flat: &[Vec3], a: u32, b: u32) -> bool {
    let (p, q) = (flat[a as usize], flat[b as usize]);
    (p.x, p.y) < (q.x, q.y)
}

/// The boundary hinges of `facet` (per triangle), chained between nodes. Also returns which
/// beads are nodes (junction or rim).
pub fn chains(mesh: &Mesh, dual: &Dual, facet: &[u32]) -> (Vec<Path>, HashMap<u32, VertexKind>) {
    let n = mesh.flat.len();
    // Boundary edges as (bead, bead, hinge), adjacency per bead.
    let mut adj: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
    for (h, &[t1, t2]) in dual.hinge_triangles.iter().enumerate() {
        if facet[t1 as usize] != facet[t2 as usize] {
            let [_, b, c, _] = mesh.hinges[h];
            adj[b as usize].push((c, h as u32));
            adj[c as usize].push((b, h as u32));
        }
    }
    let mut nodes = HashMap::new();
    for (i, edges) in adj.iter().enumerate() {
        if edges.is_empty() {
            continue;
        }
        let mut f: Vec<u32> = dual
            .triangles_of(i)
            .iter()
            .map(|&t| facet[t as usize])
            .collect();
        f.sort_unstable();
        f.dedup();
        if dual.rim_bead[i] {
            nodes.insert(i as u32, VertexKind::Rim);
        } else if f.len() >= 3 || edges.len() != 2 {
            nodes.insert(i as u32, VertexKind::Junction);
        }
    }
    // Walk from nodes in reference order, each incident edge in reference order of its far bead.
    let mut node_list: Vec<u32> = nodes.keys().copied().collect();
    node_list.sort_unstable_by(|&a, &b| {
        let (p, q) = (mesh.flat[a as usize], mesh.flat[b as usize]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
    });
    for a in adj.iter_mut() {
        a.sort_unstable_by(|&(p, _), &(q, _)| {
            let (u, v) = (mesh.flat[p as usize], mesh.flat[q as usize]);
            u.x.total_cmp(&v.x).then(u.y.total_cmp(&v.y))
        });
    }
    let mut used = vec![false; mesh.hinges.len()];
    let mut paths = Vec::new();
    let walk = |start: u32, first: (u32, u32), used: &mut Vec<bool>| -> Path {
        let mut beads = vec![start];
        let mut hinges = Vec::new();
        let mut edge = first;
        loop {
            used[edge.1 as usize] = true;
            hinges.push(edge.1);
            let next = edge.0;
            beads.push(next);
            if nodes.contains_key(&next) {
                break;
            }
            match adj[next as usize].iter().find(|&&(_, h)| !used[h as usize]) {
                Some(&e) => edge = e,
                None => break, // a closed line back at its start
            }
        }
        Path { beads, hinges }
    };
    for &s in &node_list {
        for &e in &adj[s as usize] {
            if !used[e.1 as usize] {
                paths.push(walk(s, e, &mut used));
            }
        }
    }
    // Closed lines without a node: start at their lowest bead.
    let mut rest: Vec<u32> = (0..n as u32)
        .filter(|&i| adj[i as usize].iter().any(|&(_, h)| !used[h as usize]))
        .collect();
    rest.sort_unstable_by(|&a, &b| {
        let (p, q) = (mesh.flat[a as usize], mesh.flat[b as usize]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
    });
    for s in rest {
        while let Some(&e) = adj[s as usize].iter().find(|&&(_, h)| !used[h as usize]) {
            paths.push(walk(s, e, &mut used));
        }
    }
    (paths, nodes)
}

/// Splits a chain where its fold fades (see the module doc), keeping short weak dips.
fn split_faded(path: &Path, theta: &[f64], flat: &[Vec3], opts: &RidgeOptions) -> Vec<Path> {
    let m = path.hinges.len();
    let abs: Vec<f64> = path
        .hinges
        .iter()
        .map(|&h| theta[h as usize].abs())
        .collect();
    let strong: Vec<bool> = (0..m)
        .map(|i| {
            let (lo, hi) = (i.saturating_sub(2), (i + 3).min(m));
            let s: f64 = abs[lo..hi].iter().sum();
            s / (hi - lo) as f64 >= opts.ridge_angle
        })
        .collect();
    // Runs of strong edges [start, end) in edge indices.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut i = 0;
    while i < m {
        if strong[i] {
            let s = i;
            while i < m && strong[i] {
                i += 1;
            }
            runs.push((s, i));
        } else {
            i += 1;
        }
    }
    // Join runs across weak dips no longer than max_gap (edge e joins beads e and e + 1).
    let mut joined: Vec<(usize, usize)> = Vec::new();
    for r in runs {
        if let Some(last) = joined.last_mut() {
            let gap = polyline_length(&polyline(&path.beads[last.1..=r.0], |b| flat[b as usize]));
            if gap <= opts.max_gap {
                last.1 = r.1;
                continue;
            }
        }
        joined.push(r);
    }
    joined
        .into_iter()
        .map(|(s, e)| Path {
            beads: path.beads[s..=e].to_vec(),
            hinges: path.hinges[s..e].to_vec(),
        })
        .collect()
}

/// Splits a piece where it turns by more than `max_turn`: at each bead, the direction from the
/// bead 4 lattice units back to it against the direction from it to the bead 4 units ahead
/// (far enough that a lattice path's zigzag reads as straight); among consecutive beads over
/// the limit, the one of the largest turn.
fn split_kinks(path: &Path, flat: &[Vec3], max_turn: f64) -> Vec<Path> {
    let b = &path.beads;
    let m = b.len();
    let reach = 4.0;
    let pos = |i: usize| flat[b[i] as usize];
    let turn = |i: usize| -> f64 {
        let (mut j, mut k) = (i, i);
        while j > 0 && pos(j).distance(pos(i)) < reach {
            j -= 1;
        }
        while k + 1 < m && pos(k).distance(pos(i)) < reach {
            k += 1;
        }
        if pos(j).distance(pos(i)) < reach || pos(k).distance(pos(i)) < reach {
            return 0.0; // too near an end to tell
        }
        let (u, v) = ((pos(i) - pos(j)).normalize(), (pos(k) - pos(i)).normalize());
        u.dot(v).clamp(-1.0, 1.0).acos()
    };
    let turns: Vec<f64> = (0..m)
        .map(|i| if i == 0 || i + 1 == m { 0.0 } else { turn(i) })
        .collect();
    let mut cuts = Vec::new();
    let mut i = 1;
    while i + 1 < m {
        if turns[i] > max_turn {
            let s = i;
            while i + 1 < m && turns[i] > max_turn {
                i += 1;
            }
            let best = (s..i)
                .max_by(|&p, &q| turns[p].total_cmp(&turns[q]).then(q.cmp(&p)))
                .unwrap();
            cuts.push(best);
        } else {
            i += 1;
        }
    }
    let mut out = Vec::new();
    let mut start = 0;
    for c in cuts.into_iter().chain([m - 1]) {
        out.push(Path {
            beads: b[start..=c].to_vec(),
            hinges: path.hinges[start..c].to_vec(),
        });
        start = c;
    }
    out
}

/// Unit direction in the reference plane in which `beads` leave their last bead (from a bead
/// about `reach` lattice units back).
fn end_direction(beads: &[u32], flat: &[Vec3], reach: f64) -> Vec3 {
    let end = flat[*beads.last().unwrap() as usize];
    let mut back = end;
    for &b in beads.iter().rev() {
        back = flat[b as usize];
        if back.distance(end) >= reach {
            break;
        }
    }
    (end - back).normalize_or_zero()
}

/// Mean |θ| of the hinges whose shared edge's midpoint lies within 0.75 of the segment p–q (on
/// the reference lattice); `grid` maps a unit cell to its hinges.
fn gap_angle(
    p: Vec3,
    q: Vec3,
    mesh: &Mesh,
    theta: &[f64],
    grid: &HashMap<(i64, i64), Vec<u32>>,
) -> f64 {
    let (lo, hi) = (p.min(q), p.max(q));
    let (mut sum, mut count) = (0.0, 0usize);
    for cx in (lo.x.floor() as i64 - 1)..=(hi.x.floor() as i64 + 1) {
        for cy in (lo.y.floor() as i64 - 1)..=(hi.y.floor() as i64 + 1) {
            for &h in grid.get(&(cx, cy)).map_or(&[][..], |v| v) {
                let [_, b, c, _] = mesh.hinges[h as usize];
                let mp = midpoint(mesh.flat, b, c);
                let m = Vec3::new(mp[0], mp[1], 0.0);
                let d = q - p;
                let t = ((m - p).dot(d) / d.length_squared().max(1e-30)).clamp(0.0, 1.0);
                if (p + d * t).distance(m) <= 0.75 {
                    sum += theta[h as usize].abs();
                    count += 1;
                }
            }
        }
    }
    if count == 0 {
        0.0
    } else {
        sum / count as f64
    }
}

fn turn_ok(a: Vec3, b: Vec3, max_turn: f64) -> bool {
    a.dot(b) >= max_turn.cos()
}

/// The network of `facet`: ridges (unmeasured energies) and vertices, in canonical order.
pub fn network(
    mesh: &Mesh,
    dual: &Dual,
    facet: &[u32],
    theta: &[f64],
    x: &[Vec3],
    opts: &RidgeOptions,
) -> (Vec<Ridge>, Vec<Vertex>) {
    let flat = mesh.flat;
    let (chains, mut nodes) = chains(mesh, dual, facet);
    let mut pieces: Vec<Path> = Vec::new();
    for c in &chains {
        for p in split_faded(c, theta, flat, opts) {
            for k in split_kinks(&p, flat, opts.kink_angle) {
                if k.beads[0] != p.beads[0] {
                    nodes.insert(k.beads[0], VertexKind::Kink);
                }
                pieces.push(k);
            }
        }
    }
    let is_node = |b: u32| nodes.contains_key(&b);

    // Bridging of free ends: ends (a piece end that is not a node), closest pairs first.
    let mut grid: HashMap<(i64, i64), Vec<u32>> = HashMap::new();
    for (h, &[_, b, c, _]) in mesh.hinges.iter().enumerate() {
        let m = midpoint(flat, b, c);
        grid.entry((m[0].floor() as i64, m[1].floor() as i64))
            .or_default()
            .push(h as u32);
    }
    // An end is (piece, at_end: whether it is the last bead of the piece).
    let bead_of = |p: &Path, at_end: bool| {
        if at_end {
            *p.beads.last().unwrap()
        } else {
            p.beads[0]
        }
    };
    let dir_of = |p: &Path, at_end: bool| {
        if at_end {
            end_direction(&p.beads, flat, 3.0)
        } else {
            let rev: Vec<u32> = p.beads.iter().rev().copied().collect();
            end_direction(&rev, flat, 3.0)
        }
    };
    loop {
        let ends: Vec<End> = pieces
            .iter()
            .enumerate()
            .flat_map(|(k, p)| [(k, false), (k, true)].map(|e| (e, p)))
            .filter(|&((_, at_end), p)| !is_node(bead_of(p, at_end)))
            .map(|(e, _)| e)
            .collect();
        let mut best: Option<(f64, [f64; 2], End, End)> = None;
        for (i, &e1) in ends.iter().enumerate() {
            for &e2 in &ends[i + 1..] {
                if e1.0 == e2.0 {
                    continue;
                }
                let (b1, b2) = (bead_of(&pieces[e1.0], e1.1), bead_of(&pieces[e2.0], e2.1));
                let (p, q) = (flat[b1 as usize], flat[b2 as usize]);
                let gap = p.distance(q);
                if gap > opts.max_gap || gap == 0.0 {
                    continue;
                }
                let g = (q - p) / gap;
                if !turn_ok(dir_of(&pieces[e1.0], e1.1), g, opts.max_turn)
                    || !turn_ok(dir_of(&pieces[e2.0], e2.1), -g, opts.max_turn)
                {
                    continue;
                }
                if gap_angle(p, q, mesh, theta, &grid) < opts.bridge_angle {
                    continue;
                }
                let mid = [(p.x + q.x) * 0.5, (p.y + q.y) * 0.5];
                let better = best
                    .as_ref()
                    .is_none_or(|b| (gap, mid[0], mid[1]) < (b.0, b.1[0], b.1[1]));
                if better {
                    best = Some((gap, mid, e1, e2));
                }
            }
        }
        let Some((_, _, e1, e2)) = best else { break };
        pieces = join(pieces, e1, e2);
    }

    // Joining at nodes where exactly two pieces end and continue each other.
    loop {
        let mut at: HashMap<u32, Vec<End>> = HashMap::new();
        for (k, p) in pieces.iter().enumerate() {
            for at_end in [false, true] {
                let b = bead_of(p, at_end);
                if nodes.get(&b) == Some(&VertexKind::Junction) {
                    at.entry(b).or_default().push((k, at_end));
                }
            }
        }
        let mut cands: Vec<(u32, End, End)> = at
            .into_iter()
            .filter(|(_, v)| v.len() == 2 && v[0].0 != v[1].0)
            .map(|(b, v)| (b, v[0], v[1]))
            .filter(|&(_, e1, e2)| {
                turn_ok(
                    dir_of(&pieces[e1.0], e1.1),
                    -dir_of(&pieces[e2.0], e2.1),
                    opts.max_turn,
                )
            })
            .collect();
        cands.sort_unstable_by(|a, b| {
            let (p, q) = (flat[a.0 as usize], flat[b.0 as usize]);
            p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
        });
        let Some(&(_, e1, e2)) = cands.first() else {
            break;
        };
        pieces = join(pieces, e1, e2);
    }

    // Drop short pieces; orient each from its lower end; order by that end.
    let mut ridges: Vec<Path> = pieces
        .into_iter()
        .filter(|p| ridge_length(&polyline(&p.beads, |b| flat[b as usize])) >= opts.min_length)
        .map(|mut p| {
            let (a, b) = (p.beads[0], *p.beads.last().unwrap());
            if ref_less(flat, b, a) {
                p.beads.reverse();
                p.hinges.reverse();
            }
            p
        })
        .collect();
    ridges.sort_by(|p, q| {
        let key = |r: &Path| {
            let a = flat[r.beads[0] as usize];
            let m = flat[r.beads[r.beads.len() / 2] as usize];
            (a.x, a.y, m.x, m.y)
        };
        let (u, v) = (key(p), key(q));
        u.partial_cmp(&v).unwrap_or(std::cmp::Ordering::Equal)
    });

    // Vertices: every ridge end, identified by bead.
    let mut vbeads: Vec<u32> = ridges
        .iter()
        .flat_map(|r| [r.beads[0], *r.beads.last().unwrap()])
        .collect();
    vbeads.sort_unstable_by(|&a, &b| {
        let (p, q) = (flat[a as usize], flat[b as usize]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y))
    });
    vbeads.dedup();
    let vid: HashMap<u32, usize> = vbeads.iter().enumerate().map(|(k, &b)| (b, k)).collect();
    let mut vertices: Vec<Vertex> = vbeads
        .iter()
        .enumerate()
        .map(|(k, &b)| Vertex {
            id: k,
            bead: b,
            kind: nodes.get(&b).copied().unwrap_or(VertexKind::End),
            degree: 0,
            x: flat[b as usize].x,
            y: flat[b as usize].y,
        })
        .collect();
    let measured = ridges
        .into_iter()
        .enumerate()
        .map(|(id, p)| {
            let (va, vb) = (vid[&p.beads[0]], vid[p.beads.last().unwrap()]);
            vertices[va].degree += 1;
            vertices[vb].degree += 1;
            let abs: Vec<f64> = p.hinges.iter().map(|&h| theta[h as usize].abs()).collect();
            let (mean, max) = if abs.is_empty() {
                (0.0, 0.0)
            } else {
                (
                    abs.iter().sum::<f64>() / abs.len() as f64,
                    abs.iter().copied().fold(0.0, f64::max),
                )
            };
            Ridge {
                id,
                length: ridge_length(&polyline(&p.beads, |b| flat[b as usize])),
                length_3d: ridge_length(&polyline(&p.beads, |b| x[b as usize])),
                mean_angle_deg: mean.to_degrees(),
                max_angle_deg: max.to_degrees(),
                vertex_a: va,
                vertex_b: vb,
                beads: p.beads,
                hinges: p.hinges,
                e_bend: 0.0,
                e_stretch: 0.0,
            }
        })
        .collect();
    (measured, vertices)
}

/// `pieces` with the two pieces of ends e1 and e2 replaced by their union (e1's piece oriented
/// to end at e1, then e2's piece from e2 on), placed where e1's piece was.
fn join(mut pieces: Vec<Path>, e1: End, e2: End) -> Vec<Path> {
    let mut a = pieces[e1.0].clone();
    if !e1.1 {
        a.beads.reverse();
        a.hinges.reverse();
    }
    let mut b = pieces[e2.0].clone();
    if e2.1 {
        b.beads.reverse();
        b.hinges.reverse();
    }
    if a.beads.last() == b.beads.first() {
        b.beads.remove(0);
    }
    a.beads.extend(b.beads);
    a.hinges.extend(b.hinges);
    pieces[e1.0] = a;
    pieces.remove(e2.0);
    pieces
}
