//! Dihedral bending κ̃(1 − cos(θ − θ_p)) of every hinge; θ_p = 0 for an elastic sheet, where the
//! term is Seung & Nelson's κ̃(1 − n₁·n₂). With plasticity each hinge carries (θ_p, φ_c), updated
//! by the return map of [`super::plasticity`].
//!
//! Forces are scattered hinge by hinge, block by block of the topology (strips of lattice rows in
//! two classes, no bead shared by two blocks of a class), so the scatter is parallel, free of
//! atomics, and every bead sums its hinge forces in one order whatever the number of threads.
//!
//! **The fused bonded loop** ([`Bending::add_bonded_forces`]), used by every step: while a hinge's
//! four beads are in registers, it also adds the spring of its shared edge b–c (every interior
//! bond is exactly one hinge's edge) and the triangle barrier of the triangles it owns
//! (`Topology::hinge_owns`); rim bonds and lone triangles follow serially. It computes exactly the
//! terms of `stretching.rs`, `bending.rs` and `triangle_barrier.rs` (their own `add_forces` stay
//! the references, tested against finite differences), with one sweep over the beads instead of
//! three; a test checks the two agree.

use super::dihedral::{hinge_geometry, HingeLanes, Lanes3, LANES};
use super::plasticity::PlasticLaw;
use super::stretching::{spring_force, spring_force_along};
use super::{EnergyTerm, Fault, TriangleBarrier};
use crate::par::{det_sum, weighted_piece, SharedMut, Team};
use crate::sheet::Topology;
use crate::Vec3;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What the hinge loop adds besides bending (nothing, for the bending term alone).
#[derive(Clone, Copy, Default)]
struct Fused<'a> {
    springs: Option<f64>,
    barrier: Option<&'a TriangleBarrier>,
}

#[derive(Debug, Clone)]
pub struct Bending {
    /// Lattice dihedral constant κ̃.
    pub kappa: f64,
    /// The plastic law, or `None` for an elastic sheet.
    pub plastic: Option<PlasticLaw>,
    /// Plastic rest angle per hinge (topology order); empty when elastic.
    pub theta_p: Vec<f64>,
    /// Current yield angle φ_c per hinge; empty when elastic.
    pub yield_now: Vec<f64>,
}

impl Bending {
    pub fn new(kappa: f64, plastic: Option<PlasticLaw>, hinges: usize) -> Self {
        let (theta_p, yield_now) = match plastic {
            Some(law) => (vec![0.0; hinges], vec![law.yield_angle; hinges]),
            None => (Vec::new(), Vec::new()),
        };
        Bending {
            kappa,
            plastic,
            theta_p,
            yield_now,
        }
    }

    #[inline(always)]
    fn rest(&self, h: usize) -> f64 {
        if self.theta_p.is_empty() {
            0.0
        } else {
            self.theta_p[h]
        }
    }

    /// Energy of hinge h (0 for a degenerate hinge, whose angle is undefined).
    #[inline(always)]
    pub fn hinge_energy(&self, topo: &Topology, x: &[Vec3], h: usize) -> f64 {
        let [a, b, c, d] = topo.hinges[h].map(|k| x[k as usize]);
        match hinge_geometry(a, b, c, d) {
            Some(g) => {
                let tp = self.rest(h);
                let (sp, cp) = tp.sin_cos();
                self.kappa * (1.0 - (g.cos * cp + g.sin * sp))
            }
            None => 0.0,
        }
    }

    /// Hinge angles θ in topology order.
    pub fn hinge_angles(&self, topo: &Topology, x: &[Vec3]) -> Vec<f64> {
        (0..topo.hinges.len())
            .into_par_iter()
            .map(|h| {
                let [a, b, c, d] = topo.hinges[h].map(|k| x[k as usize]);
                hinge_geometry(a, b, c, d).map_or(0.0, |g| g.theta())
            })
            .collect()
    }

    /// The energy plastic flow has dissipated so far ([`PlasticLaw::plastic_work`]); 0 when
    /// elastic.
    pub fn plastic_work(&self) -> f64 {
        self.plastic
            .map_or(0.0, |law| law.plastic_work(self.kappa, &self.yield_now))
    }

