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
//!   g = ½γw_D h, an explicit half Δp₁ = R − g u, then at the pair's
//!   u′ = u + Δp₁/μ after it an implicit half Δp₂ = (R − g u′)/(1 + g/μ),
//!   the same ξ in both, applied as one kick Δp₁ + Δp₂. Keeps Var(u) = kT/μ of an isolated pair for any h.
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

/// Where a schedule's pairs came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Source {
    #[default]
    None,
    /// The neighbour list of that build ([`NeighbourList::builds`]).
    List(u64),
    /// A cell grid at given positions ([`PairSchedule::build_at`]).
    Cells,
}

/// The pairs of the neighbour list by block and phase (module doc).
#[derive(Clone, Debug, Default)]
pub struct PairSchedule {
    source: Source,
    /// Storage indices (i, j), grouped by block.
    pairs: Vec<[u32; 2]>,
    /// Block b holds `pairs[block_start[b]..block_start[b + 1]]`.
    block_start: Vec<u32>,
    /// Phase p holds blocks `phase_start[p]..phase_start[p + 1]`.
    phase_start: Vec<u32>,
    /// The block order of the last cell grid (a function of the grid only).
    order: BlockOrder,
    /// Scratch of [`PairSchedule::build_at`], kept between steps.
    scratch: CellScratch,
}

/// The blocks of a grid of `ncell` cells ranked by (colour, anchor).
#[derive(Clone, Debug, Default)]
struct BlockOrder {
    ncell: Vec<usize>,
    /// The rank of the block anchored at each cell.
    rank: Vec<u32>,
    /// The anchor cell of each rank.
    anchor: Vec<u32>,
    /// Colour p holds ranks `phase_start[p]..phase_start[p + 1]`.
    phase_start: Vec<u32>,
}

impl BlockOrder {
    /// Brings the order up to date with the grid (a no-op for the same grid).
    fn ensure(&mut self, ncell: &[usize]) {
        if self.ncell == ncell {
            return;
        }
        let d = ncell.len();
        let ncells: usize = ncell.iter().product();
        let ncol: Vec<usize> = ncell.iter().map(|&n| colours(n)).collect();
        let total_colours: usize = ncol.iter().product();
        // The colour of each anchor cell (flattened index, x fastest).
        let mut coords = vec![0usize; d];
        let mut anchor_colour = Vec::with_capacity(ncells);
        for _ in 0..ncells {
            anchor_colour.push((0..d).rev().fold(0, |acc, k| acc * ncol[k] + colour(coords[k], ncell[k])));
            for k in 0..d {
                coords[k] += 1;
                if coords[k] < ncell[k] {
                    break;
                }
                coords[k] = 0;
            }
        }
        let mut per_colour = vec![0u32; total_colours + 1];
        for &k in &anchor_colour {
            per_colour[k + 1] += 1;
        }
        for k in 0..total_colours {
            per_colour[k + 1] += per_colour[k];
        }
        let mut fill = per_colour.clone();
        self.rank = vec![0; ncells];
        self.anchor = vec![0; ncells];
        for (a, &k) in anchor_colour.iter().enumerate() {
            self.rank[a] = fill[k];
            self.anchor[fill[k] as usize] = a as u32;
            fill[k] += 1;
        }
        self.phase_start = per_colour;
        self.ncell = ncell.to_vec();
    }
}

/// The cell sort of [`PairSchedule::build_at`].
#[derive(Clone, Debug, Default)]
struct CellScratch {
    /// The cell of each particle (storage order).
    cell: Vec<u32>,
    /// Cell c holds sorted positions `start[c]..start[c + 1]`.
    start: Vec<u32>,
    fill: Vec<u32>,
    /// The storage index at each sorted position (stable: storage order
    /// within a cell).
    sorted: Vec<u32>,
    /// The positions in sorted order, by coordinate: coordinate d of sorted
    /// position s at `xs[d * n + s]` (n particles).
    xs: Vec<f64>,
    /// Per task of blocks: its pairs, the pairs per block and the gathered
    /// cells of the block at hand.
    tasks: Vec<Task>,
}

/// The output and scratch of one parallel task of [`PairSchedule::build_at`].
#[derive(Clone, Debug, Default)]
struct Task {
    pairs: Vec<[u32; 2]>,
    lens: Vec<u32>,
    /// The block's particles, cell by cell in the gathering order: positions
    /// (at the image nearest the anchor cell) by coordinate, coordinate d of
    /// local particle k at `lx[d * nb + k]` (nb particles), and storage
    /// indices.
    lx: Vec<f64>,
    li: Vec<u32>,
    /// The block's pairs as local indices into `lx`/`li`: pair m is
    /// (`lk[m]`, `lj[m]`).
    local: LocalPairs,
    /// The block's pairs' tags (smaller, larger) and first noise blocks.
    lo: Vec<u32>,
    hi: Vec<u32>,
    first: Vec<[u32; 4]>,
}

impl Task {
    /// Empty, with room for a dense block's particles and pairs.
    fn for_blocks<const D: usize>() -> Task {
        Task {
            lx: Vec::with_capacity(64 * D),
            li: Vec::with_capacity(64),
            local: LocalPairs { lk: Vec::with_capacity(256), lj: Vec::with_capacity(256), len: 0 },
            ..Task::default()
        }
    }
}

