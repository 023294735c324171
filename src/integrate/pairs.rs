//! Pairwise thermostat updates in a fixed order: the sweep of the splitting
//! schemes ([`super::split`]).
//!
//! A pair update changes the velocities of both particles of the pair, and
//! the next pair sharing a particle sees the result, so the order of the
//! pairs is part of the scheme. It is fixed here, independent of the thread
//! count, by a *schedule* built from the neighbour list each time the list
//! is rebuilt:
//!
//! * every listed pair (i, j) joins adjacent cells c_i, c_j (the list's
//!   stencil: offsets −1, 0, +1 per axis). It is given to the *block* of
//!   2^D cells anchored at the lower cell along each axis (c if c_i = c_j
//!   along it, else the one of c_i, c_j whose successor is the other);
//! * blocks are coloured by their anchor per axis: even anchors 0, odd 1,
//!   and, on an axis with an odd number of cells, the last anchor 2. Two
//!   blocks of one colour are at least two cells apart along some axis (or
//!   differ by the wrap-around of an odd axis, which has its own colour), so
//!   they share no cell and no particle;
//! * a *phase* is one colour; phases run in colour order, the blocks of a
//!   phase concurrently, the pairs of a block in list order (the list is a
//!   function of the positions and the storage order, which the checkpoint
//!   restores).
//!
//! The result is bit for bit that of the sequential sweep phase by phase,
//! block by block, pair by pair, on any number of threads. The random
//! number of a pair is keyed by its tags, the step and the scheme's
//! sub-step ([`crate::noise`]), never by when it is visited. Boxes with
//! fewer than three cells along some axis (the list's min-image mode) get
//! one block holding every pair, run sequentially.
//!
//! # Pair maps (docs/physics.md, "Integrators")
//! Notation: e = r_ij/r, u = e·v_ij, 1/μ = 1/m_i + 1/m_j, and the pair's
//! thermostat as data ([`PairFriction`]): γw_D and σw_R, σ² = 2γkT; ξ the
//! pair's normal (or uniform, as the case's `noise`) variate; each map
//! changes the pair momentum along e by Δp: v_i += Δp e/m_i, v_j −= Δp e/m_j.
//! * [`PairMap::ShardlowS1`] (Shardlow, SIAM J. Sci. Comput. 24, 1267
//!   (2003); the form of LAMMPS `fix shardlow`): with R = ½σw_R√h ξ and
//!   g = ½γw_D h, an explicit half Δp = R − g u, then with u′ recomputed
//!   from the new velocities an implicit half Δp = (R − g u′)/(1 + g/μ),
//!   the same ξ in both. Keeps Var(u) = kT/μ of an isolated pair for any h.
//! * [`PairMap::ExactOu`]: the exact Ornstein–Uhlenbeck flow of an isolated
//!   pair over h, with k = γw_D/μ: u′ = u e^{−kh} + [(kT/μ)(1 − e^{−2kh})]^½ ξ,
//!   Δp = μ(u′ − u), where kT/μ = (σw_R)²/(2γw_D μ). The map is exact in
//!   distribution only with normal ξ; with the case's `noise = "uniform"` it
//!   keeps the stationary variance, not the Gaussian shape of u′.

use crate::field::ForceField;
use crate::geom::Vector;
use crate::neighbour::NeighbourList;
use crate::pair::{PairFriction, PairGeom, StepContext};
use crate::system::{Particles, SimBox};
use rayon::prelude::*;

/// The update of one pair's momentum along e (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairMap {
    ShardlowS1,
    ExactOu,
}

/// Forward or reverse (the second half of a symmetric splitting).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    Forward,
    Reverse,
}

/// The pairs of the neighbour list by block and phase (module doc).
#[derive(Clone, Debug, Default)]
pub struct PairSchedule {
    /// The list build it was made from ([`NeighbourList::builds`]).
    built: Option<u64>,
    /// Storage indices (i, j), grouped by block.
    pairs: Vec<[u32; 2]>,
    /// Block b holds `pairs[block_start[b]..block_start[b + 1]]`.
    block_start: Vec<u32>,
    /// Phase p holds blocks `phase_start[p]..phase_start[p + 1]`.
    phase_start: Vec<u32>,
}

/// The colour of anchor `a` along an axis of `n` cells, and the number of
/// colours of that axis.
fn colour(a: usize, n: usize) -> usize {
    if n % 2 == 1 && a == n - 1 { 2 } else { a % 2 }
}