    /// Adds the bending forces; with `plastic_update` applies the return map first.
    pub fn add_forces_checked(
        &mut self,
        topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
        plastic_update: bool,
    ) -> Result<(), Fault> {
        let law = if plastic_update { self.plastic } else { None };
        let state = (
            SharedMut(self.theta_p.as_mut_ptr()),
            SharedMut(self.yield_now.as_mut_ptr()),
        );
        // SAFETY: `state` points into vectors borrowed mutably for the whole call.
        unsafe { self.scatter(topo, x, f, state, law, Fused::default()) }
    }

    /// Bending, stretching (spring constant `k`) and the triangle barrier in one loop (see the
    /// module doc); with `plastic_update` applies the return map first.
    pub fn add_bonded_forces(
        &mut self,
        topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
        plastic_update: bool,
        k: f64,
        barrier: &TriangleBarrier,
    ) -> Result<(), Fault> {
        let law = if plastic_update { self.plastic } else { None };
        let state = (
            SharedMut(self.theta_p.as_mut_ptr()),
            SharedMut(self.yield_now.as_mut_ptr()),
        );
        let fused = Fused {
            springs: Some(k),
            barrier: barrier.form.is_some().then_some(barrier),
        };
        // SAFETY: `state` points into vectors borrowed mutably for the whole call.
        unsafe { self.scatter(topo, x, f, state, law, fused) }?;
        for &[i, j] in &topo.rim_bonds {
            let (i, j) = (i as usize, j as usize);
            let fi = spring_force(k, x[i], x[j]);
            f[i] += fi;
            f[j] -= fi;
        }
        if barrier.form.is_some() {
            for &t in &topo.lone_triangles {
                let mut ft = [Vec3::ZERO; 3];
                if barrier.triangle(x, t, Some(&mut ft)) > 0.0 {
                    for (m, &i) in t.iter().enumerate() {
                        f[i as usize] += ft[m];
                    }
                }
            }
        }
        Ok(())
    }

    /// The hinge loop. Writes the plastic state only when `law` is given.
    ///
    /// # Safety
    /// With `law = Some(..)`, `state` must point to the hinge state vectors with no other access
    /// to them during the call.
    unsafe fn scatter(
        &self,
        topo: &Topology,
        x: &[Vec3],
        f: &mut [Vec3],
        state: (SharedMut<f64>, SharedMut<f64>),
        law: Option<PlasticLaw>,
        fused: Fused,
    ) -> Result<(), Fault> {
        // The topology's indices are below its bead count; the writes below rely on it.
        assert!(x.len() == f.len() && topo.adj_start.len() == x.len() + 1);
        let ctx = HingeLoop {
            topo,
            x,
            f: SharedMut(f.as_mut_ptr()),
            state,
            law,
            kappa: self.kappa,
            elastic: self.theta_p.is_empty(),
            springs: fused.springs,
            barrier: fused.barrier,
            barrier_rc2: fused
                .barrier
                .and_then(|b| b.form)
                .map_or(0.0, |f| f.cutoff() * f.cutoff()),
        };
        let bad = AtomicUsize::new(usize::MAX);
        let team = Team::current();
        for (class, prefix) in topo
            .hinge_run_blocks
            .classes
            .iter()
            .zip(&topo.hinge_block_prefix)
        {
            // Each piece is a contiguous stretch of blocks holding about its share of the
            // hinges (blocks are strips of rows: shorter towards the rim).
            team.run(|piece| {
                let mine = weighted_piece(class.len(), |k| prefix[k], piece, team.pieces());
                for block in &class[mine] {
                    // SAFETY: blocks of a class share no bead, each hinge is in one block, and
                    // the caller gives exclusive access to the hinge state.
                    if let Some(h) = unsafe { ctx.block(block.clone()) } {
                        bad.fetch_min(h, Ordering::Relaxed);
                    }
                }
            });
        }
        match bad.into_inner() {
            usize::MAX => Ok(()),
            hinge => Err(Fault::DegenerateTriangle { hinge }),
        }
    }
}

/// What one block of the hinge loop needs.
struct HingeLoop<'a> {
    topo: &'a Topology,
    x: &'a [Vec3],
    f: SharedMut<Vec3>,
    state: (SharedMut<f64>, SharedMut<f64>),
    law: Option<PlasticLaw>,
    kappa: f64,
    elastic: bool,
    springs: Option<f64>,
    barrier: Option<&'a TriangleBarrier>,
    barrier_rc2: f64,
}

// SAFETY: the raw pointers are only written at indices no other task touches (see `block`).
unsafe impl Sync for HingeLoop<'_> {}