/// Blocks per parallel task of [`PairSchedule::build_at`].
const BLOCKS_PER_TASK: usize = 32;

/// One loop of a block: the A cell, the first and one-past-last B cell
/// (local positions in the gathering order).
type BlockLoop = (usize, usize, usize);

/// The cells of a block in the order [`PairSchedule::build_at`] gathers
/// them, as bit masks (bit k set: the cell past the anchor along axis k),
/// and its loops: (the A cell, the first and one-past-last B cell), local
/// positions in that order. A cell pair {P, Q} belongs to the block when no
/// axis has both cells past the anchor (P & Q = 0); the first loop, A the
/// anchor cell, takes B from the anchor cell itself (j after i) to the end,
/// and the order makes every other loop's B cells contiguous. 2-D: {00, 00},
/// {00, 01}, {00, 10}, {00, 11}, {01, 10}; 3-D: the self pair, the anchor
/// with its 7 others and the 6 pairs of disjoint non-zero masks.
fn block_layout(d: usize) -> Option<(&'static [usize], &'static [BlockLoop])> {
    const ORDER2: [usize; 4] = [0b00, 0b01, 0b10, 0b11];
    const LOOPS2: [BlockLoop; 2] = [(0, 0, 4), (1, 2, 3)];
    const ORDER3: [usize; 8] = [0b000, 0b001, 0b110, 0b010, 0b100, 0b101, 0b011, 0b111];
    const LOOPS3: [BlockLoop; 4] = [(0, 0, 8), (1, 2, 5), (3, 4, 6), (4, 6, 7)];
    match d {
        2 => Some((&ORDER2, &LOOPS2)),
        3 => Some((&ORDER3, &LOOPS3)),
        _ => None,
    }
}

