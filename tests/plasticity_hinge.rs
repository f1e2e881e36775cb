//! One plastic hinge driven through load → unload → reload → further load → reverse, against the
//! analytic bilinear moment–angle curve (docs/plasticity.md).
//!
//! The smallest disc, `Sheet::disc(1.0)` (7 beads, 6 interior hinges), is kept flat except for
//! the wing bead d of one hinge, which is rotated about that hinge's shared edge b–c: the driven
//! hinge's angle is then exactly the rotation angle. Other hinges touching d bend too (and may
//! yield); only the driven hinge's energy and state are examined. Each increment calls the real
//! `Bending::add_forces_checked(.., plastic_update = true)`, as the integrator does once per step,
//! and the moment M = dE/dθ of the driven hinge is measured by a central difference of
//! `hinge_energy` at the frozen plastic state.

use crumple::energy::bending::Bending;
use crumple::energy::plasticity::PlasticLaw;
use crumple::sheet::{Sheet, Topology};
use crumple::Vec3;
use glam::DQuat;

const KAPPA: f64 = 11.0;
const YIELD_DEG: f64 = 10.0;
const S: f64 = 0.5;
/// Drive increment (degrees).
const STEP_DEG: f64 = 0.25;
/// Turning points of the drive (degrees), from the flat virgin hinge at 0.
const PATH_DEG: [f64; 5] = [40.0, 0.0, 40.0, 60.0, -30.0];
/// Central-difference half-step for M = dE/dθ (radians).
const DELTA: f64 = 1e-5;

fn law(hardening: f64) -> PlasticLaw {
    PlasticLaw {
        yield_angle: YIELD_DEG.to_radians(),
        hardening,
    }
}

/// A sheet with one driven hinge.
struct Rig {
    sheet: Sheet,
    /// Index of the driven hinge in topology order.
    h: usize,
    b: Vec3,
    axis: Vec3,
    d: usize,
}

impl Rig {
    fn new() -> Self {
        let sheet = Sheet::disc(1.0);
        assert_eq!(sheet.beads(), 7);
        let h = 0;
        let [_, b, c, d] = sheet.topology.hinges[h].map(|k| k as usize);
        let b_pos = sheet.flat[b];
        let axis = (sheet.flat[c] - b_pos).normalize();
        Rig {
            sheet,
            h,
            b: b_pos,
            axis,
            d,
        }
    }

    fn topo(&self) -> &Topology {
        &self.sheet.topology
    }

    /// Positions with the driven hinge folded to θ (radians): d rotated by θ about b→c.
    fn positions(&self, theta: f64) -> Vec<Vec3> {
        let mut x = self.sheet.flat.clone();
        let rot = DQuat::from_axis_angle(self.axis, theta);
        x[self.d] = self.b + rot * (self.sheet.flat[self.d] - self.b);
        x
    }

    /// M = dE_h/dθ of the driven hinge at the frozen plastic state, by central difference.
    fn moment(&self, bend: &Bending, theta: f64) -> f64 {
        let ep = bend.hinge_energy(self.topo(), &self.positions(theta + DELTA), self.h);
        let em = bend.hinge_energy(self.topo(), &self.positions(theta - DELTA), self.h);
        (ep - em) / (2.0 * DELTA)
    }

    /// The same moment from the force that `add_forces_checked` scatters to bead d, in a copy of
    /// the topology holding only the driven hinge (so no other hinge adds to d's force):
    /// M = −F_d · ∂x_d/∂θ with ∂x_d/∂θ = axis × (x_d − x_b).
    fn moment_from_force(&self, bend: &Bending, theta: f64) -> f64 {
        let topo = self.topo().with_only_hinge(self.h);
        let mut one = Bending::new(bend.kappa, bend.plastic, 1);
        one.theta_p = vec![bend.theta_p[self.h]];
        one.yield_now = vec![bend.yield_now[self.h]];
        let x = self.positions(theta);
        let mut f = vec![Vec3::ZERO; x.len()];
        one.add_forces_checked(&topo, &x, &mut f, false).unwrap();
        -f[self.d].dot(self.axis.cross(x[self.d] - self.b))
    }
}

/// One recorded point of the drive.
#[derive(Debug, Clone, Copy)]
struct Point {
    /// Index of the path segment (0-based) this point belongs to.
    seg: usize,
    theta: f64,
    /// Measured hinge angle (from the geometry).
    theta_meas: f64,
    m: f64,
    m_force: f64,
    m_analytic: f64,
    phi_analytic: f64,
    theta_p: f64,
    yield_now: f64,
}

/// Drives the hinge along `PATH_DEG` in `STEP_DEG` increments with the paper's s = 1/2.
fn drive() -> (Rig, Vec<Point>) {
    drive_with(law(S))
}