fn colours(n: usize) -> usize {
    if n % 2 == 1 { 3 } else { 2 }
}

/// The anchor along one axis of the block holding cells a and b (adjacent
/// or equal along an axis of n ≥ 3 cells).
#[inline(always)]
fn anchor(a: usize, b: usize, n: usize) -> usize {
    if a == b || a + 1 == b || (a + 1 == n && b == 0) {
        a
    } else {
        debug_assert!(b + 1 == a || (b + 1 == n && a == 0), "listed pair between non-adjacent cells");
        b
    }
}

impl PairSchedule {
    /// The number of phases (colours in use or not).
    pub fn phases(&self) -> usize {
        self.phase_start.len().saturating_sub(1)
    }

    /// The pairs of block `b`.
    fn block(&self, b: usize) -> &[[u32; 2]] {
        &self.pairs[self.block_start[b] as usize..self.block_start[b + 1] as usize]
    }

    /// Brings the schedule up to date with the list (a no-op unless the list
    /// was rebuilt since).
    pub fn update<const D: usize>(&mut self, nl: &NeighbourList<D>) {
        if self.built == Some(nl.builds) {
            return;
        }
        self.built = Some(nl.builds);
        self.pairs.clear();
        let Some((ncell, start)) = nl.cells() else {
            for s in &nl.slabs {
                for i in s.lo..s.hi {
                    let k = s.offsets[i - s.lo] as usize..s.offsets[i - s.lo + 1] as usize;
                    self.pairs.extend(s.neigh[k].iter().map(|&j| [i as u32, j]));
                }
            }
            self.block_start = vec![0, self.pairs.len() as u32];
            self.phase_start = vec![0, 1];
            return;
        };
        let ncells: usize = ncell.iter().product();
        // The coordinates of every cell, in flattened order (x fastest).
        let mut cell_coords = Vec::with_capacity(ncells);
        let mut c = [0usize; D];
        for _ in 0..ncells {
            cell_coords.push(c);
            for k in 0..D {
                c[k] += 1;
                if c[k] < ncell[k] {
                    break;
                }
                c[k] = 0;
            }
        }
        // The cell coordinates of every particle (cells are storage ranges).
        let mut coords = vec![[0u32; D]; nl.x_ref().len()];
        for (cell, c) in cell_coords.iter().enumerate() {
            coords[start[cell] as usize..start[cell + 1] as usize].fill(c.map(|x| x as u32));
        }
        let flat = |a: [usize; D]| (0..D).rev().fold(0, |acc, k| acc * ncell[k] + a[k]);
        // Blocks ranked by (colour, anchor): the rank of each anchor cell.
        let ncol: [usize; D] = ncell.map(colours);
        let total_colours: usize = ncol.iter().product();
        let anchor_colour: Vec<usize> =
            cell_coords.iter().map(|c| (0..D).rev().fold(0, |acc, k| acc * ncol[k] + colour(c[k], ncell[k]))).collect();
        let mut per_colour = vec![0u32; total_colours + 1];
        for &k in &anchor_colour {
            per_colour[k + 1] += 1;
        }
        for k in 0..total_colours {
            per_colour[k + 1] += per_colour[k];
        }
        let mut fill = per_colour.clone();
        let mut rank = vec![0u32; ncells];
        for (a, &k) in anchor_colour.iter().enumerate() {
            rank[a] = fill[k];
            fill[k] += 1;
        }
        self.phase_start = per_colour;
        // The block of every listed pair, slab by slab (in parallel), in
        // list order.
        let blocks: Vec<Vec<u32>> = nl
            .slabs
            .par_iter()
            .map(|s| {
                let mut out = Vec::with_capacity(s.neigh.len());
                for i in s.lo..s.hi {
                    let ci = coords[i];
                    for &j in &s.neigh[s.offsets[i - s.lo] as usize..s.offsets[i - s.lo + 1] as usize] {
                        let cj = coords[j as usize];
                        let a: [usize; D] = std::array::from_fn(|k| anchor(ci[k] as usize, cj[k] as usize, ncell[k]));
                        out.push(rank[flat(a)]);
                    }
                }
                out
            })
            .collect();
        // Pairs counting-sorted by block rank, stable (list order within a block).
        let mut block_start = vec![0u32; ncells + 1];
        for &b in blocks.iter().flatten() {
            block_start[b as usize + 1] += 1;
        }
        for b in 0..ncells {
            block_start[b + 1] += block_start[b];
        }
        let mut fill = block_start.clone();
        self.pairs.resize(block_start[ncells] as usize, [0, 0]);
        for (s, bs) in nl.slabs.iter().zip(&blocks) {
            let mut n = 0;
            for i in s.lo..s.hi {
                for &j in &s.neigh[s.offsets[i - s.lo] as usize..s.offsets[i - s.lo + 1] as usize] {
                    let b = bs[n] as usize;
                    self.pairs[fill[b] as usize] = [i as u32, j];
                    fill[b] += 1;
                    n += 1;
                }
            }
        }
        self.block_start = block_start;
    }