/// The cell grid of `nl` when pairs can be found from it
/// ([`PairSchedule::build_at`], [`PairSchedule::sweep_at`]): three or more
/// cells per axis (not the list's min-image mode), in 2-D or 3-D.
pub fn sweep_grid<const D: usize>(nl: &NeighbourList<D>) -> Option<[usize; D]> {
    nl.cell_grid().filter(|_| block_layout(D).is_some())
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
/// or equal along an axis of n ≥ 3 cells): a when b is a or its successor
/// (with the wrap-around), else b. Written as a select on (b − a) mod n so
/// that it compiles without branches (it runs once per listed pair).
#[inline(always)]
fn anchor(a: usize, b: usize, n: usize) -> usize {
    let d = if b >= a { b - a } else { b + n - a };
    debug_assert!(d <= 1 || d == n - 1, "listed pair between non-adjacent cells");
    if d <= 1 { a } else { b }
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
        if self.source == Source::List(nl.builds) {
            return;
        }
        self.source = Source::List(nl.builds);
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
        // Blocks ranked by (colour, anchor).
        self.order.ensure(&ncell);
        let rank = &self.order.rank;
        self.phase_start.clone_from(&self.order.phase_start);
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

    /// Builds the schedule directly at positions `x` (storage order), with no
    /// neighbour list, in the order [`PairSchedule::sweep_at`] visits the
    /// pairs.
    ///
    /// The particles are counting-sorted by cell (`cell_of`, on a grid of
    /// `ncell` cells at least `range` wide, three or more per axis; stable,
    /// so the order is a function of `x` and the storage order). Blocks are
    /// those of the list schedule (module doc), ranked the same way: the
    /// block anchored at cell a holds the pairs between its 2^D cells whose
    /// lower cell is a along every axis. Its cells are gathered in the order
    /// of [`block_layout`] and its pairs visited loop by loop, each A
    /// particle against its B candidates in gathered order. Every pair closer
    /// than `range` is in exactly one block; blocks are built in parallel
    /// tasks and laid out in rank order, so the result does not depend on
    /// the thread count. 2-D and 3-D only ([`sweep_grid`]).
    pub fn build_at<const D: usize>(
        &mut self,
        ncell: [usize; D],
        sim_box: &SimBox<D>,
        range: f64,
        x: &[Vector<D>],
        cell_of: impl Fn(&Vector<D>) -> usize + Sync,
    ) {
        self.source = Source::Cells;
        self.order.ensure(&ncell);
        let ncells: usize = ncell.iter().product();
        let sc = &mut self.scratch;
        sc.sort(ncells, x, cell_of);
        // A hair over the range: the sweep's own test at the minimum image
        // decides, so a pair on the boundary is found either way.
        let grid = CellGrid { ncell, sim_box, range2: range * range * (1.0 + 1e-12), start: &sc.start, xs: &sc.xs };
        sc.tasks.resize_with(ncells.div_ceil(BLOCKS_PER_TASK), Default::default);
        let sorted = &sc.sorted;
        sc.tasks.par_iter_mut().zip(self.order.anchor.par_chunks(BLOCKS_PER_TASK)).for_each(|(task, anchors)| {
            let Task { pairs, lens, lx, li, local, .. } = task;
            pairs.clear();
            lens.clear();
            for &a in anchors {
                grid.block(a as usize, sorted, lx, li, local);
                pairs.extend(local.iter().map(|(k, l)| [li[k], li[l]]));
                lens.push(local.len as u32);
            }
        });
        self.pairs.clear();
        self.block_start.clear();
        self.block_start.push(0);
        for Task { pairs, lens, .. } in &sc.tasks {
            for &l in lens {
                let last = *self.block_start.last().unwrap_or(&0);
                self.block_start.push(last + l);
            }
            self.pairs.extend_from_slice(pairs);
        }
        self.phase_start.clone_from(&self.order.phase_start);
    }

    /// One forward pair sweep at positions `x` with no neighbour list and
    /// no stored schedule: the blocks of [`PairSchedule::build_at`], each
    /// found and swept at once, phase by phase (for a sweep at positions no
    /// force evaluation shares: `baoab`'s at mid-step, which this spares a
    /// re-sort and a list build). The pairs and their order are those of
    /// `build_at`; the separation of a pair is taken from the gathered
    /// positions (the image nearest the block's anchor cell), the same
    /// value for the range test and the map. Leaves the schedule empty.
    pub fn sweep_at<const D: usize, F: ForceField<D>>(
        &mut self,
        ncell: [usize; D],
        on: Sweep<'_, D, F>,
        cell_of: impl Fn(&Vector<D>) -> usize + Sync,
    ) {
        self.source = Source::None;
        self.pairs.clear();
        self.block_start.clear();
        self.phase_start.clear();
        self.order.ensure(&ncell);
        let ncells: usize = ncell.iter().product();
        let sc = &mut self.scratch;
        sc.sort(ncells, on.x, cell_of);
        let sim_box = on.sim_box;
        let kernel = Kernel::new(on);
        let grid = CellGrid { ncell, sim_box, range2: kernel.rc2, start: &sc.start, xs: &sc.xs };
        let sorted = &sc.sorted;
        let order = &self.order;
        for ph in 0..order.phase_start.len() - 1 {
            let anchors = &order.anchor[order.phase_start[ph] as usize..order.phase_start[ph + 1] as usize];
            anchors.par_iter().with_min_len(BLOCKS_PER_TASK).for_each_init(
                || (Task::for_blocks::<D>(), Vec::<PairKick<D>>::with_capacity(256)),
                |task, &a| {
                    let (task, kicks) = task;
                    let Task { lx, li, local, lo, hi, first, .. } = task;
                    grid.block(a as usize, sorted, lx, li, local);
                    let nb = li.len();
                    let first = kernel.first_blocks(local.iter().map(|(k, l)| (li[k], li[l])), lo, hi, first);
                    kicks.clear();
                    for (m, (k, l)) in local.iter().enumerate() {
                        let rij = Vector::<D>::from_fn(|d, _| lx[d * nb + k] - lx[d * nb + l]);
                        kernel.prepare(li[k] as usize, li[l] as usize, rij, first.map(|f| f[m]), |k| kicks.push(k));
                    }
                    kicks.iter().for_each(|k| kernel.kick(k));
                },
            );
        }
    }

    /// Applies the map of `on` to every pair within the force field's range
    /// at its positions, in the schedule's order (or its reverse), updating
    /// its velocities in place.
    pub fn sweep<const D: usize, F: ForceField<D>>(&self, on: Sweep<'_, D, F>, order: Order) {
        let (sim_box, x) = (on.sim_box, on.x);
        let kernel = Kernel::new(on);
        let pair = |&[i, j]: &[u32; 2]| {
            let (i, j) = (i as usize, j as usize);
            kernel.pair(i, j, sim_box.min_image(x[i] - x[j]), None);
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

/// The cell-sorted positions of [`PairSchedule::build_at`] and
/// [`PairSchedule::sweep_at`], and the search for one block's pairs.
struct CellGrid<'a, const D: usize> {
    ncell: [usize; D],
    sim_box: &'a SimBox<D>,
    /// Pairs closer than √range2 are found.
    range2: f64,
    start: &'a [u32],
    xs: &'a [f64],
}

impl<const D: usize> CellGrid<'_, D> {
    /// Gathers the block anchored at cell `a` into `lx` (positions by
    /// coordinate, at the image nearest the anchor: a cell past the last
    /// along an axis wraps to the first, shifted by +L there) and `li`
    /// (storage indices, from `sorted`), and writes its pairs in range, in
    /// the block's order, as local index pairs into `local`.
    #[inline]
    fn block(&self, a: usize, sorted: &[u32], lx: &mut Vec<f64>, li: &mut Vec<u32>, local: &mut LocalPairs) {
        #[cfg(target_arch = "x86_64")]
        if crate::simd::avx512() {
            // SAFETY: the CPU has the features the function enables.
            return unsafe { self.block_avx512(a, sorted, lx, li, local) };
        }
        self.block_with::<false>(a, sorted, lx, li, local);
    }

    /// [`CellGrid::block`] with AVX-512: the cells moved by masked vector
    /// loads and stores, the pairs found by [`LocalPairs::search_avx512`].
    ///
    /// # Safety
    /// The CPU must have AVX-512F and AVX-512VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn block_avx512(
        &self,
        a: usize,
        sorted: &[u32],
        lx: &mut Vec<f64>,
        li: &mut Vec<u32>,
        local: &mut LocalPairs,
    ) {
        self.block_with::<true>(a, sorted, lx, li, local);
    }

    /// [`CellGrid::block`], vectorised or not (the same result).
    #[inline(always)]
    fn block_with<const SIMD: bool>(
        &self,
        a: usize,
        sorted: &[u32],
        lx: &mut Vec<f64>,
        li: &mut Vec<u32>,
        local: &mut LocalPairs,
    ) {
        let (cells, loops) = block_layout(D).expect("cell blocks in 2-D or 3-D");
        let ncell = self.ncell;
        let n = self.xs.len() / D;
        let mut rem = a;
        let ac: [usize; D] = std::array::from_fn(|k| {
            let c = rem % ncell[k];
            rem /= ncell[k];
            c
        });
        // The cells' sorted ranges and shifts, then the block's size.
        let mut range = [(0usize, 0usize, [0.0; D]); 8];
        let mut first = [0usize; 9];
        for (p, &bits) in cells.iter().enumerate() {
            let mut c = 0;
            let mut shift = [0.0; D];
            for k in (0..D).rev() {
                let mut r = ac[k] + ((bits >> k) & 1);
                if r == ncell[k] {
                    r = 0;
                    shift[k] = self.sim_box.l[k];
                }
                c = c * ncell[k] + r;
            }
            let (m0, m1) = (self.start[c] as usize, self.start[c + 1] as usize);
            range[p] = (m0, m1, shift);
            first[p + 1] = first[p] + (m1 - m0);
        }
        let nb = first[cells.len()];
        lx.resize(nb * D, 0.0);
        li.resize(nb, 0);
        for (p, &(m0, m1, shift)) in range[..cells.len()].iter().enumerate() {
            for d in 0..D {
                let out = &mut lx[d * nb + first[p]..d * nb + first[p + 1]];
                let from = &self.xs[d * n + m0..d * n + m1];
                #[cfg(target_arch = "x86_64")]
                if SIMD {
                    // SAFETY: only reached from `block_avx512`.
                    unsafe { simd_move::f64s(out, from, shift[d]) };
                    continue;
                }
                out.copy_from_slice(from);
                if shift[d] != 0.0 {
                    out.iter_mut().for_each(|x| *x += shift[d]);
                }
            }
            let out = &mut li[first[p]..first[p + 1]];
            #[cfg(target_arch = "x86_64")]
            if SIMD {
                // SAFETY: as above.
                unsafe { simd_move::u32s(out, &sorted[m0..m1]) };
                continue;
            }
            out.copy_from_slice(&sorted[m0..m1]);
        }
        #[cfg(target_arch = "x86_64")]
        if SIMD {
            // SAFETY: as above.
            return unsafe { local.search_avx512::<D>(lx, nb, &first, loops, self.range2) };
        }
        local.search_scalar::<D>(lx, nb, &first, loops, self.range2);
    }
}

/// Moves of a few elements by masked AVX-512 loads and stores (a cell's
/// worth: cheaper than a call to `memcpy`).
#[cfg(target_arch = "x86_64")]
mod simd_move {
    use std::arch::x86_64::*;

    /// `to` = `from` (+ `shift` when it is not zero, as the scalar path).
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn f64s(to: &mut [f64], from: &[f64], shift: f64) {
        assert_eq!(to.len(), from.len());
        let n = to.len();
        let mut c = 0;
        while c < n {
            let mask: __mmask8 = if n - c >= 8 { 0xff } else { (1u8 << (n - c)) - 1 };
            // SAFETY: the lanes in the mask are within both slices.
            unsafe {
                let mut v = _mm512_maskz_loadu_pd(mask, from.as_ptr().add(c));
                if shift != 0.0 {
                    v = _mm512_add_pd(v, _mm512_set1_pd(shift));
                }
                _mm512_mask_storeu_pd(to.as_mut_ptr().add(c), mask, v);
            }
            c += 8;
        }
    }

    /// `to` = `from`.
    ///
    /// # Safety
    /// The CPU must have AVX-512F.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub unsafe fn u32s(to: &mut [u32], from: &[u32]) {
        assert_eq!(to.len(), from.len());
        let n = to.len();
        let mut c = 0;
        while c < n {
            let mask: __mmask16 = if n - c >= 16 { 0xffff } else { (1u16 << (n - c)) - 1 };
            // SAFETY: the lanes in the mask are within both slices.
            unsafe {
                let v = _mm512_maskz_loadu_epi32(mask, from.as_ptr().add(c).cast());
                _mm512_mask_storeu_epi32(to.as_mut_ptr().add(c).cast(), mask, v);
            }
            c += 16;
        }
    }
}

