//! Cell list + Verlet half list with a skin, rebuilt when some particle has
//! moved more than half the skin since the last build.
//!
//! At every build the particles are re-sorted by cell (a stable counting sort,
//! so the order is a function of the positions and the previous order only):
//! cells become contiguous ranges of storage, which both makes the cell list
//! free and keeps neighbours close in memory. The physics never sees storage
//! order: noise is keyed by tags and every output is written in tag order.
//!
//! The list is a *half* list: pair (i, j) is stored once, under the smaller
//! storage index i, with the j's in a fixed order (stencil cell order, then
//! storage order). A transposed index lets the driver gather, for every j, the
//! pair forces it received, in a fixed order too, so that each particle's force
//! is summed in an order that depends on neither the thread count nor scheduling.

use crate::pair::Vector;
use crate::system::SimBox;
use rayon::prelude::*;

/// Particles per parallel work item. Fixed (never derived from the thread
/// count) so that every partial sum covers the same particles on any machine.
pub const CHUNK: usize = 256;

#[derive(Clone, Debug)]
pub struct NeighbourList<const D: usize> {
    /// Interaction range r_c (largest cutoff).
    pub cutoff: f64,
    pub skin: f64,
    sim_box: SimBox<D>,
    ncell: [usize; D],
    /// Stencil: for each cell, the distinct neighbouring cells (itself included).
    stencil: Vec<Vec<u32>>,
    /// Positions at the last build, in storage order.
    pub x_ref: Vec<Vector<D>>,
    /// CSR half list: neighbours of i are `neigh[offsets[i]..offsets[i+1]]`.
    pub offsets: Vec<u32>,
    pub neigh: Vec<u32>,
    /// Transposed list: the pair slots k with neigh[k] == j are
    /// `t_pairs[t_offsets[j]..t_offsets[j+1]]`, in increasing k.
    pub t_offsets: Vec<u32>,
    pub t_pairs: Vec<u32>,
    cell_start: Vec<u32>,
    /// Number of builds so far (diagnostic only).
    pub builds: u64,
}

impl<const D: usize> NeighbourList<D> {
    /// `cutoff + skin` must not exceed half the shortest box edge (the case
    /// validation clamps the skin).
    pub fn new(cutoff: f64, skin: f64, sim_box: SimBox<D>) -> Self {
        let range = cutoff + skin;
        let ncell: [usize; D] =
            std::array::from_fn(|k| ((sim_box.l[k] / range).floor() as usize).max(1));
        let total: usize = ncell.iter().product();
        let mut stencil = Vec::with_capacity(total);
        for c in 0..total {
            let coords = unflatten(c, &ncell);
            let mut cells: Vec<u32> = Vec::with_capacity(3usize.pow(D as u32));
            for s in 0..3usize.pow(D as u32) {
                let mut nc = [0usize; D];
                let mut rem = s;
                for k in 0..D {
                    let off = (rem % 3) as isize - 1;
                    rem /= 3;
                    nc[k] = (coords[k] as isize + off).rem_euclid(ncell[k] as isize) as usize;
                }
                let idx = flatten(&nc, &ncell) as u32;
                if !cells.contains(&idx) {
                    cells.push(idx);
                }
            }
            stencil.push(cells);
        }
        NeighbourList {
            cutoff,
            skin,
            sim_box,
            ncell,
            stencil,
            x_ref: Vec::new(),
            offsets: vec![0],
            neigh: Vec::new(),
            t_offsets: vec![0],
            t_pairs: Vec::new(),
            cell_start: Vec::new(),
            builds: 0,
        }
    }

    #[inline]
    fn cell_of(&self, x: &Vector<D>) -> usize {
        let mut c = [0usize; D];
        for k in 0..D {
            let ck = (x[k] / self.sim_box.l[k] * self.ncell[k] as f64) as isize;
            c[k] = ck.clamp(0, self.ncell[k] as isize - 1) as usize;
        }
        flatten(&c, &self.ncell)
    }

    /// Whether some particle moved more than half the skin since the last build.
    /// (A maximum is exact under any reduction order.)
    pub fn needs_rebuild(&self, x: &[Vector<D>]) -> bool {
        if self.x_ref.len() != x.len() {
            return true;
        }
        let lim2 = 0.25 * self.skin * self.skin;
        let b = self.sim_box;
        x.par_iter()
            .zip(self.x_ref.par_iter())
            .with_min_len(CHUNK)
            .any(|(a, r)| b.min_image(a - r).norm_squared() > lim2)
    }

