//! One snapshot of the sheet as the viewer formats (GSD, VTK) see it: positions, the fixed
//! topology, and named per-bead and per-triangle fields. Built by the run from its state; the
//! writers know nothing of the simulation.

use crate::Vec3;

/// A named array of values, one per bead or one per triangle.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub values: Vec<f64>,
}

impl Field {
    pub fn new(name: impl Into<String>, values: Vec<f64>) -> Self {
        Field {
            name: name.into(),
            values,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    pub step: u64,
    /// Simulation time, step·dt.
    pub time: f64,
    /// Wall radius; the viewers' box is a cube of side 2·r_wall (+ margin) centred at the origin.
    pub r_wall: f64,
    pub positions: &'a [Vec3],
    /// Bead pairs (i < j).
    pub bonds: &'a [[u32; 2]],
    /// Counter-clockwise (in the flat sheet) bead triples.
    pub triangles: &'a [[u32; 3]],
    /// Each of length `positions.len()`.
    pub bead_fields: &'a [Field],
    /// Each of length `triangles.len()`.
    pub triangle_fields: &'a [Field],
    /// The beads' diameter (the sheet's thickness h), for viewers that draw beads at their size
    /// (GSD `particles/diameter`); `None` leaves the viewer's default.
    pub bead_diameter: Option<f64>,
}