/// The pairs of one block as local indices (pair m is (`lk[m]`, `lj[m]`),
/// m < `len`; the vectors hold spare room past `len`).
#[derive(Clone, Debug, Default)]
struct LocalPairs {
    lk: Vec<u32>,
    lj: Vec<u32>,
    len: usize,
}

impl LocalPairs {
    fn iter(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.lk[..self.len].iter().zip(&self.lj[..self.len]).map(|(&k, &l)| (k as usize, l as usize))
    }

    /// Room for every candidate of `loops` and a vector's spare.
    fn reserve(&mut self, first: &[usize], loops: &[BlockLoop]) {
        let most: usize = loops.iter().map(|&(pa, b0, b1)| (first[pa + 1] - first[pa]) * (first[b1] - first[b0])).sum();
        self.lk.resize(most + 8, 0);
        self.lj.resize(most + 8, 0);
    }

    /// The pairs closer than √`range2` among the `nb` gathered particles at
    /// `lx` (by coordinate) that the block's `loops` visit (cell c at local
    /// positions `first[c]..first[c + 1]`): each A particle against its B
    /// candidates in gathered order, one candidate at a time: every
    /// candidate written, the count advanced only for a pair in range (no
    /// branch on the distance). The squared distance is
    /// ((0 + Δx²) + Δy²) + Δz², no fused operations, here and in the
    /// vectorised [`LocalPairs::search_avx512`], so the two find the same
    /// pairs (tested).
    fn search_scalar<const D: usize>(
        &mut self,
        lx: &[f64],
        nb: usize,
        first: &[usize],
        loops: &[BlockLoop],
        range2: f64,
    ) {
        self.reserve(first, loops);
        let mut len = 0;
        for (n, &(pa, b0, b1)) in loops.iter().enumerate() {
            let (j0, j1) = (first[b0], first[b1]);
            for k in first[pa]..first[pa + 1] {
                let xk: [f64; D] = std::array::from_fn(|d| lx[d * nb + k]);
                for j in if n == 0 { k + 1 } else { j0 }..j1 {
                    let mut r2 = 0.0;
                    for d in 0..D {
                        let t = xk[d] - lx[d * nb + j];
                        r2 += t * t;
                    }
                    self.lk[len] = k as u32;
                    self.lj[len] = j as u32;
                    len += usize::from(r2 < range2);
                }
            }
        }
        self.len = len;
    }

