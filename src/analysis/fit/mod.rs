//! Fits of the analysis: the power law of a density curve over an automatic window
//! ([`power_law`]), the local exponent of a curve and the low-density window built on it
//! ([`local_slope`]), straight lines and power laws of scattered points ([`line`]), the paper's
//! log-normal distribution of ridge lengths ([`lognormal`]), and the one Levenberg–Marquardt
//! wrapper the nonlinear fits use ([`lm`]).
//!
//! Every interval is a bootstrap percentile interval (2.5–97.5%) from a seeded ChaCha8
//! generator, so that the same inputs and seed give the same bits.

pub mod line;
pub mod lm;
pub mod local_slope;
pub mod lognormal;
pub mod power_law;

use serde::Serialize;

pub use line::{fit_line, fit_power, LineFit};
pub use lm::{levenberg_marquardt, Bound, LmError, LmFit, LmOptions, LmStatus};
pub use local_slope::{local_slopes, low_density_window, LocalSlope};
pub use lognormal::{fit_lognormal, lognormal_density, LogBin, LogNormalFit};
pub(crate) use power_law::alpha_of;
pub use power_law::{fit_power_law, PowerLaw, Region, MIN_LN_D_CHANGE, MIN_POINTS, MIN_R2};

/// A fitted value and its 95% interval [lo, hi] (NaN bounds when no interval could be had).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub value: f64,
    pub lo: f64,
    pub hi: f64,
}
