//! The generic neighbour-loop driver: one loop for every pair physics,
//! monomorphised per visitor ([`PairVisitor`]), no dynamic dispatch inside.
//!
//! [`sweep`] visits every pair of the half list once and accumulates a
//! per-particle quantity of any type ([`Accum`]: a force, a density, a force
//! and a density rate together). [`compute_forces`] is the sweep of a
//! [`PairEvaluator`]: +F to i, −F to j, and the tallies of each force part.
//!
//! # Determinism
//! Pass A runs over the slabs of the neighbour list in parallel: each slab
//! visits its pairs in list order, adding the pair's contributions to i and
//! to j in a buffer of its own. Pass B sums, for every particle, the buffers
//! of the slabs that touched it, in slab order ([`crate::neighbour`] explains
//! the bins). Every particle's sum therefore runs in one fixed order, and the
//! per-slab tallies (virial, energy) are added in slab order: the result is
//! bitwise identical for any number of threads.
//!
//! # Pressure convention
//! The virial of each force part is kept separately,
//! W_part = Σ_{i<j} r_ij · F_ij^part (part = conservative, dissipative, random),
//! and the pressure reported in `summary.json` is
//! P = [Σ_i m_i v_i² + W_C + W_D + W_R] / (D V),
//! i.e. kinetic plus the virial of *all* pair-force parts, as LAMMPS `pair dpd`
//! reports it (its `ev_tally` uses the total pair force).
//!
//! # Pressure tensor by part
//! When a step asks for it ([`StepContext::stress`], set only while an
//! observable needs the stress), the sweep also tallies the full pair tensor
//! of each part, W_part,αβ = Σ_{i<j} r_ij,α F_ij,β, in [`ForceTally::stress`]
//! (row-major, index 3α + β); the pressure tensor is
//! P_αβ = (1/V)[Σ_i m_i v_i,α v_i,β + W_C,αβ + W_D,αβ + W_R,αβ]
//! (docs/physics.md, "Pressure and stress"): P_αβ is the flux of β-momentum across a
//! plane normal to α. Central pair forces (DPD, LJ, the SDPD `central` form)
//! give a symmetric tensor; the non-central SDPD forms do not (they do not
//! conserve angular momentum), and their transverse momentum flux P_yx is not
//! P_xy — which is why the tensor is kept whole. Off, the tally costs one
//! predictable branch per pair.

use crate::neighbour::{BIN, NeighbourList};
use crate::pair::{PairEvaluator, PairForce, PairGeom, StepContext, Vector};
use crate::system::{Particles, SimBox};
use rayon::prelude::*;

use crate::geom::{Tensor, add_outer};
use crate::reduce::ordered_sum;

/// Sums over all pairs of one force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceTally {
    /// Σ r_ij · F_ij of the conservative, dissipative and random parts.
    pub virial: [f64; 3],
    /// Potential energy of the conservative part.
    pub energy: f64,
    /// The pair tensors W_C, W_D, W_R (see the module doc), when asked for.
    pub stress: Option<[Tensor; 3]>,
}

impl ForceTally {
    /// An empty tally; with `stress`, it also sums the pair tensors.
    pub fn new(stress: bool) -> Self {
        ForceTally { stress: stress.then_some([[0.0; 9]; 3]), ..Default::default() }
    }
    pub fn add(&mut self, o: &ForceTally) {
        for k in 0..3 {
            self.virial[k] += o.virial[k];
        }
        self.energy += o.energy;
        if let (Some(s), Some(t)) = (self.stress.as_mut(), o.stress.as_ref()) {
            for (a, b) in s.iter_mut().flatten().zip(t.iter().flatten()) {
                *a += b;
            }
        }
    }
    /// Adds the virials of one pair's force parts (r_ij · F per part) and,
    /// when tallied, their tensors.
    #[inline(always)]
    pub fn add_pair<const D: usize>(&mut self, rij: &Vector<D>, pf: &PairForce<D>) {
        self.virial[0] += rij.dot(&pf.conservative);
        self.virial[1] += rij.dot(&pf.dissipative);
        self.virial[2] += rij.dot(&pf.random);
        self.energy += pf.energy;
        if let Some(s) = self.stress.as_mut() {
            add_outer(&mut s[0], rij, &pf.conservative);
            add_outer(&mut s[1], rij, &pf.dissipative);
            add_outer(&mut s[2], rij, &pf.random);
        }
    }
    pub fn virial_total(&self) -> f64 {
        self.virial[0] + self.virial[1] + self.virial[2]
    }
}

