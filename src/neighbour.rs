//! Cell list + Verlet half list with a skin, rebuilt when some particle has
//! moved more than half the skin since the last build.
//!
//! At every build the particles are re-sorted by cell (a stable counting sort,
//! so the order is a function of the positions and the previous order only):
//! cells become contiguous ranges of storage, which both makes the cell list
//! free and keeps neighbours close in memory. The physics never sees storage
//! order: noise is keyed by tags and every output is written in tag order.
//!
//! Cells are at least the list range (cutoff + skin) wide and the stencil
//! reaches one cell each way; cells adjacent along x are adjacent in storage,
//! so a stencil row is one contiguous range of candidates, with one periodic
//! image shift. (Boxes with fewer than three cells along some axis fall back
//! to de-duplicated single cells and a per-pair minimum image.)
//!
//! The list is a *half* list: pair (i, j) is stored once, under the smaller
//! storage index i, with the j's in a fixed order (stencil order, then storage
//! order). A build can evaluate forces in the same sweep (the driver does so
//! on rebuild steps); the list then serves the steps until the next rebuild.
//!
//! # Slabs and bins: a fixed-order reduction
//! Storage is cut into *slabs* of consecutive i's (their size depends on N
//! only, never on the thread count). The driver evaluates each slab's pairs in
//! one sequential loop, adding +F to i and −F to j in a buffer private to the
//! slab, then sums the slab buffers particle by particle in slab order. The
//! buffers cover only the *bins* (blocks of [`BIN`] consecutive indices) a
//! slab's stencil can reach; the list stores, next to each j, its index in that
//! buffer. Every force is thus summed in one fixed order on any number of
//! threads, at the cost of zeroing and reducing a few buffer entries per
//! particle — far less than storing every pair force or evaluating every pair
//! twice.

use crate::geom::Vector;
use crate::system::SimBox;
use rayon::prelude::*;

pub use crate::reduce::CHUNK;
/// Indices per bin of the slab buffers (a power of two).
pub const BIN: usize = 256;
const BIN_SHIFT: u32 = 8;
/// Most cells per particle the grid may have.
const MAX_CELLS_PER_PARTICLE: usize = 4;

/// One contiguous range of candidate cells with its periodic image.
#[derive(Clone, Copy, Debug)]
pub struct Segment<const D: usize> {
    pub first_cell: u32,
    pub last_cell: u32,
    /// Added to r_i − r_j to bring j to its nearest image (0 or ±L per axis).
    pub shift: Vector<D>,
}

/// How candidates are turned into separations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    /// Every stencil cell is a distinct image: fixed shifts per segment.
    Shifted,
    /// Small box: de-duplicated single cells and a per-pair minimum image.
    MinImage,
}

/// The geometry of the cell grid and the slab layout of the current build.
#[derive(Clone, Debug)]
pub struct Grid<const D: usize> {
    /// Interaction range r_c (largest cutoff).
    pub cutoff: f64,
    pub skin: f64,
    /// Whether a sweep stores the pairs it finds: with a skin (the list is
    /// reused over steps), or when the physics sweeps the same list twice
    /// within a step ([`NeighbourList::keep_list`]).
    keep_list: bool,
    pub sim_box: SimBox<D>,
    ncell: [usize; D],
    /// Flattened-index stride of each axis (x fastest).
    stride: [usize; D],
    reach: usize,
    mode: Mode,
    /// Per axis k ≥ 1 and coordinate c: for each offset −reach..=reach, the
    /// wrapped coordinate and the image shift (shifted mode).
    axis: [Vec<(u32, f64)>; D],
    /// Offset index (0..2·reach+1) of each outer axis for each outer stencil row.
    outer: Vec<[usize; D]>,
    /// Per x coordinate: the contiguous x ranges (first, last, shift) of the
    /// stencil, split at the periodic boundary (shifted mode).
    xpieces: Vec<Vec<(u32, u32, f64)>>,
    /// Positions at the last build, in storage order.
    pub x_ref: Vec<Vector<D>>,
    cell_start: Vec<u32>,
    /// Particles per slab (a multiple of [`BIN`]).
    pub slab: usize,
    /// Per bin: (slab, position of the bin in that slab's buffer), in slab
    /// order — `bin_users[bin_users_off[b]..bin_users_off[b+1]]`.
    pub bin_users_off: Vec<u32>,
    pub bin_users: Vec<(u32, u32)>,
}