    /// Applies `map` over a time `h` to every pair within the force field's
    /// range at positions `x`, in the schedule's order (or its reverse),
    /// updating `v` in place; `ctx` keys the noise (its sub-step names the
    /// sweep within the step).
    #[allow(clippy::too_many_arguments)]
    pub fn sweep<const D: usize, F: ForceField<D>>(
        &self,
        field: &F,
        sim_box: &SimBox<D>,
        p: &Particles<D>,
        x: &[Vector<D>],
        v: &mut [Vector<D>],
        n_species: usize,
        ctx: &StepContext,
        h: f64,
        map: PairMap,
        order: Order,
    ) {
        let rc2 = field.max_cutoff().powi(2);
        let shared = SharedVelocities(v.as_mut_ptr(), v.len());
        let pair = |&[i, j]: &[u32; 2]| {
            let (i, j) = (i as usize, j as usize);
            let rij = sim_box.min_image(x[i] - x[j]);
            let r2 = rij.norm_squared();
            if r2 >= rc2 {
                return;
            }
            let r = r2.sqrt();
            // SAFETY: blocks of one phase hold disjoint particles (module
            // doc), and only one block runs a given pair, so no two threads
            // touch v[i] or v[j] at once.
            let (vi, vj) = unsafe { shared.pair(i, j) };
            let g = PairGeom {
                rij,
                r2,
                r,
                inv_r: 1.0 / r,
                vij: *vi - *vj,
                tag_i: p.tag[i],
                tag_j: p.tag[j],
                kind: p.species[i] as usize * n_species + p.species[j] as usize,
            };
            let e = rij * g.inv_r;
            let (im_i, im_j) = (p.inv_mass[i], p.inv_mass[j]);
            field.friction(&g, &mut |pf| apply(map, &pf, &g, ctx, h, e, vi, vj, im_i, im_j));
        };
        let nphase = self.phases();
        for k in 0..nphase {
            let ph = if order == Order::Forward { k } else { nphase - 1 - k };
            let blocks = self.phase_start[ph] as usize..self.phase_start[ph + 1] as usize;
            let run = |b: usize| match order {
                Order::Forward => self.block(b).iter().for_each(pair),
                Order::Reverse => self.block(b).iter().rev().for_each(pair),
            };
            if blocks.len() > 1 {
                blocks.into_par_iter().for_each(run);
            } else {
                blocks.for_each(run);
            }
        }
    }
}

/// One map on one pair (module doc).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply<const D: usize>(
    map: PairMap,
    pf: &PairFriction,
    g: &PairGeom<D>,
    ctx: &StepContext,
    h: f64,
    e: Vector<D>,
    vi: &mut Vector<D>,
    vj: &mut Vector<D>,
    im_i: f64,
    im_j: f64,
) {
    if pf.gamma_wd <= 0.0 {
        return;
    }
    let xi = if pf.sigma_wr > 0.0 { ctx.key(pf.stream).pair_variate(g.tag_i, g.tag_j, pf.noise) } else { 0.0 };
    let inv_mu = im_i + im_j;
    let kick = |dp: f64, vi: &mut Vector<D>, vj: &mut Vector<D>| {
        *vi += e * (dp * im_i);
        *vj -= e * (dp * im_j);
    };
    match map {
        PairMap::ShardlowS1 => {
            let r = 0.5 * pf.sigma_wr * h.sqrt() * xi;
            let gh = 0.5 * pf.gamma_wd * h;
            let u = e.dot(&(*vi - *vj));
            kick(r - gh * u, vi, vj);
            let u = e.dot(&(*vi - *vj));
            kick((r - gh * u) / (1.0 + gh * inv_mu), vi, vj);
        }
        PairMap::ExactOu => {
            let kh = pf.gamma_wd * inv_mu * h;
            // e^{−κ} and 1 − e^{−2κ} = −(e^{−κ} − 1)(1 + e^{−κ}) from one
            // expm1 (exact at small κ, where 1 − e^{−2κ} would cancel).
            let em = (-kh).exp_m1();
            let var = pf.sigma_wr * pf.sigma_wr * inv_mu / (2.0 * pf.gamma_wd) * (-em * (2.0 + em));
            let u = e.dot(&(*vi - *vj));
            let u_new = u * (1.0 + em) + var.sqrt() * xi;
            kick((u_new - u) / inv_mu, vi, vj);
        }
    }
}