/// Drives the hinge along `PATH_DEG` in `STEP_DEG` increments, recording every increment.
fn drive_with(law: PlasticLaw) -> (Rig, Vec<Point>) {
    let rig = Rig::new();
    let mut bend = Bending::new(KAPPA, Some(law), rig.topo().hinges.len());
    let mut pts = Vec::new();
    let mut turning: Vec<f64> = Vec::new();
    let mut from = 0.0f64;
    for (seg, &to_deg) in PATH_DEG.iter().enumerate() {
        let n = ((to_deg - from).abs() / STEP_DEG).round() as usize;
        for k in 1..=n {
            let theta = (from + (to_deg - from) * k as f64 / n as f64).to_radians();
            let x = rig.positions(theta);
            let mut f = vec![Vec3::ZERO; x.len()];
            bend.add_forces_checked(rig.topo(), &x, &mut f, true)
                .unwrap();
            let mut hist = turning.clone();
            hist.push(theta);
            let phi = law.analytic_elastic_angle(&hist);
            pts.push(Point {
                seg,
                theta,
                theta_meas: bend.hinge_angles(rig.topo(), &x)[rig.h],
                m: rig.moment(&bend, theta),
                m_force: rig.moment_from_force(&bend, theta),
                m_analytic: KAPPA * phi.sin(),
                phi_analytic: phi,
                theta_p: bend.theta_p[rig.h],
                yield_now: bend.yield_now[rig.h],
            });
        }
        turning.push(to_deg.to_radians());
        from = to_deg;
    }
    (rig, pts)
}

/// Least-squares slope of y against x.
fn slope(xy: impl Iterator<Item = (f64, f64)>) -> f64 {
    let v: Vec<(f64, f64)> = xy.collect();
    assert!(v.len() >= 3, "too few points to fit a slope");
    let n = v.len() as f64;
    let mx = v.iter().map(|p| p.0).sum::<f64>() / n;
    let my = v.iter().map(|p| p.1).sum::<f64>() / n;
    let sxy: f64 = v.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = v.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    sxy / sxx
}

fn deg(d: f64) -> f64 {
    d.to_radians()
}

/// Points of segment `seg` with θ strictly inside (lo, hi) degrees.
fn window(pts: &[Point], seg: usize, lo: f64, hi: f64) -> impl Iterator<Item = &Point> + '_ {
    pts.iter()
        .filter(move |p| p.seg == seg && p.theta > deg(lo) && p.theta < deg(hi))
}

/// The elastic angle recovered from a measured moment (|φ| < π/2 throughout this drive).
fn phi_of(m: f64) -> f64 {
    (m / KAPPA).asin()
}

#[test]
fn drive_is_what_it_claims() {
    let (rig, pts) = drive();
    // The driven hinge is interior and flat at rest, and the rotation of d sets its angle
    // exactly, with the sign convention of the crate (θ > 0: right-handed about b→c).
    let flat = Bending::new(KAPPA, None, rig.topo().hinges.len());
    assert!(flat.hinge_angles(rig.topo(), &rig.sheet.flat)[rig.h].abs() < 1e-15);
    for p in &pts {
        assert!(
            (p.theta_meas - p.theta).abs() < 1e-13,
            "θ {} measured {}",
            p.theta,
            p.theta_meas
        );
    }
    assert_eq!(pts.len(), (40 + 40 + 40 + 20 + 90) * 4);
}

#[test]
fn moment_matches_analytic_curve_everywhere() {
    // s = 1/2 is the paper's law; s = 1/4 also tells isotropic hardening from a yield criterion
    // on the total angle, which coincide for s = 1/2 (reverse yield at θ = −θy either way).
    for s in [S, 0.25] {
        check_against_analytic(s);
    }
}

fn check_against_analytic(s: f64) {
    let (_, pts) = drive_with(law(s));
    let mut worst = 0.0f64;
    for p in &pts {
        let tol = 1e-6 * p.m_analytic.abs() + 1e-9 * KAPPA;
        let err = (p.m - p.m_analytic).abs();
        worst = worst.max(err / p.m_analytic.abs().max(1e-3 * KAPPA));
        assert!(
            err <= tol,
            "segment {} θ = {:.3}°: M = {} but analytic {} (θ_p = {:.6}°)",
            p.seg,
            p.theta.to_degrees(),
            p.m,
            p.m_analytic,
            p.theta_p.to_degrees()
        );
        // The force the integrator sees carries the same moment.
        assert!(
            (p.m_force - p.m_analytic).abs() <= tol,
            "θ = {:.3}°: moment from force {} vs analytic {}",
            p.theta.to_degrees(),
            p.m_force,
            p.m_analytic
        );
        // And the plastic state itself is the analytic one.
        assert!((p.theta_p - (p.theta - p.phi_analytic)).abs() < 1e-12);
        assert!(p.phi_analytic.abs() <= p.yield_now + 1e-12);
    }
    eprintln!(
        "s = {s}: worst relative moment error {worst:.2e} over {} points",
        pts.len()
    );
}

