//! The generic neighbour-loop driver: one loop for every pair physics,
//! monomorphised per evaluator ([`PairEvaluator`]), no dynamic dispatch inside.
//!
//! # Determinism
//! Pass A runs over the slabs of the neighbour list in parallel: each slab
//! evaluates its pairs in list order, adding +F to i and −F to j in a buffer of
//! its own. Pass B sums, for every particle, the buffers of the slabs that
//! touched it, in slab order ([`crate::neighbour`] explains the bins). Every
//! particle's force is therefore summed in one fixed order, and the per-slab
//! tallies (virial, energy) are added in slab order: the result is bitwise
//! identical for any number of threads.
//!
//! # Pressure convention
//! The virial of each force part is kept separately,
//! W_part = Σ_{i<j} r_ij · F_ij^part (part = conservative, dissipative, random),
//! and the pressure reported in `summary.json` is
//! P = [Σ_i m_i v_i² + W_C + W_D + W_R] / (D V),
//! i.e. kinetic plus the virial of *all* pair-force parts, as LAMMPS `pair dpd`
//! reports it (its `ev_tally` uses the total pair force).

use crate::neighbour::{BIN, NeighbourList};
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
    pub x: &'a [Vector<D>],
    /// Velocities at which the dissipative force is evaluated.
    pub v: &'a [Vector<D>],
    pub tag: &'a [u32],
    pub species: &'a [u16],
    pub n_species: usize,
}

/// Scratch space of the driver, kept between steps to avoid reallocation.
#[derive(Clone, Debug, Default)]
pub struct ForceScratch<const D: usize> {
    slab_bufs: Vec<Vec<Vector<D>>>,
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
    let n = inp.x.len();
    debug_assert_eq!(f.len(), n);
    if rebuild {
        nl.prepare(inp.x);
    }
    let rc_max2 = eval.max_cutoff().powi(2);
    scratch.slab_bufs.resize_with(nl.slabs.len(), Vec::new);
    let grid = &nl.grid;

    // Pass A: each pair once, +F on i and −F on j in the slab's buffer.
    let partials: Vec<ForceTally> = scratch
        .slab_bufs
        .par_iter_mut()
        .zip(nl.slabs.par_iter_mut())
        .map(|(buf, list)| {
            buf.clear();
            let bins = if rebuild { list.hi.div_ceil(BIN) - list.lo / BIN } else { list.bins.len() };
            buf.resize(bins * BIN, Vector::<D>::zeros());
            let mut tally = ForceTally::default();
            let lo = list.lo;
            // The force of one pair: −F into j's buffer slot, +F returned for i.
            let mut pair = |i: usize, j: usize, local: usize, rij: Vector<D>, r2: f64| -> Option<Vector<D>> {
                if r2 >= rc_max2 {
                    return None;
                }
                let r = r2.sqrt();
                let g = PairGeom {
                    rij,
                    r2,
                    r,
                    inv_r: 1.0 / r,
                    vij: inp.v[i] - inp.v[j],
                    tag_i: inp.tag[i],
                    tag_j: inp.tag[j],
                    kind: inp.species[i] as usize * inp.n_species + inp.species[j] as usize,
                };
                let pf = eval.eval(&g, ctx);
                let ft = pf.total();
                if local >= buf.len() {
                    // A bin the rebuild sweep has just met.
                    buf.resize((local / BIN + 1) * BIN, Vector::<D>::zeros());
                }
                buf[local] -= ft;
                tally.virial[0] += rij.dot(&pf.conservative);
                tally.virial[1] += rij.dot(&pf.dissipative);
                tally.virial[2] += rij.dot(&pf.random);
                tally.energy += pf.energy;
                tally.interacting_pairs += 1;
                Some(ft)
            };
            // Forces on i are summed in a register, in list order, then added
            // to i's slot (which earlier i's of the slab may have touched).
            let mut own = vec![Vector::<D>::zeros(); list.hi - lo];
            if rebuild {
                grid.sweep_slab(list, |i, j, local, rij, r2| {
                    if let Some(ft) = pair(i, j, local, rij, r2) {
                        own[i - lo] += ft;
                    }
                });
            } else {
                for i in list.lo..list.hi {
                    let xi = inp.x[i];
                    let mut fi = Vector::<D>::zeros();
                    for k in list.offsets[i - lo] as usize..list.offsets[i - lo + 1] as usize {
                        let j = list.neigh[k] as usize;
                        let rij = inp.sim_box.min_image(xi - inp.x[j]);
                        if let Some(ft) = pair(i, j, list.local[k] as usize, rij, rij.norm_squared()) {
                            fi += ft;
                        }
                    }
                    own[i - lo] = fi;
                }
            }
            buf.resize(list.bins.len() * BIN, Vector::<D>::zeros());
            for (b, o) in buf.iter_mut().zip(&own) {
                *b += *o;
            }
            tally
        })
        .collect();
    if rebuild {
        nl.finish();
    }
    let grid = &nl.grid;

    // Pass B: each particle's force, summed over the slabs in slab order.
    let bufs = &scratch.slab_bufs;
    f.par_chunks_mut(BIN).enumerate().for_each(|(b, fc)| {
        fc.iter_mut().for_each(|x| *x = Vector::<D>::zeros());
        for &(s, k) in &grid.bin_users[grid.bin_users_off[b] as usize..grid.bin_users_off[b + 1] as usize] {
            let src = &bufs[s as usize][k as usize * BIN..];
            for (x, y) in fc.iter_mut().zip(src) {
                *x += *y;
            }
        }
    });

    let mut total = ForceTally::default();
    for p in &partials {
        total.add(p);
    }
    total
}
