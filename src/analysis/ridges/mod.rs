//! The ridge network of a crumpled sheet, found automatically on the sheet's own triangle graph.
//!
//! The steps, each in its own module:
//!
//! 1. [`fields`]: per hinge the signed dihedral angle θ and its bending energy, per bond its
//!    stretching energy; per triangle the curvature field, the mean |θ| of its hinges smoothed
//!    over `smooth` rounds of neighbour averaging.
//! 2. [`watershed`]: the field's h-minima (basins at least `depth` deep) flooded by a priority
//!    queue into basins whose boundaries follow the crests.
//! 3. [`merge`]: basins whose common boundary has a mean |θ| below `merge_angle` become one
//!    facet; facets smaller than `min_facet` triangles join their weakest-bounded neighbour.
//! 4. [`network`]: the facet boundaries chained between vertices, split where the fold fades
//!    below `ridge_angle`, broken ridges bridged, short ones dropped, lengths measured.
//! 5. [`energy`]: the bending and stretching energy within `band` of each ridge.
//!
//! Every ordering breaks ties by position on the reference lattice, never by index, so the
//! result does not depend on the numbering of beads, triangles or hinges; the fields are
//! invariant under rigid motions, so neither does it depend on the state's orientation. The
//! wall plays no part. docs/ridges.md shows the validation on sheets with known ridges and the
//! sensitivity to every threshold.

pub mod energy;
pub mod fields;
pub mod figures;
pub mod merge;
pub mod mesh;
pub mod network;
pub mod pool;
pub mod report;
pub mod summary;
pub mod synthetic;
pub mod watershed;

use crate::Vec3;
pub use fields::{Moduli, SheetFields};
pub use mesh::{Dual, Mesh};
pub use network::{Ridge, Vertex, VertexKind};
use serde::Serialize;

/// The thresholds of the detection, with their defaults. Angles in radians, lengths in lattice
/// units (reference bond length 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RidgeOptions {
    /// Rounds of neighbour averaging of the triangle curvature field.
    pub smooth: usize,
    /// Least depth of a basin of the smoothed field that seeds a facet (h of the h-minima).
    pub depth: f64,
    /// Basins whose common boundary has a mean |θ| below this merge.
    pub merge_angle: f64,
    /// Facets of fewer triangles join a neighbour.
    pub min_facet: u32,
    /// An edge of a facet boundary is a ridge where its |θ| (mean over ±2 edges) reaches this.
    pub ridge_angle: f64,
    /// Longest gap bridged: a weak dip inside a ridge, or between two ridge ends.
    pub max_gap: f64,
    /// Largest turn between a ridge's direction and a bridge or its continuation.
    pub max_turn: f64,
    /// A ridge line turning by more than this is split into two ridges (a kink vertex).
    pub kink_angle: f64,
    /// Least mean |θ| along a bridge between two ends.
    pub bridge_angle: f64,
    /// Shortest ridge kept.
    pub min_length: f64,
    /// Half-width of the band around a ridge whose energy is the ridge's.
    pub band: f64,
}

impl Default for RidgeOptions {
    fn default() -> Self {
        RidgeOptions {
            smooth: 2,
            depth: 1f64.to_radians(),
            merge_angle: 6f64.to_radians(),
            min_facet: 12,
            ridge_angle: 6f64.to_radians(),
            max_gap: 4.0,
            max_turn: 30f64.to_radians(),
            kink_angle: 45f64.to_radians(),
            bridge_angle: 3f64.to_radians(),
            min_length: 2.0,
            band: 2.0,
        }
    }
}

impl RidgeOptions {
    /// An error naming the option unless every value is in range.
    pub fn check(&self) -> Result<(), String> {
        let nonneg = [
            ("depth", self.depth),
            ("merge_angle", self.merge_angle),
            ("ridge_angle", self.ridge_angle),
            ("max_gap", self.max_gap),
            ("bridge_angle", self.bridge_angle),
            ("min_length", self.min_length),
        ];
        for (name, v) in nonneg {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v}: must be finite and >= 0"));
            }
        }
        if !(self.kink_angle.is_finite()
            && self.kink_angle > 0.0
            && self.kink_angle <= std::f64::consts::PI)
        {
            return Err(format!(
                "kink_angle = {} rad: must be in (0, 180] degrees",
                self.kink_angle
            ));
        }
        if !(self.max_turn.is_finite()
            && self.max_turn > 0.0
            && self.max_turn <= std::f64::consts::PI)
        {
            return Err(format!(
                "max_turn = {} rad: must be in (0, 180] degrees",
                self.max_turn
            ));
        }
        if !(self.band.is_finite() && self.band > 0.0 && self.band <= 20.0) {
            return Err(format!(
                "band = {}: must be in (0, 20] lattice units",
                self.band
            ));
        }
        Ok(())
    }
}

/// The network of one state.
#[derive(Debug, Clone)]
pub struct RidgeNetwork {
    pub ridges: Vec<Ridge>,
    pub vertices: Vec<Vertex>,
    /// Facet label per triangle (0…).
    pub facet: Vec<u32>,
    pub n_facets: usize,
    /// Basins of the watershed before merging.
    pub n_basins: usize,
    /// Energy not within any ridge's band: (bending, stretching).
    pub facet_energy: (f64, f64),
    /// Totals over the sheet: (bending, stretching).
    pub total_energy: (f64, f64),
}

impl RidgeNetwork {
    /// Per bead: its facet (the lowest label among its triangles) and its ridge (the lowest id
    /// of a ridge through it, −1 for none): the `facet` and `ridge` fields of the viewers.
    pub fn bead_labels(&self, mesh: &Mesh, dual: &Dual) -> (Vec<f64>, Vec<f64>) {
        let n = mesh.flat.len();
        let facet = (0..n)
            .map(|i| {
                dual.triangles_of(i)
                    .iter()
                    .map(|&t| self.facet[t as usize])
                    .min()
                    .map_or(-1.0, |f| f as f64)
            })
            .collect();
        let mut ridge = vec![-1.0; n];
        for r in self.ridges.iter().rev() {
            for &b in &r.beads {
                ridge[b as usize] = r.id as f64;
            }
        }
        (facet, ridge)
    }
}

/// Finds the ridge network of positions `x` on `mesh` with `fields` computed at `x`.
pub fn find_ridges(
    mesh: &Mesh,
    dual: &Dual,
    fields: &SheetFields,
    x: &[Vec3],
    opts: &RidgeOptions,
) -> RidgeNetwork {
    // Markers from the smoothed field (robust to noise), flood on the raw one (the boundaries
    // then run through the bent hinges themselves, not a triangle or two beside them).
    let smooth = fields::curvature(dual, &fields.theta, opts.smooth);
    let markers = watershed::h_minima(dual, &smooth, opts.depth);
    let raw = fields::curvature(dual, &fields.theta, 0);
    let basin = watershed::flood(dual, &raw, &markers);
    let (facet, n_facets) = merge::facets(
        dual,
        &fields.theta,
        &basin,
        opts.merge_angle,
        opts.min_facet,
    );
    let (mut ridges, vertices) = network::network(mesh, dual, &facet, &fields.theta, x, opts);
    let facet_energy = energy::assign(mesh, fields, &mut ridges, opts.band);
    RidgeNetwork {
        ridges,
        vertices,
        facet,
        n_facets,
        n_basins: markers.len(),
        facet_energy,
        total_energy: (fields.e_hinge.iter().sum(), fields.e_bond.iter().sum()),
    }
}
