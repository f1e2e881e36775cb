//! One Levenberg–Marquardt wrapper over `rmpfit` (the pure-Rust port of MINPACK's CMPFIT) for
//! every nonlinear least-squares fit of the crate.
//!
//! A fit is a residual closure r(q) (filling one residual per point: (data − model)/σ for a
//! weighted fit), start values, optional box bounds per parameter and, optionally, a closure of
//! the analytic Jacobian. [`levenberg_marquardt`] minimises χ² = Σ r² and returns the parameters,
//! their covariance and 1σ errors as rmpfit computes them (from the Jacobian at the minimum, not
//! rescaled by χ²/dof: they are meaningful when the residuals are divided by true σ), χ² and the
//! convergence status.

use rmpfit::{MPConfig, MPFitter, MPPar, MPResult, MPSide, MPSuccess};

/// Box bounds of one parameter (`None`: unbounded on that side).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Bound {
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

impl Bound {
    /// No bound.
    pub const FREE: Bound = Bound { lo: None, hi: None };

    pub fn new(lo: Option<f64>, hi: Option<f64>) -> Bound {
        Bound { lo, hi }
    }

    pub fn between(lo: f64, hi: f64) -> Bound {
        Bound::new(Some(lo), Some(hi))
    }

    pub fn above(lo: f64) -> Bound {
        Bound::new(Some(lo), None)
    }
}

/// Settings of the minimiser (rmpfit's defaults otherwise: ftol = xtol = gtol = 1e-10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmOptions {
    /// Most iterations.
    pub max_iter: usize,
}

impl Default for LmOptions {
    /// rmpfit's default of 200 iterations.
    fn default() -> Self {
        LmOptions { max_iter: 200 }
    }
}

/// Why the minimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LmStatus {
    /// Relative change of χ² below ftol.
    Chi,
    /// Relative change of the parameters below xtol.
    Par,
    /// Both.
    Both,
    /// The residuals are orthogonal to the Jacobian's columns (gtol).
    Dir,
    /// `max_iter` reached.
    MaxIter,
    /// ftol, xtol or gtol too small for further improvement.
    Ftol,
    Xtol,
    Gtol,
}

impl LmStatus {
    /// Stopped by a convergence test (not by the iteration limit or a tolerance floor).
    pub fn converged(self) -> bool {
        matches!(
            self,
            LmStatus::Chi | LmStatus::Par | LmStatus::Both | LmStatus::Dir
        )
    }
}

/// Why a fit failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum LmError {
    #[error("bad input (bounds not one per parameter, or an inverted bound)")]
    Input,
    #[error("the residuals are not finite")]
    Nan,
    #[error("no points")]
    Empty,
    #[error("no free parameter")]
    NoFree,
    #[error("start outside the bounds")]
    InitBounds,
    #[error("fewer points than free parameters")]
    DoF,
    #[error("the residual function failed")]
    Eval,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct LmFit {
    pub params: Vec<f64>,
    /// 1σ errors of the parameters (0 for a parameter pegged at a bound).
    pub errors: Vec<f64>,
    /// Covariance, row-major `params.len()` × `params.len()`.
    pub covariance: Vec<f64>,
    /// χ² = Σ r² at the parameters, and at the start.
    pub chi2: f64,
    pub chi2_start: f64,
    pub status: LmStatus,
    pub n_iter: usize,
    /// Residual evaluations.
    pub n_fev: usize,
}

impl LmFit {
    /// Covariance of parameters i and j.
    pub fn cov(&self, i: usize, j: usize) -> f64 {
        self.covariance[i * self.params.len() + j]
    }
}

/// The analytic Jacobian: fills the residuals at `q` and, for each parameter j whose column is
/// `Some`, the column ∂r_i/∂q_j (length: points).
pub type Jacobian<'a> = dyn FnMut(&[f64], &mut [f64], &mut [Option<Vec<f64>>]) + 'a;

struct Problem<'a, 'b, F> {
    n_points: usize,
    residuals: F,
    jacobian: Option<&'a mut Jacobian<'b>>,
    pars: Vec<MPPar>,
    cfg: MPConfig,
}