    /// The stable counting-sort permutation that orders `x` by cell:
    /// new index k holds old index perm[k].
    pub fn sort_permutation(&self, x: &[Vector<D>]) -> Vec<u32> {
        let ncells = self.stencil.len();
        let cells: Vec<u32> = x.iter().map(|p| self.cell_of(p) as u32).collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        let mut perm = vec![0u32; x.len()];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut start[c as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        perm
    }

    /// Builds the list from `x`, which must already be in cell order
    /// (apply [`Self::sort_permutation`] first). `x` becomes the reference.
    pub fn build(&mut self, x: &[Vector<D>]) {
        let n = x.len();
        let ncells = self.stencil.len();
        self.x_ref.clear();
        self.x_ref.extend_from_slice(x);
        // Cell ranges.
        let mut start = vec![0u32; ncells + 1];
        for p in x {
            start[self.cell_of(p) + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        debug_assert!(
            x.windows(2)
                .all(|w| self.cell_of(&w[0]) <= self.cell_of(&w[1])),
            "positions not in cell order"
        );
        self.cell_start = start;
        let range2 = (self.cutoff + self.skin).powi(2);
        let b = self.sim_box;
        let this = &*self;
        // Half list, built per fixed chunk and concatenated in chunk order.
        let parts: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let lo = chunk * CHUNK;
                let hi = (lo + CHUNK).min(n);
                let mut counts = Vec::with_capacity(hi - lo);
                let mut list = Vec::new();
                for i in lo..hi {
                    let before = list.len();
                    let xi = x[i];
                    let ci = this.cell_of(&xi);
                    for &c in &this.stencil[ci] {
                        let (s, e) = (this.cell_start[c as usize], this.cell_start[c as usize + 1]);
                        let s = s.max(i as u32 + 1);
                        for j in s..e {
                            let d = b.min_image(xi - x[j as usize]);
                            if d.norm_squared() < range2 {
                                list.push(j);
                            }
                        }
                    }
                    counts.push((list.len() - before) as u32);
                }
                (counts, list)
            })
            .collect();
        self.offsets.clear();
        self.offsets.push(0);
        self.neigh.clear();
        let mut total = 0u32;
        for (counts, list) in parts {
            for c in counts {
                total += c;
                self.offsets.push(total);
            }
            self.neigh.extend_from_slice(&list);
        }
        // Transpose: slots k grouped by their j, increasing k within a group.
        let mut t_off = vec![0u32; n + 1];
        for &j in &self.neigh {
            t_off[j as usize + 1] += 1;
        }
        for j in 0..n {
            t_off[j + 1] += t_off[j];
        }
        let mut fill = t_off.clone();
        self.t_pairs.clear();
        self.t_pairs.resize(self.neigh.len(), 0);
        for (k, &j) in self.neigh.iter().enumerate() {
            let slot = &mut fill[j as usize];
            self.t_pairs[*slot as usize] = k as u32;
            *slot += 1;
        }
        self.t_offsets = t_off;
        self.builds += 1;
    }

    /// Number of stored pairs (within cutoff + skin at the last build).
    pub fn pairs(&self) -> usize {
        self.neigh.len()
    }
}

fn flatten<const D: usize>(c: &[usize; D], n: &[usize; D]) -> usize {
    let mut idx = 0;
    for k in (0..D).rev() {
        idx = idx * n[k] + c[k];
    }
    idx
}

fn unflatten<const D: usize>(mut idx: usize, n: &[usize; D]) -> [usize; D] {
    let mut c = [0usize; D];
    for k in 0..D {
        c[k] = idx % n[k];
        idx /= n[k];
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The half list holds exactly the pairs within range, once each.
    #[test]
    fn half_list_matches_brute_force() {
        for l in [2.5, 3.3, 7.0] {
            let b = SimBox::<3>::new(Vector::<3>::repeat(l));
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
            let mut x: Vec<Vector<3>> = (0..300)
                .map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() * l))
                .collect();
            let mut nl = NeighbourList::new(1.0, 0.2, b);
            let perm = nl.sort_permutation(&x);
            x = perm.iter().map(|&p| x[p as usize]).collect();
            nl.build(&x);
            let mut got = std::collections::BTreeSet::new();
            for i in 0..x.len() {
                for k in nl.offsets[i]..nl.offsets[i + 1] {
                    let j = nl.neigh[k as usize] as usize;
                    assert!(got.insert((i.min(j), i.max(j))), "pair twice");
                }
            }
            let mut want = std::collections::BTreeSet::new();
            for i in 0..x.len() {
                for j in i + 1..x.len() {
                    if b.min_image(x[i] - x[j]).norm() < 1.2 {
                        want.insert((i, j));
                    }
                }
            }
            assert_eq!(got, want, "L = {l}");
            // Transpose is consistent.
            for j in 0..x.len() {
                for t in nl.t_offsets[j]..nl.t_offsets[j + 1] {
                    assert_eq!(nl.neigh[nl.t_pairs[t as usize] as usize] as usize, j);
                }
            }
        }
    }
}