/// The half list of one slab of particles `lo..hi`.
#[derive(Clone, Debug, Default)]
pub struct SlabList {
    pub lo: usize,
    pub hi: usize,
    /// Neighbours of i are `neigh[offsets[i - lo]..offsets[i - lo + 1]]`.
    pub offsets: Vec<u32>,
    pub neigh: Vec<u32>,
    /// For each listed j: its index in this slab's force buffer.
    pub local: Vec<u32>,
    /// The bins the buffer covers, ascending (the slab's own bins first).
    pub bins: Vec<u32>,
}

#[derive(Clone, Debug)]
pub struct NeighbourList<const D: usize> {
    pub grid: Grid<D>,
    pub slabs: Vec<SlabList>,
    /// Cell ranges computed by the last `sort_permutation`, for the next build.
    sorted_starts: Option<Vec<u32>>,
    /// Number of builds so far (diagnostic only).
    pub builds: u64,
}

/// Slab size for N particles: about 32 slabs, 512 to 16 384 particles each,
/// a multiple of [`BIN`]. A function of N alone.
pub fn slab_size(n: usize) -> usize {
    let s = (n / 32).clamp(512, 16384);
    s.div_ceil(BIN) * BIN
}

impl<const D: usize> Grid<D> {
    fn new(cutoff: f64, skin: f64, sim_box: SimBox<D>, n: usize) -> Self {
        let range = cutoff + skin;
        // Cells of half the range with a reach of two cut the candidates by
        // 40 %, but cost more in row bookkeeping than they save for DPD
        // densities (measured: 12.3 ms against 9.8 ms per fused sweep, N = 24 000).
        let reach = 1;
        let mut ncell: [usize; D] = std::array::from_fn(|k| ((sim_box.l[k] / range).min(1e6).floor() as usize).max(1));
        // A dilute system in a large box would get far more cells than
        // particles: coarsen (larger cells are still correct) to at most
        // MAX_CELLS_PER_PARTICLE per particle.
        let limit = (MAX_CELLS_PER_PARTICLE * n).max(64) as f64;
        let total: f64 = ncell.iter().map(|&c| c as f64).product();
        if total > limit {
            let shrink = (total / limit).powf(1.0 / D as f64);
            for c in ncell.iter_mut() {
                *c = ((*c as f64 / shrink).floor() as usize).max(1);
            }
        }
        let mode = if ncell.iter().all(|&n| n > 2 * reach) { Mode::Shifted } else { Mode::MinImage };
        let mut stride = [1usize; D];
        for k in 1..D {
            stride[k] = stride[k - 1] * ncell[k - 1];
        }
        let r = reach as isize;
        let axis: [Vec<(u32, f64)>; D] = std::array::from_fn(|k| {
            let n = ncell[k] as isize;
            let mut t = Vec::with_capacity(ncell[k] * (2 * reach + 1));
            for c in 0..n {
                for off in -r..=r {
                    let raw = c + off;
                    let shift = if raw < 0 {
                        sim_box.l[k]
                    } else if raw >= n {
                        -sim_box.l[k]
                    } else {
                        0.0
                    };
                    t.push((raw.rem_euclid(n) as u32, shift));
                }
            }
            t
        });
        let n0 = ncell[0] as isize;
        let xpieces = (0..n0)
            .map(|c| {
                let (x0, x1) = (c - r, c + r);
                let mut p = Vec::with_capacity(3);
                if x0 < 0 {
                    p.push(((x0 + n0) as u32, (n0 - 1) as u32, sim_box.l[0]));
                }
                p.push((x0.max(0) as u32, x1.min(n0 - 1) as u32, 0.0));
                if x1 >= n0 {
                    p.push((0, (x1 - n0) as u32, -sim_box.l[0]));
                }
                p
            })
            .collect();
        let width = 2 * reach + 1;
        let outer = (0..width.pow(D as u32 - 1))
            .map(|o| {
                let mut d = [0usize; D];
                let mut rem = o;
                for dk in d.iter_mut().skip(1) {
                    *dk = rem % width;
                    rem /= width;
                }
                d
            })
            .collect();
        Grid {
            cutoff,
            skin,
            keep_list: skin > 0.0,
            sim_box,
            ncell,
            stride,
            reach,
            mode,
            axis,
            outer,
            xpieces,
            x_ref: Vec::new(),
            cell_start: Vec::new(),
            slab: BIN,
            bin_users_off: vec![0],
            bin_users: Vec::new(),
        }
    }

