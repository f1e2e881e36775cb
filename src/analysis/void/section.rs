//! The z = 0 cross-section of [`void_cross_section`](super::void_cross_section): the cells
//! outside the core C come from [`compute`](super::compute)'s columns, those of C from the
//! distance transform (`dilate.rs`), and the beads are marked last.

use super::grid::{ball_rows, Span};
use super::{CELL_BEAD, CELL_OUTSIDE};
use crate::Vec3;

/// Copies the core's z = 0 cells `core` (row by row, x fastest, over the footprint of `core_box`
/// = C) into the section `s` of the wall cube (offsets −m..=m along x and y).
pub(super) fn paste_core(s: &mut [u8], core: &[u8], core_box: [Span; 3], m: i64) {
    let n = (2 * m + 1) as usize;
    let [cxs, cys, _] = core_box;
    let cw = cxs.len();
    for (jc, dj) in (cys.lo..=cys.hi).enumerate() {
        let dst = (dj + m) as usize * n + (cxs.lo + m) as usize;
        s[dst..dst + cw].copy_from_slice(&core[jc * cw..(jc + 1) * cw]);
    }
}

/// Marks the bead cells of the section `cells` (pixel centre strictly inside a bead, of radius
/// `rb` = h/2 here, at z = 0) that lie inside the wall.
pub(super) fn mark_beads(cells: &mut [u8], x: &[Vec3], rb: f64, v: f64, m: i64) {
    let n = (2 * m + 1) as usize;
    let whole = Span { lo: -m, hi: m };
    for p in x {
        ball_rows(*p, 0.0, rb, v, [whole, whole], &mut |dj, ilo, ihi| {
            let row = (dj + m) as usize * n;
            for cell in &mut cells[row + (ilo + m) as usize..=row + (ihi + m) as usize] {
                if *cell != CELL_OUTSIDE {
                    *cell = CELL_BEAD;
                }
            }
            false
        });
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{shell_with_hole, H};
    use super::super::{void_cross_section, void_volume, VoidOptions, CELL_OTHER, CELL_VOID};
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn shell_with_hole_lets_probe_in_only_if_big() {
        let rw = 9.0;
        let opts = VoidOptions::for_thickness(H);
        let closed = void_volume(&shell_with_hole(0.0), rw, &opts).unwrap();
        // The hole's opening is the removed radius minus the bead radius; the probe centre
        // needs an opening of r_p + h/2 = 1.45 to pass.
        let big = void_cross_section(&shell_with_hole(3.0), rw, &opts).unwrap();
        let small = void_cross_section(&shell_with_hole(1.0), rw, &opts).unwrap();
        let inner = 4.0 * PI / 3.0 * (6.0 - H / 2.0 - 1e-9_f64).powi(3);
        let outer = 4.0 * PI / 3.0 * (rw.powi(3) - (6.0 + H / 2.0).powi(3));
        println!(
            "hole: closed {:.2} (outer shell {:.2}), big hole {:.2}, small hole {:.2}, inner {:.2}",
            closed.void_volume, outer, big.volume.void_volume, small.volume.void_volume, inner
        );
        assert!((closed.void_volume / outer - 1.0).abs() < 0.02);
        assert!(big.volume.void_volume - closed.void_volume > 0.9 * inner);
        assert!((small.volume.void_volume - closed.void_volume).abs() < 0.02 * inner);
        // The section's void is the void (`crumple analyze` takes the last snapshot's from it).
        for hole in [1.0, 3.0] {
            let cs = void_cross_section(&shell_with_hole(hole), rw, &opts).unwrap();
            assert_eq!(
                cs.volume,
                void_volume(&shell_with_hole(hole), rw, &opts).unwrap()
            );
        }
        // The centre cell of the z = 0 section: void with the big hole, "other" without.
        let c = big.width / 2;
        assert_eq!(big.cells[c * big.width + c], CELL_VOID);
        assert_eq!(small.cells[c * small.width + c], CELL_OTHER);
        // Bead cells exist on the shell's equator; corners are outside.
        assert!(small.cells.contains(&CELL_BEAD));
        assert_eq!(small.cells[0], CELL_OUTSIDE);
        assert_eq!(small.origin, -((small.width / 2) as f64) * small.voxel);
    }
}
