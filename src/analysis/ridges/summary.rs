//! The numbers of one state's ridge network that the paper reports, with their intervals.
//!
//! * N(ℓ): the log-normal N(ℓ) = A/(ℓ√B)·exp{−[ln(ℓ/ℓ0)/B]²} fitted to the reference lengths
//!   ([`crate::analysis::fit::lognormal`]: ridges per unit length, log bins, bootstrap over
//!   ridges).
//! * E(ℓ) ~ ℓ^γ: the mean energy E = E_B + E_S of the ridges in each bin of that histogram
//!   with at least [`MIN_PER_BIN`] ridges, fitted by least squares of ln E̅ on ln ℓ (bin centre);
//!   the interval from refits of resampled ridges (rebinned on the same bins).
//! * E_B/E_S = ΣE_B/ΣE_S and ε = Σ(E_B + E_S)/Σℓ over the ridges.

use super::network::Ridge;
use super::{RidgeNetwork, RidgeOptions};
use crate::analysis::fit::line::{bootstrap, interval, line};
use crate::analysis::fit::lognormal::{fit_lognormal, LogBin, LogNormalFit};
use crate::analysis::fit::Estimate;
use serde::Serialize;

/// Fewest ridges a state needs for the log-normal and E(ℓ) fits: a three-parameter fit to the
/// histogram of fewer is not determined (on real states it wanders to B of 10–100).
pub const MIN_FIT_RIDGES: usize = 30;
/// Fewest ridges a length bin needs to enter the E(ℓ) fit.
pub const MIN_PER_BIN: usize = 3;
/// Bootstrap resamples of every interval, and their seed.
pub const BOOTS: usize = 500;
pub const SEED: u64 = 1;

/// The thresholds as a user gives them (degrees and lattice units).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OptionsShown {
    pub smooth: usize,
    pub depth_deg: f64,
    pub merge_deg: f64,
    pub min_facet: u32,
    pub ridge_deg: f64,
    pub max_gap: f64,
    pub max_turn_deg: f64,
    pub kink_deg: f64,
    pub bridge_deg: f64,
    pub min_length: f64,
    pub band: f64,
}

impl From<&RidgeOptions> for OptionsShown {
    fn from(o: &RidgeOptions) -> Self {
        OptionsShown {
            smooth: o.smooth,
            depth_deg: o.depth.to_degrees(),
            merge_deg: o.merge_angle.to_degrees(),
            min_facet: o.min_facet,
            ridge_deg: o.ridge_angle.to_degrees(),
            max_gap: o.max_gap,
            max_turn_deg: o.max_turn.to_degrees(),
            kink_deg: o.kink_angle.to_degrees(),
            bridge_deg: o.bridge_angle.to_degrees(),
            min_length: o.min_length,
            band: o.band,
        }
    }
}

/// The E(ℓ) ~ ℓ^γ fit.
#[derive(Debug, Clone, Serialize)]
pub struct EnergyFit {
    pub gamma: Estimate,
    /// E = prefactor·ℓ^γ.
    pub prefactor: f64,
    /// (bin centre, mean E, ridges) of the bins fitted.
    pub bins: Vec<(f64, f64, usize)>,
}

/// Density of the state, when known.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Density {
    pub r_wall: Option<f64>,
    pub d1: Option<f64>,
    pub d2: Option<f64>,
    pub p_star: Option<f64>,
}

#[derive(Debug, Clone, Serialize)]
pub struct RidgeSummary {
    pub state: String,
    pub step: u64,
    pub n_ridges: usize,
    pub n_vertices: usize,
    pub n_facets: usize,
    pub n_basins: usize,
    pub total_length: f64,
    pub mean_length: f64,
    pub total_length_3d: f64,
    /// The log-normal fit of N(ℓ) (null with fewer than [`MIN_FIT_RIDGES`] ridges).
    pub lognormal: Option<LogNormalFit>,
    /// A, B, ℓ0 of that fit, flat, for tables.
    pub a: Option<Estimate>,
    pub b: Option<Estimate>,
    pub l0: Option<Estimate>,
    pub energy_fit: Option<EnergyFit>,
    pub gamma: Option<Estimate>,
    /// Over the ridges' bands.
    pub e_bend: f64,
    pub e_stretch: f64,
    pub e_bend_over_e_stretch: f64,
    /// ε = ridge energy per unit (reference) ridge length.
    pub e_per_length: f64,
    /// N·ℓ0² (ℓ0 of the log-normal fit).
    pub n_l0_squared: Option<f64>,
    /// The whole sheet's bending and stretching energy, and the ridges' share of their sum.
    pub e_bend_sheet: f64,
    pub e_stretch_sheet: f64,
    pub ridge_energy_fraction: f64,
    #[serde(flatten)]
    pub density: Density,
    pub options: OptionsShown,
}