    fn ncells(&self) -> usize {
        self.ncell.iter().product()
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

    /// The cell of each position and the start of each cell's range in a
    /// cell-ordered storage (prefix sums of the counts).
    fn cells_and_starts(&self, x: &[Vector<D>]) -> (Vec<u32>, Vec<u32>) {
        let ncells = self.ncells();
        let cells: Vec<u32> = x.par_iter().with_min_len(CHUNK).map(|p| self.cell_of(p) as u32).collect();
        let mut start = vec![0u32; ncells + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            start[c + 1] += start[c];
        }
        (cells, start)
    }

    /// The candidate segments of cell `c`, in a fixed order.
    fn segments(&self, c: usize, out: &mut Vec<Segment<D>>) {
        out.clear();
        let coords = unflatten(c, &self.ncell);
        let width = 2 * self.reach + 1;
        match self.mode {
            Mode::Shifted => {
                for digits in &self.outer {
                    let mut base = 0usize;
                    let mut shift = Vector::<D>::zeros();
                    for k in 1..D {
                        let (w, sh) = self.axis[k][coords[k] * width + digits[k]];
                        base += w as usize * self.stride[k];
                        shift[k] = sh;
                    }
                    for &(a, b, sx) in &self.xpieces[coords[0]] {
                        shift[0] = sx;
                        out.push(Segment {
                            first_cell: (base + a as usize) as u32,
                            last_cell: (base + b as usize) as u32,
                            shift,
                        });
                    }
                }
            }
            Mode::MinImage => {
                let r = self.reach as isize;
                for o in 0..width.pow(D as u32) {
                    let mut cc = [0usize; D];
                    let mut rem = o;
                    for k in 0..D {
                        let off = (rem % width) as isize - r;
                        rem /= width;
                        cc[k] = (coords[k] as isize + off).rem_euclid(self.ncell[k] as isize) as usize;
                    }
                    let idx = flatten(&cc, &self.ncell) as u32;
                    if !out.iter().any(|s| s.first_cell == idx) {
                        out.push(Segment { first_cell: idx, last_cell: idx, shift: Vector::<D>::zeros() });
                    }
                }
            }
        }
    }

    /// Sweeps slab `list.lo..list.hi` at the reference positions: fills the
    /// list with every j > i within the list range and calls
    /// `visit(i, j, local_j, r_ij, r_ij²)` for each entry, in list order (so a
    /// caller can evaluate the pair in the same sweep). In the shifted mode
    /// r_ij = (r_i − r_j) + shift is bit for bit the minimum image the driver
    /// computes. The buffer bins (`list.bins`) are assigned as the sweep meets
    /// them: a visitor must grow its buffer when `local_j` lies past its end.
    pub fn sweep_slab(&self, list: &mut SlabList, mut visit: impl FnMut(usize, usize, usize, Vector<D>, f64)) {
        let x = &self.x_ref;
        let range2 = (self.cutoff + self.skin).powi(2);
        let nbins = x.len().div_ceil(BIN);
        // The slab's own bins come first, so that i's buffer index is i − lo;
        // other bins are numbered as the sweep meets them.
        let mut pos = vec![u32::MAX; nbins];
        list.bins.clear();
        for b in list.lo / BIN..list.hi.div_ceil(BIN) {
            pos[b] = list.bins.len() as u32;
            list.bins.push(b as u32);
        }
        list.offsets.clear();
        list.offsets.push(0);
        list.neigh.clear();
        list.local.clear();
        // Without a skin the list is never reused across steps (see
        // `needs_rebuild`), so unless a second sweep of the same step needs
        // it, the sweep keeps only the bins.
        let keep = self.keep_list;
        let mut segs = Vec::new();
        let mut i = list.lo;
        while i < list.hi {
            let c = self.cell_of(&x[i]);
            let cell_end = (self.cell_start[c + 1] as usize).min(list.hi);
            self.segments(c, &mut segs);
            for i in i..cell_end {
                let xi = x[i];
                for sg in &segs {
                    let first = (self.cell_start[sg.first_cell as usize] as usize).max(i + 1);
                    let end = self.cell_start[sg.last_cell as usize + 1] as usize;
                    for j in first..end {
                        let d = match self.mode {
                            Mode::Shifted => (xi - x[j]) + sg.shift,
                            Mode::MinImage => self.sim_box.min_image(xi - x[j]),
                        };
                        let r2 = d.norm_squared();
                        if r2 < range2 {
                            let b = j >> BIN_SHIFT;
                            if pos[b] == u32::MAX {
                                pos[b] = list.bins.len() as u32;
                                list.bins.push(b as u32);
                            }
                            let local = (pos[b] << BIN_SHIFT) | (j as u32 & (BIN as u32 - 1));
                            if keep {
                                list.neigh.push(j as u32);
                                list.local.push(local);
                            }
                            visit(i, j, local as usize, d, r2);
                        }
                    }
                }
                list.offsets.push(list.neigh.len() as u32);
            }
            i = cell_end;
        }
    }
}

impl<const D: usize> NeighbourList<D> {
    /// `cutoff + skin` must not exceed half the shortest box edge (the case
    /// validation clamps the skin).
    /// A list for `n` particles.
    pub fn new(cutoff: f64, skin: f64, sim_box: SimBox<D>, n: usize) -> Self {
        NeighbourList { grid: Grid::new(cutoff, skin, sim_box, n), slabs: Vec::new(), sorted_starts: None, builds: 0 }
    }

