//! Analysis of crumpled states: the volumes that correct the density (void between ball and
//! wall, volume of beads wedged into the lattice's interstices), the fits of the pressure–density
//! relation, and the work done by the wall.

pub mod density;
pub mod fit;
pub mod plot;
pub mod report;
pub mod ridges;
pub mod slopes;
pub mod state;
pub mod void;
pub mod wedged;
pub mod whole_range;
pub mod work;