    /// [`LocalPairs::search_scalar`] eight candidates at a time: masked loads of
    /// the candidates' coordinates, the squared distance lane by lane in the
    /// scalar order, the hits' indices compressed into `lj` (and A's index
    /// broadcast into `lk`).
    ///
    /// # Safety
    /// The CPU must have AVX-512F and AVX-512VL.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn search_avx512<const D: usize>(
        &mut self,
        lx: &[f64],
        nb: usize,
        first: &[usize],
        loops: &[BlockLoop],
        range2: f64,
    ) {
        use std::arch::x86_64::*;
        self.reserve(first, loops);
        assert!(lx.len() >= D * nb);
        let mut len = 0;
        let r2v = _mm512_set1_pd(range2);
        let lanes = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        for (n, &(pa, b0, b1)) in loops.iter().enumerate() {
            let (j0, j1) = (first[b0], first[b1]);
            for k in first[pa]..first[pa + 1] {
                let xk: [__m512d; D] = std::array::from_fn(|d| _mm512_set1_pd(lx[d * nb + k]));
                let kv = _mm256_set1_epi32(k as i32);
                let mut j = if n == 0 { k + 1 } else { j0 };
                while j < j1 {
                    let mask: __mmask8 = if j1 - j >= 8 { 0xff } else { (1u8 << (j1 - j)) - 1 };
                    let mut r2 = _mm512_setzero_pd();
                    for (d, &c) in xk.iter().enumerate() {
                        // SAFETY: lanes in the mask read lx[d·nb + j..d·nb + j1]
                        // (in bounds); masked lanes are not read.
                        let q = unsafe { _mm512_maskz_loadu_pd(mask, lx.as_ptr().add(d * nb + j)) };
                        let t = _mm512_sub_pd(c, q);
                        r2 = _mm512_add_pd(r2, _mm512_mul_pd(t, t));
                    }
                    let hit = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(mask, r2, r2v);
                    let jv = _mm256_add_epi32(_mm256_set1_epi32(j as i32), lanes);
                    // SAFETY: `reserve` left 8 slots past the most pairs.
                    unsafe {
                        _mm256_mask_compressstoreu_epi32(self.lj.as_mut_ptr().add(len).cast(), hit, jv);
                        _mm256_storeu_si256(self.lk.as_mut_ptr().add(len).cast(), kv);
                    }
                    len += hit.count_ones() as usize;
                    j += 8;
                }
            }
        }
        self.len = len;
    }
}

impl CellScratch {
    /// Counting-sorts the particles at `x` by `cell_of` (stable) and
    /// gathers their positions in that order.
    fn sort<const D: usize>(&mut self, ncells: usize, x: &[Vector<D>], cell_of: impl Fn(&Vector<D>) -> usize + Sync) {
        let n = x.len();
        let chunk = crate::neighbour::CHUNK;
        self.cell.resize(n, 0);
        self.cell.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
            for (l, o) in out.iter_mut().enumerate() {
                *o = cell_of(&x[c * chunk + l]) as u32;
            }
        });
        self.start.clear();
        self.start.resize(ncells + 1, 0);
        for &c in &self.cell {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncells {
            self.start[c + 1] += self.start[c];
        }
        self.fill.clone_from(&self.start);
        self.sorted.resize(n, 0);
        for (i, &c) in self.cell.iter().enumerate() {
            let slot = &mut self.fill[c as usize];
            self.sorted[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.xs.resize(n * D, 0.0);
        let sorted = &self.sorted;
        if n == 0 {
            return;
        }
        for (d, col) in self.xs.chunks_exact_mut(n).enumerate() {
            col.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
                for (l, o) in out.iter_mut().enumerate() {
                    *o = x[sorted[c * chunk + l] as usize][d];
                }
            });
        }
    }
}