/// A per-particle sum the driver can accumulate.
pub trait Accum: Copy + Send + Sync {
    fn zero() -> Self;
    fn add(&mut self, o: &Self);
}

impl<const D: usize> Accum for Vector<D> {
    #[inline(always)]
    fn zero() -> Self {
        Vector::<D>::zeros()
    }
    #[inline(always)]
    fn add(&mut self, o: &Self) {
        *self += *o;
    }
}

impl Accum for f64 {
    #[inline(always)]
    fn zero() -> Self {
        0.0
    }
    #[inline(always)]
    fn add(&mut self, o: &Self) {
        *self += *o;
    }
}

/// What a sweep does with one pair (i, j) (storage indices, i < j in the
/// half list; r_ij = r_i − r_j under the minimum image, r² = |r_ij|²).
pub trait PairVisitor<const D: usize>: Sync {
    type Acc: Accum;
    /// Pairs at r² ≥ this are skipped before [`PairVisitor::visit`].
    fn range2(&self) -> f64;
    /// Whether the sweep's tallies sum the pair tensors ([`ForceTally::stress`]).
    fn tally_stress(&self) -> bool {
        false
    }
    /// The contributions to i and to j, or `None` for a pair that adds
    /// nothing; pair sums (virials, energies) go into `tally`.
    fn visit(
        &self,
        i: usize,
        j: usize,
        rij: Vector<D>,
        r2: f64,
        tally: &mut ForceTally,
    ) -> Option<(Self::Acc, Self::Acc)>;
}

/// Scratch space of the driver, kept between sweeps to avoid reallocation.
#[derive(Clone, Debug)]
pub struct SweepScratch<T> {
    slab_bufs: Vec<Vec<T>>,
}

impl<T> Default for SweepScratch<T> {
    fn default() -> Self {
        SweepScratch { slab_bufs: Vec::new() }
    }
}

/// The scratch of force sweeps.
pub type ForceScratch<const D: usize> = SweepScratch<Vector<D>>;

/// Visits every pair once and sums the contributions per particle into `out`.
/// With `rebuild`, the list is first rebuilt at `x` (which must be in cell
/// order) in the same sweep; otherwise the stored list is used.
pub fn sweep<const D: usize, V: PairVisitor<D>>(
    visitor: &V,
    sim_box: &SimBox<D>,
    x: &[Vector<D>],
    nl: &mut NeighbourList<D>,
    rebuild: bool,
    scratch: &mut SweepScratch<V::Acc>,
    out: &mut [V::Acc],
) -> ForceTally {
    let n = x.len();
    debug_assert_eq!(out.len(), n);
    if rebuild {
        nl.prepare(x);
    }
    let range2 = visitor.range2();
    let stress = visitor.tally_stress();
    scratch.slab_bufs.resize_with(nl.slabs.len(), Vec::new);
    let grid = &nl.grid;
    let zero = V::Acc::zero();

    // Pass A: each pair once, i's and j's parts in the slab's buffer.
    let partials: Vec<ForceTally> = scratch
        .slab_bufs
        .par_iter_mut()
        .zip(nl.slabs.par_iter_mut())
        .map(|(buf, list)| {
            buf.clear();
            let bins = if rebuild { list.hi.div_ceil(BIN) - list.lo / BIN } else { list.bins.len() };
            buf.resize(bins * BIN, zero);
            let mut tally = ForceTally::new(stress);
            let lo = list.lo;
            // j's part into its buffer slot, i's part returned.
            let mut pair = |i: usize, j: usize, local: usize, rij: Vector<D>, r2: f64| -> Option<V::Acc> {
                if r2 >= range2 {
                    return None;
                }
                let (ai, aj) = visitor.visit(i, j, rij, r2, &mut tally)?;
                if local >= buf.len() {
                    // A bin the rebuild sweep has just met.
                    buf.resize((local / BIN + 1) * BIN, zero);
                }
                buf[local].add(&aj);
                Some(ai)
            };
            // The parts of i are summed in a register, in list order, then
            // added to i's slot (which earlier i's of the slab may have touched).
            let mut own = vec![zero; list.hi - lo];
            if rebuild {
                grid.sweep_slab(list, |i, j, local, rij, r2| {
                    if let Some(a) = pair(i, j, local, rij, r2) {
                        own[i - lo].add(&a);
                    }
                });
            } else {
                for i in list.lo..list.hi {
                    let xi = x[i];
                    let mut acc = zero;
                    for k in list.offsets[i - lo] as usize..list.offsets[i - lo + 1] as usize {
                        let j = list.neigh[k] as usize;
                        let rij = sim_box.min_image(xi - x[j]);
                        if let Some(a) = pair(i, j, list.local[k] as usize, rij, rij.norm_squared()) {
                            acc.add(&a);
                        }
                    }
                    own[i - lo] = acc;
                }
            }
            buf.resize(list.bins.len() * BIN, zero);
            for (b, o) in buf.iter_mut().zip(&own) {
                b.add(o);
            }
            tally
        })
        .collect();
    if rebuild {
        nl.finish();
    }
    let grid = &nl.grid;

    // Pass B: each particle's sum over the slabs, in slab order.
    let bufs = &scratch.slab_bufs;
    out.par_chunks_mut(BIN).enumerate().for_each(|(b, oc)| {
        oc.iter_mut().for_each(|x| *x = zero);
        for &(s, k) in &grid.bin_users[grid.bin_users_off[b] as usize..grid.bin_users_off[b + 1] as usize] {
            let src = &bufs[s as usize][k as usize * BIN..];
            for (x, y) in oc.iter_mut().zip(src) {
                x.add(y);
            }
        }
    });

    let mut total = ForceTally::new(stress);
    for p in &partials {
        total.add(p);
    }
    total
}

