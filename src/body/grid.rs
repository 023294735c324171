//! A coarse grid of the bodies' surfaces, so that the bounce-back finds the
//! particles inside any body in one pass over the particles, each testing
//! only the few bodies whose bounding box covers its cell (rather than one
//! pass per body: O(N) instead of O(N · bodies) per step).

use super::{Surface, V3, pad};
use crate::geom::Vector;
use crate::system::SimBox;

/// At most this many cells per axis (the grid only narrows the candidates;
/// finer cells than the smallest body gain nothing).
const MAX_CELLS: usize = 64;

/// The bodies whose bounding box overlaps each cell (CSR: `start[c]..start[c+1]`
/// into `bodies`), in body order.
pub struct BodyGrid<const D: usize> {
    cells: [usize; D],
    width: [f64; D],
    start: Vec<u32>,
    bodies: Vec<u32>,
}

impl<const D: usize> BodyGrid<D> {
    /// The grid of `surfaces` (body index, surface, wrapped centre) in the box.
    /// A cell is as wide as the largest half-extent of any surface along
    /// its axis (so a sphere covers at most 3 cells per axis), at most
    /// [`MAX_CELLS`] per axis.
    pub fn new(sim_box: &SimBox<D>, surfaces: &[(usize, Surface, Vector<D>)]) -> Self {
        let l = sim_box.l;
        let mut cells = [1usize; D];
        let mut width = [0.0; D];
        for k in 0..D {
            let e = surfaces.iter().filter_map(|(_, s, _)| half_extent(s, k)).fold(0.0, f64::max);
            cells[k] = if e > 0.0 { ((l[k] / e).floor() as usize).clamp(1, MAX_CELLS) } else { 1 };
            width[k] = l[k] / cells[k] as f64;
        }
        let n_cells: usize = cells.iter().product();
        // The cells of each body, per axis: all, or a wrapped run.
        let ranges: Vec<[Vec<usize>; D]> = surfaces
            .iter()
            .map(|(_, s, c)| {
                std::array::from_fn(|k| match half_extent(s, k) {
                    Some(e) if 2.0 * e < l[k] => {
                        let lo = ((c[k] - e) / width[k]).floor() as i64;
                        let hi = ((c[k] + e) / width[k]).floor() as i64;
                        let n = cells[k] as i64;
                        if hi - lo + 1 >= n {
                            (0..cells[k]).collect()
                        } else {
                            (lo..=hi).map(|j| j.rem_euclid(n) as usize).collect()
                        }
                    }
                    _ => (0..cells[k]).collect(),
                })
            })
            .collect();
        let mut count = vec![0u32; n_cells + 1];
        let each = |r: &[Vec<usize>; D], f: &mut dyn FnMut(usize)| {
            let mut idx = [0usize; D];
            loop {
                let mut c = 0;
                for k in (0..D).rev() {
                    c = c * cells[k] + r[k][idx[k]];
                }
                f(c);
                let mut k = 0;
                loop {
                    if k == D {
                        return;
                    }
                    idx[k] += 1;
                    if idx[k] < r[k].len() {
                        break;
                    }
                    idx[k] = 0;
                    k += 1;
                }
            }
        };
        for r in &ranges {
            each(r, &mut |c| count[c + 1] += 1);
        }
        for c in 0..n_cells {
            count[c + 1] += count[c];
        }
        let mut fill = count.clone();
        let mut bodies = vec![0u32; count[n_cells] as usize];
        for (r, (b, _, _)) in ranges.iter().zip(surfaces) {
            each(r, &mut |c| {
                bodies[fill[c] as usize] = *b as u32;
                fill[c] += 1;
            });
        }
        BodyGrid { cells, width, start: count, bodies }
    }

    /// The bodies that may hold a point at wrapped position `x`.
    #[inline]
    pub fn candidates(&self, x: &Vector<D>) -> &[u32] {
        let mut c = 0;
        for k in (0..D).rev() {
            let j = ((x[k] / self.width[k]).floor().max(0.0) as usize).min(self.cells[k] - 1);
            c = c * self.cells[k] + j;
        }
        &self.bodies[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// How far the surface reaches from its centre along axis k (`None`: across
/// the whole box).
fn half_extent(s: &Surface, k: usize) -> Option<f64> {
    match *s {
        Surface::Sphere(a) => Some(a),
        Surface::Slab { axis, half } => (axis == k).then_some(half),
    }
}

/// Whether the point at offset `d` from the centre is inside (3-vector form).
#[inline]
pub fn inside<const D: usize>(s: &Surface, d: &Vector<D>) -> bool {
    let v: V3 = pad(d);
    s.inside(&v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point inside a body finds that body among its candidates,
    /// across the periodic boundary too.
    #[test]
    fn every_point_inside_a_body_finds_it() {
        let sim_box = SimBox::new(Vector::<3>::new(16.0, 12.0, 20.0));
        let surfaces = vec![
            (0, Surface::Sphere(2.0), Vector::<3>::new(0.5, 11.8, 10.0)),
            (1, Surface::Sphere(1.0), Vector::<3>::new(8.0, 6.0, 19.5)),
            (2, Surface::Slab { axis: 2, half: 1.0 }, Vector::<3>::new(0.0, 0.0, 0.2)),
            (3, Surface::Sphere(3.5), Vector::<3>::new(15.9, 0.1, 5.0)),
        ];
        let grid = BodyGrid::new(&sim_box, &surfaces);
        let mut x = Vector::<3>::zeros();
        let mut checked = 0;
        for i in 0..40 {
            for j in 0..30 {
                for k in 0..50 {
                    x.x = i as f64 * 0.4 + 0.013;
                    x.y = j as f64 * 0.4 + 0.007;
                    x.z = k as f64 * 0.4 + 0.011;
                    let found = grid.candidates(&x);
                    for (b, s, c) in &surfaces {
                        if inside(s, &sim_box.min_image(x - c)) {
                            assert!(found.contains(&(*b as u32)), "{x} inside body {b}, candidates {found:?}");
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 1000, "{checked}");
        // The grid does narrow: far from body 0 it is not a candidate.
        assert!(!grid.candidates(&Vector::<3>::new(8.0, 5.0, 10.0)).contains(&0));
    }
}