    pub fn skin(&self) -> f64 {
        self.grid.skin
    }

    /// Store the pairs even without a skin: for physics that sweeps the list
    /// twice per step (SPH summation density, then forces), so that the
    /// second sweep reads the list instead of walking the cells again.
    pub fn keep_list(&mut self) {
        self.grid.keep_list = true;
    }

    pub fn x_ref(&self) -> &[Vector<D>] {
        &self.grid.x_ref
    }

    /// Whether some particle moved more than half the skin since the last build
    /// (a maximum is exact under any reduction order); always, without a skin.
    pub fn needs_rebuild(&self, x: &[Vector<D>]) -> bool {
        let g = &self.grid;
        if g.x_ref.len() != x.len() || g.skin == 0.0 {
            return true;
        }
        let lim2 = 0.25 * g.skin * g.skin;
        let b = g.sim_box;
        x.par_iter().zip(g.x_ref.par_iter()).with_min_len(CHUNK).any(|(a, r)| b.min_image(a - r).norm_squared() > lim2)
    }

    /// The stable counting-sort permutation that orders `x` by cell:
    /// new index k holds old index perm[k].
    pub fn sort_permutation(&mut self, x: &[Vector<D>]) -> Vec<u32> {
        let (cells, start) = self.grid.cells_and_starts(x);
        let mut fill = start.clone();
        let mut perm = vec![0u32; x.len()];
        for (i, &c) in cells.iter().enumerate() {
            let slot = &mut fill[c as usize];
            perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        // Once `x` is permuted these are its cell ranges: the next
        // `prepare` (which must get exactly those positions) reuses them.
        self.sorted_starts = Some(start);
        perm
    }

    /// First half of a build: takes `x` (already in cell order, see
    /// [`Self::sort_permutation`]) as the reference, lays out the cells, slabs
    /// and slabs. The slab lists are then filled by [`Grid::sweep_slab`] and
    /// the build completed by [`Self::finish`].
    pub fn prepare(&mut self, x: &[Vector<D>]) {
        let g = &mut self.grid;
        let n = x.len();
        g.x_ref.clear();
        g.x_ref.extend_from_slice(x);
        g.cell_start = match self.sorted_starts.take() {
            Some(start) => start,
            None => g.cells_and_starts(x).1,
        };
        debug_assert!(
            g.cells_and_starts(x).0.windows(2).all(|w| w[0] <= w[1]) && g.cell_start == g.cells_and_starts(x).1,
            "positions not in cell order"
        );
        g.slab = slab_size(n);
        let nslabs = n.div_ceil(g.slab);
        let slab = g.slab;
        self.slabs.resize_with(nslabs, SlabList::default);
        for (s, l) in self.slabs.iter_mut().enumerate() {
            l.lo = s * slab;
            l.hi = (l.lo + slab).min(n);
        }
        self.builds += 1;
    }

    /// Last part of a build, once every slab is swept: which slabs' buffers
    /// hold which bins, in slab order.
    pub fn finish(&mut self) {
        let nbins = self.grid.x_ref.len().div_ceil(BIN);
        let mut count = vec![0u32; nbins + 1];
        for l in &self.slabs {
            for &b in &l.bins {
                count[b as usize + 1] += 1;
            }
        }
        for b in 0..nbins {
            count[b + 1] += count[b];
        }
        let mut fill = count.clone();
        let g = &mut self.grid;
        g.bin_users.clear();
        g.bin_users.resize(count[nbins] as usize, (0, 0));
        for (s, l) in self.slabs.iter().enumerate() {
            for (k, &b) in l.bins.iter().enumerate() {
                let slot = &mut fill[b as usize];
                g.bin_users[*slot as usize] = (s as u32, k as u32);
                *slot += 1;
            }
        }
        g.bin_users_off = count;
    }

    /// Whether `x` is in the storage order a build requires: cell indices
    /// non-decreasing ([`Self::sort_permutation`] makes it so; a checkpoint
    /// must keep it, or the sweep would not terminate).
    pub fn is_cell_sorted(&self, x: &[Vector<D>]) -> bool {
        let mut last = 0;
        x.iter().all(|p| {
            let c = self.grid.cell_of(p);
            let ok = c >= last;
            last = c;
            ok
        })
    }

    /// A complete build (no forces): [`Self::prepare`] and every slab's sweep.
    pub fn build(&mut self, x: &[Vector<D>]) {
        self.prepare(x);
        let g = &self.grid;
        self.slabs.par_iter_mut().for_each(|l| g.sweep_slab(l, |_, _, _, _, _| {}));
        self.finish();
    }

    /// The cell layout of the last build, for schedules that group pairs by
    /// cell: the cells per axis (x fastest in the flattened index) and each
    /// cell's storage range (cell c holds indices `start[c]..start[c + 1]`).
    /// `None` in the min-image mode (fewer than three cells along some axis),
    /// where a stored pair need not join adjacent cells.
    pub fn cells(&self) -> Option<([usize; D], &[u32])> {
        let g = &self.grid;
        (g.mode == Mode::Shifted && !g.cell_start.is_empty()).then_some((g.ncell, &g.cell_start[..]))
    }

    /// The grid's cells per axis (x fastest in the flattened index), for a
    /// schedule built from cells at positions the list was not built at;
    /// `None` in the min-image mode (fewer than three cells along some axis).
    pub fn cell_grid(&self) -> Option<[usize; D]> {
        (self.grid.mode == Mode::Shifted).then_some(self.grid.ncell)
    }

    /// The flattened cell of the grid holding `x` (a position in the box).
    #[inline]
    pub fn cell_index(&self, x: &Vector<D>) -> usize {
        self.grid.cell_of(x)
    }

    /// Number of stored pairs (within cutoff + skin at the last build; none
    /// are stored without a skin unless [`Self::keep_list`]).
    pub fn pairs(&self) -> usize {
        self.slabs.iter().map(|s| s.neigh.len()).sum()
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

    fn check<const D: usize>(l: [f64; D], npart: usize, skin: f64) {
        let b = SimBox::<D>::new(Vector::<D>::from(l));
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut x: Vec<Vector<D>> =
            (0..npart).map(|_| Vector::<D>::from_fn(|k, _| rng.random::<f64>() * l[k])).collect();
        let mut nl = NeighbourList::new(1.0, skin, b, npart);
        let perm = nl.sort_permutation(&x);
        x = perm.iter().map(|&p| x[p as usize]).collect();
        nl.build(&x);
        let mut got = std::collections::BTreeSet::new();
        for sl in &nl.slabs {
            for i in sl.lo..sl.hi {
                for k in sl.offsets[i - sl.lo]..sl.offsets[i - sl.lo + 1] {
                    let j = sl.neigh[k as usize] as usize;
                    assert!(got.insert((i.min(j), i.max(j))), "pair twice");
                    let loc = sl.local[k as usize] as usize;
                    assert_eq!(sl.bins[loc / BIN] as usize * BIN + loc % BIN, j);
                }
            }
        }
        let mut want = std::collections::BTreeSet::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                if b.min_image(x[i] - x[j]).norm() < 1.0 + skin {
                    want.insert((i, j));
                }
            }
        }
        assert_eq!(got, want, "D = {D}, L = {l:?}, skin = {skin}");
    }