/// Read-only inputs of one force evaluation.
pub struct ForceInput<'a, const D: usize> {
    pub sim_box: &'a SimBox<D>,
    pub x: &'a [Vector<D>],
    /// Velocities at which the dissipative force is evaluated.
    pub v: &'a [Vector<D>],
    pub tag: &'a [u32],
    pub species: &'a [u16],
    pub n_species: usize,
    /// The rigid body of each particle ([`crate::body::NO_BODY`] for none);
    /// empty when there are no bodies. Pairs of two sites of one body are
    /// left out of force sweeps ([`ForceInput::same_body`]).
    pub body: &'a [u32],
}

impl<'a, const D: usize> ForceInput<'a, D> {
    /// The input of a force evaluation of the particles `p` at positions
    /// `x` and force velocities `v` (storage order; the particles' own
    /// arrays, or an integrator's trial arrays).
    pub fn new(
        sim_box: &'a SimBox<D>,
        p: &'a Particles<D>,
        x: &'a [Vector<D>],
        v: &'a [Vector<D>],
        n_species: usize,
    ) -> Self {
        ForceInput { sim_box, x, v, tag: &p.tag, species: &p.species, n_species, body: &p.body }
    }
    /// Whether i and j are sites of one rigid body (with `BODIES` false,
    /// always false: the sweep of a simulation without bodies is compiled
    /// without the test). Such pairs are excluded: they cannot move
    /// relative to each other, and a non-central force between them would
    /// give the body a spurious torque (docs/physics.md, "Colloids").
    #[inline(always)]
    pub fn same_body<const BODIES: bool>(&self, i: usize, j: usize) -> bool {
        BODIES && self.body[i] == self.body[j] && self.body[i] != crate::body::NO_BODY
    }
    /// The geometry of pair (i, j) as evaluators see it.
    #[inline(always)]
    pub fn geom(&self, i: usize, j: usize, rij: Vector<D>, r2: f64) -> PairGeom<D> {
        let r = r2.sqrt();
        PairGeom {
            rij,
            r2,
            r,
            inv_r: 1.0 / r,
            vij: self.v[i] - self.v[j],
            tag_i: self.tag[i],
            tag_j: self.tag[j],
            kind: self.species[i] as usize * self.n_species + self.species[j] as usize,
        }
    }
}

/// The sweep of a pair evaluator: +F on i, −F on j, each part's virial;
/// pairs within one rigid body left out when `BODIES`.
struct ForceVisitor<'a, const D: usize, E, const BODIES: bool> {
    eval: &'a E,
    ctx: &'a StepContext,
    inp: &'a ForceInput<'a, D>,
    range2: f64,
}

impl<const D: usize, E: PairEvaluator<D>, const BODIES: bool> PairVisitor<D> for ForceVisitor<'_, D, E, BODIES> {
    type Acc = Vector<D>;
    #[inline(always)]
    fn range2(&self) -> f64 {
        self.range2
    }
    fn tally_stress(&self) -> bool {
        self.ctx.stress
    }
    #[inline(always)]
    fn visit(
        &self,
        i: usize,
        j: usize,
        rij: Vector<D>,
        r2: f64,
        tally: &mut ForceTally,
    ) -> Option<(Vector<D>, Vector<D>)> {
        if self.inp.same_body::<BODIES>(i, j) {
            return None;
        }
        let g = self.inp.geom(i, j, rij, r2);
        let pf = self.eval.eval(&g, self.ctx);
        let ft = pf.total();
        tally.add_pair(&rij, &pf);
        Some((ft, -ft))
    }
}