#[test]
fn first_loading_slope_halves_beyond_yield() {
    let (_, pts) = drive();
    // dφ/dθ: 1 below yield, s beyond it (φ = asin(M/κ̃) removes the sin of the energy).
    let below = slope(window(&pts, 0, 0.0, YIELD_DEG).map(|p| (p.theta, phi_of(p.m))));
    let above = slope(window(&pts, 0, YIELD_DEG, 40.1).map(|p| (p.theta, phi_of(p.m))));
    assert!((below - 1.0).abs() < 1e-6, "elastic dφ/dθ = {below}");
    assert!((above - S).abs() < 1e-6, "plastic dφ/dθ = {above}");
    // The raw tangent stiffness dM/dθ just either side of the yield angle halves (up to the
    // cos φ of the energy, equal on both sides at yield to within the windows' 3.5° width).
    let kb = slope(window(&pts, 0, 6.0, YIELD_DEG + 0.01).map(|p| (p.theta, p.m)));
    let ka = slope(window(&pts, 0, YIELD_DEG - 0.01, 14.0).map(|p| (p.theta, p.m)));
    assert!(
        (kb / KAPPA - 1.0).abs() < 0.02,
        "elastic stiffness {kb} vs κ̃ = {KAPPA}"
    );
    let ratio = ka / kb;
    assert!(
        (ratio - S).abs() < 0.01,
        "stiffness ratio beyond yield {ratio}, expected {S}"
    );
    // No plastic flow before the yield angle; flow from the first increment past it.
    for p in window(&pts, 0, 0.0, YIELD_DEG + 1e-9) {
        assert_eq!(
            p.theta_p,
            0.0,
            "plastic flow at θ = {}°",
            p.theta.to_degrees()
        );
    }
    let first = window(&pts, 0, YIELD_DEG + 1e-9, 90.0).next().unwrap();
    let expect = (1.0 - S) * (first.theta - deg(YIELD_DEG));
    assert!((first.theta_p - expect).abs() < 1e-12);
}

#[test]
fn unloading_is_elastic_at_full_stiffness_and_leaves_the_permanent_set() {
    let (_, pts) = drive();
    let set = (1.0 - S) * (deg(40.0) - deg(YIELD_DEG));
    let unload: Vec<&Point> = pts.iter().filter(|p| p.seg == 1).collect();
    for p in &unload {
        assert!(
            (p.theta_p - set).abs() < 1e-12,
            "θ_p moved while unloading at θ = {}°",
            p.theta.to_degrees()
        );
    }
    // Permanent set (1 − s)(θmax − θy) = 15°.
    let end = unload.last().unwrap();
    assert_eq!(end.theta, 0.0);
    assert!(
        (end.theta_p - deg(15.0)).abs() < 1e-12,
        "permanent set {}°",
        end.theta_p.to_degrees()
    );
    assert!(
        (phi_of(end.m) + deg(15.0)).abs() < 1e-9,
        "moment at θ = 0 after unloading {}",
        end.m
    );
    // The unloaded hinge is moment-free at θ = θ_p: locate the zero crossing of M.
    let w = unload
        .windows(2)
        .find(|w| w[0].m > 0.0 && w[1].m <= 0.0)
        .expect("M changes sign while unloading");
    let (t0, t1, m0, m1) = (w[0].theta, w[1].theta, w[0].m, w[1].m);
    let zero = t0 + (t1 - t0) * m0 / (m0 - m1);
    assert!(
        (zero - set).abs() < 1e-8,
        "M = 0 at θ = {}°, not at the set",
        zero.to_degrees()
    );
    // Unloading slope is the full κ̃: dφ/dθ = 1 over the whole branch, dM/dθ = κ̃ at φ ≈ 0.
    let dphi = slope(unload.iter().map(|p| (p.theta, phi_of(p.m))));
    assert!((dphi - 1.0).abs() < 1e-6, "unloading dφ/dθ = {dphi}");
    let k0 = slope(window(&pts, 1, 13.0, 17.0).map(|p| (p.theta, p.m)));
    assert!(
        (k0 / KAPPA - 1.0).abs() < 1e-3,
        "unloading stiffness {k0} vs κ̃ = {KAPPA}"
    );
}

