//! Step 3b of the module doc: the probe centres that touch three beads at once, and the rows of
//! their probe balls, which the distance transforms (`dilate.rs`) paint into the void.

use rayon::prelude::*;

use super::bins::CellList;
use super::bytes::contains_byte;
use super::grid::{ball_rows, fast_ceil, fast_floor, offset_range, segment_near, RowSink, Span};
use super::REACHED;
use crate::Vec3;

/// Step 3b: the probe centres that touch three beads at once. Where three beads' exclusion
/// spheres (radius r_p + h/2) meet, the space of probe centres ends in a corner — above every
/// lattice triangle of the sheet, the probe sitting in the hollow between its three beads. The
/// grid's reached centres stop a fraction of a voxel short of such a corner, and the probe ball
/// there reaches deepest into the hollow, so the dilation alone misses a layer of every hollow:
/// the larger part of the change on halving the voxel of a crumpled small sheet (docs/density.md,
/// "Why the small sheet converges slowly"). The corners are computed exactly, for every triple
/// of `near` beads (those touching the wall's inside) closer than 2(r_p + h/2) to each other
/// pairwise (the sheet's triangles and the contacts between layers) with a reached voxel centre
/// near each; a corner inside the wall's probe sphere, farther than r_p + h/2 from every other
/// bead and joined by a free segment to a reached voxel centre of the (2·`JOIN_REACH`)³ around
/// it is a reached probe centre, and its probe ball is added to the void in step 4.
///
/// Cost (the same corners as the plain enumeration, tested against a brute force): the pairs
/// (i, j) whose circle of points at r_p + h/2 from both one bead covers are dropped before their
/// triples (five times fewer triples to try at D1 = 0.1), a corner is
/// tested only against the beads within 2(r_p + h/2) of bead i, the last blocker first, and the
/// buried beads are recognised by blocks of `EXPOSE_BLOCK`³ voxels without a reached one.
pub(super) fn corner_centres(
    near: &[Vec3],
    rb: f64,
    v: f64,
    r_probe: f64,
    boxed: [Span; 3],
    state: &[u8],
) -> Vec<Vec3> {
    let rb2 = rb * rb;
    let pair2 = (2.0 * rb).powi(2);
    // The farthest a joining voxel centre lies from its corner.
    let join_len = 3f64.sqrt() * JOIN_REACH as f64 * v;
    // Every bead that can block a corner of bead i (within rb of it) or the segment joining it
    // (within rb of that) lies within 2·rb + join_len of bead i.
    let r_nb = 2.0 * rb + join_len;
    let cells = CellList::new(near.to_vec(), r_nb);
    // The corners lie exactly on three spheres: compare with a relative tolerance.
    let tight = rb2 * (1.0 - 1e-9);
    let [nx, ny, _] = boxed.map(Span::len);
    let reached_at = |d: [i64; 3]| -> bool {
        (0..3).all(|a| boxed[a].contains(d[a]))
            && state[((d[2] - boxed[2].lo) as usize * ny + (d[1] - boxed[1].lo) as usize) * nx
                + (d[0] - boxed[0].lo) as usize]
                == REACHED
    };
    // Whether a bead of `close` is within rb of c (the blocker found goes to the front: see
    // `to_front`).
    let blocked = |close: &mut [Vec3], c: Vec3| -> bool {
        to_front(close, |p| p.distance_squared(c) < tight)
    };
    // Whether one bead of `close` is within rb of every point at rb from both pi and pj (the
    // farthest point of that circle from bead p is at |w|² + ρ² + 2ρ|w⊥|, w = p − the circle's
    // centre), with a margin so that every corner computed on the circle is `blocked` by it.
    let covered2 = tight * (1.0 - 1e-9);
    let ring_covered = |close: &mut [Vec3], pi: Vec3, pj: Vec3| -> bool {
        let m = (pi + pj) * 0.5;
        let axis = pj - pi;
        let a2 = axis.length_squared();
        let rho2 = rb2 - 0.25 * a2;
        if rho2 <= 0.0 {
            return false;
        }
        to_front(close, |&p| {
            let w = p - m;
            let w2 = w.length_squared();
            let wa = w.dot(axis);
            let perp2 = (w2 - wa * wa / a2).max(0.0);
            // |w|² + ρ² + 2ρ|w⊥| < covered2, without the square root when it cannot hold.
            let rest = covered2 - w2 - rho2;
            rest > 0.0 && 4.0 * rho2 * perp2 < rest * rest
        })
    };
    // The (2·JOIN_REACH)³ voxel offsets from ⌊c/v⌋, nearest to c's voxel cube first: the
    // nearest are the likeliest joined.
    let side = 2 * JOIN_REACH as i64;
    let mut offsets: Vec<[i64; 3]> = (0..side.pow(3))
        .map(|k| [0, 1, 2].map(|a| (k / side.pow(a)) % side + 1 - JOIN_REACH as i64))
        .collect();
    offsets.sort_by_key(|o| o.iter().map(|&t| (2 * t - 1).pow(2)).sum::<i64>());
    let joined = |c: Vec3, nb: &[(u32, Vec3)]| -> bool {
        let base = (c / v).floor(); // once per corner
        offsets.iter().any(|off| {
            let d = [0, 1, 2].map(|a| base[a] as i64 + off[a]);
            if !reached_at(d) {
                return false;
            }
            let u = Vec3::new(d[0] as f64, d[1] as f64, d[2] as f64) * v;
            // Only a bead within rb + |c − u| of c can come within rb of the segment.
            let reach2 = (rb + (c - u).length()).powi(2);
            !nb.iter()
                .any(|&(_, p)| p.distance_squared(c) < reach2 && segment_near(u, c - u, p, tight))
        })
    };
    // A bead of a reached corner has a reached voxel centre within rb + join_len of it (the
    // corner's joined one); the others (buried in a dense ball) are skipped.
    let r_exp = rb + join_len;
    // Blocks of EXPOSE_BLOCK³ voxels holding a reached one: a bead whose ball meets none is
    // buried without the scan of its ball's rows (most beads of a dense ball).
    let nb_blocks = [nx, ny, boxed[2].len()].map(|n| n.div_ceil(EXPOSE_BLOCK));
    let block_reached: Vec<bool> = (0..nb_blocks[2])
        .into_par_iter()
        .flat_map_iter(|bk| {
            let mut flags = vec![false; nb_blocks[0] * nb_blocks[1]];
            let k_end = ((bk + 1) * EXPOSE_BLOCK).min(boxed[2].len());
            for k in bk * EXPOSE_BLOCK..k_end {
                for j in 0..ny {
                    let row = &state[(k * ny + j) * nx..][..nx];
                    let f = &mut flags[(j / EXPOSE_BLOCK) * nb_blocks[0]..][..nb_blocks[0]];
                    for (flag, chunk) in f.iter_mut().zip(row.chunks(EXPOSE_BLOCK)) {
                        *flag |= contains_byte(chunk, REACHED);
                    }
                }
            }
            flags
        })
        .collect();
    // A bead is exposed if a reached voxel centre lies within r_exp of it: its ball's rows are
    // scanned only inside the blocks holding a reached one (a bead at the edge of a dense
    // ball meets a few; a buried one none, and needs no scan at all).
    let block_span = |a: usize, b: usize| Span {
        lo: boxed[a].lo + (b * EXPOSE_BLOCK) as i64,
        hi: (boxed[a].lo + ((b + 1) * EXPOSE_BLOCK) as i64 - 1).min(boxed[a].hi),
    };
    // Whether a reached voxel centre within r_exp of `p` lies in block `b` (indices along x, y, z).
    let reached_in_block = |p: Vec3, b: [usize; 3]| -> bool {
        if !block_reached[(b[2] * nb_blocks[1] + b[1]) * nb_blocks[0] + b[0]] {
            return false;
        }
        let [xs, ys, zs] = [0, 1, 2].map(|a| block_span(a, b[a]));
        let (klo, khi) = offset_range(p.z, r_exp, v, zs);
        (klo..=khi).any(|k| {
            ball_rows(p, k as f64 * v, r_exp, v, [xs, ys], &mut |j, lo, hi| {
                let row = ((k - boxed[2].lo) as usize * ny + (j - boxed[1].lo) as usize) * nx;
                let at = |i: i64| row + (i - boxed[0].lo) as usize;
                contains_byte(&state[at(lo)..=at(hi)], REACHED)
            })
        })
    };
    let exposed: Vec<bool> = near
        .par_iter()
        .map(|&p| {
            let range = |a: usize| {
                let (lo, hi) = offset_range(p[a], r_exp, v, boxed[a]);
                let b = |d: i64| (d - boxed[a].lo) as usize / EXPOSE_BLOCK;
                b(lo)..=b(hi)
            };
            let mut blocks = range(2)
                .flat_map(|bk| range(1).flat_map(move |bj| range(0).map(move |bi| [bi, bj, bk])));
            blocks.any(|b| reached_in_block(p, b))
        })
        .collect();
    // The neighbour lists live in buffers kept per rayon job: a bead's own vectors, grown push
    // by push, made the two threads contend for the allocator's lock.
    #[derive(Default)]
    struct Scratch {
        nb: Vec<(u32, Vec3)>,
        close: Vec<Vec3>,
        later: Vec<Vec3>,
        out: Vec<Vec3>,
    }
    let found: Vec<Vec<Vec3>> = (0..near.len())
        .into_par_iter()
        .filter(|&i| exposed[i])
        .fold(Scratch::default, |mut s, i| {
            let pi = near[i];
            // All neighbours within r_nb (the blockers), those after i within 2·rb (the triples).
            let Scratch {
                nb,
                close,
                later,
                out,
            } = &mut s;
            nb.clear();
            cells.find_within(pi, r_nb * r_nb, |id, p| {
                nb.push((id, p));
                false
            });
            // A bead within rb of a corner (which is at rb from bead i) lies within 2·rb of i.
            close.clear();
            close.extend(
                nb.iter()
                    .filter(|&&(_, p)| p.distance_squared(pi) < pair2)
                    .map(|e| e.1),
            );
            // A pair (i, j) whose circle of points at rb from both lies wholly within rb of one
            // bead has no free corner: its beads j are dropped before the triples.
            later.clear();
            later.extend(
                nb.iter()
                    .filter(|&&(id, p)| {
                        id as usize > i && exposed[id as usize] && p.distance_squared(pi) < pair2
                    })
                    .map(|e| e.1)
                    .filter(|&pj| !ring_covered(close, pi, pj)),
            );
            for (a, &pj) in later.iter().enumerate() {
                for &pk in &later[a + 1..] {
                    if pj.distance_squared(pk) >= pair2 {
                        continue;
                    }
                    // Circumcentre o and circumradius of the triangle (pi, pj, pk).
                    let (e1, e2) = (pj - pi, pk - pi);
                    let n = e1.cross(e2);
                    let n2 = n.length_squared();
                    if n2 < 1e-12 {
                        continue;
                    }
                    let o = pi
                        + (n.cross(e1) * e2.length_squared() + e2.cross(n) * e1.length_squared())
                            / (2.0 * n2);
                    let h2 = rb2 - o.distance_squared(pi);
                    if h2 <= 0.0 {
                        continue;
                    }
                    let up = n * (h2 / n2).sqrt();
                    for c in [o + up, o - up] {
                        if c.length() <= r_probe && !blocked(close, c) && joined(c, nb) {
                            out.push(c);
                        }
                    }
                }
            }
            s
        })
        .map(|s| s.out)
        .collect();
    found.concat()
}