/// What a pair sweep reads and changes: the force field's thermostat as
/// pair data, the particles at positions `x` (storage order) in their box,
/// the velocities `v` it updates in place, and the map over a time `h`;
/// `ctx` keys the noise (its sub-step names the sweep within the step).
pub struct Sweep<'a, const D: usize, F> {
    pub field: &'a F,
    pub sim_box: &'a SimBox<D>,
    pub p: &'a Particles<D>,
    pub x: &'a [Vector<D>],
    pub v: &'a mut [Vector<D>],
    pub n_species: usize,
    pub ctx: &'a StepContext,
    pub h: f64,
    pub map: PairMap,
}

/// What a sweep applies to one pair.
struct Kernel<'a, const D: usize, F> {
    field: &'a F,
    p: &'a Particles<D>,
    n_species: usize,
    ctx: &'a StepContext,
    h: f64,
    map: PairMap,
    rc2: f64,
    v: SharedVelocities<D>,
    /// The stream whose first blocks [`Kernel::first_blocks`] computes.
    batch: Option<crate::noise::Stream>,
}

impl<'a, const D: usize, F: ForceField<D>> Kernel<'a, D, F> {
    fn new(on: Sweep<'a, D, F>) -> Self {
        Kernel {
            field: on.field,
            p: on.p,
            n_species: on.n_species,
            ctx: on.ctx,
            h: on.h,
            map: on.map,
            rc2: on.field.max_cutoff().powi(2),
            v: SharedVelocities(on.v.as_mut_ptr(), on.v.len()),
            batch: on.field.friction_stream(),
        }
    }

    /// The first noise blocks of the field's friction stream for the pairs
    /// of storage indices `pairs`, all at once ([`crate::noise::StepKey::first_blocks`]),
    /// or none when the field names no stream; `lo`, `hi` and `out` are
    /// scratch.
    fn first_blocks<'o>(
        &self,
        pairs: impl Iterator<Item = (u32, u32)>,
        lo: &mut Vec<u32>,
        hi: &mut Vec<u32>,
        out: &'o mut Vec<[u32; 4]>,
    ) -> Option<&'o [[u32; 4]]> {
        let stream = self.batch?;
        lo.clear();
        hi.clear();
        for (i, j) in pairs {
            let (a, b) = (self.p.tag[i as usize], self.p.tag[j as usize]);
            lo.push(a.min(b));
            hi.push(a.max(b));
        }
        out.resize(lo.len(), [0; 4]);
        self.ctx.key(stream).first_blocks(lo, hi, out);
        Some(out)
    }

    /// The map on pair (i, j) at separation r_ij = r_i − r_j, if closer than
    /// the cutoff; `first`, the pair's first noise block of the batch stream
    /// when computed ahead.
    #[inline(always)]
    fn pair(&self, i: usize, j: usize, rij: Vector<D>, first: Option<[u32; 4]>) {
        self.prepare(i, j, rij, first, |k| self.kick(&k));
    }

    /// The kicks of pair (i, j) at separation r_ij = r_i − r_j, if closer
    /// than the cutoff, each handed to `emit` (one per friction part, in the
    /// field's order): everything of the map but the pair's velocities, so a
    /// block's kicks can be prepared together, free of the chain of velocity
    /// updates, then applied in order ([`Kernel::kick`]): the same result as
    /// preparing and applying them pair by pair. (The friction data sees
    /// v_ij = 0: it may depend on the geometry only.)
    #[inline(always)]
    fn prepare(&self, i: usize, j: usize, rij: Vector<D>, first: Option<[u32; 4]>, mut emit: impl FnMut(PairKick<D>)) {
        let r2 = rij.norm_squared();
        if r2 >= self.rc2 {
            return;
        }
        let r = r2.sqrt();
        let p = self.p;
        let g = PairGeom {
            rij,
            r2,
            r,
            inv_r: 1.0 / r,
            vij: Vector::<D>::zeros(),
            tag_i: p.tag[i],
            tag_j: p.tag[j],
            kind: p.species[i] as usize * self.n_species + p.species[j] as usize,
        };
        let e = rij * g.inv_r;
        let (im_i, im_j) = (p.inv_mass[i], p.inv_mass[j]);
        let first = first.zip(self.batch);
        let (map, ctx, h) = (self.map, self.ctx, self.h);
        self.field.friction(&g, &mut |pf| {
            if let Some(c) = coefficients(map, &pf, &g, ctx, first, h, im_i + im_j) {
                emit(PairKick { i: i as u32, j: j as u32, e, im_i, im_j, c });
            }
        });
    }

    /// Applies one prepared kick to the velocities.
    #[inline(always)]
    fn kick(&self, k: &PairKick<D>) {
        // SAFETY: blocks of one phase hold disjoint particles (module doc),
        // and only one block runs a given pair, so no two threads touch v[i]
        // or v[j] at once.
        let (vi, vj) = unsafe { self.v.pair(k.i as usize, k.j as usize) };
        kick_pair(self.map, k, vi, vj);
    }
}