/// Computes the force on every particle into `f` and returns the tallies.
/// With `rebuild`, the list is first rebuilt at `inp.x` (which must be in cell
/// order) in the same sweep that evaluates the forces; otherwise the stored
/// list is used.
pub fn compute_forces<const D: usize, E: PairEvaluator<D>>(
    eval: &E,
    ctx: &StepContext,
    inp: &ForceInput<'_, D>,
    nl: &mut NeighbourList<D>,
    rebuild: bool,
    scratch: &mut ForceScratch<D>,
    f: &mut [Vector<D>],
) -> ForceTally {
    let range2 = eval.max_cutoff().powi(2);
    if inp.body.is_empty() {
        let visitor = ForceVisitor::<D, E, false> { eval, ctx, inp, range2 };
        sweep(&visitor, inp.sim_box, inp.x, nl, rebuild, scratch, f)
    } else {
        let visitor = ForceVisitor::<D, E, true> { eval, ctx, inp, range2 };
        sweep(&visitor, inp.sim_box, inp.x, nl, rebuild, scratch, f)
    }
}

/// The conservative force on a particle and its term of the Laplacian sum.
#[derive(Clone, Copy, Debug)]
pub struct CurvatureAcc<const D: usize> {
    pub f: Vector<D>,
    pub lap: f64,
}

impl<const D: usize> Accum for CurvatureAcc<D> {
    #[inline(always)]
    fn zero() -> Self {
        CurvatureAcc { f: Vector::<D>::zeros(), lap: 0.0 }
    }
    #[inline(always)]
    fn add(&mut self, o: &Self) {
        self.f += o.f;
        self.lap += o.lap;
    }
}

struct CurvatureVisitor<'a, const D: usize, E, const BODIES: bool> {
    eval: &'a E,
    inp: &'a ForceInput<'a, D>,
    range2: f64,
}

impl<const D: usize, E: PairEvaluator<D>, const BODIES: bool> PairVisitor<D> for CurvatureVisitor<'_, D, E, BODIES> {
    type Acc = CurvatureAcc<D>;
    fn range2(&self) -> f64 {
        self.range2
    }
    fn visit(
        &self,
        i: usize,
        j: usize,
        rij: Vector<D>,
        r2: f64,
        _tally: &mut ForceTally,
    ) -> Option<(CurvatureAcc<D>, CurvatureAcc<D>)> {
        if self.inp.same_body::<BODIES>(i, j) {
            return None;
        }
        let (f, lap) = self.eval.curvature(&self.inp.geom(i, j, rij, r2));
        Some((CurvatureAcc { f, lap }, CurvatureAcc { f: -f, lap }))
    }
}

/// The two sums of the configurational temperature of a pair potential
/// U = Σ_{i<j} u(r_ij) at `inp.x`, on the stored list:
/// (Σ_i |∇_i U|², Σ_i ∇_i² U), kT_conf = ⟨first⟩/⟨second⟩
/// (Rugh 1997; Butler, Ayton, Jepps & Evans, J. Chem. Phys. 109, 6519 (1998);
/// docs/physics.md, "Observables"). Only the conservative part enters.
pub fn curvature_sums<const D: usize, E: PairEvaluator<D>>(
    eval: &E,
    inp: &ForceInput<'_, D>,
    nl: &mut NeighbourList<D>,
    scratch: &mut SweepScratch<CurvatureAcc<D>>,
) -> (f64, f64) {
    let range2 = eval.max_cutoff().powi(2);
    let mut out = vec![CurvatureAcc::zero(); inp.x.len()];
    if inp.body.is_empty() {
        sweep(&CurvatureVisitor::<D, E, false> { eval, inp, range2 }, inp.sim_box, inp.x, nl, false, scratch, &mut out);
    } else {
        sweep(&CurvatureVisitor::<D, E, true> { eval, inp, range2 }, inp.sim_box, inp.x, nl, false, scratch, &mut out);
    }
    (ordered_sum(&out, |a| a.f.norm_squared()), ordered_sum(&out, |a| a.lap))
}