fn mean_energy_per_bin(ridges: &[(f64, f64)], bins: &[LogBin]) -> Vec<(f64, f64, usize)> {
    bins.iter()
        .enumerate()
        .filter_map(|(k, b)| {
            let last = k + 1 == bins.len();
            let inside: Vec<f64> = ridges
                .iter()
                .filter(|(l, _)| *l >= b.lo && (*l < b.hi || (last && *l <= b.hi)))
                .map(|r| r.1)
                .collect();
            (inside.len() >= MIN_PER_BIN).then(|| {
                (
                    b.centre,
                    inside.iter().sum::<f64>() / inside.len() as f64,
                    inside.len(),
                )
            })
        })
        .filter(|&(_, e, _)| e > 0.0)
        .collect()
}

fn gamma_of(bins: &[(f64, f64, usize)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = bins.iter().map(|&(l, e, _)| (l.ln(), e.ln())).collect();
    if pts.len() < 3 {
        return None;
    }
    let (s, i, _) = line(&pts);
    s.is_finite().then_some((s, i))
}

/// The E(ℓ) fit of ridges (length, energy) on the bins of `bins`.
pub fn energy_fit(ridges: &[(f64, f64)], bins: &[LogBin]) -> Option<EnergyFit> {
    let fitted = mean_energy_per_bin(ridges, bins);
    let (g, icpt) = gamma_of(&fitted)?;
    let boots: Vec<f64> = bootstrap(ridges, BOOTS, SEED, |s| {
        gamma_of(&mean_energy_per_bin(s, bins)).map(|g| g.0)
    });
    let (lo, hi) = interval(boots);
    Some(EnergyFit {
        gamma: Estimate { value: g, lo, hi },
        prefactor: icpt.exp(),
        bins: fitted,
    })
}

/// The summary of `net` (of the state `state` at `step`).
pub fn summarize(
    state: &str,
    step: u64,
    net: &RidgeNetwork,
    density: Density,
    opts: &RidgeOptions,
) -> RidgeSummary {
    let rs: &[Ridge] = &net.ridges;
    let n = rs.len();
    let total: f64 = rs.iter().map(|r| r.length).sum();
    let lengths: Vec<f64> = rs.iter().map(|r| r.length).collect();
    let lognormal = if n >= MIN_FIT_RIDGES {
        fit_lognormal(&lengths, BOOTS, SEED)
    } else {
        None
    };
    let le: Vec<(f64, f64)> = rs
        .iter()
        .map(|r| (r.length, r.e_bend + r.e_stretch))
        .collect();
    let energy_fit = lognormal
        .as_ref()
        .and_then(|ln| energy_fit(&le, &ln.histogram));
    let (eb, es) = (
        rs.iter().map(|r| r.e_bend).sum::<f64>(),
        rs.iter().map(|r| r.e_stretch).sum::<f64>(),
    );
    let sheet = net.total_energy.0 + net.total_energy.1;
    RidgeSummary {
        state: state.to_string(),
        step,
        n_ridges: n,
        n_vertices: net.vertices.len(),
        n_facets: net.n_facets,
        n_basins: net.n_basins,
        total_length: total,
        mean_length: if n > 0 { total / n as f64 } else { f64::NAN },
        total_length_3d: rs.iter().map(|r| r.length_3d).sum(),
        a: lognormal.as_ref().map(|f| f.a),
        b: lognormal.as_ref().map(|f| f.b),
        l0: lognormal.as_ref().map(|f| f.l0),
        n_l0_squared: lognormal
            .as_ref()
            .map(|f| n as f64 * f.l0.value * f.l0.value),
        lognormal,
        gamma: energy_fit.as_ref().map(|f| f.gamma),
        energy_fit,
        e_bend: eb,
        e_stretch: es,
        e_bend_over_e_stretch: eb / es,
        e_per_length: (eb + es) / total,
        e_bend_sheet: net.total_energy.0,
        e_stretch_sheet: net.total_energy.1,
        ridge_energy_fraction: if sheet > 0.0 {
            (eb + es) / sheet
        } else {
            f64::NAN
        },
        density,
        options: opts.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::fit::lognormal::fit_lognormal;
    use rand_chacha::rand_core::{RngCore, SeedableRng};

    /// Ridges with log-normal lengths and energies E = c·ℓ^γ·(1 + 20% noise): the binned fit
    /// recovers γ inside its interval.
    #[test]
    fn energy_fit_recovers_a_power_law() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        for gamma in [1.0 / 3.0, 1.0] {
            let ridges: Vec<(f64, f64)> = (0..800)
                .map(|_| {
                    // Box–Muller normal for ln ℓ, mean ln 10, sd 0.6.
                    let (a, b) = (u().max(1e-12), u());
                    let z = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
                    let l = (10f64.ln() + 0.6 * z).exp();
                    (l, 50.0 * l.powf(gamma) * (1.0 + 0.4 * (u() - 0.5)))
                })
                .collect();
            let lengths: Vec<f64> = ridges.iter().map(|r| r.0).collect();
            let ln = fit_lognormal(&lengths, 0, 1).unwrap();
            let f = energy_fit(&ridges, &ln.histogram).unwrap();
            assert!(
                f.gamma.lo <= gamma && gamma <= f.gamma.hi,
                "gamma {gamma}: {:?}",
                f.gamma
            );
            assert!((f.gamma.value - gamma).abs() < 0.08, "{:?}", f.gamma);
            assert!(f.bins.iter().all(|b| b.2 >= MIN_PER_BIN));
        }
    }
}