    /// The half list holds exactly the pairs within range, once each, and the
    /// slab-buffer indices point at the right particles — in every grid mode.
    #[test]
    fn half_list_matches_brute_force() {
        check::<3>([2.5; 3], 300, 0.2); // min-image mode
        check::<3>([3.7; 3], 300, 0.2); // full cells, shifted
        check::<3>([7.0; 3], 1200, 0.2); // half cells
        check::<3>([13.0; 3], 3000, 0.3);
        check::<3>([9.0; 3], 2000, 0.01); // (no skin stores no list: the brute-force force test covers it)
        check::<2>([2.5; 2], 100, 0.2);
        check::<2>([11.0; 2], 2000, 0.3);
        check::<3>([60.0; 3], 50, 0.2); // dilute: coarsened grid
        // A slab or a channel: two cells across (min-image mode) and many
        // along the other axes, where the stencil must still be ±1 cell.
        check::<3>([2.5, 2.5, 8.0], 800, 0.2);
        check::<3>([8.0, 2.5, 6.0], 1000, 0.2);
        check::<3>([6.0, 8.0, 1.5], 600, 0.2);
        check::<2>([2.5, 8.0], 300, 0.2);
        check::<2>([8.0, 1.5], 200, 0.2);
    }

    /// The cell layout is offered only in the shifted mode and after a build
    /// (`cells`' contract): a schedule built from it assumes each stored pair
    /// joins adjacent cells of a grid with at least three cells per axis.
    #[test]
    fn cells_only_in_the_shifted_mode_after_a_build() {
        let lattice: Vec<Vector<3>> =
            (0..64).map(|i| Vector::<3>::new((i % 4) as f64, (i / 4 % 4) as f64, (i / 16) as f64) * 0.6).collect();
        let mut shifted = NeighbourList::new(1.0, 0.2, SimBox::<3>::new(Vector::<3>::repeat(3.7)), lattice.len());
        assert!(shifted.cells().is_none(), "no cells before a build");
        let x: Vec<Vector<3>> = shifted.sort_permutation(&lattice).iter().map(|&p| lattice[p as usize]).collect();
        shifted.build(&x);
        let (ncell, start) = shifted.cells().expect("3 cells per axis: shifted mode");
        assert_eq!(ncell, [3; 3]);
        assert_eq!((start.len(), start[27]), (28, 64));
        assert_eq!(shifted.cell_grid(), Some([3; 3]));
        let mut slab = NeighbourList::new(1.0, 0.2, SimBox::<3>::new(Vector::<3>::new(3.7, 3.7, 2.5)), lattice.len());
        let x: Vec<Vector<3>> = slab.sort_permutation(&lattice).iter().map(|&p| lattice[p as usize]).collect();
        slab.build(&x);
        assert!(slab.cells().is_none() && slab.cell_grid().is_none(), "two cells along z: min-image mode");
    }