#[test]
fn reloading_is_elastic_up_to_the_earlier_maximum() {
    let (_, pts) = drive();
    let set = (1.0 - S) * (deg(40.0) - deg(YIELD_DEG));
    let phi_c = deg(YIELD_DEG) + S * (deg(40.0) - deg(YIELD_DEG));
    let reload: Vec<&Point> = pts.iter().filter(|p| p.seg == 2).collect();
    for p in &reload {
        assert!(
            (p.theta_p - set).abs() < 1e-12,
            "yielded on reloading at θ = {}°",
            p.theta.to_degrees()
        );
        assert!((p.yield_now - phi_c).abs() < 1e-12);
    }
    // Well past the original 10° yield angle, still elastic: slope 1 in φ over the whole branch.
    let dphi = slope(reload.iter().map(|p| (p.theta, phi_of(p.m))));
    assert!((dphi - 1.0).abs() < 1e-6, "reloading dφ/dθ = {dphi}");
    // Back at θmax the moment is the one reached on first loading.
    let m_first = pts
        .iter()
        .find(|p| p.seg == 0 && (p.theta - deg(40.0)).abs() < 1e-12)
        .unwrap()
        .m;
    let m_again = reload.last().unwrap().m;
    assert!(
        (m_again - m_first).abs() < 1e-9 * KAPPA,
        "M(40°) {m_first} then {m_again}"
    );
    // One increment beyond θmax it flows again, on the continued hardening line (slope s).
    let further: Vec<&Point> = pts.iter().filter(|p| p.seg == 3).collect();
    let next = further[0];
    assert!((next.theta_p - set - (1.0 - S) * (next.theta - deg(40.0))).abs() < 1e-12);
    let dphi = slope(further.iter().map(|p| (p.theta, phi_of(p.m))));
    assert!((dphi - S).abs() < 1e-6, "further plastic dφ/dθ = {dphi}");
    let end = further.last().unwrap();
    assert!((end.theta_p - (1.0 - S) * (deg(60.0) - deg(YIELD_DEG))).abs() < 1e-12);
}

#[test]
fn reverse_loading_yields_at_minus_the_hardened_yield_angle() {
    let (_, pts) = drive();
    // After 60°: θ_p = 25°, φ_c = 35°. Isotropic hardening: reverse yield at φ = −φ_c = −35°,
    // i.e. θ = −10° (kinematic hardening would yield at φ = φ_c − 2θy = 15°, θ = 40°; a yield
    // angle reset to θy at φ = −10°, θ = 15°). For s = 1/2, θ_p − φ_c = −θy whatever θmax.
    let tp = (1.0 - S) * (deg(60.0) - deg(YIELD_DEG));
    let pc = deg(YIELD_DEG) + S * (deg(60.0) - deg(YIELD_DEG));
    let theta_rev = tp - pc;
    assert!((theta_rev - deg(-10.0)).abs() < 1e-12);
    let rev: Vec<&Point> = pts.iter().filter(|p| p.seg == 4).collect();
    for p in rev.iter().filter(|p| p.theta >= theta_rev - 1e-12) {
        assert!(
            (p.theta_p - tp).abs() < 1e-12,
            "reverse flow already at θ = {}°",
            p.theta.to_degrees()
        );
    }
    let dphi = slope(
        rev.iter()
            .filter(|p| p.theta > theta_rev)
            .map(|p| (p.theta, phi_of(p.m))),
    );
    assert!((dphi - 1.0).abs() < 1e-6, "reverse elastic dφ/dθ = {dphi}");
    let beyond: Vec<&&Point> = rev.iter().filter(|p| p.theta < theta_rev - 1e-9).collect();
    assert!(
        beyond[0].theta_p < tp - 1e-6,
        "no reverse flow past θ = −10°"
    );
    let dphi = slope(beyond.iter().map(|p| (p.theta, phi_of(p.m))));
    assert!((dphi - S).abs() < 1e-6, "reverse plastic dφ/dθ = {dphi}");
    // At −30°: e = 20°, θ_p = 25° − 10° = 15°, φ_c = 45°, M = −κ̃ sin 45°.
    let end = rev.last().unwrap();
    assert!((end.theta - deg(-30.0)).abs() < 1e-12);
    assert!(
        (end.theta_p - deg(15.0)).abs() < 1e-12,
        "θ_p = {}°",
        end.theta_p.to_degrees()
    );
    assert!(
        (end.yield_now - deg(45.0)).abs() < 1e-12,
        "φ_c = {}°",
        end.yield_now.to_degrees()
    );
    assert!((end.m + KAPPA * deg(45.0).sin()).abs() < 1e-6 * KAPPA);
}
