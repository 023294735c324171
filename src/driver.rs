//! The generic neighbour-loop driver: one loop for every pair physics,
//! monomorphised per evaluator ([`PairEvaluator`]), no dynamic dispatch inside.
//!
//! # Determinism
//! Pass A runs over fixed chunks of [`CHUNK`] particles in parallel: for each i
//! it evaluates every listed pair (i, j), adds the force to i in list order and
//! stores it in the pair's slot. Pass B gathers for each j the stored forces of
//! the pairs it is the second member of, in increasing slot order, and
//! subtracts their sum. Every particle's force is therefore summed in one fixed
//! order, and the per-chunk partial tallies (virial, energy) are added in chunk
//! order: the result is bitwise identical for any number of threads. The cost is
//! one pair-force store and one gathered load per listed pair (≈ 24 bytes each
//! way in 3-D), far less than evaluating every pair twice with a full list.
//!
//! # Pressure convention
//! The virial of each force part is kept separately,
//! W_part = Σ_{i<j} r_ij · F_ij^part (part = conservative, dissipative, random),
//! and the pressure reported in `summary.json` is
//! P = [Σ_i m_i v_i² + W_C + W_D + W_R] / (D V),
//! i.e. kinetic plus the virial of *all* pair-force parts, as LAMMPS `pair dpd`
//! reports it (its `ev_tally` uses the total pair force).

use crate::neighbour::{CHUNK, NeighbourList};
use crate::pair::{PairEvaluator, PairGeom, StepContext, Vector};
use crate::system::SimBox;
use rayon::prelude::*;

/// Sums over all pairs of one force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ForceTally {
    /// Σ r_ij · F_ij of the conservative, dissipative and random parts.
    pub virial: [f64; 3],
    /// Potential energy of the conservative part.
    pub energy: f64,
    /// Pairs inside their cutoff.
    pub interacting_pairs: u64,
}

impl ForceTally {
    fn add(&mut self, o: &ForceTally) {
        for k in 0..3 {
            self.virial[k] += o.virial[k];
        }
        self.energy += o.energy;
        self.interacting_pairs += o.interacting_pairs;
    }
    pub fn virial_total(&self) -> f64 {
        self.virial[0] + self.virial[1] + self.virial[2]
    }
}

/// Read-only inputs of one force evaluation.
pub struct ForceInput<'a, const D: usize> {
    pub sim_box: &'a SimBox<D>,
    pub list: &'a NeighbourList<D>,
    pub x: &'a [Vector<D>],
    /// Velocities at which the dissipative force is evaluated.
    pub v: &'a [Vector<D>],
    pub tag: &'a [u32],
    pub species: &'a [u16],
    pub n_species: usize,
}

/// Computes the force on every particle into `f` and returns the tallies.
/// `pair_buf` is scratch space (one slot per listed pair), kept by the caller
/// to avoid reallocating every step.
pub fn compute_forces<const D: usize, E: PairEvaluator<D>>(
    eval: &E,
    ctx: &StepContext,
    inp: &ForceInput<'_, D>,
    pair_buf: &mut Vec<Vector<D>>,
    f: &mut [Vector<D>],
) -> ForceTally {
    let nl = inp.list;
    let n = inp.x.len();
    debug_assert_eq!(f.len(), n);
    pair_buf.resize(nl.neigh.len(), Vector::<D>::zeros());
    let rc_max2 = eval.max_cutoff().powi(2);

    // Split the pair buffer into the slot ranges of each chunk.
    let mut slices: Vec<&mut [Vector<D>]> = Vec::with_capacity(n.div_ceil(CHUNK));
    let mut rest: &mut [Vector<D>] = pair_buf.as_mut_slice();
    for c in 0..n.div_ceil(CHUNK) {
        let lo = nl.offsets[c * CHUNK] as usize;
        let hi = nl.offsets[((c + 1) * CHUNK).min(n)] as usize;
        let (head, tail) = rest.split_at_mut(hi - lo);
        slices.push(head);
        rest = tail;
    }

    // Pass A: each pair once, force on i summed in list order.
    let partials: Vec<ForceTally> = f
        .par_chunks_mut(CHUNK)
        .zip(slices.into_par_iter())
        .enumerate()
        .map(|(c, (fc, slots))| {
            let mut tally = ForceTally::default();
            let base = nl.offsets[c * CHUNK] as usize;
            for (li, fi_out) in fc.iter_mut().enumerate() {
                let i = c * CHUNK + li;
                let xi = inp.x[i];
                let vi = inp.v[i];
                let si = inp.species[i] as usize * inp.n_species;
                let mut fi = Vector::<D>::zeros();
                for k in nl.offsets[i] as usize..nl.offsets[i + 1] as usize {
                    let j = nl.neigh[k] as usize;
                    let rij = inp.sim_box.min_image(xi - inp.x[j]);
                    let r2 = rij.norm_squared();
                    let slot = &mut slots[k - base];
                    if r2 >= rc_max2 {
                        *slot = Vector::<D>::zeros();
                        continue;
                    }
                    let g = PairGeom {
                        rij,
                        r2,
                        r: r2.sqrt(),
                        vij: vi - inp.v[j],
                        tag_i: inp.tag[i],
                        tag_j: inp.tag[j],
                        kind: si + inp.species[j] as usize,
                    };
                    let pf = eval.eval(&g, ctx);
                    let ft = pf.total();
                    fi += ft;
                    *slot = ft;
                    tally.virial[0] += rij.dot(&pf.conservative);
                    tally.virial[1] += rij.dot(&pf.dissipative);
                    tally.virial[2] += rij.dot(&pf.random);
                    tally.energy += pf.energy;
                    tally.interacting_pairs += 1;
                }
                *fi_out = fi;
            }
            tally
        })
        .collect();

    // Pass B: the reaction on each j, gathered in increasing slot order.
    let buf: &[Vector<D>] = pair_buf.as_slice();
    f.par_chunks_mut(CHUNK).enumerate().for_each(|(c, fc)| {
        for (lj, fj) in fc.iter_mut().enumerate() {
            let j = c * CHUNK + lj;
            let mut s = Vector::<D>::zeros();
            for t in nl.t_offsets[j] as usize..nl.t_offsets[j + 1] as usize {
                s += buf[nl.t_pairs[t] as usize];
            }
            *fj -= s;
        }
    });

    let mut total = ForceTally::default();
    for p in &partials {
        total.add(p);
    }
    total
}