    /// The rebuild trigger is "some particle moved more than skin/2 since
    /// the build", by the minimum image (a move across the periodic boundary
    /// counts by its short way), and always without a skin: a move of
    /// 0.49 skin keeps the list, 0.51 skin rebuilds it, along any axis and
    /// for any one particle; a change of the particle count rebuilds.
    #[test]
    fn rebuild_exactly_past_half_the_skin() {
        let (l, n, skin) = (6.0, 400, 0.3);
        let b = SimBox::<3>::new(Vector::<3>::repeat(l));
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut x: Vec<Vector<3>> = (0..n).map(|_| Vector::<3>::from_fn(|_, _| rng.random::<f64>() * l)).collect();
        // One particle near the x = 0 face, for the move across the boundary.
        x[5] = Vector::<3>::new(0.01, 3.0, 3.0);
        let mut nl = NeighbourList::new(1.0, skin, b, n);
        let perm = nl.sort_permutation(&x);
        let at_face = perm.iter().position(|&p| p == 5).unwrap();
        x = perm.iter().map(|&p| x[p as usize]).collect();
        nl.build(&x);
        assert!(!nl.needs_rebuild(&x));
        for (i, axis) in [(0, 0), (137, 1), (n - 1, 2)] {
            for (frac, want) in [(0.49, false), (0.51, true), (-0.51, true)] {
                let mut y = x.clone();
                y[i][axis] += frac * skin;
                assert_eq!(nl.needs_rebuild(&y), want, "particle {i} moved {frac} skin along {axis}");
            }
        }
        // Across the boundary: a particle at 0.01 moved to L - 0.13 has moved
        // 0.14 < skin/2 = 0.15 (no rebuild); to L - 0.15, 0.16 (rebuild).
        let mut z = x.clone();
        z[at_face][0] = l - 0.13;
        assert!(!nl.needs_rebuild(&z));
        z[at_face][0] = l - 0.15;
        assert!(nl.needs_rebuild(&z));
        assert!(nl.needs_rebuild(&x[..n - 1]));
        let mut none = NeighbourList::new(1.0, 0.0, b, n);
        let perm = none.sort_permutation(&x);
        let xs: Vec<Vector<3>> = perm.iter().map(|&p| x[p as usize]).collect();
        none.build(&xs);
        assert!(none.needs_rebuild(&xs));
    }
}
