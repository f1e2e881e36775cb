//! The picture of the void's cross-section.

use plotters::prelude::*;
use std::path::Path;

/// A picture of a [`crate::analysis::void::CrossSection`] (the z = 0 plane): void blue, beads dark, the
/// rest of the wall's inside (the ball's interior the probe cannot reach) light, outside white.
/// PNG, `scale` pixels per cell.
pub fn write_cross_section(
    path: &Path,
    cs: &crate::analysis::void::CrossSection,
    scale: u32,
) -> Result<(), String> {
    use crate::analysis::void::{CELL_BEAD, CELL_OTHER, CELL_VOID};
    let (w, h) = (cs.width as u32 * scale, cs.height as u32 * scale);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| format!("drawing: {e:?}"))?;
    for j in 0..cs.height {
        for i in 0..cs.width {
            let c = match cs.cells[j * cs.width + i] {
                CELL_VOID => RGBColor(120, 170, 240),
                CELL_BEAD => RGBColor(40, 40, 40),
                CELL_OTHER => RGBColor(235, 225, 200),
                _ => continue,
            };
            // y up: row 0 at the bottom.
            let (x0, y0) = (
                i as i32 * scale as i32,
                (cs.height - 1 - j) as i32 * scale as i32,
            );
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + scale as i32, y0 + scale as i32)],
                c.filled(),
            ))
            .map_err(|e| format!("drawing: {e:?}"))?;
        }
    }
    root.present().map_err(|e| format!("drawing: {e:?}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::void::{CrossSection, VoidVolume, CELL_BEAD, CELL_OTHER, CELL_VOID};

    #[test]
    fn writes_a_png_of_scale_pixels_per_cell() {
        let (width, height) = (30, 20);
        let kinds = [0, CELL_VOID, CELL_BEAD, CELL_OTHER];
        let cs = CrossSection {
            width,
            height,
            voxel: 0.5,
            origin: -7.25,
            cells: (0..width * height).map(|k| kinds[k % 7 % 4]).collect(),
            volume: VoidVolume {
                void_volume: 0.0,
                wall_volume: 0.0,
                wall_voxel_volume: 0.0,
                free_centre_volume: 0.0,
                reached_centre_volume: 0.0,
                voxel: 0.5,
                grid: [width, height, 1],
                box_grid: [width, height, 1],
                corners: 0,
            },
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cs.png");
        write_cross_section(&path, &cs, 3).unwrap();
        assert_eq!(super::super::tests::png_size(&path), (90, 60));
    }
}
