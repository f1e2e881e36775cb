//! The sheet and the model of a resolved config, built without a simulation: what a run starts
//! from, and what the analyses of a saved state need (the sheet's topology and the energy terms
//! with their parameters) without a neighbour list, a protocol or a force evaluation.

use crate::config::Config;
use crate::energy::bending::Bending;
use crate::energy::plasticity::PlasticLaw;
use crate::energy::stretching::Stretching;
use crate::energy::triangle_barrier::TriangleBarrier;
use crate::energy::wall::Wall;
use crate::energy::wca::{Wca, WcaForm};
use crate::energy::Model;
use crate::sheet::Sheet;

/// The disc of a resolved config: every lattice site with |r| ≤ R0 + h.
pub fn sheet(cfg: &Config) -> Sheet {
    Sheet::disc(cfg.sheet.r0 + cfg.h())
}

/// The triangle barrier's form of a resolved config (`None` when switched off).
pub fn barrier_form(cfg: &Config) -> Option<WcaForm> {
    let t = &cfg.triangle_barrier;
    let sigma = t.sigma.unwrap();
    (sigma > 0.0).then(|| WcaForm {
        epsilon: t.epsilon.unwrap(),
        sigma,
    })
}

/// The model of a resolved config on `sheet`: elastic terms, plastic law (rest angles 0), WCA
/// self-avoidance, the wall at the config's start radius, the triangle barrier.
pub fn model(cfg: &Config, sheet: &Sheet) -> Model {
    let moduli = cfg.moduli();
    let m = &cfg.material;
    let law = m.plastic.unwrap().then(|| PlasticLaw {
        yield_angle: m.yield_angle_deg.unwrap().to_radians(),
        hardening: m.hardening.unwrap(),
    });
    let sa = &cfg.self_avoidance;
    Model {
        stretching: Stretching {
            k: moduli.k_lattice,
        },
        bending: Bending::new(moduli.kappa_lattice, law, sheet.topology.hinges.len()),
        wca: Wca::new(
            WcaForm {
                epsilon: sa.epsilon.unwrap(),
                sigma: sa.sigma.unwrap(),
            },
            sa.skin.unwrap(),
            sa.overlap_limit.unwrap(),
        ),
        barrier: TriangleBarrier {
            form: barrier_form(cfg),
        },
        wall: Wall::new(
            WcaForm {
                epsilon: cfg.wall.epsilon.unwrap(),
                sigma: cfg.wall.sigma.unwrap(),
            },
            cfg.wall.r_start.unwrap(),
        ),
        times: Default::default(),
    }
}