impl HingeLoop<'_> {
    /// The hinge runs `runs` of one block (`Topology::hinge_run_blocks`), in order; returns the
    /// smallest degenerate hinge. Picks the widest vector instructions the CPU has: the
    /// arithmetic is the same, lane by lane, so are the bits.
    ///
    /// # Safety
    /// No other task may touch the beads or hinges of the block during the call.
    unsafe fn block(&self, runs: Range<usize>) -> Option<usize> {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return self.block_avx512(runs);
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return self.block_avx2(runs);
            }
        }
        self.block_lanes::<false>(runs)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn block_avx512(&self, runs: Range<usize>) -> Option<usize> {
        self.block_lanes::<true>(runs)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn block_avx2(&self, runs: Range<usize>) -> Option<usize> {
        self.block_lanes::<false>(runs)
    }

    /// The runs of `runs` in order, [`LANES`] hinges at a time: eight hinges of a run straight
    /// from contiguous memory, the rest of a run (and runs of one) gathered eight at a time.
    /// Returns the smallest degenerate hinge, if any.
    #[inline(always)]
    unsafe fn block_lanes<const AVX512: bool>(&self, runs: Range<usize>) -> Option<usize> {
        let n = self.x.len();
        let mut bad = None;
        let mut pending = [0usize; LANES];
        let mut np = 0;
        // Made once per block: zeroing it per group of eight cost as much as a tenth of the loop.
        let mut scratch = Scratch::default();
        for run in &self.topo.hinge_runs[runs] {
            let mut k = 0;
            if run.len as usize >= LANES {
                // What lets the run's scatter write without bounds checks.
                assert!(run
                    .beads
                    .iter()
                    .all(|&b| b as usize + run.len as usize <= n));
            }
            while (run.len - k) as usize >= LANES {
                let ids = std::array::from_fn(|l| run.hinge(k + l as u32));
                // SAFETY: the run's beads are in bounds (asserted) and the caller's.
                unsafe {
                    self.lanes::<AVX512>(
                        &ids,
                        LANES,
                        Some(run.beads.map(|b| b + k)),
                        &mut bad,
                        &mut scratch,
                    )
                };
                k += LANES as u32;
            }
            while k < run.len {
                pending[np] = run.hinge(k);
                np += 1;
                k += 1;
                if np == LANES {
                    // SAFETY: as above.
                    unsafe { self.lanes::<AVX512>(&pending, LANES, None, &mut bad, &mut scratch) };
                    np = 0;
                }
            }
        }
        if np > 0 {
            // SAFETY: as above.
            unsafe { self.lanes::<AVX512>(&pending, np, None, &mut bad, &mut scratch) };
        }
        bad
    }

    /// The first `len` hinges of `ids`: geometry, forces, edge springs and barrier screens in
    /// vector lanes, then the scatter. With `run` (the beads of lane 0 of a run, `len` =
    /// [`LANES`]) the forces go to each role's eight beads as one contiguous stretch, role after
    /// role; otherwise hinge by hinge (a short group repeats its last hinge in the unused lanes).
    ///
    /// # Safety
    /// As for [`Self::block`]; a run's beads `run[r]..run[r] + LANES` must lie in `x`.
    #[inline(always)]
    unsafe fn lanes<const AVX512: bool>(
        &self,
        ids: &[usize; LANES],
        len: usize,
        run: Option<[u32; 4]>,
        bad: &mut Option<usize>,
        scratch: &mut Scratch,
    ) {
        let (x, fp) = (self.x, self.f);
        let Scratch {
            lanes,
            fs,
            t,
            de,
            owns,
            screen,
            idx,
        } = scratch;
        let rc2 = self.barrier_rc2;
        for l in 0..LANES {
            let h = ids[l.min(len - 1)];
            owns[l] = self.topo.hinge_owns[h];
            idx[l] = match run {
                Some(b) => b.map(|b| b + l as u32),
                None => self.topo.hinges[h],
            };
        }
        match run {
            Some(b) => lanes.fill_run::<AVX512>(x, b),
            None => lanes.fill(x, idx),
        }
        // dE/dθ = κ̃ sin(θ − θ_p).
        if self.elastic {
            for (de, &sin) in de.iter_mut().zip(&lanes.sin) {
                *de = self.kappa * sin;
            }
        } else {
            let (tp, yn) = self.state;
            // sin and cos of a rest angle; a hinge that never yielded has θ_p = +0 exactly.
            let rest = |theta_p: f64| {
                if theta_p.to_bits() == 0 {
                    (0.0, 1.0)
                } else {
                    theta_p.sin_cos()
                }
            };
            for l in (0..LANES).take(len) {
                let (sin, cos, h) = (lanes.sin[l], lanes.cos[l], ids[l]);
                // SAFETY: hinge h is visited by exactly one task; written only with a law.
                let (sp, cp) = unsafe {
                    let (mut sp, mut cp) = rest(*tp.get(h));
                    if let Some(law) = self.law {
                        if lanes.ok[l]
                            && law.return_map_screened(sin, cos, (sp, cp), tp.get(h), yn.get(h))
                        {
                            (sp, cp) = rest(*tp.get(h));
                        }
                    }
                    (sp, cp)
                };
                de[l] = self.kappa * (sin * cp - cos * sp);
            }
        }
        for (l, &de) in de.iter().enumerate() {
            for (t, grad) in t.iter_mut().zip(&lanes.grad) {
                t.set(l, grad.get(l) * de);
            }
        }
        if let Some(k) = self.springs {
            for l in 0..LANES {
                fs.set(
                    l,
                    spring_force_along(k, lanes.edge.get(l), lanes.edge_len[l]),
                );
            }
        }
        if self.barrier.is_some() {
            // The barrier's own screen, from the hinge's cross products: almost every
            // triangle stops here without touching memory again.
            for l in 0..LANES {
                screen[l] = ((owns[l] & 1)
                    * u8::from(lanes.area2[0][l] < rc2 * lanes.longest2[0][l]))
                    | ((owns[l] & 2) * u8::from(lanes.area2[1][l] < rc2 * lanes.longest2[1][l]));
            }
        }
        let springs = self.springs.map(|_| &*fs);
        match run {
            Some(b) if lanes.ok.iter().all(|&ok| ok) => {
                // SAFETY: the caller's bounds; no two blocks of a class share a bead.
                unsafe {
                    let b = b.map(|b| b as usize);
                    t[0].sub_from_run::<AVX512>(fp.0, b[0], None);
                    t[3].sub_from_run::<AVX512>(fp.0, b[3], None);
                    t[1].sub_from_run::<AVX512>(fp.0, b[1], springs.map(|s| (s, 1.0)));
                    t[2].sub_from_run::<AVX512>(fp.0, b[2], springs.map(|s| (s, -1.0)));
                }
            }
            _ => {
                for l in (0..LANES).take(len) {
                    if !lanes.ok[l] {
                        continue;
                    }
                    let [ia, ib, ic, id] = idx[l].map(|i| i as usize);
                    // SAFETY: no two blocks of a class share a bead; b and c are the hinge's.
                    unsafe {
                        *fp.get(ia) -= t[0].get(l);
                        *fp.get(id) -= t[3].get(l);
                        if self.springs.is_some() {
                            // The same two sums as `f -= t; f += fb`, in that order.
                            let (pb, pc) = (fp.get(ib), fp.get(ic));
                            *pb = *pb - t[1].get(l) + fs.get(l);
                            *pc = *pc - t[2].get(l) - fs.get(l);
                        } else {
                            *fp.get(ib) -= t[1].get(l);
                            *fp.get(ic) -= t[2].get(l);
                        }
                    }
                }
            }
        }
        for l in (0..LANES).take(len) {
            if !lanes.ok[l] {
                let h = ids[l];
                *bad = Some(bad.map_or(h, |b: usize| b.min(h)));
                continue;
            }
            if screen[l] != 0 {
                let [ia, ib, ic, id] = idx[l].map(|i| i as usize);
                let bar = self.barrier.expect("screened only with a barrier");
                for (bit, tri) in [(1, [ia, ib, ic]), (2, [id, ic, ib])] {
                    let mut ft = [Vec3::ZERO; 3];
                    if screen[l] & bit != 0
                        && bar.triangle(x, tri.map(|i| i as u32), Some(&mut ft)) > 0.0
                    {
                        for (m, &i) in tri.iter().enumerate() {
                            // SAFETY: as above; the triangle's beads are the hinge's.
                            unsafe { *fp.get(i) += ft[m] };
                        }
                    }
                }
            }
        }
    }
}