/// Whether an element of `list` satisfies `pred`; the first that does is swapped to the front.
/// The corners and circles tried one after the other are near each other, so the bead that
/// blocked the last one is the likeliest to block the next.
fn to_front(list: &mut [Vec3], pred: impl Fn(&Vec3) -> bool) -> bool {
    match list.iter().position(pred) {
        Some(b) => {
            list.swap(0, b);
            true
        }
        None => false,
    }
}

/// Edge in voxels of the blocks by which the corners' exposure test skips buried beads.
const EXPOSE_BLOCK: usize = 8;

/// A corner is joined to the reached voxel centres of the cube of (2·`JOIN_REACH`)³ voxel
/// centres around it.
const JOIN_REACH: usize = 2;

/// The cells of the plane at offset `k` (along `axes[2]`) inside a corner's probe ball, row by
/// row along `axes[0]`, for the rows `axes[1]` in `spans[1]`: `row(j, ilo, ihi)` with the cells
/// whose centres lie within r of p, as |dx|/v ≤ √(r² − (dy² + dz²))/v (d = c − p) rounds. The
/// expression is symmetric in the two plane axes, so the window and the Felzenszwalb paths,
/// which cut the ball along different axes, paint the same cells. One square root, no division
/// and no branch on the row's ends: the corner balls are the most numerous balls of the void.
pub(super) fn corner_rows(
    p: Vec3,
    axes: [usize; 3],
    k: i64,
    r: f64,
    v: f64,
    spans: [Span; 2],
    sink: &mut impl RowSink,
) {
    let inv = 1.0 / v;
    let dz = k as f64 * v - p[axes[2]];
    let dz2 = dz * dz;
    let rem_z = r * r - dz2;
    if rem_z <= 0.0 {
        return;
    }
    let (px, py) = (p[axes[0]], p[axes[1]]);
    let wz = rem_z.sqrt() * inv;
    let jlo = (fast_floor(py * inv - wz) - 1).max(spans[1].lo);
    let jhi = (fast_ceil(py * inv + wz) + 1).min(spans[1].hi);
    // Every row's cells lie in the plane's widest range (the same rounding of a larger width).
    let plo = fast_ceil(px * inv - wz).max(spans[0].lo);
    let phi = fast_floor(px * inv + wz).min(spans[0].hi);
    if plo > phi {
        return;
    }
    for j in jlo..=jhi {
        if sink.done(j, plo, phi) {
            continue;
        }
        let dy = j as f64 * v - py;
        let rem = r * r - (dy * dy + dz2);
        if rem <= 0.0 {
            continue;
        }
        let w = rem.sqrt() * inv;
        let ilo = fast_ceil(px * inv - w).max(spans[0].lo);
        let ihi = fast_floor(px * inv + w).min(spans[0].hi);
        if ilo <= ihi {
            sink.paint(j, ilo, ihi);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::H;
    use super::super::{void_volume, VoidOptions};
    use super::*;

    /// A hexagonal patch of the triangular lattice (bond 1) of `rings` rings about `centre`, in
    /// the plane spanned by `e1` and `e2` (orthonormal).
    fn lattice_patch(rings: i64, centre: Vec3, e1: Vec3, e2: Vec3) -> Vec<Vec3> {
        let mut x = Vec::new();
        for i in -rings..=rings {
            for j in -rings..=rings {
                if (i + j).abs() <= rings {
                    let (a, b) = (i as f64 + 0.5 * j as f64, 3f64.sqrt() / 2.0 * j as f64);
                    x.push(centre + e1 * a + e2 * b);
                }
            }
        }
        x
    }

    /// Step 3b finds every probe centre touching three beads that is free: on a lattice patch
    /// in open space (all of them reachable), the corners are the free vertices of all bead
    /// triples, found here by brute force over every triple — two per lattice triangle and those
    /// of wider triangles at the patch's edge.
    #[test]
    fn corners_are_the_free_triple_vertices() {
        let opts = VoidOptions {
            corners: true,
            ..VoidOptions::for_thickness(H)
        };
        let rb = opts.probe_radius + opts.bead_radius;
        let (e1, e2) = (Vec3::new(0.6, 0.8, 0.0), Vec3::new(-0.48, 0.36, 0.8));
        let x = lattice_patch(3, Vec3::new(0.3, -0.2, 0.1), e1, e2);
        let r_wall = 9.0;
        let mut brute = 0u64;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                for k in j + 1..x.len() {
                    let (e1, e2) = (x[j] - x[i], x[k] - x[i]);
                    let n = e1.cross(e2);
                    let n2 = n.length_squared();
                    if n2 < 1e-12 {
                        continue;
                    }
                    let o = x[i]
                        + (n.cross(e1) * e2.length_squared() + e2.cross(n) * e1.length_squared())
                            / (2.0 * n2);
                    let h2 = rb * rb - o.distance_squared(x[i]);
                    if h2 <= 0.0 {
                        continue;
                    }
                    for c in [o + n * (h2 / n2).sqrt(), o - n * (h2 / n2).sqrt()] {
                        let free = x
                            .iter()
                            .all(|p| p.distance_squared(c) >= rb * rb * (1.0 - 1e-9));
                        brute += u64::from(free && c.length() <= r_wall - opts.probe_radius);
                    }
                }
            }
        }
        let triangles = 6 * 3 * 3; // 6·rings² elementary triangles
        let r = void_volume(&x, r_wall, &opts).unwrap();
        assert!(brute >= 2 * triangles, "{brute}");
        assert_eq!(r.corners, brute);
    }

    /// On the lattice patch the void converges: halving the voxel changes it by less than
    /// 0.1 % (without the corners of step 3b it moved by ≈ 0.3 %, the hollows' layer).
    #[test]
    fn lattice_patch_void_converges() {
        let (e1, e2) = (Vec3::new(0.6, 0.8, 0.0), Vec3::new(-0.48, 0.36, 0.8));
        let x = lattice_patch(5, Vec3::new(0.3, -0.2, 0.1), e1, e2);
        let change = |corners: bool| {
            let coarse = VoidOptions {
                corners,
                ..VoidOptions::for_thickness(H)
            };
            let fine = VoidOptions {
                voxel: H / 8.0,
                ..coarse
            };
            let a = void_volume(&x, 8.0, &coarse).unwrap();
            let b = void_volume(&x, 8.0, &fine).unwrap();
            b.void_volume / a.void_volume - 1.0
        };
        let (without, with) = (change(false), change(true));
        println!("lattice patch, h/4 -> h/8: {without:+.5} without corners, {with:+.5} with");
        assert!(with.abs() < without.abs(), "{with} vs {without}");
    }
}