impl<F: FnMut(&[f64], &mut [f64])> MPFitter for Problem<'_, '_, F> {
    fn eval(&mut self, q: &[f64], dev: &mut [f64]) -> MPResult<()> {
        (self.residuals)(q, dev);
        Ok(())
    }
    fn number_of_points(&self) -> usize {
        self.n_points
    }
    fn config(&self) -> &MPConfig {
        &self.cfg
    }
    fn parameters(&self) -> &[MPPar] {
        &self.pars
    }
    fn jacobian(
        &mut self,
        q: &[f64],
        dev: &mut [f64],
        derivs: &mut [Option<Vec<f64>>],
    ) -> MPResult<()> {
        match &mut self.jacobian {
            Some(j) => {
                j(q, dev, derivs);
                Ok(())
            }
            None => Err(rmpfit::MPError::Eval),
        }
    }
}

/// Minimises Σ r(q)² from `start` over `n_points` residuals (`residuals(q, r)` fills r), each
/// parameter within its [`Bound`] (`bounds` empty: all free; else one per parameter). With
/// `jacobian`, derivatives are analytic; without, one-sided finite differences (rmpfit's `Auto`,
/// stepping away from a bound). A start outside its bounds is an error, as are non-finite
/// residuals met on the way.
pub fn levenberg_marquardt<F>(
    n_points: usize,
    start: &[f64],
    bounds: &[Bound],
    opts: LmOptions,
    residuals: F,
    jacobian: Option<&mut Jacobian<'_>>,
) -> Result<LmFit, LmError>
where
    F: FnMut(&[f64], &mut [f64]),
{
    if !bounds.is_empty() && bounds.len() != start.len() {
        return Err(LmError::Input);
    }
    let side = if jacobian.is_some() {
        MPSide::User
    } else {
        MPSide::Auto
    };
    let pars: Vec<MPPar> = (0..start.len())
        .map(|j| {
            let b = bounds.get(j).copied().unwrap_or(Bound::FREE);
            let mut p = MPPar::new();
            p.side = side;
            if let Some(l) = b.lo {
                p.limited_low = true;
                p.limit_low = l;
            }
            if let Some(h) = b.hi {
                p.limited_up = true;
                p.limit_up = h;
            }
            p
        })
        .collect();
    let mut cfg = MPConfig::new();
    cfg.max_iter = opts.max_iter;
    let mut prob = Problem {
        n_points,
        residuals,
        jacobian,
        pars,
        cfg,
    };
    let mut q = start.to_vec();
    let st = prob.mpfit(&mut q).map_err(|e| match e {
        rmpfit::MPError::Input | rmpfit::MPError::Bounds => LmError::Input,
        rmpfit::MPError::Nan => LmError::Nan,
        rmpfit::MPError::Empty => LmError::Empty,
        rmpfit::MPError::NoFree => LmError::NoFree,
        rmpfit::MPError::InitBounds => LmError::InitBounds,
        rmpfit::MPError::DoF => LmError::DoF,
        rmpfit::MPError::Eval => LmError::Eval,
    })?;
    let status = match st.success {
        MPSuccess::Chi => LmStatus::Chi,
        MPSuccess::Par => LmStatus::Par,
        MPSuccess::Both => LmStatus::Both,
        MPSuccess::Dir => LmStatus::Dir,
        MPSuccess::MaxIter | MPSuccess::NotDone => LmStatus::MaxIter,
        MPSuccess::Ftol => LmStatus::Ftol,
        MPSuccess::Xtol => LmStatus::Xtol,
        MPSuccess::Gtol => LmStatus::Gtol,
    };
    Ok(LmFit {
        params: q,
        errors: st.xerror,
        covariance: st.covar,
        chi2: st.best_norm,
        chi2_start: st.orig_norm,
        status,
        n_iter: st.n_iter,
        n_fev: st.n_fev,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a·exp(−k·t) + c at 40 times, with a deterministic ±1% scatter.
    fn decay(a: f64, k: f64, c: f64, scatter: f64) -> Vec<(f64, f64)> {
        (0..40)
            .map(|i| {
                let t = 0.25 * i as f64;
                let wiggle = scatter * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
                (t, (a * (-k * t).exp() + c) * (1.0 + wiggle))
            })
            .collect()
    }

    fn residuals(pts: &[(f64, f64)]) -> impl FnMut(&[f64], &mut [f64]) + '_ {
        move |q, r| {
            for (ri, &(t, y)) in r.iter_mut().zip(pts) {
                *ri = y - (q[0] * (-q[1] * t).exp() + q[2]);
            }
        }
    }

    #[test]
    fn an_exponential_decay_is_recovered() {
        let pts = decay(3.0, 0.7, 0.5, 0.0);
        let f = levenberg_marquardt(
            pts.len(),
            &[1.0, 0.2, 0.0],
            &[],
            LmOptions::default(),
            residuals(&pts),
            None,
        )
        .unwrap();
        for (v, t) in f.params.iter().zip([3.0, 0.7, 0.5]) {
            assert!((v - t).abs() < 1e-7, "{:?}", f.params);
        }
        assert!(f.chi2 < 1e-14 && f.chi2_start > 1.0, "χ² {}", f.chi2);
        assert!(f.status.converged(), "{:?}", f.status);
        assert_eq!(f.covariance.len(), 9);
        assert!((f.cov(0, 1) - f.cov(1, 0)).abs() <= 1e-12 * f.cov(0, 1).abs());
        assert!((f.cov(2, 2).sqrt() - f.errors[2]).abs() < 1e-12);

        // With scatter and an analytic Jacobian: the same minimum as with finite differences,
        // and no lower χ² nearby (the truth included).
        let noisy = decay(3.0, 0.7, 0.5, 0.01);
        let mut jac = |q: &[f64], r: &mut [f64], d: &mut [Option<Vec<f64>>]| {
            for (i, &(t, y)) in noisy.iter().enumerate() {
                let e = (-q[1] * t).exp();
                r[i] = y - (q[0] * e + q[2]);
                let g = [-e, q[0] * t * e, -1.0];
                for (j, col) in d.iter_mut().enumerate() {
                    if let Some(c) = col {
                        c[i] = g[j];
                    }
                }
            }
        };
        let a = levenberg_marquardt(
            noisy.len(),
            &[1.0, 0.2, 0.0],
            &[],
            LmOptions::default(),
            residuals(&noisy),
            Some(&mut jac),
        )
        .unwrap();
        let b = levenberg_marquardt(
            noisy.len(),
            &[1.0, 0.2, 0.0],
            &[],
            LmOptions::default(),
            residuals(&noisy),
            None,
        )
        .unwrap();
        let chi2 = |q: &[f64]| {
            let mut r = vec![0.0; noisy.len()];
            residuals(&noisy)(q, &mut r);
            r.iter().map(|v| v * v).sum::<f64>()
        };
        assert!((a.chi2 - chi2(&a.params)).abs() < 1e-12);
        for j in 0..3 {
            assert!((a.params[j] - b.params[j]).abs() < 1e-6, "{a:?} {b:?}");
            for h in [-1e-4, 1e-4] {
                let mut q = a.params.clone();
                q[j] += h;
                assert!(chi2(&q) >= a.chi2);
            }
        }
        assert!(a.chi2 <= chi2(&[3.0, 0.7, 0.5]));
        assert!((a.params[1] - 0.7).abs() < 0.05);
    }

    #[test]
    fn bounds_are_respected() {
        let pts = decay(3.0, 0.7, 0.5, 0.0);
        let bounds = [Bound::FREE, Bound::between(0.0, 0.5), Bound::above(0.0)];
        let f = levenberg_marquardt(
            pts.len(),
            &[1.0, 0.2, 0.1],
            &bounds,
            LmOptions { max_iter: 500 },
            residuals(&pts),
            None,
        )
        .unwrap();
        // The decay rate wants 0.7: it stops at its upper bound, the others adjust.
        assert!(f.params[1] <= 0.5 && f.params[1] > 0.5 - 1e-9, "{f:?}");
        assert!(f.params[2] >= 0.0);
        assert!(f.chi2 > 1e-6);
        // A start outside the bounds, a bound list of the wrong length, no points: errors.
        let e = |start: &[f64], b: &[Bound], n: usize| {
            levenberg_marquardt(n, start, b, LmOptions::default(), residuals(&pts), None)
                .unwrap_err()
        };
        assert_eq!(e(&[1.0, 0.9, 0.1], &bounds, pts.len()), LmError::InitBounds);
        assert_eq!(e(&[1.0, 0.2, 0.1], &bounds[..2], pts.len()), LmError::Input);
        assert_eq!(e(&[1.0, 0.2, 0.1], &[], 0), LmError::Empty);
        // Non-finite residuals are an error, not a panic.
        let nan = levenberg_marquardt(
            3,
            &[1.0],
            &[],
            LmOptions::default(),
            |_: &[f64], r: &mut [f64]| r.fill(f64::NAN),
            None,
        );
        assert!(nan.is_err());
    }
}