/// The hinge loop's lane buffers (every field written before it is read, per group of eight).
///
/// Page-aligned, which makes the compiler realign the loop's whole stack frame: these 2.6 KB
/// are stored and reloaded for every eight hinges, between the loads of positions and the
/// stores of forces, and where they fell in a page depended on the caller's stack depth. At
/// some depths the loop ran 15–25% slower (4K aliasing of loads with pending stores is the
/// likely mechanism; docs/performance.md, "The fused bonded loop"); with the frame on a page
/// boundary it runs at the fast end whatever the caller.
#[derive(Default)]
#[repr(C, align(4096))]
struct Scratch {
    lanes: HingeLanes,
    fs: Lanes3,
    t: [Lanes3; 4],
    de: [f64; LANES],
    owns: [u8; LANES],
    screen: [u8; LANES],
    idx: [[u32; 4]; LANES],
}

impl EnergyTerm for Bending {
    fn name(&self) -> &'static str {
        "bending"
    }

    fn energy(&self, topo: &Topology, x: &[Vec3]) -> f64 {
        det_sum(topo.hinges.len(), |h| self.hinge_energy(topo, x, h))
    }

    /// Forces at the frozen plastic state (no return map).
    fn add_forces(&self, topo: &Topology, x: &[Vec3], f: &mut [Vec3]) {
        let state = (
            SharedMut(self.theta_p.as_ptr() as *mut f64),
            SharedMut(self.yield_now.as_ptr() as *mut f64),
        );
        // SAFETY: without a law the state is only read.
        let _ = unsafe { self.scatter(topo, x, f, state, None, Fused::default()) };
    }

    /// Half of each hinge's energy to each bead of its shared edge, where the fold lives.
    fn add_bead_energies(&self, topo: &Topology, x: &[Vec3], e: &mut [f64]) {
        for (h, hinge) in topo.hinges.iter().enumerate() {
            let eh = 0.5 * self.hinge_energy(topo, x, h);
            e[hinge[1] as usize] += eh;
            e[hinge[2] as usize] += eh;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::testing::*;
    use crate::sheet::Sheet;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(16))]
        #[test]
        fn elastic_forces_are_minus_gradient(seed in 0u64..1000, amp in 0.05f64..0.4) {
            let s = Sheet::disc(2.5);
            let x = crate::system::jiggled(&s.flat, amp, seed);
            let t = Bending::new(11.0, None, s.topology.hinges.len());
            prop_assert_eq!(check_term(&t, &s.topology, &x, 1e-6), Ok(()));
        }

        #[test]
        fn plastic_forces_are_minus_gradient(seed in 0u64..1000, amp in 0.05f64..0.4) {
            let s = Sheet::disc(2.5);
            let x = crate::system::jiggled(&s.flat, amp, seed);
            let law = PlasticLaw { yield_angle: 0.05, hardening: 0.5 };
            let mut t = Bending::new(11.0, Some(law), s.topology.hinges.len());
            // Yield the hinges at x, then check the frozen-state forces at x.
            let mut f = vec![Vec3::ZERO; x.len()];
            t.add_forces_checked(&s.topology, &x, &mut f, true).unwrap();
            prop_assert!(t.theta_p.iter().any(|&p| p != 0.0));
            let y = crate::system::jiggled(&x, 0.05, seed + 1);
            prop_assert_eq!(check_term(&t, &s.topology, &y, 1e-6), Ok(()));
        }
    }

    /// The fused loop gives the three terms' forces (to round-off: the order of sums differs),
    /// with springs, hinges and barrier all active.
    #[test]
    fn fused_bonded_loop_equals_the_separate_terms() {
        use crate::energy::{Stretching, WcaForm};
        let s = Sheet::disc(6.5);
        let topo = &s.topology;
        let x = crate::system::jiggled(&s.flat, 0.3, 5);
        let barrier = TriangleBarrier {
            form: Some(WcaForm {
                epsilon: 3.0,
                sigma: 0.6,
            }),
        };
        assert!(
            barrier.energy(topo, &x) > 0.0,
            "some triangle feels the barrier"
        );
        let law = crate::energy::plasticity::PlasticLaw {
            yield_angle: 0.05,
            hardening: 0.5,
        };
        let mut a = Bending::new(7.0, Some(law), topo.hinges.len());
        let mut b = a.clone();
        let k = 40.0;
        let mut fa = vec![Vec3::ZERO; x.len()];
        a.add_bonded_forces(topo, &x, &mut fa, true, k, &barrier)
            .unwrap();
        let mut fb = vec![Vec3::ZERO; x.len()];
        b.add_forces_checked(topo, &x, &mut fb, true).unwrap();
        Stretching { k }.add_forces(topo, &x, &mut fb);
        barrier.add_forces(topo, &x, &mut fb);
        assert_eq!(a.theta_p, b.theta_p);
        let fmax = fb.iter().map(|v| v.length()).fold(0.0, f64::max);
        for (p, q) in fa.iter().zip(&fb) {
            assert!((*p - *q).length() <= 1e-12 * fmax, "{p} vs {q}");
        }
    }

    /// The vector paths (AVX-512, AVX2, chosen at run time) and the baseline build of the same
    /// lane loop give the same bits, through both the run and the gather paths (a disc of
    /// radius 9.5 has runs of eight and more, and many shorter ones).
    #[test]
    fn vector_paths_match_the_scalar_hinge_loop_bit_for_bit() {
        use crate::energy::WcaForm;
        let s = Sheet::disc(9.5);
        let topo = &s.topology;
        let x = crate::system::jiggled(&s.flat, 0.3, 11);
        let barrier = TriangleBarrier {
            form: Some(WcaForm {
                epsilon: 3.0,
                sigma: 0.6,
            }),
        };
        let law = PlasticLaw {
            yield_angle: 0.05,
            hardening: 0.5,
        };
        let mut runs = Vec::new();
        for path in 0..2 {
            let mut b = Bending::new(7.0, Some(law), topo.hinges.len());
            let mut f = vec![Vec3::ZERO; x.len()];
            let state = (
                SharedMut(b.theta_p.as_mut_ptr()),
                SharedMut(b.yield_now.as_mut_ptr()),
            );
            let ctx = HingeLoop {
                topo,
                x: &x,
                f: SharedMut(f.as_mut_ptr()),
                state,
                law: Some(law),
                kappa: b.kappa,
                elastic: false,
                springs: Some(40.0),
                barrier: Some(&barrier),
                barrier_rc2: barrier.form.unwrap().cutoff().powi(2),
            };
            for class in &topo.hinge_run_blocks.classes {
                for block in class {
                    // SAFETY: one block at a time, state and forces borrowed for the test.
                    unsafe {
                        match path {
                            0 => ctx.block(block.clone()),
                            _ => ctx.block_lanes::<false>(block.clone()),
                        };
                    }
                }
            }
            runs.push((f, b.theta_p.clone()));
        }
        assert!(runs[0].1.iter().any(|&p| p != 0.0), "some hinge yielded");
        for r in &runs[1..] {
            assert!(runs[0]
                .0
                .iter()
                .zip(&r.0)
                .all(|(p, q)| p.to_array().map(f64::to_bits) == q.to_array().map(f64::to_bits)));
            assert!(runs[0]
                .1
                .iter()
                .zip(&r.1)
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
    }

    #[test]
    fn flat_sheet_has_no_bending() {
        let s = Sheet::disc(4.5);
        let t = Bending::new(1e3, None, s.topology.hinges.len());
        assert_eq!(t.energy(&s.topology, &s.flat), 0.0);
        let mut f = vec![Vec3::ZERO; s.beads()];
        t.add_forces(&s.topology, &s.flat, &mut f);
        assert!(f.iter().all(|v| v.length() == 0.0));
    }

    /// A single hinge folded by t has energy κ̃(1 − cos t) exactly.
    #[test]
    fn single_hinge_energy() {
        let s = Sheet::disc(1.0);
        let t = Bending::new(7.0, None, s.topology.hinges.len());
        let h = s.topology.hinges[0];
        let axis = (s.flat[h[2] as usize] - s.flat[h[1] as usize]).normalize();
        let b = s.flat[h[1] as usize];
        for ang in [0.1, 0.7, 2.0] {
            let mut x = vec![Vec3::ZERO; s.beads()];
            x.copy_from_slice(&s.flat);
            let rot = glam::DQuat::from_axis_angle(axis, ang);
            x[h[3] as usize] = b + rot * (x[h[3] as usize] - b);
            let e = t.hinge_energy(&s.topology, &x, 0);
            assert!((e - 7.0 * (1.0 - ang.cos())).abs() < 1e-12);
        }
    }
}