/// The kick of `map` on velocities `vi`, `vj` ([`coefficients`]).
#[inline(always)]
fn kick_pair<const D: usize>(map: PairMap, k: &PairKick<D>, vi: &mut Vector<D>, vj: &mut Vector<D>) {
    let u = k.e.dot(&(*vi - *vj));
    let dp = match map {
        PairMap::ShardlowS1 => {
            let [r, gh, implicit] = k.c;
            let dp1 = r - gh * u;
            let dp2 = (r - gh * (u + dp1 * (k.im_i + k.im_j))) * implicit;
            dp1 + dp2
        }
        PairMap::ExactOu => k.c[0] * u + k.c[1],
    };
    *vi += k.e * (dp * k.im_i);
    *vj -= k.e * (dp * k.im_j);
}

/// One friction part's map on one pair, all but its velocities: the pair
/// (storage indices), the unit vector e = r_ij/r, the inverse masses and the
/// map's coefficients ([`coefficients`]).
#[derive(Clone, Copy, Debug)]
struct PairKick<const D: usize> {
    i: u32,
    j: u32,
    e: Vector<D>,
    im_i: f64,
    im_j: f64,
    c: [f64; 3],
}

/// The coefficients of one map on one pair (module doc), none for a part
/// without friction; `inv_mu` = 1/m_i + 1/m_j. With u = e·v_ij read when the
/// kick is applied ([`Kernel::kick`]):
/// * S1: [R, g, 1/(1 + g/μ)] with R = ½σw_R√Δt ξ and g = ½γw_D Δt: the
///   explicit half Δp₁ = R − g u, then the implicit half at u′ = u + Δp₁/μ
///   (the pair's u after the first half, e unit), Δp₂ = (R − g u′)/(1 + g/μ);
///   the kick is Δp₁ + Δp₂;
/// * exact OU: [μ(e^{−κ} − 1), μ√var ξ, 0], the kick Δp = μ(u′ − u) =
///   μ(e^{−κ} − 1) u + μ √var ξ.
#[inline(always)]
fn coefficients<const D: usize>(
    map: PairMap,
    pf: &PairFriction,
    g: &PairGeom<D>,
    ctx: &StepContext,
    first: Option<([u32; 4], crate::noise::Stream)>,
    h: f64,
    inv_mu: f64,
) -> Option<[f64; 3]> {
    if pf.gamma_wd <= 0.0 {
        return None;
    }
    let xi = if pf.sigma_wr <= 0.0 {
        0.0
    } else if let Some((block, stream)) = first
        && stream == pf.stream
    {
        let (lo, hi) = (g.tag_i.min(g.tag_j), g.tag_i.max(g.tag_j));
        ctx.key(pf.stream).pair_variate_from(lo, hi, block, pf.noise)
    } else {
        ctx.key(pf.stream).pair_variate(g.tag_i, g.tag_j, pf.noise)
    };
    Some(match map {
        PairMap::ShardlowS1 => {
            let r = 0.5 * pf.sigma_wr * h.sqrt() * xi;
            let gh = 0.5 * pf.gamma_wd * h;
            [r, gh, 1.0 / (1.0 + gh * inv_mu)]
        }
        PairMap::ExactOu => {
            let kh = pf.gamma_wd * inv_mu * h;
            // e^{−κ} and 1 − e^{−2κ} = −(e^{−κ} − 1)(1 + e^{−κ}) from one
            // expm1 (exact at small κ, where 1 − e^{−2κ} would cancel).
            let em = (-kh).exp_m1();
            // var = σ²w_R²/(2γw_D μ) (1 − e^{−2κ}); from the one quotient
            // q = 1/(2γw_D/μ): μ = 2γw_D q and μ² var = σ²w_R² (1 − e^{−2κ}) q.
            let q = 1.0 / (2.0 * pf.gamma_wd * inv_mu);
            let mu = 2.0 * pf.gamma_wd * q;
            [mu * em, (pf.sigma_wr * pf.sigma_wr * (-em * (2.0 + em)) * q).sqrt() * xi, 0.0]
        }
    })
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
                    let (im_i, im_j) = (1.0 / m_i, 1.0 / m_j);
                    let c = coefficients(map, &pf, &g, &ctx, None, h, im_i + im_j).expect("a pair with friction");
                    kick_pair(map, &PairKick { i: 0, j: 1, e, im_i, im_j, c }, &mut vi, &mut vj);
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

    /// No particle is in two blocks of one phase of `s`.
    fn assert_phases_share_no_particle(s: &PairSchedule, npart: usize) {
        for ph in 0..s.phases() {
            let mut owner = vec![usize::MAX; npart];
            for blk in s.phase_start[ph] as usize..s.phase_start[ph + 1] as usize {
                for &[i, j] in s.block(blk) {
                    for q in [i as usize, j as usize] {
                        assert!(owner[q] == usize::MAX || owner[q] == blk, "particle {q} in two blocks of phase {ph}");
                        owner[q] = blk;
                    }
                }
            }
        }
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
            assert_phases_share_no_particle(&s, npart);
        }
        check::<3>(2.5, 300, 0.2); // min-image mode: one block
        check::<3>(7.0, 1000, 0.3); // 5 cells per axis (odd)
        check::<3>(8.0, 1500, 0.2); // 6 cells per axis (even)
        check::<3>(4.0, 200, 0.2); // 3 cells per axis
        check::<2>(11.0, 2000, 0.3); // 8 cells
        check::<2>(9.5, 1500, 0.2); // 7 cells
    }

    /// The schedule built from cells at unsorted positions
    /// ([`PairSchedule::build_at`]) holds every pair closer than the range
    /// exactly once (against all pairs by brute force), blocks of one phase
    /// share no particle, and it is the same on one thread as on three.
    #[test]
    fn vector_and_scalar_searches_find_the_same_pairs() {
        fn check<const D: usize>(seed: u64) {
            let (_, loops) = block_layout(D).unwrap();
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
            for _ in 0..200 {
                // 2^D cells of 0–19 particles in a 2 × 2 (× 2) box of unit
                // cells, some exactly at the range from a neighbour.
                let counts: Vec<usize> = (0..1 << D).map(|_| rng.random_range(0..20)).collect();
                let mut first = vec![0];
                for c in &counts {
                    first.push(first.last().unwrap() + c);
                }
                let nb = *first.last().unwrap();
                let mut lx: Vec<f64> = (0..nb * D).map(|_| rng.random::<f64>() * 2.0).collect();
                if nb > 1 {
                    lx[1] = lx[0] + 1.0;
                    for d in 1..D {
                        lx[d * nb + 1] = lx[d * nb];
                    }
                }
                let mut scalar = LocalPairs::default();
                scalar.search_scalar::<D>(&lx, nb, &first, loops, 1.0);
                let mut vector = LocalPairs::default();
                vector.search_scalar::<D>(&lx, nb, &first, loops, 1.0);
                #[cfg(target_arch = "x86_64")]
                if crate::simd::avx512() {
                    vector = LocalPairs::default();
                    // SAFETY: the CPU has the features.
                    unsafe { vector.search_avx512::<D>(&lx, nb, &first, loops, 1.0) };
                }
                let pairs = |p: &LocalPairs| p.iter().collect::<Vec<_>>();
                assert_eq!(pairs(&vector), pairs(&scalar));
                // Against the distances themselves.
                let mut want = Vec::new();
                for (n, &(pa, b0, b1)) in loops.iter().enumerate() {
                    for k in first[pa]..first[pa + 1] {
                        for j in if n == 0 { k + 1 } else { first[b0] }..first[b1] {
                            let r2: f64 = (0..D).map(|d| (lx[d * nb + k] - lx[d * nb + j]).powi(2)).sum();
                            if r2 < 1.0 {
                                want.push((k, j));
                            }
                        }
                    }
                }
                assert_eq!(pairs(&scalar), want);
            }
        }
        check::<3>(5);
        check::<2>(6);
    }

    #[test]
    fn cell_schedule_holds_every_pair_once() {
        fn check<const D: usize>(l: f64, npart: usize, range: f64) {
            let b = SimBox::<D>::new(Vector::<D>::repeat(l));
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(12);
            let x: Vec<Vector<D>> = (0..npart).map(|_| Vector::<D>::from_fn(|_, _| rng.random::<f64>() * l)).collect();
            let nl = NeighbourList::new(range, 0.0, b, npart);
            let ncell = nl.cell_grid().expect("shifted mode");
            let build = |threads: usize| {
                let mut s = PairSchedule::default();
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| s.build_at(ncell, &b, range, &x, |p| nl.cell_index(p)));
                s
            };
            let s = build(1);
            let s3 = build(3);
            assert_eq!((&s.pairs, &s.block_start, &s.phase_start), (&s3.pairs, &s3.block_start, &s3.phase_start));
            let mut got: Vec<[u32; 2]> = s.pairs.iter().map(|&[i, j]| [i.min(j), i.max(j)]).collect();
            got.sort();
            let mut want = Vec::new();
            for i in 0..npart {
                for j in i + 1..npart {
                    if b.min_image(x[i] - x[j]).norm() < range {
                        want.push([i as u32, j as u32]);
                    }
                }
            }
            assert_eq!(got, want, "every pair within range once (L = {l}, D = {D})");
            assert_phases_share_no_particle(&s, npart);
        }
        check::<3>(7.0, 1000, 1.3); // 5 cells per axis (odd)
        check::<3>(8.0, 1500, 1.2); // 6 cells per axis (even)
        check::<3>(4.0, 200, 1.2); // 3 cells per axis
        check::<2>(11.0, 2000, 1.3); // 8 cells
        check::<2>(9.5, 1500, 1.2); // 7 cells
    }
}