/// The velocity array shared by the blocks of one phase.
#[derive(Clone, Copy)]
struct SharedVelocities<const D: usize>(*mut Vector<D>, usize);

// SAFETY: used only by `PairSchedule::sweep`, whose blocks of one phase
// write disjoint elements.
unsafe impl<const D: usize> Sync for SharedVelocities<D> {}
unsafe impl<const D: usize> Send for SharedVelocities<D> {}

impl<const D: usize> SharedVelocities<D> {
    /// # Safety
    /// No other reference to elements i or j may be live while these are.
    #[allow(clippy::mut_from_ref)]
    unsafe fn pair(&self, i: usize, j: usize) -> (&mut Vector<D>, &mut Vector<D>) {
        assert!(i != j && i < self.1 && j < self.1);
        unsafe { (&mut *self.0.add(i), &mut *self.0.add(j)) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Var(u) after one map applied to u drawn from the stationary law
    /// N(0, kT/μ) (or, with `u0`, to that fixed u), over `n` samples: the
    /// relative deviation of ⟨u′²⟩ from kT/μ, its standard error (from the
    /// samples' fourth moment) and the mean ⟨u′⟩ with its standard error.
    fn variance_after(map: PairMap, kappa: f64, n: u64, u0: Option<f64>) -> (f64, f64, f64, f64) {
        use rand_distr::{Distribution, StandardNormal};
        let (kt, h, m_i, m_j) = (1.3, 0.04, 1.0, 2.0);
        let mu = m_i * m_j / (m_i + m_j);
        let gamma_wd = kappa * mu / h;
        let pf = PairFriction {
            gamma_wd,
            sigma_wr: (2.0 * kt * gamma_wd).sqrt(),
            stream: crate::noise::Stream::DpdPair,
            noise: crate::noise::NoiseKind::Gaussian,
        };
        let e = Vector::<3>::new(0.6, 0.0, 0.8);
        let target = kt / mu;
        let chunks = 64u64;
        let sums: (f64, f64, f64) = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(1000 + c);
                let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
                for s in c * n / chunks..(c + 1) * n / chunks {
                    let u: f64 = u0.unwrap_or_else(|| {
                        let z: f64 = StandardNormal.sample(&mut rng);
                        z * target.sqrt()
                    });
                    let (mut vi, mut vj) = (e * (mu * u / m_i), e * (-mu * u / m_j));
                    let g = PairGeom {
                        rij: e * 0.5,
                        r2: 0.25,
                        r: 0.5,
                        inv_r: 2.0,
                        vij: vi - vj,
                        tag_i: 3,
                        tag_j: 8,
                        kind: 0,
                    };
                    let ctx = StepContext::new(5, s, h);
                    apply(map, &pf, &g, &ctx, h, e, &mut vi, &mut vj, 1.0 / m_i, 1.0 / m_j);
                    let u1 = e.dot(&(vi - vj)) / target.sqrt();
                    s1 += u1;
                    s2 += u1 * u1;
                    s4 += u1.powi(4);
                }
                (s1, s2, s4)
            })
            .reduce(|| (0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
        let nf = n as f64;
        let (m1, m2, m4) = (sums.0 / nf, sums.1 / nf, sums.2 / nf);
        (m2 - 1.0, ((m4 - m2 * m2) / nf).sqrt(), m1, (m2 / nf).sqrt())
    }

    /// Both pair maps keep the stationary variance kT/μ of an isolated pair
    /// (unequal masses) at κ = γw_DΔt/μ = 0.01, 1 and 100: within 4σ over
    /// 2.4·10⁷ samples, σ ≈ 2.9·10⁻⁴ of kT/μ, so a relative error of 1.2·10⁻³
    /// fails. (An explicit Euler friction misses by κ/2 − κ²/4 …: 0.5 % at
    /// κ = 0.01.)
    #[test]
    fn pair_maps_keep_the_stationary_variance() {
        for map in [PairMap::ShardlowS1, PairMap::ExactOu] {
            for kappa in [0.01, 1.0, 100.0] {
                let (dev, se, mean, se_mean) = variance_after(map, kappa, 24_000_000, None);
                assert!(se < 3.0e-4, "{map:?} κ = {kappa}: σ = {se:.2e} does not resolve 1.2e-3");
                assert!(dev.abs() < 4.0 * se, "{map:?} κ = {kappa}: Var(u)/(kT/μ) − 1 = {dev:.2e} ± {se:.1e}");
                assert!(mean.abs() < 4.0 * se_mean, "{map:?} κ = {kappa}: ⟨u⟩ = {mean:.2e} ± {se_mean:.1e}");
            }
        }
    }

    /// At κ = 50 the exact OU map forgets a pair's relative velocity in one
    /// step: from u = 100 √(kT/μ), ⟨u′⟩ = 100 e⁻⁵⁰ √(kT/μ) ≈ 2·10⁻²⁰ and
    /// Var(u′) = kT/μ (1 − e⁻¹⁰⁰), within 4σ over 4·10⁶ samples. (S1 instead
    /// reflects it: u′ ≈ −0.92 u.)
    #[test]
    fn exact_ou_thermalises_a_pair_in_one_step() {
        let (kt, mu) = (1.3f64, 2.0 / 3.0);
        let u0 = 100.0 * (kt / mu).sqrt();
        let (dev, se, mean, se_mean) = variance_after(PairMap::ExactOu, 50.0, 4_000_000, Some(u0));
        assert!(dev.abs() < 4.0 * se, "Var(u′)/(kT/μ) − 1 = {dev:.2e} ± {se:.1e}");
        assert!(mean.abs() < 4.0 * se_mean, "⟨u′⟩ = {mean:.2e} ± {se_mean:.1e} (in units of √(kT/μ))");
        let (_, _, mean_s1, _) = variance_after(PairMap::ShardlowS1, 50.0, 1000, Some(u0));
        assert!(mean_s1 < -80.0, "S1 at κ = 50 reflects u (⟨u′⟩ = {mean_s1:.1} √(kT/μ))");
    }

    /// Blocks of one phase touch disjoint particles, and every listed pair is
    /// scheduled once: in every grid mode and for odd and even cell counts.
    #[test]
    fn blocks_of_a_phase_share_no_particle() {
        fn check<const D: usize>(l: f64, npart: usize, skin: f64) {
            let b = SimBox::<D>::new(Vector::<D>::repeat(l));
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
            let mut x: Vec<Vector<D>> =
                (0..npart).map(|_| Vector::<D>::from_fn(|_, _| rng.random::<f64>() * l)).collect();
            let mut nl = NeighbourList::new(1.0, skin, b, npart);
            nl.keep_list();
            let perm = nl.sort_permutation(&x);
            x = perm.iter().map(|&p| x[p as usize]).collect();
            nl.build(&x);
            let mut s = PairSchedule::default();
            s.update(&nl);
            let mut sorted: Vec<[u32; 2]> = s.pairs.clone();
            sorted.sort();
            let mut want: Vec<[u32; 2]> = nl
                .slabs
                .iter()
                .flat_map(|sl| {
                    (sl.lo..sl.hi).flat_map(move |i| {
                        (sl.offsets[i - sl.lo]..sl.offsets[i - sl.lo + 1])
                            .map(move |k| [i as u32, sl.neigh[k as usize]])
                    })
                })
                .collect();
            want.sort();
            assert_eq!(sorted, want, "every listed pair once (L = {l}, D = {D})");
            for ph in 0..s.phases() {
                let mut owner = vec![usize::MAX; npart];
                for blk in s.phase_start[ph] as usize..s.phase_start[ph + 1] as usize {
                    for &[i, j] in s.block(blk) {
                        for q in [i as usize, j as usize] {
                            assert!(
                                owner[q] == usize::MAX || owner[q] == blk,
                                "particle {q} in two blocks of phase {ph}"
                            );
                            owner[q] = blk;
                        }
                    }
                }
            }
        }
        check::<3>(2.5, 300, 0.2); // min-image mode: one block
        check::<3>(7.0, 1000, 0.3); // 5 cells per axis (odd)
        check::<3>(8.0, 1500, 0.2); // 6 cells per axis (even)
        check::<3>(4.0, 200, 0.2); // 3 cells per axis
        check::<2>(11.0, 2000, 0.3); // 8 cells
        check::<2>(9.5, 1500, 0.2); // 7 cells
    }
}
